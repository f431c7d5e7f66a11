"""The native control step: the same KKT point as IPOPT, the same target, stage targets, the
time budget, and the Python path where it is asked for."""

import os
import shutil

import numpy as np
import pytest

from auv_domp.control import codegen
from auv_domp.control.mpc import Mpc
from auv_domp.model import discrete_model
from auv_domp.config import Config

CONFIG = Config()
W = np.array([0.1, 0.0, 0.4, 0.0])
X0 = np.array([10.0, np.pi / 6, 0.0, 0.0])


def pair(**changes):
    config = CONFIG.replace(**changes)
    native = Mpc(config.mpc, config.vehicle)
    assert native.uses_native
    ipopt = Mpc(config.replace(mpc__solver='ipopt').mpc, config.vehicle)
    return native, ipopt


@pytest.mark.usefixtures('needs_compiler')
@pytest.mark.parametrize('Np, Nc, terminal', [
    (10, 10, 'none'), (20, 10, 'none'), (50, 50, 'none'), (15, 5, 'lqr')])
def test_native_step_finds_the_ipopt_optimum_along_a_closed_loop(Np, Nc, terminal):
    # lqr: a full terminal weight P enters the QP's cost-to-go (the Riccati recursion's start).
    native, ipopt = pair(mpc__Np=Np, mpc__Nc=Nc, mpc__terminal=terminal)
    x = X0.copy()
    for _ in range(8):
        a, b = native.step(x, W), ipopt.step(x, W)
        assert a.success and b.success, (a.status, b.status)
        np.testing.assert_allclose(a.N_pred, b.N_pred, atol=1e-5)
        np.testing.assert_allclose(a.x_pred, b.x_pred, atol=1e-5)
        assert abs(a.N) <= native.N_max
        x = a.x_pred[1]


def test_the_target_computed_inside_is_the_steady_state():
    native = Mpc(CONFIG.mpc, CONFIG.vehicle)
    x_t, N_t = native.target(W)
    given = native.step(x_t, W, (np.tile(x_t, (CONFIG.mpc.Np, 1)), np.full(CONFIG.mpc.Np, N_t)))
    native.reset()
    inside = native.step(x_t, W)
    np.testing.assert_allclose(inside.N_pred, given.N_pred, atol=1e-9)
    assert inside.N == pytest.approx(N_t, abs=1e-6)


def test_an_impossible_budget_fails_and_falls_back():
    native = Mpc(CONFIG.replace(mpc__time_budget=1e-9).mpc, CONFIG.vehicle)
    step = native.step(X0, W)
    assert not step.success and step.fallback and 'time budget' in step.status
    assert step.N == 0.0


@pytest.mark.usefixtures('needs_compiler')
def test_a_speed_change_needs_no_new_library(tmp_path, monkeypatch):
    monkeypatch.setenv('AUV_DOMP_CACHE', str(tmp_path))
    native = Mpc(CONFIG.mpc, CONFIG.vehicle)
    cache = {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    assert native.uses_native and len(cache) == 1  # the step's library, built once
    fast = native.step(X0, W)
    slow = native.step(X0, W, u=1.5)
    again = Mpc(CONFIG.mpc, CONFIG.vehicle)  # another controller finds it in the cache
    assert again.uses_native
    assert {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()} == cache
    assert slow.success and abs(slow.N) <= CONFIG.vehicle.n_max_at(1.5) + 1e-12
    assert slow.N_max == pytest.approx(CONFIG.vehicle.n_max_at(1.5))
    assert slow.N != fast.N  # the speed reached the compiled model


def test_the_compiler_runs_at_the_lowest_cpu_priority(tmp_path, monkeypatch):
    # A new solver is compiled beside the running controller: gcc must not take its CPU.
    real = codegen.compiler()
    if real is None or shutil.which('nice') is None:
        pytest.skip('no C compiler or no nice here')
    fake = tmp_path / 'bin' / os.path.basename(real)
    fake.parent.mkdir()
    fake.write_text(f'#!/bin/sh\nnice > {tmp_path / "niceness"}\nexec {real} "$@"\n')
    fake.chmod(0o755)
    monkeypatch.setenv('PATH', f'{fake.parent}{os.pathsep}{os.environ["PATH"]}')
    monkeypatch.setenv('AUV_DOMP_CACHE', str(tmp_path / 'cache'))
    library = codegen.build_library('int probe(void) { return 1; }\n', 'probe',
                                    ('-O0', '-fPIC', '-shared'))
    assert library.is_file()
    assert int((tmp_path / 'niceness').read_text()) == codegen.COMPILE_NICENESS == 19


@pytest.mark.usefixtures('needs_compiler')
def test_real_time_iteration_takes_one_step_and_follows_the_converged_loop():
    config = CONFIG.replace(mpc__rti=True)
    rti, converged = Mpc(config.mpc, config.vehicle), Mpc(CONFIG.mpc, CONFIG.vehicle)
    first = rti.step(X0, W)
    assert first.success and first.iterations > 1  # a cold start still converges
    x_rti = x_conv = first.x_pred[1]
    converged.step(X0, W)
    for _ in range(20):
        a, b = rti.step(x_rti, W), converged.step(x_conv, W)
        assert a.success and a.iterations == 1 and abs(a.N) <= rti.N_max
        x_rti, x_conv = a.x_pred[1], b.x_pred[1]
    # One Gauss-Newton step per sample tracks the converged plans closely here.
    assert np.max(np.abs(x_rti - x_conv)) < 0.05


@pytest.mark.usefixtures('needs_compiler')
def test_real_time_iterations_predict_the_plan_after_their_step():
    # The prediction returned is the stage map's of the torques after the Gauss-Newton step,
    # not the one evaluated before it (a loop on it follows the converged one nearly as
    # closely: the test above passes either way). Off the torque limit, so the step moves
    # the first torque.
    config = CONFIG.replace(mpc__rti=True)
    mpc, vehicle = config.mpc, config.vehicle
    rti = Mpc(mpc, vehicle)
    F = discrete_model(vehicle, mpc.Ts, mpc.substeps, mpc.model)
    x = rti.target(W)[0] + np.array([0.5, 0.0, 0.0, 0.0])
    for _ in range(10):
        step = rti.step(x, W)
        assert step.success and abs(step.N) < rti.N_max
        np.testing.assert_allclose(step.x_pred[1], F(x, step.N, W, vehicle.u).full().ravel(),
                                   atol=1e-12)
        x = step.x_pred[1]


def test_without_a_compiler_the_python_path_finds_the_ipopt_optimum(monkeypatch):
    # AUV_DOMP_NO_CODEGEN: no native step, the condensed solver on CasADi's virtual machine.
    monkeypatch.setenv('AUV_DOMP_NO_CODEGEN', '1')
    python = Mpc(CONFIG.mpc, CONFIG.vehicle)
    assert not python.uses_native
    ipopt = Mpc(CONFIG.replace(mpc__solver='ipopt').mpc, CONFIG.vehicle)
    x = X0
    for _ in range(5):
        a, b = python.step(x, W), ipopt.step(x, W)
        assert a.success and b.success
        np.testing.assert_allclose(a.N_pred, b.N_pred, atol=1e-4)
        x = a.x_pred[1]


@pytest.mark.parametrize('status, retried', [('Maximum_Iterations_Exceeded', True),
                                             ('time budget exceeded', False)])
def test_a_failed_warm_start_is_followed_by_the_cold_ones(monkeypatch, status, retried):
    # At a leg switch the warm start's QP failed where a cold one converges (the test below:
    # 1 fallback with the warm start alone, in the native step): a step whose warm start
    # fails, other than at the time budget, tries the cold ones. The Python path's policy,
    # its warm solve made to fail.
    monkeypatch.setenv('AUV_DOMP_NO_CODEGEN', '1')
    mpc = Mpc(CONFIG.mpc, CONFIG.vehicle)
    first = mpc.step(X0, W)
    solver, starts = mpc._condensed, []
    real = solver.solve

    def warm_fails(x0, w, x_t, N_t, U0, *args):
        starts.append(U0)
        if len(starts) == 1:
            return U0, np.zeros((solver.Np + 1, 4)), False, 50, status, np.inf
        return real(x0, w, x_t, N_t, U0, *args)

    monkeypatch.setattr(solver, 'solve', warm_fails)
    step = mpc.step(first.x_pred[1], W)
    assert step.success == retried and len(starts) == (4 if retried else 1)


def test_the_turns_of_an_identified_file_converge_with_the_exact_hessian():
    # The file identify wrote for a 6-DOF REMUS (benchmarks/remus_6dof.py: Ts 0.1 s, Np 100,
    # Nc 10, the yaw damping mostly quadratic) in a U-turn of the 3-D survey's route: with
    # Gauss-Newton alone 48 of its 1500 steps fell back at the 50 iterations (a large
    # residual: the turn); with the exact Hessian from the fourth iteration (EXACT_FROM), 1,
    # the leg switch's QP from the warm start; with the cold starts tried where the warm one
    # fails, none.
    from auv_domp.simulator import simulate
    config = Config().replace(
        vehicle__coefficients='direct', vehicle__sway_mass=66.0, vehicle__yaw_inertia=66.0,
        vehicle__sway_damping=425.4, vehicle__yaw_damping=19.5, vehicle__sway_coupling=87.2,
        vehicle__munk=-160.9, vehicle__yaw_damping_quadratic=667.1, vehicle__u=1.825,
        vehicle__rudder_gain=43.92, vehicle__fin_time_constant=0.089, mpc__Ts=0.1,
        mpc__Np=100, mpc__Nc=10, mpc__Q=[1.0, 100.0, 0.0, 10.0], mpc__R=0.01704,
        mpc__substeps=2, guidance__waypoints=[0.0, 0.0, 500.0, 0.0, 500.0, 150.0, 0.0, 150.0],
        guidance__acceptance_radius=50.0, guidance__switch='progress',
        plant__initial_pose=[450.0, 0.0, 0.0], plant__current=[0.0, 0.3],
        plant__sway_force=0.0, sim__duration=150.0)
    run = simulate(config)
    assert np.count_nonzero(run.fallbacks) == 0, np.flatnonzero(run.fallbacks)
    assert abs(run.metrics()['final']['e']) < 1e-3
