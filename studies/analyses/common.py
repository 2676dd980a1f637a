"""What every analysis shares: the result object, its folder, designs given in any form
(a Design, a dict of overrides, a design file), parameter-name checks, the envelope and the
[analyses] settings."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rom.artifacts import artifacts_dir, safe_name
from rom.design import FIELD_BY_NAME, NUMERIC_FIELDS, Design, with_suggestions
from rom.errors import WorkbenchError


class AnalysisError(WorkbenchError, ValueError):
    """Bad arguments of an analysis (the message names the argument, value and what is
    valid)."""


@dataclass
class AnalysisResult:
    """An analysis' headline figures (`summary`), its main table, and where its report is."""

    kind: str
    summary: dict
    table: pd.DataFrame
    folder: Path | None = None
    extra: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        head = ", ".join(f"{k}={_short(v)}" for k, v in list(self.summary.items())[:6])
        where = f"; report {self.folder / 'report.md'}" if self.folder else ""
        return f"AnalysisResult({self.kind}: {head}; .table {self.table.shape}{where})"


def _short(v):
    return f"{v:.4g}" if isinstance(v, float) else repr(v)


@dataclass(frozen=True)
class AnalysisSettings:
    noise_limit_db: float = 70.0
    m_min: float = 0.0
    tolerance_samples: int = 1000
    verify_samples: int = 20


def settings(cfg=None) -> AnalysisSettings:
    from data_gen.config import load_config, typed_section

    cfg = cfg or load_config()
    return typed_section("analyses", AnalysisSettings, cfg.extra.get("analyses", {}))


def analysis_folder(kind: str, name: str | None, write: bool) -> Path | None:
    if not write:
        return None
    name = name or f"{kind}-{time.strftime('%Y%m%dT%H%M%S')}"
    folder = artifacts_dir() / "analyses" / safe_name(name, "analysis name")
    (folder / "plots").mkdir(parents=True, exist_ok=True)
    return folder


def as_design(value, what: str = "design") -> Design:
    """A Design, a dict of overrides of the nominal, or the path of a design file."""
    if isinstance(value, Design):
        return value
    if isinstance(value, dict):
        return Design.from_dict(value)
    if isinstance(value, (str, Path)):
        return Design.from_toml(value)
    raise AnalysisError(f"{what}: expected a Design, a dict of parameters or a design file "
                        f"path, got {type(value).__name__}")


def design_label(value, design: Design) -> str:
    if isinstance(value, (str, Path)):
        return Path(value).stem
    changes = design.changes()
    if not changes:
        return "nominal"
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                     for k, v in list(changes.items())[:2]) + (" ..." if len(changes) > 2
                                                               else "")


def check_parameter(name, what: str, allowed=NUMERIC_FIELDS) -> str:
    if name not in allowed:
        raise AnalysisError(f"{what} {with_suggestions([name], allowed)} is not a numeric "
                            f"design parameter; valid: {list(allowed)}")
    return name


def envelope_of(envelope=None, cfg=None):
    """The search envelope of the config (default), or {"flow_lpm": [...], ...}."""
    from data_gen.config import load_config
    from studies.search.config import envelope_from, search_config

    base = search_config(cfg or load_config()).envelope
    return base if envelope is None else envelope_from(envelope, base, AnalysisError)


def at_envelope(designs, env) -> pd.DataFrame:
    """Every design (a list of Designs, or a frame of full design rows) at every envelope
    point, design-major, with a `design_index` column."""
    frame = (pd.DataFrame([d.to_dict() for d in designs]) if isinstance(designs, list)
             else designs.reset_index(drop=True))
    pts = env.points()
    rows = frame.loc[frame.index.repeat(len(pts))].reset_index(drop=True)
    for c in pts.columns:
        rows[c] = np.tile(pts[c].to_numpy(), len(frame))
    rows["design_index"] = np.repeat(np.arange(len(frame)), len(pts))
    return rows


def unit(name: str) -> str:
    spec = FIELD_BY_NAME.get(name)
    return spec.unit if spec else ""


def write_report(folder: Path | None, lines: list[str]) -> None:
    if folder is not None:
        (folder / "report.md").write_text("\n".join(lines) + "\n")
