"""``auv-domp foxglove``: a running loop's topics served live to Foxglove."""

from __future__ import annotations

import argparse
import os
import sys

from auv_domp.cli import options
from auv_domp.view.options import add_foxglove_arguments


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``foxglove`` subcommand."""
    p = sub.add_parser('foxglove', help='serve a running loop\'s topics live to Foxglove',
                       description='Bridge the topics of a running loop (auv-domp run, the '
                       'nodes started by hand or a vehicle stack) to Foxglove over the '
                       'Foxglove SDK\'s WebSocket server; Ctrl-C stops it.')
    options.add_domain_id(p, 'ROS_DOMAIN_ID of the loop (default: $ROS_DOMAIN_ID, else 0; '
                          'auv-domp run prints its own)')
    add_foxglove_arguments(p)
    options.add_namespace(p, 'namespace of the loop (for example /auv1): its relative topics '
                          'are served under it, /diagnostics as it is (default: the root; '
                          'auv-domp layout writes the matching layout)')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C."""
    from auv_domp.runtime.dds import isolated_dds_environment

    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID') or 0)
    os.environ.update(isolated_dds_environment(os.environ, domain))
    from auv_domp.ros.foxglove_node import serve

    print(f'auv-domp foxglove: ROS domain {domain}, namespace {args.namespace or "/"}, '
          f'ws://{args.host}:{args.port}', file=sys.stderr)
    ros_args = ['--ros-args', '-r', f'__ns:={args.namespace}'] if args.namespace else []
    return serve(args, ['auv-domp', *ros_args])
