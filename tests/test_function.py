"""What the valve is for (docs/physics.md §6): the supply-flow profile in both integrators, the
opening transient against the independent implementation's figures, cracking pressure,
stroke reserve and margin mode, and the spec check."""
import numpy as np
import pandas as pd
import pytest

from rom import Design, evaluate
from rom.batch import prepare
from rom.errors import InvalidOptionError
from rom.physics.function import step_figures
from rom.physics.supply import LPM, FlowProfile
from rom.solvers import integrate_fast, integrate_reference, rest_state
from rom.transient import flow_step, opening_transient
from studies.common import Envelope
from studies.spec import SpecConfig, resolve, static_check, static_constraints, transient_check


def _params(**kw):
    return prepare(Design(**kw)).params.without_ripple()


def test_a_constant_profile_is_the_steady_supply_bit_for_bit():
    p = prepare([Design(), Design(orifice_diameter_mm=2.5)]).params
    a = integrate_fast(p, rest_state(p), 0.0, 0.02, 50_000.0)
    b = integrate_fast(p, rest_state(p), 0.0, 0.02, 50_000.0, profile=FlowProfile.constant(p))
    np.testing.assert_array_equal(a.y, b.y)


@pytest.mark.parametrize("integrate", [integrate_fast, integrate_reference])
def test_a_slow_ramp_ends_on_the_equilibrium_of_the_final_flow(integrate):
    # mass conservation at the end of a ramp: every flow equals Q_B, so p1 -> p1_eq(Q_B)
    p = _params(flow_lpm=9.0, fluid_temp_c=40.0)
    prof = FlowProfile.ramp(np.array([4.0 * LPM]), p.Q0, 0.0, 0.02)
    from rom.physics.stability import linearize

    eq_a = linearize(prepare(Design(flow_lpm=4.0, fluid_temp_c=40.0)).params).eq
    run = integrate(p, eq_a.y, 0.0, 0.12, 50_000.0, profile=prof)
    eq_b = linearize(p).eq
    assert run.status[0] == "ok"
    np.testing.assert_allclose(run.y[0, -1, 2], eq_b.p1[0], rtol=2e-3)
    np.testing.assert_allclose(run.y[0, -1, 0], eq_b.x[0], rtol=2e-2)


def test_the_fast_kernel_lands_on_the_profile_breakpoints():
    # a staircase with sharp corners: fast and reference agree closely only if no step of
    # the fast integrator straddles a kink
    p = _params(flow_lpm=7.0, fluid_temp_c=40.0, orifice_diameter_mm=1.4)
    t = [0.0, 0.0005, 0.01, 0.0105, 0.02, 0.0201]
    q = np.array([2.0, 6.0, 6.0, 9.0, 9.0, 5.0]) * LPM
    prof = FlowProfile.shared(t, q, 1)
    from rom.physics.stability import linearize

    y0 = linearize(prepare(Design(flow_lpm=2.0, fluid_temp_c=40.0,
                                  orifice_diameter_mm=1.4)).params).eq.y
    fast = integrate_fast(p, y0, 0.0, 0.03, 50_000.0, profile=prof)
    ref = integrate_reference(p, y0, 0.0, 0.03, 50_000.0, profile=prof)
    err = np.abs(fast.y[0, :, 2] - ref.y[0, :, 2]).max() / np.ptp(ref.y[0, :, 2])
    assert err < 0.02, err


def test_opening_transient_matches_the_independent_implementation():
    # an independent LSODA: 1.8 mm 164 % / 64 ms, 1.2 mm 264 % / 2.5 ms, 2.5 mm never settles
    ds = [Design(fluid_temp_c=40.0, orifice_diameter_mm=d) for d in (1.8, 1.2, 2.5)]
    f = opening_transient(ds).figures
    assert f["status"].eq("ok").all()
    assert f["overshoot_pct"][0] == pytest.approx(164, abs=4)
    assert f["settling_ms"][0] == pytest.approx(64, rel=0.05)
    assert f["overshoot_pct"][1] == pytest.approx(264, abs=6)
    assert f["settling_ms"][1] == pytest.approx(2.5, abs=0.3)
    assert not f["settled"][2] and np.isnan(f["settling_ms"][2])
    assert (f["p1_peak_mpa"] > f["p1_to_mpa"]).all()


def test_opening_transient_fast_against_reference():
    d = Design(fluid_temp_c=40.0)
    fast = opening_transient(d).figures.iloc[0]
    ref = opening_transient(d, method="reference").figures.iloc[0]
    assert abs(fast["overshoot_pct"] - ref["overshoot_pct"]) < 5
    assert fast["settling_ms"] == pytest.approx(ref["settling_ms"], rel=0.1)


def test_a_step_from_an_unstable_flow_starts_on_the_limit_cycle():
    # 2.5 mm at 4 L/min is self-excited: the step starts from its cycle, not its equilibrium
    r = flow_step(Design(orifice_diameter_mm=2.5, fluid_temp_c=40.0), 4.0, 6.0, rise_ms=2,
                  duration_ms=20)
    x = r.y[0, : int(0.002 * 50_000), 0]
    assert np.ptp(x) > 0.1e-3  # moving from the first sample
    assert r.figures["p1_from_mpa"][0] > 0.5


def test_step_figures_of_a_known_signal():
    t = np.linspace(0, 0.1, 5001)
    # 0 -> 1 with 50 % overshoot decaying as exp(-t / 5 ms)
    y = 1 - np.exp(-t / 5e-3) * np.cos(2 * np.pi * 100 * t) + 0.0
    f = step_figures(t, y[None] * 1e6 + 1e6, np.array([1e6]), np.array([2e6]))
    expect_settle = t[np.abs(y - 1) > 0.02][-1] * 1e3
    assert f["settling_ms"][0] == pytest.approx(expect_settle, abs=0.03)
    assert f["overshoot_pct"][0] == pytest.approx(100 * (y.max() - 1), rel=1e-9)
    assert f["settled"][0]
    still = step_figures(t, (1 + 0.1 * np.sin(2 * np.pi * 50 * t))[None], np.array([0.0]),
                         np.array([1.0]))
    assert not still["settled"][0] and np.isnan(still["settling_ms"][0])


def test_cracking_pressure_is_the_zero_flow_limit_of_the_inlet_pressure():
    d = Design()
    ev = evaluate([d, d.replace(flow_lpm=0.05)], simulate=False)
    assert ev["cracking_pressure_mpa"][0] == pytest.approx(0.5 + 24 / 19.635, rel=1e-4)
    assert ev["p_in_mpa"][1] == pytest.approx(ev["cracking_pressure_mpa"][1], rel=0.01)


def test_stroke_reserve_and_margin_mode_on_and_off_the_stop():
    ev = evaluate([Design(), Design(flow_lpm=12.0, fluid_temp_c=0.0)], simulate=False)
    assert ev["stroke_reserve"][0] == pytest.approx(1 - ev["x_eq_mm"][0] / 1.0)
    assert ev["margin_mode"][0] == "valve"
    assert ev["on_stop"][1] and ev["stroke_reserve"][1] <= 0
    assert ev["margin_mode"][1] == "contact"  # the 7.6 kHz contact mode sets that margin
    assert ev["freq_hz"][1] > 5000


@pytest.mark.parametrize("value", [0.05, 0.0101, float("nan"), -1.0])
def test_record_from_outside_the_run_is_refused_not_written_out_of_bounds(value):
    p = prepare(Design()).params
    for integrate in (integrate_fast, integrate_reference):
        with pytest.raises(InvalidOptionError, match="record_from"):
            integrate(p, rest_state(p), 0.0, 0.01, 5e4, record_from=value)
    with pytest.raises(InvalidOptionError, match="record_from"):
        integrate_fast(p, rest_state(p), 0.0, 0.01, 5e4, record_from=value, stepping="ros2")


def test_record_from_at_the_end_keeps_one_sample():
    p = prepare(Design()).params
    for stepping in ("ros34pw2", "ros2"):
        run = integrate_fast(p, rest_state(p), 0.0, 0.01, 5e4, record_from=0.01,
                             stepping=stepping)
        assert run.y.shape == (1, 1, 5) and np.isfinite(run.y).all()


def test_evaluate_refuses_record_from_past_the_end():
    with pytest.raises(InvalidOptionError, match="record_from"):
        evaluate([Design(), Design(orifice_diameter_mm=2.5)], t_end_s=0.05, free_run_s=0.02,
                 solver_options={"record_from": 5})


@pytest.fixture(scope="module")
def limits():
    return resolve(SpecConfig.parse({}), env=Envelope())


def test_the_nominal_holds_its_own_spec(limits):
    s = static_check(Design(), Envelope(), limits).iloc[0]
    assert s["static_ok"] and s["failures"] == []
    assert 1.75 < s["p_in_min_mpa"] < s["p_in_max_mpa"] < 2.13  # independent run: 1.76-2.12
    assert s["on_stop_points"] == 1  # 12 L/min, 0 degC touches the stop and still regulates
    t = transient_check(Design(), limits).iloc[0]
    assert t["transient_ok"]


def test_a_design_on_its_stop_at_rated_flow_is_out_of_spec(limits):
    # the kind of answer the old search gave: quiet because pinned to the stroke limit
    pinned = Design(orifice_diameter_mm=1.2, max_stroke_mm=0.5, seat_diameter_mm=4.2)
    s = static_check(pinned, Envelope(), limits).iloc[0]
    assert not s["reserve_ok"] and not s["static_ok"]
    text = " ".join(s["failures"])
    assert "on its stroke limit at 7 L/min" in text
    assert "p_in" in text and "> 2.18 MPa" in text
    c = static_constraints(static_check(pinned, Envelope(), limits, with_text=False), limits)
    assert c["stroke_reserve"][0] > 0 and c["regulation"][0] > 0


def test_absolute_regulation_bounds_replace_the_relative_band():
    lim = resolve(SpecConfig.parse({"p_in_min_mpa": 1.9, "p_in_max_mpa": 2.0}),
                  transient=False)
    assert (lim.p_in_lo_mpa, lim.p_in_hi_mpa) == (1.9, 2.0)
    s = static_check(Design(), Envelope(), lim).iloc[0]
    assert not s["regulation_ok"]
    assert any("< 1.9 MPa" in f for f in s["failures"])


def test_spec_settings_are_checked():
    from rom.errors import ConfigError

    for bad, word in (({"regulation_pct": -1}, "regulation_pct"), ({"m_mn": 0}, "m_min"),
                      ({"p_hard_max": float("nan")}, "finite"), ({"transient": 1}, "bool")):
        with pytest.raises(ConfigError, match=word):
            SpecConfig.parse(bad)


def test_a_failed_row_of_a_transient_batch_is_a_status():
    frame = pd.DataFrame({"orifice_diameter_mm": [1.8, -1.0]})
    f = opening_transient(frame).figures
    assert list(f["status"]) == ["ok", "invalid_design"]
    assert np.isnan(f["overshoot_pct"][1])
