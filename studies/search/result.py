"""What a search returns: the recommendation (or the best compromise when nothing is
feasible), its verified figures, the candidates and baselines, the spec it was held to."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from rom.design import Design
from rom.errors import WorkbenchError

# The operating point: set by the envelope, not part of a recommended geometry.
OPERATING = ("flow_lpm", "fluid_temp_c", "ripple_freq_hz")
TABLE_COLUMNS = ["design", "verdict", "worst_installation_db", "worst_oaspl_db", "objective_db",
                 "self_excited_points", "hard_excited_points", "min_valve_margin",
                 "p_in_min_mpa", "p_in_max_mpa", "p_in_mean_min_mpa", "p_in_mean_max_mpa",
                 "pulsation_max_mpa", "stroke_reserve_rated", "cracking_pressure_mpa",
                 "overshoot_pct", "settling_ms", "drawing_yield"]  # verdict: PASS when all pass


class SearchInfeasible(WorkbenchError, RuntimeError):
    """No design met the spec and constraints (predicted, or verified); the message names the
    binding requirement, and `.result` holds the search with its best compromise.

    Parameters
    ----------
    message : str
        What failed and the binding requirement.
    result : SearchResult, optional
        The search, with its best compromise.

    Examples
    --------
    >>> from studies.search.result import SearchInfeasible
    >>> err = SearchInfeasible("no verified design holds the spec")
    >>> err.result is None, isinstance(err, RuntimeError)
    (True, True)
    """

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


@dataclass
class SearchResult:
    """A finished design search (`optimize`).

    Attributes
    ----------
    study : str
        The Optuna study's name (a later run of the same problem resumes it).
    recommended : Design or None
        The best verified design, at its drawing resolution; None when nothing held the spec.
    verified : dict or None
        Its verified figures over the envelope and the installation.
    candidates : list of dict
        The verified top-k, best first.
    baselines : dict
        The nominal (1.8 mm) and the 2.5 mm valves, and the base of a retrofit, verified
        the same way.
    n_trials : int
        Trials in the study.
    physics_simulations : dict
        Physics runs spent, by stage.
    message : str
        The outcome in words.
    folder : Path or None
        Where the outputs were written.
    pareto : list of dict
        The surrogate's Pareto front.
    timings, bounds, compromise, spec, base, drawing
        Seconds per stage; the searched ranges; the closest candidate when nothing was
        feasible; the requirements as numbers; the retrofit's base; the drawing rows
        (`drawing_frame`).
    """

    study: str
    recommended: Design | None  # the best verified design (at the nominal operating point)
    verified: dict | None  # its verified figures over the envelope
    candidates: list[dict]  # the verified top-k
    baselines: dict  # nominal 1.8 mm, the 2.5 mm valve (and the base), verified
    n_trials: int
    physics_simulations: dict  # {"search": 0, "verification": k * points, ...}
    message: str
    folder: Path | None = None
    pareto: list[dict] = field(default_factory=list)
    timings: dict = field(default_factory=dict)  # search_s, verify_s, trials_run_now
    bounds: dict = field(default_factory=dict)  # searched parameter -> (lo, hi)
    compromise: dict | None = None  # nothing feasible: the candidate closest to the spec
    spec: list[dict] = field(default_factory=list)  # the requirements, as numbers
    base: Design | None = None
    drawing: dict | None = None  # the recommendation at its drawing resolution (studies.drawing)

    def drawing_frame(self) -> pd.DataFrame:
        """The recommendation as a drawing would state it.

        Returns
        -------
        pandas.DataFrame
            Per design field: its value, unit, tolerance and drawing resolution.
        """
        from studies.drawing import as_frame

        return as_frame(self.drawing["rows"] if self.drawing else [])

    def on_bounds(self, fraction: float = 0.01) -> dict[str, str]:
        """Recommended parameters at a bound of the searched space: where to widen it.

        Parameters
        ----------
        fraction : float
            How near a bound counts, as a fraction of the parameter's span.

        Returns
        -------
        dict
            ``{parameter: "at the lower bound 1.2"}`` (empty without a recommendation).
        """
        out = {}
        if self.recommended is None:
            return out
        for k, (lo, hi) in self.bounds.items():
            v, tol = getattr(self.recommended, k), fraction * (hi - lo)
            if v <= lo + tol:
                out[k] = f"at the lower bound {lo:g}"
            elif v >= hi - tol:
                out[k] = f"at the upper bound {hi:g}"
        return out

    def recommended_geometry(self) -> dict | None:
        """The recommended design without its operating point (the envelope sets those).

        Returns
        -------
        dict or None
            ``{field: value}``; None without a recommendation.
        """
        if self.recommended is None:
            return None
        return {k: v for k, v in self.recommended.to_dict().items() if k not in OPERATING}

    def to_frame(self) -> pd.DataFrame:
        """The verified figures over the envelope, a row each.

        Returns
        -------
        pandas.DataFrame
            The baselines, the recommendation (or the compromise) and every verified candidate,
            with their verdicts; ``attrs["units"]`` gives the units.
        """
        rows = [{"design": name, **f} for name, f in self.baselines.items()]
        if self.verified is not None:
            rows.append({"design": f"recommended (trial {self.verified['trial']})",
                         **self.verified})
        elif self.compromise is not None:
            rows.append({"design": f"best compromise (trial {self.compromise['trial']})",
                         **self.compromise["verified"]})
        rows += [{"design": f"candidate (trial {c['trial']})", **c["verified"]}
                 for c in self.candidates]
        from studies.spec.verdict import requirement_verdicts

        for r in rows:
            r["verdict"] = requirement_verdicts(r)["verdict"]
        df = pd.DataFrame(rows).reindex(columns=TABLE_COLUMNS)
        df.attrs["units"] = {"worst_oaspl_db": "dB(A) proxy",
                             "worst_installation_db": "dB(A) proxy", "objective_db": "dB(A) proxy",
                             "min_valve_margin": "-", "p_in_min_mpa": "MPa",
                             "p_in_max_mpa": "MPa", "cracking_pressure_mpa": "MPa",
                             "p_in_mean_min_mpa": "MPa", "p_in_mean_max_mpa": "MPa",
                             "pulsation_max_mpa": "MPa",
                             "overshoot_pct": "%", "settling_ms": "ms"}
        return df

    def __repr__(self) -> str:
        head = f"SearchResult(study={self.study!r}, {self.n_trials} trials"
        if self.verified is None:
            return f"{head}, nothing recommended; .message says why, .compromise is the closest)"
        v = self.verified
        return (f"{head}; recommended {self.recommended!r}: worst OASPL "
                f"{v['worst_oaspl_db']:.1f} dB, p_in {v['p_in_min_mpa']:.2f}-"
                f"{v['p_in_max_mpa']:.2f} MPa, self-excited at {v['self_excited_points']}, "
                f"hard-excited at {v['hard_excited_points']} points; .to_frame() for the "
                "verified table" + (f", outputs in {self.folder})" if self.folder else ")"))

    def to_dict(self) -> dict:
        """The result as plain values (JSON-ready).

        Returns
        -------
        dict
            The study, recommendation, verified figures, candidates, baselines, spec and
            drawing, without the physics points behind the worst case.
        """
        return {"study": self.study, "recommended": self.recommended_geometry(),
                "on_bounds": self.on_bounds(), "verified": _plain(self.verified),
                "compromise": _plain(self.compromise), "candidates": _plain(self.candidates),
                "baselines": _plain(self.baselines), "spec": self.spec,
                "base": self.base.changes() if self.base is not None else {},
                "n_trials": self.n_trials, "physics_simulations": self.physics_simulations,
                "message": self.message, "pareto": _plain(self.pareto),
                "drawing": None if self.drawing is None else {
                    k: v for k, v in self.drawing.items() if k != "table"}}


def _plain(v):
    """v without the private `_points` entries (DataFrames), recursively."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items() if not str(k).startswith("_")}
    if isinstance(v, list):
        return [_plain(x) for x in v]
    return v


__all__ = ["OPERATING", "TABLE_COLUMNS", "SearchInfeasible", "SearchResult"]
