"""replay_node: republish a recorded bag onto its topics with the original timing.

Usage: ``replay_node BAG [--rate R] [--topics T ...] [--loop] [--start S] [--clock]
[--wait-for-subscribers N] --ros-args ...`` (also ``auv-domp replay``). Messages go out in
log-time order as the recorded CDR bytes, ``(log_time - first) / R`` wall seconds after the
start; ``--start`` skips the first S seconds of the bag; ``--clock`` publishes ``/clock``
with each message's log time, so nodes under test with ``use_sim_time`` run on the bag's
time. Publishers use
the reliability and durability the topic was recorded with, keep last 10 (as ``ros2 bag
play`` adapts recorded offers).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from typing import Sequence

import rclpy
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock
import yaml

from auv_domp import safe_yaml
from auv_domp.recording.reader import BagMessage, BagReader
from auv_domp.recording.replay_options import add_replay_arguments
from auv_domp.recording.writer import BagError
from auv_domp.ros.conversions import to_stamp
from auv_domp.ros.recorder_node import message_class

WAIT_TIMEOUT = 30.0
"""Longest wait for subscribers with --wait-for-subscribers, s."""


def recorded_qos(channel_metadata: dict[str, str]) -> QoSProfile:
    """Keep-last-10 QoS with the recorded reliability and durability (reliable by default)."""
    try:
        profiles = safe_yaml.load(channel_metadata.get('offered_qos_profiles') or '') or [{}]
    except yaml.YAMLError:
        profiles = [{}]  # unreadable: the defaults
    first = profiles[0] if isinstance(profiles, list) and profiles else {}
    first = first if isinstance(first, dict) else {}
    reliability = (ReliabilityPolicy.BEST_EFFORT if first.get('reliability') == 'best_effort'
                   else ReliabilityPolicy.RELIABLE)
    durability = (DurabilityPolicy.TRANSIENT_LOCAL if first.get('durability') == 'transient_local'
                  else DurabilityPolicy.VOLATILE)
    return QoSProfile(depth=10, reliability=reliability, durability=durability)


def load(bag: str, topics: set[str] | None, start: float) -> tuple[list[BagMessage], BagReader]:
    """The messages to replay, in log-time order, from ``start`` seconds into the bag on."""
    reader = BagReader(bag)
    messages = sorted(reader.messages(topics), key=lambda m: m.log_time)
    if messages:
        first = messages[0].log_time + int(start * 1e9)
        messages = [m for m in messages if m.log_time >= first]
    return messages, reader


def _wait_for_subscribers(node: Node, publishers: dict, matched: dict[str, int], count: int,
                          stop: threading.Event) -> None:
    """Spin until every publisher is matched with ``count`` subscriptions (or 30 s pass)."""
    if count <= 0:
        return
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + WAIT_TIMEOUT
    while (any(matched.get(t, 0) < count for t in publishers) and not stop.is_set()
           and time.monotonic() < deadline):
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(node)


def replay(bag: str, rate: float = 1.0, topics: Sequence[str] | None = None,
           loop: bool = False, start: float = 0.0, clock: bool = False,
           args: Sequence[str] | None = None, stop: threading.Event | None = None,
           wait_for: int = 0) -> int:
    """Publish the bag; returns the number of messages sent (over all loops).

    ``wait_for``: before the first message, wait until each topic has that many matched
    subscriptions, so that a subscriber started alongside misses nothing.
    """
    wanted = {t if t.startswith('/') else '/' + t for t in topics} if topics else None
    messages, reader = load(bag, wanted, start)
    if not messages:
        raise BagError(f'{bag}: no messages to replay'
                       + (f' on {", ".join(sorted(wanted))}' if wanted else ''))
    stop = stop or threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = Node('replay_node')
    matched: dict[str, int] = {}
    try:
        publishers = {}
        for topic in sorted({m.topic for m in messages}):
            def on_matched(status, topic=topic) -> None:
                matched[topic] = status.current_count
            publishers[topic] = node.create_publisher(
                message_class(reader.types[topic]), topic, recorded_qos(reader.channels[topic]),
                event_callbacks=PublisherEventCallbacks(matched=on_matched))
        clock_pub = node.create_publisher(Clock, '/clock', 10) if clock else None
        _wait_for_subscribers(node, publishers, matched, wait_for, stop)
        sent = 0
        while True:
            begin, first = time.monotonic(), messages[0].log_time
            for message in messages:
                delay = begin + (message.log_time - first) * 1e-9 / rate - time.monotonic()
                if delay > 0 and stop.wait(delay):
                    return sent
                if stop.is_set():
                    return sent
                if clock_pub is not None:
                    clock_pub.publish(Clock(clock=to_stamp(message.log_time * 1e-9)))
                publishers[message.topic].publish(message.data)
                sent += 1
            if not loop:
                return sent
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def build_parser() -> argparse.ArgumentParser:
    """Arguments of ``replay_node``."""
    parser = argparse.ArgumentParser(prog='replay_node', description='Replay a bag onto its '
                                     'topics with the recorded timing.')
    add_replay_arguments(parser)
    return parser


def run(options: argparse.Namespace, ros_args: list[str] | None = None) -> int:
    """Replay with parsed options until the end (or SIGINT/SIGTERM); the exit code."""
    if options.rate <= 0:
        print(f'replay_node: error: --rate = {options.rate:g} must be > 0', file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        sent = replay(options.bag, options.rate, options.topics, options.loop, options.start,
                      options.clock, args=ros_args, stop=stop,
                      wait_for=options.wait_for_subscribers)
    except BagError as err:
        print(f'replay_node: error: {err}', file=sys.stderr)
        return 2
    print(f'replay_node: {sent} messages replayed', file=sys.stderr)
    return 0


def main(args=None) -> int:
    """Entry point of ``replay_node``."""
    argv = list(args if args is not None else sys.argv)
    return run(build_parser().parse_args(remove_ros_args(argv)[1:]), argv)


if __name__ == '__main__':
    sys.exit(main())
