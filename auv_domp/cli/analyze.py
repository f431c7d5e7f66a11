"""``auv-domp analyze``: a bag's metrics, estimate-against-truth errors and figures, decoded
without ROS."""

from __future__ import annotations

import argparse
from pathlib import Path

from auv_domp.cli import options
from auv_domp.streamed_analysis import PLOT_POINTS


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``analyze`` subcommand."""
    p = sub.add_parser('analyze', help='metrics, estimate errors and figures of a bag',
                       description='Decode a bag without ROS and compute the metrics of '
                       'simulate, estimate-against-truth errors and solver timing, in bounded '
                       'memory for a recording of any length (the figures of --plot draw at '
                       f'most {PLOT_POINTS} samples a curve: of a longer run the first, last, '
                       'largest and smallest of each stretch).')
    p.add_argument('bag', help='bag directory or .mcap file')
    options.add_params(p, 'parameters if the bag has none stored')
    p.add_argument('--plot', metavar='FILE.png',
                   help='write the e, psi, v, r, N figure and FILE_estimates.png')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Analyse, optionally plot, and print."""
    from auv_domp.plots import commands_the_fin, plot_estimates, plot_runs
    from auv_domp.streamed_analysis import analyze_streamed, analyze_with_series

    with options.bag_progress(args, f'reading {Path(args.bag).name}') as progress:
        if not args.plot:
            metrics = analyze_streamed(args.bag, options.bag_config(args), progress)
            return options.emit(args, metrics, lambda: _show(args, metrics))
        metrics, run = analyze_with_series(args.bag, options.bag_config(args), progress)
    fin = run.fin is not None and commands_the_fin(run.config)
    plot_runs([(Path(args.bag).name, run.t, run.x, run.N)], args.plot, f'{args.bag}',
              N_max=run.config.vehicle.N_max, fins=[run.fin] if fin else None,
              delta_max=run.config.vehicle.delta_max)
    estimates = Path(args.plot).with_name(Path(args.plot).stem + '_estimates.png')
    plot_estimates(*run.w_hat, *run.w_true, estimates, f'{args.bag}: estimate and truth')
    metrics['plots'] = [str(args.plot), str(estimates)]
    return options.emit(args, metrics, lambda: _show(args, metrics))


def _show(args: argparse.Namespace, metrics: dict) -> None:
    from auv_domp.metrics import format_table

    print(format_table(metrics, f'auv-domp analyze: {args.bag}'
                       + (' (TRUNCATED: analysed up to the last complete chunk)'
                          if metrics['truncated'] else '')))
    if metrics['params_source'] == 'defaults':
        print('  parameters: the bag stores none and no --params was given: the embedded '
              'defaults were used (N_max, the line and the vehicle may not be the run\'s)')
    bad = metrics['non_finite_N'] + metrics['beyond_limit_N']
    if bad:
        print(f'  WARNING: {metrics["non_finite_N"]} commands were non-finite and '
              f'{metrics["beyond_limit_N"]} beyond N_max = {metrics["N_max"]:.3f} N m')
    print('  estimate error (estimate - truth): final / RMS over the second half')
    for name, err in metrics['estimate_error'].items():
        if err['final'] is None:
            print(f'    {name}: no estimate or no truth in the bag')
        else:
            print(f'    {name}: {err["final"]:+.3e} / {err["rms_second_half"]:.3e}')
    if args.plot:
        print('  plots written: ' + ', '.join(metrics['plots']))
