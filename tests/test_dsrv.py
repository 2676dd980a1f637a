"""The second valve type, `dsrv` (a direct spring-operated relief valve on a reservoir): its
linear analysis against the closed-form Hopf boundary of the literature, its Jacobian against
finite differences, its equilibrium, its compiled runs against scipy's Radau, and the seam:
registry, dispatch, design files and a model that refuses another valve's designs."""

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

import rom
from rom import Design
from rom.valves import ValveTypeError, valve_names, valve_of, valve_type
from rom.valves.dsrv.design import DsrvDesign
from rom.valves.dsrv.model import (
    equilibrium,
    groups,
    jacobian,
    linearize,
    open_lift,
    rhs,
    routh_hopf,
)

DSRV = valve_type("dsrv")


def _random_designs(rng, n):
    """Dimensional designs over wide ranges (log-uniform)."""
    def lu(lo, hi):
        return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))

    return [DsrvDesign(seat_diameter_mm=lu(2, 20), poppet_mass_g=lu(1, 100),
                       damping_n_s_per_m=lu(1, 500), spring_rate_n_per_mm=lu(2, 200),
                       spring_preload_mm=lu(1, 20), max_stroke_mm=lu(0.5, 10),
                       reservoir_volume_cm3=lu(5, 2000), bulk_modulus_mpa=lu(500, 2000),
                       discharge_coeff=rng.uniform(0.5, 0.9), fluid_temp_c=rng.uniform(0, 80))
            for _ in range(n)]


def _closed_form_hopf(d):
    """Hopf flows [L/min] and frequencies [Hz] from the nondimensional closed form alone:
    roots in the lift y of (kappa + beta f_p)(1 + kappa beta f_p) = beta (f_p + f_y)."""
    g = {k: float(v[0]) for k, v in groups(DSRV.params(d)).items()}
    k_, b, dl = g["kappa"], g["beta"], g["delta"]

    def h(y):
        return float(routh_hopf(k_, b, dl, np.array([y]))[0][0])

    ys = np.geomspace(1e-9, g["Y"], 4000)
    hs = np.array([h(y) for y in ys])
    out = []
    for i in np.flatnonzero(np.sign(hs[:-1]) != np.sign(hs[1:])):
        y = brentq(h, ys[i], ys[i + 1], xtol=1e-16, rtol=1e-15)
        q = y * np.sqrt(y + dl)
        omega = np.sqrt(1 + k_ * b * y / (2 * np.sqrt(y + dl)))
        out.append((q * g["Q_r"] * 6e4, omega * g["omega0"] / (2 * np.pi)))
    return out


def test_the_linear_analysis_finds_the_closed_form_hopf_points_of_random_designs():
    rng = np.random.default_rng(8)
    checked = 0
    for d in _random_designs(rng, 400):
        closed = _closed_form_hopf(d)
        if not closed:
            continue
        q_lo = min(q for q, _ in closed) / 50
        found = DSRV.hopf_flows_lpm(d, lo_lpm=q_lo)
        assert len(found) == len(closed), d
        for (q, f), h in zip(closed, found):
            assert h["flow_lpm"] == pytest.approx(q, rel=1e-6)
            assert h["freq_hz"] == pytest.approx(f, rel=1e-6)
            # and the public query: the margin vanishes there, at that frequency
            ls = rom.linear_stability(d.replace(flow_lpm=h["flow_lpm"]))
            assert abs(ls.margin) < 1e-6 and ls.freq_hz == pytest.approx(f, rel=1e-6)
        checked += 1
        if checked == 120:
            break
    assert checked == 120


def test_the_small_lift_limit_of_the_boundary_is_kappa_equal_beta_sqrt_delta():
    d = DsrvDesign()
    g = {k: float(v[0]) for k, v in groups(DSRV.params(d)).items()}
    c_crit = g["beta"] * np.sqrt(g["delta"]) * np.sqrt(d.spring_rate_n_per_mm * 1e3
                                                       * d.poppet_mass_g * 1e-3)
    tiny = 1e-4 * g["Q_r"] * 6e4  # a flow just above cracking
    assert rom.linear_stability(d.replace(damping_n_s_per_m=0.98 * c_crit,
                                          flow_lpm=tiny)).margin < 0
    assert rom.linear_stability(d.replace(damping_n_s_per_m=1.02 * c_crit,
                                          flow_lpm=tiny)).margin > 0


def test_the_nondimensional_polynomial_is_the_dimensional_jacobians():
    rng = np.random.default_rng(3)
    for d in _random_designs(rng, 20):
        p = DSRV.params(d.replace(flow_lpm=float(rng.uniform(1, 50))))
        eq, lam, *_ = linearize(p)
        if eq.on_stop[0]:
            continue
        g = {k: float(v[0]) for k, v in groups(p).items()}
        y = float(open_lift(np.array([g["q"]]), np.array([g["delta"]]))[0])
        f_y, f_p = np.sqrt(y + g["delta"]), y / (2 * np.sqrt(y + g["delta"]))
        coeffs = [1, g["kappa"] + g["beta"] * f_p, 1 + g["kappa"] * g["beta"] * f_p,
                  g["beta"] * (f_p + f_y)]
        assert np.sort_complex(np.roots(coeffs)) == pytest.approx(
            np.sort_complex(lam[0] / g["omega0"]), rel=1e-8, abs=1e-10)


def test_equilibrium_balances_forces_and_flows_open_and_on_the_stop():
    for d in (DsrvDesign(), DsrvDesign(flow_lpm=400.0)):
        p = DSRV.params(d)
        eq = equilibrium(p)
        dy = rhs(0.0, eq.y, p)[0]
        scale = np.array([1.0, p.A[0] * eq.p[0] / p.m[0], p.E[0] / p.V[0] * p.Q[0]])
        assert np.abs(dy / scale).max() < 1e-9
    assert equilibrium(DSRV.params(DsrvDesign(flow_lpm=400.0))).on_stop[0]
    r = rom.evaluate(DsrvDesign(), simulate=False)
    assert r["cracking_pressure_mpa"].iloc[0] == pytest.approx(
        20e3 * 5e-3 / (np.pi / 4 * 4e-3 ** 2) / 1e6)
    assert r["accumulation_pct"].iloc[0] > 0


def test_the_jacobian_is_the_finite_difference_of_the_right_hand_side():
    rng = np.random.default_rng(5)
    for d in _random_designs(rng, 10):
        p = DSRV.params(d)
        for x_frac in (0.3, 0.8, 1.05, -0.02):  # open, near the stop, in the stop, on the seat
            y = np.array([[x_frac * p.X[0], 0.01, 1.3 * p.k[0] * p.x0[0] / p.A[0]]])
            j = jacobian(0.0, y, p)[0]
            fd = np.empty((3, 3))
            for c in range(3):
                h = 1e-7 * max(abs(y[0, c]), 1e-6 if c == 0 else 1e-3)
                up, dn = y.copy(), y.copy()
                up[0, c] += h
                dn[0, c] -= h
                fd[:, c] = (rhs(0.0, up, p)[0] - rhs(0.0, dn, p)[0]) / (2 * h)
            assert j == pytest.approx(fd, rel=1e-5, abs=1e-6 * np.abs(fd).max())


def test_the_compiled_runs_agree_with_radau_and_count_the_chatter():
    ds = [DsrvDesign(flow_lpm=q) for q in (3.0, 8.0, 30.0)]
    fast = DSRV.evaluate(ds, t_end_s=0.06)
    ref = DSRV.evaluate(ds, t_end_s=0.06, method="reference")
    assert fast["self_excited"].tolist() == [True, True, False]
    assert (fast["impacts"] > 0).iloc[:2].all()  # it chatters on its seat below its Hopf flow
    assert fast["impacts"].tolist() == ref["impacts"].tolist()
    for c in ("x_pp_mm", "p_in_pp_mpa"):
        assert fast[c].to_numpy() == pytest.approx(ref[c].to_numpy(), rel=0.01, abs=1e-4)
    assert fast["p_in_mean_mpa"].to_numpy() == pytest.approx(ref["p_in_mean_mpa"].to_numpy(),
                                                             rel=1e-3)
    assert fast["tone_freq_hz"].iloc[0] == pytest.approx(fast["freq_hz"].iloc[0], rel=0.05)


def test_the_seam_registry_dispatch_and_design_files(tmp_path):
    assert {"poppet", "dsrv"} <= set(valve_names())
    assert valve_type("poppet").design_class is Design
    with pytest.raises(ValveTypeError, match=r"valve='dsvr'.*did you mean 'dsrv'"):
        valve_type("dsvr")
    d = Design.from_dict({"valve": "dsrv", "damping_n_s_per_m": 80.0})
    assert isinstance(d, DsrvDesign) and d.damping_n_s_per_m == 80.0
    path = d.to_toml(tmp_path / "relief.toml")
    assert 'valve = "dsrv"' in path.read_text()
    assert Design.from_toml(path) == d
    frame = pd.DataFrame({"valve": ["dsrv", "dsrv"], "flow_lpm": [5.0, 30.0]})
    out = rom.evaluate(frame, simulate=False)
    assert out["stability_margin"].iloc[0] < 0 < out["stability_margin"].iloc[1]
    with pytest.raises(ValveTypeError, match="several valve types"):
        valve_of(pd.DataFrame({"valve": ["dsrv", "poppet"]}))
    with pytest.raises(rom.InvalidDesignError, match="poppet_mass_g=-1 is outside"):
        DsrvDesign(poppet_mass_g=-1)
    with pytest.raises(rom.InvalidDesignError, match="did you mean 'poppet_mass_g'"):
        DsrvDesign.from_dict({"popet_mass_g": 3.0})
    bad = rom.evaluate(pd.DataFrame({"valve": ["dsrv"], "flow_lpm": [-1.0]}), simulate=False)
    assert bad["status"].iloc[0] != "ok" and "flow_lpm=-1" in bad["message"].iloc[0]
    assert rom.equilibrium(DsrvDesign()).p1_mpa == pytest.approx(
        out := rom.evaluate(DsrvDesign(), simulate=False)["p_in_mpa"].iloc[0])
    del out


def test_partial_rows_run_options_and_params_are_checked_as_the_poppets():
    from rom.valves.dsrv.ramp import ramp_windows
    from rom.valves.dsrv.run import design_frame
    from rom.valves.dsrv.valve import DSRV

    mixed = design_frame([DsrvDesign(flow_lpm=30.0), {"flow_lpm": 5.0}])  # defaults per row
    assert mixed.notna().all().all() and list(mixed["flow_lpm"]) == [30.0, 5.0]
    with pytest.raises(rom.WorkbenchError, match=r"t_end_s=0.0 is outside .*0.002, 10\] s"):
        rom.evaluate(DsrvDesign(), t_end_s=0.0)
    with pytest.raises(rom.WorkbenchError, match=r"fs_hz=10.0 is outside"):
        rom.valves.dsrv.run.evaluate(DsrvDesign(), fs_hz=10.0)
    with pytest.raises(rom.WorkbenchError, match="lo_lpm='5' must be a finite number"):
        ramp_windows(DSRV, DsrvDesign(), "5", 20.0, 500.0)
    with pytest.raises(rom.InvalidDesignError, match="flow_lpm=-1 is outside"):
        DSRV.params({"flow_lpm": -1.0})


def test_a_model_trained_on_the_poppet_refuses_dsrv_designs(wb):
    with pytest.raises(ValveTypeError, match="trained on 'poppet'.*'dsrv'"):
        wb.predict(DsrvDesign())
    with pytest.raises(ValveTypeError, match="'dsrv'"):
        wb.surrogate.predict(pd.DataFrame({"valve": ["dsrv"]}))
    assert wb.manifest.get("valve", "poppet") == "poppet"
