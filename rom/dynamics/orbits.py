"""Periodic orbits solved for directly: single shooting on the valve's own vector field
(ripple off), with scipy's LSODA and the exact Jacobian over one period, Newton on the
initial state, the period and (in continuation) the flow, and the Floquet multipliers from
the monodromy matrix (the variational equations off the contacts, central differences of
the flow map on them: Shooter.orbit).

Unknowns z = (y0 scaled, T [ms], Q [L/min]); equations: phi_T(y0) - y0 = 0 (scaled), the
phase condition (y0 - y_ref) . f(y_ref) = 0 (y0 on the plane through the previous orbit's
start, across its flow) and, in continuation, the pseudo-arclength condition. The branch
is followed in the flow from a Hopf point (rom.dynamics.hopf): a fold of cycles is where Q
turns back along the branch (a Floquet multiplier crosses +1 there)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp


@dataclass
class Orbit:
    flow_lpm: float
    period_s: float
    y0: np.ndarray  # a point of the orbit (SI states)
    multipliers: np.ndarray  # Floquet multipliers (the trivial one near 1 included)
    x_pp_mm: float
    p_in_min_mpa: float
    p_in_max_mpa: float
    p_in_mean_mpa: float
    converged: bool = True
    trace: np.ndarray = field(default=None, repr=False)  # (T, k) states over one period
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
    """The flow map of one valve design family (a design whose flow varies)."""

    def __init__(self, valve, design, rtol: float = 1e-9, method: str = "LSODA"):
        self.valve, self.design, self.rtol, self.method = valve, design, rtol, method
        self.stroke_m = float(valve.params(design).X[0])
        self.scale = valve.autonomous(design)[2]
        self._cache = {}

    def field(self, flow_lpm: float):
        """(f, y_eq, J) of the design at this flow (the last few kept)."""
        key = float(flow_lpm)
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            f, y_eq, _, jac = self.valve.autonomous(self.design.replace(flow_lpm=key))
            self._cache[key] = (f, y_eq, jac)
        return self._cache[key]

    def flow_map(self, y0, period_s: float, flow_lpm: float, dense: bool = False):
        """One run over period_s from y0. A run that needs more than MAX_EVALUATIONS of the
        field (a Newton guess far off any orbit, e.g. past a fold) is a RuntimeError: the
        corrector then shortens its step instead of waiting."""
        f, _, jac = self.field(flow_lpm)
        count = [0]

        def rhs(t, y):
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

    def residual(self, y0s, period_s, flow_lpm, y_ref, f_ref):
        """(phi_T(y0) - y0 scaled, phase condition) for scaled y0s."""
        y0 = y0s * self.scale
        end = self.flow_map(y0, period_s, flow_lpm).y[:, -1]
        return np.concatenate([(end - y0) / self.scale, [np.dot(y0s - y_ref, f_ref)]])

    def monodromy(self, y0, period_s, flow_lpm, h: float = 1e-5) -> np.ndarray:
        n = len(y0)
        m = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = h * self.scale[j]
            up = self.flow_map(y0 + e, period_s, flow_lpm).y[:, -1]
            dn = self.flow_map(y0 - e, period_s, flow_lpm).y[:, -1]
            m[:, j] = (up - dn) / (2 * h) / self.scale  # scaled states
        return m

    def orbit(self, y0, period_s, flow_lpm, converged=True) -> Orbit:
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

    def variational(self, y0, period_s, flow_lpm) -> np.ndarray:
        """The monodromy matrix (scaled states) from the variational equations
        dPhi/dt = J(y) Phi, Phi(0) = I, integrated with the orbit."""
        f, _, jac = self.field(flow_lpm)
        n = len(y0)

        def rhs(t, z):
            j = jac(z[:n])
            return np.concatenate([f(z[:n]), (j @ z[n:].reshape(n, n)).ravel()])

        def rhs_jac(t, z):  # the cross terms (second derivatives) left out: the solver's
            j = jac(z[:n])   # Newton matrix only
            return np.block([[j, np.zeros((n, n * n))],
                             [np.zeros((n * n, n)), np.kron(j, np.eye(n))]])

        z0 = np.concatenate([np.asarray(y0, float), np.eye(n).ravel()])
        atol = np.concatenate([self.rtol * self.scale, np.full(n * n, self.rtol)])
        sol = solve_ivp(rhs, (0.0, period_s), z0, method=self.method, jac=rhs_jac,
                        rtol=self.rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(sol.message)
        phi = sol.y[n:, -1].reshape(n, n)
        return phi * self.scale[None, :] / self.scale[:, None]


def _mean(t, v):
    return float(np.trapezoid(v, t) / (t[-1] - t[0]))


# The finite-difference step of Newton's Jacobian in scaled units: the flow map at rtol 1e-9
# is noisy below about 1e-6 (an integrator's step sequence changes with the start), so a
# smaller step differentiates the noise.
FD_STEP = 1e-5
MAX_EVALUATIONS = 100_000  # of the field in one period's run (about 3,000 on an orbit)
HALVINGS = 6  # of a failed continuation step (a fold needs steps far shorter than ds)


def _newton(fun, z, jac_step, tol=1e-9, max_iter=8, floor=1e-6):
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


def continue_cycles(valve, design, hopf, ds: float = 0.05, steps: int = 60,
                    flow_range=(0.5, 30.0), amplitude0: float = 0.02,
                    ds_max: float = 0.6) -> list[Orbit]:
    """The branch of cycles born at `hopf` (a rom.dynamics.hopf.HopfPoint), by
    pseudo-arclength continuation in (scaled orbit, period, flow): the orbits, in order.
    It stops outside flow_range, after `steps`, or where Newton fails."""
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


def follow(sh: Shooter, u, tangent, ds0: float, ds: float, steps: int, flow_range,
           ds_max: float) -> list[Orbit]:
    """Pseudo-arclength continuation from u = (scaled orbit start, period [ms], flow) along
    `tangent`, the first step ds0 long: the orbits, in order (continue_cycles from a Hopf
    point, rom.dynamics.settled from a settled run's cycle)."""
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

        def arc(w, pred=pred, tangent=tangent, y_ref=y_ref, f_ref=f_ref):
            r = sh.residual(w[:n], w[n] / 1e3, w[-1], y_ref, f_ref)
            return np.concatenate([r, [np.dot(w - pred, tangent)]])

        w, ok = _newton(arc, pred, steps_j)
        # a period that jumps (to twice its value: the same orbit run twice) is another
        # solution of the same equations, not the branch's next orbit
        # nor is a corrector that lands farther from its prediction than the step is long:
        # it jumped to another branch
        ok = ok and 0.7 < w[n] / u[n] < 1.4 and np.linalg.norm(w - pred) <= ds_now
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
    smooth-contact shooting does not follow), the step budget, or a failed Newton step."""
    if not orbits:
        return "no orbit converged next to the Hopf point"
    last = orbits[-1]
    if last.grazing:
        return f"grazing: the orbit reaches a stop at {last.flow_lpm:.3f} L/min"
    if len(orbits) >= steps:
        return "step budget"
    return (f"stalled at {last.flow_lpm:.3f} L/min (x pp {last.x_pp_mm:.3f} mm of a "
            f"{1e3 * last.trace[:, 0].max():.3f} mm peak): the orbit is closing in on a stop")


def folds(orbits: list[Orbit]) -> list[float]:
    """Flows where the branch turns back (fold of cycles), by a parabola through the three
    orbits around each turn."""
    q = np.array([o.flow_lpm for o in orbits])
    out = []
    for i in range(1, len(q) - 1):
        if (q[i] - q[i - 1]) * (q[i + 1] - q[i]) < 0:
            amp = np.array([orbits[j].x_pp_mm for j in (i - 1, i, i + 1)])
            c = np.polyfit(amp, q[i - 1:i + 2], 2)
            out.append(float(np.polyval(c, -c[1] / (2 * c[0]))) if c[0] != 0 else float(q[i]))
    return out


__all__ = ["Orbit", "Shooter", "FD_STEP", "MAX_EVALUATIONS", "HALVINGS", "continue_cycles",
           "follow", "branch_end", "folds"]
