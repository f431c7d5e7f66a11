"""MPC: bounded commands, offset-free target, fallback on failure, LMPC interface."""

import numpy as np
import pytest

from auv_domp.model import steady_state
from auv_domp.control.mpc import Mpc
from auv_domp.config import Config

CONFIG = Config()
W = np.array([0.1, 0.0, 0.4, 0.0])
X0 = np.array([10.0, np.pi / 6, 0.0, 0.0])


@pytest.mark.parametrize('model', ['nonlinear', 'linear'])
@pytest.mark.parametrize('solver', ['sqp', 'ipopt'])
def test_step_returns_a_bounded_command_and_a_prediction(model, solver):
    mpc = Mpc(CONFIG.mpc.__class__(**{**CONFIG.mpc.__dict__, 'model': model, 'solver': solver}),
              CONFIG.vehicle)
    step = mpc.step(X0, W)
    assert step.success, step.status
    assert abs(step.N) <= mpc.N_max
    assert step.x_pred.shape == (CONFIG.mpc.Np + 1, 4)
    assert step.N_pred.shape == (CONFIG.mpc.Np,)
    np.testing.assert_allclose(step.x_pred[0], X0, atol=1e-9)
    assert step.solve_time > 0 and step.iterations >= 1


@pytest.mark.parametrize('solver', ['sqp', 'condensed'])
def test_sqp_and_ipopt_agree(solver):
    config = CONFIG.replace(mpc__solver=solver)
    sqp = Mpc(config.mpc, config.vehicle)
    ipopt = Mpc(config.replace(mpc__solver='ipopt').mpc, config.vehicle)
    x = np.array([2.0, 0.1, 0.05, 0.0])
    a, b = sqp.step(x, W), ipopt.step(x, W)
    np.testing.assert_allclose(a.N_pred, b.N_pred, atol=1e-4)


def test_offset_free_target_is_the_steady_state():
    # By hand, for w = [0.1, 0, 0.4, 0]: sway 0 = -d22 v / m22 + w3 gives v = m22 w3 / d22;
    # yaw 0 = (c_v u v + N) / m33 gives N = -(m22 - m11) u v; the line
    # 0 = u sin(psi) + v cos(psi) + w1 gives psi = asin(-w1 / |(u, v)|) - atan2(v, u).
    u, m22, m11, d22 = 2.5, 30.5 + 35.5, 30.5 + 0.93, 262.0
    v = m22 * 0.4 / d22
    psi = np.arcsin(-0.1 / np.hypot(u, v)) - np.arctan2(v, u)
    mpc = Mpc(CONFIG.mpc, CONFIG.vehicle)
    x_t, N_t = mpc.target(W)
    np.testing.assert_allclose(x_t, [0.0, psi, v, 0.0], atol=1e-12)
    assert N_t == pytest.approx(-(m22 - m11) * u * v, abs=1e-12)
    assert (round(psi, 4), round(v, 4), round(N_t, 3)) == (-0.0803, 0.1008, -8.708)
    plain = Mpc(CONFIG.replace(mpc__offset_free=False).mpc, CONFIG.vehicle)
    assert plain.target(W)[1] == 0.0


def test_held_at_the_target_the_command_is_the_steady_torque():
    mpc = Mpc(CONFIG.mpc, CONFIG.vehicle)
    x_ss, N_ss = steady_state(W, CONFIG.vehicle)
    for _ in range(3):
        step = mpc.step(x_ss, W)
    assert step.N == pytest.approx(N_ss, abs=1e-6)
    np.testing.assert_allclose(step.x_pred, np.tile(x_ss, (CONFIG.mpc.Np + 1, 1)), atol=1e-6)


def test_warm_start_cuts_iterations():
    mpc = Mpc(CONFIG.mpc, CONFIG.vehicle)
    cold = mpc.step(X0, W).iterations
    warm = mpc.step(X0, W).iterations
    assert warm < cold


def test_failure_falls_back_to_the_shifted_plan():
    # One SQP iteration cannot converge from a cold start: the step must fall back.
    mpc = Mpc(CONFIG.mpc, CONFIG.vehicle)
    good = mpc.step(X0, W)
    starved = Mpc(CONFIG.replace(mpc__max_iter=1).mpc, CONFIG.vehicle)
    starved._plan = good.N_pred
    step = starved.step(np.array([30.0, -1.0, 0.3, 0.2]), W)
    assert not step.success and step.fallback
    assert step.N == pytest.approx(np.clip(good.N_pred[1], -mpc.N_max, mpc.N_max))
    assert starved.failures == 1
    fresh = Mpc(CONFIG.replace(mpc__max_iter=1).mpc, CONFIG.vehicle)
    first = fresh.step(np.array([30.0, -1.0, 0.3, 0.2]), W)
    assert first.fallback and first.N == 0.0


def test_nan_state_never_gives_a_nan_command():
    mpc = Mpc(CONFIG.mpc, CONFIG.vehicle)
    mpc.step(X0, W)
    step = mpc.step(np.array([np.nan, 0.0, 0.0, 0.0]), W)
    assert np.isfinite(step.N) and abs(step.N) <= mpc.N_max
    assert step.fallback


def test_lqr_terminal_cost_builds_and_solves():
    mpc = Mpc(CONFIG.replace(mpc__terminal='lqr').mpc, CONFIG.vehicle)
    assert mpc.step(X0, W).success


@pytest.mark.parametrize('Np, Nc', [(10, 10), (12, 5), (30, 30)])
def test_condensed_solver_agrees_with_ipopt_on_the_multiple_shooting_nlp(Np, Nc):
    config = CONFIG.replace(mpc__Np=Np, mpc__Nc=Nc)
    condensed = Mpc(config.mpc, config.vehicle)
    ipopt = Mpc(config.replace(mpc__solver='ipopt').mpc, config.vehicle)
    for x in (X0, np.array([2.0, 0.1, 0.05, 0.0]), np.array([-20.0, -0.8, 0.1, 0.05])):
        a, b = condensed.step(x, W), ipopt.step(x, W)
        assert a.success and b.success
        np.testing.assert_allclose(a.N_pred, b.N_pred, atol=1e-4)
        np.testing.assert_allclose(a.x_pred, b.x_pred, atol=1e-5)


def test_box_qp_solves_random_problems_to_optimality():
    # Reference: L-BFGS-B on the same bound-constrained quadratic (qrqp itself returned an
    # infeasible point on one of these, which is why the compiled QP step is KKT-checked).
    from scipy.optimize import minimize
    from auv_domp.control.condensed import box_qp, projected_gradient
    rng = np.random.default_rng(3)
    for n in (5, 20, 50):
        A = rng.normal(size=(n, n))
        H, g = A @ A.T + 0.1 * np.eye(n), rng.normal(size=n) * 20
        lower, upper = -rng.uniform(0, 2, n), rng.uniform(0, 2, n)
        d, converged = box_qp(H, g, lower, upper)
        assert converged and np.all(d >= lower) and np.all(d <= upper)
        assert np.max(np.abs(projected_gradient(H @ d + g, d, lower, upper))) < 1e-8
        reference = minimize(lambda z: 0.5 * z @ H @ z + g @ z, np.zeros(n),
                             jac=lambda z: H @ z + g, bounds=list(zip(lower, upper)),
                             method='L-BFGS-B', options={'ftol': 1e-15, 'gtol': 1e-12})
        assert 0.5 * d @ H @ d + g @ d <= reference.fun + 1e-8
