"""``auv-domp identify``: the prediction model fitted to a recorded excitation, validated on
held-out data, and written as the vehicle's params file."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys

from auv_domp.cli import options
from auv_domp.config import ConfigError
from auv_domp import exciting_part
from auv_domp.recording.replay_options import number


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``identify`` subcommand."""
    p = sub.add_parser('identify', help='fit the prediction model to a recorded run and '
                       'write a params file for the vehicle',
                       description='Identify the coefficients of the prediction model (damping, '
                       'coupling, Munk coefficient, rudder gain, fin lag) from the odometry '
                       'and commands of a bag, with confidence intervals, validated on '
                       'held-out data; choose mpc.Ts, Np and the observer rate from the '
                       'identified time constants. Record the bag with a zig-zag or PRBS '
                       'manoeuvre (guidance.controller: zigzag | prbs); with --plane vertical the '
                       'vertical-plane coefficients (heave and pitch damping, couplings, '
                       'restoring moment, stern-plane gain and lag) from a vertical zig-zag '
                       '(vertical.controller: zigzag), and vertical.R for them.')
    p.add_argument('bag', help='bag directory or .mcap file')
    options.add_params(p, 'prior parameters (default: the ones stored in the bag): the sway '
                       'mass, with fin commands the yaw inertia, the limits and every setting '
                       'not identified')
    p.add_argument('--plane', choices=('auto', 'horizontal', 'vertical'), default='auto',
                   help='the plane to identify; auto: vertical when the stored parameters '
                   'fly the vertical zig-zag and no horizontal excitation, else horizontal')
    p.add_argument('--input', choices=('auto', 'fin', 'torque'), default='auto',
                   help='the command the vehicle took: rudder_angle (fin) or rudder_torque; '
                   'auto: plant.input of the stored parameters, else fin when recorded')
    p.add_argument('--allow-limit-increase', action='store_true',
                   help='write an actuator limit (vehicle.delta_max or torque_limit) the '
                   'recording shows above the prior\'s (default: never above it)')
    p.add_argument('--force', action='store_true',
                   help='write the file even when the held-out prediction is too far off')
    p.add_argument('--start', type=number(float, 0.0, False), default=0.0, metavar='S',
                   help='identify from S seconds after the first odometry sample (default 0)')
    p.add_argument('--duration', type=number(float, 0.0, True), metavar='S',
                   help='identify from S seconds of the recording (default: to its end); '
                   'only that part is kept in memory, so a part of a long mission\'s bag '
                   'takes the memory of that part. Without --start and --duration, a '
                   f'recording of more than {exciting_part.MAX_SAMPLES} odometry samples and '
                   'commands is identified on its most exciting part of that many (where the '
                   'commands move most)')
    p.add_argument('--out', metavar='FILE.yaml', help='write the identified params file')
    p.add_argument('--plot', metavar='FILE.png', help='measured against predicted figure')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Identify, write the file and the figure, and print the coefficients."""
    if _plane(args) == 'vertical':
        return _run_vertical(args)
    from auv_domp.analysis import read_recording
    from auv_domp.identification import identify, write_params
    from auv_domp.plots import plot_identification

    with options.bag_progress(args, f'reading {Path(args.bag).name}') as progress:
        recording, prior = read_recording(args.bag, options.bag_config(args), args.input,
                                          progress, _span(args))
    _say_part(recording)
    result, summary = _fitted(args, lambda: identify(recording, prior,
                                                     args.allow_limit_increase))
    _add_part(recording, summary)
    if args.out:
        summary['params_file'] = str(write_params(result, args.out, args.bag))
    if args.plot:
        summary['plot'] = str(plot_identification(
            result.traces['windows'], args.plot, f'{args.bag}: identified model against '
            'held-out data'))
    return options.emit(args, summary, lambda: _show(args, recording, result, summary))


def _fitted(args: argparse.Namespace, fit):
    """The result of ``fit()`` and its JSON summary: a fit that fails is one line (exit 2),
    its warnings go to stderr, and a result its own checks refuse is not written without
    ``--force``."""
    from auv_domp.identification import IdentificationError

    try:
        result = fit()
    except IdentificationError as err:
        raise ConfigError(f'{args.bag}: {err}') from None
    for warning in result.warnings:
        print(f'auv-domp identify: warning: {warning}', file=sys.stderr)
    refusal = result.refusal()
    if args.out and refusal and not args.force:
        raise ConfigError(f'{args.bag}: {refusal}')
    return result, result.summary()


def _say_part(recording) -> None:
    """A warning on stderr when a recording too long to keep whole gave only its most
    exciting part."""
    if recording.part is not None:
        start, duration = recording.part
        print(f'auv-domp identify: warning: the recording holds more than '
              f'{exciting_part.MAX_SAMPLES} odometry samples and commands, more than '
              'identification keeps in memory; identifying its most exciting part: '
              f'{duration:g} s from {start:g} s after the first odometry sample (--start and '
              '--duration choose another)', file=sys.stderr)


def _add_part(recording, summary: dict) -> None:
    if recording.part is not None:
        summary['part'] = {'start_s': recording.part[0], 'duration_s': recording.part[1]}


def _plane(args: argparse.Namespace) -> str:
    if args.plane != 'auto':
        return args.plane
    from auv_domp.analysis import read_run_config

    config = read_run_config(args.bag, options.bag_config(args))
    vertical = config.vertical.enabled and config.vertical.controller == 'zigzag'
    excited = config.guidance.controller in ('zigzag', 'prbs')
    return 'vertical' if vertical and not excited else 'horizontal'


def _span(args: argparse.Namespace) -> tuple[float, float] | None:
    """The part of the recording asked for (start, duration), s; None: all of it."""
    if args.start == 0.0 and args.duration is None:
        return None
    return args.start, math.inf if args.duration is None else args.duration


def _run_vertical(args: argparse.Namespace) -> int:
    from auv_domp.analysis import read_vertical_recording
    from auv_domp.vertical_identification import identify_vertical, write_vertical_params

    with options.bag_progress(args, f'reading {Path(args.bag).name}') as progress:
        recording, prior = read_vertical_recording(args.bag, options.bag_config(args),
                                                   args.input, progress, _span(args))
    _say_part(recording)
    result, summary = _fitted(args, lambda: identify_vertical(recording, prior))
    _add_part(recording, summary)
    if args.out:
        summary['params_file'] = str(write_vertical_params(result, args.out, args.bag))
    if args.plot:
        from auv_domp.plots import plot_vertical_identification

        summary['plot'] = str(plot_vertical_identification(
            result.windows, args.plot, f'{args.bag}: identified vertical model against '
            'held-out data'))
    return options.emit(args, summary, lambda: _show_vertical(args, recording, result, summary))


def _show_vertical(args: argparse.Namespace, recording, result, summary: dict) -> None:
    print(f'auv-domp identify --plane vertical: {args.bag} ({recording.kind} commands, '
          f'{recording.t.size} odometry samples)')
    for name, c in result.coefficients.items():
        source = '(prior: not identifiable from this data)' if c.prior else f'+- {c.ci:.3g}'
        print(f'  {name:<24} {c.value:>12.5g} {source:<14} {c.unit}')
    print(f'  {"stern time constant":<24} {result.stern_time_constant:>12.3g} s')
    for k, d in enumerate(result.disturbances):
        print(f'  segment {k}: vertical current {d["current"]:+.3f} m/s, w3 {d["w3"]:+.3g} '
              f'm/s^2, w4 {d["w4"]:+.3g} rad/s^2')
    val = result.validation
    print(f'  held-out prediction over {val["horizon_s"]:g} s ({val["windows"]} windows): '
          f'depth {val["depth_m"]["median"]:.4f} m median, {val["depth_m"]["p95"]:.4f} m p95; '
          f'pitch {val["pitch_rad"]["median"]:.4f} rad median, {val["pitch_rad"]["p95"]:.4f} '
          'rad p95')
    for reason in result.reasons:
        print(f'  {reason}')
    for key in ('params_file', 'plot'):
        if key in summary:
            print(f'  {key.replace("_", " ")} written: {summary[key]}')


def _show(args: argparse.Namespace, recording, result, summary: dict) -> None:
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
    if fit.get('damping_correlation') is not None:
        rho = fit['damping_correlation']
        print(f'  linear and quadratic yaw damping correlated {rho:+.2f}'
              + (': the data hardly tell them apart (their sum at the recorded turn rate is '
                 'what they fix)' if abs(rho) > 0.9 else ''))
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
