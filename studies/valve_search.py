"""The design search of a valve type other than the poppet (rom.valves; the poppet's is
studies.search): Optuna over the type's design fields (role "design") in the trained ranges,
each trial scored by the type's search problem (`search_problem()`: its operating grid, its
installations, its objective and constraints) on the champion surrogate at the worst
installation; the best distinct candidates and the default design are re-verified with the
physics, and the recommendation is the best one the physics passes. [valve_spec] holds each
type's spec (its keys are the type's spec_defaults)."""

from __future__ import annotations

import logging
import math
from typing import Any, ClassVar

import numpy as np
import pandas as pd

from rom.errors import ConfigError, WorkbenchError

log = logging.getLogger(__name__)


class ValveSearchError(WorkbenchError, RuntimeError):
    """A valve-type search that cannot run (no champion of that type) or found nothing."""


class ValveSpecConfig:
    """The spec of each valve type other than the poppet (the poppet's is [spec]): a table
    per type, e.g. [valve_spec.dsrv] set_pressure_mpa = 10; its keys are the type's
    spec_defaults (`poppet config` prints them), the rest keep their defaults.

    Parameters
    ----------
    tables : dict of str to dict of str to float
        {valve type: {spec key: value}}, the values given (`parse` checks them).

    Examples
    --------
    >>> from studies.valve_search import ValveSpecConfig
    >>> spec = ValveSpecConfig.parse({"dsrv": {"set_pressure_mpa": 10}})
    >>> spec.for_valve("dsrv")["set_pressure_mpa"], spec.to_dict()
    (10.0, {'dsrv': {'set_pressure_mpa': 10.0}})
    """

    section: ClassVar[str] = "valve_spec"
    order: ClassVar[int] = 41

    def __init__(self, tables: dict[str, dict[str, float]]):
        self.tables = tables

    @classmethod
    def parse(cls, raw: dict | None) -> ValveSpecConfig:
        """The section from its raw TOML table, checked.

        Parameters
        ----------
        raw : dict or None
            {valve type: {spec key: number}}; None: no tables.

        Returns
        -------
        ValveSpecConfig
            The section, values as floats.

        Raises
        ------
        ConfigError
            A table for the poppet, an unknown valve type or key, a value that is not a table, or
            a value that is not a finite number >= 0.
        """
        from rom.valves import ValveTypeError, valve_type

        tables = {}
        for name, table in (raw or {}).items():
            if name == "poppet":
                raise ConfigError("[valve_spec.poppet]: the poppet's spec is the [spec] section")
            try:
                defaults = valve_type(name).spec_defaults
            except ValveTypeError as exc:
                raise ConfigError(f"[valve_spec] {exc}") from None
            if not isinstance(table, dict):
                raise ConfigError(f"[valve_spec] {name} must be a table of "
                                  f"{sorted(defaults)}, got {table!r}")
            for k, v in table.items():
                if k not in defaults:
                    raise ConfigError(f"[valve_spec.{name}] unknown key {k!r}; valid: "
                                      f"{sorted(defaults)}")
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                        math.isfinite(v) and v >= 0):
                    raise ConfigError(f"[valve_spec.{name}] {k} = {v!r} must be a number "
                                      ">= 0")
            tables[name] = {k: float(v) for k, v in table.items()}
        return cls(tables)

    def for_valve(self, name: str) -> dict[str, float]:
        """A valve type's spec: its spec_defaults with the values given.

        Parameters
        ----------
        name : str
            A registered valve type.

        Returns
        -------
        dict of str to float
            {spec key: value} (``set_pressure_mpa`` in MPa, ``rated_flow_lpm`` in L/min, ...).

        Raises
        ------
        ValveTypeError
            An unknown valve type.
        """
        from rom.valves import valve_type

        return {**valve_type(name).spec_defaults, **self.tables.get(name, {})}

    def to_dict(self) -> dict:
        """The values given, as plain tables (what TOML and JSON hold).

        Returns
        -------
        dict of str to dict of str to float
            {valve type: {spec key: value}}.
        """
        return {k: dict(v) for k, v in self.tables.items()}

    def cross_check(self, cfg) -> None:
        """Check the spec of the config's [dataset] valve type (nothing for the poppet): a
        ``min_flow_lpm`` must lie in (0, rated_flow_lpm).

        Parameters
        ----------
        cfg : Config
            The loaded config.

        Raises
        ------
        ConfigError
            A min_flow_lpm outside (0, rated_flow_lpm).
        """
        valve = cfg.dataset.valve
        if valve == "poppet":
            return
        spec = self.for_valve(valve)
        if "min_flow_lpm" in spec and not 0 < spec["min_flow_lpm"] < spec["rated_flow_lpm"]:
            raise ConfigError(f"[valve_spec.{valve}] min_flow_lpm = {spec['min_flow_lpm']:g} "
                              f"must be in (0, rated_flow_lpm = {spec['rated_flow_lpm']:g})")

    @classmethod
    def documented(cls) -> list[tuple[str, Any, str]]:
        """Every registered valve type but the poppet with its default spec, for the generated
        config text.

        Returns
        -------
        list of (str, dict, str)
            (valve type, its spec_defaults, a one-line description) per type.
        """
        from rom.valves import valve_names, valve_type

        return [(name, dict(valve_type(name).spec_defaults), f"the {name}'s spec")
                for name in valve_names() if name != "poppet"]


def _trial_design(trial, fields, ranges) -> dict[str, float]:
    out = {}
    for k in fields:
        lo, hi = ranges[k]
        out[k] = trial.suggest_float(k, lo, hi, log=lo > 0 and hi / lo > 20)
    return out


def valve_search(cfg, n_trials: int | None = None, name: str = "", progress=None,
                 root=None) -> dict:
    """The search of cfg's [dataset] valve type on its champion model ([training]
    model_name); returns the result dict (recommended design, its verification, the
    default design's, the output folder).

    Runs [search] n_trials Optuna trials on the surrogate, verifies the best three distinct
    feasible candidates with the physics, and writes the files (`write_result`) under
    $ARTIFACTS_DIR/search/<name>/.

    Parameters
    ----------
    cfg : Config
        The loaded config ([dataset] valve, [training] model_name, [search] seed, top_k,
        min_distance, [valve_spec]).
    n_trials : int, optional
        Optuna trials; default [search] n_trials.
    name : str
        The output folder's name; '' is ``search-<valve>-<local time>``.
    progress : bool, optional
        None: a bar on a terminal, progress lines otherwise; False: silent.
    root : pathlib.Path, optional
        The folder holding models/ (the registry); default $ARTIFACTS_DIR.

    Returns
    -------
    dict
        ``valve``, ``spec``, ``trials`` (DataFrame), ``fields``, ``derived``,
        ``default_design``, ``on_bounds``, ``ranges``, ``recommended`` (the design),
        ``trial``, ``verification``, ``default`` (the default design's verification),
        ``folder``, ``model`` and ``candidates`` ((trial, verdict, worst stable-from flow in
        L/min, first failure) per verified candidate).

    Raises
    ------
    RegistryError
        The model has no champion.
    ValveSearchError
        The champion learned another valve type, or no trial met the spec.
    ValveTypeError
        An unknown valve type in [dataset].

    Examples
    --------
    >>> from rom.config import load_config
    >>> from studies.valve_search import valve_search
    >>> cfg = load_config(overrides=["dataset.valve='dsrv'"])  # doctest: +SKIP
    >>> valve_search(cfg, n_trials=50)["verification"]["verdict"]  # doctest: +SKIP
    'PASS'
    """
    import optuna

    from rom.console import Progress
    from rom.surrogate.registry import load_champion
    from rom.valves import valve_type
    from studies.common import output_folder, timestamped

    valve = valve_type(cfg.dataset.valve)
    problem = valve.search_problem()
    sur, manifest = load_champion(cfg.training.model_name, root)
    if sur.features.valve != valve.name:
        raise ValveSearchError(f"model {cfg.training.model_name!r} learned "
                               f"{sur.features.valve!r} designs, not {valve.name!r}")
    spec = cfg.valve_spec.for_valve(valve.name)
    ranges, fixed = dict(sur.features.ranges), dict(sur.features.fixed)
    derived = tuple(getattr(problem, "DERIVED", ()))  # set by problem.derive, not searched
    fields = [k for k in sur.features.design_names if valve.roles[k] == "design"
              and k not in derived]
    nominal = valve.design().to_dict()
    base = {k: fixed.get(k, nominal[k]) for k in nominal}
    for k in sur.features.design_names:  # sampled, not searched: the default design's value
        base[k] = min(max(nominal[k], ranges[k][0]), ranges[k][1])
    installs = problem.installation_grid(ranges, fixed)
    temps = tuple(valve.envelope["fluid_temp_c"])
    columns = list(valve.design_columns)
    n_trials = int(n_trials or cfg.search.n_trials)

    def evaluate_trial(trial) -> float:
        d = {**base, **_trial_design(trial, fields, ranges)}
        if derived:
            d, extra = problem.derive(d, spec, ranges)
            for k, v in extra.items():
                trial.set_constraint(k, v)
            for k in derived:
                trial.set_user_attr(k, d[k])
        pts = problem.grid([d], spec, temps, installs)
        pred = sur.predict(pts[columns].assign(valve=valve.name), warn=False,
                           with_design=False)
        sc = problem.score(pts, pred["p_stable"], pred.get("p_hard", 0.0),
                           pred["x_pp_mm_mean"], pred["accumulation_pct_mean"], spec,
                           d["max_stroke_mm"])
        crack = problem.set_pressure_mpa(d)
        off = 100 * abs(crack - spec["set_pressure_mpa"]) / spec["set_pressure_mpa"]
        trial.set_constraint("accumulation_excess_pct", sc["accumulation_excess_pct"])
        trial.set_constraint("set_pressure_excess_pct", off - spec["set_pressure_pct"])
        for k, v in {**sc, "cracking_pressure_mpa": crack}.items():
            trial.set_user_attr(k, v)
        return sc["objective"]

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=cfg.search.seed, multivariate=True)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    bar = Progress(n_trials, f"{valve.name} search", "trials", enabled=progress)
    for _ in range(n_trials):
        study.optimize(evaluate_trial, n_trials=1)
        bar.update(1)
    bar.close()
    trials = _trials_frame(study)
    picks = _distinct(trials[trials["feasible"]], fields, ranges, cfg.search.top_k,
                      cfg.search.min_distance)
    if not picks:
        raise ValveSearchError(f"none of the {n_trials} trials meets [valve_spec.{valve.name}] "
                               f"(set pressure {spec['set_pressure_mpa']:g} MPa +-"
                               f"{spec['set_pressure_pct']:g} %, accumulation <= "
                               f"{spec['accumulation_max_pct']:g} %); widen the spec or [space]")
    verified = []
    for i in picks[:3]:
        d = valve.design(**{**base, **{k: float(trials.loc[i, k])
                                       for k in (*fields, *derived)}})
        v = problem.verify(d, valve, spec, installs, temps)
        verified.append((i, d, v))
        log.info("candidate trial %d: %s, stable from %.2f L/min (worst installation)",
                 trials.loc[i, "number"], v["verdict"], v["stable_from_worst_lpm"])
    passing = [c for c in verified if c[2]["verdict"] == "PASS"] or verified
    best = min(passing, key=lambda c: (np.nan_to_num(c[2]["stable_from_worst_lpm"], nan=1e9),
                                       c[2]["summary"]["x_pp_max_mm"].max()))
    default = problem.verify(valve.design(**base), valve, spec, installs, temps)
    folder = output_folder("search", name or timestamped(f"search-{valve.name}"), "--name")
    rec = best[1].to_dict()
    edges = {k: "low" if rec[k] <= lo + 0.02 * (hi - lo) else "high"
             for k, (lo, hi) in ((k, ranges[k]) for k in fields)
             if not lo + 0.02 * (hi - lo) < rec[k] < hi - 0.02 * (hi - lo)}
    result = {"valve": valve.name, "spec": spec, "trials": trials,
              "fields": [*fields, *derived], "derived": list(derived),
              "default_design": base, "on_bounds": edges, "ranges": ranges,
              "recommended": best[1], "trial": int(trials.loc[best[0], "number"]),
              "verification": best[2], "default": default, "folder": folder,
              "model": f"{cfg.training.model_name} {manifest.get('version')}",
              "candidates": [(int(trials.loc[i, "number"]), v["verdict"],
                              round(v["stable_from_worst_lpm"], 3),
                              v["failures"][0] if v["failures"] else "")
                             for i, _, v in verified]}
    write_result(result)
    return result


def write_result(r: dict) -> None:
    """recommended.toml, trials.csv, points.csv (the physics of both designs), report.md and
    a plot of the lift swing over the flow range, in r["folder"]."""
    from rom.console import markdown_table

    folder, valve, v, d = r["folder"], r["valve"], r["verification"], r["default"]
    r["recommended"].to_toml(folder / "recommended.toml",
                             note=f"{valve} search: trial {r['trial']}, {v['verdict']}")
    r["trials"].to_csv(folder / "trials.csv", index=False)
    pd.concat([v["table"].assign(design="recommended"), d["table"].assign(design="default")],
              ignore_index=True).to_csv(folder / "points.csv", index=False)
    rec, nom = r["recommended"].to_dict(), d["summary"]
    fields = pd.DataFrame([{"field": k, "default": r["default_design"][k],
                            "recommended": rec[k],
                            "trained range": "[{:g}, {:g}]".format(*r["ranges"][k]),
                            "on a bound": r["on_bounds"].get(k, ""),
                            "how": "derived (the search problem's rule)"
                            if k in r.get("derived", ()) else "searched"}
                           for k in r["fields"]])
    spec = r["spec"]
    cols = ["reservoir_volume_cm3", "fluid_temp_c", "stable_from_lpm", "stable_to_lpm",
            "hopf_lpm", "self_excited_points", "impacts", "hard_excited_points",
            "x_pp_max_mm", "verdict"]
    lines = [f"# {valve} design search", "",
             f"Model {r['model']}; {len(r['trials'])} trials on the surrogate; the "
             "candidates re-verified with the physics (trial, verdict, worst stable-from "
             f"flow [L/min], the first failure): {r['candidates']}.", "",
             f"Spec: set pressure {spec['set_pressure_mpa']:g} MPa +-"
             f"{spec['set_pressure_pct']:g} %, accumulation <= "
             f"{spec['accumulation_max_pct']:g} % at {spec['rated_flow_lpm']:g} L/min; the "
             f"stable range is sought from {spec['min_flow_lpm']:g} L/min to the rated flow, "
             "at every temperature and reservoir volume.", "",
             f"## Recommended (trial {r['trial']}): {v['verdict']}", "",
             f"Set pressure {v['cracking_pressure_mpa']:.3f} MPa, accumulation "
             f"{v['accumulation_pct']:.1f} %; stable from "
             f"{v['stable_from_worst_lpm']:.2f} L/min at the worst installation and "
             f"temperature (the default design: {d['stable_from_worst_lpm']:.2f}).", ""]
    if len(fields):
        lines += [markdown_table(fields), ""]
    lines += ["Physics per installation and temperature:", "",
              markdown_table(v["summary"][[c for c in cols if c in v["summary"]]]), "",
              f"## The default design: {d['verdict']}", "",
              markdown_table(nom[[c for c in cols if c in nom]]), "",
              "![lift swing](plots/swing.png)", ""]
    (folder / "report.md").write_text("\n".join(lines))
    _plot(folder, v["table"], d["table"])


def _plot(folder, rec: pd.DataFrame, nom: pd.DataFrame) -> None:
    from matplotlib.figure import Figure  # no pyplot: the process's backend stays as it is

    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    for table, label, style in ((rec, "recommended", "-"), (nom, "default", "--")):
        worst = table.groupby("flow_lpm")["x_pp_mm"].max()
        ax.plot(worst.index, worst.to_numpy(), style, marker="o", ms=3, label=label)
    ax.set_xscale("log")
    ax.set_xlabel("pump flow [L/min]")
    ax.set_ylabel("lift peak-to-peak, worst case [mm]")
    ax.set_title("limit-cycle swing over the flow range (0: stable)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(folder / "plots" / "swing.png", dpi=110)


def _trials_frame(study) -> pd.DataFrame:
    rows = []
    for t in study.trials:
        if t.value is None:
            continue
        c = t.constraints or {"missing": 1.0}
        rows.append({"number": t.number, "objective": t.value, **t.params, **t.user_attrs,
                     "feasible": all(x <= 0 for x in c.values())})
    return pd.DataFrame(rows).sort_values("objective", kind="stable").reset_index(drop=True)


def _distinct(trials: pd.DataFrame, fields, ranges, k: int, min_distance: float) -> list:
    """Up to k rows of `trials` (best first), each min_distance from the others in the unit
    cube of the searched fields (inf-norm)."""
    picked: list[np.ndarray] = []
    out = []
    for i, row in trials.iterrows():
        u = np.array([(row[f] - ranges[f][0]) / max(ranges[f][1] - ranges[f][0], 1e-300)
                      for f in fields])
        if all(np.max(np.abs(u - p)) >= min_distance for p in picked):
            picked.append(u)
            out.append(i)
        if len(out) >= k:
            break
    return out


__all__ = ["ValveSearchError", "ValveSpecConfig", "valve_search"]
