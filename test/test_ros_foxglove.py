"""Live view: ``auv-domp foxglove`` serves the loop's topics to a Foxglove WebSocket client:
advertisements with ros2msg schemas, CDR bytes as published.

The Foxglove SDK 0.30 negotiates the subprotocol ``foxglove.sdk.v1`` (it refuses a client
offering only the older name ``foxglove.websocket.v1``); the messages are those of the
Foxglove WebSocket protocol: serverInfo, advertise, subscribe, binary message data.
"""

import json
from pathlib import Path
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import time

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from websockets.sync.client import connect

pytestmark = pytest.mark.ros

SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
MESSAGE_DATA = 0x01


def start_bridge(env, *options: str) -> tuple[subprocess.Popen, int]:
    exe = Path(sys.executable).with_name('auv-domp')
    proc = subprocess.Popen([str(exe), 'foxglove', '--port', '0', *options],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    deadline = time.monotonic() + 60
    lines = []
    for line in proc.stdout:
        lines.append(line)
        found = re.search(r'Foxglove WebSocket server on ws://127\.0\.0\.1:(\d+)', line)
        if found:
            return proc, int(found.group(1))
        assert time.monotonic() < deadline, ''.join(lines)
    raise AssertionError(''.join(lines))


def odometry(k: int) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec = k
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
    msg.pose.pose.position.x = 2.5 * k
    msg.pose.pose.orientation.w = 1.0
    return msg


def test_a_foxglove_client_receives_advertisements_and_decodes_odometry(dds_env):
    proc, port = start_bridge(dds_env)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = Node('live_source', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    publisher = node.create_publisher(Odometry, 'odom', 10)
    try:
        with connect(f'ws://127.0.0.1:{port}', subprotocols=SUBPROTOCOLS,
                     open_timeout=10) as ws:
            assert ws.subprotocol in SUBPROTOCOLS
            channels = {}
            while '/odom' not in channels:
                message = json.loads(ws.recv(timeout=10))
                if message['op'] == 'advertise':
                    channels.update({c['topic']: c for c in message['channels']})
            assert {'/rudder_torque', '/mpc/markers', '/diagnostics', '/clock'} <= set(channels)
            odom = channels['/odom']
            assert (odom['encoding'], odom['schemaEncoding'], odom['schemaName']) == (
                'cdr', 'ros2msg', 'nav_msgs/msg/Odometry')
            ws.send(json.dumps({'op': 'subscribe',
                                'subscriptions': [{'id': 7, 'channelId': odom['id']}]}))
            decode = DecoderFactory().decoder_for('cdr', Schema(
                id=1, name=odom['schemaName'], encoding='ros2msg',
                data=odom['schema'].encode()))
            received, log_times, k = [], [], 0
            deadline = time.monotonic() + 30
            while len(received) < 3:
                assert time.monotonic() < deadline, 'no odometry reached the client'
                k += 1
                publisher.publish(odometry(k))
                executor.spin_once(timeout_sec=0.05)
                try:
                    frame = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                    subscription, log_time = struct.unpack_from('<IQ', frame, 1)
                    assert subscription == 7
                    received.append(decode(frame[13:]))
                    log_times.append(log_time)
        # Decoded from the advertised schema alone: the bytes are the published message,
        # logged at its stamp (k s here, as a sim-time loop stamps), not at its arrival.
        for msg, log_time in zip(received, log_times):
            assert msg.header.frame_id == 'odom'
            assert msg.pose.pose.position.x == pytest.approx(2.5 * msg.header.stamp.sec)
            assert log_time == msg.header.stamp.sec * 1_000_000_000
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out


def test_a_namespace_serves_the_loop_of_that_namespace(dds_env, tmp_path):
    # --namespace /auv1: the loop's topics under it, /diagnostics and /clock global; layout
    # writes the layout and RViz config naming exactly those channels.
    proc, port = start_bridge(dds_env, '--namespace', '/auv1')
    try:
        with connect(f'ws://127.0.0.1:{port}', subprotocols=SUBPROTOCOLS,
                     open_timeout=10) as ws:
            channels = set()
            while '/auv1/odom' not in channels:
                message = json.loads(ws.recv(timeout=10))
                if message['op'] == 'advertise':
                    channels |= {c['topic'] for c in message['channels']}
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    glob = {'/diagnostics', '/clock'}  # absolute names: global in any namespace
    assert glob <= channels and '/odom' not in channels
    assert channels - glob == {c for c in channels if c.startswith('/auv1/')}
    exe = Path(sys.executable).with_name('auv-domp')
    written = subprocess.run([str(exe), 'layout', '--namespace', '/auv1', '--out',
                              str(tmp_path), '--json'], capture_output=True, text=True)
    assert written.returncode == 0, written.stderr
    text = (tmp_path / 'foxglove_layout.json').read_text()
    named = set(re.findall(r'"(/[a-z0-9_/]+?)(?:\.|\[|")', text))
    assert named and named <= channels, named - channels
    rviz = (tmp_path / 'auv_domp.rviz').read_text()
    assert set(re.findall(r'Value: (/\S+)', rviz)) <= channels


def test_run_serves_the_loop_live_in_the_domain_it_is_given(dds_env):
    # auv-domp run --foxglove starts the viewer with the nodes, in the --domain-id asked for
    # (another than this test process's), and stops it with them.
    domain = (int(os.environ['ROS_DOMAIN_ID']) + 50) % 100 + 1
    with socket.socket() as probe:  # a free port on this machine
        probe.bind(('127.0.0.1', 0))
        port = probe.getsockname()[1]
    exe = Path(sys.executable).with_name('auv-domp')
    proc = subprocess.run([str(exe), 'run', '--duration', '5', '--speed', '20', '--domain-id',
                           str(domain), '--foxglove', str(port), '--json'],
                          capture_output=True, text=True, timeout=300, env=dds_env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads(proc.stdout)
    assert metrics['domain_id'] == domain
    assert metrics['exit_codes'] == {'plant_node': 0, 'observer_node': 0, 'mpc_node': 0,
                                     'foxglove_node': 0}
    assert metrics['control_steps'] >= 5


def test_a_server_that_does_not_stop_does_not_hold_the_node():
    # A WebSocket server whose stop never returns (many clients that do not answer the close
    # handshake): the node is destroyed within the grace all the same.
    from auv_domp.ros.foxglove_node import FoxgloveNode, STOP_GRACE
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = FoxgloveNode({'odom': 'nav_msgs/msg/Odometry'}, port=0, context=context)
        real = node.server
        node.server = type('Stuck', (), {'stop': lambda self: time.sleep(30)})()
        start = time.monotonic()
        node.destroy_node()
        assert time.monotonic() - start < STOP_GRACE + 1.0
        real.stop()
    finally:
        rclpy.try_shutdown(context=context)
