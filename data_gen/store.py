"""The Parquet dataset store: $ARTIFACTS_DIR/datasets/<name>/ with one part file per chunk
(written to a temporary name, then renamed into place) and a manifest.json.

The manifest is the source of truth for what belongs: it lists every part with its
row count and sha256 (`parts`: the planned Latin hypercube's chunks, `extra_parts`: search
verifications and nightly rounds), and only listed parts are read, each checked against its
hash and row count and by data_gen.verify (dtypes, valid designs inside the recorded [space],
finite ok rows). A file in parts/ that the manifest does not list is refused.

Extra parts are announced, written and listed by data_gen.extras (a kill at any point is
settled by whoever next takes the lock). Planned chunks are recorded when the run that wrote
them finishes, or by the next run, which checks each unrecorded chunk against the plan (sample
ids and design values) before it records it."""

from __future__ import annotations

import json
import logging
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from data_gen.valve_schema import schema_of, units_for
from data_gen.verify import (
    SPLITS,  # noqa: F401  (re-exported: data_gen.store.SPLITS)
    Space,
    chunk_ids,
    part_kind,
    part_problem,
    plan_mismatch,
)
from rom.artifacts import (
    artifacts_dir,
    artifacts_origin,
    atomic_write_bytes,
    read_json,
    remove_stale_temps,
    safe_name,
    sha256_of,
    write_json_atomic,
    writer_lock,
)
from rom.errors import WorkbenchError

log = logging.getLogger(__name__)

MANIFEST_FORMAT = 2  # 2: parts listed with their sha256; manifests without `format` are older


class DatasetError(WorkbenchError, RuntimeError):
    """A dataset is missing, damaged or does not match its manifest."""


class DatasetConflict(DatasetError, ValueError):
    """The request conflicts with the dataset on disk (another config under the same name, an
    --overwrite of a folder that is not this dataset): a usage error, nothing was changed."""


RECOMPUTE = "delete it and re-run the same `poppet dataset` command to recompute that chunk"
NOT_OURS = ("remove it (or restore the manifest.json that lists it); `poppet dataset "
            "--overwrite` replaces the whole dataset")


class DatasetStore:
    """One dataset folder: parts/<split>-<chunk>.parquet, parts/<split>-x-<tag>.parquet and
    manifest.json.

    Parameters
    ----------
    name : str
        The dataset's name, a safe file name.
    root : path-like, optional
        The folder that holds the datasets; None is ``$ARTIFACTS_DIR/datasets``.

    Raises
    ------
    InvalidNameError
        A name that is not a safe file name.

    Examples
    --------
    >>> import tempfile
    >>> from data_gen.store import DatasetStore
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     store = DatasetStore("demo", root=tmp)
    ...     store.exists(), store.part_path("train", 3).name, store.part_files()
    (False, 'train-00003.parquet', [])
    """

    def __init__(self, name: str = "default", root: Path | None = None):
        self.name = safe_name(name, "dataset name")
        self.root = root
        self.path = (Path(root) if root else artifacts_dir() / "datasets") / self.name
        self.parts = self.path / "parts"

    @contextmanager
    def writing(self, wait_s: float = 0.0):
        """The dataset's one-writer lock (refused when held after wait_s seconds), then the
        temporary files of writers that died are removed and their announced extra parts
        settled.

        Parameters
        ----------
        wait_s : float
            How long to wait for a writer that holds the lock [s]; 0 refuses at once.

        Returns
        -------
        contextmanager of DatasetStore
            This store, while the lock is held.

        Raises
        ------
        LockedError
            Another writer still holds the lock after `wait_s`.
        """
        with writer_lock(self.path.parent / f".{self.name}.lock", f"dataset {self.name!r}",
                         wait_s):
            remove_stale_temps(self.path)
            remove_stale_temps(self.parts)
            settle_pending(self)
            yield self

    @property
    def manifest_path(self) -> Path:
        return self.path / "manifest.json"

    def part_path(self, split: str, chunk: int) -> Path:
        """The path of a planned chunk's part file.

        Parameters
        ----------
        split : {"train", "holdout"}
            The split.
        chunk : int
            The chunk's number (0 first).

        Returns
        -------
        pathlib.Path
            ``parts/<split>-<chunk:05d>.parquet``.
        """
        return self.parts / f"{split}-{chunk:05d}.parquet"

    def exists(self) -> bool:
        """Whether the dataset has a manifest.

        Returns
        -------
        bool
            True when manifest.json exists.
        """
        return self.manifest_path.exists()

    def read_manifest(self) -> dict[str, Any]:
        """The manifest.

        Returns
        -------
        dict
            manifest.json's contents.

        Raises
        ------
        DatasetError
            No manifest, or one that cannot be read as JSON.
        """
        if not self.manifest_path.exists():
            where = "" if self.root else f" ({artifacts_origin()})"
            raise DatasetError(f"no dataset {self.name!r}: looked for {self.manifest_path}"
                               f"{where}; run `poppet dataset` (`make dataset`) first")
        return read_json(self.manifest_path, DatasetError)

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        """Write manifest.json atomically (hold ``writing()``).

        Parameters
        ----------
        manifest : dict
            The whole manifest.
        """
        write_json_atomic(self.manifest_path, manifest)

    def part_files(self) -> list[str]:
        """The names of the Parquet files in parts/ (temporary dot-files excluded).

        Returns
        -------
        list of str
            File names, sorted; empty when there is no parts/ folder.
        """
        if not self.parts.is_dir():
            return []
        return sorted(p.name for p in self.parts.glob("*.parquet") if not p.name.startswith("."))

    def file_sha256(self, file: str) -> str:
        """The sha256 of a part file.

        Parameters
        ----------
        file : str
            The file's name in parts/.

        Returns
        -------
        str
            Its hex digest.
        """
        return sha256_of(self.parts / file)

    def file_rows(self, file: str) -> int:
        """Rows of a part file by its footer (0 when it cannot be read).

        Parameters
        ----------
        file : str
            The file's name in parts/.

        Returns
        -------
        int
            Its row count.
        """
        try:
            return pq.read_metadata(self.parts / file).num_rows
        except Exception:
            return 0

    def done_chunks(self, split: str) -> set[int]:
        """Chunks of the planned Latin hypercube on disk (not the extra parts).

        Parameters
        ----------
        split : {"train", "holdout"}
            The split.

        Returns
        -------
        set of int
            The chunk numbers whose part files are in parts/ (listed or not).
        """
        kinds = [part_kind(f) for f in self.part_files()]
        return {k[2] for k in kinds if k and k[0] == "planned" and k[1] == split}

    def extra_part_path(self, split: str, tag: str) -> Path:
        """The path of an extra part.

        Parameters
        ----------
        split : str
            The split ("train" for every extra part written).
        tag : str
            The part's tag, a safe file name (e.g. a nightly round's id).

        Returns
        -------
        pathlib.Path
            ``parts/<split>-x-<tag>.parquet``.

        Raises
        ------
        InvalidNameError
            A tag that is not a safe file name.
        """
        return self.parts / f"{split}-x-{safe_name(tag, 'part tag')}.parquet"

    def space(self, manifest: dict) -> Space:
        """The design space the manifest records, for data_gen.verify.

        Parameters
        ----------
        manifest : dict
            The dataset's manifest.

        Returns
        -------
        Space
            Its config's [space] with the schema of its valve type.

        Raises
        ------
        DatasetError
            The manifest records no usable [space].
        """
        try:
            return Space(manifest["config"]["space"], schema_of(manifest.get("valve", "poppet")))
        except (KeyError, TypeError, ValueError) as exc:
            raise DatasetError(f"{self.manifest_path} has no usable design space "
                               f"(config.space: {exc})") from None

    # ---- writing ------------------------------------------------------------------------
    def write_part(self, split: str, chunk: int, df: pd.DataFrame) -> Path:
        """A planned chunk (recorded in the manifest when the run finishes: finish_manifest).

        Parameters
        ----------
        split : {"train", "holdout"}
            The split.
        chunk : int
            The chunk's number.
        df : pandas.DataFrame
            Its rows (``evaluate_chunk``'s).

        Returns
        -------
        pathlib.Path
            The part file written (atomically).
        """
        path = self.part_path(split, chunk)
        atomic_write_bytes(path, table_bytes(df))
        return path

    def record_parts(self, old: dict | None, manifest: dict,
                     frames: dict[str, pd.DataFrame]) -> None:
        """`manifest`'s parts and extra_parts from the files on disk (generate, under the
        lock): a chunk the old manifest lists must still match its hash; an unrecorded one (a
        run killed before it finished, a manifest older than hashes) must be the plan's chunk
        (`frames`: its sample ids and design values) and pass the checks; an extra part keeps
        its entry once it passes them (its hash recorded). Anything else: DatasetError.

        Parameters
        ----------
        old : dict or None
            The manifest on disk before this run (None: there was none).
        manifest : dict
            The new manifest; its ``parts``, ``extra_parts`` and ``format`` are set here.
        frames : dict of str to pandas.DataFrame
            The plan per split (``plan``): sample ids and design values.

        Raises
        ------
        DatasetError
            A file that is not listed and not the plan's chunk, a changed part, a part that
            fails the checks.
        """
        old = old or {}
        legacy = old.get("format") is None
        recorded = {} if legacy else {e["file"]: e for e in entries(old.get("parts"))}
        extras = {e["file"]: e for e in entries(old.get("extra_parts"))}
        pending = {e["file"] for e in entries(old.get("pending_parts"))}
        size, space = int(manifest["chunk_size"]), self.space(manifest)
        parts, kept = [], []
        for f, e in extras.items():
            entry = {k: v for k, v in e.items() if k != "extra"}
            self.read_part(old, {**entry, "extra": True}, space)
            kept.append({**entry, "sha256": sha256_of(self.parts / f)})
        for f in self.part_files():
            path, kind = self.parts / f, part_kind(f)
            if f in extras or f in pending:
                continue
            if kind is None or kind[0] != "planned":
                raise DatasetError(f"{path} is not listed in {self.manifest_path}: not part of "
                                   f"this dataset; {NOT_OURS}")
            split, chunk = kind[1], kind[2]
            want = frames[split].iloc[chunk * size:(chunk + 1) * size].reset_index(drop=True)
            if want.empty:
                raise DatasetError(f"{path}: chunk {chunk} is not in the plan of split "
                                   f"{split!r} ({len(frames[split])} designs in chunks of "
                                   f"{size}): not part of this dataset; {NOT_OURS}")
            if f in recorded:
                if sha256_of(path) != recorded[f].get("sha256"):
                    raise DatasetError(f"{path} does not match the sha256 {self.manifest_path} "
                                       f"records for it: changed since it was written; "
                                       f"{RECOMPUTE}")
                parts.append(recorded[f])
                continue
            try:
                df = pq.read_table(path).to_pandas()
            except Exception as exc:
                raise DatasetError(f"part file {path} cannot be read ({exc}); "
                                   f"{RECOMPUTE}") from None
            problem = (part_problem(df, space, want["sample_id"].tolist())
                       or plan_mismatch(df, want, schema_of(manifest.get("valve", "poppet"))))
            if problem:
                raise DatasetError(f"{path}: {problem}; it is not the planned chunk: "
                                   f"{RECOMPUTE}")
            parts.append({"file": f, "split": split, "chunk": chunk, "rows": len(df),
                          "sha256": sha256_of(path)})
        manifest["parts"], manifest["extra_parts"] = parts, kept
        manifest["format"] = MANIFEST_FORMAT

    # ---- reading ------------------------------------------------------------------------
    def listed(self, manifest: dict, split: str, extras: bool = True, strict: bool = True,
               skip_unrecorded: bool = False) -> list[dict]:
        """The manifest's entries of `split` (file, split, rows[, chunk, sha256]), in file
        order. strict: a file in parts/ the manifest does not list is a DatasetError;
        skip_unrecorded: except the planned chunks of an unfinished run (not read).

        Parameters
        ----------
        manifest : dict
            The dataset's manifest.
        split : {"train", "holdout"}
            The split.
        extras : bool
            Include the extra parts.
        strict : bool
            Refuse a file in parts/ that the manifest does not list.
        skip_unrecorded : bool
            With `strict`, pass over the unrecorded planned chunks of an unfinished run.

        Returns
        -------
        list of dict
            The entries; an extra part's has ``"extra": True``.

        Raises
        ------
        DatasetError
            A manifest of another format, an unlisted file (strict), an entry whose file
            name says another split or kind.
        """
        legacy = manifest.get("format") is None
        if not legacy and manifest.get("format") != MANIFEST_FORMAT:
            raise DatasetError(f"{self.manifest_path} has format {manifest.get('format')!r}; "
                               f"this version reads format {MANIFEST_FORMAT} (and older "
                               "manifests without one)")
        planned = manifest.get("planned") if isinstance(manifest.get("planned"), dict) else {}
        size = manifest.get("chunk_size")
        listed: dict[str, dict] = {}
        if legacy:  # before hashes: the planned chunks are the files of the plan's names
            for f in self.part_files():
                kind = part_kind(f)
                if kind and kind[0] == "planned" and isinstance(size, int) and size > 0 \
                        and kind[2] * size < int(planned.get(kind[1], 0)):
                    rows = min(size, int(planned[kind[1]]) - kind[2] * size)
                    listed[f] = {"file": f, "split": kind[1], "chunk": kind[2], "rows": rows}
        else:
            listed.update({e["file"]: e for e in entries(manifest.get("parts"))})
        listed.update({e["file"]: {**e, "extra": True}
                       for e in entries(manifest.get("extra_parts"))})
        pending = {e.get("file") for e in entries(manifest.get("pending_parts"))}
        for f in self.part_files() if strict else ():
            if f in listed or f in pending:
                continue
            kind = part_kind(f)
            unfinished = (kind is not None and kind[0] == "planned"
                          and not manifest.get("complete"))
            if unfinished and skip_unrecorded:
                continue
            why = ("written by a run that has not finished, so not yet checked and recorded: "
                   "re-run the same `poppet dataset` command to finish it" if unfinished
                   else f"not part of this dataset; {NOT_OURS}")
            raise DatasetError(f"{self.parts / f} is not listed in {self.manifest_path}: {why}")
        for f, e in listed.items():
            kind = part_kind(f)
            if kind is None or e.get("split") != kind[1] or (
                    kind[0] == "planned") != (not e.get("extra")):
                raise DatasetError(f"{self.manifest_path} lists part {f!r} as "
                                   f"{e.get('split')!r} {'extra' if e.get('extra') else 'planned'}"
                                   ": its name says otherwise")
        return [listed[f] for f in sorted(listed) if listed[f]["split"] == split
                and (extras or not listed[f].get("extra"))]

    def read_part(self, manifest: dict, entry: dict, space: Space | None = None) -> pd.DataFrame:
        """One listed part, checked: present, its sha256 (format 2), its row count, and
        data_gen.verify (a planned chunk also against its planned sample ids).

        Parameters
        ----------
        manifest : dict
            The dataset's manifest.
        entry : dict
            One of ``listed``'s entries.
        space : Space, optional
            The design space to check against; None reads it from the manifest.

        Returns
        -------
        pandas.DataFrame
            The part's rows.

        Raises
        ------
        DatasetError
            A missing, changed or unreadable file, a wrong row count, rows that fail the
            checks.
        """
        path = self.parts / entry["file"]
        extra = entry.get("extra", False)
        redo = NOT_OURS if extra else RECOMPUTE
        if not path.is_file():
            raise DatasetError(f"{path} is listed in {self.manifest_path} but missing; "
                               + ("restore it, or remove its entry from the manifest" if extra
                                  else "re-run the same `poppet dataset` command to recompute "
                                       "it"))
        if manifest.get("format") is not None and sha256_of(path) != entry.get("sha256"):
            raise DatasetError(f"{path} does not match the sha256 {self.manifest_path} records "
                               f"for it: changed since it was written; {redo}")
        try:
            df = pq.read_table(path).to_pandas()
        except Exception as exc:
            raise DatasetError(f"part file {path} cannot be read ({exc}); {redo}") from None
        if len(df) != entry.get("rows"):
            raise DatasetError(f"{path} holds {len(df)} rows where {self.manifest_path} "
                               f"records {entry.get('rows')!r}; {redo}")
        ids = None
        if not extra:
            try:
                ids = chunk_ids(entry["split"], manifest["seeds"][entry["split"]],
                                part_kind(path.name)[2], int(manifest["chunk_size"]),
                                int(manifest["planned"][entry["split"]]))
            except (KeyError, TypeError, ValueError) as exc:
                raise DatasetError(f"{self.manifest_path} lacks the seeds, chunk size or "
                                   f"planned counts that name the planned chunks ({exc!r})") \
                    from None
        problem = part_problem(df, space or self.space(manifest), ids)
        if problem:
            raise DatasetError(f"{path}: {problem}; the part does not hold what this dataset's "
                               f"writer wrote: {redo}")
        return df

    def read_split(self, split: str, extras: bool = True, manifest: dict | None = None,
                   skip_unrecorded: bool = False) -> pd.DataFrame:
        """The listed parts of a split, each checked; extras=False gives the planned
        hypercube's parts only.

        Parameters
        ----------
        split : {"train", "holdout"}
            The split.
        extras : bool
            Include the extra parts.
        manifest : dict, optional
            The manifest, if already read.
        skip_unrecorded : bool
            Pass over the unrecorded planned chunks of an unfinished run.

        Returns
        -------
        pandas.DataFrame
            The rows of every listed part, on a fresh index (empty when none is listed).

        Raises
        ------
        DatasetError
            No manifest, or a part that ``listed`` or ``read_part`` refuses.
        """
        manifest = self.read_manifest() if manifest is None else manifest
        entries = self.listed(manifest, split, extras, skip_unrecorded=skip_unrecorded)
        if manifest.get("format") is None and entries:
            log.warning("dataset %s was written before part hashes (its manifest lists none): "
                        "its parts were checked for names, row counts, sample ids and content, "
                        "not against hashes; re-run the same `poppet dataset` command to "
                        "record them", self.name)
        space = self.space(manifest) if entries else None
        frames = [self.read_part(manifest, e, space) for e in entries]
        if not frames:
            return pd.DataFrame()
        return pd.concat(frames, ignore_index=True)


def table_bytes(df: pd.DataFrame) -> bytes:
    """A frame as Parquet bytes, with the units in the schema metadata.

    Parameters
    ----------
    df : pandas.DataFrame
        The rows (its index is dropped); its ``valve`` column picks the units (default: the
        poppet's).

    Returns
    -------
    bytes
        The Parquet file; the schema metadata's ``units`` holds column -> unit as JSON.

    Examples
    --------
    >>> import io, json
    >>> import pandas as pd
    >>> import pyarrow.parquet as pq
    >>> from data_gen.store import table_bytes
    >>> data = table_bytes(pd.DataFrame({"flow_lpm": [7.0]}))
    >>> json.loads(pq.read_schema(io.BytesIO(data)).metadata[b"units"])
    {'flow_lpm': 'L/min'}
    """
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    valve = str(df["valve"].iloc[0]) if "valve" in df.columns and len(df) else "poppet"
    meta[b"units"] = json.dumps(units_for(df.columns, valve)).encode()
    table = table.replace_schema_metadata(meta)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def entries(value) -> list[dict]:
    """The well-formed entries of a manifest list (a dict with a str `file` each).

    Parameters
    ----------
    value : object
        A manifest value, a list of entries if well formed.

    Returns
    -------
    list of dict
        Its entries that are dicts with a str ``file``; empty when `value` is not a list.

    Examples
    --------
    >>> from data_gen.store import entries
    >>> entries([{"file": "train-00000.parquet"}, {"file": 3}, "x"])
    [{'file': 'train-00000.parquet'}]
    """
    if not isinstance(value, list):
        return []
    return [e for e in value if isinstance(e, dict) and isinstance(e.get("file"), str)]


def others(value, file: str) -> list[dict]:
    """The well-formed entries of a manifest list except those of one file.

    Parameters
    ----------
    value : object
        A manifest value (see ``entries``).
    file : str
        The file name to leave out.

    Returns
    -------
    list of dict
        ``entries(value)`` without `file`'s.

    Examples
    --------
    >>> from data_gen.store import others
    >>> others([{"file": "a"}, {"file": "b"}], "a")
    [{'file': 'b'}]
    """
    return [e for e in entries(value) if e["file"] != file]


def settle_pending(store: DatasetStore) -> None:
    """Finish the extra-part writes a killed writer announced (called under the lock).

    A pending part whose file is there with the announced hash is listed; any other is
    forgotten. A damaged manifest is left alone.

    Parameters
    ----------
    store : DatasetStore
        The dataset, its lock held.
    """
    try:
        manifest = store.read_manifest() if store.exists() else {}
    except DatasetError:
        return  # a damaged manifest is reported by whoever reads it
    pending = entries(manifest.get("pending_parts"))
    if not pending:
        return
    for e in pending:
        path = store.parts / str(e.get("file"))
        if path.is_file() and sha256_of(path) == e.get("sha256"):
            manifest["extra_parts"] = [*others(manifest.get("extra_parts"), path.name),
                                       {**e, "source": None}]
            count_rows(manifest, e.get("split", "train"))
            log.info("dataset %s: %s, written by a writer that died, is now listed",
                     store.name, path.name)
        elif path.exists():
            log.warning("dataset %s: %s does not match the hash its writer announced; it "
                        "stays unlisted (and refused)", store.name, path.name)
    manifest["pending_parts"] = []
    store.write_manifest(manifest)


def count_rows(manifest: dict, split: str) -> None:
    """Set ``manifest["rows"][split]`` to the rows its listed parts hold (in place; a
    manifest older than the current format keeps its count).

    Parameters
    ----------
    manifest : dict
        The manifest, changed in place.
    split : {"train", "holdout"}
        The split to count.
    """
    rows = manifest.setdefault("rows", {})
    if manifest.get("format") == MANIFEST_FORMAT:
        rows[split] = sum(int(e.get("rows", 0)) for key in ("parts", "extra_parts")
                          for e in entries(manifest.get(key)) if e.get("split") == split)


__all__ = ["MANIFEST_FORMAT", "DatasetError", "DatasetConflict", "RECOMPUTE", "NOT_OURS",
           "DatasetStore", "table_bytes", "entries", "others", "settle_pending", "count_rows"]
