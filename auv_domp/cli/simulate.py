"""``auv-domp simulate``: the closed loop without ROS (plant, observer, MPC), its metrics and
figure."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from auv_domp.cli import options


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``simulate`` subcommand."""
    p = sub.add_parser('simulate', help='run the closed loop without ROS and print metrics',
                       description='Run the pure-Python closed loop (plant, observer, MPC).')
    options.add_params(p)
    options.add_controller(p)
    p.add_argument('--duration', type=float, metavar='S', help='override sim.duration, s')
    options.add_set(p)
    p.add_argument('--plot', metavar='FILE.png', help='write the e, psi, v, r, N figure (with '
                   'the vertical plane also FILE_vertical.png: depth, pitch, stern plane)')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Simulate, optionally plot, and print the metrics."""
    from tqdm import tqdm

    import numpy as np

    from auv_domp.control.guidance import controller_label
    from auv_domp.metrics import format_table
    from auv_domp.plots import commands_the_fin, plot_route, plot_runs
    from auv_domp.simulator import simulate

    config = options.config_from_args(args)
    with tqdm(total=100, desc='simulate', unit='%', disable=args.json or None,
              file=sys.stderr) as bar:
        result = simulate(config, progress=lambda f: bar.update(round(100 * f) - bar.n))
    metrics = result.metrics()
    label = controller_label(config)
    source = Path(args.params).name if args.params else 'embedded paper defaults'
    if args.plot:
        fin = commands_the_fin(config)
        if result.route.is_single_line:
            plot_runs([(label, result.t, result.x, result.N)], args.plot,
                      f'{label} ({source})', N_max=result.N_max,
                      fins=[result.delta] if fin else None, delta_max=config.vehicle.delta_max)
        else:
            waypoints = np.array(config.guidance.waypoints).reshape(-1, 2)
            plot_route([(label, result.t, result.pose, result.x[:, 0], result.N)], waypoints,
                       args.plot, f'{label} on a {len(waypoints) - 1}-leg route ({source})',
                       current=(result.t, result.current))
        metrics['plot'] = str(args.plot)
        if result.vertical is not None:
            metrics['plot_vertical'] = str(_vertical_figure(args.plot, result, config, label))

    def show_text() -> None:
        title = (f'auv-domp simulate: {args.params or "embedded paper defaults"}, '
                 f'{config.sim.duration:g} s, {label}')
        print(format_table(metrics, title))
        for leg in metrics.get('legs', []):
            print(f'  leg {leg["leg"]}: {leg["start"]:7.1f} .. {leg["end"]:7.1f} s, max |e| '
                  f'{leg["max_abs_e"]:6.2f} m, rms e (second half) {leg["rms_e"]:6.2f} m')
        if 'route_deviation' in metrics:
            dev = metrics['route_deviation']
            print(f'  distance from the route: rms {dev["rms"]:.2f} m, p95 {dev["p95"]:.2f} m, '
                  f'max {dev["max"]:.2f} m')
        if args.plot:
            print(f'  plot written to {args.plot}')
        if 'plot_vertical' in metrics:
            print(f'  depth and pitch written to {metrics["plot_vertical"]}')

    return options.emit(args, metrics, show_text)


def _vertical_figure(plot: str, result, config, label: str):
    """The depth and pitch figure beside the plan view: ``FILE_vertical.png``."""
    from auv_domp.plots import plot_vertical

    path = Path(plot)
    v, vertical = result.vertical, config.vertical
    return plot_vertical([(label, result.t, v.depth, v.reference, v.pitch, v.delta)],
                         path.with_name(f'{path.stem}_vertical{path.suffix or ".png"}'),
                         f'{label}: the vertical plane', theta_max=vertical.theta_max,
                         stern_max=vertical.stern_max,
                         envelope=(vertical.min_depth, vertical.max_depth))
