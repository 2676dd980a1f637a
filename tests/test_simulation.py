"""Nonlinear simulation: the paper's observation (docs/physics.md §9), reference against fast,
step halving, and failure rows. Marked slow; `make test` runs the short form."""
import numpy as np
import pandas as pd
import pytest

from rom import Design, evaluate, simulate
from rom.batch import prepare
from rom.solvers import integrate_fast, refined_options, rest_state

pytestmark = pytest.mark.slow
PAPER = (1.8, 2.0, 2.2, 2.5)


@pytest.fixture(scope="module")
def paper_fast():
    return evaluate([Design(orifice_diameter_mm=d) for d in PAPER], method="fast")


def test_paper_observation_self_excitation(paper_fast):
    df = paper_fast
    assert df["status"].eq("ok").all()
    assert list(df["self_excited"]) == [False, True, True, True]
    # 1.8 mm only follows the ripple (about 0.1 mm peak to peak), no impacts
    assert 0.05 < df["x_pp_mm"][0] < 0.2 and df["impacts"][0] == 0
    # the unstable ones settle into a limit cycle with seat and stop impacts
    assert (df["impacts"][1:] > 10).all() and (df["x_pp_mm"][1:] > 0.8).all()
    # the verdict agrees with the sign of the margin where |margin| > 0.02
    sure = df["stability_margin"].abs() > 0.02
    assert ((df["stability_margin"] < 0) == df["self_excited"].astype(bool))[sure].all()


def test_paper_observation_noise_falls_by_over_10_db(paper_fast):
    oaspl = paper_fast["oaspl_proxy_db"].to_numpy()
    assert oaspl[3] - oaspl[0] > 10.0
    assert np.all(np.diff(oaspl) > 0)  # noise falls as the orifice shrinks
    assert paper_fast["band_200_800_db"][3] - paper_fast["band_200_800_db"][0] > 10.0


def test_reference_agrees_with_fast_on_the_nominal(paper_fast):
    ref = evaluate(Design(), method="reference")
    assert ref["status"][0] == "ok" and not ref["self_excited"][0]
    assert ref["oaspl_proxy_db"][0] == pytest.approx(paper_fast["oaspl_proxy_db"][0], abs=0.5)
    assert ref["x_pp_mm"][0] == pytest.approx(paper_fast["x_pp_mm"][0], rel=0.03)


def test_halving_the_step_stays_within_tolerance(paper_fast, full):
    pick = [0, 1, 2, 3] if full else [0, 3]
    half = evaluate([Design(orifice_diameter_mm=PAPER[i]) for i in pick],
                    solver_options=refined_options())
    base = paper_fast.iloc[pick].reset_index(drop=True)
    assert list(half["self_excited"]) == list(base["self_excited"])
    tol_db = np.where(base["self_excited"].astype(bool), 1.0, 0.5)
    assert np.all(np.abs(half["oaspl_proxy_db"] - base["oaspl_proxy_db"]) < tol_db)
    dx = np.abs(half["x_pp_mm"] - base["x_pp_mm"])
    assert np.all((dx < 0.03 * base["x_pp_mm"]) | (dx < 0.005))


def test_simulate_returns_a_trajectory_from_rest():
    tr = simulate(Design(), t_end_s=0.01)
    assert tr.status == "ok" and tr.states.shape == (501, 5)
    assert tr.t[0] == 0 and tr.t[-1] == pytest.approx(0.01)
    assert tr.x_mm[0] == 0 and tr.p1_mpa[0] == pytest.approx(0.5)
    assert tr.p1_mpa.max() > 1.5  # the inlet pressure rises to cracking
    with pytest.raises(ValueError, match="method='euler'"):
        simulate(Design(), method="euler")


def test_batch_with_failing_rows_keeps_the_others(monkeypatch):
    frame = pd.DataFrame({"orifice_diameter_mm": [1.8, -1.0, 2.5, 2.0],
                          "flow_lpm": [7.0, 7.0, 7.0, 5.0]})
    import rom.evaluation as ev

    real = ev.linearize

    def no_equilibrium_for_last(p):
        lin = real(p)
        lin.eq.converged[p.Q0 == 5.0 / 60e3] = False
        return lin

    monkeypatch.setattr(ev, "linearize", no_equilibrium_for_last)
    df = evaluate(frame, t_end_s=0.02)
    assert list(df["status"]) == ["ok", "invalid_design", "ok", "no_equilibrium"]
    assert "orifice_diameter_mm=-1" in df["message"][1]
    assert np.isfinite(df.loc[[0, 2], "oaspl_proxy_db"]).all()
    assert np.isnan(df.loc[[1, 3], "oaspl_proxy_db"]).all()
    assert df.loc[3, ["x_eq_mm", "p_in_mpa", "stability_margin"]].isna().all()  # NaN, no garbage
    alone = evaluate(frame.iloc[[2]], t_end_s=0.02)
    assert list(alone.index) == [2]  # the input frame's index is kept
    assert alone["oaspl_proxy_db"][2] == pytest.approx(df["oaspl_proxy_db"][2], abs=1e-9)


def test_fast_integrator_flags_a_diverging_design():
    p = prepare([Design(), Design()]).params
    y0 = rest_state(p)
    y0[1, 2] = np.nan
    run = integrate_fast(p, y0, 0.0, 0.002, 50_000.0)
    assert list(run.status) == ["ok", "diverged"]
    assert np.isfinite(run.y[0]).all() and np.isnan(run.y[1]).all()
