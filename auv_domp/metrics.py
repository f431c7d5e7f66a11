"""Closed-loop metrics, one definition for simulations and recorded bags.

A trace is sampled at times ``t`` (s) with path-frame states ``x = [e, psi, v, r]`` and the
applied torque ``N`` (N m). :func:`compute_metrics` returns the figures that ``auv-domp
simulate`` prints and that ``analyze`` recomputes from a bag.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

SETTLING_BAND = 0.5
"""|e| band that defines the settling time, m."""

STEADY_FRACTION = 0.1
"""Final fraction of the run averaged for the steady-state error."""

SATURATED = 0.99
"""A torque at or beyond this fraction of its limit counts as saturated."""


def percentiles_ms(seconds: npt.ArrayLike) -> dict[str, float | None]:
    """Median, p90, p99 and max of durations given in seconds, in milliseconds."""
    values = np.asarray(seconds, dtype=float) * 1e3
    if values.size == 0:
        return {'median': None, 'p90': None, 'p99': None, 'max': None}
    return {'median': float(np.median(values)), 'p90': float(np.percentile(values, 90)),
            'p99': float(np.percentile(values, 99)), 'max': float(np.max(values))}


def settling_time(t: npt.ArrayLike, e: npt.ArrayLike, band: float = SETTLING_BAND
                  ) -> float | None:
    """First time after which ``|e|`` stays below ``band``, s; None if it never does."""
    t, outside = np.asarray(t), np.abs(np.asarray(e)) >= band
    if outside[-1]:
        return None
    if not outside.any():
        return float(t[0])
    return float(t[np.flatnonzero(outside)[-1] + 1])


def compute_metrics(t: npt.ArrayLike, x: npt.ArrayLike, N: npt.ArrayLike, N_max: float,
                    solve_times: npt.ArrayLike = (), solver_failures: int = 0,
                    N_limit: npt.ArrayLike | None = None) -> dict[str, Any]:
    """Metrics of one run.

    Parameters
    ----------
    t : (n,) sample times, s.
    x : (n, 4) states [e, psi, v, r].
    N : (n,) applied torque, N m.
    N_max : torque limit, N m.
    solve_times : per-step solver wall times, s.
    solver_failures : number of steps that fell back.
    N_limit : (n,) the torque limit at each sample when it changes with the speed, N m;
        default ``N_max`` throughout.

    Returns
    -------
    dict with ``final`` (e, psi, v, r, N), ``e_ss`` (mean e over the last 10 %, m),
    ``max_abs_e`` (m), ``iae`` (integral of |e|, m s), ``settling_time`` (s or None),
    ``max_abs_N`` (the largest finite command), ``N_max`` (N m), ``non_finite_N`` and
    ``beyond_limit_N`` (samples whose command was NaN or infinite, or finite beyond the
    limit), ``N_std_ss`` (torque standard deviation over the last
    10 %, N m: rudder activity), ``saturated_ss`` (share of the last 10 % at the limit),
    ``limit_violations`` (samples beyond the limit, or non-finite), ``solve_ms`` (median, p90,
    p99, max), ``solver_failures`` and ``duration`` (s).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    N = np.asarray(N, dtype=float)
    limit = np.full(N.shape, float(N_max)) if N_limit is None else np.asarray(N_limit, float)
    finite = np.isfinite(N)
    # A NaN must not hide a violation: the maximum is over the finite commands and the
    # non-finite ones are counted.
    largest = float(np.max(np.abs(N[finite]))) if finite.any() else float('nan')
    beyond = int(np.sum(finite & (np.abs(N) > limit * (1 + 1e-9) + 1e-12)))
    e = x[:, 0]
    steady = t >= t[0] + (1.0 - STEADY_FRACTION) * (t[-1] - t[0])
    return {
        'final': {'e': float(e[-1]), 'psi': float(x[-1, 1]), 'v': float(x[-1, 2]),
                  'r': float(x[-1, 3]), 'N': float(N[-1])},
        'e_ss': float(np.mean(e[steady])),
        'max_abs_e': float(np.max(np.abs(e))),
        'iae': float(np.trapezoid(np.abs(e), t)),
        'settling_time': settling_time(t, e),
        'max_abs_N': largest,
        'N_max': float(N_max),
        'non_finite_N': int(np.sum(~finite)),
        'beyond_limit_N': beyond,
        'N_std_ss': float(np.std(N[steady])),
        'saturated_ss': float(np.mean(np.abs(N[steady]) >= SATURATED * limit[steady])),
        'limit_violations': int(np.sum(~(np.abs(N) <= limit * (1 + 1e-9) + 1e-12))),
        'solve_ms': percentiles_ms(solve_times),
        'solver_failures': int(solver_failures),
        'duration': float(t[-1] - t[0]),
    }


def leg_metrics(t: npt.ArrayLike, e: npt.ArrayLike, leg: npt.ArrayLike) -> list[dict[str, Any]]:
    """Per-leg figures of a route run: for each leg entered, ``leg``, ``start`` and ``end``
    (s), ``max_abs_e`` (m, the whole leg, turn included) and ``rms_e`` (m, the second half
    of the time on the leg, where the turn is over)."""
    t, e, leg = np.asarray(t, dtype=float), np.asarray(e, dtype=float), np.asarray(leg)
    rows = []
    for index in np.unique(leg):
        on = np.flatnonzero(leg == index)
        second = on[len(on) // 2:]
        rows.append({'leg': int(index), 'start': float(t[on[0]]), 'end': float(t[on[-1]]),
                     'max_abs_e': float(np.max(np.abs(e[on]))),
                     'rms_e': float(np.sqrt(np.mean(e[second] ** 2)))})
    return rows


def line_end_samples(route, leg: npt.ArrayLike, pose: npt.ArrayLike, horizon: float
                     ) -> list[int]:
    """Indices of the samples where each survey line of a route (the even legs; the odd ones
    join them) ends: where the next leg enters the MPC's horizon, ``horizon`` m before the
    line's end waypoint (past it the MPC starts the turn on purpose). ``leg`` (n,) is the
    active leg per sample, ``pose`` (n, >= 2) the world position, m. Lines the run did not
    reach the end of are left out."""
    leg, pose = np.asarray(leg), np.asarray(pose, dtype=float)
    ends = []
    for index in range(0, len(route.legs), 2):
        line = route.legs[index]
        samples = np.flatnonzero(leg == index)
        if samples.size == 0:
            break
        along = np.array([line.along_track(*pose[k, :2]) for k in samples])
        end = route.leg_length(index) - horizon
        if along.max() < end:  # the run ended before the line's end
            break
        ends.append(int(samples[np.argmin(np.abs(along - end))]))
    return ends


def format_table(metrics: dict[str, Any], title: str = '') -> str:
    """The metrics as an aligned text table for the terminal."""
    rows = table_rows(metrics)
    width = max(len(name) for name, _, _ in rows)
    lines = [title] if title else []
    lines += [f'  {name:<{width}}  {value:>22} {unit}' for name, value, unit in rows]
    return '\n'.join(lines)


def compare_table(runs: dict[str, dict[str, Any]]) -> str:
    """The metrics of several runs (name to metrics) side by side, one row per figure with
    its unit: the rows of :func:`format_table`, the vertical plane's where every run has it."""
    tables = [table_rows(metrics) for metrics in runs.values()]
    names = [name for name, _, _ in tables[0]
             if all(any(row[0] == name for row in table) for table in tables)]
    cells = [{name: (value, unit) for name, value, unit in table} for table in tables]
    width = max(len(name) for name in names)
    columns = [2 + max([len(run)] + [len(cell[name][0]) for name in names])
               for run, cell in zip(runs, cells)]
    lines = [f'  {"":<{width}}' + ''.join(f'{run:>{c}}' for run, c in zip(runs, columns))]
    for name in names:
        lines.append(f'  {name:<{width}}' + ''.join(f'{cell[name][0]:>{c}}' for cell, c in
                                                    zip(cells, columns))
                     + f' {cells[0][name][1]}')
    return '\n'.join(lines)


def table_rows(metrics: dict[str, Any]) -> list[tuple[str, str, str]]:
    """The metrics as (name, formatted value, unit) rows: fixed decimals per figure, 'not
    settled' for a run that never settled."""
    final, solve = metrics['final'], metrics['solve_ms']
    settle = metrics['settling_time']

    def ms(value: float | None) -> str:
        return 'n/a' if value is None else f'{value:.3f}'

    rows = [
        ('final e', f'{final["e"]:.4f}', 'm'),
        ('final psi', f'{final["psi"]:.4f}', 'rad'),
        ('final v', f'{final["v"]:.4f}', 'm/s'),
        ('final r', f'{final["r"]:.5f}', 'rad/s'),
        ('final N', f'{final["N"]:.3f}', 'N m'),
        ('e_ss (last 10 %)', f'{metrics["e_ss"]:.4f}', 'm'),
        ('max |e|', f'{metrics["max_abs_e"]:.3f}', 'm'),
        ('IAE', f'{metrics["iae"]:.1f}', 'm s'),
        ('settling time (|e| < 0.5 m)', 'not settled' if settle is None else f'{settle:.1f}',
         '' if settle is None else 's'),
        ('max |N| / N_max', f'{metrics["max_abs_N"]:.3f} / {metrics["N_max"]:.3f}', 'N m'),
        ('commands non-finite / beyond N_max', f'{metrics.get("non_finite_N", 0)} / '
                                               f'{metrics.get("beyond_limit_N", 0)}', ''),
        ('N std / saturated (last 10 %)', f'{metrics["N_std_ss"]:.3f} / '
                                          f'{100 * metrics["saturated_ss"]:.0f} %', 'N m'),
        ('solve median / p99 / max', f'{ms(solve["median"])} / {ms(solve["p99"])} / '
                                     f'{ms(solve["max"])}', 'ms'),
        ('solver failures', str(metrics['solver_failures']), ''),
    ]
    if 'infeasible_steps' in metrics:
        rows.append(('steps the line could not be held', str(metrics['infeasible_steps']), ''))
    vertical = metrics.get('vertical')
    if vertical:
        depth, solve_z = vertical['depth'], vertical['solve_ms']
        rows += [
            ('vertical: final e_z', f'{vertical["final"]["e_z"]:.4f}', 'm'),
            ('vertical: e_z_ss (last 10 %)', f'{vertical["e_z_ss"]:.4f}', 'm'),
            ('vertical: max |e_z|', f'{vertical["max_abs_e_z"]:.3f}', 'm'),
            ('vertical: depth min / max', f'{depth["min"]:.2f} / {depth["max"]:.2f}', 'm'),
            ('vertical: max |pitch| / |stern|', f'{vertical["max_abs_pitch"]:.3f} / '
                                                f'{vertical["max_abs_stern"]:.3f}', 'rad'),
            ('vertical: solve median / max', f'{ms(solve_z["median"])} / '
                                             f'{ms(solve_z["max"])}', 'ms'),
            ('vertical: solver failures', str(vertical.get('solver_failures', 0)), ''),
        ]
    return rows


def vertical_metrics(t: npt.ArrayLike, x: npt.ArrayLike, depth: npt.ArrayLike,
                     pitch: npt.ArrayLike, delta: npt.ArrayLike, leg: npt.ArrayLike,
                     solve_times: npt.ArrayLike = ()) -> dict[str, Any]:
    """Metrics of the vertical plane of one run.

    Parameters
    ----------
    t : (n,) sample times, s; x : (n, 4) vertical path states [e_z, theta_r, w, q].
    depth : (n,) depth, m; pitch : (n,) pitch, rad; delta : (n,) stern-plane angle, rad.
    leg : (n,) active leg index; solve_times : per-step solver wall times, s.

    Returns
    -------
    dict with ``final`` (e_z m, theta_r rad, w m/s, q rad/s), ``e_z_ss`` (mean over the last
    10 %, m), ``max_abs_e_z`` (m), ``iae_z`` (m s), ``depth`` (min, max, m), ``max_abs_pitch``
    (rad), ``max_abs_stern`` (rad), ``stern_std_ss`` (rad: stern-plane activity),
    ``leg_end_e_z`` (e_z at the last sample of each leg, m) and ``solve_ms``.
    """
    t, x, leg = np.asarray(t, float), np.asarray(x, float), np.asarray(leg)
    depth, pitch, delta = (np.asarray(a, float) for a in (depth, pitch, delta))
    tail = t >= t[0] + (1.0 - STEADY_FRACTION) * (t[-1] - t[0])
    ends = np.flatnonzero(np.diff(leg) != 0).tolist() + [len(leg) - 1]
    return {
        'final': dict(zip(('e_z', 'theta_r', 'w', 'q'), (float(v) for v in x[-1]))),
        'e_z_ss': float(np.mean(x[tail, 0])),
        'max_abs_e_z': float(np.max(np.abs(x[:, 0]))),
        'iae_z': float(np.trapezoid(np.abs(x[:, 0]), t)) if len(t) > 1 else 0.0,
        'depth': {'min': float(depth.min()), 'max': float(depth.max())},
        'max_abs_pitch': float(np.max(np.abs(pitch))),
        'max_abs_stern': float(np.max(np.abs(delta))),
        'stern_std_ss': float(np.std(delta[tail])),
        'leg_end_e_z': [float(x[k, 0]) for k in ends],
        'solve_ms': percentiles_ms(solve_times),
    }
