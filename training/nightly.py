"""`make nightly`: one retraining round. Grow the training data where the champion is least sure
(active learning), train a challenger on all of it, compare both on the frozen holdout, promote
only when no gate regresses, record the decision, report.

Every step leaves a record in models/<name>/nightly/round-<k>/state.json, so a round killed at
any point is finished by the next run; the champion pointer changes only in the last step, by
an atomic replace. A lock (flock, released by the kernel when the process dies) refuses a
second concurrent round."""

from __future__ import annotations

import json
import logging
import os
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd

from data_gen.extras import register_extra, write_extra_part
from data_gen.generate import blocks, load_dataset, simulate_rows
from data_gen.sampling import sample_designs
from data_gen.store import DatasetStore
from rom.artifacts import read_json, remove_stale_temps, write_json_atomic, writer_lock
from rom.config.loader import Config
from rom.console import Progress
from rom.design import DESIGN_COLUMNS
from rom.errors import ConfigError, LockedError, RegistryError
from rom.schema import OUTPUT_COLUMNS
from rom.surrogate.registry import load_version, model_dir, read_champion
from training.acquisition import select_designs
from training.config import NightlyConfig, metric_direction, nightly_config, training_config
from training.registry import dataset_hash, promote, register
from training.spectrum_fit import fit_spectrum, has_spectrum_columns
from training.train import evaluate_surrogate, fit_student, fit_surrogate

log = logging.getLogger(__name__)


class NightlyLocked(LockedError):
    """Another nightly round holds the lock."""


def metric_value(metrics: dict, key: str) -> float:
    """The metric, or NaN when the model does not predict that target.

    Parameters
    ----------
    metrics : dict
        Holdout metrics: target -> {metric: value} (``training.scoring.surrogate_metrics``).
    key : str
        ``"<target>.<metric>"``.

    Returns
    -------
    float
        The value, NaN when absent.

    Examples
    --------
    >>> from training.nightly import metric_value
    >>> metrics = {"stable": {"accuracy": 0.95}}
    >>> metric_value(metrics, "stable.accuracy"), metric_value(metrics, "freq_hz.r2")
    (0.95, nan)
    """
    target, _, metric = key.partition(".")
    value = metrics.get(target, {}).get(metric)
    return float("nan") if value is None else float(value)


def decide(champion: dict, challenger: dict, nc: NightlyConfig) -> dict:
    """Promote only if no gated metric regresses beyond its tolerance and the main metric does
    not get worse (holdout metrics of both).

    A gated metric that neither model has is passed over.

    Parameters
    ----------
    champion, challenger : dict
        Holdout metrics of each: target -> {metric: value}.
    nc : NightlyConfig
        The [nightly] tolerances and main metric.

    Returns
    -------
    dict
        ``promote`` (bool), ``checks`` (per metric: metric, champion, challenger, tolerance,
        passed; the main metric's with ``main``) and ``reason``.

    Raises
    ------
    ConfigError
        A metric key that ``metric_direction`` refuses.

    Examples
    --------
    >>> from training.config import NightlyConfig
    >>> from training.nightly import decide
    >>> nc = NightlyConfig.parse({"tolerances": {"stable.accuracy": 0.005}})
    >>> champion = {"stable": {"accuracy": 0.95}, "oaspl_proxy_db": {"rmse": 1.0}}
    >>> challenger = {"stable": {"accuracy": 0.948}, "oaspl_proxy_db": {"rmse": 1.1}}
    >>> d = decide(champion, challenger, nc)
    >>> d["promote"], d["reason"]
    (False, 'not promoted: oaspl_proxy_db.rmse regressed')
    """
    checks, ok = [], True
    for key, tol in nc.tolerances.items():
        sign = metric_direction(key)
        a, b = metric_value(champion, key), metric_value(challenger, key)
        if not (np.isfinite(a) or np.isfinite(b)):
            continue  # a target neither model predicts
        passed = bool(sign * (b - a) >= -tol)
        ok &= passed
        checks.append({"metric": key, "champion": a, "challenger": b, "tolerance": tol,
                       "passed": passed})
    sign = metric_direction(nc.main_metric)
    a, b = metric_value(champion, nc.main_metric), metric_value(challenger, nc.main_metric)
    main_ok = bool(sign * (b - a) >= 0)
    checks.append({"metric": nc.main_metric, "champion": a, "challenger": b, "tolerance": 0.0,
                   "passed": main_ok, "main": True})
    failed = [c["metric"] for c in checks if not c["passed"]]
    return {"promote": bool(ok and main_ok), "checks": checks,
            "reason": "no gate regressed and the main metric did not get worse" if ok and main_ok
            else f"not promoted: {', '.join(failed)} regressed"}


# ---- bookkeeping --------------------------------------------------------------------------
def nightly_dir(name: str) -> Path:
    """The folder of a model's nightly rounds.

    Parameters
    ----------
    name : str
        The model's registry name.

    Returns
    -------
    pathlib.Path
        ``$ARTIFACTS_DIR/models/<name>/nightly``.

    Raises
    ------
    InvalidNameError
        A name that is not a safe file name.

    Examples
    --------
    >>> from training.nightly import nightly_dir
    >>> nightly_dir("default").parts[-3:]
    ('models', 'default', 'nightly')
    """
    return model_dir(name) / "nightly"


def history_path(name: str) -> Path:
    """The file of a model's nightly decisions, one JSON line per round.

    Parameters
    ----------
    name : str
        The model's registry name.

    Returns
    -------
    pathlib.Path
        ``nightly_dir(name) / "history.jsonl"``.

    Examples
    --------
    >>> from training.nightly import history_path
    >>> history_path("default").name
    'history.jsonl'
    """
    return nightly_dir(name) / "history.jsonl"


def read_history(name: str) -> list[dict]:
    """A model's nightly decisions, oldest first (a damaged line is skipped with a warning).

    Parameters
    ----------
    name : str
        The model's registry name.

    Returns
    -------
    list of dict
        One entry per decided round (``run_round``'s); empty when there is no history.

    Examples
    --------
    >>> from training.nightly import read_history
    >>> read_history("no-such-model")
    []
    """
    path = history_path(name)
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:  # a line cut by a crash mid-append
            log.warning("ignoring a damaged line in %s", path)
    return out


def _append_history(name: str, entry: dict) -> None:
    path = history_path(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        fh.write(json.dumps(entry, default=float) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


@contextmanager
def round_lock(name: str):
    """An exclusive, non-blocking lock on models/<name>/nightly.lock (released by the OS when
    the process dies): a second concurrent round is refused, naming the holder. Whoever gets
    it removes the temporary files a killed round left (round-<k>/.state.json.*.tmp, and any
    .*.tmp of the nightly folder), as the dataset and registry locks do.

    Parameters
    ----------
    name : str
        The model's registry name.

    Returns
    -------
    contextmanager
        Held for the ``with`` block.

    Raises
    ------
    NightlyLocked
        Another round holds the lock.

    Examples
    --------
    >>> with round_lock("default"):  # doctest: +SKIP
    ...     pass
    """
    with writer_lock(model_dir(name) / "nightly.lock", f"nightly retraining of {name!r}",
                     error=NightlyLocked):
        base = nightly_dir(name)
        for folder in [base, *base.glob("round-*")] if base.is_dir() else []:
            remove_stale_temps(folder)
        yield


def _pending_round(name: str) -> tuple[int, dict]:
    """The round to work on: an unfinished one, or the next."""
    base = nightly_dir(name)
    rounds = sorted(int(p.name.split("-")[1]) for p in base.glob("round-*")
                    if p.name.split("-")[1].isdigit()) if base.exists() else []
    for k in rounds:
        state = read_json(base / f"round-{k}" / "state.json") \
            if (base / f"round-{k}" / "state.json").exists() else {"step": "start"}
        if state.get("step") != "done":
            return k, state
    return (rounds[-1] + 1 if rounds else 1), {"step": "start"}


# ---- the round ----------------------------------------------------------------------------
def run_round(cfg: Config, n: int | None = None, progress: bool | None = None,
              _crash_before: str | None = None) -> dict:
    """One nightly round (or the rest of an interrupted one); returns its history entry.

    _crash_before: a step name at which to stop with an exception (tests of interruption).

    Parameters
    ----------
    cfg : Config
        The loaded config: [training] (model_name, dataset), [nightly], [simulation], [space].
    n : int, optional
        New designs this round instead of [nightly] n.
    progress : bool, optional
        Show progress bars; None decides by whether stderr is a terminal.
    _crash_before : str, optional
        "write_part", "train", "decide" or "promote"; raises RuntimeError there (tests only).

    Returns
    -------
    dict
        The round's history entry: round, time, champion, challenger, train_rows, new_rows,
        decision (``decide``'s) and metrics (holdout and new points of both models).

    Raises
    ------
    NightlyLocked
        Another round is running.
    ConfigError
        The model has no champion, or an `n` the [nightly] section refuses.
    DatasetError, RegistryError
        A missing or damaged dataset or model version.

    Examples
    --------
    >>> from rom.config import load_config
    >>> from training.nightly import run_round
    >>> entry = run_round(load_config(), n=200)  # doctest: +SKIP
    >>> entry["decision"]["promote"]  # doctest: +SKIP
    True
    """
    tc = training_config(cfg)
    nc = nightly_config(cfg, n)
    name = tc.model_name
    dataset = tc.dataset or cfg.dataset.name
    with round_lock(name):
        k, state = _pending_round(name)
        folder = nightly_dir(name) / f"round-{k}"
        folder.mkdir(parents=True, exist_ok=True)

        def save(step: str, **info):
            state.update(step=step, **info)
            write_json_atomic(folder / "state.json", state)

        def crash(step: str):
            if _crash_before == step:
                raise RuntimeError(f"simulated crash before {step}")

        if state["step"] == "start":
            pointer = read_champion(name)
            if pointer is None:
                raise ConfigError(f"model {name!r} has no champion: run `make train` first")
            save("select", champion=pointer["version"], started=time.time())
        if state["step"] == "select":
            save("train", new_rows=_select_step(cfg, nc, name, dataset, k, state, progress,
                                                crash))
        if state["step"] == "train":
            crash("train")
            vid, rows = _train_step(cfg, tc, name, dataset, k, state, progress)
            save("decide", challenger=vid, train_rows=rows)
        if state["step"] == "decide":
            crash("decide")
            entry = _decide_step(name, dataset, state, k, nc, tc)
            crash("promote")
            if entry["decision"]["promote"]:
                current = read_champion(name)
                if current is None or current["version"] != state["challenger"]:
                    promote(name, state["challenger"], f"nightly round {k}: "
                            + entry["decision"]["reason"], round=k)
            save("done", finished=time.time())
            write_nightly_report(name)
            return entry
    raise RegistryError(f"round {k} in an unknown state {state}")


def _select_step(cfg, nc, name, dataset, k, state, progress, crash) -> int:
    """Grow the training data: the round's designs simulated into their own part (written
    once: a re-run after a crash finds it), registered in the manifest; returns its rows."""
    store = DatasetStore(dataset)
    tag = f"nightly-{name}-round{k:04d}"
    path = store.extra_part_path("train", tag)
    if not path.exists():  # an earlier attempt may have written it already
        champ, _ = load_version(name, state["champion"])
        new = _grow(champ, cfg, nc, k, progress)
        crash("write_part")
        with store.writing(wait_s=60):
            write_extra_part(store, "train", tag, new)
    with store.writing(wait_s=60):
        register_extra(store, "train", path, "nightly", round=k)
    return int(pd.read_parquet(path, columns=["sample_id"]).shape[0])


def _train_step(cfg, tc, name, dataset, k, state, progress) -> tuple[str, int]:
    """Train the challenger (the champion's variant) on all training rows; register it."""
    champ_man = load_version(name, state["champion"])[1]
    train_df = load_dataset(dataset, "train")
    train_df = train_df[train_df["status"] == "ok"].reset_index(drop=True)
    space = DatasetStore(dataset).read_manifest()["config"]["space"]
    sur = fit_surrogate(champ_man["variant"], train_df, space, tc, progress)
    if tc.spectrum and has_spectrum_columns(train_df):  # the challenger keeps a spectrum model
        sur.spectrum = fit_spectrum(train_df, space, tc, progress)
    student = None
    if champ_man.get("student"):  # the challenger keeps a screening student
        hold = load_dataset(dataset, "holdout")
        student = fit_student(sur, champ_man["variant"], train_df,
                              hold[hold["status"] == "ok"].reset_index(drop=True), space, tc,
                              progress)
    manifest = {"dataset": {"name": dataset, "hash": dataset_hash(dataset),
                            "train_rows": len(train_df)},
                "config": cfg.to_dict(), "seeds": {"training": tc.seed},
                "variant": champ_man["variant"], "student": student,
                "nightly": {"round": k, "parent": state["champion"]}}
    return register(name, sur, manifest), len(train_df)


def _grow(champ, cfg: Config, nc: NightlyConfig, k: int, progress) -> pd.DataFrame:
    """Select and simulate the round's new designs (sample ids nightly-<k>-<i>)."""
    pool = sample_designs(cfg.space, nc.pool, nc.seed + k, f"nightly{k}", optimization=None)
    log.info("round %d: scoring a pool of %d designs with the champion", k, len(pool))
    chosen = select_designs(champ, pool, nc.n, nc.boundary_fraction)
    log.info("round %d: %d of %d pool designs chosen", k, len(chosen), len(pool))
    rows = []
    with Progress(len(chosen), f"nightly round {k}: physics", "designs",
                  enabled=progress) as bar:
        for block in blocks(chosen):
            rows.append(simulate_rows(block, cfg.simulation))
            bar.update(len(block))
    return pd.concat(rows, ignore_index=True)[["sample_id", *DESIGN_COLUMNS, *OUTPUT_COLUMNS]]


def _decide_step(name, dataset, state, k, nc, tc) -> dict:
    done = [h for h in read_history(name) if h.get("round") == k]
    if done:  # the decision was recorded before a crash; finish from it
        return done[-1]
    hold = load_dataset(dataset, "holdout")
    hold = hold[hold["status"] == "ok"].reset_index(drop=True)
    new = DatasetStore(dataset).read_split("train")
    new = new[new["sample_id"].str.startswith(f"nightly{k}-") & (new["status"] == "ok")]
    new = new.reset_index(drop=True)
    out = {}
    for role in ("champion", "challenger"):
        sur, _ = load_version(name, state[role])
        m_hold, _ = evaluate_surrogate(sur, hold, tc)
        m_new = evaluate_surrogate(sur, new, tc)[0] if len(new) > 5 else None
        out[role] = {"version": state[role], "holdout": m_hold, "new_points": m_new}
    decision = decide(out["champion"]["holdout"], out["challenger"]["holdout"], nc)
    entry = {"round": k, "time": time.time(), "champion": state["champion"],
             "challenger": state["challenger"], "train_rows": state.get("train_rows"),
             "new_rows": state.get("new_rows"), "decision": decision,
             "metrics": out}
    _append_history(name, entry)
    return entry


def write_nightly_report(name: str) -> Path:
    """Write the nightly report of a model: the last decision's checks and every round's
    holdout metrics (report.md, and rounds.png when there are rounds).

    Parameters
    ----------
    name : str
        The model's registry name.

    Returns
    -------
    pathlib.Path
        ``nightly_dir(name) / "report.md"``.

    Examples
    --------
    >>> from training.nightly import write_nightly_report
    >>> write_nightly_report("default").name  # doctest: +SKIP
    'report.md'
    """
    from rom.console import markdown_table
    from training.plots import nightly_rounds

    hist = read_history(name)
    base = nightly_dir(name)
    rows = []
    for h in hist:
        ch, cl = h["metrics"]["champion"]["holdout"], h["metrics"]["challenger"]["holdout"]
        rows.append({"round": h["round"], "train rows": h.get("train_rows"),
                     "promoted": h["decision"]["promote"],
                     "champion margin RMSE |m|<0.1": ch["stability_margin"]["band_rmse"],
                     "challenger margin RMSE |m|<0.1": cl["stability_margin"]["band_rmse"],
                     "champion stable acc": ch["stable"]["accuracy"],
                     "challenger stable acc": cl["stable"]["accuracy"],
                     "champion OASPL RMSE": ch.get("oaspl_proxy_db", {}).get("rmse"),
                     "challenger OASPL RMSE": cl.get("oaspl_proxy_db", {}).get("rmse")})
    df = pd.DataFrame(rows)
    if len(df):
        nightly_rounds(df, base / "rounds.png")
    last = hist[-1] if hist else None
    lines = [f"# Nightly retraining: model `{name}`", ""]
    if last:
        lines += [f"Round {last['round']}: {last['decision']['reason']}.", "",
                  markdown_table(pd.DataFrame(last["decision"]["checks"])), ""]
    lines += ["## All rounds (holdout metrics)", "", markdown_table(df) if len(df) else "none",
              ""] + (["![metrics across rounds](rounds.png)", ""] if len(df) else [])
    base.mkdir(parents=True, exist_ok=True)  # a model with no round yet: "none"
    path = base / "report.md"
    path.write_text("\n".join(lines))
    return path


__all__ = ["NightlyLocked", "metric_value", "decide", "nightly_dir", "history_path",
           "read_history", "round_lock", "run_round", "write_nightly_report"]
