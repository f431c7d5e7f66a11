"""Command-line options of a replay, shared by ``replay_node`` and ``auv-domp replay``.

ROS-free, so that the ``auv-domp`` parser can be built without importing rclpy.
"""

from __future__ import annotations

import argparse


def add_replay_arguments(parser: argparse.ArgumentParser) -> None:
    """Add BAG, --rate, --topics, --loop, --start, --clock and --wait-for-subscribers."""
    parser.add_argument('bag', help='bag directory or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    parser.add_argument('--loop', action='store_true', help='start again at the end')
    parser.add_argument('--start', type=float, default=0.0, metavar='S',
                        help='skip the first S seconds of the bag')
    parser.add_argument('--clock', action='store_true', help='publish /clock from log times')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='wait until every topic has N matched subscriptions (max 30 s)')
