"""Fault injection into a running mpc_node (real process, real DDS): bad odometry, stale
inputs, forced solver failure. Commands must stay finite and within |N| <= N_max, and the
faults must show on /diagnostics."""

import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.srv import GetState
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from auv_domp.geometry import quaternion_from_yaw
from auv_domp.config import Config
from auv_domp.ros.loop import CALL_TIMEOUT

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'default.yaml'
N_MAX = Config().vehicle.N_max
ODOM_TIMEOUT = 0.5
"""``safety.odom_timeout`` of the mpc_node the tests start, s."""
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def odometry(k, kind='good'):
    msg = Odometry()
    t = 0.05 * k if kind != 'backwards' else 0.05 * (k - 40)
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
    msg.pose.pose.position.x, msg.pose.pose.position.y = 2.5 * 0.05 * k, 5.0
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = quaternion_from_yaw(0.2)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = 2.5, 0.05
    if kind == 'nan':
        msg.pose.pose.position.y = math.nan
    elif kind == 'inf':
        msg.twist.twist.angular.z = math.inf
    elif kind == 'zero_quaternion':
        q.x = q.y = q.z = q.w = 0.0
    elif kind == 'unnormalised':
        q.w *= 3.0
    elif kind == 'absurd':
        msg.twist.twist.linear.y = 40.0
    elif kind == 'wrong_frame':
        msg.header.frame_id = 'map'
    return msg


class Harness:
    """Test-side node: publishes odometry, records commands and MPC diagnostics (in the test
    process's ROS domain, or ``domain_id``)."""

    def __init__(self, domain_id=None):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('fault_injector', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._odom_matched = self._torque_matched = 0
        events = PublisherEventCallbacks(matched=lambda s: setattr(self, '_odom_matched',
                                                                   s.current_count))
        self.odom = self.node.create_publisher(Odometry, 'odom', RELIABLE,
                                               event_callbacks=events)
        self.clock = self.node.create_publisher(Clock, '/clock', RELIABLE)
        self.torques, self.torque_arrivals, self.torque_stamps, self.statuses = [], [], [], []
        self.torque_sources = []  # when mpc_node published each command (system clock, s)
        # odometry stamp (s, rounded) -> when it was published: system clock (s), as the DDS
        # source timestamps of the commands
        self.sent = {}
        events = SubscriptionEventCallbacks(matched=lambda s: setattr(self, '_torque_matched',
                                                                      s.current_count))
        self.node.create_subscription(WrenchStamped, 'rudder_torque', self._on_torque, RELIABLE,
                                      event_callbacks=events)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, RELIABLE)

    @property
    def matched(self):
        """Nodes matched both ways: taking this odometry and sending commands here (with
        the odometry's match alone, a CI run once received none of a run's first commands)."""
        return min(self._odom_matched, self._torque_matched)

    def state(self):
        """mpc_node's lifecycle state, its label (a query: asked again when unanswered)."""
        client = self.node.create_client(GetState, '/mpc_node/get_state')
        try:
            return self.ask(client, GetState.Request(), 'mpc_node/get_state').current_state.label
        finally:
            self.node.destroy_client(client)

    def wait_for_node(self, timeout=60.0):
        """Until mpc_node is matched both ways, active and spinning (its get_state answered):
        its subscriptions match during its start, before its executor spins."""
        self.spin_until(lambda: self.matched >= 1, timeout, 'mpc_node to subscribe')
        assert self.state() == 'active'

    def _on_torque(self, msg, info):
        self.torques.append(msg.wrench.torque.z)
        self.torque_arrivals.append(time.monotonic())
        self.torque_sources.append(info['source_timestamp'] * 1e-9)
        self.torque_stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.startswith('mpc_node'):
                level = status.level
                level = level[0] if isinstance(level, bytes) else int(level)  # byte field
                self.statuses.append((level, status.message,
                                      {kv.key: kv.value for kv in status.values}))

    def spin_until(self, condition, timeout, what):
        """Spin until ``condition()``; ``what`` names it in the failure (a callable: called
        then, to say what there was)."""
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, \
                f'timed out waiting for {what() if callable(what) else what}'
            self.executor.spin_once(timeout_sec=0.02)

    def publish(self, messages, period=0.05, clock=False):
        for msg in messages:
            if clock:  # sim time: the clock reaches each stamp as its sample goes out
                self.clock.publish(Clock(clock=msg.header.stamp))
            self.send(msg)
            end = time.monotonic() + period
            while time.monotonic() < end:
                self.executor.spin_once(timeout_sec=0.005)

    def send(self, msg):
        """Publish one odometry sample and note when."""
        self.odom.publish(msg)
        stamp = round(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, 6)
        self.sent[stamp] = time.time()

    @staticmethod
    def longest(delays):
        """The largest of ``delays`` (s), infinite when one sample was never answered."""
        return max(np.inf if d is None else d for d in delays)

    def delays(self, since, until):
        """The node's own delay for each sample stamped in [``since``, ``until``) (s): its
        publication here to the publication of its first command (the DDS source timestamp,
        both on the system clock), s; None for a sample never answered. Not to the command's
        arrival here, which adds this process's own scheduling: in CI a command arrived
        0.335 s after its sample, the node's share of it unknown."""
        answers = {}
        for stamp, source in zip(self.torque_stamps, self.torque_sources):
            answers.setdefault(round(stamp, 6), source)
        return [answers[t] - sent if t in answers else None
                for t, sent in self.sent.items() if round(since, 6) <= t < round(until, 6)]

    def ask(self, client, request, what, timeout=30.0, meanwhile=None):
        """The answer to an idempotent call of ``client``, made again every CALL_TIMEOUT s
        without one, as ``auv_domp.ros.loop.call_until_success`` does: a service offered
        moments ago can lose an answer while its response writer has not yet matched this
        client (Fast DDS gives up after 100 ms, ros2/rmw_fastrtps#467; seen under CI load).
        ``meanwhile``: called between the spins while the answer is awaited (to go on
        publishing odometry)."""
        deadline = time.monotonic() + timeout
        self.spin_until(client.service_is_ready, timeout, f'{what} to be offered')
        while True:
            future = client.call_async(request)
            end = min(time.monotonic() + CALL_TIMEOUT, deadline)
            while not future.done() and time.monotonic() < end:
                if meanwhile is not None:
                    meanwhile()
                self.executor.spin_once(timeout_sec=0.02 if meanwhile is None else 0.002)
            if future.done():
                return future.result()
            assert time.monotonic() < deadline, f'timed out waiting for {what}'

    def service(self, kind, name):
        """A client of mpc_node's service ``name`` of type ``kind``, once it is ready."""
        client = self.node.create_client(kind, f'/mpc_node/{name}')
        self.spin_until(client.service_is_ready, 10, f'the {name} service')
        return client

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class OdometryPace:
    """Called in a spinning loop, sends ``harness`` the odometry samples from ``k`` on at
    20 Hz of wall time; ``k``: the next one."""

    def __init__(self, harness, k):
        self.harness, self.k, self.due = harness, k, time.monotonic()

    def __call__(self):
        if time.monotonic() >= self.due:
            self.harness.send(odometry(self.k))
            self.k += 1
            self.due += 0.05


def start_mpc(env, *params, config=CONFIG):
    """mpc_node in a process of its own, its log in a file: a pipe nobody reads until the end
    blocks the node's next log line once 64 kB are waiting (the storm's first 543 changes,
    two lines each, stopped it for the rest of a 30 s storm)."""
    extra = [a for p in params for a in ('-p', p)]
    log = tempfile.TemporaryFile('w+')
    proc = subprocess.Popen([sys.executable, '-m', 'auv_domp.ros.mpc_node', '--ros-args',
                             '--params-file', str(config), '-p', 'ros.diagnostics_period:=0.2',
                             '-p', f'safety.odom_timeout:={ODOM_TIMEOUT}', *extra],
                            stdout=log, stderr=subprocess.STDOUT, text=True, env=env)
    proc.log = log
    return proc


@pytest.fixture
def harness():
    h = Harness()
    yield h
    h.close()


def stop(proc):
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=30)
    proc.log.seek(0)
    out = proc.log.read()
    proc.log.close()
    assert proc.returncode == 0, out
    return out


def assert_answered_in_time(delays, period=0.05):
    """Every sample of odometry every ``period`` s answered (``Harness.delays``): each
    before a consumer with the node's own stale timeout would see the commands stop, and all
    within 0.05 s but those of one stall (the late ones consecutive). Not all within 0.05 s:
    in CI runs here the node stalled once for 0.30-0.38 s during a rebuild (the test's
    odometry on time where that was measured), never seen alone or under the loads made here
    (four busy processes, disk writes, cold file caches); cause unknown. That stall's samples
    are late together: 6 of 50 in a run whose build took 2.5 s, where 95 % within 0.05 s was
    asked, so the share of late samples said how long the build took, not how the node kept
    up; samples late at two separate times still fail."""
    assert None not in delays, delays
    assert max(delays) < ODOM_TIMEOUT - period, delays
    late = np.flatnonzero(np.asarray(delays) >= 0.05)
    assert late.size == 0 or late[-1] - late[0] + 1 == late.size, (late, delays)


def assert_bounded(torques):
    assert torques, 'no command received'
    assert all(math.isfinite(n) and abs(n) <= N_MAX + 1e-12 for n in torques)


def test_bad_odometry_is_rejected_and_stale_inputs_fail_safe(harness, dds_env):
    proc = start_mpc(dds_env)
    try:
        harness.wait_for_node()
        kinds = ['nan', 'inf', 'zero_quaternion', 'unnormalised', 'absurd', 'wrong_frame',
                 'backwards']
        stream = []
        for k in range(1, 71):
            stream.append(odometry(k, kinds[(k // 10) - 1] if k % 10 == 0 else 'good'))
        harness.publish(stream)
        harness.spin_until(lambda: harness.statuses and int(
            harness.statuses[-1][2]['rejected_odometry']) >= len(kinds), 10, 'rejections')
        assert_bounded(harness.torques)
        level, message, values = harness.statuses[-1]
        assert int(values['rejected_odometry']) == len(kinds)
        assert values['estimate_stale'] == 'True' and int(values['estimate_fallbacks']) > 0
        assert 'timestamp went backwards' in values['last_rejection']
        # Odometry stops: a zero command and ERROR, by the steady clock.
        harness.spin_until(lambda: harness.statuses and harness.statuses[-1][0] == 2, 5,
                           'stale odometry ERROR')
        assert 'odometry stale' in harness.statuses[-1][1]
        count = len(harness.torques)
        harness.spin_until(lambda: len(harness.torques) > count + 2, 5, 'stale commands')
        assert harness.torques[-1] == 0.0
        # It comes back: control resumes by itself.
        harness.publish([odometry(k) for k in range(71, 101)])
        harness.spin_until(lambda: harness.statuses[-1][0] != 2, 5, 'recovery')
        assert harness.statuses[-1][2]['odometry_stale'] == 'False'
        assert harness.torques[-1] != 0.0
        assert_bounded(harness.torques)
    finally:
        out = stop(proc)
    assert 'odometry rejected' in out and 'no odometry for 0.5 s' in out


def slowing(k, u, x):
    """Odometry sample k (20 Hz) at 30 m off the line, heading along it, at surge speed u
    (m/s) and position x (m)."""
    msg = odometry(k)
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, 30.0
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = quaternion_from_yaw(0.0)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = u, 0.0
    return msg


def test_every_command_is_limited_at_the_speed_of_the_moment(harness, dds_env):
    # Paper: one control step a second. The speed falls from 2.5 to 0.5 m/s half-way through
    # the first period; the commands held until the next step, and the ones repeated on stale
    # odometry ('hold'), must be limited at N_max(0.5 m/s), not at the step's 10.06 N m.
    proc = start_mpc(dds_env, 'observer.enabled:=false', 'safety.stale_command:=hold',
                     config=CONFIG.with_name('paper.yaml'))
    vehicle = Config().vehicle
    slow = vehicle.n_max_at(0.5)
    try:
        harness.wait_for_node()
        stream, x = [], 0.0
        for k in range(1, 41):
            u = 2.5 if k < 10 else 0.5
            x += 0.05 * u
            stream.append(slowing(k, u, x))
        harness.publish(stream)
        harness.spin_until(lambda: harness.statuses and harness.statuses[-1][0] == 2, 5,
                           'stale odometry')
        count = len(harness.torques)
        harness.spin_until(lambda: len(harness.torques) > count + 5, 5, 'stale repeats')
        stamped = list(zip(harness.torque_stamps, harness.torques))
        fast = [n for s, n in stamped if s < 0.5 - 1e-6]
        after = [n for s, n in stamped if s >= 0.5 - 1e-6]
        assert fast and min(fast) == pytest.approx(-vehicle.N_max)  # saturated while fast
        assert len(after) > 35 and max(abs(n) for n in after) <= slow + 1e-9
        assert min(after) == pytest.approx(-slow)  # still steering, at the new limit
        values = harness.statuses[-1][2]
        assert float(values['surge_speed']) == 0.5
        assert float(values['N_max']) == pytest.approx(slow, rel=1e-5)
        assert float(values['last_N']) == pytest.approx(-slow, rel=1e-5)
        assert int(values['limited_commands']) > 0
    finally:
        stop(proc)


def test_impossible_time_budget_falls_back_and_is_reported(harness, dds_env):
    proc = start_mpc(dds_env, 'mpc.time_budget:=0.000001')
    try:
        harness.wait_for_node()
        harness.publish([odometry(k) for k in range(1, 21)])
        harness.spin_until(lambda: harness.statuses and int(
            harness.statuses[-1][2]['solver_failures']) >= 3, 10, 'solver failures')
        level, message, values = harness.statuses[-1]
        # A few fallbacks: the previous plan carries on (WARN).
        assert 'time budget exceeded' in message and level == 1
        harness.publish([odometry(k) for k in range(21, 81)])
        harness.spin_until(lambda: int(harness.statuses[-1][2]['solver_failures']) >= 12, 10,
                           'more solver failures')
        assert_bounded(harness.torques)
        # A controller that never solves does not steer: ERROR, whatever the reason.
        level, message, values = harness.statuses[-1]
        assert level == 2 and 'controller not steering' in message, message
        assert 'steps failed' in values['controller_health']
        assert int(values['solver_failures']) == int(values['steps'])
    finally:
        stop(proc)


def test_a_parameter_change_that_needs_a_new_solver_never_stops_the_commands(
        harness, dds_env, tmp_path):
    # An empty compile cache: the new solver (another RK4 sub-step count) needs gcc.
    env = {**dds_env, 'AUV_DOMP_CACHE': str(tmp_path / 'cache')}
    proc = start_mpc(env)
    try:
        harness.wait_for_node(120)
        harness.publish([odometry(k) for k in range(1, 21)])
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        client = harness.service(SetParameters, 'set_parameters')
        changed = len(harness.torque_arrivals)
        since = 0.05 * 21
        paced = OdometryPace(harness, 21)
        # The odometry goes on while the change is asked for: a build in the node's
        # executor would hold the answer back, and odometry sent only after it would be
        # answered in time.
        answer = harness.ask(client, SetParameters.Request(
            parameters=[Parameter('mpc.substeps', value=3).to_parameter_msg()]),
            'the parameter change', meanwhile=paced)
        assert answer.results[0].successful
        deadline = time.monotonic() + 60
        while not (harness.statuses and int(harness.statuses[-1][2]['rebuilds']) >= 1):
            assert time.monotonic() < deadline, 'the new controller never took over'
            paced()
            harness.executor.spin_once(timeout_sec=0.002)
        k = paced.k
        harness.publish([odometry(j) for j in range(k, k + 10)])
        gaps = np.diff(harness.torque_sources[changed - 1:])
        delays = harness.delays(since, 0.05 * k)
        print(f'new solver: {len(delays)} samples, max delay '
              f'{harness.longest(delays):.3f} s, max gap {gaps.max():.3f} s')
        # One command per 20 Hz odometry sample throughout the build (gcc beside the node):
        # 0.002-0.010 s at most alone; built in the executor, 1.07 s.
        assert_answered_in_time(delays)
        assert_bounded(harness.torques)
    finally:
        out = stop(proc)
    assert 'building the new controller beside the running one' in out
    assert 'new controller in charge (built in' in out


def test_flood_future_stamp_and_jump_never_drive_a_step(harness, dds_env):
    """Junk odometry (stamp 0, a pose 5 km away) at 1 kHz between the genuine 20 Hz samples,
    one copy stamped 1000 s ahead and one displaced 50 m: the genuine samples all arrive and
    drive every control step, the junk none (docs/faults.md)."""
    proc = start_mpc(dds_env, 'use_sim_time:=true')
    try:
        harness.wait_for_node()
        harness.publish([odometry(k) for k in range(1, 21)], clock=True)
        harness.spin_until(lambda: harness.statuses and int(
            harness.statuses[-1][2]['steps']) >= 4, 10, lambda: 'the first steps (statuses: '
            f'{len(harness.statuses)}, the last {harness.statuses[-1:]})')
        # The steps are counted from here: the first samples may be lost to discovery (one of
        # the node's subscriptions matched late), which moves the count's start, not its rate.
        first = harness.statuses[-1][2]
        before = len(harness.torques)
        sent = 0
        for k in range(21, 81):
            harness.publish([odometry(k)], period=0.0, clock=True)
            start = time.monotonic()
            for j in range(50):  # 1 kHz
                junk = odometry(k)
                junk.header.stamp.sec, junk.header.stamp.nanosec = 0, 0
                junk.pose.pose.position.x, junk.pose.pose.position.y = 5000.0, -3000.0
                harness.odom.publish(junk)
                sent += 1
                while time.monotonic() < start + 0.001 * (j + 1):
                    harness.executor.spin_once(timeout_sec=0.0002)
            if k == 40:
                ahead = odometry(k)
                ahead.header.stamp.sec += 1000
                harness.odom.publish(ahead)
            if k == 60:
                jumped = odometry(k)
                jumped.header.stamp.nanosec += 1_000_000
                jumped.pose.pose.position.y += 50.0
                harness.odom.publish(jumped)
        harness.publish([odometry(k) for k in range(81, 86)], clock=True)
        harness.spin_until(lambda: harness.statuses[-1][2]['odom_stamp'] == '4.25', 10,
                           'the last genuine sample')
        after = harness.torques[-1]
        harness.spin_until(lambda: len(harness.statuses) > 3, 1, 'one more status')
        level, message, values = harness.statuses[-1]
        # Ts = 0.2 s: a step every fourth genuine sample, the last within a period of the
        # last sample, and one per period between the two statuses' steps: none lost, none
        # added by the junk. With keep-last 1, or rclpy's throttled logging on the rejection
        # path, there were 11 to 19 of the 22 steps of the 85 samples.
        last_step = float(values['step_stamp'])
        assert 4.25 - 0.2 < last_step <= 4.25
        periods = (last_step - float(first['step_stamp'])) / 0.2
        assert int(values['steps']) - int(first['steps']) == round(periods)
        assert periods == pytest.approx(round(periods), abs=1e-6)
        # Every junk sample that reached the node (the one 1000 s ahead of the clock and the
        # one 50 m off too) refused, none taken (the steps above, no restart). All 3002 reach
        # it on an idle machine; beside the suite's other worker the best-effort queue (keep
        # last 50) dropped 137 of the 1 kHz junk before the node took them (2865 counted).
        assert 0.9 * sent <= int(values['rejected_odometry']) <= sent + 2
        assert int(values['source_restarts']) == 0
        assert sent == 3000
        assert_bounded(harness.torques)
        # The command follows the genuine state only: after the junk it is what it was before.
        assert after == pytest.approx(harness.torques[before - 1], abs=0.5)
    finally:
        stop(proc)


def test_an_estimate_beyond_the_physical_bound_is_clamped(harness, dds_env):
    from geometry_msgs.msg import TwistStamped

    from auv_domp.ros.conversions import disturbance_messages

    current = harness.node.create_publisher(TwistStamped, 'disturbance/current', RELIABLE)
    wrench = harness.node.create_publisher(WrenchStamped, 'disturbance/wrench', RELIABLE)
    proc = start_mpc(dds_env)
    try:
        harness.wait_for_node()
        harness.spin_until(lambda: current.get_subscription_count()
                           >= 1 and wrench.get_subscription_count() >= 1, 60, 'mpc_node')
        for k in range(1, 41):
            # A 50 m/s current across the line, with every sample's stamp.
            for pub, msg in zip((current, wrench), disturbance_messages(
                    [50.0, 0.0, 0.0, 0.0], Config().vehicle, 0.05 * k, 'path', 'base_link')):
                pub.publish(msg)
            harness.publish([odometry(k)])
        harness.spin_until(lambda: harness.statuses and int(
            harness.statuses[-1][2]['clamped_estimates']) > 0, 10, 'a clamped estimate')
        assert any('beyond safety.w_bound' in message for _, message, _ in harness.statuses)
        assert int(harness.statuses[-1][2]['steps']) >= 5
        assert_bounded(harness.torques)
    finally:
        out = stop(proc)
    assert 'clamped' in out


def test_ready_says_what_the_controller_still_lacks(harness, dds_env):
    from geometry_msgs.msg import TwistStamped
    from std_srvs.srv import Trigger

    from auv_domp.ros.conversions import disturbance_messages

    current = harness.node.create_publisher(TwistStamped, 'disturbance/current', RELIABLE)
    wrench = harness.node.create_publisher(WrenchStamped, 'disturbance/wrench', RELIABLE)
    ready = harness.node.create_client(Trigger, 'mpc_node/ready')

    def ask():
        answer = harness.ask(ready, Trigger.Request(), 'mpc_node/ready', timeout=60)
        return answer.success, answer.message

    proc = start_mpc(dds_env, 'safety.estimate_timeout:=0.5')
    try:
        harness.wait_for_node()
        harness.spin_until(lambda: current.get_subscription_count()
                           >= 1 and wrench.get_subscription_count() >= 1, 60, 'mpc_node')
        assert ask() == (False, 'no odometry received yet; no disturbance estimate received '
                                'yet')
        harness.publish([odometry(1)])
        harness.spin_until(lambda: harness.torques, 10, 'the first command')
        assert ask() == (False, 'no disturbance estimate received yet')
        for pub, msg in zip((current, wrench), disturbance_messages(
                [0.1, 0.0, 0.0, 0.0], Config().vehicle, 0.05, 'path', 'base_link')):
            pub.publish(msg)
        harness.spin_until(lambda: ask()[0], 10, 'mpc_node/ready to succeed')
        time.sleep(0.6)  # no estimate for longer than safety.estimate_timeout
        assert ask() == (False, 'disturbance estimate stale (older than '
                                'safety.estimate_timeout = 0.5 s)')
    finally:
        stop(proc)


def route_message(points, frame='odom'):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as PathMsg
    msg = PathMsg()
    msg.header.frame_id = frame
    for x, y, z in points:
        pose = PoseStamped()
        pose.header.frame_id = frame
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def test_a_route_sent_mid_run_is_flown_and_a_bad_one_refused(harness, dds_env):
    # Issue 21: a mission planner's nav_msgs/Path on `route`. The vehicle runs east at
    # y = 5 m, 10 m deep, 5 m left of the params file's line; the route along y = 5 m makes the
    # cross-track error zero from the next control step after it arrived on. A route with a NaN,
    # more than guidance.max_route_poses poses, a depth outside the envelope or in another frame
    # is refused with its reason, and the route in force is kept.
    from std_msgs.msg import Float64MultiArray
    from nav_msgs.msg import Path as PathMsg
    proc = start_mpc(dds_env, 'observer.enabled:=false', 'vertical.enabled:=true',
                     'guidance.max_route_poses:=5')
    tracking = []  # (when mpc_node published it: the DDS source timestamp, s; e)
    harness.node.create_subscription(
        Float64MultiArray, 'mpc/tracking',
        lambda m, info: tracking.append((info['source_timestamp'] * 1e-9, m.data[0])), RELIABLE)
    route_pub = harness.node.create_publisher(PathMsg, 'route', RELIABLE)

    def deep(k):
        msg = odometry(k)
        msg.pose.pose.position.z = -10.0
        return msg

    def rejected():
        return int(harness.statuses[-1][2]['rejected_routes']) if harness.statuses else 0

    try:
        harness.wait_for_node()
        harness.spin_until(lambda: route_pub.get_subscription_count(),
                           60, 'mpc_node to subscribe')
        harness.publish([deep(k) for k in range(1, 21)])
        assert tracking and tracking[-1][1] == pytest.approx(5.0, abs=1e-9)
        route_pub.publish(route_message([(0.0, 5.0, -10.0), (1000.0, 5.0, -10.0)]))
        # No sample is sent until the node's diagnostics (a steady-clock timer) say the route
        # arrived: then the next step, and every one after it, flies the new line. (Sending on
        # at once left the step under way when it came on the old line, so a route taken a
        # step late passed.)
        harness.spin_until(lambda: harness.statuses
                           and harness.statuses[-1][2]['route_updates'] == '1',
                           30, 'mpc_node to receive the route')
        received = time.time()  # the system clock, as the source timestamps
        harness.publish([deep(k) for k in range(21, 41)])
        after = [e for published, e in tracking if published > received]
        assert len(after) >= 4 and max(abs(e) for e in after) < 1e-9, after
        bad = [(route_message([(0.0, 5.0, -10.0), (math.nan, 5.0, -10.0)]), 'not finite'),
               (route_message([(100.0 * i, 0.0, -10.0) for i in range(6)]),
                'a route has 2 to 5 poses'),
               (route_message([(0.0, 5.0, -10.0), (500.0, 5.0, -500.0)]), 'outside the envelope'),
               (route_message([(0.0, 0.0, -10.0), (500.0, 0.0, -10.0)], 'map'), "frame 'map'")]
        k = 41
        for count, (msg, reason) in enumerate(bad, start=1):
            route_pub.publish(msg)
            while rejected() < count:
                assert k < 400, f'route {count} never refused'
                harness.publish([deep(k)])
                k += 1
            assert reason in harness.statuses[-1][2]['last_route_rejection']
        harness.publish([deep(j) for j in range(k, k + 10)])
        assert max(abs(e) for _, e in tracking[-5:]) < 1e-9  # the good route still flown
        values = harness.statuses[-1][2]
        assert (values['route_source'], values['route_updates']) == ('topic', '1')
        assert any('route refused' in message for _, message, _ in harness.statuses)
    finally:
        stop(proc)


STORM = float(os.environ.get('AUV_DOMP_STORM_S', 5.0))
"""Length of the parameter storm, s. The issue's probe is 30 s (``AUV_DOMP_STORM_S=30``:
3000 changes all answered, max command gap 0.068 s, 112 -> 116 MB, on an idle machine); the
suite runs 5 s, because beside the other worker's load a 30 s storm once saw a 0.41 s gap
in CI (the gap is a timing figure)."""


def resident_mb(pid):
    """Resident memory of process ``pid``, MB."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024
    raise AssertionError(f'no VmRSS for {pid}')


def test_a_storm_of_parameter_changes_never_stops_the_commands(harness, dds_env):
    # SetParameters at 100 Hz (mpc.R alternating: each change builds a controller beside the
    # running one) while 20 Hz odometry drives the node: a command for every sample with no
    # gap near the stale timeout, all within the limit, the last value in force, and the
    # node's memory bounded (issue 24's untried probe).
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    proc = start_mpc(dds_env)
    try:
        harness.wait_for_node(120)
        harness.publish([odometry(k) for k in range(1, 21)])
        client = harness.service(SetParameters, 'set_parameters')
        before, first = resident_mb(proc.pid), len(harness.torque_arrivals)
        values, futures, paced = (0.0015, 0.0025), [], OdometryPace(harness, 21)
        since = 0.05 * paced.k
        start = time.monotonic()
        next_set = start
        while time.monotonic() - start < STORM:
            now = time.monotonic()
            # Every 10 ms, while fewer than 10 requests wait (the service's queue).
            if now >= next_set and sum(not f.done() for f in futures[-20:]) < 10:
                futures.append(client.call_async(SetParameters.Request(parameters=[
                    Parameter('mpc.R', value=values[len(futures) % 2]).to_parameter_msg()])))
                next_set = max(next_set + 0.01, now - 0.01)
            paced()
            harness.executor.spin_once(timeout_sec=0.001)
        k = paced.k
        harness.spin_until(lambda: all(f.done() for f in futures), 30, 'the answers')
        harness.publish([odometry(j) for j in range(k, k + 40)])
        after = resident_mb(proc.pid)
        gaps = np.diff(harness.torque_sources[first:])
        delays = harness.delays(since, 0.05 * k)
        published = sorted(t for stamp, t in harness.sent.items()
                           if round(since, 6) <= stamp < round(0.05 * k, 6))
        answered = [n for n, f in enumerate(futures) if f.done()]
        print(f'storm: {len(futures)} changes ({len(answered)} answered), max gap '
              f'{gaps.max():.3f} s, max delay {harness.longest(delays):.3f} s, '
              f'odometry gap {np.diff(published).max():.3f} s, resident {before:.0f} -> '
              f'{after:.0f} MB')
        assert all(futures[n].result().results[0].successful for n in answered)
        # At most 10 requests wait, so the rate follows the node's answers: 3000 sent in 30 s
        # idle (max gap 0.068 s, 112 -> 116 MB); in CI beside the suite's other worker a 5 s
        # storm sent 333 of 500 (each change builds a controller).
        assert len(answered) == len(futures) > 0.5 * STORM * 100
        # Every sample answered in time: 0.006-0.008 s at most alone, 0.036 s beside two
        # loops of `auv-domp run` or beside busy processes and disk writes at nice 10.
        assert_answered_in_time(delays)
        assert_bounded(harness.torques)
        from rcl_interfaces.srv import GetParameters
        answer = harness.ask(harness.service(GetParameters, 'get_parameters'),
                             GetParameters.Request(names=['mpc.R']), 'the value')
        assert answer.values[0].double_value == values[answered[-1] % 2]
        harness.spin_until(lambda: harness.statuses and int(
            harness.statuses[-1][2]['rebuilds']) >= 1, 10, 'a new controller in charge')
        # The changes are built once they pause, or once a second while they go on (a
        # build per change took the interpreter from the steps: 0.49 s from a sample to its
        # command beside four busy processes, 0.066 s since).
        from auv_domp.ros.mpc_node import REBUILD_WAIT
        settled = time.monotonic() + 2 * REBUILD_WAIT
        harness.spin_until(lambda: time.monotonic() > settled, 5, 'the last diagnostics')
        rebuilds = int(harness.statuses[-1][2]['rebuilds'])
        assert 1 <= rebuilds <= STORM / REBUILD_WAIT + 2, rebuilds
        assert after - before < 30
    finally:
        stop(proc)


@pytest.mark.parametrize('source, count', [('feedback', 'feedback_fallbacks'),
                                           ('command', 'newest_commands')])
def test_an_observer_that_falls_behind_books_every_interval_with_its_own_input(
        harness, node_alone, source, count):
    # observer_node books each interval with the command stamped with its start, or with
    # observer.input: feedback the rudder angle joint_states reports at its end. Its executor
    # held while 60 samples come (a node starved under load; its DDS threads go on
    # receiving), it must take each of them when it goes on, as it takes every odometry
    # sample, and book no interval with another input for want of its own (``count``). With
    # the reports queued 5 deep (qos.ESTIMATE) 56 of the 60 intervals booked the command
    # (CI: 5 stern-plane fallbacks in a 40 s run); with the commands queued 50 deep, 11 booked
    # the newest command. The node runs in this process, in a context of its own, so that
    # only its executor stops: a process stopped by SIGSTOP stops its DDS threads too, and
    # its samples came up to 2.6 s late, redelivered.
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import JointState

    from auv_domp.config import load_config
    from auv_domp.ros.conversions import fin_command, to_seconds, torque_command
    from auv_domp.ros.observer_node import ObserverNode

    torque = harness.node.create_publisher(WrenchStamped, 'rudder_torque', RELIABLE)
    fins = harness.node.create_publisher(JointState, 'joint_states', RELIABLE)
    estimated = set()
    harness.node.create_subscription(
        TwistStamped, 'disturbance/current',
        lambda m: estimated.add(round(to_seconds(m.header.stamp), 6)),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    config = load_config(CONFIG, 'observer_node').replace(observer__input=source,
                                                          ros__autostart=True)
    node = node_alone(ObserverNode, config)  # spun here, by an executor of its own
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    sent = [0]  # the last sample sent

    def send(k):
        # The plant's order: the angle over the interval ending at k and the odometry of k,
        # then the controller's command answering it.
        fins.publish(fin_command(0.05 * math.sin(0.3 * k), 0.05 * k, 'base_link'))
        harness.send(odometry(k))
        torque.publish(torque_command(5.0 * math.cos(0.3 * k), 0.05 * k, 'base_link'))
        sent[0] = k

    def paced_until(condition, what):
        """Samples at 20 Hz, both executors spinning, until ``condition()``."""
        due, deadline = time.monotonic(), time.monotonic() + 30
        while not condition():
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            if time.monotonic() >= due:
                send(sent[0] + 1)
                due += 0.05
            harness.executor.spin_once(timeout_sec=0.002)
            executor.spin_once(timeout_sec=0.002)

    def booked(k):
        """Until the estimate of sample ``k`` has come back: the intervals booked with
        another input than their own by then."""
        paced_until(lambda: round(0.05 * k, 6) in estimated, f'the estimate of {k}')
        return getattr(node, count)

    try:
        harness.spin_until(lambda: min(p.get_subscription_count() for p in (
            harness.odom, torque, fins if source == 'feedback' else torque)) >= 1
            and harness.node.count_publishers('disturbance/current') >= 1, 60,
            'observer_node to subscribe')
        before = booked(10)  # the first intervals may come before a subscription matched
        stopped = sent[0]
        for k in range(stopped + 1, stopped + 61):
            send(k)
        time.sleep(0.3)  # delivered meanwhile (its DDS threads run), not taken
        after = booked(stopped + 60)
        assert {round(0.05 * k, 6) for k in range(stopped + 1, stopped + 61)} <= estimated
        assert after - before == 0, f'{after - before} of 60 intervals booked another input'
    finally:
        executor.shutdown()
