"""The vertical plane (issue 21): the model, its steady state, the vertical MPC against IPOPT,
and the 3-D survey in the pure simulation."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from auv_domp.config import Config, ConfigError, load_config
from auv_domp.control import condensed
from auv_domp.control.vertical_mpc import PITCH_MARGIN, VerticalMpc
from auv_domp.docs_figures import survey3d_runs
from auv_domp.metrics import line_end_samples
from auv_domp.model import rk4
from auv_domp.simulator import simulate
from auv_domp.vertical_model import (discrete_model, dynamics, prediction_inputs,
                                     prediction_model, PREDICTION_INPUTS, steady_state,
                                     steady_state_function)
from auv_domp.vertical_route import DepthProfile
from auv_domp.route import Route

from pathlib import Path

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'
VERTICAL = Config().vertical
U = 2.5


def test_the_steady_state_zeroes_the_model_under_a_disturbance():
    w = np.array([0.1, 0.0, -3.0 / VERTICAL.heave_mass, 1.5 / VERTICAL.pitch_inertia])
    for theta_p in (0.0, 0.17, -0.1):
        x, M = steady_state(w, VERTICAL, U, theta_p)
        assert np.max(np.abs(dynamics(x, M, w, VERTICAL, U, theta_p))) < 1e-12
        assert x[0] == 0.0 and abs(M) < VERTICAL.n_max_at(U)


def test_the_compiled_steady_state_is_the_python_one():
    # The native step's target (Newton with the exact slope, unrolled) against the Python one
    # (central differences, stopped at rounding): measured 2e-15 over 500 disturbances.
    target = steady_state_function(VERTICAL)
    rng = np.random.default_rng(0)
    for _ in range(500):
        w = rng.normal(0.0, [0.2, 0.02, 0.3, 0.5])
        u, theta_p = rng.uniform(0.5, 2.5), rng.uniform(-0.3, 0.3)
        x_t, M_t, ok = (np.asarray(a).ravel() for a in target(w, [u, theta_p]))
        x, M = steady_state(w, VERTICAL, u, theta_p)
        assert ok == 1.0
        np.testing.assert_allclose(x_t, x, rtol=0, atol=1e-12)
        assert M_t == pytest.approx(M, rel=1e-12, abs=1e-12)
    with pytest.raises(ValueError):  # a current across the leg faster than the vehicle
        steady_state([3.0, 0.0, 0.0, 0.0], VERTICAL, U)
    assert float(target([3.0, 0.0, 0.0, 0.0], [U, 0.0])[2]) == 0.0


def test_numpy_and_casadi_give_the_same_rates():
    x, w = np.array([0.3, 0.05, -0.02, 0.01]), np.array([0.1, 0.0, 0.02, -0.1])
    xs, ws = ca.SX.sym('x', 4), ca.SX.sym('w', 4)
    f = ca.Function('f', [xs, ws], [dynamics(xs, 1.2, ws, VERTICAL, U, 0.1)])
    assert np.allclose(f(x, w).full().ravel(), dynamics(x, 1.2, w, VERTICAL, U, 0.1),
                       rtol=0, atol=1e-14)


def test_the_prediction_model_takes_the_legs_pitch_as_its_sine_and_cosine():
    # VerticalMpc's model and target (the leg's sine and cosine among the inputs, taken once a
    # step) against an RK4 period of the NumPy dynamics (which take the sine and cosine
    # themselves) and the two-input target, on level, descending and climbing legs: the same
    # formulas, so equal to rounding (measured: equal). Not against discrete_model alone: it
    # is prediction_model with the sine and cosine taken inside, so it shares a mixed-up input.
    G = prediction_model(VERTICAL, 0.2, 1)
    target, wide = (steady_state_function(VERTICAL),
                    steady_state_function(VERTICAL, PREDICTION_INPUTS))
    x, w = np.array([0.3, 0.05, -0.02, 0.01]), np.array([0.1, 0.0, 0.02, -0.1])
    for theta_p in (0.0, 0.17, -0.3):
        inputs = prediction_inputs(U, theta_p)
        period = rk4(lambda xi: dynamics(xi, 1.2, w, VERTICAL, U, theta_p), x, 0.2, 1)
        np.testing.assert_allclose(G(x, 1.2, w, inputs).full().ravel(), period,
                                   rtol=0, atol=1e-15)
        np.testing.assert_allclose(discrete_model(VERTICAL, 0.2, 1)(x, 1.2, w, [U, theta_p])
                                   .full().ravel(), period, rtol=0, atol=1e-15)
        for wide_part, part in zip(wide(w, inputs), target(w, [U, theta_p])):
            assert np.array_equal(wide_part.full(), part.full())


def test_the_model_is_open_loop_unstable_in_pitch_at_speed():
    # Why the vertical plane runs at 5 Hz: the Munk moment wins over the restoring moment.
    xs = ca.SX.sym('x', 4)
    A = ca.Function('A', [xs], [ca.jacobian(dynamics(xs, 0.0, np.zeros(4), VERTICAL, U),
                                            xs)])(np.zeros(4)).full()
    assert np.max(np.linalg.eigvals(A).real) == pytest.approx(1.558, abs=0.01)


def ipopt_plan(x0, w, theta_p, e_z_range, params, previous=None):
    """The vertical problem as a multiple-shooting NLP with slack variables for the soft
    bounds (and the moves within the stern-plane rate limit from ``previous``), solved by
    IPOPT: an independent transcription of VerticalMpc's."""
    mpc = VerticalMpc(params)
    F = discrete_model(params, params.Ts, params.substeps)
    Np, Nc = params.Np, params.Nc
    x_t, M_t = mpc.target(w, U, theta_p)
    lower, upper = mpc.bounds(theta_p, e_z_range)
    opti = ca.Opti()
    X, M = opti.variable(4, Np + 1), opti.variable(Nc)
    slack = opti.variable(2, Np)
    cost = 0
    opti.subject_to(X[:, 0] == x0)
    M_max = params.n_max_at(U)
    for i in range(Np):
        M_i = M[min(i, Nc - 1)]
        opti.subject_to(X[:, i + 1] == F(X[:, i], M_i, w, ca.vertcat(U, theta_p)))
        dx = X[:, i + 1] - x_t
        cost += ca.sumsqr(np.sqrt(params.Q) * dx) + params.R * (M_i - M_t) ** 2
        for row in range(2):  # e_z and theta_r have bounds
            opti.subject_to(slack[row, i] >= X[row, i + 1] - upper[row])
            opti.subject_to(slack[row, i] >= lower[row] - X[row, i + 1])
            opti.subject_to(slack[row, i] >= 0)
        cost += params.envelope_weight * ca.sumsqr(slack[:, i])
    dx = X[:, Np] - x_t
    cost += ca.mtimes([dx.T, mpc.terminal, dx])  # vertical.terminal (zero for none)
    opti.subject_to(opti.bounded(-M_max, M, M_max))
    if params.stern_rate_limit > 0.0:
        move = params.stern_gain * U ** 2 * params.stern_rate_limit * params.Ts
        opti.subject_to(opti.bounded(-move, M[1:] - M[:-1], move))
        opti.subject_to(opti.bounded(-move, M[0] - previous, move))
    opti.minimize(cost)
    opti.solver('ipopt', {'print_time': False}, {'print_level': 0, 'sb': 'yes', 'tol': 1e-12})
    return opti.solve().value(M), mpc.step(x0, w, U, theta_p, e_z_range, previous)


@pytest.mark.parametrize('x0, theta_p, e_z_range', [
    ([2.0, 0.0, 0.0, 0.0], 0.0, (-1e9, 1e9)),          # 2 m above: pitches down, saturates
    ([-0.5, 0.1, 0.02, -0.05], 0.17, (-1e9, 1e9)),     # on a descent leg
    ([3.0, 0.0, 0.0, 0.0], 0.0, (-1e9, 2.0)),          # above the surface envelope
])
@pytest.mark.parametrize('terminal', ['none', 'lqr'])
def test_the_vertical_mpc_finds_the_plan_ipopt_finds(x0, theta_p, e_z_range, terminal):
    w = np.array([0.1, 0.0, -3.0 / VERTICAL.heave_mass, 1.5 / VERTICAL.pitch_inertia])
    params = dataclasses.replace(VERTICAL, terminal=terminal)
    reference, step = ipopt_plan(np.array(x0), w, theta_p, e_z_range, params)
    assert step.success
    assert np.max(np.abs(step.M_pred[:VERTICAL.Nc] - reference)) < 1e-5 * VERTICAL.n_max_at(U)


def test_the_lqr_terminal_weight_is_the_cost_to_go_of_the_linearised_plane():
    # P = A'PA - A'PB (R + B'PB)^-1 B'PA + Q for the model linearised about level flight at
    # the nominal speed; the unstable pitch mode makes it large along theta.
    params = dataclasses.replace(VERTICAL, terminal='lqr')
    mpc = VerticalMpc(params, speed=U)
    x, M = ca.SX.sym('x', 4), ca.SX.sym('M')
    F = discrete_model(params, params.Ts, params.substeps)
    x_next = F(x, M, np.zeros(4), ca.vertcat(U, 0.0))
    A = np.array(ca.Function('A', [x, M], [ca.jacobian(x_next, x)])(np.zeros(4), 0.0))
    B = np.array(ca.Function('B', [x, M], [ca.jacobian(x_next, M)])(np.zeros(4), 0.0))
    P, R = mpc.terminal, np.array([[params.R]])
    riccati = (A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
               + np.diag(params.Q))
    np.testing.assert_allclose(P, riccati, rtol=1e-9, atol=1e-9 * np.abs(P).max())
    assert np.all(np.linalg.eigvalsh(P) > 0.0)
    assert not VerticalMpc(VERTICAL).terminal.any()


def test_a_changed_envelope_reaches_the_next_step():
    # The step hands its soft bounds over only when the leg's pitch or the envelope change:
    # a controller that has flown without the envelope, then with it and without it again,
    # plans as fresh ones do (cold each time, so that only the bounds can differ).
    w = np.array([0.1, 0.0, -3.0 / VERTICAL.heave_mass, 1.5 / VERTICAL.pitch_inertia])
    x0, flown, plans = np.array([3.0, 0.0, 0.0, 0.0]), VerticalMpc(VERTICAL), {}
    for e_z_range in ((-1e9, 1e9), (-1e9, 2.0), (-1e9, 2.0), (-1e9, 1e9)):
        flown.reset()
        step = flown.step(x0, w, U, 0.0, e_z_range)
        fresh = VerticalMpc(VERTICAL).step(x0, w, U, 0.0, e_z_range)
        np.testing.assert_array_equal(step.M_pred, fresh.M_pred)
        assert step.success
        plans[e_z_range] = step.M_pred
    # The envelope 1 m below the start is a bound the plan feels (10.4 N m at the second moment).
    assert np.max(np.abs(plans[(-1e9, 2.0)] - plans[(-1e9, 1e9)])) > 1.0


@pytest.mark.usefixtures('needs_compiler')
@pytest.mark.parametrize('rate', [0.0, 0.05])
def test_the_native_vertical_step_is_the_python_solvers(monkeypatch, rate):
    # One native call (the horizontal plane's step with [u, theta_p] and the soft bounds; under
    # the stern rate limit the moves as its QP's variables) against the Python-driven condensed
    # solver: the same plans (measured 5e-11 N m; 7e-11 N m under the rate limit).
    params = dataclasses.replace(VERTICAL, stern_rate_limit=rate)
    native = VerticalMpc(params)
    monkeypatch.setenv('AUV_DOMP_NO_CODEGEN', '1')
    python = VerticalMpc(params)
    assert native.uses_native and not python.uses_native
    w = np.array([0.1, 0.0, -3.0 / VERTICAL.heave_mass, 1.5 / VERTICAL.pitch_inertia])
    cases = (([2.0, 0.0, 0.0, 0.0], 0.0, (-1e9, 1e9)),
             ([-0.5, 0.1, 0.02, -0.05], 0.17, (-1e9, 1e9)),
             ([3.0, 0.0, 0.0, 0.0], 0.0, (-1e9, 2.0)))
    for x0, theta_p, e_z_range in cases:
        x, previous = np.array(x0), 0.0
        for _ in range(5):  # the first step cold, then warm along the plan
            a = native.step(x, w, U, theta_p, e_z_range, previous)
            b = python.step(x, w, U, theta_p, e_z_range, previous)
            assert a.success and b.success
            np.testing.assert_allclose(a.M_pred, b.M_pred, atol=1e-9 * VERTICAL.n_max_at(U))
            x, previous = a.x_pred[1], a.M


@pytest.mark.usefixtures('needs_compiler')
def test_a_solve_ends_where_its_steps_contraction_says_it_has_converged(monkeypatch):
    # converged_after (sqp_step.c; condensed.py): after a whole step that the contraction since
    # the last whole step puts within the step tolerance of the solution, the native step
    # ends, checking that point's cost by the stage map alone. Along a closed loop from 2 m
    # above in the test's disturbances (cold, damped and exact-Hessian iterations among them):
    # the plans of the solver without the rule (measured 7e-13 N m apart) in fewer QPs (289
    # against 306). Taking the contraction across a damped step stopped one solve 2.3e-5 N m
    # short; dropping the rule from the native step solves as many QPs as without it.
    native = VerticalMpc(VERTICAL)
    monkeypatch.setenv('AUV_DOMP_NO_CODEGEN', '1')
    monkeypatch.setattr(condensed, 'converged_after', lambda step, previous: False)
    without = VerticalMpc(VERTICAL)
    assert native.uses_native and not without.uses_native
    w = np.array([0.1, 0.0, -3.0 / VERTICAL.heave_mass, 1.5 / VERTICAL.pitch_inertia])
    x, solved, solved_without = np.array([2.0, 0.0, 0.0, 0.0]), 0, 0
    for _ in range(40):
        a, b = native.step(x, w, U), without.step(x, w, U)
        assert a.success and b.success
        np.testing.assert_allclose(a.M_pred, b.M_pred, atol=1e-9)
        np.testing.assert_allclose(a.x_pred, b.x_pred, atol=1e-9)  # the last point's
        solved, solved_without = solved + a.iterations, solved_without + b.iterations
        x = a.x_pred[1]
    assert solved <= solved_without - 10


@pytest.mark.parametrize('x0, previous', [([2.0, 0.0, 0.0, 0.0], 0.0),
                                          ([-0.5, 0.1, 0.02, -0.05], 1.0)])
def test_under_the_stern_rate_limit_the_plan_is_ipopts(x0, previous):
    # vertical.stern_rate_limit 0.05 rad/s: moves of 0.01 rad (0.38 N m at 2.5 m/s) per step.
    params = dataclasses.replace(VERTICAL, stern_rate_limit=0.05)
    w = np.array([0.1, 0.0, -3.0 / VERTICAL.heave_mass, 1.5 / VERTICAL.pitch_inertia])
    reference, step = ipopt_plan(np.array(x0), w, 0.0, (-1e9, 1e9), params, previous)
    assert step.success
    assert np.max(np.abs(step.M_pred[:params.Nc] - reference)) < 1e-5 * params.n_max_at(U)
    moves = np.diff(np.concatenate(([previous], step.M_pred[:params.Nc])))
    move = params.stern_gain * U ** 2 * 0.05 * params.Ts
    assert np.max(np.abs(moves)) <= move * (1 + 1e-9)
    assert np.max(np.abs(moves)) > 0.99 * move  # the limit binds


def test_the_stern_rate_limit_holds_in_closed_loop_on_the_survey():
    # Measured over the survey's first 300 s at 0.05 rad/s: moves of exactly 0.01 rad, IAE of
    # e_z 32.2 m s against 28.6 without the limit (moves of 0.050 rad), offset-free; the
    # PID baseline under the same limit lost the pitch (1.77 rad).
    config = load_config(CONFIG_DIR / 'survey3d.yaml').replace(sim__duration=100.0)
    free = simulate(config).vertical
    limited = simulate(config.replace(vertical__stern_rate_limit=0.05))
    assert np.max(np.abs(np.diff(free.delta))) > 0.04
    assert np.max(np.abs(np.diff(limited.vertical.delta))) <= 0.01 + 1e-12
    metrics = limited.metrics()['vertical']
    assert abs(metrics['final']['e_z']) < 0.05
    assert metrics['max_abs_pitch'] <= config.vertical.theta_max + 0.01


def test_the_reported_stern_angle_is_the_mean_of_the_lagged_plane_over_the_period():
    # The mean over a 0.05 s period of a plane lagging its command by 0.2 s, against 50 steps
    # of 1 ms of the same plane (independent integration), after and during a reversal.
    from auv_domp.vertical_plant import VerticalPlant
    config = Config().replace(vertical__enabled=True, vertical__stern_time_constant=0.2,
                              plant__dt=0.001)
    coarse, fine = VerticalPlant(config, 0.05), VerticalPlant(config, 0.001)
    for command in (0.2, 0.2, -0.1):
        coarse.advance(command, U)
        angles = []
        for _ in range(50):
            fine.advance(command, U)
            angles.append(fine.fin_mean)
        assert coarse.fin_mean == pytest.approx(np.mean(angles), abs=1e-9)
        assert coarse.fin_mean != pytest.approx(command, abs=0.01)  # it lags


def test_stern_feedback_keeps_the_stern_lag_out_of_the_pitch_estimate():
    # A stern plane lagging by 0.5 s, which the prediction model does not know, on the 3-D
    # survey's first minute: booking the command takes the lag for a pitch moment (measured:
    # w4 error RMS 0.089 rad/s^2 over the second half), booking the reported angle does not
    # (0.0016).
    config = load_config(CONFIG_DIR / 'survey3d.yaml').replace(
        sim__duration=60.0, vertical__stern_time_constant=0.5)
    vertical = config.vertical
    truth = vertical.pitch_moment / vertical.pitch_inertia
    late = {}
    for source in ('command', 'feedback'):
        w4 = simulate(config.replace(observer__input=source)).vertical.w_hat[:, 3]
        late[source] = np.sqrt(np.mean((w4[len(w4) // 2:] - truth) ** 2))
    assert late['command'] > 0.05
    assert late['feedback'] < 0.005


def test_the_profile_descends_at_its_flight_path_angle_and_is_level_beyond_the_route():
    config = load_config(CONFIG_DIR / 'survey3d.yaml')
    profile = DepthProfile.from_config(config, Route.from_config(config).legs)
    assert np.degrees(profile.leg_pitch(5)) == pytest.approx(9.93, abs=0.01)
    start = float(profile.starts[5])
    assert profile.reference_depth(start + 57.1 / 2) == pytest.approx(15.0, abs=1e-3)
    assert profile.reference_depth(-100.0) == 10.0
    assert profile.reference_depth(1e6) == 20.0


def test_depths_are_checked_against_the_route_and_the_envelope():
    with pytest.raises(ConfigError, match='one depth per waypoint'):
        Config().replace(vertical__depths=[10.0, 10.0, 10.0])
    with pytest.raises(ConfigError, match='outside the envelope'):
        Config().replace(vertical__enabled=True, vertical__depth=150.0)


def line_ends(result, horizon):
    """Indices of the samples where each survey line ends (auv_domp.metrics)."""
    return line_end_samples(result.route, result.leg, result.pose, horizon)


@pytest.fixture(scope='module')
def survey3d():
    # The runs docs/vertical.md's table is generated from (test_docs_figures.py shares them:
    # both files in one xdist group).
    config, (do_mpc, _, pid, _) = survey3d_runs()
    return config, do_mpc, pid


def test_an_lqr_terminal_cost_holds_the_survey_closer_than_the_short_horizon_alone():
    # vertical.terminal: lqr (the infinite-horizon cost-to-go at the end of the 3 s horizon):
    # offset-free at every line end as the default, with a smaller IAE of e_z (measured 31.0
    # against 37.4 m s) within the same limits.
    config, (short, _, _, lqr) = survey3d_runs()
    horizon = config.mpc.Np * config.mpc.Ts * config.vehicle.u
    for k in line_ends(lqr, horizon):
        assert abs(lqr.vertical.x[k, 0]) < 0.05, k
    with_lqr, without = (r.metrics()['vertical'] for r in (lqr, short))
    assert with_lqr['iae_z'] < 0.9 * without['iae_z'], (with_lqr['iae_z'], without['iae_z'])
    assert with_lqr['max_abs_pitch'] <= config.vertical.theta_max
    assert with_lqr['max_abs_stern'] <= config.vertical.stern_max


def test_the_do_mpc_holds_both_planes_offset_free_on_the_3d_survey(survey3d):
    config, result, _ = survey3d
    vertical, metrics = config.vertical, result.metrics()['vertical']
    horizon = config.mpc.Np * config.mpc.Ts * config.vehicle.u
    for k in line_ends(result, horizon):
        assert abs(result.x[k, 0]) < 0.05 and abs(result.vertical.x[k, 0]) < 0.05, k
    assert abs(metrics['final']['e_z']) < 1e-3
    assert metrics['max_abs_pitch'] <= vertical.theta_max
    assert metrics['max_abs_stern'] <= vertical.stern_max
    assert vertical.min_depth <= metrics['depth']['min']
    assert metrics['depth']['max'] <= vertical.max_depth
    # The descent happened, at the profile's angle: 20 m at the end.
    assert result.vertical.depth[-1] == pytest.approx(20.0, abs=1e-3)
    assert metrics['max_abs_pitch'] > np.radians(9.0)
    # The soft pitch bound plans within theta_max - PITCH_MARGIN: the margin is what the
    # vehicle used of it.
    assert metrics['max_abs_pitch'] > vertical.theta_max - 2 * PITCH_MARGIN


def test_the_pid_baseline_holds_depth_worse_than_the_do_mpc(survey3d):
    config, result, pid = survey3d
    horizon = config.mpc.Np * config.mpc.Ts * config.vehicle.u
    ends = line_ends(pid, horizon)
    errors = [abs(pid.vertical.x[k, 0]) for k in ends]
    assert max(errors) > 0.01  # measured 0.0034, 0.046 and 0.050 m at the lines' ends
    assert max(errors) > 10 * max(abs(result.vertical.x[k, 0]) for k in ends)


def test_the_vertical_plane_moves_the_horizontal_one_only_through_the_3d_kinematics(
        monkeypatch):
    # With the vertical plane on, the horizontal plane is the 2-D run's to the bit once the
    # plant's position is moved at u instead of u cos(theta) + w sin(theta); with it, the
    # cross-track error differs by what the pitch of the trim does (measured: 0.0055 m over
    # the paper's first 60 s).
    from auv_domp.plant import Plant
    config = Config().replace(sim__duration=60.0)
    flat = simulate(config)
    both = simulate(config.replace(vertical__enabled=True))
    assert flat.vertical is None and both.vertical is not None
    assert 1e-3 < np.max(np.abs(both.x[:, 0] - flat.x[:, 0])) < 0.02
    monkeypatch.setattr(Plant, 'attitude', property(lambda self: (0.0, 0.0),
                                                    lambda self, value: None), raising=False)
    level = simulate(config.replace(vertical__enabled=True))
    assert np.array_equal(flat.x, level.x) and np.array_equal(flat.N, level.N)


def test_a_pitched_plant_turns_at_r_over_cos_pitch():
    # Without roll the heading turns at r / cos(theta) (Euler angles): from the same state
    # and command, the pitched plant's heading change is the level one's over cos(theta),
    # with the same sway and yaw rate (their dynamics do not see the heading).
    import math
    from auv_domp.plant import Plant
    config = Config().replace(plant__initial_twist=[0.1, 0.02])
    turns = {}
    for pitch in (0.0, 0.3):
        plant = Plant(config, 0.2)
        plant.attitude = (pitch, 0.0)
        before = plant.s.copy()
        after = plant.advance(3.0)[-1]
        turns[pitch] = after[2] - before[2], after[3:5]
    assert abs(turns[0.0][0]) > 1e-3
    assert turns[0.3][0] == pytest.approx(turns[0.0][0] / math.cos(0.3), rel=1e-12)
    assert np.array_equal(turns[0.3][1], turns[0.0][1])


def test_a_vertical_horizon_single_shooting_cannot_hold_is_refused_by_name():
    # vertical.Np = 50 at 2.5 m/s: 10 s of the +1.56 1/s pitch mode, e^15.6, which the SQP
    # fails to solve at 703 steps in 1000 on the 3-D survey: refused with the largest
    # horizon it holds at that speed; at 1 m/s the mode is slow and 50 steps are taken.
    from auv_domp.control.vertical_guidance import VerticalGuidance
    config = Config().replace(vertical__enabled=True, vertical__Np=50, vertical__Nc=10)
    with pytest.raises(ConfigError, match=r'vertical\.Np = 50 predicts 10 s of the unstable '
                       r'pitch mode \(\+1\.56 1/s at vehicle\.u = 2\.5 m/s\).*at most 38'):
        VerticalGuidance(config, Route.from_config(config))
    VerticalGuidance(config.replace(vertical__Np=38), Route.from_config(config))
    slow = config.replace(vehicle__u=1.0)
    VerticalGuidance(slow, Route.from_config(slow))


@pytest.mark.parametrize('native', [True, False])
def test_the_long_horizon_path_bounds_the_plan_as_ipopt_does(monkeypatch, request, native):
    # Np * Nc = 420 > FUSED_LIMIT: without a C compiler the rollout evaluation, its soft
    # bounds in NumPy and its exact Hessian (MX, from the fourth iteration: Gauss-Newton alone
    # does not converge here with one RK4 step a period); the native step beside it. (Np = 50
    # at 0.2 s fails: 10 s of the unstable pitch mode, e^15, is beyond single shooting.)
    if native:
        request.getfixturevalue('needs_compiler')
    else:
        monkeypatch.setenv('AUV_DOMP_NO_CODEGEN', '1')
    params = Config().replace(vertical__Np=30, vertical__Nc=14).vertical
    assert VerticalMpc(params).uses_native == native
    w = np.array([0.0, 0.0, 0.0, 0.5 / VERTICAL.pitch_inertia])
    reference, step = ipopt_plan(np.array([1.0, 0.0, 0.0, 0.0]), w, 0.0, (-1e9, 0.5), params)
    assert step.success
    assert np.max(np.abs(step.M_pred[:params.Nc] - reference)) < 1e-5 * params.n_max_at(U)


def test_the_loop_books_each_period_once_and_steps_every_vertical_ts():
    # The loop mpc_node runs on odometry: a repeated stamp (a paused plant) books nothing,
    # the controller steps at 0, 0.2, 0.4 s of a 20 Hz stream, and a rebuilt guidance goes on
    # from the estimate of the one it replaces. (The PID: the schedule is the controller's
    # either way, and it builds no solver.)
    from auv_domp.control.vertical_guidance import VerticalGuidance
    config = Config().replace(vertical__enabled=True, vertical__initial_state=[8.0, 0, 0, 0],
                              vertical__controller='pid')
    route = Route.from_config(config)
    guidance = VerticalGuidance(config, route)
    state = np.array([-8.0, 0.0, 0.0, 0.0])
    steps = []
    for k in range(9):
        _, command = guidance.sample(0.05 * k, 0, 100.0 + 0.125 * k, 0.0, state, 2.5)
        steps.append(command is not None)
        if k == 4:
            before = guidance.observer.w_hat.copy(), guidance.observer.x_hat.copy()
            assert guidance.sample(0.2, 0, 100.5, 0.0, state, 2.5)[1] is None
            np.testing.assert_array_equal(guidance.observer.w_hat, before[0])
            np.testing.assert_array_equal(guidance.observer.x_hat, before[1])
    assert steps == [True, False, False, False, True, False, False, False, True]
    assert np.any(guidance.observer.w_hat != 0.0)
    rebuilt = VerticalGuidance(config.replace(vertical__pid_depth=[0.1, 0.004]), route)
    rebuilt.continue_from(guidance)
    np.testing.assert_array_equal(rebuilt.observer.w_hat, guidance.observer.w_hat)
    assert rebuilt.sample(0.45, 0, 101.1, 0.0, state, 2.5)[1] is None  # same schedule


def _vertical_recording(result):
    from auv_domp.vertical_identification import VerticalRecording
    v = result.vertical
    state = np.column_stack((-v.depth, v.pitch, v.x[:, 2], v.x[:, 3]))
    return VerticalRecording(t=result.t, state=state, u=result.u, command_t=result.t,
                             command=v.delta, kind='fin')


def test_a_pitch_damping_that_is_all_quadratic_is_identified():
    # A plant without linear pitch damping (Prestero's REMUS has little: M_uq = -2 against
    # M_qq = -188; on the 6-DOF REMUS of benchmarks/remus_6dof.py the fit gave -0.61): the
    # linear term came out -0.06 and the recording was refused. Now refitted without it.
    from auv_domp.vertical_identification import identify_vertical
    prior = Config().replace(vertical__enabled=True, plant__input='fin', vertical__current=0.1,
                             vertical__pitch_moment=1.5)
    plant = prior.replace(plant__own_vertical=True, plant_vertical__pitch_damping=0.0,
                          sim__duration=200.0, vertical__controller='zigzag')
    result = identify_vertical(_vertical_recording(simulate(plant)), prior)
    assert result.vertical.pitch_damping == 0.0 and not result.fit['linear_pitch_damping']
    assert any(w.startswith('pitch_damping came out negative') for w in result.warnings)
    assert result.refusal() is None
    assert result.validation['pitch_rad']['median'] < 0.005  # measured 0.0005 rad
    assert result.vertical.restoring == pytest.approx(prior.vertical.restoring, rel=0.05)


def test_the_vertical_zigzag_identifies_the_ratios_and_an_mpc_run_is_refused():
    # The vertical identification without ROS (the bag path: test_ros_identification): a
    # vehicle with half the pitch inertia and damping, 0.7 of the stern gain and 1.5 of the
    # restoring moment; only ratios to the pitch inertia are identifiable from stern angles.
    from auv_domp.identification import IdentificationError
    from auv_domp.vertical_identification import identify_vertical
    prior = Config().replace(vertical__enabled=True, plant__input='fin', vertical__current=0.1,
                             vertical__pitch_moment=1.5)
    v = prior.vertical
    plant = prior.replace(plant__own_vertical=True,
                          plant_vertical__pitch_inertia=0.5 * v.pitch_inertia,
                          plant_vertical__pitch_damping=0.5 * v.pitch_damping,
                          plant_vertical__pitch_damping_quadratic=0.5
                          * v.pitch_damping_quadratic,
                          plant_vertical__stern_gain=0.7 * v.stern_gain,
                          plant_vertical__restoring=1.5 * v.restoring, sim__duration=200.0)
    recording = _vertical_recording(simulate(plant.replace(vertical__controller='zigzag')))
    result = identify_vertical(recording, prior)
    true, found = plant.plant_vertical, result.vertical
    assert found.pitch_inertia == v.pitch_inertia  # the prior's
    for name in ('stern_gain', 'restoring', 'munk', 'pitch_damping'):  # measured 2-8 % off
        assert getattr(found, name) / found.pitch_inertia == pytest.approx(
            getattr(true, name) / true.pitch_inertia, rel=0.1), name
    assert result.disturbances[0]['current'] == pytest.approx(0.1, abs=1e-3)
    assert result.validation['pitch_rad']['median'] < 0.005 and result.refusal() is None
    # The prior's weight is an unstable law on the identified model (measured: inf).
    assert result.config.vertical.R < v.R and 'vertical.R' in result.reasons[0]
    assert result.config.vertical.controller == 'mpc'  # the file flies no excitation
    # A prior horizon of 38 steps holds the prior's model (e^11.8) but not the identified,
    # faster one: the file gets the largest the controller takes for it, and says why.
    from auv_domp.control.vertical_mpc import check_horizon, largest_horizon
    assert result.config.vertical.Np == v.Np  # 15 steps hold both
    long = identify_vertical(recording, prior.replace(vertical__Np=38))
    assert long.config.vertical.Np == largest_horizon(long.vertical, prior.vehicle.u) < 38
    check_horizon(long.config.vertical, prior.vehicle.u)
    assert any(r.startswith(f'vertical.Np = {long.config.vertical.Np} (the prior\'s 38)')
               for r in long.reasons)
    with pytest.raises(IdentificationError, match='reversed .* vertical zig-zag'):
        identify_vertical(_vertical_recording(simulate(plant.replace(sim__duration=60.0))),
                          prior)
