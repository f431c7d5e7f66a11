"""recorder_node: record topics to a rosbag2 MCAP bag directory, without rosbag2.

Usage: ``recorder_node --output DIR [--topics NAME[:pkg/msg/Type] ...] [--params-file-text
FILE] --ros-args ...``. Raw subscriptions hand over the serialized CDR bytes, which are
written unchanged (:class:`auv_domp.recording.writer.BagWriter`). Log time is the node clock
at reception (sim time under ``use_sim_time``), publish time the DDS source timestamp (wall
clock, ns), which keeps end-to-end latencies measurable from the bag. Offered QoS and type
hashes are read from the graph when a topic's first message arrives. SIGINT or SIGTERM close
the bag with its summary and ``metadata.yaml``; after SIGKILL, ``auv-domp recover DIR``
rebuilds them from the complete chunks. A full disk (or any write error) stops the recorder
at once: one line on stderr naming the bag and the error, exit code 2, the chunks written
before it kept.

Subscriptions are reliable with a deep queue (every publisher of the loop is reliable and
keeps 1000 samples), so nothing is dropped at the loop's rates. The service ``~/ready``
(std_srvs/Trigger) succeeds once every recorded topic has a matched publisher and a message
has arrived on each ``--ready-after`` topic; ``auv-domp run --bag`` starts the plant only then,
with ``--ready-after odom rudder_torque`` (the fin angles the plant takes, and the
estimates: :func:`auv_domp.topics.recording_starts_after`): a match seen by this reader does
not mean the writer has matched it yet, and the first samples written in between were missing from
the bag (its metrics then differed from the run's). The ``--ready-after`` topics are kept in
the bag's ``custom_data`` (``auv_domp.ready_after``).
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
import sys
from typing import Any

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from std_srvs.srv import Trigger

from auv_domp.recording.metadata import qos_profile
from auv_domp.topics import KNOWN_TOPICS, LOOP_TOPICS
from auv_domp.recording.writer import BagWriter
from auv_domp.ros.node_main import run_node

DEFAULT_TOPICS = LOOP_TOPICS
"""The loop's topics and their types, recorded by default (:mod:`auv_domp.topics`)."""

QUEUE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

READY_AFTER_KEY = 'auv_domp.ready_after'
"""``custom_data`` entry naming the ``--ready-after`` topics (space-separated, resolved)."""


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def parse_topics(specs: list[str]) -> dict[str, str]:
    """``name`` (a topic of the loop, :data:`auv_domp.topics.KNOWN_TOPICS`) or
    ``name:pkg/msg/Type`` to {name: type}."""
    topics = {}
    for spec in specs:
        name, _, type_name = spec.partition(':')
        if not type_name:
            if name not in KNOWN_TOPICS:
                raise SystemExit(f'recorder_node: error: topic {name!r} needs a type '
                                 f'(name:pkg/msg/Type); known: {", ".join(KNOWN_TOPICS)}')
            type_name = KNOWN_TOPICS[name]
        topics[name] = type_name
    return topics


class RecorderNode(Node):
    """Records raw messages of the given topics; the bag is closed in :meth:`destroy_node`."""

    def __init__(self, output: str | Path, topics: dict[str, str],
                 custom_data: dict[str, str] | None = None, ready_after: tuple[str, ...] = (),
                 **kwargs) -> None:
        super().__init__('recorder_node', **kwargs)
        self._ready_after = [self.resolve_topic_name(name) for name in ready_after]
        if self._ready_after:
            # What the recording's start waited for, in the bag: a reader can tell a bag that
            # may lack the first samples of a topic from one that cannot.
            custom_data = {**(custom_data or {}),
                           READY_AFTER_KEY: ' '.join(self._ready_after)}
        self.writer = BagWriter(output, custom_data)
        self.received: dict[str, int] = {}
        self.matched: dict[str, int] = {}
        self._types: dict[str, str] = {}
        for name, type_name in topics.items():
            resolved = self.resolve_topic_name(name)
            self._types[resolved] = type_name
            self.received[resolved] = 0
            self.matched[resolved] = 0
            events = SubscriptionEventCallbacks(
                matched=lambda status, topic=resolved: self.matched.update(
                    {topic: status.current_count}))
            self.create_subscription(
                message_class(type_name), name,
                lambda data, info, topic=resolved: self._on_message(topic, data, info),
                QUEUE, raw=True, event_callbacks=events)
        self.create_service(Trigger, '~/ready', self._on_ready)
        self.get_logger().info(f'recording {len(topics)} topics to {self.writer.bag_dir}')

    def _on_ready(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        # Matched, not merely discovered: a publisher's samples reach this recorder from now on.
        waiting = [topic for topic, count in self.matched.items() if count == 0]
        silent = [topic for topic in self._ready_after if not self.received.get(topic)]
        response.success = not waiting and not silent
        if waiting:
            response.message = 'no matched publisher yet on ' + ', '.join(waiting)
        elif silent:
            response.message = 'no message yet on ' + ', '.join(silent)
        else:
            response.message = 'every topic has a matched publisher'
        return response

    def _on_message(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        if topic not in self.writer.topics:
            self.writer.add_topic(topic, self._types[topic], self._offered_qos(topic))
        self.received[topic] += 1
        self.writer.write(topic, data, log_time=self.get_clock().now().nanoseconds,
                          publish_time=int(info['source_timestamp']))

    def _offered_qos(self, topic: str) -> list[dict[str, Any]]:
        profiles = []
        for endpoint in self.get_publishers_info_by_topic(topic):
            qos = endpoint.qos_profile
            profile = qos_profile(reliability=qos.reliability.name.lower(),
                                  durability=qos.durability.name.lower(),
                                  history=qos.history.name.lower(), depth=qos.depth)
            for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
                ns = getattr(qos, key).nanoseconds
                profile[key] = {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}
            profile['liveliness'] = qos.liveliness.name.lower()
            profiles.append(profile)
        return profiles

    def destroy_node(self) -> None:
        """Close the bag (summary, metadata) before the node goes."""
        information = self.writer.close()
        if self.writer.failed:
            self.get_logger().error(f'{self.writer.bag_dir} is incomplete: '
                                    f'{self.writer.failed}')
        self.get_logger().info(f'closed {self.writer.bag_dir}: {information["message_count"]} '
                               f'messages, received {self.received}')
        super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``recorder_node``."""
    argv = remove_ros_args(args if args is not None else sys.argv)[1:]
    parser = argparse.ArgumentParser(prog='recorder_node',
                                     description='Record topics to a rosbag2 MCAP bag.')
    parser.add_argument('--output', required=True, metavar='DIR', help='bag directory to create')
    parser.add_argument('--topics', nargs='+', default=list(DEFAULT_TOPICS),
                        metavar='NAME[:TYPE]', help='topics (default: the loop topics)')
    parser.add_argument('--params-text', metavar='FILE',
                        help='params file stored in the bag (custom_data auv_domp.params)')
    parser.add_argument('--custom', nargs='+', default=[], metavar='KEY=VALUE',
                        help='strings stored in the bag metadata (custom_data)')
    parser.add_argument('--ready-after', nargs='+', default=[], metavar='TOPIC',
                        help='~/ready also waits for a message on each of these topics')
    options = parser.parse_args(argv)
    topics = parse_topics(options.topics)
    custom = dict(item.split('=', 1) for item in options.custom if '=' in item)
    if options.params_text:
        custom['auv_domp.params'] = Path(options.params_text).read_text()

    def factory() -> RecorderNode:
        return RecorderNode(options.output, topics, custom, tuple(options.ready_after))

    factory.__name__ = 'recorder_node'
    return run_node(factory, args, events=False)


if __name__ == '__main__':
    sys.exit(main())
