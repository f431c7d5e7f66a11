"""Command-line options of the live view (``foxglove_node``, ``auv-domp foxglove``), kept
apart from the node so that ``auv-domp --help`` imports no ROS."""

from __future__ import annotations

import argparse

from auv_domp.topics import CLOCK, LOOP_TOPICS

DEFAULT_PORT = 8765
"""Foxglove's usual WebSocket port."""

CLOCK_SPEC = f'{CLOCK}:rosgraph_msgs/msg/Clock'
"""The simulation clock, served beside the loop topics (a sim-time run publishes it)."""


def add_foxglove_arguments(parser: argparse.ArgumentParser) -> None:
    """``--host``, ``--port`` and ``--topics``."""
    parser.add_argument('--host', default='127.0.0.1',
                        help='address to bind (default 127.0.0.1: this machine only)')
    parser.add_argument('--port', type=int, default=DEFAULT_PORT,
                        help=f'WebSocket port (default {DEFAULT_PORT}; 0: any free port)')
    parser.add_argument('--topics', nargs='+', default=[*LOOP_TOPICS, CLOCK_SPEC],
                        metavar='NAME[:TYPE]', help='topics (default: the loop topics and '
                        '/clock)')
    parser.add_argument('--log-time', choices=('stamp', 'arrival'), default='stamp',
                        help='log time of each message: its header stamp (without one, the '
                        'newest stamp seen), so a sim-time run shows the times of its bag; or '
                        'the wall clock at arrival (default: stamp)')
