"""The Parquet dataset store: $ARTIFACTS_DIR/datasets/<name>/ with one part file per chunk
(written to a temporary name, then renamed into place) and a manifest.json."""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from rom.artifacts import (
    artifacts_dir,
    artifacts_origin,
    atomic_write_bytes,
    read_json,
    remove_stale_temps,
    safe_name,
    write_json_atomic,
    writer_lock,
)
from rom.errors import WorkbenchError
from rom.schema import units_of  # noqa: F401  (re-exported: data_gen.store.units_of)

SPLITS = ("train", "holdout")
class DatasetError(WorkbenchError, RuntimeError):
    """A dataset is missing, damaged or does not match its manifest."""


class DatasetConflict(DatasetError, ValueError):
    """The request conflicts with the dataset on disk (another config under the same name, an
    --overwrite of a folder that is not this dataset): a usage error, nothing was changed."""


class DatasetStore:
    """One dataset folder: parts/<split>-<chunk>.parquet and manifest.json."""

    def __init__(self, name: str = "default", root: Path | None = None):
        self.name = safe_name(name, "dataset name")
        self.root = root
        self.path = (Path(root) if root else artifacts_dir() / "datasets") / self.name

    @contextmanager
    def writing(self, wait_s: float = 0.0):
        """The dataset's one-writer lock (refused when held after wait_s seconds), then the
        temporary files of writers that died are removed."""
        with writer_lock(self.path.parent / f".{self.name}.lock", f"dataset {self.name!r}",
                         wait_s):
            remove_stale_temps(self.path)
            remove_stale_temps(self.path / "parts")
            yield self

    @property
    def manifest_path(self) -> Path:
        return self.path / "manifest.json"

    def part_path(self, split: str, chunk: int) -> Path:
        return self.path / "parts" / f"{split}-{chunk:05d}.parquet"

    def exists(self) -> bool:
        return self.manifest_path.exists()

    def read_manifest(self) -> dict[str, Any]:
        if not self.manifest_path.exists():
            where = "" if self.root else f" ({artifacts_origin()})"
            raise DatasetError(f"no dataset {self.name!r}: looked for {self.manifest_path}"
                               f"{where}; run `poppet dataset` (`make dataset`) first")
        return read_json(self.manifest_path, DatasetError)

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        write_json_atomic(self.manifest_path, manifest)

    def done_chunks(self, split: str) -> set[int]:
        """Chunks of the planned Latin hypercube already written (not the extra parts)."""
        parts = (self.path / "parts").glob(f"{split}-*.parquet")
        return {int(p.stem.split("-")[1]) for p in parts if p.stem.split("-")[1].isdigit()}

    def extra_part_path(self, split: str, tag: str) -> Path:
        return self.path / "parts" / f"{split}-x-{safe_name(tag, 'part tag')}.parquet"

    def write_extra_part(self, split: str, tag: str, df: pd.DataFrame) -> Path | None:
        """Append rows outside the planned hypercube (search verifications, nightly rounds) as
        their own part; rows whose sample_id the split already holds are dropped, so a re-run
        never duplicates. Returns the part written, or None when nothing was new."""
        if split == "holdout":
            raise DatasetError("the holdout split is frozen: extra rows go to 'train' only")
        path = self.extra_part_path(split, tag)
        if path.exists():
            return None
        have = set(self.read_split(split)["sample_id"]) if self.path.exists() else set()
        new = df.loc[~df["sample_id"].isin(have)].reset_index(drop=True)
        if new.empty:
            return None
        self._write_table(path, new)
        return path

    def write_part(self, split: str, chunk: int, df: pd.DataFrame) -> Path:
        path = self.part_path(split, chunk)
        self._write_table(path, df)
        return path

    def _write_table(self, path: Path, df: pd.DataFrame) -> None:
        table = pa.Table.from_pandas(df, preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[b"units"] = json.dumps(units_of(df.columns)).encode()
        table = table.replace_schema_metadata(meta)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        atomic_write_bytes(path, sink.getvalue().to_pybytes())

    def register_extra(self, split: str, path: Path, source: str, **info) -> None:
        """Record an extra part in the manifest (atomic rewrite); idempotent per file."""
        manifest = self.read_manifest()
        extras = [e for e in manifest.get("extra_parts", []) if e.get("file") != path.name]
        rows = pq.read_metadata(path).num_rows
        extras.append({"file": path.name, "split": split, "rows": rows, "source": source,
                       **info})
        manifest["extra_parts"] = extras
        manifest.setdefault("rows", {})[split] = len(self.read_split(split))
        self.write_manifest(manifest)

    def read_split(self, split: str, extras: bool = True) -> pd.DataFrame:
        """All parts of a split; extras=False gives the planned hypercube's parts only."""
        files = sorted((self.path / "parts").glob(f"{split}-*.parquet"))
        if not extras:
            files = [f for f in files if f.stem.split("-")[1].isdigit()]
        frames = []
        for f in files:
            try:
                frames.append(pq.read_table(f).to_pandas())
            except Exception as exc:
                raise DatasetError(f"part file {f} cannot be read ({exc}); delete it and re-run "
                                   "the same command to recompute that chunk") from None
        if not frames:
            return pd.DataFrame()
        return pd.concat(frames, ignore_index=True)
