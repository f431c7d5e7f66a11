"""Robustness sweep: randomised scenarios, every controller, in parallel, one table.

Scenario ``i`` of seed ``s`` is drawn from ``numpy.random.default_rng([s, i])`` around the
base params file (its line, vehicle and controller settings):

- initial pose: cross-track offset U(-30, 30) m, heading to the line U(-60, 60) deg;
- current: speed U(0, 0.4) m/s in a direction U(0, 360) deg, model drawn from constant,
  sinusoidal (period U(100, 400) s), Gauss-Markov (tau U(60, 300) s) and spatial field
  (wavelength U(200, 800) m), variation amplitude U(0, 0.1) m/s per axis;
- external sway force U(-30, 30) N and yaw moment U(-3, 3) N m;
- model mismatch: the plant's m, Y_vdot, Y_v and N_r each scaled by U(0.8, 1.2) (the
  controllers keep the nominal model);
- odometry noise: U(0, 1) times [0.2 m, 0.2 m, 0.5 deg, 0.01 m/s, 0.2 deg/s];
- with the vertical plane on in the base file (``vertical.enabled``, docs/vertical.md): a
  vertical current U(-0.15, 0.15) m/s, an external pitch moment U(-3, 3) N m and heave force
  U(-10, 10) N (drawn after the rest, so the horizontal scenarios are those of a 2-D sweep).

Each scenario runs with each controller of :data:`CONTROLLERS`. A run *holds the line* when
the RMS cross-track error over the final 20 % of the run is below :data:`HOLD_RMS`; a run
that does not is classified (:func:`failure_reason`): infeasible (the true mean disturbance
needs more than ``N_max``), marginal authority (less than :data:`MARGIN` left), lost, steady
offset, or not settled. Runs are independent, deterministic
tasks (seeded, no time budget), so any executor gives identical results: a local process
pool by default, or a Dask cluster through ``distributed.Client(address).get_executor()``.
"""

from __future__ import annotations

from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
import csv
import dataclasses
import json
import math
import multiprocessing
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from auv_domp.runtime.blas import single_threaded_blas
from auv_domp.control.guidance import feasibility
from auv_domp.config import Config, flatten, VehicleParams
from auv_domp.plant import lumped_disturbance

CONTROLLERS: dict[str, dict[str, Any]] = {
    'DO-MPC': {'guidance.controller': 'mpc', 'observer.enabled': True,
               'mpc.model': 'nonlinear'},
    'MPC without observer': {'guidance.controller': 'mpc', 'observer.enabled': False,
                             'mpc.model': 'nonlinear'},
    'DO-LMPC': {'guidance.controller': 'mpc', 'observer.enabled': True, 'mpc.model': 'linear'},
    'ILOS': {'guidance.controller': 'ilos', 'observer.enabled': True},
}
"""The compared controllers as parameter overrides of the base configuration."""

HOLD_RMS = 1.0
"""RMS cross-track error over the final 20 % below which a run holds the line, m."""

HOLD_DEPTH_RMS = 0.2
"""RMS vertical cross-track error over the final 20 % below which a run holds the depth
profile, m (with the vertical plane)."""

FINAL_FRACTION = 0.2
"""Final fraction of a run judged for holding the line."""

DIVERGED = 200.0
"""|e| beyond which a run counts as lost, m."""

MARGIN = 2.0
"""Rudder torque left beyond the steady-state need below which a failure is put down to
marginal authority, N m (a fifth of N_max)."""

NOISE_REFERENCE = (0.2, 0.2, math.radians(0.5), 0.01, math.radians(0.2))
"""Odometry noise standard deviations scaled by U(0, 1) per scenario."""

MISMATCHED = ('m', 'Y_vdot', 'Y_v', 'N_r')
"""Plant coefficients scaled by U(0.8, 1.2) per scenario."""


def scenario(base: Config, seed: int, index: int) -> dict[str, Any]:
    """Scenario ``index`` of ``seed``: ``overrides`` (dotted parameters) and ``mismatch``
    (plant coefficient scale factors), plain data that any worker can take."""
    rng = np.random.default_rng([seed, index])
    line = base.line
    angle = math.atan2(line.end[1] - line.start[1], line.end[0] - line.start[0])
    e0, psi0 = rng.uniform(-30.0, 30.0), math.radians(rng.uniform(-60.0, 60.0))
    x0 = line.start[0] - math.sin(angle) * e0
    y0 = line.start[1] + math.cos(angle) * e0
    speed, direction = rng.uniform(0.0, 0.4), rng.uniform(0.0, 2.0 * math.pi)
    model = str(rng.choice(['constant', 'sinusoidal', 'gauss_markov', 'field']))
    overrides = {
        'plant.initial_pose': [x0, y0, angle + psi0],
        'plant.initial_twist': [0.0, 0.0],
        'plant.current': [speed * math.cos(direction), speed * math.sin(direction)],
        'plant.current_model': model,
        'plant.current_amplitude': list(rng.uniform(0.0, 0.1, 2)),
        'plant.current_period': float(rng.uniform(100.0, 400.0)),
        'plant.current_tau': float(rng.uniform(60.0, 300.0)),
        'plant.current_wavelength': float(rng.uniform(200.0, 800.0)),
        'plant.sway_force': float(rng.uniform(-30.0, 30.0)),
        'plant.yaw_moment': float(rng.uniform(-3.0, 3.0)),
        'plant.noise_std': list(rng.uniform(0.0, 1.0) * np.array(NOISE_REFERENCE)),
        'plant.seed': int(index),
    }
    mismatch = {name: float(rng.uniform(0.8, 1.2)) for name in MISMATCHED}
    if base.vertical.enabled:
        overrides.update({'vertical.current': float(rng.uniform(-0.15, 0.15)),
                          'vertical.pitch_moment': float(rng.uniform(-3.0, 3.0)),
                          'vertical.heave_force': float(rng.uniform(-10.0, 10.0))})
    return {'index': index, 'overrides': overrides, 'mismatch': mismatch}


def scenario_config(base: Config, case: dict[str, Any], controller: str,
                    duration: float) -> tuple[Config, VehicleParams]:
    """The controller's configuration and the plant's (mismatched) vehicle for ``case``."""
    values = flatten(base)
    values.update(case['overrides'])
    values.update(CONTROLLERS[controller])
    values['sim.duration'] = duration
    values['mpc.time_budget'] = 0.0  # a wall-clock budget would make results machine-dependent
    config = base.replace(**{k.replace('.', '__'): v for k, v in values.items()})
    vehicle = dataclasses.replace(config.vehicle, **{
        name: getattr(config.vehicle, name) * scale for name, scale in case['mismatch'].items()})
    return config, vehicle


def authority(N_ss: float, N_max: float) -> str:
    """What a scenario leaves the rudder: 'infeasible' (holding the line needs more than
    ``N_max``, N m, or no heading holds it: ``N_ss`` nan), 'marginal' (less than
    :data:`MARGIN` left over the steady need ``N_ss``) or 'enough'."""
    if not math.isfinite(N_ss) or abs(N_ss) > N_max:
        return 'infeasible'
    return 'marginal' if N_max - abs(N_ss) < MARGIN else 'enough'


def failure_reason(held: bool, max_abs_e: float, rms_final: float, e_final_mean: float,
                   N_ss: float, N_max: float) -> str:
    """Why a run did not hold the line ('' when it did). ``N_ss`` is the torque that holds the
    line in the scenario's true mean disturbance (nan: no heading holds it). The text before
    the first ':' is the category the table counts."""
    if held:
        return ''
    kind = authority(N_ss, N_max)
    if kind == 'infeasible' and not math.isfinite(N_ss):
        return 'infeasible: the current across the line is faster than the vehicle'
    if kind == 'infeasible':
        return (f'infeasible: holding the line needs {abs(N_ss):.1f} N m, N_max is '
                f'{N_max:.1f} N m')
    if kind == 'marginal':
        return (f'marginal authority: holding the line needs {abs(N_ss):.1f} of '
                f'{N_max:.1f} N m, too little is left to turn')
    if not math.isfinite(max_abs_e) or max_abs_e > DIVERGED:
        return f'lost the line: e beyond {DIVERGED:.0f} m'
    if abs(e_final_mean) > 0.7 * rms_final:
        return 'steady offset'
    return 'not settled: oscillating or still converging'


def simulate_case(base: Config, case: dict[str, Any], controller: str, duration: float):
    """The simulated run of ``case`` with ``controller``: (config, plant vehicle, SimResult)."""
    from auv_domp.simulator import simulate

    config, vehicle = scenario_config(base, case, controller, duration)
    return config, vehicle, simulate(config, plant_vehicle=vehicle)


def run_case(task: tuple[dict, dict, str, float]) -> dict[str, Any]:
    """One run: ``(base config as flat values, scenario, controller, duration)`` to a row of
    figures. A module-level function, so process pools and Dask can ship it."""
    from auv_domp.config import config_from_flat

    base_values, case, controller, duration = task
    config, vehicle, result = simulate_case(config_from_flat(base_values), case, controller,
                                            duration)
    metrics = result.metrics()
    e = result.x[:, 0]
    final = result.t >= result.t[-1] * (1.0 - FINAL_FRACTION)
    rms_final = float(np.sqrt(np.mean(e[final] ** 2)))
    truth = dataclasses.replace(config, vehicle=vehicle)
    verdict = feasibility(lumped_disturbance(truth, result.route.legs[0]), vehicle)
    held = bool(np.isfinite(rms_final) and rms_final < HOLD_RMS)
    row = {
        'scenario': case['index'], 'controller': controller, 'held': held,
        'reason': failure_reason(held, metrics['max_abs_e'], rms_final,
                                 float(np.mean(e[final])), verdict.N_ss, verdict.N_max),
        'e_ss': metrics['e_ss'], 'rms_final': rms_final, 'iae': metrics['iae'],
        'max_abs_e': metrics['max_abs_e'], 'settling_time': metrics['settling_time'],
        'max_abs_N': metrics['max_abs_N'], 'N_ss_true': verdict.N_ss,
        'N_max_true': verdict.N_max,
        'monitor_infeasible_steps': metrics['infeasible_steps'],
        'fallbacks': metrics['solver_failures'],
        'current_model': case['overrides']['plant.current_model'],
        'current_speed': float(np.hypot(*case['overrides']['plant.current'])),
        'sway_force': case['overrides']['plant.sway_force'],
    }
    if result.vertical is not None:
        row.update(_vertical_row(result, final, case['overrides']))
    return row


def _vertical_row(result, final: np.ndarray, overrides: dict[str, Any]) -> dict[str, Any]:
    """The vertical plane's figures of a run: whether it held the depth profile (RMS ``e_z``
    over the final part below :data:`HOLD_DEPTH_RMS`), its steady error and extremes, and the
    drawn vertical disturbances."""
    vertical = result.metrics()['vertical']
    e_z = result.vertical.x[:, 0]  # at the samples of result.t
    rms_z = float(np.sqrt(np.mean(e_z[final] ** 2)))
    return {'held_depth': bool(np.isfinite(rms_z) and rms_z < HOLD_DEPTH_RMS),
            'rms_final_z': rms_z, 'e_z_ss': vertical['e_z_ss'],
            'max_abs_e_z': vertical['max_abs_e_z'], 'max_abs_pitch': vertical['max_abs_pitch'],
            'max_abs_stern': vertical['max_abs_stern'],
            'vertical_current': overrides['vertical.current'],
            'pitch_moment': overrides['vertical.pitch_moment'],
            'heave_force': overrides['vertical.heave_force']}


def tasks(base: Config, n: int, seed: int, duration: float,
          controllers: tuple[str, ...] = tuple(CONTROLLERS)) -> Iterator[tuple]:
    """Every (base, scenario, controller, duration) task of a sweep, in a fixed order."""
    values = flatten(base)
    for index in range(n):
        case = scenario(base, seed, index)
        for controller in controllers:
            yield values, case, controller, duration


def local_executor(jobs: int) -> Executor:
    """A process pool of ``jobs`` workers started fresh (spawn: no state forked from the
    parent's CasADi or threads)."""
    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context('spawn'),
                               initializer=single_threaded_blas)


def run_sweep(base: Config, n: int, seed: int, duration: float, executor: Executor,
              progress: Callable[[int, int], None] | None = None,
              controllers: tuple[str, ...] = tuple(CONTROLLERS)) -> list[dict[str, Any]]:
    """Run every task on ``executor``; rows sorted by (scenario, controller order).

    ``progress(done, total)`` is called as runs finish.
    """
    work = list(tasks(base, n, seed, duration, controllers))
    futures = {executor.submit(run_case, task): k for k, task in enumerate(work)}
    rows: list[dict[str, Any] | None] = [None] * len(work)
    for done, future in enumerate(as_completed(futures), start=1):
        rows[futures[future]] = future.result()
        if progress is not None:
            progress(done, len(work))
    return [row for row in rows if row is not None]


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per controller: runs, success rate, |e_ss|, IAE and settling-time distributions
    (median, p90, max), and failure counts by reason."""
    summary = []
    for controller in dict.fromkeys(row['controller'] for row in rows):
        mine = [row for row in rows if row['controller'] == controller]
        settled = [row['settling_time'] for row in mine if row['settling_time'] is not None]
        reasons: dict[str, int] = {}
        for row in mine:
            if row['reason']:
                key = row['reason'].split(':')[0]
                reasons[key] = reasons.get(key, 0) + 1
        summary.append({
            'controller': controller, 'runs': len(mine),
            'success_rate': sum(row['held'] for row in mine) / len(mine),
            'abs_e_ss': _spread([abs(row['e_ss']) for row in mine]),
            'iae': _spread([row['iae'] for row in mine]),
            'settling_time': _spread(settled), 'settled': len(settled),
            'failures': reasons,
        })
        if 'held_depth' in mine[0]:
            summary[-1].update({
                'depth_success_rate': sum(row['held_depth'] for row in mine) / len(mine),
                'abs_e_z_ss': _spread([abs(row['e_z_ss']) for row in mine]),
                'max_abs_pitch': _spread([row['max_abs_pitch'] for row in mine])})
    return summary


def _spread(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {'median': None, 'p90': None, 'max': None}
    array = np.asarray(values, dtype=float)
    return {'median': float(np.median(array)), 'p90': float(np.percentile(array, 90)),
            'max': float(np.max(array))}


def markdown_table(summary: list[dict[str, Any]]) -> str:
    """The summary as a Markdown table (the sweep table of docs/routes.md)."""
    def f(value: float | None, digits: int) -> str:
        return 'n/a' if value is None else f'{value:.{digits}f}'

    vertical = bool(summary) and 'depth_success_rate' in summary[0]
    lines = ['| controller | runs | held the line | \\|e_ss\\| median / p90 [m] | '
             'IAE median / p90 [m s] | settling median / p90 [s] (settled) | failures |'
             + (' held the depth | \\|e_z_ss\\| median / p90 [m] | max \\|pitch\\| p90 '
                '[rad] |' if vertical else ''),
             '|---|---|---|---|---|---|---|' + ('---|---|---|' if vertical else '')]
    for s in summary:
        failures = ', '.join(f'{reason} {count}' for reason, count in sorted(
            s['failures'].items(), key=lambda item: -item[1])) or 'none'
        line = (
            f'| {s["controller"]} | {s["runs"]} | {100 * s["success_rate"]:.1f} % | '
            f'{f(s["abs_e_ss"]["median"], 3)} / {f(s["abs_e_ss"]["p90"], 3)} | '
            f'{f(s["iae"]["median"], 0)} / {f(s["iae"]["p90"], 0)} | '
            f'{f(s["settling_time"]["median"], 0)} / {f(s["settling_time"]["p90"], 0)} '
            f'({s["settled"]}) | {failures} |')
        if vertical:
            line += (f' {100 * s["depth_success_rate"]:.1f} % | '
                     f'{f(s["abs_e_z_ss"]["median"], 3)} / {f(s["abs_e_z_ss"]["p90"], 3)} | '
                     f'{f(s["max_abs_pitch"]["p90"], 3)} |')
        lines.append(line)
    return '\n'.join(lines)


def write_outputs(rows: list[dict[str, Any]], summary: list[dict[str, Any]], out: Path,
                  meta: dict[str, Any]) -> dict[str, str]:
    """Write results.csv, summary.json and table.md into ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / 'results.csv', 'w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / 'summary.json').write_text(json.dumps({**meta, 'summary': summary}, indent=2))
    (out / 'table.md').write_text(markdown_table(summary) + '\n')
    return {name: str(out / name) for name in ('results.csv', 'summary.json', 'table.md')}
