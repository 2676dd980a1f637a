"""An exported FMU simulated by FMPy (a host that is not this workbench) against the
workbench's own reference integrator (scipy LSODA): the opening step, the steady inlet
pressure at several flows, and the limit cycle of a self-excited design. FMPy is a dev
dependency (`pip install fmpy`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd

from rom.design import Design
from rom.physics.function import step_figures

FS_HZ = 100_000.0


def _profile(flow: Any, stop_s: float) -> Any:
    """A constant inlet value as the two points of a held profile; a profile as it is."""
    if not np.isscalar(flow):
        return flow
    q = float(cast(float, flow))
    return [(0.0, q), (stop_s, q)]


def fmu_run(path: str | Path, stop_s: float,
            flow: float | Sequence[tuple[float, float]] | None = None,
            start: dict[str, float] | None = None,
            outputs: Sequence[str] = ("p_in_mpa", "x_mm"), rtol: float = 1e-8,
            input_name: str = "flow_lpm") -> np.ndarray:
    """FMPy's CVode run of the FMU at `path`: the inlet input (`input_name`: flow_lpm, or
    p_in_mpa of a pressure-inlet FMU) a constant or [(t, value), ...] (linear in between);
    start: parameter start values. The structured result array.

    Parameters
    ----------
    path : str or pathlib.Path
        The .fmu.
    stop_s : float
        End of the run [s].
    flow : float or list of (float, float), optional
        The inlet input: a constant, or (t [s], value) points; None leaves its start value.
    start : dict, optional
        Start values of parameters by name (e.g. ``{"ripple_pct": 0.0}``).
    outputs : sequence of str
        The variables recorded.
    rtol : float
        CVode's relative tolerance.
    input_name : str
        The inlet input's name: "flow_lpm" [L/min], or "p_in_mpa" [MPa] of a pressure-inlet FMU.

    Returns
    -------
    numpy.ndarray
        FMPy's structured result: "time" [s] and each output, sampled at FS_HZ.

    Examples
    --------
    >>> from rom.export import export_fmu
    >>> from rom.export.compare import fmu_run
    >>> fmu = export_fmu("nominal", "valve.fmu")  # doctest: +SKIP
    >>> fmu_run(fmu, 0.05, 7.0)["p_in_mpa"][-1]  # doctest: +SKIP
    """
    from fmpy import simulate_fmu

    inputs = None
    if flow is not None:
        inputs = np.array(_profile(flow, stop_s), dtype=[("time", float), (input_name, float)])
    return cast(np.ndarray, simulate_fmu(
        str(path), stop_time=stop_s, input=inputs, start_values=start or {},
        output=list(outputs), output_interval=1.0 / FS_HZ, solver="CVode",
        relative_tolerance=rtol))


def opening_step(path: str | Path, design: Design) -> dict[str, float]:
    """0 -> the design's flow in 1 ms from rest, ripple off, 100 ms: the FMU's figures and
    p1 trace against the reference integrator's.

    Parameters
    ----------
    path : str or pathlib.Path
        The flow-inlet .fmu of `design`.
    design : Design
        The design.

    Returns
    -------
    dict of str to float
        overshoot_ref_pct and overshoot_fmu_pct [%], settling_ref_ms and settling_fmu_ms [ms],
        and rms_over_span: the RMS of the p1 difference over the reference's p1 span [-].

    Examples
    --------
    >>> from rom import Design
    >>> from rom.export import export_fmu
    >>> from rom.export.compare import opening_step
    >>> fmu = export_fmu(Design(flow_lpm=7.0), "valve.fmu")  # doctest: +SKIP
    >>> opening_step(fmu, Design(flow_lpm=7.0))["rms_over_span"]  # doctest: +SKIP
    """
    from rom.transient import flow_step

    d = design.replace(ripple_pct=0.0)
    ref = flow_step(d, 0.0, None, method="reference", fs_hz=FS_HZ)
    q = d.flow_lpm
    r = fmu_run(path, 0.1, [(0.0, 0.0), (1e-3, q), (0.1, q)], {"ripple_pct": 0.0})
    p1_ref = ref.y[0][:, 2]
    p1_fmu = np.interp(ref.t, r["time"], r["p_in_mpa"] * 1e6)
    p_from, p_to = d.tank_pressure_mpa * 1e6, _equilibrium_pa(d)
    f = step_figures(ref.t, p1_fmu[None, :], np.array([p_from]), np.array([p_to]))
    span = p1_ref.max() - p1_ref.min()
    fig = ref.figures.iloc[0]
    return {"overshoot_ref_pct": float(fig["overshoot_pct"]),
            "overshoot_fmu_pct": float(f["overshoot_pct"][0]),
            "settling_ref_ms": float(fig["settling_ms"]),
            "settling_fmu_ms": float(f["settling_ms"][0]),
            "rms_over_span": float(np.sqrt(np.mean((p1_fmu - p1_ref) ** 2)) / span)}


def _equilibrium_pa(d: Design) -> float:
    from rom.queries import equilibrium

    return equilibrium(d).p1_mpa * 1e6


def steady(path: str | Path, design: Design, flows: Sequence[float] = (3.0, 7.0, 11.0),
           stop_s: float = 0.2, reference: bool = True) -> pd.DataFrame:
    """The FMU's time-mean inlet pressure over the last 20 ms of a run from rest at each
    constant flow (ripple off) against the reference integrator's same run (reference=True)
    and the exact equilibrium (a still valve: the same number; a self-excited one: its
    limit cycle's mean, which the equilibrium is not).

    Parameters
    ----------
    path : str or pathlib.Path
        The flow-inlet .fmu of `design`.
    design : Design
        The design (its flow is replaced by each of `flows`).
    flows : sequence of float
        The supply flows [L/min].
    stop_s : float
        Length of each run [s].
    reference : bool
        Also run the reference integrator; False compares with the equilibrium only.

    Returns
    -------
    pandas.DataFrame
        One row per flow: flow_lpm, p_in_equilibrium_mpa, p_in_fmu_mpa [MPa], x_pp_tail_mm
        [mm], p_in_reference_mpa [MPa] (with `reference`) and rel_error (FMU against the
        reference, else against the equilibrium) [-].

    Examples
    --------
    >>> from rom import Design
    >>> from rom.export import export_fmu
    >>> from rom.export.compare import steady
    >>> fmu = export_fmu("nominal", "valve.fmu")  # doctest: +SKIP
    >>> steady(fmu, Design(), flows=(7.0,))[["flow_lpm", "rel_error"]]  # doctest: +SKIP
    """
    from rom.simulate import simulate

    rows = []
    for q in flows:
        d = design.replace(flow_lpm=float(q), ripple_pct=0.0)
        r = fmu_run(path, stop_s, q, {"ripple_pct": 0.0})
        tail = r["time"] >= stop_s - 0.02
        row = {"flow_lpm": q, "p_in_equilibrium_mpa": _equilibrium_pa(d) / 1e6,
               "p_in_fmu_mpa": float(np.mean(r["p_in_mpa"][tail])),
               "x_pp_tail_mm": float(np.ptp(r["x_mm"][tail]))}
        if reference:
            ref = simulate(d, t_end_s=stop_s, method="reference", fs_hz=FS_HZ)
            row["p_in_reference_mpa"] = float(np.mean(ref.p1_mpa[ref.t >= stop_s - 0.02]))
            row["rel_error"] = abs(row["p_in_fmu_mpa"] / row["p_in_reference_mpa"] - 1)
        else:
            row["rel_error"] = abs(row["p_in_fmu_mpa"] / row["p_in_equilibrium_mpa"] - 1)
        rows.append(row)
    return pd.DataFrame(rows)


def limit_cycle(path: str | Path, design: Design, stop_s: float = 0.2) -> dict[str, float]:
    """A self-excited design from rest at its flow: x peak-to-peak and the fundamental over
    the second half, the FMU against rom.simulate(method="reference").

    Parameters
    ----------
    path : str or pathlib.Path
        The flow-inlet .fmu of `design`.
    design : Design
        A self-excited design.
    stop_s : float
        Length of the runs [s].

    Returns
    -------
    dict of str to float
        x_pp_ref_mm and x_pp_fmu_mm [mm], freq_ref_hz and freq_fmu_hz [Hz].

    Examples
    --------
    >>> from rom import Design
    >>> from rom.export import export_fmu
    >>> from rom.export.compare import limit_cycle
    >>> fmu = export_fmu(Design(flow_lpm=3.0), "valve.fmu")  # doctest: +SKIP
    >>> limit_cycle(fmu, Design(flow_lpm=3.0))  # doctest: +SKIP
    """
    from rom.simulate import simulate

    ref = simulate(design, t_end_s=stop_s, method="reference", fs_hz=FS_HZ)
    r = fmu_run(path, stop_s, design.flow_lpm)
    out = {}
    for who, t, x in (("ref", ref.t, ref.x_mm), ("fmu", r["time"], r["x_mm"])):
        w = t >= stop_s / 2
        out[f"x_pp_{who}_mm"] = float(np.ptp(x[w]))
        out[f"freq_{who}_hz"] = _fundamental(t[w], x[w])
    return out


def _fundamental(t: np.ndarray, x: np.ndarray) -> float:
    """The largest spectral peak of x (Hann window, zero-padded 8x, parabolic refinement)."""
    x = (x - x.mean()) * np.hanning(len(x))
    n = 8 * len(x)
    spec = np.abs(np.fft.rfft(x, n))
    f = np.fft.rfftfreq(n, d=(t[-1] - t[0]) / (len(t) - 1))
    k = int(np.argmax(spec[1:]) + 1)
    a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
    shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    return float(f[k] + shift * (f[1] - f[0]))


def host_volume_run(path: str | Path, design: Design,
                    flow: float | Sequence[tuple[float, float]], stop_s: float,
                    fs_hz: float = FS_HZ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A pressure-inlet FMU (export_fmu(..., inlet="pressure")) behind a host's volume: the
    host integrates the inlet chamber, dp1/dt = E/V1 (Q(t) - q_in), with the design's volume
    and bulk modulus (no air), and gives the FMU p1 at every evaluation, as a circuit
    simulator does. The same system as the flow-inlet FMU and rom.simulate, so it checks the
    pressure variant end to end. flow: a constant or [(t, L/min), ...]. (t [s], p1 [Pa],
    x [m]) on a grid of fs_hz.

    Parameters
    ----------
    path : str or pathlib.Path
        The pressure-inlet .fmu of `design`.
    design : Design
        The design: its inlet volume, bulk modulus and tank pressure (the start of p1).
    flow : float or list of (float, float)
        The supply flow [L/min]: a constant or (t [s], flow) points.
    stop_s : float
        End of the run [s].
    fs_hz : float
        Sample rate of the result [Hz].

    Returns
    -------
    tuple of numpy.ndarray
        t [s], p1 [Pa] and x [m].

    Raises
    ------
    ExportInputError
        The design has air (air_fraction_pct > 0): the host's bulk modulus is constant.
    ExportError
        The host's integrator failed.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.export import export_fmu
    >>> from rom.export.compare import host_volume_run
    >>> fmu = export_fmu("nominal", "valve.fmu", inlet="pressure")  # doctest: +SKIP
    >>> t, p1, x = host_volume_run(fmu, Design(), 7.0, 0.05)  # doctest: +SKIP
    """
    import ctypes

    from scipy.integrate import solve_ivp

    if design.air_fraction_pct:
        from rom.export.fmu import ExportInputError

        raise ExportInputError("host_volume_run holds the bulk modulus constant: it needs "
                               f"air_fraction_pct = 0, got {design.air_fraction_pct}")
    fmu, vr = model_exchange_instance(path)
    xs, dx = np.zeros(4), np.zeros(4)
    xs_p, dx_p = (a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (xs, dx))
    fmu.getContinuousStates(xs_p, 4)
    pts = np.array(_profile(flow, stop_s))
    e_over_v = design.bulk_modulus_mpa * 1e6 / (design.inlet_volume_cm3 * 1e-6)

    def f(t: float, s: np.ndarray) -> np.ndarray:
        fmu.setTime(t)
        xs[:] = s[:4]
        fmu.setContinuousStates(xs_p, 4)
        fmu.setReal([vr["p_in_mpa"]], [s[4] / 1e6])
        fmu.getDerivatives(dx_p, 4)
        q_in = fmu.getReal([vr["q_in_lpm"]])[0] / 60e3
        q = np.interp(t, pts[:, 0], pts[:, 1]) / 60e3
        return np.concatenate([dx, [e_over_v * (q - q_in)]])

    z0 = np.concatenate([xs, [design.tank_pressure_mpa * 1e6]])
    t_eval = np.arange(0.0, stop_s, 1.0 / fs_hz)
    try:
        sol = solve_ivp(f, (0.0, stop_s), z0, method="LSODA", t_eval=t_eval, rtol=1e-8,
                        atol=np.array([1e-10, 1e-7, 1.0, 1.0, 1.0]), max_step=2e-5)
    finally:
        fmu.terminate()
        fmu.freeInstance()
    if not sol.success:
        from rom.export.fmu import ExportError

        raise ExportError(f"the host-volume run of {path} failed: {sol.message}")
    return sol.t, sol.y[4], sol.y[0]


def model_exchange_instance(path: str | Path) -> tuple[Any, dict[str, int]]:
    """FMPy's FMU2Model of the FMU at `path`, instantiated, initialized and in continuous-time
    mode (a host loop that integrates it itself), and its value references by name.

    Parameters
    ----------
    path : str or pathlib.Path
        The .fmu (extracted to a temporary folder by FMPy).

    Returns
    -------
    tuple of (fmpy.fmi2.FMU2Model, dict of str to int)
        The instance (the caller terminates and frees it) and the value references.

    Examples
    --------
    >>> from rom.export import export_fmu
    >>> from rom.export.compare import model_exchange_instance
    >>> fmu, refs = model_exchange_instance(export_fmu("nominal", "valve.fmu"))  # doctest: +SKIP
    >>> refs["flow_lpm"]  # doctest: +SKIP
    10
    """
    import shutil
    import weakref

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    md = read_model_description(str(path))
    folder = extract(str(path))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=folder,
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="valve")
    weakref.finalize(fmu, shutil.rmtree, folder, True)  # the extracted copy goes with it
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


__all__ = ["FS_HZ", "fmu_run", "opening_step", "steady", "limit_cycle", "host_volume_run",
           "model_exchange_instance"]
