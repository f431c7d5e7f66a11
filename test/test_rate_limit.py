"""Fin rate limit (mpc.fin_rate_limit): the plan and every command respect it; the native step
(the moves as its QP's variables) and the Python-driven condensed solver find the same
constrained optimum as IPOPT."""

import numpy as np
import pytest

from auv_domp.control.condensed import rate_project, rate_qp, rate_system, RateLimit
from auv_domp.control.mpc import Mpc
from auv_domp.config import Config, load_config
from auv_domp.simulator import simulate

CONFIG = Config()
W = np.array([0.1, 0.0, 0.4, 0.0])
X0 = np.array([3.0, 0.2, 0.0, 0.0])


def limited(solver: str, rate: float = 0.1) -> Mpc:
    mpc = Mpc(CONFIG.replace(mpc__solver=solver, mpc__fin_rate_limit=rate).mpc,
              CONFIG.vehicle)
    u = CONFIG.vehicle.u
    mpc.applied(CONFIG.vehicle.fin_torque(0.05, u), u)
    return mpc


def moves(mpc: Mpc, N_pred: np.ndarray, previous: float) -> np.ndarray:
    return np.abs(np.diff(np.concatenate(([previous], N_pred[:mpc.params.Nc]))))


@pytest.mark.parametrize('solver', ['ipopt', 'sqp'])
def test_condensed_solver_finds_the_nlp_optimum_under_the_rate_limit(solver):
    condensed, reference = limited('condensed'), limited(solver)
    rate = condensed.rate_limit(CONFIG.vehicle.u, condensed.N_max)
    a, b = condensed.step(X0, W), reference.step(X0, W)
    assert a.success and b.success, (a.status, b.status)
    np.testing.assert_allclose(a.N_pred, b.N_pred, atol=1e-5)
    # The limit is active: the first moves are as large as allowed.
    steps = moves(condensed, a.N_pred, rate.previous)
    assert steps.max() <= rate.step + 1e-9
    assert steps[0] == pytest.approx(rate.step)


@pytest.mark.usefixtures('needs_compiler')
@pytest.mark.parametrize('Np, Nc, known', [
    (10, 10, True), (50, 10, True), (50, 50, True), (50, 50, False)])
def test_the_native_step_under_the_rate_limit_is_ipopts_along_a_closed_loop(Np, Nc, known):
    # From 10 m off at 30 deg: the torque bound and the move limit both bind. Without a last
    # command (known False) the first move is free. Measured: within 2e-6 N m of IPOPT.
    config = CONFIG.replace(mpc__Np=Np, mpc__Nc=Nc, mpc__fin_rate_limit=0.1)
    native = Mpc(config.mpc, config.vehicle)
    ipopt = Mpc(config.replace(mpc__solver='ipopt', mpc__max_iter=500).mpc, config.vehicle)
    assert native.uses_native
    u = CONFIG.vehicle.u
    if known:
        for mpc in (native, ipopt):
            mpc.applied(CONFIG.vehicle.fin_torque(0.05, u), u)
    x, bound = np.array([10.0, np.pi / 6, 0.0, 0.0]), 0
    for _ in range(8):
        rate = native.rate_limit(u, native.N_max)
        a, b = native.step(x, W), ipopt.step(x, W)
        assert a.success and b.success, (a.status, b.status)
        np.testing.assert_allclose(a.N_pred, b.N_pred, atol=1e-5)
        start = [] if rate.previous is None else [rate.previous]
        steps = np.abs(np.diff(np.concatenate((start, a.N_pred[:Nc]))))
        assert steps.max() <= rate.step * (1 + 1e-9) and np.abs(a.N_pred).max() <= native.N_max
        bound += np.any(np.isclose(steps, rate.step)) and np.any(
            np.isclose(np.abs(a.N_pred), native.N_max))
        x = a.x_pred[1]
    # From the last command (a 0.05 rad fin) both limits bind in one plan; without one the
    # plans sit at -N_max from the first stage.
    assert bound > 0 or not known


def test_the_native_step_is_the_python_solvers_under_the_rate_limit(monkeypatch):
    config = load_config('config/default.yaml').replace(mpc__fin_rate_limit=0.05,
                                                        sim__duration=60.0)
    native = simulate(config)
    monkeypatch.setenv('AUV_DOMP_NO_CODEGEN', '1')
    python = simulate(config)
    assert not native.fallbacks.any() and not python.fallbacks.any()
    np.testing.assert_allclose(native.N, python.N, atol=1e-6)


def test_a_real_time_iteration_keeps_the_rate_limit():
    config = CONFIG.replace(mpc__rti=True, mpc__fin_rate_limit=0.1)
    mpc = Mpc(config.mpc, config.vehicle)
    u = CONFIG.vehicle.u
    x = np.array([10.0, np.pi / 6, 0.0, 0.0])
    mpc.applied(0.0, u)
    for _ in range(10):
        rate = mpc.rate_limit(u, mpc.N_max)
        step = mpc.step(x, W)
        assert step.success
        steps = np.abs(np.diff(np.concatenate(([rate.previous], step.N_pred[:config.mpc.Nc]))))
        assert steps.max() <= rate.step * (1 + 1e-9)
        x = step.x_pred[1]


def test_a_cold_guess_is_projected_into_the_limits():
    rate = RateLimit(step=0.5, previous=2.0)
    U = rate_project(np.array([-10.0, 10.0, 0.0, 0.0]), 5.0, rate)
    A, b = rate_system(4, 5.0, rate)
    assert np.all(A @ U >= b - 1e-9)
    assert U[0] == pytest.approx(1.5)


def test_the_qp_step_keeps_the_limits():
    rng = np.random.default_rng(3)
    M = rng.normal(size=(6, 6))
    H, g = M @ M.T + np.eye(6), rng.normal(size=6) * 50
    rate = RateLimit(step=0.3, previous=0.0)
    U = rate_project(np.zeros(6), 2.0, rate)
    d, ok = rate_qp(H, g, U, 2.0, rate)
    A, b = rate_system(6, 2.0, rate)
    assert ok and np.all(A @ (U + d) >= b - 1e-9)


def test_closed_loop_with_a_slow_fin_holds_the_line_and_never_moves_faster():
    config = load_config('config/default.yaml').replace(mpc__fin_rate_limit=0.05,
                                                        sim__duration=400.0)
    result = simulate(config)
    vehicle = config.vehicle
    step = vehicle.rudder_gain * vehicle.u ** 2 * 0.05 * config.mpc.Ts
    assert np.abs(np.diff(result.N)).max() <= step + 1e-9
    assert abs(result.metrics()['e_ss']) < 0.05


def test_a_stale_zero_command_is_the_start_of_the_next_move():
    mpc = limited('condensed')
    mpc.applied(0.0, CONFIG.vehicle.u)
    rate = mpc.rate_limit(CONFIG.vehicle.u, mpc.N_max)
    assert abs(mpc.step(X0, W).N) <= rate.step + 1e-9
