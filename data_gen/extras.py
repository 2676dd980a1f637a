"""Extra parts of a dataset (search verifications, nightly rounds): rows outside the planned
hypercube, each its own part, listed in the manifest with its hash. A part is announced before
it is written (`pending_parts`, with its sha256), renamed into place, then listed; whoever next
takes the dataset's lock finishes an announcement a kill interrupted (`settle_pending`: the
file is there with that hash, so it is listed; it is not, so it is forgotten). Rows that do not
belong in the dataset (data_gen.verify) are left out with a warning, never written."""

from __future__ import annotations

import hashlib
import logging
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from data_gen.store import (
    NOT_OURS,
    DatasetError,
    DatasetStore,
    count_rows,
    entries,
    others,
    table_bytes,
)
from data_gen.verify import column_problem, row_problems
from rom.artifacts import atomic_write_bytes, sha256_of

log = logging.getLogger(__name__)


def write_extra_part(store: DatasetStore, split: str, tag: str, df: pd.DataFrame) -> Path | None:
    """Append rows outside the planned hypercube (search verifications, nightly rounds) as
    their own part, listed with its hash; rows whose sample_id the split already holds are
    dropped (a re-run never duplicates), and so are rows that do not belong in this
    dataset (outside its [space], invalid, non-finite ok outputs: a warning says how many
    and why). Returns the part written, or None when nothing was new. Hold `writing()`.

    Parameters
    ----------
    store : DatasetStore
        The dataset, its lock held.
    split : str
        The split; only "train" takes extra rows.
    tag : str
        The part's tag, a safe file name (``parts/<split>-x-<tag>.parquet``); a part of that
        tag already there is not rewritten.
    df : pandas.DataFrame
        Dataset rows (``sample_id``, the design columns, the outputs, ``status``,
        ``message``).

    Returns
    -------
    pathlib.Path or None
        The part written, or None (nothing new, or the tag's part already there).

    Raises
    ------
    DatasetError
        The holdout split, no manifest, or rows without the dataset's columns.
    InvalidNameError
        A tag that is not a safe file name.

    Examples
    --------
    >>> import tempfile
    >>> import pandas as pd
    >>> from data_gen.extras import write_extra_part
    >>> from data_gen.store import DatasetError, DatasetStore
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     try:
    ...         write_extra_part(DatasetStore("demo", root=tmp), "holdout", "r1", pd.DataFrame())
    ...     except DatasetError as exc:
    ...         print(exc)
    the holdout split is frozen: extra rows go to 'train' only
    >>> with store.writing():  # doctest: +SKIP
    ...     path = write_extra_part(store, "train", "round-001", rows)
    """
    if split == "holdout":
        raise DatasetError("the holdout split is frozen: extra rows go to 'train' only")
    path = store.extra_part_path(split, tag)
    if path.exists():
        return None
    manifest = store.read_manifest()
    have = sample_ids(store, manifest, split)
    new = df.loc[~df["sample_id"].isin(have)].reset_index(drop=True)
    problem = column_problem(new, store.space(manifest).schema)
    if problem:
        raise DatasetError(f"rows for {path} do not have the dataset's columns: {problem}")
    why = row_problems(new, store.space(manifest))
    if (why != "").any():
        first = next(w for w in why if w)
        log.warning("dataset %s: %d of %d new rows for %s are left out (they do not belong "
                    "in it); the first: %s", store.name, int((why != "").sum()), len(new),
                    path.name, first)
        new = new.loc[why == ""].reset_index(drop=True)
    if new.empty:
        return None
    data = table_bytes(new)
    entry = {"file": path.name, "split": split, "rows": len(new),
             "sha256": hashlib.sha256(data).hexdigest()}
    manifest["pending_parts"] = [*others(manifest.get("pending_parts"), path.name), entry]
    store.write_manifest(manifest)  # announced: a kill from here on is settled by the lock
    atomic_write_bytes(path, data)
    manifest["pending_parts"] = others(manifest["pending_parts"], path.name)
    manifest["extra_parts"] = [*others(manifest.get("extra_parts"), path.name),
                               {**entry, "source": None}]
    count_rows(manifest, split)
    store.write_manifest(manifest)
    return path


def register_extra(store: DatasetStore, split: str, path: Path, source: str, **info) -> None:
    """Record where an extra part came from (atomic rewrite); idempotent per file. The
    part must be one write_extra_part wrote (listed, or announced with its hash).

    Parameters
    ----------
    store : DatasetStore
        The dataset, its lock held.
    split : str
        The part's split.
    path : path-like
        The part (``write_extra_part``'s result).
    source : str
        Where its rows came from (e.g. "nightly", "search").
    **info
        Further fields of its manifest entry (JSON values).

    Raises
    ------
    DatasetError
        A part that was not written (no new row belonged), or one this dataset's writer did
        not write.

    Examples
    --------
    >>> with store.writing():  # doctest: +SKIP
    ...     path = write_extra_part(store, "train", "round-001", rows)
    ...     if path is not None:
    ...         register_extra(store, "train", path, "nightly", round=1)
    """
    manifest = store.read_manifest()
    name = Path(path).name
    listed = {e.get("file"): e for e in entries(manifest.get("extra_parts"))}
    pending = {e.get("file"): e for e in entries(manifest.get("pending_parts"))}
    if name not in listed and name in pending and Path(path).is_file() \
            and sha256_of(path) == pending[name].get("sha256"):
        listed[name] = pending[name]
        manifest["pending_parts"] = others(manifest.get("pending_parts"), name)
    if name not in listed:
        if not Path(path).exists():
            raise DatasetError(f"{path} was not written (no new row of it belongs in dataset "
                               f"{store.name!r}; see the warning before): nothing to record")
        raise DatasetError(f"{path} was not written by this dataset's writer (its manifest "
                           f"neither lists nor announced it): not recorded; {NOT_OURS}")
    entry = {**listed[name], "split": split, "source": source, **info}
    manifest["extra_parts"] = [*others(manifest.get("extra_parts"), name), entry]
    count_rows(manifest, split)
    store.write_manifest(manifest)


def sample_ids(store: DatasetStore, manifest: dict, split: str) -> set[str]:
    """The sample ids the split's listed parts hold (read without the checks).

    Parameters
    ----------
    store : DatasetStore
        The dataset.
    manifest : dict
        Its manifest.
    split : str
        The split.

    Returns
    -------
    set of str
        The ids; a listed part that is missing adds none.

    Examples
    --------
    >>> import tempfile
    >>> from data_gen.extras import sample_ids
    >>> from data_gen.store import DatasetStore
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     sample_ids(DatasetStore("demo", root=tmp), {}, "train")
    set()
    """
    ids: set[str] = set()
    for e in store.listed(manifest, split, strict=False):
        path = store.parts / e["file"]
        if path.is_file():
            ids.update(pq.read_table(path, columns=["sample_id"]).column(0).to_pylist())
    return ids


__all__ = ["write_extra_part", "register_extra", "sample_ids"]
