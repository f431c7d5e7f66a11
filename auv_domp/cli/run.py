"""``auv-domp run``: plant, observer and MPC as ROS 2 processes in an isolated DDS domain,
run on sim time, optionally recorded and served live; the metrics of ``simulate``."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import sys
import time

from auv_domp.cli import options
from auv_domp.recording.writer import check_target

RUN_METRICS = 'run_metrics.json'
"""File beside a recorded bag with the metrics printed at recording time."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``run`` subcommand."""
    p = sub.add_parser('run', help='run plant, observer and MPC nodes over ROS 2 and print '
                       'metrics', description='Start the three nodes as processes in an '
                       'isolated DDS domain (shared memory only), run the loop on sim time '
                       'and print the metrics of simulate.')
    options.add_params(p)
    p.add_argument('--duration', type=float, metavar='S', help='sim seconds to run')
    options.add_set(p)
    p.add_argument('--speed', type=float, default=10.0, metavar='K',
                   help='real-time factor of the plant (default 10)')
    options.add_controller(p)
    options.add_domain_id(p, 'ROS_DOMAIN_ID (default: $AUV_DOMP_DOMAIN_ID, else one in 1..100 '
                          'that no other living process picked, from the process id)')
    p.add_argument('--plot', metavar='FILE.png', help='write the e, psi, v, r, N figure')
    p.add_argument('--bag', metavar='DIR', help='record the run to this rosbag2 MCAP bag '
                   f'directory (with {RUN_METRICS} beside the file)')
    p.add_argument('--foxglove', type=int, nargs='?', const=8765, metavar='PORT',
                   help='serve the loop live to Foxglove on ws://127.0.0.1:PORT (default '
                   '8765; the Foxglove SDK\'s WebSocket server, no foxglove_bridge)')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the loop; 0 when every node exited 0, 130 when interrupted, else 1."""
    from tqdm import tqdm

    from auv_domp.metrics import format_table
    from auv_domp.plots import commands_the_fin, plot_runs
    from auv_domp.runtime.dds import isolated_dds_environment

    config = options.config_from_args(args)
    if args.bag:
        check_target(args.bag)  # refused before any node starts
    # DDS isolation must be in the environment before rclpy is imported.
    os.environ.update(isolated_dds_environment(os.environ, args.domain_id))
    from auv_domp.ros.loop import LoopError, run_loop

    # SIGTERM takes the path of Ctrl-C: the nodes are stopped in order (the recorder last, so
    # the bag is closed with its metadata) and the temporary folder is removed.
    signal.signal(signal.SIGTERM, signal.default_int_handler)

    duration = config.sim.duration
    with tqdm(total=100, desc=f'ROS loop x{args.speed:g}', unit='%', disable=args.json or None,
              file=sys.stderr) as bar:
        started = time.monotonic()
        try:
            trace = run_loop(config, duration, args.speed,
                             progress=lambda f: bar.update(round(100 * f) - bar.n),
                             bag=args.bag, foxglove=args.foxglove)
        except LoopError as err:
            print(f'auv-domp run: error: {err}', file=sys.stderr)
            return 1
    for name, log in trace.failed_logs.items():
        print(f'auv-domp run: {name} exited with code {trace.exit_codes[name]}:\n{log}',
              file=sys.stderr)
    wall = time.monotonic() - started
    metrics = trace.metrics()
    if trace.unanswered_ticks:
        print(f'auv-domp run: warning: the plant went on {trace.unanswered_ticks} ticks with a '
              'held command (the controller\'s answer came too late): this run is not the '
              'pure simulation', file=sys.stderr)
    metrics['exit_codes'] = trace.exit_codes
    metrics['domain_id'] = int(os.environ['ROS_DOMAIN_ID'])
    if trace.interrupted_at is not None:
        metrics['interrupted_at'] = trace.interrupted_at
        duration = trace.interrupted_at
        print(f'auv-domp: interrupted at {duration:g} s sim time; metrics of the run so far',
              file=sys.stderr)
    # What the machine achieved, start-up and stop included (a loaded one runs slower than
    # --speed asks).
    metrics['realtime_factor'] = duration / wall if wall > 0 else None
    if args.plot:
        source = Path(args.params).name if args.params else 'embedded paper defaults'
        fin = trace.fin is not None and commands_the_fin(config)
        plot_runs([('ROS loop', trace.t, trace.x, trace.N)], args.plot,
                  f'ROS closed loop x{args.speed:g} ({source})', N_max=trace.N_max,
                  fins=[trace.fin] if fin else None,
                  delta_max=config.vehicle.delta_max)
    if args.bag:
        # The figures printed now, kept with the bag so that `analyze` can be checked later.
        metrics['bag'] = str(args.bag)
        (Path(args.bag) / RUN_METRICS).write_text(json.dumps(metrics, indent=2) + '\n')
    options.emit(args, metrics, lambda: print(format_table(
        metrics, f'auv-domp run: {args.params or "embedded paper defaults"}, {duration:g} s '
        f'sim time at x{args.speed:g} (achieved x{metrics["realtime_factor"]:.1f} with start '
        f'and stop), ROS domain {metrics["domain_id"]}, exit codes {trace.exit_codes}')))
    if trace.interrupted_at is not None:
        return 130
    return 0 if all(code == 0 for code in trace.exit_codes.values()) else 1
