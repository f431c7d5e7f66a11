"""Command-line options of a replay, shared by ``replay_node`` and ``auv-domp replay``.

ROS-free, so that the ``auv-domp`` parser can be built without importing rclpy.
"""

from __future__ import annotations

import argparse


def number(kind: type, low: float, open_low: bool):
    """An argparse type: a finite ``kind`` above ``low`` (``open_low``) or at least it."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or value != value or value in (float('inf'), float('-inf')) or (
                value <= low if open_low else value < low):
            raise argparse.ArgumentTypeError(
                f'{text!r} must be a finite {"whole " if kind is int else ""}number '
                f'{">" if open_low else ">="} {low:g}')
        return value
    return parse


def add_replay_arguments(parser: argparse.ArgumentParser) -> None:
    """Add BAG, --rate, --topics, --loop, --start, --clock and --wait-for-subscribers."""
    parser.add_argument('bag', help='bag directory or .mcap file')
    parser.add_argument('--rate', type=number(float, 0.0, True), default=1.0,
                        help='speed factor (default 1)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    parser.add_argument('--loop', action='store_true', help='start again at the end')
    parser.add_argument('--start', type=number(float, 0.0, False), default=0.0, metavar='S',
                        help='skip the first S seconds of the bag')
    parser.add_argument('--clock', action='store_true', help='publish /clock from log times')
    parser.add_argument('--wait-for-subscribers', type=number(int, 0, False), default=0,
                        metavar='N',
                        help='wait until every topic has N matched subscriptions (max 30 s)')
