import numpy as np
import pytest

from rom import Design
from rom.batch import prepare
from rom.physics.flows import jet_velocity_for_flow, orifice_flow, seat_area, seat_flow
from rom.physics.fluid import MIL_PRF_5606, SKYDROL_LD4


@pytest.mark.parametrize("t, nu", [(0, 30.1), (38, 10.8), (80, 5.09), (99, 3.93)])
def test_skydrol_viscosity_line(t, nu):
    assert SKYDROL_LD4.nu_cst(t) == pytest.approx(nu, rel=0.01)


def test_skydrol_density_and_validity():
    assert SKYDROL_LD4.rho(25.0) == pytest.approx(1004.0)
    assert SKYDROL_LD4.mu(38.0) == pytest.approx(SKYDROL_LD4.rho(38.0) * 10.8e-6, rel=0.01)
    with pytest.raises(ValueError, match="fluid_temp_c=120"):
        SKYDROL_LD4.nu_cst(120.0)


@pytest.mark.parametrize("t, nu", [(-40, 495), (40, 13.5), (100, 5.1)])
def test_mineral_oil_piecewise_walther(t, nu):
    assert MIL_PRF_5606.nu_cst(t) == pytest.approx(nu, rel=1e-6)


def test_seat_area_is_the_frustum():
    d1, a = 5e-3, np.radians(30)
    x = np.array([-1e-4, 0.0, 2e-4, 1e-3])
    expect = np.pi * x * np.sin(a) * (d1 - x * np.sin(a) * np.cos(a))
    expect[x <= 0] = 0
    np.testing.assert_allclose(seat_area(x, d1, np.sin(a), np.cos(a)), expect)
    # the frustum's mean circumference: slant length x sin(a) times pi (d1 - x sin a cos a)
    assert seat_area(1e-3, d1, 0.5, np.cos(a)) < np.pi * d1 * 1e-3 * 0.5


def _params(**kw):
    return prepare(Design(**kw)).params


@pytest.mark.parametrize("x", [2e-5, 3e-4, 9e-4])
@pytest.mark.parametrize("dp", [50.0, 2e4, 1.2e6, -3e5])
def test_seat_flow_partials_match_finite_differences(x, dp):
    p = _params()
    sf = seat_flow(np.array([x]), np.array([dp]), p)
    hx, hp = 1e-9, max(abs(dp) * 1e-6, 1e-3)

    def q(xx, pp):
        return seat_flow(np.array([xx]), np.array([pp]), p)

    np.testing.assert_allclose(sf.q_x, (q(x + hx, dp).q - q(x - hx, dp).q) / (2 * hx), rtol=1e-5)
    np.testing.assert_allclose(sf.q_p, (q(x, dp + hp).q - q(x, dp - hp).q) / (2 * hp), rtol=1e-5)
    np.testing.assert_allclose(sf.q_xx, (q(x + hx, dp).q_x - q(x - hx, dp).q_x) / (2 * hx),
                               rtol=1e-4, atol=1e-12)
    np.testing.assert_allclose(sf.q_xp, (q(x, dp + hp).q_x - q(x, dp - hp).q_x) / (2 * hp),
                               rtol=1e-4)


def test_laminar_limit_is_linear_and_smooth_through_zero():
    p = _params()
    dps = np.array([-1e-2, -1e-4, 1e-4, 1e-2])
    q, q_p = orifice_flow(dps, p)
    # laminar: Q = Cd_max A (2 D_h / (nu lam_c)) (2 dp / rho), a finite slope at dp = 0
    slope = (p.cd_or * p.Aor * 2 * p.d_or / (p.nu * p.lam_c) * 2 / p.rho)[0]
    np.testing.assert_allclose(q / dps, slope, rtol=1e-4)
    np.testing.assert_allclose(q_p, slope, rtol=1e-4)


def test_turbulent_limit_is_the_square_root_law():
    p = _params()
    dp = np.array([5e6])
    q, _ = orifice_flow(dp, p)
    np.testing.assert_allclose(q, p.cd_or * p.Aor * np.sqrt(2 * dp / p.rho), rtol=1e-6)


def test_inverse_orifice_law_round_trip():
    p = _params()
    for dp in (1.0, 1e3, 1e5, 1e7):
        q, _ = orifice_flow(np.array([dp]), p)
        k = 2 * p.d_or / (p.nu * p.lam_c)
        u = jet_velocity_for_flow(q, p.cd_or * p.Aor, k)
        np.testing.assert_allclose(0.5 * p.rho * u**2, dp, rtol=1e-10)
