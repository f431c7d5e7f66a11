"""``auv-domp bench``: per-step solve time of the default NMPC against CasADi+IPOPT and
do-mpc on one closed-loop problem, horizon scaling, simulation speed and ROS loop latency."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys

from auv_domp.cli import options


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``bench`` subcommand."""
    p = sub.add_parser('bench', help='solve-time benchmark against CasADi+IPOPT and do-mpc',
                       description='Per-step solve time of the default NMPC, CasADi+IPOPT '
                       'and do-mpc on the identical closed-loop problem, horizon scaling, '
                       'simulation speed, the step under the fin rate limit and the 3-D step '
                       '(both planes) against the 2-D one (each step\'s fastest of three '
                       'closed loops taken in turns; the 3-D step\'s solver calls also '
                       'replayed) and ROS loop latency.')
    options.add_params(p)
    p.add_argument('--quick', action='store_true',
                   help='50 steps, two horizons (the fin-rate and 3-D steps: two loops; '
                   'five replays)')
    p.add_argument('--no-ros', action='store_true', help='skip the ROS latency run')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark with a progress bar and print its table."""
    from tqdm import tqdm

    from auv_domp import benchmark
    from auv_domp.runtime.dds import isolated_dds_environment

    # The latency run starts ROS nodes: isolated like every run.
    os.environ.update(isolated_dds_environment(os.environ))
    total = (len(benchmark.QUICK_HORIZONS if args.quick else benchmark.HORIZONS) + 2
             + (0 if args.no_ros else 1))
    with tqdm(total=total, desc='bench', file=sys.stderr, disable=None) as bar:
        def progress(what: str) -> None:
            bar.set_postfix_str(what)
            bar.update(1)
        result = benchmark.run(args.quick, progress, Path(args.params) if args.params else None,
                               with_ros=not args.no_ros)
    return options.emit(args, result, lambda: print(benchmark.format_table(result)))
