"""foxglove_node: the loop's topics live in Foxglove, without foxglove_bridge.

Usage: ``foxglove_node [--host 127.0.0.1] [--port 8765] [--topics NAME[:pkg/msg/Type] ...]
--ros-args ...``. Serves each topic (by default the recorder's list: odometry, commands,
estimates, truth, predicted path, markers, diagnostics) over the WebSocket server of the
Foxglove SDK (``foxglove-sdk``, subprotocol ``foxglove.websocket.v1``): one channel per topic
with the ``ros2msg`` schema the bags carry and ``cdr`` encoding, the serialized bytes as they
arrived (raw subscriptions: nothing is decoded). Open Foxglove, "Open connection", Foxglove
WebSocket, ``ws://127.0.0.1:8765``, and the layout ``config/foxglove_layout.json``.

Subscriptions are best effort (they match reliable and best-effort publishers alike, and a
viewer must never slow the loop). Log times (``--log-time stamp``, the default): a message
that begins with a time (a ``std_msgs/Header``, ``/clock``) is logged at its stamp, read from
its CDR bytes, and one without (``mpc/tracking``, ``mpc/markers``) at the newest stamp seen,
so a sim-time run's live view has its bag's times (the recorder logs at its ROS clock: sim
time in a simulated loop, whose messages are stamped with it);
``/clock`` is served with the loop's topics. ``--log-time arrival``: the wall clock at
reception, ns.
The server binds 127.0.0.1 unless ``--host`` says otherwise: opening it to a network is the
user's decision.
"""

from __future__ import annotations

import argparse
import struct
import sys
import threading
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from auv_domp.recording import definitions
from auv_domp.recording.writer import BagError
from auv_domp.ros.node_main import run_node
from auv_domp.ros.recorder_node import message_class, parse_topics
from auv_domp.view.options import add_foxglove_arguments, DEFAULT_PORT

VIEWER = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
"""Subscription QoS of the live view."""

STOP_GRACE = 1.5
"""Longest wait for the WebSocket server to close its connections at a stop, s: a server
with many clients (150 idle ones in issue 24) had held the node past its 4 s stop watchdog;
what is still open then closes with the process."""


def begins_with_a_time(type_name: str) -> bool:
    """Whether messages of ``type_name`` begin with a time: a ``std_msgs/Header`` (its stamp
    first) or a ``builtin_interfaces/Time`` (``rosgraph_msgs/Clock``)."""
    fields = list(message_class(type_name).get_fields_and_field_types().values())
    return bool(fields) and fields[0] in ('std_msgs/Header', 'builtin_interfaces/Time')


def leading_stamp_ns(data: bytes) -> int | None:
    """The time at the start of a CDR-serialized message (after the 4-byte encapsulation
    header: int32 sec, uint32 nanosec, in the byte order the header names), ns; None when
    there is none to read or it is zero (an unset stamp)."""
    if len(data) < 12:
        return None
    sec, nanosec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    stamp = sec * 1_000_000_000 + nanosec
    return stamp if stamp > 0 else None


class FoxgloveNode(Node):
    """Forwards raw messages of ``topics`` to a Foxglove WebSocket server on ``host:port``
    (port 0: any free port, see :attr:`port`), logged at their stamps (``log_time='stamp'``)
    or at arrival (``'arrival'``)."""

    def __init__(self, topics: dict[str, str], host: str = '127.0.0.1',
                 port: int = DEFAULT_PORT, log_time: str = 'stamp', **kwargs) -> None:
        super().__init__('foxglove_node', **kwargs)
        self.log_time = log_time
        self._latest_stamp: int | None = None  # the newest stamp seen, ns
        try:
            import foxglove
        except ImportError:
            raise BagError('the live view needs the Foxglove SDK: pip install foxglove-sdk') \
                from None
        self.foxglove_context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name='auv_domp', host=host, port=port,
                                                context=self.foxglove_context)
        except Exception as err:  # noqa: BLE001 - the SDK raises its own error types
            raise BagError(f'cannot serve on {host}:{port} ({err})') from None
        self.port = self.server.port
        self.forwarded: dict[str, int] = {}
        self._channels = []
        for name, type_name in topics.items():
            topic = self.resolve_topic_name(name)
            schema = foxglove.Schema(name=type_name, encoding='ros2msg',
                                     data=definitions.full_text(type_name).encode())
            channel = foxglove.Channel(topic, schema=schema, message_encoding='cdr',
                                       context=self.foxglove_context)
            self._channels.append(channel)
            self.forwarded[topic] = 0
            stamped = log_time == 'stamp' and begins_with_a_time(type_name)
            self.create_subscription(
                message_class(type_name), name,
                lambda data, channel=channel, topic=topic, stamped=stamped: self._forward(
                    channel, topic, data, stamped),
                VIEWER, raw=True)
        self.get_logger().info(f'Foxglove WebSocket server on ws://{host}:{self.port} with '
                               f'{len(topics)} topics')

    def _forward(self, channel, topic: str, data: bytes, stamped: bool) -> None:
        log_time = None
        if self.log_time == 'stamp':
            stamp = leading_stamp_ns(data) if stamped else None
            if stamp is not None and (self._latest_stamp is None or stamp > self._latest_stamp):
                self._latest_stamp = stamp
            log_time = stamp if stamp is not None else self._latest_stamp
        channel.log(data, log_time=time.time_ns() if log_time is None else log_time)
        self.forwarded[topic] += 1

    def destroy_node(self) -> None:
        stopper = threading.Thread(target=self.server.stop, name='foxglove_stop', daemon=True)
        stopper.start()
        stopper.join(STOP_GRACE)
        if stopper.is_alive():
            self.get_logger().warn(f'the WebSocket server did not close its connections within '
                                   f'{STOP_GRACE:g} s; they close with the process')
        super().destroy_node()


def argument_parser() -> argparse.ArgumentParser:
    """The options of ``foxglove_node`` (the same as ``auv-domp foxglove``'s)."""
    parser = argparse.ArgumentParser(
        prog='foxglove_node', description='Serve the loop\'s topics to Foxglove over the '
        'Foxglove SDK\'s WebSocket server (no foxglove_bridge needed).')
    add_foxglove_arguments(parser)
    return parser


def serve(options: argparse.Namespace, args=None) -> int:
    """Run the node with parsed ``options``; exit code."""
    topics = parse_topics(options.topics)

    def factory() -> FoxgloveNode:
        return FoxgloveNode(topics, options.host, options.port, options.log_time)

    factory.__name__ = 'foxglove_node'
    return run_node(factory, args, events=False)


def main(args=None) -> int:
    """Entry point of ``foxglove_node``."""
    argv = remove_ros_args(args if args is not None else sys.argv)[1:]
    return serve(argument_parser().parse_args(argv), args)


if __name__ == '__main__':
    sys.exit(main())
