"""Dataset generation: sample, split into chunks, evaluate chunks in-process or on Dask, write
one Parquet part per chunk, resume what is missing."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import time
from collections import Counter
from pathlib import Path

import pandas as pd

from data_gen.config import SimulationConfig
from data_gen.sampling import sample_designs
from data_gen.store import (
    SPLITS,
    DatasetConflict,
    DatasetError,
    DatasetStore,
    entries,
)
from data_gen.valve_schema import units_for
from data_gen.verify import REQUIRED_COLUMNS  # noqa: F401  (re-exported)
from rom.artifacts import artifacts_origin, code_version
from rom.config.loader import Config
from rom.console import Progress
from rom.design import DESIGN_COLUMNS
from rom.evaluation import evaluate

log = logging.getLogger(__name__)


def fingerprint(cfg: Config) -> str:
    """What decides the rows: sizes, seeds, chunking, space and simulation settings.

    Parameters
    ----------
    cfg : Config
        The loaded config (``rom.config.load_config``).

    Returns
    -------
    str
        16 hex digits of the sha256 of those settings (and of the valve type, if not the
        poppet); a resumed run must have the same.

    Examples
    --------
    >>> from rom.config import load_config
    >>> from data_gen.generate import fingerprint
    >>> a = fingerprint(load_config(overrides=["dataset.n=40"]))
    >>> b = fingerprint(load_config(overrides=["dataset.n=40", "dataset.name=other"]))
    >>> len(a), a == b
    (16, True)
    """
    ds = cfg.dataset
    key = {"n": ds.n, "holdout_fraction": ds.holdout_fraction, "seed": ds.seed,
           "holdout_seed": ds.holdout_seed, "chunk_size": ds.chunk_size,
           "space": cfg.space.to_dict(), "simulation": cfg.simulation.to_dict()}
    if ds.valve != "poppet":  # the poppet's fingerprints stay those of datasets before types
        key["valve"] = ds.valve
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


def plan(cfg: Config) -> dict[str, pd.DataFrame]:
    """All samples of both splits, drawn up front (a resumed run draws the same ones).

    Parameters
    ----------
    cfg : Config
        The loaded config: its [dataset] sizes and seeds, and its [space].

    Returns
    -------
    dict of str to pandas.DataFrame
        "train" (n designs) and "holdout" (round(n * holdout_fraction) designs), each as
        ``data_gen.sampling.sample_designs`` gives them.

    Examples
    --------
    >>> from rom.config import load_config
    >>> from data_gen.generate import plan
    >>> frames = plan(load_config(overrides=["dataset.n=8"]))
    >>> len(frames["train"]), len(frames["holdout"]), frames["holdout"]["sample_id"][0]
    (8, 2, 'holdout-1000-000000')
    """
    ds = cfg.dataset
    n_hold = int(round(ds.n * ds.holdout_fraction))
    return {"train": sample_designs(cfg.space, ds.n, ds.seed, "train"),
            "holdout": sample_designs(cfg.space, n_hold, ds.holdout_seed, "holdout")}


def _worker_threads() -> int | None:
    """Threads of the Dask worker running this task; None in-process (every core)."""
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        return None


def simulate_rows(frame: pd.DataFrame, sim: SimulationConfig,
                  solver_options: dict | None = None, valve: str = "poppet") -> pd.DataFrame:
    """Dataset rows of designs `frame` (a sample_id column and the design columns): sample_id,
    the design columns and every output, with the simulation settings of `sim`; designs of
    another valve type than the poppet go to that type's evaluate (t_end_s and method).

    Parameters
    ----------
    frame : pandas.DataFrame
        A ``sample_id`` column and the valve type's design columns.
    sim : SimulationConfig
        The [simulation] settings.
    solver_options : dict, optional
        Passed to ``rom.evaluate`` (the poppet's only).
    valve : str
        The valve type (``rom.valves``).

    Returns
    -------
    pandas.DataFrame
        ``sample_id``, the design columns and every output, one row per design, on a fresh
        index; a failed design carries its status and NaN outputs.

    Examples
    --------
    >>> from rom.config import load_config
    >>> from data_gen.generate import plan, simulate_rows
    >>> cfg = load_config(overrides=["dataset.n=4"])
    >>> rows = simulate_rows(plan(cfg)["train"], cfg.simulation)  # doctest: +SKIP
    >>> rows["status"].tolist()  # doctest: +SKIP
    ['ok', 'ok', 'ok', 'ok']
    """
    if valve != "poppet":
        from rom.valves import valve_type

        vt = valve_type(valve)
        out = vt.evaluate(frame[list(vt.design_columns)], method=sim.method,
                          t_end_s=sim.t_end_s)
    else:
        out = evaluate(frame[list(DESIGN_COLUMNS)], method=sim.method, t_end_s=sim.t_end_s,
                       free_run_s=sim.free_run_s, solver_options=solver_options)
    out.insert(0, "sample_id", frame["sample_id"].to_numpy())
    return out.reset_index(drop=True)


def evaluate_chunk(frame: pd.DataFrame, sim: SimulationConfig,
                   valve: str = "poppet") -> pd.DataFrame:
    """One task: the physics for a chunk of designs (runs on a worker; no file access).
    On a Dask worker the compiled integrator uses the worker's threads, not every core.

    Parameters
    ----------
    frame : pandas.DataFrame
        A ``sample_id`` column and the design columns.
    sim : SimulationConfig
        The [simulation] settings.
    valve : str
        The valve type (``rom.valves``).

    Returns
    -------
    pandas.DataFrame
        ``simulate_rows``'s rows with ``eval_seconds``, the wall time per design [s].

    Examples
    --------
    >>> from rom.config import load_config
    >>> from data_gen.generate import evaluate_chunk, plan
    >>> cfg = load_config(overrides=["dataset.n=4"])
    >>> evaluate_chunk(plan(cfg)["train"], cfg.simulation).columns[-1]  # doctest: +SKIP
    'eval_seconds'
    """
    t0 = time.perf_counter()
    threads = _worker_threads()
    options = {"threads": threads} if sim.method == "fast" and threads else None
    out = simulate_rows(frame, sim, options, valve)
    out["eval_seconds"] = (time.perf_counter() - t0) / max(len(frame), 1)
    return out


# Designs per task: a chunk (one stored Parquet part) is computed as blocks of this many, so
# progress moves every second or two and a cluster balances its load; rows do not depend on it.
BLOCK_SIZE = 50


def blocks(frame: pd.DataFrame, size: int = BLOCK_SIZE) -> list[pd.DataFrame]:
    """A frame cut into consecutive blocks of rows (the tasks of a chunk).

    Parameters
    ----------
    frame : pandas.DataFrame
        The rows.
    size : int
        Rows per block; the last may be shorter.

    Returns
    -------
    list of pandas.DataFrame
        The blocks, in order, on the frame's index.

    Examples
    --------
    >>> import pandas as pd
    >>> from data_gen.generate import blocks
    >>> [len(b) for b in blocks(pd.DataFrame({"flow_lpm": range(7)}), 3)]
    [3, 3, 1]
    """
    return [frame.iloc[s:s + size] for s in range(0, len(frame), size)]


def _chunks(frames: dict[str, pd.DataFrame], size: int):
    for split in SPLITS:
        df = frames[split]
        for i, start in enumerate(range(0, len(df), size)):
            yield split, i, df.iloc[start:start + size].reset_index(drop=True)


class _Executor:
    """In-process, or Dask distributed (an existing scheduler, or a LocalCluster)."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.client = self.cluster = None
        ds = cfg.dataset
        if ds.in_process:
            return
        from dask.distributed import Client, LocalCluster

        from rom.console import quiet_noisy_loggers

        quiet_noisy_loggers()  # distributed's import set its loggers to INFO

        if ds.scheduler:
            log.info("connecting to Dask scheduler %s", ds.scheduler)
            try:
                self.client = Client(ds.scheduler, timeout="30s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise DatasetError(f"cannot reach the Dask scheduler dataset.scheduler="
                                   f"{ds.scheduler!r} ({type(exc).__name__}: {exc}); start it "
                                   "(`dask scheduler`), or leave scheduler empty for a local "
                                   "cluster; nothing was computed") from None
        else:
            workers = ds.workers or os.cpu_count() or 1
            log.info("starting a LocalCluster with %d worker processes", workers)
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                        processes=True, dashboard_address=None)
            self.client = Client(self.cluster)

    def run(self, tasks):
        """Yield (split, chunk, block, blocks in the chunk, result frame) as blocks finish."""
        sim, valve = self.cfg.simulation, self.cfg.dataset.valve
        if self.client is None:
            for split, i, frame in tasks:
                pieces = blocks(frame)
                for b, block in enumerate(pieces):
                    yield split, i, b, len(pieces), evaluate_chunk(block, sim, valve)
            return
        from dask.distributed import as_completed

        futures = {}
        for split, i, frame in tasks:
            pieces = blocks(frame)
            for b, block in enumerate(pieces):
                fut = self.client.submit(evaluate_chunk, block, sim, valve, pure=False,
                                         key=f"block-{split}-{i}-{b}-{time.time_ns()}")
                futures[fut] = (split, i, b, len(pieces))
        for fut in as_completed(futures):
            yield *futures.pop(fut), fut.result()

    def close(self):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def warm_kernels(cfg: Config) -> float:
    """Compile the simulation kernels once, here, before the workers start: they then load
    them from numba's cache instead of each compiling them at once (and the progress bar's
    first estimate is not the compilation's). Returns the seconds it took.

    Parameters
    ----------
    cfg : Config
        The loaded config: its [simulation] method and [dataset] valve.

    Returns
    -------
    float
        Wall time [s]; 0.0 for the reference method (nothing to compile).

    Examples
    --------
    >>> from rom.config import load_config
    >>> from data_gen.generate import warm_kernels
    >>> warm_kernels(load_config(overrides=['simulation.method="reference"']))
    0.0
    >>> warm_kernels(load_config())  # doctest: +SKIP
    1.2...
    """
    if cfg.simulation.method != "fast":
        return 0.0
    from rom.design import Design
    from rom.valves import valve_type

    t = time.perf_counter()
    log.info("preparing the simulation kernels (compiled on the first run after an install, "
             "about 30 s; loaded from numba's cache afterwards)")
    if cfg.dataset.valve == "poppet":
        evaluate([Design()], t_end_s=0.02, free_run_s=0.02)
    else:
        vt = valve_type(cfg.dataset.valve)
        vt.evaluate([vt.design()], t_end_s=0.02)
    wall = time.perf_counter() - t
    log.info("simulation kernels ready in %.1f s", wall)
    return wall


def generate(cfg: Config, overwrite: bool = False, progress: bool | None = None,
             root: Path | None = None, drop_extras: bool = False) -> dict:
    """Create or resume the dataset of `cfg`; returns the final manifest.

    overwrite: replace the dataset of that name (only a folder whose manifest names it); it
    logs (a warning) what it deletes and records that in the manifest's `overwrite`. The extra
    parts (search verifications, nightly rounds) are kept and carried into the new dataset
    unless drop_extras; an extra part that does not fit the new dataset (its [space], the
    checks of data_gen.verify) refuses the overwrite before anything is deleted.

    One writer per dataset: a second run on the same name is refused (`LockedError`, naming
    the holder) while the first runs; temporary files of a writer that died are removed.

    Parameters
    ----------
    cfg : Config
        The loaded config: [dataset], [simulation] and [space].
    overwrite : bool
        Replace the dataset of that name (see above).
    progress : bool, optional
        Show the progress bar; None decides by whether stderr is a terminal.
    root : path-like, optional
        The folder that holds the datasets; None is ``$ARTIFACTS_DIR/datasets``.
    drop_extras : bool
        With `overwrite`, delete the extra parts too.

    Returns
    -------
    dict
        The manifest: name, valve, fingerprint, complete, config, seeds, planned,
        chunk_size, parts and extra_parts (with their sha256), rows, counts_by_status,
        stable_fraction, schema (column -> unit), last_run.

    Raises
    ------
    LockedError
        Another writer holds the dataset.
    DatasetConflict
        A dataset of that name made with another config (without `overwrite`), or an
        overwrite refused (not a dataset, another name, extra parts that do not fit).
    DatasetError
        A part on disk that does not belong, an unreachable Dask scheduler.

    Examples
    --------
    >>> import tempfile
    >>> from rom.config import load_config
    >>> from data_gen.generate import generate
    >>> cfg = load_config(overrides=["dataset.n=4", "dataset.in_process=true"])
    >>> with tempfile.TemporaryDirectory() as tmp:  # doctest: +SKIP
    ...     manifest = generate(cfg, root=tmp, progress=False)
    ...     manifest["complete"], manifest["rows"]
    (True, {'train': 4, 'holdout': 1})
    """
    store = DatasetStore(cfg.dataset.name, root)
    with store.writing():
        fresh = _remove_dataset(store, cfg, drop_extras) if overwrite else None
        return _generate_locked(cfg, store, progress, fresh)


def _remove_dataset(store: DatasetStore, cfg: Config, drop_extras: bool) -> dict | None:
    """--overwrite: delete the folder's contents only if it is this dataset (its manifest
    names it), keeping its extra parts unless drop_extras; returns the start of the new
    manifest (the kept extra parts, what was deleted), None when there was nothing."""
    if not store.path.exists():
        return None
    if not store.exists():
        raise DatasetConflict(f"--overwrite refused: {store.path} has no manifest.json, so it is "
                              "not a dataset; nothing was deleted (remove it by hand if you "
                              "mean to)")
    old = store.read_manifest()
    if old.get("name") != store.name:
        raise DatasetConflict(f"--overwrite refused: {store.manifest_path} does not name dataset "
                              f"{store.name!r}; nothing was deleted")
    extras = [e for e in entries(old.get("extra_parts")) if (store.parts / e["file"]).is_file()]
    kept, problems = [], []
    if extras and not drop_extras:
        space = store.space({"config": {"space": cfg.space.to_dict()},
                             "valve": cfg.dataset.valve})
        for e in extras:
            try:
                store.read_part(old, {**e, "extra": True}, space)
                kept.append({**e, "sha256": store.file_sha256(e["file"])})
            except DatasetError as exc:
                problems.append(str(exc))
    if problems:
        raise DatasetConflict(
            f"--overwrite refused: {len(problems)} of the {len(extras)} extra parts of dataset "
            f"{store.name!r} (search verifications, nightly rounds) do not fit the new "
            f"dataset, so they cannot be kept: {problems[0]}. Pass drop_extras=True "
            "(--drop-extras) to delete them too, or --name NEW to keep both; nothing was "
            "deleted")
    keep = {e["file"] for e in kept}
    gone = [f for f in store.part_files() if f not in keep]
    dropped = [e for e in extras if e["file"] not in keep]
    rows = sum(store.file_rows(f) for f in gone)
    log.warning("--overwrite of dataset %r at %s: deleting manifest.json and %d part file(s) "
                "(%d rows)%s; %s", store.name, store.path, len(gone), rows,
                f", {len(dropped)} of them extra parts ("
                f"{sum(int(e.get('rows', 0)) for e in dropped)} verified rows: "
                f"{', '.join(e['file'] for e in dropped)})" if dropped else "",
                f"keeping {len(kept)} extra part(s) ({sum(int(e['rows']) for e in kept)} rows: "
                f"{', '.join(sorted(keep))}; drop_extras=True deletes them too)"
                if kept else "no extra parts to keep")
    for f in gone:
        (store.parts / f).unlink()
    for p in store.path.iterdir():  # anything else in the folder but the manifest and parts/
        if p.name not in ("manifest.json", "parts"):
            shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
    info = {"time": time.time(), "deleted_part_files": len(gone), "deleted_rows": rows,
            "deleted_extra_parts": [e["file"] for e in dropped],
            "kept_extra_parts": sorted(keep)}
    return {"extra_parts": kept, "overwrite": info}


def _generate_locked(cfg: Config, store: DatasetStore, progress: bool | None,
                     fresh: dict | None = None) -> dict:
    """fresh: the start of a new manifest after --overwrite (its old one is ignored)."""
    fp = fingerprint(cfg)
    old = fresh or (store.read_manifest() if store.exists() else None)
    if fresh is None and old is not None and old.get("fingerprint") != fp:
        raise DatasetConflict(
            f"dataset {cfg.dataset.name!r} at {store.path} was made with a different "
            f"config or seed (fingerprint {old.get('fingerprint')} != {fp}); pass "
            "--overwrite to replace it, or --name NEW (dataset.name) to keep both")
    frames = plan(cfg)
    manifest = {
        "name": cfg.dataset.name, "valve": cfg.dataset.valve, "fingerprint": fp, "complete": False,
        "config": cfg.to_dict(), "seeds": {"train": cfg.dataset.seed,
                                           "holdout": cfg.dataset.holdout_seed},
        "planned": {s: len(frames[s]) for s in SPLITS}, "chunk_size": cfg.dataset.chunk_size,
        "code_version": code_version(),
        "created": old.get("created", time.time()) if old else time.time(),
    }
    if old and old.get("overwrite"):
        manifest["overwrite"] = old["overwrite"]
    store.record_parts(old, manifest, frames)  # what is on disk, checked; anything else: refused
    store.write_manifest(manifest)
    todo = [(s, i, f) for s, i, f in _chunks(frames, cfg.dataset.chunk_size)
            if i not in store.done_chunks(s)]
    n_todo = sum(len(f) for _, _, f in todo)
    log.info("dataset %s: %d of %d designs to compute in %d chunks", cfg.dataset.name, n_todo,
             sum(manifest["planned"].values()), len(todo))
    t0 = time.perf_counter()
    if todo:
        warm_kernels(cfg)
        ex = _Executor(cfg)
        parts: dict[tuple[str, int], dict[int, pd.DataFrame]] = {}
        bar = Progress(n_todo, f"dataset {cfg.dataset.name}", "designs", enabled=progress)
        stored = 0
        try:
            for split, i, b, n_blocks, result in ex.run(todo):
                got = parts.setdefault((split, i), {})
                got[b] = result
                if len(got) == n_blocks:  # the chunk is whole: store it (resumable unit)
                    chunk = pd.concat([got[k] for k in range(n_blocks)], ignore_index=True)
                    store.write_part(split, i, chunk)
                    del parts[(split, i)]
                    stored += 1
                bar.update(len(result), f"{stored}/{len(todo)} chunks stored")
        finally:
            bar.close()
            ex.close()
    wall = time.perf_counter() - t0
    return finish_manifest(store, manifest, n_todo, wall, frames)


def finish_manifest(store: DatasetStore, manifest: dict, n_computed: int, wall: float,
                    frames: dict[str, pd.DataFrame]) -> dict:
    """Record the chunks this run wrote (checked against the plan `frames`) and the counts.

    Parameters
    ----------
    store : DatasetStore
        The dataset, its lock held.
    manifest : dict
        The run's manifest, updated in place and written.
    n_computed : int
        Designs this run computed.
    wall : float
        This run's wall time [s].
    frames : dict of str to pandas.DataFrame
        The plan (``plan``).

    Returns
    -------
    dict
        The manifest, with complete, rows, counts_by_status, stable_fraction, schema and
        last_run.

    Raises
    ------
    DatasetError
        A part that does not match the plan or fails the checks.

    Examples
    --------
    ``generate`` calls it at the end of a run:

    >>> manifest = finish_manifest(store, manifest, 4, 2.0, frames)  # doctest: +SKIP
    """
    store.record_parts(manifest, manifest, frames)
    counts, stable, rows, planned_rows = {}, {}, {}, {}
    columns = []
    for split in SPLITS:
        df = store.read_split(split, manifest=manifest)
        rows[split] = len(df)
        planned_rows[split] = sum(e["rows"] for e in manifest["parts"] if e["split"] == split)
        if len(df):
            columns = list(df.columns)
            counts[split] = dict(Counter(df["status"]))
            ok = df["status"] == "ok"
            stable[split] = float((df.loc[ok, "stability_margin"] > 0).mean()) if ok.any() else 0
    manifest.update({
        "complete": all(planned_rows.get(s, 0) == manifest["planned"][s] for s in SPLITS),
        "rows": rows, "counts_by_status": counts, "stable_fraction": stable,
        "schema": units_for(columns, manifest.get("valve", "poppet")),
        "last_run": {"designs_computed": n_computed, "wall_s": round(wall, 2),
                     "designs_per_s": round(n_computed / wall, 2) if wall > 0 else None,
                     "finished": time.time()},
    })
    store.write_manifest(manifest)
    return manifest


def load_dataset(name: str = "default", split: str = "train", root: Path | None = None,
                 allow_incomplete: bool = False) -> pd.DataFrame:
    """Read a dataset split, checked: only the parts its manifest lists, each against its
    sha256 and row count, its columns and dtypes, design values that are valid designs inside
    the recorded [space], finite outputs in ok rows (data_gen.store, data_gen.verify); a file
    the manifest does not list refuses the load. Anything wrong is a DatasetError naming the
    part and the problem. allow_incomplete: an unfinished dataset reads the parts recorded.

    Parameters
    ----------
    name : str
        The dataset's name.
    split : {"train", "holdout"}
        The split.
    root : path-like, optional
        The folder that holds the datasets; None is ``$ARTIFACTS_DIR/datasets``.
    allow_incomplete : bool
        Read an unfinished dataset's recorded parts instead of refusing it.

    Returns
    -------
    pandas.DataFrame
        ``sample_id``, the design columns, the outputs, ``status``, ``message`` and
        ``eval_seconds`` (NaN in extra parts); one row per design.

    Raises
    ------
    InvalidOptionError
        A split that is not "train" or "holdout".
    DatasetError
        No such dataset, a damaged or unlisted part, missing rows (an interrupted run, without
        `allow_incomplete`), duplicated sample ids.

    Examples
    --------
    >>> import tempfile
    >>> from data_gen.generate import load_dataset
    >>> from data_gen.store import DatasetError
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     try:
    ...         load_dataset("demo", root=tmp)
    ...     except DatasetError as exc:
    ...         print(str(exc)[:17])
    no dataset 'demo'
    >>> df = load_dataset("default", split="holdout")  # doctest: +SKIP
    """
    if split not in SPLITS:
        from rom.errors import InvalidOptionError

        raise InvalidOptionError(f"split={split!r} must be one of {SPLITS}")
    store = DatasetStore(name, root)
    if not store.path.exists():
        where = f"root {root}" if root else artifacts_origin()
        raise DatasetError(f"no dataset {name!r}: looked for {store.path} ({where}); run "
                           "`poppet dataset` (`make dataset`) first")
    manifest = store.read_manifest()
    planned = manifest.get("planned")
    planned = planned.get(split) if isinstance(planned, dict) else None
    if not isinstance(planned, int) or isinstance(planned, bool) or planned < 0:
        raise DatasetError(f"{store.manifest_path} has no planned count for split {split!r} "
                           f"(got {planned!r})")
    df = store.read_split(split, manifest=manifest, skip_unrecorded=allow_incomplete)
    extra = sum(int(p.get("rows", 0)) for p in manifest.get("extra_parts") or []
                if isinstance(p, dict) and p.get("split") == split)
    if not allow_incomplete and len(df) < planned + extra:
        raise DatasetError(f"dataset {name!r} split {split!r} has {len(df)} rows of the "
                           f"{planned + extra} its manifest plans: an interrupted run; re-run "
                           "the same `make dataset` command to finish it")
    if df.empty:
        return pd.DataFrame(columns=list(REQUIRED_COLUMNS))
    dup = df["sample_id"].duplicated()
    if dup.any():
        raise DatasetError(f"dataset {name!r} split {split!r} has duplicated sample_id "
                           f"{df['sample_id'][dup].iloc[0]!r}")
    return df


__all__ = ["fingerprint", "plan", "simulate_rows", "evaluate_chunk", "BLOCK_SIZE", "blocks",
           "warm_kernels", "generate", "finish_manifest", "load_dataset"]
