"""Periodic orbits solved for directly: single shooting on the valve's own vector field
(ripple off), with scipy's LSODA and the exact Jacobian over one period, Newton on the
initial state, the period and (in continuation) the flow, and the Floquet multipliers from
the monodromy matrix (the variational equations off the contacts, central differences of
the flow map on them: Shooter.orbit).

Unknowns z = (y0 scaled, T [ms], Q [L/min]); equations: phi_T(y0) - y0 = 0 (scaled), the
phase condition (y0 - y_ref) . f(y_ref) = 0 (y0 on the plane through the predicted start,
across the flow there) and, in continuation, the pseudo-arclength condition. The branch
is followed in the flow from a Hopf point (rom.dynamics.hopf): a fold of cycles is where Q
turns back along the branch (a Floquet multiplier crosses +1 there)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

if TYPE_CHECKING:
    from typing import TypeAlias

    from rom.dynamics.hopf import HopfPoint
    from rom.valves import ValveModel

    # (the vector field f(y), the equilibrium, the Jacobian jac(y)): a valve type's autonomous
    VectorField: TypeAlias = tuple[Callable[[np.ndarray], np.ndarray], np.ndarray,
                                   Callable[[np.ndarray], np.ndarray]]


@dataclass
class Orbit:
    """A periodic orbit (`Shooter.orbit` builds one).

    Attributes
    ----------
    flow_lpm : float
        Its flow [L/min].
    period_s : float
        Its period [s].
    y0 : numpy.ndarray
        A point of the orbit (SI states).
    multipliers : numpy.ndarray
        The Floquet multipliers, the trivial one near 1 included.
    x_pp_mm : float
        The lift's peak-to-peak [mm].
    p_in_min_mpa : float
        The lowest inlet (third state's) pressure over the period [MPa].
    p_in_max_mpa : float
        The highest [MPa].
    p_in_mean_mpa : float
        Its time mean [MPa].
    converged : bool
        Whether Newton converged on it.
    trace : numpy.ndarray
        The states over one period (400, k), SI.
    grazing : bool
        The orbit reaches the seat or the stroke limit.
    p3_pp_mpa : float
        The return chamber's peak-to-peak [MPa] where the valve type has one (the poppet's
        fifth state), else NaN.
    """

    flow_lpm: float
    period_s: float
    y0: np.ndarray  # a point of the orbit (SI states)
    multipliers: np.ndarray  # Floquet multipliers (the trivial one near 1 included)
    x_pp_mm: float
    p_in_min_mpa: float
    p_in_max_mpa: float
    p_in_mean_mpa: float
    converged: bool = True
    trace: np.ndarray | None = field(default=None, repr=False)  # (T, k) states over one period
    grazing: bool = False  # the orbit reaches the seat or the stroke limit (a contact)
    p3_pp_mpa: float = float("nan")  # the return chamber's swing (the noise source), where
    # the valve type has one (the poppet's fifth state)

    @property
    def freq_hz(self) -> float:
        return 1.0 / self.period_s

    @property
    def nontrivial(self) -> np.ndarray:
        """The multipliers without the trivial one (the closest to 1: the flow's direction)."""
        m = np.asarray(self.multipliers)
        return np.delete(m, int(np.argmin(np.abs(m - 1.0))))

    @property
    def stable(self) -> bool:
        """Every multiplier but the trivial one inside the unit circle."""
        return bool(np.all(np.abs(self.nontrivial) < 1.0))


class Shooter:
    """The flow map of one valve design family (a design whose flow varies).

    Parameters
    ----------
    valve : ValveModel
        The valve type (its `autonomous` and `params`).
    design : design of that type
        The design; the methods take the flow.
    rtol : float
        The integrator's relative tolerance (the absolute one: rtol x the states' scale).
    method : str
        scipy `solve_ivp`'s method.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.orbits import Shooter
    >>> sh = Shooter(DSRV, DsrvDesign())
    >>> f, y_eq, jac = sh.field(20.0)
    >>> sh.orbit(y_eq + [1e-5, 0.0, 0.0], 1 / 434.0, 20.0).stable  # by the stable equilibrium
    True
    """

    def __init__(self, valve: ValveModel, design: Any, rtol: float = 1e-9,
                 method: str = "LSODA") -> None:
        self.valve, self.design, self.rtol, self.method = valve, design, rtol, method
        self.stroke_m = float(valve.params(design).X[0])
        self.scale: npt.NDArray[np.float64] = valve.autonomous(design)[2]
        self._cache: dict[float, VectorField] = {}

    def field(self, flow_lpm: float) -> VectorField:
        """(f, y_eq, J) of the design at this flow (the last few kept).

        Parameters
        ----------
        flow_lpm : float
            The flow [L/min].

        Returns
        -------
        tuple
            ``(f, y_eq, jac)``: the vector field, the equilibrium and the Jacobian
            (the valve type's `autonomous`).
        """
        key = float(flow_lpm)
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            f, y_eq, _, jac = self.valve.autonomous(self.design.replace(flow_lpm=key))
            self._cache[key] = (f, y_eq, jac)
        return self._cache[key]

    def flow_map(self, y0: np.ndarray, period_s: float, flow_lpm: float,
                 dense: bool = False) -> Any:
        """One run over period_s from y0. A run that needs more than MAX_EVALUATIONS of the
        field (a Newton guess far off any orbit, e.g. past a fold) is a RuntimeError: the
        corrector then shortens its step instead of waiting.

        Parameters
        ----------
        y0 : numpy.ndarray
            The start (SI states).
        period_s : float
            The run's length [s].
        flow_lpm : float
            The flow [L/min].
        dense : bool
            Also the dense output (``sol.sol``).

        Returns
        -------
        scipy.integrate OdeResult
            The solution; ``.y[:, -1]`` is the state after `period_s`.

        Raises
        ------
        RuntimeError
            The integrator failed or needed more than MAX_EVALUATIONS of the field.
        """
        f, _, jac = self.field(flow_lpm)
        count = [0]

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            count[0] += 1
            if count[0] > MAX_EVALUATIONS:
                raise RuntimeError(f"more than {MAX_EVALUATIONS} evaluations in one period")
            return f(y)

        sol = solve_ivp(rhs, (0.0, period_s), y0, method=self.method,
                        jac=lambda t, y: jac(y), rtol=self.rtol, atol=self.rtol * self.scale,
                        dense_output=dense)
        if not sol.success:
            raise RuntimeError(sol.message)
        return sol

    def residual(self, y0s: np.ndarray, period_s: float, flow_lpm: float, y_ref: np.ndarray,
                 f_ref: np.ndarray) -> np.ndarray:
        """(phi_T(y0) - y0 scaled, phase condition) for scaled y0s.

        Parameters
        ----------
        y0s : numpy.ndarray
            The start, scaled (states over `scale`).
        period_s : float
            The period [s].
        flow_lpm : float
            The flow [L/min].
        y_ref : numpy.ndarray
            A point of the phase plane (scaled).
        f_ref : numpy.ndarray
            The plane's normal (the scaled field there).

        Returns
        -------
        numpy.ndarray
            The scaled return error, then ``(y0s - y_ref) . f_ref``.

        Raises
        ------
        RuntimeError
            The run failed (`flow_map`).
        """
        y0 = y0s * self.scale
        end = self.flow_map(y0, period_s, flow_lpm).y[:, -1]
        return np.concatenate([(end - y0) / self.scale, [np.dot(y0s - y_ref, f_ref)]])

    def monodromy(self, y0: np.ndarray, period_s: float, flow_lpm: float,
                  h: float = 1e-5) -> np.ndarray:
        """The monodromy matrix (scaled states) by central differences of the flow map.

        Parameters
        ----------
        y0 : numpy.ndarray
            A point of the orbit (SI states).
        period_s : float
            The period [s].
        flow_lpm : float
            The flow [L/min].
        h : float
            The step, in scaled states.

        Returns
        -------
        numpy.ndarray
            Square, scaled; its eigenvalues are the Floquet multipliers.

        Raises
        ------
        RuntimeError
            A run failed (`flow_map`).
        """
        n = len(y0)
        m = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = h * self.scale[j]
            up = self.flow_map(y0 + e, period_s, flow_lpm).y[:, -1]
            dn = self.flow_map(y0 - e, period_s, flow_lpm).y[:, -1]
            m[:, j] = (up - dn) / (2 * h) / self.scale  # scaled states
        return m

    def orbit(self, y0: np.ndarray, period_s: float, flow_lpm: float,
              converged: bool = True) -> Orbit:
        """The orbit through y0: one period sampled, its figures and Floquet multipliers
        (`variational` off the contacts, `monodromy` on them).

        Parameters
        ----------
        y0 : numpy.ndarray
            A point of the orbit (SI states).
        period_s : float
            The period [s].
        flow_lpm : float
            The flow [L/min].
        converged : bool
            Recorded on the Orbit.

        Returns
        -------
        Orbit
            The orbit.

        Raises
        ------
        RuntimeError
            A run failed.
        """
        sol = self.flow_map(y0, period_s, flow_lpm, dense=True)
        t = np.linspace(0.0, period_s, 400)
        y = sol.sol(t).T
        grazing = bool(y[:, 0].min() <= 0.0 or y[:, 0].max() >= self.stroke_m)
        # an orbit off the contacts has a smooth field along it: its variational equations
        # give the monodromy to the integrator's tolerance; one that reaches a contact
        # crosses the jump of the contact damping, which differences of the flow map see
        m = (self.monodromy(y0, period_s, flow_lpm) if grazing else
             self.variational(y0, period_s, flow_lpm))
        return Orbit(float(flow_lpm), float(period_s), np.asarray(y0), np.linalg.eigvals(m),
                     float(np.ptp(y[:, 0]) * 1e3), float(y[:, 2].min() / 1e6),
                     float(y[:, 2].max() / 1e6), float(_mean(t, y[:, 2]) / 1e6), converged, y,
                     grazing, float(np.ptp(y[:, 4]) / 1e6) if y.shape[1] >= 5 else np.nan)

    def variational(self, y0: np.ndarray, period_s: float, flow_lpm: float) -> np.ndarray:
        """The monodromy matrix (scaled states) from the variational equations
        dPhi/dt = J(y) Phi, Phi(0) = I, integrated with the orbit.

        Parameters
        ----------
        y0 : numpy.ndarray
            A point of the orbit (SI states).
        period_s : float
            The period [s].
        flow_lpm : float
            The flow [L/min].

        Returns
        -------
        numpy.ndarray
            The monodromy matrix, square, scaled.

        Raises
        ------
        RuntimeError
            The integrator failed.
        """
        f, _, jac = self.field(flow_lpm)
        n = len(y0)

        def rhs(t: float, z: np.ndarray) -> np.ndarray:
            j = jac(z[:n])
            return np.concatenate([f(z[:n]), (j @ z[n:].reshape(n, n)).ravel()])

        # the cross terms (second derivatives) left out: the solver's Newton matrix only
        def rhs_jac(t: float, z: np.ndarray) -> np.ndarray:
            j = jac(z[:n])
            return np.block([[j, np.zeros((n, n * n))],
                             [np.zeros((n * n, n)), np.kron(j, np.eye(n))]])

        z0 = np.concatenate([np.asarray(y0, float), np.eye(n).ravel()])
        atol = np.concatenate([self.rtol * self.scale, np.full(n * n, self.rtol)])
        sol = solve_ivp(rhs, (0.0, period_s), z0, method=self.method, jac=rhs_jac,
                        rtol=self.rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(sol.message)
        phi: npt.NDArray[np.float64] = sol.y[n:, -1].reshape(n, n)
        return phi * self.scale[None, :] / self.scale[:, None]


def _mean(t: np.ndarray, v: np.ndarray) -> float:
    return float(np.trapezoid(v, t) / (t[-1] - t[0]))


# The finite-difference step of Newton's Jacobian in scaled units: the flow map at rtol 1e-9
# is noisy below about 1e-6 (an integrator's step sequence changes with the start), so a
# smaller step differentiates the noise.
FD_STEP = 1e-5
MAX_EVALUATIONS = 100_000  # of the field in one period's run (about 3,000 on an orbit)
HALVINGS = 6  # of a failed continuation step (a fold needs steps far shorter than ds)


def _newton(fun: Callable[[np.ndarray], np.ndarray], z: np.ndarray, jac_step: np.ndarray,
            tol: float = 1e-9, max_iter: int = 8,
            floor: float = 1e-6) -> tuple[np.ndarray, bool]:
    """Newton with a finite-difference Jacobian (the unknowns are few): (z, converged).
    The flow map's own error (about 1e-7 in scaled units at rtol 1e-9) is the residual's
    floor: a residual under `floor` whose Newton step is as small as that error has
    converged as far as the integrator can tell."""
    for _ in range(max_iter):
        try:
            r = fun(z)
        except (RuntimeError, ValueError):  # the integrator gave up, or a flow out of range
            return z, False
        if np.linalg.norm(r) < tol:
            return z, True
        j = np.empty((len(r), len(z)))
        for k in range(len(z)):
            dz = np.zeros(len(z))
            dz[k] = jac_step[k]
            try:
                j[:, k] = (fun(z + dz) - r) / jac_step[k]
            except (RuntimeError, ValueError):
                return z, False
        if not (np.all(np.isfinite(j)) and np.all(np.isfinite(r))):
            return z, False  # a run left the model's domain (a chamber pressure below zero)
        step = np.linalg.lstsq(j, -r, rcond=None)[0]
        z = z + step
        if np.linalg.norm(r) < floor and np.linalg.norm(step / np.maximum(np.abs(z), 1.0)) \
                < 10 * floor:
            return z, True
    try:
        return z, bool(np.linalg.norm(fun(z)) < floor)
    except (RuntimeError, ValueError):
        return z, False


def continue_cycles(valve: ValveModel, design: Any, hopf: HopfPoint, ds: float = 0.05,
                    steps: int = 60, flow_range: tuple[float, float] = (0.5, 30.0),
                    amplitude0: float = 0.02,
                    ds_max: float = 0.6) -> list[Orbit]:
    """The branch of cycles born at `hopf` (a rom.dynamics.hopf.HopfPoint), by
    pseudo-arclength continuation in (scaled orbit, period, flow): the orbits, in order.
    It stops outside flow_range, after `steps`, or where Newton fails.

    Parameters
    ----------
    valve : ValveModel
        The valve type.
    design : design of that type
        The design; its own flow is not used.
    hopf : HopfPoint
        The Hopf point the branch starts from.
    ds : float
        The continuation step (scaled units); it grows by 1.5 per success up to ds_max.
    steps : int
        The most orbits.
    flow_range : tuple of float
        ``(lo, hi)`` [L/min]: the branch ends outside it.
    amplitude0 : float
        The first step's length, from the zero-amplitude cycle.
    ds_max : float
        The longest step.

    Returns
    -------
    list of Orbit
        The branch's orbits in order ([] when the first step fails).

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.hopf import hopf_points
    >>> from rom.dynamics.orbits import continue_cycles
    >>> [h] = hopf_points(DSRV, DsrvDesign(), 5.0, 20.0, points=7)
    >>> branch = continue_cycles(DSRV, DsrvDesign(), h, steps=2)
    >>> len(branch), all(o.stable for o in branch)  # supercritical: stable cycles
    (2, True)
    """
    sh = Shooter(valve, design)
    f, y_eq, jac = sh.field(hopf.flow_lpm)
    # start on the Hopf point: a zero-amplitude cycle with the critical eigenvector as the
    # branch's tangent (amplitude grows, flow and period follow from the corrector)
    a = jac(y_eq) * sh.scale[None, :] / sh.scale[:, None]
    lam, vec = np.linalg.eig(a)
    k = int(np.argmin(np.where(lam.imag > 0, np.abs(lam.real), np.inf)))
    q = vec[:, k].real / np.linalg.norm(vec[:, k].real)
    u = np.concatenate([y_eq / sh.scale, [2 * np.pi / lam[k].imag * 1e3], [hopf.flow_lpm]])
    tangent = np.concatenate([q, [0.0, 0.0]])
    return follow(sh, u, tangent, amplitude0, ds, steps, flow_range, ds_max)


def follow(sh: Shooter, u: np.ndarray, tangent: np.ndarray, ds0: float, ds: float, steps: int,
           flow_range: tuple[float, float], ds_max: float) -> list[Orbit]:
    """Pseudo-arclength continuation from u = (scaled orbit start, period [ms], flow) along
    `tangent`, the first step ds0 long: the orbits, in order (continue_cycles from a Hopf
    point, rom.dynamics.settled from a settled run's cycle).

    Parameters
    ----------
    sh : Shooter
        The design family's flow map.
    u : numpy.ndarray
        The start: the scaled state, the period [ms] and the flow [L/min].
    tangent : numpy.ndarray
        The first direction, of u's length.
    ds0 : float
        The first step's length.
    ds : float
        The step (grows by 1.5 per success up to ds_max; a failure halves it, up to
        HALVINGS times).
    steps : int
        The most orbits.
    flow_range : tuple of float
        ``(lo, hi)`` [L/min]: the branch ends outside it.
    ds_max : float
        The longest step.

    Returns
    -------
    list of Orbit
        The orbits in order.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.orbits import Shooter, follow
    >>> from rom.dynamics.settled import settled_cycle
    >>> sh = Shooter(DSRV, DsrvDesign())
    >>> o = settled_cycle(DSRV, DsrvDesign(), 8.0, settle_s=0.02)
    >>> u = np.concatenate([o.y0 / sh.scale, [o.period_s * 1e3, o.flow_lpm]])
    >>> t = np.zeros(len(u)); t[-1] = 1.0  # toward growing flow
    >>> len(follow(sh, u, t, 0.05, 0.05, 1, (0.5, 30.0), 0.3))
    1
    """
    n = len(u) - 2
    steps_j = np.full(n + 2, FD_STEP)
    orbits: list[Orbit] = []
    ds_now = ds0
    tries = 0
    while len(orbits) < steps:
        pred = u + ds_now * tangent
        y_ref = pred[:n]  # the phase plane through the predicted start, across the flow
        f_ref = sh.field(pred[-1])[0](pred[:n] * sh.scale) / sh.scale
        f_ref = f_ref / np.linalg.norm(f_ref)

        def arc(w: np.ndarray, pred: np.ndarray = pred, tangent: np.ndarray = tangent,
                y_ref: np.ndarray = y_ref, f_ref: np.ndarray = f_ref) -> np.ndarray:
            r = sh.residual(w[:n], w[n] / 1e3, w[-1], y_ref, f_ref)
            return np.concatenate([r, [np.dot(w - pred, tangent)]])

        w, ok = _newton(arc, pred, steps_j)
        # a period that jumps (to twice its value: the same orbit run twice) is another
        # solution of the same equations, not the branch's next orbit
        # nor is a corrector that lands farther from its prediction than the step is long:
        # it jumped to another branch
        ok = bool(ok and 0.7 < w[n] / u[n] < 1.4 and np.linalg.norm(w - pred) <= ds_now)
        if not ok:  # a shorter step, up to HALVINGS times
            tries += 1
            if tries > HALVINGS:
                break
            ds_now /= 2
            continue
        if not flow_range[0] <= w[-1] <= flow_range[1]:
            break
        tries = 0
        ds_now = min(max(ds_now, ds) * 1.5, ds_max)
        new_t = (w - u) / np.linalg.norm(w - u)
        tangent = new_t if np.dot(new_t, tangent) > 0 else -new_t
        u = w
        orbits.append(sh.orbit(u[:n] * sh.scale, u[n] / 1e3, u[-1]))
    return orbits


def branch_end(orbits: list[Orbit], steps: int) -> str:
    """Why a branch ended: it reached the stops (grazing: past it the orbit impacts, which the
    smooth-contact shooting does not follow), the step budget, or a failed Newton step.

    Parameters
    ----------
    orbits : list of Orbit
        The branch.
    steps : int
        Its step budget.

    Returns
    -------
    str
        No orbit, "grazing: ...", "step budget", or "stalled at ...".

    Examples
    --------
    >>> from rom.dynamics.orbits import branch_end
    >>> branch_end([], 20)
    'no orbit converged next to the Hopf point'
    """
    if not orbits:
        return "no orbit converged next to the Hopf point"
    last = orbits[-1]
    if last.grazing:
        return f"grazing: the orbit reaches a stop at {last.flow_lpm:.3f} L/min"
    if len(orbits) >= steps:
        return "step budget"
    peak = "" if last.trace is None else f" of a {1e3 * last.trace[:, 0].max():.3f} mm peak"
    return (f"stalled at {last.flow_lpm:.3f} L/min (x pp {last.x_pp_mm:.3f} mm{peak}): the "
            "orbit is closing in on a stop")


def folds(orbits: list[Orbit]) -> list[float]:
    """Flows where the branch turns back (fold of cycles), by a parabola through the three
    orbits around each turn.

    Parameters
    ----------
    orbits : list of Orbit
        The branch, in order.

    Returns
    -------
    list of float
        The fold flows [L/min] (the vertex of the flow as a parabola in x_pp_mm).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.dynamics.orbits import Orbit, folds
    >>> branch = [Orbit(q, 1e-3, np.zeros(3), np.ones(3), a, 0, 0, 0)
    ...           for q, a in ((9.0, 0.1), (10.0, 0.2), (9.0, 0.3))]
    >>> [round(q, 6) for q in folds(branch)]
    [10.0]
    """
    q = np.array([o.flow_lpm for o in orbits])
    out: list[float] = []
    for i in range(1, len(q) - 1):
        if (q[i] - q[i - 1]) * (q[i + 1] - q[i]) < 0:
            amp = np.array([orbits[j].x_pp_mm for j in (i - 1, i, i + 1)])
            c = np.polyfit(amp, q[i - 1:i + 2], 2)
            out.append(float(np.polyval(c, -c[1] / (2 * c[0]))) if c[0] != 0 else float(q[i]))
    return out


__all__ = ["Orbit", "Shooter", "FD_STEP", "MAX_EVALUATIONS", "HALVINGS", "continue_cycles",
           "follow", "branch_end", "folds"]
