"""observer_node's timing logic, driven by calling its callbacks in order (one process, no
message exchange): estimates published ahead, confirmed, deferred until the command over the
interval arrives, all equal to the core observer fed the same samples and torques."""

import math

import numpy as np
import pytest
import rclpy

from auv_domp.estimation.observer import DisturbanceObserver
from auv_domp.config import Config
from auv_domp.ros import conversions
from auv_domp.ros.observer_node import ObserverNode
from auv_domp.ros.parameters import overrides

pytestmark = pytest.mark.ros

CONFIG = Config()
PERIOD = 1.0 / CONFIG.observer.rate


@pytest.fixture
def node(node_alone):
    node = node_alone(ObserverNode, CONFIG)
    published = []
    node._publish = lambda seconds: published.append((round(seconds, 9),
                                                      node.observer.w_hat.copy()))
    return node, published


def state(k):
    """World state of sample k: a vehicle drifting off the line and turning."""
    return np.array([2.5 * PERIOD * k, 10.0 + 0.01 * k, 0.5 - 0.002 * k, 0.1, -0.01])


def odom(k):
    return conversions.odometry(state(k), 2.5, k * PERIOD, 'odom', 'base_link')


def torque(k, N):
    return conversions.torque_command(N, k * PERIOD, 'base_link')


def reference(torques):
    """The core observer over samples 0..len(torques): sample k's interval uses torques[k]."""
    observer = DisturbanceObserver(CONFIG.observer, CONFIG.vehicle)
    line = conversions.Line((0.0, 0.0), (1000.0, 0.0))
    observer.reset(line.path_state(*state(0)))
    out = []
    for k, N in enumerate(torques):
        out.append(observer.update(line.path_state(*state(k)), N).copy())
    return out


def test_estimates_go_out_ahead_and_are_confirmed(node):
    node, published = node
    N = [5.0, 5.0, -3.0, -3.0]
    node._on_odom(odom(0))
    for k, value in enumerate(N):
        node._on_torque(torque(k, value))          # the answer to sample k ...
        node._on_odom(odom(k + 1))                 # ... comes before sample k + 1
    stamps = [t for t, _ in published]
    assert stamps == [round(k * PERIOD, 9) for k in range(len(N) + 1)]  # each stamp once
    assert node.predictions == len(N)
    for (_, w), expected in zip(published[1:], reference(N)):
        np.testing.assert_allclose(w, expected, rtol=1e-12, atol=1e-15)


def test_a_sample_waits_for_the_command_over_its_interval(node):
    node, published = node
    node._on_odom(odom(0))
    node._on_torque(torque(0, 5.0))
    node._on_odom(odom(1))
    node._on_odom(odom(2))                 # the command answering sample 1 is late
    assert [t for t, _ in published] == [0.0, round(PERIOD, 9)]
    node._on_torque(torque(1, -4.0))       # it comes: sample 2 completes with it
    assert published[-1][0] == round(2 * PERIOD, 9)
    np.testing.assert_allclose(published[-1][1], reference([5.0, -4.0])[-1], rtol=1e-12)


def test_a_command_that_never_comes_is_replaced_by_the_newest_after_the_backlog(node):
    from auv_domp.ros.observer_node import BACKLOG
    node, published = node
    node._on_odom(odom(0))
    node._on_torque(torque(0, 2.0))
    node._on_odom(odom(1))
    node._on_odom(odom(2))                 # no answer to sample 1: sample 2 waits ...
    for k in range(BACKLOG):               # ... with the samples behind it queued ...
        node._on_odom(odom(3 + k))
        assert [t for t, _ in published][-1] == round(PERIOD, 9)
    node._on_odom(odom(3 + BACKLOG))       # ... until one more came: the newest command
    assert [t for t, _ in published][:3] == [0.0, round(PERIOD, 9), round(2 * PERIOD, 9)]
    np.testing.assert_allclose(published[2][1], reference([2.0, 2.0])[-1], rtol=1e-12)
    # Counted and said on the next report.
    statuses = []
    node.diag_pub.publish = lambda msg: statuses.append(msg.status[0])
    node._publish_diagnostics()
    values = {kv.key: kv.value for kv in statuses[-1].values}
    assert (statuses[-1].level, statuses[-1].message, values['newest_commands']) == (
        b'\x01', 'no command for an interval: the newest was booked', '1')


def test_repeats_of_a_waiting_sample_do_not_make_it_book_the_newest_command(node):
    # A paused plant repeats its last sample every tick of wall time: those are not samples
    # behind the waiting one, and however many come, it waits for its own command.
    from auv_domp.ros.observer_node import BACKLOG
    node, published = node
    node._on_odom(odom(0))
    node._on_torque(torque(0, 2.0))
    node._on_odom(odom(1))
    node._on_odom(odom(2))                 # waits for the answer to sample 1 ...
    for _ in range(2 * BACKLOG):           # ... however often it is repeated
        node._on_odom(odom(2))
    assert [t for t, _ in published][-1] == round(PERIOD, 9)
    node._on_torque(torque(1, -4.0))
    assert published[-1][0] == round(2 * PERIOD, 9) and node.newest_commands == 0
    np.testing.assert_allclose(published[-1][1], reference([2.0, -4.0])[-1], rtol=1e-12)


def test_a_command_overtaken_by_the_next_samples_is_booked_when_it_comes(node):
    # Under load the plant's next samples can arrive before the command answering the last
    # one (its writer preempted between its readers): they wait in order, and each interval
    # is booked with its own command, as if nothing had overtaken it.
    node, published = node
    node._on_odom(odom(0))
    node._on_torque(torque(0, 1.0))
    node._on_odom(odom(1))
    node._on_odom(odom(2))                 # before the answer to sample 1 ...
    node._on_odom(odom(3))
    node._on_torque(torque(1, 2.0))        # ... which comes now, then the next
    node._on_torque(torque(2, 3.0))
    node._on_torque(torque(3, 4.0))
    node._on_odom(odom(4))
    stamps = sorted({t for t, _ in published})
    assert stamps[:5] == [round(k * PERIOD, 9) for k in range(5)]
    np.testing.assert_allclose(published[-1][1], reference([1.0, 2.0, 3.0, 4.0])[-1],
                               rtol=1e-12)


def test_a_later_command_ends_the_wait_at_once(node):
    node, published = node
    node._on_odom(odom(0))
    node._on_torque(torque(0, 2.0))
    node._on_odom(odom(1))
    node._on_odom(odom(2))                 # waits for the answer to sample 1 ...
    node._on_torque(torque(2, 3.0))        # ... which was never sent: the newest, now
    booked = dict(published)
    assert round(2 * PERIOD, 9) in booked  # (and the next one published ahead)
    np.testing.assert_allclose(booked[round(2 * PERIOD, 9)], reference([2.0, 3.0])[-1],
                               rtol=1e-12)


def wait_then_fall_silent(node, behind=()):
    """Samples 0, 1, 2 with the command of 0 only, so that 2 waits for the answer to 1, the
    samples ``behind`` after it; then no odometry for twice the (shortened) timeout."""
    import time
    node.config = node.config.replace(safety__odom_timeout=0.05)
    node._on_odom(odom(0))
    node._on_torque(torque(0, 2.0))
    node._on_odom(odom(1))
    for k in (2, *behind):
        node._on_odom(odom(k))
    time.sleep(0.1)


def test_a_source_that_restarts_while_a_sample_waits_starts_a_new_estimate(node):
    node, published = node
    wait_then_fall_silent(node)            # then the source starts again at 0
    count = len(published)
    node._on_odom(odom(0))                 # older than the track: refused (docs/faults.md)
    node._on_odom(odom(1))
    assert len(published) == count and node.gate.rejected == 2
    node._on_odom(odom(2))                 # back on the track after the silence
    assert published[-1][0] == round(2 * PERIOD, 9) and node._deferred is None


def test_a_new_start_behind_waiting_samples_keeps_the_new_clocks_commands(node):
    # A source starts again (here after a silence) while samples of the old clock wait
    # behind one whose command never came: those go with the old clock at once, before the
    # new clock's commands arrive. Taken in turn behind them, the new start had cleared the
    # commands that came meanwhile (booking the newest for its intervals) and booked a new
    # clock's command for an old interval.
    node, published = node
    wait_then_fall_silent(node, behind=[3])  # then a new start at sample 10
    node._on_odom(odom(10))
    assert node._deferred is None and published[-1][0] == round(10 * PERIOD, 9)
    for k, N in zip(range(10, 14), [1.0, -1.0, 3.0, -2.0]):
        node._on_torque(torque(k, N))
        node._on_odom(odom(k + 1))
    assert node.newest_commands == 0 and node._deferred is None
    assert published[-1][0] == round(14 * PERIOD, 9)


def test_samples_that_go_on_from_the_last_after_a_stall_are_booked_in_order(node):
    # The node stalled (or the samples' delivery did) for longer than the odometry timeout,
    # and the samples then come on from the last stamp: late, not a silent source. They are
    # booked in order with the commands that came meanwhile, not taken for a new start
    # (which threw those commands away: 70 intervals of a stalled node booked the newest).
    import time
    node, published = node
    node.config = node.config.replace(safety__odom_timeout=0.07)  # over a period (0.05 s)
    node._on_odom(odom(0))
    for k, N in enumerate([1.0, 2.0, 3.0]):
        node._on_torque(torque(k, N))
        if k == 2:
            time.sleep(0.15)               # no odometry for twice the timeout
        node._on_odom(odom(k + 1))
    assert node.observer.resets == 0
    np.testing.assert_allclose(published[-1][1], reference([1.0, 2.0, 3.0])[-1], rtol=1e-12)


@pytest.mark.parametrize('source', ['command', 'feedback'])
def test_inputs_taken_long_before_their_odometry_are_all_booked(source):
    # A node that fell behind can take one topic's queue ahead of the odometry's (up to
    # qos.OBSERVER_QUEUE samples): each interval still finds its own command or report.
    # Keeping 50, 9 (commands) and 10 (reports) of 60 booked another input.
    context, node, published = feedback_node()
    node.feedback = source == 'feedback'
    try:
        node._on_odom(odom(0))
        inputs = [0.01 * (k % 7) for k in range(60)]
        for k, delta in enumerate(inputs):
            node._on_torque(torque(k, CONFIG.vehicle.fin_torque(delta, CONFIG.vehicle.u)))
            node._on_fin(conversions.fin_command(delta, (k + 1) * PERIOD, 'base_link'))
        for k in range(60):
            node._on_odom(odom(k + 1))
        assert (node.feedback_fallbacks, node.newest_commands) == (0, 0)
        torques = [CONFIG.vehicle.fin_torque(d, CONFIG.vehicle.u) for d in inputs]
        np.testing.assert_allclose(published[-1][1], reference(torques)[-1], rtol=1e-9)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_diagnostics_warn_for_what_happened_since_the_last_report(node):
    node, _ = node
    levels = []
    node.diag_pub.publish = lambda msg: levels.append((msg.status[0].level,
                                                       msg.status[0].message))
    node._publish_diagnostics()
    node.observer.resets += 1
    node._publish_diagnostics()
    node._publish_diagnostics()
    node._on_odom(conversions.odometry(state(0), 2.5, 0.0, 'map', 'base_link'))  # wrong frame
    node._publish_diagnostics()
    node._publish_diagnostics()
    ok, warn = b'\x00', b'\x01'
    assert [level for level, _ in levels] == [ok, warn, ok, warn, ok]
    assert 'reset' in levels[1][1] and 'odometry rejected' in levels[3][1]


def test_a_non_finite_command_is_dropped_at_input_and_counted(node):
    node, published = node
    N = [5.0, 5.0, -3.0, -3.0]
    node._on_odom(odom(0))
    for k, value in enumerate(N):
        node._on_torque(torque(k, math.nan))       # junk first: never booked ...
        node._on_torque(torque(k, value))          # ... the genuine answer is
        node._on_odom(odom(k + 1))
    assert node.rejected_commands == len(N) and node.observer.resets == 0
    for (_, w), expected in zip(published[1:], reference(N)):
        np.testing.assert_allclose(w, expected, rtol=1e-12, atol=1e-15)


def feedback_node(tolerance=None):
    context = rclpy.context.Context()
    rclpy.init(context=context)
    config = CONFIG.replace(observer__input='feedback')
    if tolerance is not None:
        config = config.replace(observer__feedback_tolerance=tolerance)
    node = ObserverNode(context=context, parameter_overrides=overrides(config))
    published = []
    node._publish = lambda seconds: published.append((round(seconds, 9),
                                                      node.observer.w_hat.copy()))
    return context, node, published


@pytest.mark.parametrize('offset', [0.0, 0.001, -0.001])
def test_fin_feedback_stamped_a_little_off_the_odometry_is_the_interval_s(offset):
    # A driver stamps joint_states with its own clock: 1 ms off the odometry. The fin over
    # each interval is the one reported at its end, and the command (2.0) is never booked.
    fins = [0.05, 0.05, -0.03, -0.03]
    context, node, published = feedback_node()
    try:
        node._on_odom(odom(0))
        for k, delta in enumerate(fins):
            node._on_torque(torque(k, 2.0))
            node._on_fin(conversions.fin_command(delta, (k + 1) * PERIOD + offset, 'base_link'))
            node._on_odom(odom(k + 1))
        assert node.feedback_fallbacks == 0
        torques = [CONFIG.vehicle.fin_torque(d, CONFIG.vehicle.u) for d in fins]
        for (_, w), expected in zip(published[1:], reference(torques)):
            np.testing.assert_allclose(w, expected, rtol=1e-12, atol=1e-15)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_an_interval_without_feedback_books_the_command_and_counts_it():
    context, node, published = feedback_node(tolerance=0.0)  # exact stamps only
    try:
        node._on_odom(odom(0))
        node._on_torque(torque(0, 2.0))
        node._on_fin(conversions.fin_command(0.05, PERIOD + 0.001, 'base_link'))
        node._on_odom(odom(1))             # waits for the feedback at its end ...
        node._on_torque(torque(1, 2.0))
        node._on_odom(odom(2))             # ... which never comes: the command, counted
        assert node.feedback_fallbacks == 1
        np.testing.assert_allclose(published[1][1], reference([2.0])[-1], rtol=1e-12)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_fin_report_beyond_the_fins_reach_is_refused_and_the_command_booked():
    # A driver reporting degrees as radians (15 "rad" for 15 deg): the observer's input guard
    # would book it as the fin at its stop, silently. Refused, counted and warned; the
    # interval books the command (2.0 N m) as one without a report, and the estimate is the
    # core observer's with the command there.
    fins = [0.05, 15.0, -0.03, -0.03]
    context, node, published = feedback_node()
    statuses = []
    node.diag_pub.publish = lambda msg: statuses.extend(msg.status)
    try:
        node._on_odom(odom(0))
        for k, delta in enumerate(fins):
            node._on_torque(torque(k, 2.0))
            node._on_fin(conversions.fin_command(delta, (k + 1) * PERIOD, 'base_link'))
            node._on_odom(odom(k + 1))
        assert node.refused_reports == 1 and node.feedback_fallbacks == 1
        torques = [CONFIG.vehicle.fin_torque(d, CONFIG.vehicle.u) for d in fins]
        torques[1] = 2.0
        for (_, w), expected in zip(published[1:], reference(torques)):
            np.testing.assert_allclose(w, expected, rtol=1e-12, atol=1e-15)
        node._publish_diagnostics()
        assert statuses[-1].message == "fin report refused: beyond the fin's reach"
        assert {kv.key: kv.value for kv in statuses[-1].values}['refused_reports'] == '1'
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_changed_feedback_tolerance_matches_the_next_reports_with_it():
    # observer.feedback_tolerance set at run time: a report 1 ms off its interval's end is
    # the interval's under the default 0.25 of a period, a fallback to the command under 0.0
    # once the change is in, and the interval's again when the tolerance is set back.
    from rclpy.parameter import Parameter
    context, node, published = feedback_node()
    try:
        def interval(k):
            node._on_torque(torque(k, 2.0))
            node._on_fin(conversions.fin_command(0.05, (k + 1) * PERIOD + 0.001, 'base_link'))
            node._on_odom(odom(k + 1))

        def tolerance(value):
            result = node.set_parameters([Parameter('observer.feedback_tolerance',
                                                    value=value)])
            assert result[0].successful

        node._on_odom(odom(0))
        interval(0)
        assert node.feedback_fallbacks == 0
        tolerance(0.0)
        for k in (1, 2, 3):  # the rebuild at the next sample judges its interval already
            interval(k)
        assert node.feedback_fallbacks == 3
        tolerance(0.25)
        for k in (4, 5, 6):
            interval(k)
        assert node.feedback_fallbacks == 3
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_route_received_moves_the_estimate_to_its_first_leg(node):
    # A reversed line: the current across it is the one across the old line, negated (the
    # memory of the world current), and the leg is the new route's first from the next sample.
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    node, published = node
    node._on_odom(odom(0))
    for k in range(40):
        node._on_torque(torque(k, 2.0))
        node._on_odom(odom(k + 1))
    before = node.observer.w_hat.copy()
    route = Path()
    route.header.frame_id = 'odom'
    for x in (1000.0, 0.0):
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = x, 10.0
        route.poses.append(pose)
    node._on_route(route)
    assert node.tracker.leg == conversions.Line((0.0, 0.0), (1000.0, 0.0))  # until a sample
    node._on_torque(torque(40, 2.0))
    node._on_odom(odom(41))
    assert node.tracker.leg == conversions.Line((1000.0, 10.0), (0.0, 10.0))
    assert node.observer.w_hat[0] == pytest.approx(-before[0], abs=1e-12)
    assert node.routes.values(node.config)['route_source'] == 'topic'
    route.header.frame_id = 'map'
    node._on_route(route)
    assert node.routes.rejected == 1 and "frame 'map'" in node.routes.last_rejection


VERTICAL = CONFIG.replace(vertical__enabled=True)


def vertical_state(k):
    """Vertical state [Z, theta, w, q] of sample k: 2 m above 10 m, pitching down."""
    return np.array([-8.0 - 0.01 * k, 0.05 + 0.003 * k, 0.02, 0.01 - 0.0005 * k])


def vertical_reference(moments):
    """The core vertical estimator over samples 0..len(moments) (sample k's interval books
    moments[k]), as mpc_node's VerticalGuidance books them."""
    from auv_domp.estimation.vertical_estimator import VerticalEstimator
    from auv_domp.route import Route
    estimator = VerticalEstimator(VERTICAL, Route.from_config(VERTICAL))
    out, x = [], None
    for k in range(len(moments) + 1):
        X, Y = state(k)[:2]
        if x is not None:
            estimator.observe(x, moments[k - 1], 2.5, PERIOD)
        x = estimator.path_state(0, X, Y, vertical_state(k))
        out.append(estimator.w_hat.copy())
    return out


@pytest.mark.parametrize('order', ['ahead', 'deferred', 'mixed'])
def test_the_vertical_estimate_is_the_core_estimators_in_any_arrival_order(order):
    # The estimate published beside the horizontal one is the same code fed the same samples
    # and moments (torque.y), whether a command comes before the next odometry (the estimate
    # goes out ahead), after it (the sample waits) or either way.
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = ObserverNode(context=context, parameter_overrides=overrides(VERTICAL))
    published = {}
    node._publish = lambda seconds: published.__setitem__(round(seconds, 9),
                                                          node.vertical.w_hat.copy())
    try:
        moments = [1.0, 1.0, -2.0, -2.0, 0.5, 3.0, 3.0, -1.0]

        def vertical_odom(k):
            return conversions.odometry(state(k), 2.5, k * PERIOD, 'odom', 'base_link',
                                        vertical=vertical_state(k))

        node._on_odom(vertical_odom(0))
        for k, M in enumerate(moments):
            command = conversions.torque_command(0.5, k * PERIOD, 'base_link', M)
            # (The first command comes in time: before any is heard a sample does not wait.)
            late = k > 0 and (order == 'deferred' or (order == 'mixed' and k % 3 == 1))
            if late:
                node._on_odom(vertical_odom(k + 1))
                node._on_torque(command)
            else:
                node._on_torque(command)
                node._on_odom(vertical_odom(k + 1))
        expected = vertical_reference(moments)
        for k, w in enumerate(expected):
            np.testing.assert_allclose(published[round(k * PERIOD, 9)], w, rtol=1e-12,
                                       atol=1e-15)
        assert np.any(expected[-1] != 0.0)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def joint_states(k, rudder, stern):
    """The vehicle's report at the end of interval k: both fins (a plant_node message)."""
    msg = conversions.fin_command(rudder, (k + 1) * PERIOD, 'base_link')
    msg.name.append('stern_plane')
    msg.position.append(stern)
    return msg


@pytest.mark.parametrize('late', [False, True])
def test_stern_feedback_books_the_reported_angle_not_the_command(late):
    # observer.input: feedback with the vertical plane: each interval books the moment of the
    # stern-plane angle reported at its end (k_s u^2 delta), never the commanded 2.0 N m,
    # whether the report comes before the next odometry or after it (the sample waits).
    context = rclpy.context.Context()
    rclpy.init(context=context)
    config = VERTICAL.replace(observer__input='feedback')
    node = ObserverNode(context=context, parameter_overrides=overrides(config))
    published = {}
    node._publish = lambda seconds: published.__setitem__(round(seconds, 9),
                                                          node.vertical.w_hat.copy())
    try:
        sterns = [0.02, 0.02, -0.05, -0.05, 0.01, 0.04]

        def vertical_odom(k):
            return conversions.odometry(state(k), 2.5, k * PERIOD, 'odom', 'base_link',
                                        vertical=vertical_state(k))

        node._on_fin(joint_states(-1, 0.0, 0.0))  # the report at the start
        node._on_odom(vertical_odom(0))
        for k, stern in enumerate(sterns):
            node._on_torque(conversions.torque_command(0.5, k * PERIOD, 'base_link', 2.0))
            if late:
                node._on_odom(vertical_odom(k + 1))
                assert node._deferred is not None  # waits for the stern plane's report
                node._on_fin(joint_states(k, 0.01, stern))
            else:
                node._on_fin(joint_states(k, 0.01, stern))
                node._on_odom(vertical_odom(k + 1))
        assert node.stern_fallbacks == 0 and node.feedback_fallbacks == 0
        expected = vertical_reference([VERTICAL.vertical.stern_moment(d, 2.5) for d in sterns])
        for k, w in enumerate(expected):
            np.testing.assert_allclose(published[round(k * PERIOD, 9)], w, rtol=1e-12,
                                       atol=1e-15)
        assert np.any(expected[-1] != vertical_reference([2.0] * len(sterns))[-1])
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_missing_stern_report_books_the_command_and_counts_it():
    # The rudder is reported for the interval, the stern plane only for the next one: the
    # sample waits until that later report shows its own will not come, then books the
    # commanded moment, counted apart from the rudder's fallbacks.
    context = rclpy.context.Context()
    rclpy.init(context=context)
    config = VERTICAL.replace(observer__input='feedback', observer__feedback_tolerance=0.0)
    node = ObserverNode(context=context, parameter_overrides=overrides(config))
    try:
        def vertical_odom(k):
            return conversions.odometry(state(k), 2.5, k * PERIOD, 'odom', 'base_link',
                                        vertical=vertical_state(k))

        node._on_fin(joint_states(-1, 0.0, 0.0))
        node._on_odom(vertical_odom(0))
        node._on_torque(conversions.torque_command(0.5, 0.0, 'base_link', 2.0))
        node._on_fin(conversions.fin_command(0.01, PERIOD, 'base_link'))  # rudder only
        node._on_odom(vertical_odom(1))
        assert node._deferred is not None and node.stern_fallbacks == 0
        node._on_fin(joint_states(1, 0.01, 0.03))  # stamped after the awaited one
        assert node._deferred is None
        assert node.stern_fallbacks == 1 and node.feedback_fallbacks == 0
        np.testing.assert_allclose(node.vertical.w_hat, vertical_reference([2.0])[-1],
                                   rtol=1e-12, atol=1e-15)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def stern_feedback_mpc_node():
    """mpc_node in this process with stern-plane feedback, no observer and the PID in the
    vertical plane (no solver to build): (context, node, config)."""
    from auv_domp.ros.mpc_node import MpcNode
    config = VERTICAL.replace(observer__input='feedback', observer__enabled=False,
                              vertical__controller='pid')
    context = rclpy.context.Context()
    rclpy.init(context=context)
    return context, MpcNode(context=context, parameter_overrides=overrides(config)), config


def test_mpc_node_steps_the_vertical_plane_on_the_reported_stern_angle():
    # mpc_node with stern feedback: a sample whose joint_states has not come is parked (no
    # command answers it yet, nor a repeat of it); the report releases it, and the vertical
    # estimator books the reported angle as the core's VerticalGuidance does. Reports that
    # stop for longer than safety.odom_timeout are no longer waited for: the command then
    # books, counted.
    from auv_domp.control.vertical_guidance import VerticalGuidance
    from auv_domp.route import Route
    context, node, config = stern_feedback_mpc_node()
    sent = []
    node._send = lambda command, seconds, stern=None: sent.append(round(seconds, 9))
    reference = VerticalGuidance(config, Route.from_config(config))
    sterns = [0.0, 0.03, -0.02, 0.05, 0.01]
    try:
        def vertical_odom(k):
            return conversions.odometry(state(k), 2.5, k * PERIOD, 'odom', 'base_link',
                                        vertical=vertical_state(k))

        for k, stern in enumerate(sterns):
            node._on_odom(vertical_odom(k))
            if k:  # a repeat of a parked sample (a paused plant's) waits with it
                node._on_odom(vertical_odom(k))
            assert (round(k * PERIOD, 9) in sent) == (k == 0)  # parked from the second on
            node._on_joint_states(joint_states(k - 1, 0.0, stern))
            assert round(k * PERIOD, 9) in sent
            X, Y = state(k)[:2]
            reference.sample(k * PERIOD, 0, X, Y, vertical_state(k), 2.5,
                             stern if k else None)
        assert node.stern_fallbacks == 0
        np.testing.assert_allclose(node.vertical.observer.w_hat, reference.observer.w_hat,
                                   rtol=1e-12, atol=1e-15)
        node._on_joint_states(joint_states(len(sterns), 0.0, 20.0))  # beyond the plane's reach
        assert node._sterns.refused == 1 and node._sterns.at((len(sterns) + 1) * PERIOD) is None
        assert 'stern-plane report(s) refused' in node._vertical_warning()
        assert np.any(reference.observer.w_hat != 0.0)
        k = len(sterns) + round(config.safety.odom_timeout / PERIOD) + 1  # reports stopped
        node._on_odom(vertical_odom(k))
        assert round(k * PERIOD, 9) in sent and node.stern_fallbacks == 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_mpc_node_waits_for_the_estimate_of_a_sample_its_repeats_do_not_hurry(node_alone):
    # A sample at a control instant waits for the estimate stamped with it. A later sample
    # proves that estimate late (the step goes on with the newest one, counted); a repeat of
    # the same sample (a paused plant's) does not: a 300 s run's last command was planned with
    # the estimate before its own when the paused plant's repeat beat it (final N -8.0516525
    # where the run gives -8.0516536 when the estimate comes first).
    from auv_domp.ros.mpc_node import MpcNode
    node = node_alone(MpcNode, CONFIG)
    sent = []
    node._send = lambda command, seconds, stern=None: sent.append(round(seconds, 9))
    Ts = CONFIG.mpc.Ts
    samples = round(Ts / PERIOD)  # odometry samples per control period

    def estimate(k, w1=0.1):
        for part, msg in zip(('current', 'wrench'), conversions.disturbance_messages(
                [w1, 0.0, 0.0, 0.0], CONFIG.vehicle, k * PERIOD, 'path', 'base_link')):
            node._on_estimate_part(part, msg)

    estimate(0)
    node._on_odom(odom(0))                 # its estimate is there: the first step
    assert node.steps == 1
    for k in range(1, samples):
        estimate(k)
        node._on_odom(odom(k))
    node._on_odom(odom(samples))           # a control instant, before its estimate ...
    node._on_odom(odom(samples))           # ... and its repeats do not hurry the step
    node._on_odom(odom(samples))
    assert (node.steps, node.late_estimates) == (1, 0)
    estimate(samples, w1=0.2)              # the estimate comes: the step, planned with it
    assert (node.steps, node.late_estimates) == (2, 0)
    assert node._estimate[0] == pytest.approx(samples * PERIOD) and sent[-1] == round(
        samples * PERIOD, 9)
    for k in range(samples + 1, 2 * samples):
        estimate(k)
        node._on_odom(odom(k))
    node._on_odom(odom(2 * samples))       # the next instant, its estimate never sent ...
    node._on_odom(odom(2 * samples + 1))   # ... a later sample: late, counted
    assert (node.steps, node.late_estimates) == (3, 1)


def test_mpc_node_matches_stern_reports_with_a_changed_feedback_tolerance():
    # observer.feedback_tolerance set at run time on mpc_node: a stern report 1 ms after its
    # interval's end releases the parked sample as the interval's under the default 0.25 of
    # a period, and as a fallback to the command once the new controller with 0.0 is in.
    import time
    from rclpy.parameter import Parameter
    context, node, config = stern_feedback_mpc_node()
    node._send = lambda command, seconds, stern=None: None
    try:
        def sample(k):
            node._on_odom(conversions.odometry(state(k), 2.5, k * PERIOD, 'odom', 'base_link',
                                               vertical=vertical_state(k)))
            report = joint_states(k - 1, 0.0, 0.01)
            report.header.stamp = conversions.to_stamp(k * PERIOD + 0.001)
            node._on_joint_states(report)

        for k in range(4):
            sample(k)
        assert node.stern_fallbacks == 0
        result = node.set_parameters([Parameter('observer.feedback_tolerance', value=0.0)])
        assert result[0].successful
        deadline = time.monotonic() + 60.0
        while node._built is None and time.monotonic() < deadline:  # built in its thread
            time.sleep(0.01)
        k = 4
        while node.rebuilds == 0 and k < 4 + 2 * round(config.mpc.Ts / PERIOD):
            sample(k)  # the new controller takes over at a control step
            k += 1
        before = node.stern_fallbacks
        for k in range(k, k + 4):
            sample(k)
        assert node.rebuilds == 1 and node.stern_fallbacks - before == 4
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_mpc_node_keeps_its_controller_when_a_new_vertical_horizon_is_refused():
    # vertical.Np = 50 set at run time passes the parameter rules, but the vertical MPC
    # refuses it (its pitch mode would grow e^15.6 over the horizon): the controller in charge
    # goes on commanding, and a horizon it takes is built and put in charge after it.
    import time
    from rclpy.parameter import Parameter
    from auv_domp.ros.mpc_node import MpcNode
    config = VERTICAL.replace(observer__enabled=False)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = MpcNode(context=context, parameter_overrides=overrides(config))
    sent = []
    node._send = lambda command, seconds, stern=None: sent.append(round(seconds, 9))
    try:
        k = 0

        def control_step():  # samples up to and through the next control step
            nonlocal k
            for _ in range(round(config.mpc.Ts / PERIOD) + 1):
                node._on_odom(conversions.odometry(state(k), 2.5, k * PERIOD, 'odom',
                                                   'base_link', vertical=vertical_state(k)))
                k += 1

        def change(Np):
            assert node.set_parameters([Parameter('vertical.Np', value=Np)])[0].successful
            deadline = time.monotonic() + 60.0
            while not node._requests.empty() and time.monotonic() < deadline:
                time.sleep(0.01)  # taken by the builder thread ...
            time.sleep(0.5)  # ... which builds it (or fails) in far less

        control_step()
        change(50)
        control_step()
        assert node.rebuilds == 0 and node.vertical.controller.params.Np == 15
        assert round((k - 1) * PERIOD, 9) in sent  # still commanding
        change(20)
        control_step()
        assert node.rebuilds == 1 and node.vertical.controller.params.Np == 20
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_mpc_node_guards_the_held_stern_plane_at_the_speed_and_rate_of_each_sample():
    # The stern planes' command through the rudder's last guard: held between vertical steps
    # while the vehicle slows from 2.5 to 1.0 m/s, the moment stays within M_max(u) of each
    # sample and the angle moves no faster than vertical.stern_rate_limit; the moment sent is
    # the one the vertical observer books.
    from auv_domp.ros.mpc_node import MpcNode
    rate = 0.05
    config = VERTICAL.replace(observer__enabled=False, vertical__controller='pid',
                              vertical__stern_rate_limit=rate)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = MpcNode(context=context, parameter_overrides=overrides(config))
    sent, booked = [], []
    node._send = lambda command, seconds, stern=None: sent.append(
        (seconds, node.speed.value, stern))  # at the speed the node holds
    try:
        X = 0.0
        for k in range(80):
            u = max(1.0, 2.5 - 0.04 * k)
            X += u * PERIOD
            s = state(k)
            s[0] = X
            node._on_odom(conversions.odometry(s, u, k * PERIOD, 'odom', 'base_link',
                                               vertical=vertical_state(k)))
            if sent[-1][2] is not None:  # the interval after it books the moment as sent
                booked.append((node.vertical._last[1], sent[-1][2].N))
        sterns = [(t, u, stern) for t, u, stern in sent if stern is not None]
        assert len(sterns) > 60
        for t, u, stern in sterns:
            assert stern.N_max == pytest.approx(config.vertical.n_max_at(u), rel=1e-12)
            assert abs(stern.N) <= stern.N_max * (1 + 1e-12)
        angles = np.array([stern.delta for _, _, stern in sterns])
        times = np.array([t for t, _, _ in sterns])
        # Each change of the angle at most the rate times the time since the last change (the
        # bound the plan keeps per vertical period, as the rudder's limiter).
        changes = np.flatnonzero(np.concatenate(([True], np.diff(angles) != 0.0)))
        assert np.all(np.abs(np.diff(angles[changes]))
                      <= rate * np.diff(times[changes]) + 1e-12)
        assert node.stern_limiter.limited > 0
        assert all(a == b for a, b in booked) and len(booked) == len(sterns)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_ready_waits_for_the_fin_reports_both_observers_book():
    # With observer.input: feedback, observer_node/ready and (vertical plane) mpc_node/ready
    # succeed only once a fin report has reached them, as auv-domp run asks before it starts
    # the plant: mpc_node's reader once matched late and booked the command for 627 of a
    # run's 800 intervals.
    from std_srvs.srv import Trigger
    context, observer, _ = feedback_node()
    mpc_context, mpc, _ = stern_feedback_mpc_node()

    def ready(node):
        answer = node._on_ready(Trigger.Request(), Trigger.Response())
        return answer.success, answer.message

    try:
        observer._on_odom(odom(0))
        mpc._on_odom(conversions.odometry(state(0), 2.5, 0.0, 'odom', 'base_link',
                                          vertical=vertical_state(0)))
        assert ready(observer) == (False, 'no fin report on joint_states yet (observer.input: '
                                          'feedback)')
        assert ready(mpc) == (False, 'no stern-plane report on joint_states yet '
                                     '(observer.input: feedback)')
        observer._on_fin(joint_states(-1, 0.0, 0.0))
        mpc._on_joint_states(joint_states(-1, 0.0, 0.0))
        assert ready(observer)[0] and ready(mpc)[0]
    finally:
        for node, ctx in ((observer, context), (mpc, mpc_context)):
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
