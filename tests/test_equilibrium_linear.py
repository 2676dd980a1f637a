"""Equilibrium, linearization and the paper's ROM (docs/physics.md §4, §9)."""
import numpy as np
import pytest

from rom import Design, equilibrium, linear_stability, paper_rom
from rom.batch import prepare
from rom.physics.flows import orifice_flow, seat_flow
from rom.physics.model import flow_force, vector_field
from rom.physics.stability import linearize


def _eq_state(design):
    p = prepare(design).params
    eq = linearize(p).eq
    return p, eq


@pytest.mark.parametrize("overrides", [
    {}, {"orifice_diameter_mm": 2.5}, {"flow_lpm": 2.0, "fluid_temp_c": 0.0},
    {"flow_force": "paper"}, {"flow_lpm": 12.0, "spring_rate_n_per_mm": 4.0,
                              "spring_preload_mm": 2.0, "max_stroke_mm": 0.5},
])
def test_equilibrium_conserves_flow_and_closes_the_force_balance(overrides):
    p, eq = _eq_state(Design(**overrides))
    assert eq.converged[0]
    q12 = seat_flow(eq.x, eq.p1 - eq.p2, p).q
    q23, _ = orifice_flow(eq.p2 - eq.p3, p)
    qret = p.Gret * (eq.p3 - p.pt)
    for q in (q12, q23, qret):
        np.testing.assert_allclose(q, p.Q0, rtol=1e-10)
    dy = vector_field(0.0, eq.y.T, p, qin=p.Q0)
    force_scale = p.K * (p.x0 + p.X)
    assert abs(dy[1, 0] * p.m) < 1e-9 * force_scale[0]
    for i, vol in ((2, p.V1), (3, p.V2), (4, p.V3)):
        assert abs(dy[i, 0] * vol[0] / p.E[0]) < 1e-10 * p.Q0[0]


def test_on_stop_equilibrium():
    d = Design(flow_lpm=12.0, spring_rate_n_per_mm=4.0, spring_preload_mm=2.0,
               max_stroke_mm=0.5)
    e = equilibrium(d)
    assert e.on_stop and 0.5 < e.x_mm < 0.5 + 0.01
    ls = linear_stability(d)  # linearized on the stop like anywhere else
    assert ls.on_stop and np.isfinite(ls.margin)
    # the contact's stiffness enters the Jacobian
    p, eq = _eq_state(d)
    _, jac = vector_field(0.0, eq.y.T, p, qin=p.Q0, jacobian=True)
    assert jac[1, 0, 0] * p.m[0] < -0.9 * p.kc[0]


def test_nominal_equilibrium_values():
    e = equilibrium(Design())
    assert 0 < e.x_mm < 1 and not e.on_stop
    assert e.p3_mpa > 0.5 and e.p2_mpa > e.p3_mpa and e.p1_mpa > e.p2_mpa
    # cracking pressure ~ preload / A1 above the back pressure
    crack = 8.0 * 3.0 / (np.pi * 5e-3**2 / 4) / 1e6
    assert crack < e.p1_mpa < 2 * crack


@pytest.mark.parametrize("d_or, lo, hi", [(1.8, 0.01, 0.035), (2.0, -0.035, -0.01),
                                         (2.2, -0.055, -0.03), (2.5, -0.075, -0.045)])
def test_paper_observation_linear_margins(d_or, lo, hi):
    ls = linear_stability(Design(orifice_diameter_mm=d_or))
    assert lo < ls.margin < hi
    assert 540 < ls.freq_hz < 630
    assert ls.stable == (ls.margin > 0)
    assert ls.sigma_max_per_s == pytest.approx(ls.eigenvalues.real.max())


def test_stability_boundary_near_1p9_mm():
    ds = np.linspace(1.7, 2.1, 41)
    m = linearize(prepare([Design(orifice_diameter_mm=d) for d in ds]).params).margin
    crossing = ds[np.flatnonzero(np.diff(np.sign(m)))[0]]
    assert 1.85 < crossing < 1.95


def test_batched_linearization_equals_one_at_a_time():
    designs = [Design(orifice_diameter_mm=d, flow_lpm=q) for d, q in ((1.8, 3), (2.4, 10))]
    lin = linearize(prepare(designs).params)
    for i, d in enumerate(designs):
        assert lin.margin[i] == pytest.approx(linear_stability(d).margin, abs=1e-12)


def _relief_limit(v1_cm3):
    """Return orifices and line made very large: p2 ~ p3 ~ p_t."""
    return Design(orifice_diameter_mm=20, orifice_count=32, return_line_diameter_mm=200,
                  return_line_length_m=0.1, inlet_volume_cm3=v1_cm3)


def test_classical_relief_valve_limit_routh_hurwitz():
    v1 = np.linspace(1.0, 12.0, 45)
    p = prepare([_relief_limit(v) for v in v1]).params
    lin = linearize(p)
    eq = lin.eq
    assert np.all(eq.p3 - p.pt < 1e-3 * p.pt) and np.all(eq.p2 - p.pt < 1e-3 * p.pt)
    dp = eq.p1 - eq.p2
    sf = seat_flow(eq.x, dp, p)
    _, g_x, g_p = flow_force(sf, dp, p)
    k = p.K + g_x  # spring plus flow-force slope
    c = p.cv + p.rho * p.L * sf.q_x  # viscous plus transient flow force
    a_f = p.A1 - g_p  # net pressure area
    kq, kc, c1 = sf.q_x, sf.q_p, p.V1 / p.E
    rh = (p.m * kc + c * c1) * (k * c1 + c * kc + a_f * p.A1) - p.m * c1 * (k * kc + a_f * kq)
    assert np.all(np.sign(rh) == np.sign(lin.margin))
    crossing = v1[np.flatnonzero(np.diff(np.sign(lin.margin)))]
    assert len(crossing) == 1 and 3.0 < crossing[0] < 6.0


def test_paper_rom_eq37():
    d = Design()
    r = paper_rom(d)
    p, eq = _eq_state(d)
    c = 2 * np.pi**2 * (1 / p.A1 - p.sa / p.Aor) * (p.cd_seat * p.d1 * p.sa) ** 2
    k2 = p.K + 2 * c * p.X * (eq.p1 - eq.p2)
    assert r.k2_n_per_m == pytest.approx(k2[0])
    assert r.xi == pytest.approx(r.ct_ns_per_m / (2 * np.sqrt(p.m[0] * r.k2_n_per_m)))
    assert r.xi > 0  # the paper's ROM cannot predict instability by its damping
    # its criterion Aor < A1 sin(alpha): 4 x 1.6 mm holes pass, 4 x 1.8 mm do not
    assert paper_rom(d.replace(orifice_diameter_mm=1.6)).criterion_ok
    assert not r.criterion_ok


def test_threaded_eigenvalues_equal_the_plain_call():
    from rom.physics.stability import THREADED_EIGVALS_FROM, eigvals_batched

    mats = np.random.default_rng(3).standard_normal((THREADED_EIGVALS_FROM + 5, 5, 5))
    np.testing.assert_array_equal(eigvals_batched(mats), np.linalg.eigvals(mats))


def test_paper_rom_refuses_a_design_without_equilibrium(monkeypatch):
    import rom.queries as pr
    from rom.queries import NoEquilibriumError

    real = pr.solve_equilibrium

    def none_found(p):
        eq = real(p)
        eq.converged[:] = False
        return eq

    monkeypatch.setattr(pr, "solve_equilibrium", none_found)
    with pytest.raises(NoEquilibriumError, match="no opening balances the forces"):
        paper_rom(Design())


@pytest.mark.parametrize("parallel", [False, True])
def test_compiled_jacobian_linearization_equals_the_numpy_model(parallel, monkeypatch):
    """linearize takes the Jacobian from the scalar kernel (issue #17): the same Jacobians,
    eigenvalues and margins as the numpy model (the definition) on 300 LHS designs."""
    import rom.physics.compiled.equilibrium as ek
    from data_gen.sampling import sample_designs
    from rom.batch import prepare
    from rom.config import load_config
    from rom.design import DESIGN_COLUMNS

    monkeypatch.setattr(ek, "PARALLEL_FROM", 1 if parallel else 10**9)
    frame = sample_designs(load_config().space, 300, 9, "jac", optimization=None)
    p = prepare(frame[list(DESIGN_COLUMNS)]).params
    a, b = linearize(p, compiled=False), linearize(p, compiled=True)
    ok = a.eq.converged
    scale = np.abs(a.jacobian[ok]).max(axis=2, keepdims=True)
    np.testing.assert_allclose(b.jacobian[ok] / scale, a.jacobian[ok] / scale, atol=1e-12)
    np.testing.assert_allclose(b.margin[ok], a.margin[ok], atol=1e-10)
