"""``auv-domp sweep``: randomised scenarios run with every controller in parallel (local
processes or a Dask cluster); a table, CSV, box plots and the worst trajectories."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys

from auv_domp.cli import options
from auv_domp.config import ConfigError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``sweep`` subcommand."""
    p = sub.add_parser('sweep', help='robustness sweep over randomised scenarios and all '
                       'controllers', description='Run N randomised scenarios (initial pose, '
                       'current, forces, model mismatch, noise) with DO-MPC, MPC without '
                       'observer, DO-LMPC and ILOS in parallel; write a table, CSV, box '
                       'plots and the worst trajectories.')
    options.add_params(p)
    p.add_argument('--n', type=int, default=200, metavar='N',
                   help='number of scenarios (default 200)')
    p.add_argument('--jobs', type=int, default=os.cpu_count() or 1, metavar='J',
                   help='local worker processes (default: one per core)')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run on a Dask cluster, for example tcp://10.0.0.5:8786')
    p.add_argument('--connect-timeout', type=float, default=10.0, metavar='S',
                   help='seconds to wait for the Dask scheduler (default 10)')
    p.add_argument('--seed', type=int, default=0, help='scenario seed (default 0)')
    p.add_argument('--duration', type=float, default=500.0, metavar='S',
                   help='simulated seconds per run (default 500)')
    p.add_argument('--out', default='out/sweep', metavar='DIR',
                   help='output folder (default: out/sweep)')
    p.add_argument('--no-plots', action='store_true', help='skip the figures')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the sweep and write its outputs."""
    from tqdm import tqdm

    from auv_domp import sweep

    config = options.config_from_args(args)
    for option, value in (('--n', args.n), ('--jobs', args.jobs)):
        if value < 1:
            raise ConfigError(f'{option} = {value} must be >= 1')
    client, executor = _executor(args)
    total = args.n * len(sweep.CONTROLLERS)
    with tqdm(total=total, desc='sweep', unit='run', disable=args.json or None,
              file=sys.stderr) as bar:
        try:
            rows = sweep.run_sweep(config, args.n, args.seed, args.duration, executor,
                                   progress=lambda done, _: bar.update(done - bar.n))
        finally:
            executor.shutdown()
            if client is not None:
                client.close()
    summary = sweep.summarise(rows)
    out = Path(args.out)
    meta = {'params': args.params, 'n': args.n, 'seed': args.seed, 'duration': args.duration,
            'executor': 'dask ' + args.scheduler if args.scheduler else f'{args.jobs} processes'}
    files = sweep.write_outputs(rows, summary, out, meta)
    if not args.no_plots:
        files.update(_plots(args, config, rows, out))

    def show_text() -> None:
        print(f'auv-domp sweep: {args.n} scenarios x {len(sweep.CONTROLLERS)} controllers, '
              f'seed {args.seed}, {args.duration:g} s each, {meta["executor"]}')
        print(sweep.markdown_table(summary))
        for name, path in files.items():
            print(f'  {name}: {path}')

    return options.emit(args, {**meta, 'summary': summary, 'files': files}, show_text)


def _executor(args: argparse.Namespace):
    """(Dask client or None, executor): a Dask cluster's with ``--scheduler``, else local
    processes."""
    from auv_domp import sweep

    if not args.scheduler:
        return None, sweep.local_executor(args.jobs)
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError('--scheduler needs dask.distributed: pip install '
                          "'auv_domp[sweep]'") from None
    try:
        client = Client(args.scheduler, timeout=args.connect_timeout)
    except (OSError, TimeoutError) as err:
        raise ConfigError(f'--scheduler {args.scheduler}: cannot connect ({err})') from None
    return client, client.get_executor()


def _plots(args: argparse.Namespace, config, rows: list[dict], out: Path) -> dict[str, str]:
    """The box plots and the worst run of each controller, simulated again to be drawn."""
    from auv_domp import sweep
    from auv_domp.plots import plot_sweep, plot_worst_cases

    files = {'boxplots': str(plot_sweep(rows, out / 'boxplots.png',
                                        f'{args.n} scenarios, seed {args.seed}'))}
    worst = []
    for controller in sweep.CONTROLLERS:
        row = max((r for r in rows if r['controller'] == controller),
                  key=lambda r: r['rms_final'])
        case = sweep.scenario(config, args.seed, row['scenario'])
        _, _, result = sweep.simulate_case(config, case, controller, args.duration)
        worst.append((f'{controller}: scenario {row["scenario"]}, {row["reason"] or "held"}',
                      result.t, result.x[:, 0], result.N))
    files['worst_cases'] = str(plot_worst_cases(worst, out / 'worst_cases.png',
                                                'worst run of each controller'))
    return files
