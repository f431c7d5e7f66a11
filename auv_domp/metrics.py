"""Closed-loop metrics, one definition for simulations and recorded bags.

A trace is sampled at times ``t`` (s) with path-frame states ``x = [e, psi, v, r]`` and the
applied torque ``N`` (N m). :func:`compute_metrics` returns the figures that ``auv-domp
simulate`` prints and that ``analyze`` recomputes from a bag.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Iterator

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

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


BLOCK = 2 ** 18
"""Samples reduced at a time (:func:`trace_reduction`): a trace of any length, in memory or
read back from disk in blocks of this size, gives the same figures to the bit, and one of up
to this many samples (3.6 h at 20 Hz) those of whole-array NumPy."""


def array_blocks(*columns: npt.ArrayLike) -> Callable[[], Iterator[tuple[Array, ...]]]:
    """A source of :data:`BLOCK`-sample blocks of in-memory columns (each (n, ...)): a
    function that starts a new pass over them."""
    arrays = [np.asarray(c, dtype=float) for c in columns]
    n = len(arrays[0])

    def blocks() -> Iterator[tuple[Array, ...]]:
        for start in range(0, n, BLOCK):
            yield tuple(a[start:start + BLOCK] for a in arrays)
    return blocks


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
    N = np.asarray(N, dtype=float)
    limit = np.full(N.shape, float(N_max)) if N_limit is None else np.asarray(N_limit, float)
    return trace_reduction(array_blocks(t, x, N, limit), N_max, solve_times, solver_failures)


def trace_reduction(blocks: Callable[[], Iterator[tuple[Array, ...]]], N_max: float,
                    solve_times: npt.ArrayLike = (), solver_failures: int = 0
                    ) -> dict[str, Any]:
    """:func:`compute_metrics` from a source of blocks ``(t (m,), x (m, 4), N (m,), N_limit
    (m,))`` in time order, :data:`BLOCK` samples each but the last: one pass over the whole
    trace and two more over its last 10 %, a block in memory at a time."""
    n = beyond = violations = non_finite = 0
    largest, max_abs_e, iae = -math.inf, -math.inf, 0.0
    t0 = last_outside_t = None  # the time after the last sample outside the band
    outside_at_end = False
    previous: tuple[float, float] | None = None  # (t, |e|) of the last sample of a block
    for t, x, N, limit in blocks():
        if t0 is None:
            t0 = float(t[0])
        abs_e = np.abs(x[:, 0])
        finite = np.isfinite(N)
        # A NaN must not hide a violation: the maximum is over the finite commands and the
        # non-finite ones are counted.
        if finite.any():
            largest = max(largest, float(np.max(np.abs(N[finite]))))
        non_finite += int(np.sum(~finite))
        beyond += int(np.sum(finite & (np.abs(N) > limit * (1 + 1e-9) + 1e-12)))
        violations += int(np.sum(~(np.abs(N) <= limit * (1 + 1e-9) + 1e-12)))
        max_abs_e = float(np.maximum(max_abs_e, np.max(abs_e)))  # a NaN stays
        if previous is None:
            iae += float(np.trapezoid(abs_e, t))
        else:  # the interval between the blocks with the rest
            iae += float(np.trapezoid(np.concatenate(([previous[1]], abs_e)),
                                      np.concatenate(([previous[0]], t))))
        outside = abs_e >= SETTLING_BAND
        if outside_at_end:  # the previous block ended outside: this one's first sample
            last_outside_t = float(t[0])
        if outside.any():
            k = int(np.flatnonzero(outside)[-1])
            if k + 1 < len(t):
                last_outside_t = float(t[k + 1])
        outside_at_end = bool(outside[-1])
        previous = float(t[-1]), float(abs_e[-1])
        final = x[-1], float(N[-1])
        n += len(t)
    end = previous[0]
    steady = _steady_sums(blocks, t0 + (1.0 - STEADY_FRACTION) * (end - t0))
    x_end, N_end = final
    return {
        'final': {'e': float(x_end[0]), 'psi': float(x_end[1]), 'v': float(x_end[2]),
                  'r': float(x_end[3]), 'N': N_end},
        'e_ss': steady['e_ss'],
        'max_abs_e': max_abs_e,
        'iae': iae,
        'settling_time': (None if outside_at_end
                          else t0 if last_outside_t is None else last_outside_t),
        'max_abs_N': largest if math.isfinite(largest) else float('nan'),
        'N_max': float(N_max),
        'non_finite_N': non_finite,
        'beyond_limit_N': beyond,
        'N_std_ss': steady['N_std_ss'],
        'saturated_ss': steady['saturated_ss'],
        'limit_violations': violations,
        'solve_ms': percentiles_ms(solve_times),
        'solver_failures': int(solver_failures),
        'duration': end - t0,
    }


def _steady_sums(blocks: Callable[[], Iterator[tuple[Array, ...]]], start: float
                 ) -> dict[str, float]:
    """Mean e, standard deviation of N and the share at the limit over the samples at or
    after ``start`` s (as ``np.mean`` and ``np.std`` of one block compute them)."""
    count, saturated, e_sum, N_sum = 0, 0, 0.0, 0.0
    for t, x, N, limit in blocks():
        if t[-1] < start:
            continue
        on = t >= start
        count += int(np.sum(on))
        e_sum += float(np.sum(x[on, 0]))
        N_sum += float(np.sum(N[on]))
        saturated += int(np.sum(np.abs(N[on]) >= SATURATED * limit[on]))
    N_mean = N_sum / count
    spread = 0.0
    for t, _, N, _ in blocks():
        if t[-1] >= start:
            deviation = N[t >= start] - N_mean
            spread += float(np.sum(deviation * deviation))
    return {'e_ss': e_sum / count, 'N_std_ss': math.sqrt(spread / count),
            'saturated_ss': saturated / count}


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
    metrics = vertical_reduction(array_blocks(t, x, depth, pitch, delta, leg))
    metrics['solve_ms'] = percentiles_ms(solve_times)
    return metrics


def vertical_reduction(blocks: Callable[[], Iterator[tuple[Array, ...]]]) -> dict[str, Any]:
    """The figures of :func:`vertical_metrics` but ``solve_ms`` from a source of blocks
    ``(t, x (m, 4), depth, pitch, delta, leg)`` in time order (as :func:`trace_reduction`)."""
    t0 = previous = previous_leg = None
    iae, max_abs_e_z, depth_min, depth_max = 0.0, -math.inf, math.inf, -math.inf
    max_abs_pitch = max_abs_stern = -math.inf
    leg_end_e_z: list[float] = []
    for t, x, depth, pitch, delta, leg in blocks():
        if t0 is None:
            t0 = float(t[0])
        abs_e_z = np.abs(x[:, 0])
        max_abs_e_z = float(np.maximum(max_abs_e_z, np.max(abs_e_z)))  # a NaN stays
        if previous is None:
            iae += float(np.trapezoid(abs_e_z, t)) if len(t) > 1 else 0.0
        else:
            iae += float(np.trapezoid(np.concatenate(([previous[1]], abs_e_z)),
                                      np.concatenate(([previous[0]], t))))
        depth_min = float(np.minimum(depth_min, depth.min()))
        depth_max = float(np.maximum(depth_max, depth.max()))
        max_abs_pitch = float(np.maximum(max_abs_pitch, np.max(np.abs(pitch))))
        max_abs_stern = float(np.maximum(max_abs_stern, np.max(np.abs(delta))))
        if previous_leg is not None and leg[0] != previous_leg:
            leg_end_e_z.append(previous[2])  # the last sample of the previous block's leg
        leg_end_e_z += [float(x[k, 0]) for k in np.flatnonzero(np.diff(leg) != 0)]
        previous, previous_leg = (float(t[-1]), float(abs_e_z[-1]), float(x[-1, 0])), leg[-1]
        final = x[-1]
    leg_end_e_z.append(previous[2])
    start = t0 + (1.0 - STEADY_FRACTION) * (previous[0] - t0)
    count, e_sum, delta_sum = 0, 0.0, 0.0
    for t, x, _, _, delta, _ in blocks():
        if t[-1] >= start:
            on = t >= start
            count += int(np.sum(on))
            e_sum += float(np.sum(x[on, 0]))
            delta_sum += float(np.sum(delta[on]))
    spread = 0.0
    for t, _, _, _, delta, _ in blocks():
        if t[-1] >= start:
            deviation = delta[t >= start] - delta_sum / count
            spread += float(np.sum(deviation * deviation))
    return {
        'final': dict(zip(('e_z', 'theta_r', 'w', 'q'), (float(v) for v in final))),
        'e_z_ss': e_sum / count,
        'max_abs_e_z': max_abs_e_z,
        'iae_z': iae,
        'depth': {'min': depth_min, 'max': depth_max},
        'max_abs_pitch': max_abs_pitch,
        'max_abs_stern': max_abs_stern,
        'stern_std_ss': math.sqrt(spread / count),
        'leg_end_e_z': leg_end_e_z,
    }
