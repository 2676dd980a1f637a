"""The vector field: analytic Jacobian against central finite differences, conservation."""
import numpy as np
import pytest

from rom import Design
from rom.batch import prepare
from rom.physics.model import vector_field

STATES = {
    "open": [4.5e-4, 0.03, 1.9e6, 0.71e6, 0.58e6],
    "opening_fast": [2e-4, 0.4, 2.3e6, 0.9e6, 0.6e6],
    "on_seat": [-3e-6, -0.2, 1.5e6, 0.55e6, 0.52e6],
    "on_stop": [1.00002e-3, 0.1, 1.6e6, 0.8e6, 0.6e6],
    "reverse_flow": [3e-4, -0.1, 0.6e6, 0.9e6, 0.7e6],
}
VARIANTS = {
    "nominal": {},
    "paper_flow_force": {"flow_force": "paper"},
    "air_and_coulomb": {"air_fraction_pct": 1.0, "coulomb_friction_n": 0.5},
    "hot_big_orifice": {"fluid_temp_c": 80.0, "orifice_diameter_mm": 2.8},
}


def _fd_jacobian(t, y, p, rel=1e-7):
    scale = np.array([1e-3, 1.0, 1e6, 1e6, 1e6])
    jac = np.zeros((5, 5))
    for j in range(5):
        h = rel * scale[j]
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        jac[:, j] = (vector_field(t, yp, p) - vector_field(t, ym, p)) / (2 * h)
    return jac


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("variant", VARIANTS)
def test_jacobian_matches_central_differences(state, variant):
    p = prepare(Design(**VARIANTS[variant])).params.scalar(0)
    y = np.array(STATES[state])
    _, jac = vector_field(1e-3, y, p, jacobian=True)
    fd = _fd_jacobian(1e-3, y, p)
    scale = np.array([1e-3, 1.0, 1e6, 1e6, 1e6])
    # compare in scaled units: each entry relative to the row's largest entry
    js, fs = jac * scale / scale[:, None], fd * scale / scale[:, None]
    tol = 1e-5 * np.abs(js).max(axis=1, keepdims=True)
    err = np.abs(js - fs)
    worst = np.unravel_index(np.argmax(err / tol), err.shape)
    assert np.all(err <= tol + 1e-12), f"worst entry {worst}\n{js}\n{fs}"


def test_batched_equals_one_at_a_time():
    designs = [Design(orifice_diameter_mm=d, fluid_temp_c=t) for d, t in ((1.8, 38), (2.5, 0))]
    p = prepare(designs).params
    y = np.array([STATES["open"], STATES["on_stop"]]).T
    dy, jac = vector_field(2e-4, y, p, jacobian=True)
    for i in range(2):
        dyi, jaci = vector_field(2e-4, y[:, i], p.scalar(i), jacobian=True)
        np.testing.assert_allclose(dy[:, i], dyi)
        np.testing.assert_allclose(jac[:, :, i], jaci)


def test_displacement_flows_conserve_volume():
    """With all throttling flows zero, the three chambers' volume rates add to zero."""
    p = prepare(Design()).params.scalar(0)
    pt = p.pt
    y = np.array([-1e-6, 0.3, pt, pt, pt])  # on the seat (no seat flow), equal pressures
    dy = vector_field(0.0, y, p, qin=0.0)
    v2e = p.V2 + p.Aa * y[0]
    v3e = p.V3 - p.As * y[0]
    dvol = p.V1 / p.E * dy[2] + v2e / p.E * dy[3] + v3e / p.E * dy[4]
    assert abs(dvol) < 1e-12 * p.As * 0.3
