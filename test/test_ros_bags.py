"""Recording, recovery and replay with real processes over real DDS."""

import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
import pytest
import rclpy
import rclpy.duration
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
import numpy as np
import yaml

from auv_domp import topics
from auv_domp.config import Config, config_from_text
from auv_domp.recording.metadata import qos_profile
from auv_domp.recording.writer import BagWriter
from auv_domp.ros.loop import call_until_success, STALL_TIMEOUT

pytestmark = pytest.mark.ros

STORE = get_typestore(Stores.ROS2_JAZZY)
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def ros():
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = Node('bag_test', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def spin_until(executor, condition, timeout, what):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        executor.spin_once(timeout_sec=0.05)


STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def no_stray_processes():
    """A test that fails half-way must not leave its recorder running: it would answer the
    next test's ``recorder_node/ready`` in the same domain."""
    yield
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=30)


def start_recorder(bag, env):
    proc = subprocess.Popen([sys.executable, '-m', 'auv_domp.ros.recorder_node', '--output',
                             str(bag), '--topics', 'odom'], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env)
    STARTED.append(proc)
    return proc


def publish_odometry(node, executor, count, period=0.002):
    matched = {'count': 0}
    events = PublisherEventCallbacks(matched=lambda s: matched.update(count=s.current_count))
    pub = node.create_publisher(Odometry, 'odom', RELIABLE, event_callbacks=events)
    spin_until(executor, lambda: matched['count'] >= 1, 60, 'the recorder to subscribe')
    # Matched on both sides: the recorder's own ~/ready says its reader knows this writer.
    call_until_success(node, executor, 'recorder_node/ready')
    for i in range(count):
        msg = Odometry()
        msg.header.stamp.sec, msg.header.frame_id = i, 'odom'
        msg.pose.pose.position.x, msg.twist.twist.linear.y = float(i), 0.001 * i
        pub.publish(msg)
        time.sleep(period)
    return pub


def positions_rosbags(bag):
    with AnyReader([bag], default_typestore=STORE) as reader:
        return [reader.deserialize(raw, c.msgtype).pose.pose.position.x
                for c, _, raw in reader.messages()]


def test_recorded_odometry_equals_what_was_published(tmp_path, ros, dds_env):
    node, executor = ros
    bag = tmp_path / 'bag'
    recorder = start_recorder(bag, dds_env)
    pub = publish_odometry(node, executor, 300)
    assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    recorder.send_signal(signal.SIGINT)
    out, _ = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, out
    assert positions_rosbags(bag) == [float(i) for i in range(300)]
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        decoded = [m for _, _, _, m in make_reader(
            stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert [m.twist.twist.linear.y for m in decoded] == pytest.approx(
        [0.001 * i for i in range(300)])
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 300
    qos = info['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles']
    assert qos[0]['reliability'] == 'reliable'


def test_kill_9_then_recover_keeps_all_complete_chunks(tmp_path, ros, dds_env):
    node, executor = ros
    bag = tmp_path / 'bag'
    recorder = start_recorder(bag, dds_env)
    publish_odometry(node, executor, 2000, period=0.0005)
    mcap_file = bag / 'bag_0.mcap'
    size, deadline = -1, time.monotonic() + 20
    while mcap_file.stat().st_size != size and time.monotonic() < deadline:
        size = mcap_file.stat().st_size
        time.sleep(0.5)
    recorder.kill()
    recorder.communicate(timeout=30)
    proc = subprocess.run([str(Path(sys.executable).with_name('auv-domp')), 'recover',
                           str(bag), '--json'], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result['truncated']
    kept = positions_rosbags(bag)
    # One 64 KiB chunk holds about 90 odometry messages: at most that much is lost.
    assert 2000 - 100 <= len(kept) <= 2000
    assert kept == [float(i) for i in range(len(kept))]


@pytest.fixture
def small_disk(tmp_path):
    """A 64 KiB tmpfs, to fill up for real (needs root; skipped where mounting is refused)."""
    mount = tmp_path / 'small_disk'
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=64k', 'tmpfs',
                                            str(mount)], capture_output=True).returncode:
        pytest.skip('mounting a small tmpfs needs root')
    yield mount
    subprocess.run(['umount', '-l', str(mount)], capture_output=True)


def test_a_full_disk_stops_the_recorder_at_once_and_the_bag_stays_readable(
        tmp_path, ros, dds_env, small_disk):
    node, executor = ros
    bag = small_disk / 'bag'
    recorder = start_recorder(bag, dds_env)
    publish_odometry(node, executor, 400, period=0.0005)
    deadline = time.monotonic() + 60
    while recorder.poll() is None:   # the disk fills: keep publishing until it gives up
        assert time.monotonic() < deadline, 'the recorder did not notice the full disk'
        publish_odometry_more(node, executor)
    out, _ = recorder.communicate(timeout=30)
    assert recorder.returncode == 2, out
    assert 'No space left on device' in out and 'auv-domp recover' in out
    assert 'Traceback' not in out
    copy = tmp_path / 'copy'
    shutil.copytree(bag, copy)
    from auv_domp.recording.reader import BagReader
    kept = [m.data for m in BagReader(copy).messages()]
    assert len(kept) > 100
    proc = subprocess.run([str(Path(sys.executable).with_name('auv-domp')), 'recover',
                           str(copy), '--json'], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    positions = positions_rosbags(copy)   # rosbags reads the recovered bag, every message
    assert len(positions) == len(kept) > 400
    assert positions[:400] == [float(i) for i in range(400)]
    assert set(positions[400:]) == {-1.0}


def publish_odometry_more(node, executor, count=200):
    pub = next(p for p in node.publishers if p.topic_name == '/odom')
    for i in range(count):
        msg = Odometry()
        msg.header.frame_id = 'odom'
        msg.pose.pose.position.x = -1.0
        pub.publish(msg)
        time.sleep(0.0005)
    executor.spin_once(timeout_sec=0.0)


def odometry_bag(bag):
    """A bag of 21 odometry samples logged 0.1 s apart, position x = their index."""
    from test_recording import odometry
    with BagWriter(bag) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(depth=0)])
        for i in range(21):
            writer.write('/odom', odometry(i), log_time=i * 100_000_000, publish_time=0)
    return bag


LATENESS = 0.5
"""Largest delay of a replayed message past its recorded time over the rate, s: 0.2-2.4 ms
measured alone and beside two busy processes, but in a suite run the replay lagged 0.30 s
at one message (and caught up), so this bound only tells that the rate was applied (at rate
5 the last message is 1.6 s late if it is not)."""


@pytest.mark.parametrize('rate', [1.0, 5.0])
def test_replay_in_order_with_the_recorded_timing(tmp_path, ros, dds_env, rate):
    node, executor = ros
    bag = odometry_bag(tmp_path / 'bag')
    received = []  # (when the replay published it: the DDS source timestamp, s; x)
    node.create_subscription(Odometry, 'odom', lambda m, info: received.append(
        (info['source_timestamp'] * 1e-9, m.pose.pose.position.x)), RELIABLE)
    replay = subprocess.Popen([sys.executable, '-m', 'auv_domp.ros.replay_node', str(bag),
                               '--rate', str(rate), '--wait-for-subscribers', '1'],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              env=dds_env)
    STARTED.append(replay)
    spin_until(executor, lambda: len(received) >= 21, 60, 'the replayed messages')
    assert replay.wait(timeout=30) == 0
    assert [x for _, x in received] == [float(i) for i in range(21)]
    # The replay publishes no message before its recorded time over the rate, counted from
    # its first (within the first's own delay), and none long after it. Timed by the
    # publications (the DDS source timestamps), not by their arrivals here: those also carry
    # this process's own scheduling (a CI run took them in a burst, 0.066 s apart where 0.4
    # s was due at rate 5).
    lateness = [sent - received[0][0] - 0.1 * i / rate for i, (sent, _) in enumerate(received)]
    assert min(lateness) >= -0.005
    assert max(lateness) <= LATENESS


def test_replay_from_a_start_with_its_clock_and_again_in_a_loop(tmp_path, ros, dds_env):
    from rosgraph_msgs.msg import Clock
    node, executor = ros
    bag = odometry_bag(tmp_path / 'bag')
    received, clock = [], []
    node.create_subscription(Odometry, 'odom', lambda m: received.append(
        m.pose.pose.position.x), RELIABLE)
    node.create_subscription(Clock, '/clock', lambda m: clock.append(
        m.clock.sec + m.clock.nanosec * 1e-9), RELIABLE)
    replay = subprocess.Popen([sys.executable, '-m', 'auv_domp.ros.replay_node', str(bag),
                               '--rate', '5', '--start', '1.0', '--clock', '--loop',
                               '--wait-for-subscribers', '1'],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              env=dds_env)
    STARTED.append(replay)
    spin_until(executor, lambda: len(received) >= 25, 60, 'two passes of the replay')
    replay.send_signal(signal.SIGINT)
    out, _ = replay.communicate(timeout=30)
    assert replay.returncode == 0, out
    # --start 1.0: from the sample logged at 1 s; --loop: then from there again.
    assert received[:14] == [float(i) for i in range(10, 21)] + [10.0, 11.0, 12.0]
    # --clock: the log time of each sample, from the start on (the first may be missed).
    assert clock and min(clock) >= 1.0 - 1e-9 and max(clock) <= 2.0 + 1e-9
    assert any(abs(c - 1.5) < 1e-9 for c in clock)


# The paper's run with the vertical plane on (issue 21): it starts 2 m above its 10 m depth
# in a vertical current, with a pitch moment; the horizontal plane is the paper's, unchanged.
# The plant takes the fin angles (rudder_angle, stern_angle; test_ros_route's the moments),
# its rudder stops at 13.4 deg where the controller commands up to 15, its stern plane lags by
# 0.2 s, and both observers book the angles it reports on joint_states (observer.input:
# feedback; the pure simulation books the same means).
VERTICAL = ['vertical.enabled=true', 'vertical.initial_state=[8.0,0.0,0.0,0.0]',
            'vertical.current=0.1', 'vertical.pitch_moment=1.5', 'plant.input=fin',
            'observer.input=feedback',
            'vertical.stern_time_constant=0.2', 'plant.own_vehicle=true',
            'plant_vehicle.delta_max=0.2345']


def test_run_bag_is_read_by_both_readers_and_analyze_reproduces_the_run(tmp_path):
    exe = str(Path(sys.executable).with_name('auv-domp'))
    bag = tmp_path / 'run'
    overrides = [arg for item in VERTICAL for arg in ('--set', item)]
    proc = subprocess.run([exe, 'run', '--duration', '40', '--speed', '20', '--bag', str(bag),
                           '--json', *overrides], capture_output=True, text=True, timeout=300,
                          env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr[-3000:]
    printed = json.loads(proc.stdout)
    assert printed['exit_codes']['recorder_node'] == 0
    assert printed['unanswered_ticks'] == 0  # in lockstep: the simulation's run
    # The run's parameters stored in the bag are the ones it ran with: its plant in lockstep
    # (loop.lockstep_ticks: a second of 2.5 ms ticks at x20, not the file's 4).
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    stored = config_from_text(info['custom_data']['auv_domp.params'], 'the bag')
    assert stored.ros.command_wait == 400
    # ... and odometry stale only after the run's own stall timeout (its plant's stall is no
    # vehicle's: the MPC's safe command had been the plant's answer, loop.run_loop).
    assert stored.safety.odom_timeout == STALL_TIMEOUT
    # The recording started after the first odometry, torque and fin angles of the plant
    # (the fin angles it takes: the run passes topics.recording_starts_after to the recorder)
    # and the first estimates (the plan below is checked against them from t = 0 on).
    assert info['custom_data']['auv_domp.ready_after'].split() == [
        '/' + name for name in topics.recording_starts_after(stored)] == [
        '/odom', '/rudder_torque', '/rudder_angle', '/stern_angle', '/disturbance/current',
        '/disturbance/wrench']
    analyzed = json.loads(subprocess.run([exe, 'analyze', str(bag), '--json'],
                                         capture_output=True, text=True, timeout=300).stdout)
    for key in ('final', 'e_ss', 'max_abs_e', 'iae', 'settling_time', 'max_abs_N', 'solve_ms',
                'solver_failures', 'duration'):
        assert analyzed[key] == printed[key], key
    assert analyzed['vertical'] == printed['vertical']
    # The vertical plane through the nodes is the pure simulation's (measured: equal to
    # 1e-13 m; a plant that stepped before the stern_angle answering its odometry had come
    # was off by 1.3e-3 m in e_z_ss and 1.2e-3 rad in pitch; under the full suite's load a
    # step slower than the plant's 4 ticks of wait moved max |stern| by 1.4e-4 rad, hence the
    # run's lockstep wait, loop.LOCKSTEP_WAIT).
    sim = json.loads(subprocess.run([exe, 'simulate', '--duration', '40', '--json',
                                     *overrides], capture_output=True, text=True,
                                    timeout=300).stdout)
    for key in ('max_abs_e_z', 'e_z_ss', 'max_abs_pitch', 'max_abs_stern'):
        assert printed['vertical'][key] == pytest.approx(sim['vertical'][key], abs=1e-4), key
    for key in ('e_ss', 'iae', 'max_abs_N'):
        assert printed[key] == pytest.approx(sim[key], rel=1e-6), key
    # The rudder's saturation is not taken for a yaw moment: booking the command it is,
    # 0.0154 rad/s^2 RMS of w4 error (test_simulator.py); measured here 0.00033.
    assert analyzed['estimate_error']['w4']['rms'] < 0.001
    assert printed['vertical']['depth']['min'] == pytest.approx(8.0, abs=0.1)
    assert abs(printed['vertical']['final']['e_z']) < 0.05
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert set(counts) >= {'/odom', '/rudder_torque', '/disturbance/current',
                           '/disturbance/wrench', '/mpc/predicted_path', '/mpc/markers',
                           '/diagnostics', '/stern_angle', '/mpc/vertical'}
    with AnyReader([bag], default_typestore=STORE) as reader:
        decoded, poses, views, moments, sterns = {}, {}, [], {}, {}
        estimates, truths, planned, heights, fallbacks = {}, {}, [], [], {}
        rudder_fallbacks = []
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec) if hasattr(
                msg, 'header') else None
            decoded[connection.topic] = decoded.get(connection.topic, 0) + 1
            if connection.topic == '/odom':
                poses[stamp] = msg.pose.pose
            elif connection.topic == '/mpc/markers':
                views.append(msg)
            elif connection.topic == '/rudder_torque':
                moments.setdefault(stamp, msg.wrench.torque.y)
            elif connection.topic == '/stern_angle':
                assert (list(msg.name), msg.header.frame_id) == (['stern_plane'], 'base_link')
                sterns.setdefault(stamp, msg.position[0])
            elif connection.topic == '/mpc/predicted_path':
                heights.append((stamp, [p.pose.position.z for p in msg.poses]))
            elif connection.topic == '/mpc/vertical':
                planned.append(np.array(msg.data[8:12]))
            elif connection.topic == '/diagnostics':
                for status in msg.status:
                    values = {v.key: v.value for v in status.values}
                    if 'stern_fallbacks' in values:
                        fallbacks[status.name.split(':')[0]] = int(values['stern_fallbacks'])
                    if 'feedback_fallbacks' in values:
                        rudder_fallbacks[:] = [int(values['feedback_fallbacks'])]
            elif connection.topic.endswith(('disturbance/current', 'disturbance/wrench')):
                table = truths if connection.topic.startswith('/truth') else estimates
                w = table.setdefault(stamp, np.zeros(4))
                if connection.topic.endswith('current'):
                    w[:2] = msg.twist.linear.z, msg.twist.angular.y
                else:
                    w[2:] = msg.wrench.force.z, msg.wrench.torque.y
    assert decoded == counts
    # Every interval booked the stern plane's report, in both observers, and the rudder's.
    assert fallbacks == {'mpc_node': 0, 'observer_node': 0}
    assert rudder_fallbacks == [0]
    # Depth as z up (REP-103), and the stern-plane angle of each stamp's moment (torque.y):
    # M = k_s u^2 delta at 2.5 m/s, with the rudder's stamps.
    assert max(p.position.z for p in poses.values()) == pytest.approx(-8.0, abs=0.1)
    assert sterns.keys() == moments.keys()
    gain = 2.5 ** 2 * Config().vertical.stern_gain
    np.testing.assert_allclose([sterns[k] * gain for k in moments], list(moments.values()),
                               atol=1e-9)
    assert max(abs(m) for m in moments.values()) > 1.0
    # The view: route, waypoints, active leg, acceptance circle (at the start and every
    # second), and the vehicle arrow in every message at the pose of the odometry its control
    # step answered, all in odom.
    full = [v.markers for v in views if len(v.markers) == 5]
    assert full and [m.id for m in full[-1]] == [0, 1, 2, 3, 4]
    assert len(full) < len(views) and all(v.markers[-1].id == 4 for v in views)
    view = full[-1]
    assert all(m.header.frame_id == 'odom' for m in view)
    arrow = views[-1].markers[-1]
    pose = poses[(arrow.header.stamp.sec, arrow.header.stamp.nanosec)]
    assert (arrow.pose.position.x, arrow.pose.position.y) == (pose.position.x, pose.position.y)
    # In 3-D: the vehicle at its height and pitch, the route at its depth (10 m).
    # (The arrow's quaternion is rebuilt from pitch and yaw: equal to the odometry's to rounding,
    # 4e-19 measured.)
    assert arrow.pose.position.z == pose.position.z
    np.testing.assert_allclose([getattr(arrow.pose.orientation, k) for k in 'xyzw'],
                               [getattr(pose.orientation, k) for k in 'xyzw'], atol=1e-12)
    assert [(p.x, p.y, p.z) for p in view[0].points] == [(0.0, 0.0, -10.0), (1000.0, 0.0, -10.0)]
    assert analyzed['message_counts'] == counts
    # The prediction in 3-D: from the vehicle's height (its odometry at the step) down towards
    # the leg's 10 m in the first seconds, on it at the end (measured: -8.0 to -8.56 m at the
    # start; within 0.003 m of -10 at the end).
    for stamp, z in heights:
        assert z[0] == pytest.approx(poses[stamp].position.z, abs=1e-9)
    assert heights[0][0][0] < 3 and heights[0][1][-1] < heights[0][1][0] - 0.3
    np.testing.assert_allclose(heights[-1][1], -10.0, atol=0.01)
    # The vertical estimate on the estimate topics (observer_node): the truth at the end
    # (measured: 4e-7 m/s, 5.6e-5 N, 3.6e-5 N m off), and at each vertical step the estimate
    # mpc_node's own estimator used (mpc/vertical), to the bit: the same code on the same
    # odometry and moments.
    last = estimates[max(estimates)]
    np.testing.assert_allclose(last, truths[max(truths)], atol=1e-3)
    assert truths[max(truths)][0] == 0.1 and truths[max(truths)][3] == 1.5
    assert abs(last[0] - 0.1) < 1e-5
    vertical = Config().vertical
    scale = np.array([1.0, 1.0, vertical.heave_mass, vertical.pitch_inertia])
    published = np.array(list(estimates.values()))
    assert len(planned) > 100
    for w in planned:
        assert np.min(np.max(np.abs(published - w * scale), axis=1)) < 1e-12
