"""``auv-domp replay``: a bag republished onto its topics with its recorded timing."""

from __future__ import annotations

import argparse
import os
import sys

from auv_domp.cli import options
from auv_domp.recording.replay_options import add_replay_arguments


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``replay`` subcommand."""
    p = sub.add_parser('replay', help='republish a bag onto its topics',
                       description='Replay a bag with its recorded timing, in an isolated '
                       'DDS domain unless --domain-id says otherwise.')
    add_replay_arguments(p)
    options.add_domain_id(p, 'ROS_DOMAIN_ID to publish in')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Replay in an isolated DDS domain."""
    from auv_domp.runtime.dds import isolated_dds_environment

    os.environ.update(isolated_dds_environment(os.environ, args.domain_id))
    from auv_domp.ros.replay_node import run as replay_run

    print(f'auv-domp replay: ROS domain {os.environ["ROS_DOMAIN_ID"]}', file=sys.stderr)
    return replay_run(args)
