"""Closed-loop simulation of the paper scenario (spec 'Experiments to reproduce')."""

import numpy as np
import pytest

from auv_domp.model import steady_state
from auv_domp.config import Config
from auv_domp.simulator import simulate

PAPER = Config()
W = np.array([0.1, 0.0, 0.4, 0.0])


@pytest.fixture(scope='module')
def with_observer():
    return simulate(PAPER)


@pytest.fixture(scope='module')
def without_observer():
    return simulate(PAPER.replace(observer__enabled=False))


def test_plant_disturbance_is_the_paper_w(with_observer):
    np.testing.assert_allclose(with_observer.w_true, W)


def test_do_mpc_ends_on_the_line_at_the_steady_state(with_observer):
    metrics = with_observer.metrics()
    x_ss, N_ss = steady_state(W, PAPER.vehicle)
    assert abs(metrics['e_ss']) < 0.05
    final = metrics['final']
    assert final['psi'] == pytest.approx(x_ss[1], rel=0.01)
    assert final['v'] == pytest.approx(x_ss[2], rel=0.01)
    assert final['N'] == pytest.approx(N_ss, rel=0.01)
    assert abs(final['r']) < 1e-3
    assert metrics['solver_failures'] == 0


def test_without_observer_a_parallel_offset_with_the_same_attitude(without_observer):
    metrics = without_observer.metrics()
    x_ss, N_ss = steady_state(W, PAPER.vehicle)
    assert metrics['e_ss'] > 15.0  # 20.8 m measured (the paper's figure: about 19 m)
    final = metrics['final']
    assert final['psi'] == pytest.approx(x_ss[1], rel=0.01)
    assert final['v'] == pytest.approx(x_ss[2], rel=0.01)
    assert final['N'] == pytest.approx(N_ss, rel=0.01)


def test_observer_estimate_converges_in_the_loop(with_observer):
    np.testing.assert_allclose(with_observer.w_hat[-1], W, atol=1e-3)


@pytest.mark.parametrize('run', ['with_observer', 'without_observer'])
def test_command_within_limits_at_every_step(run, request):
    result = request.getfixturevalue(run)
    assert np.all(np.isfinite(result.N))
    assert np.max(np.abs(result.N)) <= result.N_max + 1e-12


def test_lmpc_holds_the_line_in_the_same_scenario():
    # Run B of the paper: the LMPC ends on the line too (e_ss 0.0023 m measured at 500 s).
    result = simulate(PAPER.replace(mpc__model='linear'))
    metrics = result.metrics()
    assert abs(metrics['e_ss']) < 0.05
    assert np.max(np.abs(result.N)) <= result.N_max + 1e-12
    assert result.fallbacks.sum() == 0


def test_log_is_sampled_at_the_observer_rate():
    result = simulate(PAPER.replace(sim__duration=10.0))
    assert result.t.shape == (10 * 20 + 1,)
    np.testing.assert_allclose(np.diff(result.t), 1.0 / 20.0)
    assert result.solve_times.shape == (10,)


@pytest.mark.parametrize('plant', [
    {'plant__own_vehicle': True, 'plant_vehicle__delta_max': 0.2345},
    {'vehicle__fin_time_constant': 0.3}])
def test_fin_feedback_keeps_what_the_fin_did_out_of_the_estimate(plant):
    # A fin that stops at 13.4 deg (9 N m) while the controller commands up to 15 deg
    # (10.06 N m), or that lags by 0.3 s, over the paper's first 30 s: booking the command
    # takes the deficit for a yaw moment (measured: w4 error 0.0154 and 0.0050 rad/s^2 RMS),
    # booking the angle the plant reports for each period does not (0.00038 and 0.00039: the
    # estimate's own transient). observer_node books the same reports (test_ros_bags.py).
    config = Config().replace(sim__duration=30.0, **plant)
    rms = {}
    for source in ('command', 'feedback'):
        result = simulate(config.replace(observer__input=source))
        rms[source] = np.sqrt(np.mean((result.w_hat[:, 3] - result.w_true[3]) ** 2))
    assert rms['command'] > 0.004
    assert rms['feedback'] < 0.001
