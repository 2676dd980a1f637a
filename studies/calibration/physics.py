"""The physics of a calibration: every measured point at many coefficient vectors, in one
batched `rom.evaluate` call, and the predictions the likelihood reads.

`Prediction` is what both routes give the likelihood, per coefficient vector (walker) w and
measured point i: the probability that the model is self-excited there, and per regime
("se": self-excited, "st": stable) the model's value of each measured output with the
standard deviation of its surrogate error (zero for the physics itself)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from rom.evaluation import evaluate
from studies.measurements import MODEL_COLUMN, Measurements

log = logging.getLogger(__name__)

REGIMES = ("se", "st")  # self-excited, stable


@dataclass
class Prediction:
    """Model predictions for W coefficient vectors at n points.

    Attributes
    ----------
    p_in : numpy.ndarray or None
        Inlet pressure, shape (W, n), MPa; None when p_in is not measured.
    pi_se : numpy.ndarray
        P(model self-excited), shape (W, n); NaN where the run failed.
    mean : dict of str to dict of str to numpy.ndarray
        Regime (``"se"``, ``"st"``) -> output -> values (W, n); NaN: no such value.
    err : dict of str to dict of str to numpy.ndarray
        The same layout: the sd of the surrogate's error (empty for the physics).
    p_in_err : numpy.ndarray or float
        The sd of the surrogate's p_in error, MPa (0 for the physics).
    """

    p_in: np.ndarray | None  # (W, n) [MPa], or None when p_in is not measured
    pi_se: np.ndarray  # (W, n) P(model self-excited)
    mean: dict[str, dict[str, np.ndarray]]  # regime -> output -> (W, n); NaN: no such value
    err: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # same, sd
    p_in_err: np.ndarray | float = 0.0


def dynamic_outputs(outputs) -> tuple[str, ...]:
    """The measured outputs that need the nonlinear simulation.

    Parameters
    ----------
    outputs : iterable of str
        Measured outputs.

    Returns
    -------
    tuple of str
        Every output but ``p_in_mpa``, in order.

    Examples
    --------
    >>> from studies.calibration.physics import dynamic_outputs
    >>> dynamic_outputs(("p_in_mpa", "spl_db", "self_excited"))
    ('spl_db', 'self_excited')
    """
    return tuple(o for o in outputs if o != "p_in_mpa")


def design_rows(meas: Measurements, names, theta: np.ndarray) -> pd.DataFrame:
    """K x n design rows (coefficient-vector-major): the measured points' designs with the
    coefficients `names` set to each row of theta (K, len(names)).

    Parameters
    ----------
    meas : Measurements
        The measured points (n).
    names : sequence of str
        The coefficients set, design fields.
    theta : numpy.ndarray
        Their values, shape (K, len(names)) (or one vector).

    Returns
    -------
    pandas.DataFrame
        K * n design rows: the points of vector 0, then of vector 1, ...

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from rom import Design
    >>> from studies.measurements import measurements_from_frame
    >>> from studies.calibration.physics import design_rows
    >>> meas = measurements_from_frame(pd.DataFrame({"flow_lpm": [5.0, 7.0],
    ...                                              "p_in_mpa": [1.0, 1.2]}), Design())
    >>> rows = design_rows(meas, ["discharge_coeff"], np.array([[0.6], [0.8]]))
    >>> rows["discharge_coeff"].tolist(), rows["flow_lpm"].tolist()
    ([0.6, 0.6, 0.8, 0.8], [5.0, 7.0, 5.0, 7.0])
    """
    theta = np.atleast_2d(theta)
    k, n = len(theta), meas.n
    rows = meas.designs.loc[np.tile(np.arange(n), k)].reset_index(drop=True)
    for j, name in enumerate(names):
        rows[name] = np.repeat(theta[:, j], n)
    return rows


@dataclass
class Runs:
    """Physics outputs of K coefficient vectors at n points (arrays (K, n), bands (K, n, b)).

    Attributes
    ----------
    theta : numpy.ndarray
        The coefficient vectors, shape (K, d).
    ok : numpy.ndarray
        Shape (K, n), bool: the run succeeded.
    values : dict of str to numpy.ndarray
        Measured output -> the model's values, (K, n).
    se : numpy.ndarray
        Shape (K, n), bool: self-excited (False where not simulated).
    seconds : float
        The physics' wall time, s.
    """

    theta: np.ndarray  # (K, d)
    ok: np.ndarray  # (K, n) the run succeeded
    values: dict[str, np.ndarray]  # measured output -> model column values
    se: np.ndarray  # (K, n) bool: self-excited (False where not simulated)
    seconds: float = 0.0

    def extend(self, other: Runs) -> Runs:
        """These runs followed by `other`'s (the same points and outputs).

        Parameters
        ----------
        other : Runs
            More runs.

        Returns
        -------
        Runs
            A new Runs with K + other.k vectors; the seconds add.
        """
        vals = {k: np.concatenate([v, other.values[k]]) for k, v in self.values.items()}
        return Runs(np.concatenate([self.theta, other.theta]),
                    np.concatenate([self.ok, other.ok]), vals,
                    np.concatenate([self.se, other.se]), self.seconds + other.seconds)

    @property
    def k(self) -> int:
        return len(self.theta)


def run_physics(meas: Measurements, names, theta: np.ndarray, outputs,
                method: str = "fast", chunk_size: int = 4096) -> Runs:
    """The physics at every point for every coefficient vector: the outputs the likelihood
    needs (measured ones; the simulation only when a dynamic output is measured).

    Parameters
    ----------
    meas : Measurements
        The measured points.
    names : sequence of str
        The coefficients set (design fields).
    theta : numpy.ndarray
        Their values, shape (K, len(names)).
    outputs : sequence of str
        The measured outputs to predict.
    method : {"fast", "reference"}
        The physics' integrator (`rom.evaluate`).
    chunk_size : int
        Designs per `rom.evaluate` chunk.

    Returns
    -------
    Runs
        The K x n runs; ``p_in_mpa`` is the time-mean when simulated, else the equilibrium.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.physics import run_physics
    >>> runs = run_physics(meas, ["discharge_coeff"], np.array([[0.6], [0.8]]),
    ...                    ("p_in_mpa",))  # doctest: +SKIP
    >>> runs.ok.shape  # doctest: +SKIP
    (2, 2)
    """
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    rows = design_rows(meas, names, theta)
    simulate = bool(dynamic_outputs(outputs))
    t0 = time.perf_counter()
    out = evaluate(rows, method=method, simulate=simulate, hard_excitation=False,
                   chunk_size=chunk_size)
    seconds = time.perf_counter() - t0
    k, n = len(theta), meas.n
    ok = (out["status"] == "ok").to_numpy().reshape(k, n)
    # p_in_mpa is the time-mean of the measured window (docs/measurements.md): the model's
    # time-mean where it runs the physics, its equilibrium where only p_in is measured (a
    # still valve's time-mean, to the ripple's rounding)
    column = {**MODEL_COLUMN, "p_in_mpa": "p_in_mean_mpa" if simulate else "p_in_mpa"}
    values = {o: out[column[o]].to_numpy(dtype=float).reshape(k, n)
              for o in outputs if o != "self_excited"}
    se = (out["self_excited"].to_numpy(dtype=object) == True).reshape(k, n)  # noqa: E712
    if not ok.all():
        bad = out.loc[out["status"] != "ok", ["status", "message"]].head(3)
        log.info("%d of %d physics runs failed (first: %s)", int((~ok).sum()), ok.size,
                 "; ".join(f"{s}: {m}" for s, m in bad.itertuples(index=False)))
    log.debug("physics: %d designs in %.1f s", ok.size, seconds)
    return Runs(theta, ok, values, se, seconds)


def runs_prediction(runs: Runs, outputs) -> Prediction:
    """The physics as a Prediction: the regime it lands in has probability 1 (a failed run
    has NaN values, which the likelihood reads as impossible).

    Parameters
    ----------
    runs : Runs
        Physics runs.
    outputs : sequence of str
        The measured outputs.

    Returns
    -------
    Prediction
        With no surrogate error; ``tone_freq_hz`` only in the self-excited regime.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.physics import Runs, runs_prediction
    >>> runs = Runs(np.zeros((1, 1)), np.ones((1, 2), bool),
    ...             {"p_in_mpa": np.array([[1.9, 2.0]])}, np.zeros((1, 2), bool))
    >>> pred = runs_prediction(runs, ("p_in_mpa",))
    >>> pred.p_in.tolist(), pred.pi_se.tolist()
    ([[1.9, 2.0]], [[0.0, 0.0]])
    """
    se = runs.se.astype(float)
    se[~runs.ok] = np.nan
    mean: dict[str, dict[str, np.ndarray]] = {r: {} for r in REGIMES}
    for o in dynamic_outputs(outputs):
        if o == "self_excited":
            continue
        v = np.where(runs.ok, runs.values[o], np.nan)
        mean["se"][o] = np.where(runs.se, v, np.nan)
        if o != "tone_freq_hz":
            mean["st"][o] = np.where(runs.se, np.nan, v)
    p_in = (np.where(runs.ok, runs.values["p_in_mpa"], np.nan)
            if "p_in_mpa" in outputs else None)
    return Prediction(p_in, se, mean)


class PhysicsModel:
    """The physics route: each call runs every point for every walker (one batch).

    Parameters
    ----------
    meas : Measurements
        The measured points.
    names : sequence of str
        The calibrated coefficients (design fields; no level offset).
    outputs : sequence of str
        The measured outputs.
    method : {"fast", "reference"}
        The physics' integrator.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.physics import PhysicsModel
    >>> model = PhysicsModel(meas, ["discharge_coeff"], ("p_in_mpa",))  # doctest: +SKIP
    >>> model.predict(np.array([[0.7]])).p_in.shape  # doctest: +SKIP
    (1, 2)
    """

    def __init__(self, meas: Measurements, names, outputs, method: str = "fast"):
        self.meas, self.names, self.outputs, self.method = meas, tuple(names), outputs, method
        self.calls, self.designs, self.seconds = 0, 0, 0.0

    def predict(self, theta: np.ndarray) -> Prediction:
        """The physics at every point for each coefficient vector (counted in ``calls``,
        ``designs`` and ``seconds``).

        Parameters
        ----------
        theta : numpy.ndarray
            Coefficient vectors, shape (W, len(names)).

        Returns
        -------
        Prediction
            The physics' prediction (`runs_prediction`).
        """
        runs = run_physics(self.meas, self.names, theta, self.outputs, self.method)
        self.calls += 1
        self.designs += runs.ok.size
        self.seconds += runs.seconds
        return runs_prediction(runs, self.outputs)


__all__ = ["REGIMES", "Prediction", "dynamic_outputs", "design_rows", "Runs", "run_physics",
           "runs_prediction", "PhysicsModel"]
