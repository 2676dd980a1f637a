"""Where the pipeline writes: $ARTIFACTS_DIR, default ./artifacts."""

from __future__ import annotations

import os
from pathlib import Path


def artifacts_dir() -> Path:
    return Path(os.environ.get("ARTIFACTS_DIR", "artifacts")).resolve()
