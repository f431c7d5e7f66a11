"""The ``auv-domp`` parser, built from one module per subcommand, and its entry point.

Every subcommand takes ``--params FILE`` (a ROS 2 params file from ``config/``); without it the
embedded defaults, which are the paper scenario of ``config/paper.yaml``, apply. Errors a user
can fix are printed as one line on stderr with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from auv_domp.cli import (analyze, bench, compare, foxglove, identify, layout, options,
                          params, recover, replay, reproduce, run, simulate, sweep)
from auv_domp.config import ConfigError
from auv_domp.recording.writer import BagError
from auv_domp.runtime.blas import single_threaded_blas

SUBCOMMANDS = (simulate, reproduce, run, foxglove, layout, analyze, compare, identify,
               recover, replay, sweep, bench, params)
"""The subcommand modules, in the order ``--help`` lists them; each has ``add_parser`` and
``run``."""


def version() -> str:
    """The installed package's version (package.xml's, through setup.py)."""
    from importlib.metadata import PackageNotFoundError, version as installed
    try:
        return installed('auv_domp')
    except PackageNotFoundError:
        return 'unknown (not installed)'


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``auv-domp`` with all subcommands."""
    parser = argparse.ArgumentParser(
        prog='auv-domp', description='Disturbance-observer-based MPC for AUV cross tracking.')
    parser.add_argument('--version', action='version', version=f'%(prog)s {version()}')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for module in SUBCOMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``auv-domp``; returns the process exit code."""
    args = build_parser().parse_args(argv)
    single_threaded_blas()
    try:
        return args.func(args)
    except (ConfigError, BagError) as err:
        print(f'auv-domp: error: {err}', file=sys.stderr)
        return options.EXIT_USAGE
    except KeyboardInterrupt:
        print('auv-domp: interrupted', file=sys.stderr)
        return 130
