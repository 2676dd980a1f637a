"""Hopf points and their criticality, and cycles by shooting and continuation, on both valve
types: the first Lyapunov coefficient on a normal form, the nominal's supercritical Hopf at
its exact flow, the bistable design's subcritical one, the dsrv's branch of stable cycles
against a long simulation."""

import sys
from pathlib import Path

import numpy as np
import pytest

from rom import Design
from rom.dynamics.hopf import hopf_points, lyapunov
from rom.dynamics.orbits import continue_cycles
from rom.valves import valve_type

# the rig benchmark's bistable design (hard-excited in the dataset), one definition shared
# with benchmarks/bench_rig.py
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from bench_rig import BISTABLE  # noqa: E402

POPPET, DSRV = valve_type("poppet"), valve_type("dsrv")


class _NormalForm:
    """x' = -y + a x r^2, y' = x + a y r^2: l1 = 2a with a unit critical eigenvector."""

    def __init__(self, a):
        self.a = a

    def autonomous(self, design):
        a = self.a

        def f(z):
            return np.array([-z[1] + a * z[0] * (z @ z), z[0] + a * z[1] * (z @ z)])
        return f, np.zeros(2), np.ones(2), None


@pytest.mark.parametrize("a", [-1.0, 0.25])
def test_the_first_lyapunov_coefficient_of_the_normal_form(a):
    assert lyapunov(_NormalForm(a), None) == pytest.approx(2 * a, rel=1e-6)


def test_the_nominal_hopf_is_at_the_exact_flow_and_supercritical():
    (h,) = hopf_points(POPPET, Design(fluid_temp_c=40.0), 2.0, 12.0)
    assert h.flow_lpm == pytest.approx(6.64, abs=0.01) and h.criticality == "supercritical"
    assert h.kind == "gains stability"  # stable above its Hopf flow, as the rig sees it
    assert abs(POPPET.linear_stability(Design(fluid_temp_c=40.0, flow_lpm=h.flow_lpm)
                                       ).margin) < 1e-8


def test_the_bistable_design_has_a_subcritical_hopf():
    (h,) = hopf_points(POPPET, BISTABLE, 2.0, 12.0)
    assert h.criticality == "subcritical" and h.lyapunov > 0


def test_the_dsrv_hopf_points_are_its_closed_form_ones_and_its_cycles_those_of_a_long_run(
        full):
    d = DSRV.design()
    (h,) = hopf_points(DSRV, d, 1.0, 60.0)
    (closed,) = DSRV.hopf_flows_lpm(d)
    assert h.flow_lpm == pytest.approx(closed["flow_lpm"], rel=1e-8)
    assert h.criticality == "supercritical"
    orbits = continue_cycles(DSRV, d, h, ds=0.05, steps=3 if full else 2)
    smooth = [o for o in orbits if not o.grazing]  # the branch reaches the seat very soon
    assert smooth and all(o.stable and o.flow_lpm < h.flow_lpm for o in smooth)
    assert orbits[0].freq_hz == pytest.approx(h.freq_hz, rel=0.01)
    o = smooth[-1]  # a run started on the orbit stays on it: its period and amplitude
    t, y = DSRV.simulate(d.replace(flow_lpm=o.flow_lpm), t_end_s=20 * o.period_s, y0=o.y0)
    tail = t >= 10 * o.period_s
    assert np.ptp(y[tail, 0]) * 1e3 == pytest.approx(o.x_pp_mm, rel=0.01)
    xc = y[tail, 0] - y[tail, 0].mean()
    up = np.flatnonzero((xc[:-1] < 0) & (xc[1:] >= 0))
    assert (len(up) - 1) / (t[tail][up[-1]] - t[tail][up[0]]) == pytest.approx(o.freq_hz,
                                                                                rel=0.01)


def _released_long_run(design, flow_lpm, t_end_s=0.3, fs_hz=200_000.0):
    """What waiting finds, on the workbench's own compiled integrator (independent of the
    shooting's scipy runs): the ripple-off run released from the stroke limit; over its last
    third the period (upward crossings of the mean) and the x peak-to-peak [mm]."""
    from rom.batch import prepare
    from rom.physics.attractors import released_state
    from rom.physics.equilibrium import solve_equilibrium
    from rom.solvers import integrator

    p = prepare(design.replace(flow_lpm=flow_lpm, ripple_pct=0.0), strict=True).params
    run = integrator("fast")(p, released_state(p, solve_equilibrium(p)), 0.0, t_end_s, fs_hz,
                             record_from=2 * t_end_s / 3)
    x = run.y[0, :, 0]
    xm = 0.5 * (x.max() + x.min())
    up = np.flatnonzero((x[:-1] < xm) & (x[1:] >= xm))
    tc = run.t[up] + (xm - x[up]) / (x[up + 1] - x[up]) * (run.t[up + 1] - run.t[up])
    return float(np.median(np.diff(tc))), float(np.ptp(x) * 1e3)


def test_a_cycle_solved_for_is_the_cycle_a_long_run_settles_on():
    """The bistable design at 9.5 L/min (its equilibrium stable): released from the stroke
    limit it rings on a large cycle. Shooting finds that cycle exactly (stable, impacting)
    and it is the one the compiled integrator settles on after 0.3 s."""
    from rom.dynamics.settled import settled_cycle

    o = settled_cycle(POPPET, BISTABLE, 9.5)
    assert o is not None and o.stable and o.grazing
    assert o.p3_pp_mpa > 0 and o.p_in_max_mpa > o.p_in_mean_mpa > o.p_in_min_mpa
    period, x_pp = _released_long_run(BISTABLE, 9.5)
    assert o.period_s == pytest.approx(period, rel=0.01)
    assert o.x_pp_mm == pytest.approx(x_pp, rel=0.01)
    assert POPPET.linear_stability(BISTABLE.replace(flow_lpm=9.5)).margin > 0  # bistable


def test_the_bistable_fold_of_cycles_is_the_ramps_quench():
    """The subcritical Hopf's unstable branch and the settled stable branch meet at a fold of
    cycles within 0.2 L/min of the slow ramps' quench (10.2 L/min, benchmarks/bench_rig.py);
    above it a release from the stroke limit comes to rest."""
    from rom.dynamics import bifurcation
    from rom.dynamics.settled import settled_cycle

    r = bifurcation(BISTABLE, 2.0, 12.0, steps=30)
    (h,) = r.hopf
    assert h.criticality == "subcritical"
    fold = r.fold_lpm()
    assert fold is not None and abs(fold - 10.2) <= 0.2
    assert any(o.stable for br in r.settled for o in br)
    assert not any(o.stable for o in r.branches[0][1:6])  # born unstable
    assert settled_cycle(POPPET, BISTABLE, fold + 0.3) is None
    points = r.special_points()
    assert (points["point"] == "fold of cycles").any()


def test_the_bistable_region_over_a_second_field(tmp_path):
    """bistable_region: a row per value of the field with the Hopf and fold flows (none in a
    flow range without a Hopf point); the flow itself is refused as the second field."""
    from rom.dynamics.region import bistable_region, plot_region
    from rom.errors import InvalidOptionError

    d = Design(fluid_temp_c=40.0)
    r = bistable_region(d, "orifice_diameter_mm", [1.8, 2.0], 10.0, 12.0)
    assert list(r["orifice_diameter_mm"]) == [1.8, 2.0]
    assert r["hopf_lpm"].isna().all() and r["bistable_from_lpm"].isna().all()
    plot_region(r, "orifice_diameter_mm", tmp_path / "region.png")
    assert (tmp_path / "region.png").stat().st_size > 0
    with pytest.raises(InvalidOptionError, match="other than flow_lpm"):
        bistable_region(d, "flow_lpm", [1.0], 2.0, 12.0)


def test_the_map_draws_the_computed_region_and_refuses_it_without_the_flow(tmp_path,
                                                                          monkeypatch):
    from studies.analyses import stability_map
    from studies.analyses.common import AnalysisError

    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path))
    r = stability_map("orifice_diameter_mm", "flow_lpm", {"fluid_temp_c": 40.0}, grid=5,
                      x_range=(1.8, 1.9), y_range=(10.0, 12.0), continuation=2, name="m")
    assert len(r.extra["region"]) == 2 and (r.folder / "region.csv").is_file()
    assert (r.folder / "plots" / "map.png").stat().st_size > 0
    with pytest.raises(AnalysisError, match="put flow_lpm on one axis"):
        stability_map("orifice_diameter_mm", "spool_mass_g", grid=5, continuation=2,
                      write=False)
