"""``auv-domp compare``: two recorded runs overlaid on the paper's figure set, with their
metrics side by side."""

from __future__ import annotations

import argparse
from pathlib import Path

from auv_domp.cli import options
from auv_domp.streamed_analysis import PLOT_POINTS


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``compare`` subcommand."""
    p = sub.add_parser('compare', help='overlay two recorded runs',
                       description='Tabulate the metrics of two bags side by side (with '
                       'units; the vertical plane where both have it; in bounded memory for '
                       'recordings of any length) and, with --plot, overlay them on the paper '
                       f'figure set (at most {PLOT_POINTS} samples a curve: of a longer run the '
                       'first, last, largest and smallest of each stretch).')
    p.add_argument('bag_a')
    p.add_argument('bag_b')
    options.add_params(p, 'parameters if the bags have none')
    p.add_argument('--plot', metavar='FILE.png', help='write the figure of both runs')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plot both runs and print their metrics."""
    import numpy as np

    from auv_domp.metrics import compare_table
    from auv_domp.plots import commands_the_fin, plot_runs
    from auv_domp.streamed_analysis import analyze_streamed, analyze_with_series

    config = options.bag_config(args)
    bags = (args.bag_a, args.bag_b)
    runs, rows = [], {}
    for bag in bags:
        with options.bag_progress(args, f'reading {Path(bag).name}') as progress:
            if args.plot:
                rows[bag], series = analyze_with_series(bag, config, progress)
                runs.append(series)
            else:
                rows[bag] = analyze_streamed(bag, config, progress)
    if args.plot:
        # Beside the torque, the fin angle of a run that steered by it (NaN for the other).
        fin = [r.fin is not None and commands_the_fin(r.config) for r in runs]
        fins = [r.fin if f else np.full(r.t.shape, np.nan) for r, f in zip(runs, fin)]
        plot_runs([(Path(bag).name, r.t, r.x, r.N) for bag, r in zip(bags, runs)],
                  args.plot, f'{Path(args.bag_a).name} against {Path(args.bag_b).name}',
                  N_max=runs[0].config.vehicle.N_max, fins=fins if any(fin) else None,
                  delta_max=runs[0].config.vehicle.delta_max)

    def show_text() -> None:
        names = [Path(bag).name for bag in rows]
        if len(set(names)) < len(names):
            names = [str(bag) for bag in rows]
        print(compare_table(dict(zip(names, rows.values()))))
        if args.plot:
            print(f'plot written to {args.plot}')

    return options.emit(args, {'runs': rows, 'plot': args.plot}, show_text)
