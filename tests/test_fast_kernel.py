"""The compiled fast integrator: its scalar vector field against rom.physics.model (the
definition), one ROS2 step against the formula done by hand in numpy, second order,
thread-count invariance."""
import numpy as np
import pytest
from test_model import STATES, VARIANTS

from rom import Design
from rom.batch import prepare
from rom.physics.compiled.model import Q0, pack_params, vector_field_1
from rom.physics.model import vector_field
from rom.physics.stability import linearize
from rom.solvers import integrate_fast, rest_state
from rom.solvers.kernels.ros2 import GAMMA_ROS2


@pytest.mark.parametrize("variant", VARIANTS)
def test_compiled_vector_field_equals_the_numpy_model(variant):
    p = prepare(Design(**VARIANTS[variant])).params
    q = pack_params(p)[0]
    dy, jac = np.empty(5), np.empty((5, 5))
    for name, state in STATES.items():
        y = np.array(state, dtype=float)
        f_ref, j_ref = vector_field(1.3e-3, y[:, None], p, jacobian=True)
        vector_field_1(1.3e-3, y, q, q[Q0], dy, jac, True)
        np.testing.assert_allclose(dy, f_ref[:, 0], rtol=1e-12, atol=1e-12 * np.abs(f_ref).max(),
                                   err_msg=f"{variant} / {name}: dy/dt")
        scale = np.abs(j_ref[:, :, 0]).max(axis=1, keepdims=True)
        np.testing.assert_allclose(jac / scale, j_ref[:, :, 0] / scale, rtol=0, atol=1e-12,
                                   err_msg=f"{variant} / {name}: Jacobian")


def test_one_step_is_the_ros2_formula():
    p = prepare(Design()).params
    y0 = np.array(STATES["opening_fast"])
    fs = 400_000.0
    h = 1 / fs
    run = integrate_fast(p, y0[None], 0.0, h, fs, substeps=1, jacobian_every=1)
    f0, jac = vector_field(0.0, y0[:, None], p, jacobian=True)
    w = np.eye(5) - GAMMA_ROS2 * h * jac[:, :, 0]
    k1 = np.linalg.solve(w, f0[:, 0])
    k2 = np.linalg.solve(w, vector_field(h, (y0 + h * k1)[:, None], p)[:, 0] - 2 * k1)
    expected = y0 + h * (1.5 * k1 + 0.5 * k2)
    np.testing.assert_allclose(run.y[0, 1], expected, rtol=1e-11, atol=1e-15)


def test_second_order_convergence_on_a_smooth_transient():
    # the nominal design released 5 % off its equilibrium opening: no contact, smooth
    p = prepare(Design(flow_lpm=9.0)).params
    eq = linearize(p).eq
    y0 = np.array([[eq.x[0] * 1.05, 0.0, eq.p1[0], eq.p2[0], eq.p3[0]]])
    ends = {k: integrate_fast(p, y0, 0.0, 2e-3, 50_000.0, substeps=k).y[0, -1]
            for k in (2, 4, 8)}
    scale = np.array([1e-4, 1e-1, 1e5, 1e5, 1e5])
    e1 = np.abs((ends[2] - ends[4]) / scale).max()
    e2 = np.abs((ends[4] - ends[8]) / scale).max()
    assert 3.0 < e1 / e2 < 5.5, (e1, e2)


def test_thread_count_does_not_change_the_result():
    p = prepare([Design(orifice_diameter_mm=d) for d in (1.8, 2.0, 2.2, 2.5)]).params
    y0 = rest_state(p)
    one = integrate_fast(p, y0, 0.0, 0.01, 50_000.0, threads=1)
    many = integrate_fast(p, y0, 0.0, 0.01, 50_000.0)
    np.testing.assert_array_equal(one.y, many.y)


def test_bad_step_options_are_refused():
    p = prepare(Design()).params
    with pytest.raises(ValueError, match="substeps=0"):
        integrate_fast(p, rest_state(p), 0.0, 1e-3, 50_000.0, substeps=0)


@pytest.mark.parametrize("parallel", [False, True])
def test_compiled_equilibrium_equals_the_numpy_one(parallel, monkeypatch):
    import rom.physics.compiled.equilibrium as ek
    from data_gen.sampling import sample_designs
    from rom.config import load_config
    from rom.design import DESIGN_COLUMNS
    from rom.physics.equilibrium import solve_equilibrium

    frame = sample_designs(load_config().space, 300, 4, "eq", optimization=None)
    designs = [Design(**VARIANTS[v]) for v in VARIANTS]
    p = prepare(list(frame[list(DESIGN_COLUMNS)].to_dict("records")) + designs).params
    monkeypatch.setattr(ek, "PARALLEL_FROM", 1 if parallel else 10**9)
    a = solve_equilibrium(p, compiled=False)
    b = solve_equilibrium(p, compiled=True)
    np.testing.assert_array_equal(a.converged, b.converged)
    assert a.converged.mean() > 0.9
    for f in ("x", "p1", "p2", "p3"):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=1e-10, err_msg=f)
    np.testing.assert_array_equal(a.on_stop, b.on_stop)


@pytest.mark.parametrize("stepping, lo, hi", [("ros34pw2", 0.25, 256), ("ros2", 4, 32)])
def test_adaptive_steps_concentrate_where_the_valve_chatters(stepping, lo, hi):
    # 1.8 mm at 7 L/min is stable (a small forced ripple); 2.5 mm chatters on its seat
    p = prepare([Design(orifice_diameter_mm=d) for d in (1.8, 2.5)]).params
    y0 = rest_state(p)
    run = integrate_fast(p, y0, 0.0, 0.1, 50_000.0, record_from=0.05, stepping=stepping)
    assert np.all((run.steps >= lo) & (run.steps <= hi)), run.steps
    assert run.steps[1] > 1.5 * run.steps[0], run.steps
    tight = integrate_fast(p, y0, 0.0, 0.1, 50_000.0, record_from=0.05, stepping=stepping,
                           tol=1e-5)
    assert np.all(tight.steps > run.steps)


def test_fixed_substeps_and_step_options():
    p = prepare(Design()).params
    y0 = rest_state(p)
    fixed = integrate_fast(p, y0, 0.0, 0.01, 50_000.0, substeps=8)
    np.testing.assert_allclose(fixed.steps, 8.0)
    with pytest.raises(ValueError, match="min_substeps=8 must not exceed"):
        integrate_fast(p, y0, 0.0, 1e-3, 50_000.0, stepping="ros2", min_substeps=8,
                       max_substeps=4)
    with pytest.raises(ValueError, match="stepping='rk4' must be one of"):
        integrate_fast(p, y0, 0.0, 1e-3, 50_000.0, stepping="rk4")
    with pytest.raises(ValueError, match="max_step_samples=0"):
        integrate_fast(p, y0, 0.0, 1e-3, 50_000.0, max_step_samples=0)


def test_ros34pw2_is_third_order_once_the_pressure_modes_are_resolved():
    """Fixed steps (h_min = h_max) of 0.6 us down to 0.08 us on a smooth transient with the
    ripple on (the explicit time derivative term): the error falls toward 8x per halving.
    Coarser steps (h lambda >> 1 for the chamber pressures) show the usual Rosenbrock order
    reduction in the stiff transient; the dense output does not enter (the end is a step
    end)."""
    p = prepare(Design(flow_lpm=9.0)).params
    eq = linearize(p).eq
    y0 = np.array([[eq.x[0] * 1.05, 0.0, eq.p1[0], eq.p2[0], eq.p3[0]]])
    scale = np.array([1e-4, 1e-1, 1e5, 1e5, 1e5])

    def end(k):
        return integrate_fast(p, y0, 0.0, 1e-3, 50_000.0, tol=1e9, max_substeps=k,
                              max_step_samples=1 / k).y[0, -1]

    ref = end(4096)
    e = [np.abs((end(k) - ref) / scale).max() for k in (64, 128, 256)]
    assert 6.0 < e[1] / e[2] < 9.0 and e[0] / e[1] > 5.0, e


def test_ros34pw2_samples_between_steps_are_interpolated_smoothly():
    """A quiet design takes up to four samples per step; the interpolated samples agree with a
    run whose steps are 32x shorter within the local error tolerance (1e-3 of the state
    scale): the dense output adds no error of its own."""
    p = prepare(Design(orifice_diameter_mm=1.6)).params
    y0 = rest_state(p)
    coarse = integrate_fast(p, y0, 0.0, 0.05, 50_000.0, record_from=0.04)
    fine = integrate_fast(p, y0, 0.0, 0.05, 50_000.0, record_from=0.04, tol=1e-8,
                          max_step_samples=1 / 8)
    assert fine.steps[0] > 8.0
    assert coarse.steps[0] < 1.0
    scale = np.array([1e-3, 1.0, 1e6, 1e6, 1e6])
    assert np.abs((coarse.y - fine.y) / scale).max() < 1e-3
