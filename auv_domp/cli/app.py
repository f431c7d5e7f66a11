"""The ``auv-domp`` command: simulate, reproduce the paper, and run the ROS loop.

Every subcommand takes ``--params FILE`` (a ROS 2 params file from ``config/``); without it the
embedded defaults, which are the paper scenario of ``config/paper.yaml``, apply. Errors a user
can fix are printed as one line on stderr with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any, Sequence

from auv_domp.runtime.blas import single_threaded_blas
from auv_domp.config import Config, ConfigError, load_config
from auv_domp.recording.replay_options import add_replay_arguments
from auv_domp.view.options import add_foxglove_arguments
from auv_domp.recording.writer import BagError, check_target

EXIT_USAGE = 2
RUN_METRICS = 'run_metrics.json'
"""File beside a recorded bag with the metrics printed at recording time."""


def _config(args: argparse.Namespace, node_name: str | None = None) -> Config:
    config = load_config(args.params, node_name) if args.params else Config()
    overrides: dict[str, Any] = {}
    if getattr(args, 'no_observer', False):
        overrides['observer__enabled'] = False
    if getattr(args, 'controller', None) == 'ilos':
        overrides['guidance__controller'] = 'ilos'
    elif getattr(args, 'controller', None):
        overrides['mpc__model'] = {'nmpc': 'nonlinear', 'lmpc': 'linear'}[args.controller]
    if getattr(args, 'duration', None) is not None:
        overrides['sim__duration'] = args.duration
    for item in getattr(args, 'set', None) or []:
        name, value = _assignment(item)
        overrides[name.replace('.', '__')] = value
    return config.replace(**overrides) if overrides else config


DOMAIN_IDS = (0, 232)
"""ROS_DOMAIN_ID values Fast DDS can map to ports (0 to 101 are safe on Linux)."""


def _domain_id(text: str) -> int:
    """``--domain-id``: a whole number within DOMAIN_IDS."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not DOMAIN_IDS[0] <= value <= DOMAIN_IDS[1]:
        raise argparse.ArgumentTypeError(
            f'{text!r} must be a whole number from {DOMAIN_IDS[0]} to {DOMAIN_IDS[1]} '
            '(0 to 101 are safe on Linux)')
    return value


def _assignment(item: str) -> tuple[str, Any]:
    """``NAME=VALUE`` of ``--set``, the value read as YAML (``[0.0, 0.5]``, ``2.0``, ``true``)."""
    import yaml

    name, sep, text = item.partition('=')
    if not sep or not name:
        raise ConfigError(f'--set {item!r} must be NAME=VALUE, for example '
                          'plant.current=[0.0,0.5]')
    try:
        return name.strip(), yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f'--set {item!r}: the value is not YAML ({err})') from None


def _cmd_simulate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    import numpy as np

    from auv_domp.metrics import format_table
    from auv_domp.plots import plot_route, plot_runs
    from auv_domp.simulator import simulate
    from auv_domp.control.guidance import controller_label

    config = _config(args)
    with tqdm(total=100, desc='simulate', unit='%', disable=args.json or None,
              file=sys.stderr) as bar:
        result = simulate(config, progress=lambda f: bar.update(round(100 * f) - bar.n))
    metrics = result.metrics()
    if args.plot:
        label = controller_label(config)
        if result.route.is_single_line:
            plot_runs([(label, result.t, result.x, result.N)], args.plot, label,
                      N_max=result.N_max)
        else:
            waypoints = np.array(config.guidance.waypoints).reshape(-1, 2)
            plot_route([(label, result.t, result.pose, result.x[:, 0], result.N)], waypoints,
                       args.plot, f'{label} on a {len(waypoints) - 1}-leg route',
                       current=(result.t, result.current))
        metrics['plot'] = str(args.plot)
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        title = (f'auv-domp simulate: {args.params or "embedded paper defaults"}, '
                 f'{config.sim.duration:g} s, {controller_label(config)}')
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
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from auv_domp.reproduce import reproduce

    config = _config(args)
    bars: dict[str, Any] = {}

    def progress(name: str, fraction: float) -> None:
        bar = bars.get(name)
        if bar is None:
            bar = bars[name] = tqdm(total=100, desc=name, unit='%', file=sys.stderr)
        bar.update(round(100 * fraction) - bar.n)
        if fraction >= 1.0:
            bar.close()

    summary = reproduce(config, Path(args.out), progress=progress)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print((Path(args.out) / 'steady_state.md').read_text(), end='')
        print('written: ' + ', '.join(summary['files']))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    import os

    from tqdm import tqdm

    from auv_domp.metrics import format_table
    from auv_domp.plots import plot_runs
    from auv_domp.runtime.dds import isolated_dds_environment

    import signal

    config = _config(args)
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
    metrics = trace.metrics()
    metrics['exit_codes'] = trace.exit_codes
    metrics['domain_id'] = int(os.environ['ROS_DOMAIN_ID'])
    if trace.interrupted_at is not None:
        metrics['interrupted_at'] = trace.interrupted_at
        duration = trace.interrupted_at
        print(f'auv-domp: interrupted at {duration:g} s sim time; metrics of the run so far',
              file=sys.stderr)
    if args.plot:
        plot_runs([('ROS loop', trace.t, trace.x, trace.N)], args.plot,
                  f'ROS closed loop x{args.speed:g}', N_max=trace.N_max)
    if args.bag:
        # The figures printed now, kept with the bag so that `analyze` can be checked later.
        metrics['bag'] = str(args.bag)
        (Path(args.bag) / RUN_METRICS).write_text(json.dumps(metrics, indent=2) + '\n')
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        print(format_table(metrics, f'auv-domp run: {args.params or "embedded paper defaults"}, '
                                    f'{duration:g} s sim time at x{args.speed:g}, ROS domain '
                                    f'{metrics["domain_id"]}, exit codes {trace.exit_codes}'))
    if trace.interrupted_at is not None:
        return 130
    return 0 if all(code == 0 for code in trace.exit_codes.values()) else 1


def _bag_config(args: argparse.Namespace) -> Config | None:
    return load_config(args.params) if getattr(args, 'params', None) else None


def _cmd_analyze(args: argparse.Namespace) -> int:
    from auv_domp.analysis import analyze, read_run
    from auv_domp.metrics import format_table
    from auv_domp.plots import plot_estimates, plot_runs

    config = _bag_config(args)
    metrics = analyze(args.bag, config)
    if args.plot:
        run = read_run(args.bag, config)
        plot_runs([(Path(args.bag).name, run.t, run.x, run.N)], args.plot, f'{args.bag}',
                  N_max=run.config.vehicle.N_max)
        estimates = Path(args.plot).with_name(Path(args.plot).stem + '_estimates.png')
        plot_estimates(*run.w_hat, *run.w_true, estimates, f'{args.bag}: estimate and truth')
        metrics['plots'] = [str(args.plot), str(estimates)]
    if args.json:
        print(json.dumps(metrics, indent=2))
        return 0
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
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from auv_domp.analysis import analyze, read_run
    from auv_domp.plots import plot_runs

    config = _bag_config(args)
    runs = [read_run(bag, config) for bag in (args.bag_a, args.bag_b)]
    plot_runs([(Path(bag).name, r.t, r.x, r.N) for bag, r in zip((args.bag_a, args.bag_b), runs)],
              args.plot, f'{Path(args.bag_a).name} against {Path(args.bag_b).name}',
              N_max=runs[0].config.vehicle.N_max)
    rows = {bag: analyze(bag, config) for bag in (args.bag_a, args.bag_b)}
    if args.json:
        print(json.dumps({'runs': rows, 'plot': args.plot}, indent=2))
        return 0
    print(f'{"metric":<18}' + ''.join(f'{Path(b).name:>24}' for b in rows))
    for key in ('e_ss', 'max_abs_e', 'iae', 'settling_time', 'max_abs_N'):
        cells = ''.join(f'{"never" if m[key] is None else f"{m[key]:.4g}":>24}'
                        for m in rows.values())
        print(f'{key:<18}{cells}')
    print(f'plot written to {args.plot}')
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    from auv_domp.analysis import read_recording
    from auv_domp.identification import identify, IdentificationError, write_params
    from auv_domp.plots import plot_identification

    recording, prior = read_recording(args.bag, _bag_config(args), args.input)
    try:
        result = identify(recording, prior)
    except IdentificationError as err:
        raise ConfigError(f'{args.bag}: {err}') from None
    summary = result.summary()
    if args.out:
        summary['params_file'] = str(write_params(result, args.out, args.bag))
    if args.plot:
        summary['plot'] = str(plot_identification(
            result.traces['windows'], args.plot, f'{args.bag}: identified model against '
            'held-out data'))
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f'auv-domp identify: {args.bag} ({recording.kind} commands, {recording.t.size} '
          'odometry samples)')
    for name, c in result.coefficients.items():
        source = '(prior: not identifiable from this data)' if c.prior else f'+- {c.ci:.3g}'
        print(f'  {name:<20} {c.value:>12.5g} {source:<14} {c.unit}')
    print(f'  {"fin time constant":<20} {result.fin_time_constant:>12.3g} s')
    limit = result.actuator_limit
    if limit['reached']:
        print(f'  {"actuator limit":<20} {limit["value"]:>12.4g} {"(saturated)":<14} '
              f'{limit["unit"]} ({limit["parameter"]})')
    else:
        print(f'  {"actuator limit":<20} {">= " + format(limit["value"], ".4g"):>12} '
              f'{"(not reached)":<14} {limit["unit"]} ({limit["parameter"]}: the prior\'s '
              'is kept)')
    for k, d in enumerate(result.disturbances):
        print(f'  segment {k}: current [{d["current"][0]:+.3f}, {d["current"][1]:+.3f}] m/s, '
              f'w3 {d["w3"]:+.3g} m/s^2, w4 {d["w4"]:+.3g} rad/s^2')
    cond, fit = result.condition, result.fit
    print(f'  conditioning: sway {cond["sway"]:.3g}, yaw {cond["yaw"]:.3g}; R^2 sway '
          f'{fit["sway_r2"]:.4f}, yaw {fit["yaw_r2"]:.4f}')
    val = result.validation
    print(f'  held-out prediction over {val["horizon_s"]:g} s ({val["windows"]} windows): '
          f'position {val["position_m"]["median"]:.3f} m median, {val["position_m"]["p95"]:.3f}'
          f' m p95; heading {val["heading_rad"]["median"]:.4f} rad median, '
          f'{val["heading_rad"]["p95"]:.4f} rad p95')
    print('  settings:')
    for reason in result.reasons:
        print(f'    {reason}')
    for key in ('params_file', 'plot'):
        if key in summary:
            print(f'  {key.replace("_", " ")} written: {summary[key]}')
    return 0


def _cmd_recover(args: argparse.Namespace) -> int:
    from auv_domp.recording.recover import recover

    result = recover(args.bag)
    if args.json:
        print(json.dumps(result, indent=2))
    elif not result['changed']:
        print(f'{result["path"]}: the bag is complete ({result["messages"]} messages, '
              'summary and metadata.yaml present): nothing to recover')
    else:
        print(f'recovered {result["messages"]} messages into {result["path"]}'
              + (' (the file had been cut; its last, incomplete chunk is lost; the cut file '
                 'is kept as .mcap.damaged)' if result['truncated']
                 else ' (the file was complete; metadata.yaml was missing and is rewritten)'))
    return 0


def _cmd_foxglove(args: argparse.Namespace) -> int:
    from auv_domp.runtime.dds import isolated_dds_environment

    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID') or 0)
    os.environ.update(isolated_dds_environment(os.environ, domain))
    from auv_domp.ros.foxglove_node import serve

    print(f'auv-domp foxglove: ROS domain {domain}, ws://{args.host}:{args.port}',
          file=sys.stderr)
    return serve(args, ['auv-domp'])


def _cmd_replay(args: argparse.Namespace) -> int:
    import os

    from auv_domp.runtime.dds import isolated_dds_environment

    os.environ.update(isolated_dds_environment(os.environ, args.domain_id))
    from auv_domp.ros.replay_node import run as replay_run

    print(f'auv-domp replay: ROS domain {os.environ["ROS_DOMAIN_ID"]}', file=sys.stderr)
    return replay_run(args)


def _cmd_bench(args: argparse.Namespace) -> int:
    import os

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
    print(json.dumps(result, indent=2) if args.json else benchmark.format_table(result))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from auv_domp import sweep
    from auv_domp.plots import plot_sweep, plot_worst_cases

    config = _config(args)
    for option, value in (('--n', args.n), ('--jobs', args.jobs)):
        if value < 1:
            raise ConfigError(f'{option} = {value} must be >= 1')
    client = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError('--scheduler needs dask.distributed: pip install '
                              "'auv_domp[sweep]'") from None
        try:
            client = Client(args.scheduler, timeout=args.connect_timeout)
        except (OSError, TimeoutError) as err:
            raise ConfigError(f'--scheduler {args.scheduler}: cannot connect ({err})') from None
        executor = client.get_executor()
    else:
        executor = sweep.local_executor(args.jobs)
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
        files['boxplots'] = str(plot_sweep(rows, out / 'boxplots.png',
                                           f'{args.n} scenarios, seed {args.seed}'))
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
    if args.json:
        print(json.dumps({**meta, 'summary': summary, 'files': files}, indent=2))
    else:
        print(f'auv-domp sweep: {args.n} scenarios x {len(sweep.CONTROLLERS)} controllers, '
              f'seed {args.seed}, {args.duration:g} s each, {meta["executor"]}')
        print(sweep.markdown_table(summary))
        for name, path in files.items():
            print(f'  {name}: {path}')
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``auv-domp`` with all subcommands."""
    parser = argparse.ArgumentParser(
        prog='auv-domp', description='Disturbance-observer-based MPC for AUV cross tracking.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    def set_option(p: argparse.ArgumentParser) -> None:
        p.add_argument('--set', action='append', metavar='NAME=VALUE',
                       help='override one parameter, the value as YAML (repeatable), for '
                       'example --set plant.current=[0.0,0.5]')

    def params_option(p: argparse.ArgumentParser) -> None:
        p.add_argument('--params', metavar='FILE',
                       help='ROS 2 params file (default: embedded paper scenario)')

    sim = sub.add_parser('simulate', help='run the closed loop without ROS and print metrics',
                         description='Run the pure-Python closed loop (plant, observer, MPC).')
    params_option(sim)
    sim.add_argument('--no-observer', action='store_true', help='feed what = 0 to the MPC')
    sim.add_argument('--controller', choices=('nmpc', 'lmpc', 'ilos'),
                     help='override mpc.model (nmpc, lmpc) or use the ILOS baseline')
    sim.add_argument('--duration', type=float, metavar='S', help='override sim.duration, s')
    set_option(sim)
    sim.add_argument('--plot', metavar='FILE.png', help='write the e, psi, v, r, N figure')
    sim.add_argument('--json', action='store_true', help='print one JSON object')
    sim.set_defaults(func=_cmd_simulate)

    rep = sub.add_parser('reproduce', help="run the paper's experiments A and B",
                         description="Run the paper's runs A and B, write figures and a table.")
    params_option(rep)
    rep.add_argument('--out', default='out/reproduce', metavar='DIR',
                     help='output folder (default: out/reproduce)')
    rep.add_argument('--json', action='store_true', help='print one JSON object')
    rep.set_defaults(func=_cmd_reproduce)

    run = sub.add_parser('run', help='run plant, observer and MPC nodes over ROS 2 and print '
                         'metrics', description='Start the three nodes as processes in an '
                         'isolated DDS domain (shared memory only), run the loop on sim time '
                         'and print the metrics of simulate.')
    params_option(run)
    run.add_argument('--duration', type=float, metavar='S', help='sim seconds to run')
    set_option(run)
    run.add_argument('--speed', type=float, default=10.0, metavar='K',
                     help='real-time factor of the plant (default 10)')
    run.add_argument('--no-observer', action='store_true', help='feed what = 0 to the MPC')
    run.add_argument('--controller', choices=('nmpc', 'lmpc', 'ilos'),
                     help='override mpc.model (nmpc, lmpc) or use the ILOS baseline')
    run.add_argument('--domain-id', type=_domain_id, metavar='ID',
                     help='ROS_DOMAIN_ID (default: $AUV_DOMP_DOMAIN_ID, else derived from the '
                          'process id, 1..100)')
    run.add_argument('--plot', metavar='FILE.png', help='write the e, psi, v, r, N figure')
    run.add_argument('--bag', metavar='DIR', help='record the run to this rosbag2 MCAP bag '
                     'directory (with run_metrics.json beside the file)')
    run.add_argument('--foxglove', type=int, nargs='?', const=8765, metavar='PORT',
                     help='serve the loop live to Foxglove on ws://127.0.0.1:PORT (default '
                     '8765; the Foxglove SDK\'s WebSocket server, no foxglove_bridge)')
    run.add_argument('--json', action='store_true', help='print one JSON object')
    run.set_defaults(func=_cmd_run)

    fox = sub.add_parser('foxglove', help='serve a running loop\'s topics live to Foxglove',
                         description='Bridge the topics of a running loop (auv-domp run, the '
                         'nodes started by hand or a vehicle stack) to Foxglove over the '
                         'Foxglove SDK\'s WebSocket server; Ctrl-C stops it.')
    fox.add_argument('--domain-id', type=_domain_id, metavar='ID',
                     help='ROS_DOMAIN_ID of the loop (default: $ROS_DOMAIN_ID, else 0; '
                     'auv-domp run prints its own)')
    add_foxglove_arguments(fox)
    fox.set_defaults(func=_cmd_foxglove)

    ana = sub.add_parser('analyze', help='metrics, estimate errors and figures of a bag',
                         description='Decode a bag without ROS and compute the metrics of '
                         'simulate, estimate-against-truth errors and solver timing.')
    ana.add_argument('bag', help='bag directory or .mcap file')
    ana.add_argument('--params', metavar='FILE', help='parameters if the bag has none stored')
    ana.add_argument('--plot', metavar='FILE.png',
                     help='write the e, psi, v, r, N figure and FILE_estimates.png')
    ana.add_argument('--json', action='store_true', help='print one JSON object')
    ana.set_defaults(func=_cmd_analyze)

    cmp_ = sub.add_parser('compare', help='overlay two recorded runs',
                          description='Overlay two bags on the paper figure set.')
    cmp_.add_argument('bag_a')
    cmp_.add_argument('bag_b')
    cmp_.add_argument('--params', metavar='FILE', help='parameters if the bags have none')
    cmp_.add_argument('--plot', required=True, metavar='FILE.png', help='figure to write')
    cmp_.add_argument('--json', action='store_true', help='print one JSON object')
    cmp_.set_defaults(func=_cmd_compare)

    idn = sub.add_parser('identify', help='fit the prediction model to a recorded run and '
                         'write a params file for the vehicle',
                         description='Identify the coefficients of the prediction model (damping, '
                         'coupling, Munk coefficient, rudder gain, fin lag) from the odometry '
                         'and commands of a bag, with confidence intervals, validated on '
                         'held-out data; choose mpc.Ts, Np and the observer rate from the '
                         'identified time constants. Record the bag with a zig-zag or PRBS '
                         'manoeuvre (guidance.controller: zigzag | prbs).')
    idn.add_argument('bag', help='bag directory or .mcap file')
    idn.add_argument('--params', metavar='FILE', help='prior parameters (default: the ones '
                     'stored in the bag): the sway mass, with fin commands the yaw inertia, '
                     'the limits and every setting not identified')
    idn.add_argument('--input', choices=('auto', 'fin', 'torque'), default='auto',
                     help='the command the vehicle took: rudder_angle (fin) or rudder_torque; '
                     'auto: plant.input of the stored parameters, else fin when recorded')
    idn.add_argument('--out', metavar='FILE.yaml', help='write the identified params file')
    idn.add_argument('--plot', metavar='FILE.png', help='measured against predicted figure')
    idn.add_argument('--json', action='store_true', help='print one JSON object')
    idn.set_defaults(func=_cmd_identify)

    rec = sub.add_parser('recover', help='rebuild summary and metadata of a killed recording',
                         description='Rewrite a bag whose recorder died: keeps every complete '
                         'chunk, writes summary, embedded metadata and metadata.yaml.')
    rec.add_argument('bag', help='bag directory or .mcap file')
    rec.add_argument('--json', action='store_true', help='print one JSON object')
    rec.set_defaults(func=_cmd_recover)

    rep_ = sub.add_parser('replay', help='republish a bag onto its topics',
                          description='Replay a bag with its recorded timing, in an isolated '
                          'DDS domain unless --domain-id says otherwise.')
    add_replay_arguments(rep_)
    rep_.add_argument('--domain-id', type=_domain_id, metavar='ID',
                      help='ROS_DOMAIN_ID to publish in')
    rep_.set_defaults(func=_cmd_replay)

    swp = sub.add_parser('sweep', help='robustness sweep over randomised scenarios and all '
                         'controllers', description='Run N randomised scenarios (initial pose, '
                         'current, forces, model mismatch, noise) with DO-MPC, MPC without '
                         'observer, DO-LMPC and ILOS in parallel; write a table, CSV, box '
                         'plots and the worst trajectories.')
    params_option(swp)
    swp.add_argument('--n', type=int, default=200, metavar='N',
                     help='number of scenarios (default 200)')
    swp.add_argument('--jobs', type=int, default=os.cpu_count() or 1, metavar='J',
                     help='local worker processes (default: one per core)')
    swp.add_argument('--scheduler', metavar='ADDRESS',
                     help='run on a Dask cluster, for example tcp://10.0.0.5:8786')
    swp.add_argument('--connect-timeout', type=float, default=10.0, metavar='S',
                     help='seconds to wait for the Dask scheduler (default 10)')
    swp.add_argument('--seed', type=int, default=0, help='scenario seed (default 0)')
    swp.add_argument('--duration', type=float, default=500.0, metavar='S',
                     help='simulated seconds per run (default 500)')
    swp.add_argument('--out', default='out/sweep', metavar='DIR',
                     help='output folder (default: out/sweep)')
    swp.add_argument('--no-plots', action='store_true', help='skip the figures')
    swp.add_argument('--json', action='store_true', help='print one JSON object')
    swp.set_defaults(func=_cmd_sweep)

    ben = sub.add_parser('bench', help='solve-time benchmark against CasADi+IPOPT and do-mpc',
                         description='Per-step solve time of the default NMPC, CasADi+IPOPT '
                         'and do-mpc on the identical closed-loop problem, horizon scaling, '
                         'simulation speed and ROS loop latency.')
    params_option(ben)
    ben.add_argument('--quick', action='store_true', help='50 steps, two horizons')
    ben.add_argument('--no-ros', action='store_true', help='skip the ROS latency run')
    ben.add_argument('--json', action='store_true', help='print one JSON object')
    ben.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``auv-domp``; returns the process exit code."""
    args = build_parser().parse_args(argv)
    single_threaded_blas()
    try:
        return args.func(args)
    except (ConfigError, BagError) as err:
        print(f'auv-domp: error: {err}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print('auv-domp: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
