"""Figures of runs: the paper's figure set (e, psi, v, r, N over time), runs overlaid.

Uses matplotlib's Agg backend, so figures are written to files without a display.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

PANELS = (
    ('e', 'cross-track error e [m]'),
    ('psi', 'heading to line psi [rad]'),
    ('v', 'sway velocity v [m/s]'),
    ('r', 'yaw rate r [rad/s]'),
    ('N', 'rudder torque N [N m]'),
)


def _save(fig, path: str | Path, title: str) -> Path:
    """Title, layout, write the PNG (creating its folder) and free the figure."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def commands_the_fin(config) -> bool:
    """Whether a run under ``config`` (a Config) steers by the fin angle (``plant.input:
    fin``, the excitations), so that its figure shows the angle it sent beside the torque."""
    return config.plant.input == 'fin' or config.guidance.controller in ('zigzag', 'prbs')


def plot_runs(runs: Sequence[tuple[str, npt.ArrayLike, npt.ArrayLike, npt.ArrayLike]],
              path: str | Path, title: str = '', N_max: float | None = None,
              fins: Sequence[npt.ArrayLike] | None = None,
              delta_max: float | None = None) -> Path:
    """Overlay runs on the five panels of the paper's figures and write a PNG.

    Parameters
    ----------
    runs : (label, t (n,) s, x (n, 4) [e, psi, v, r], N (n,) N m) for each run.
    path : output file.
    title : figure title.
    N_max : torque limit drawn as dashed lines on the N panel, N m.
    fins : the fin angle each run sent, (n,) rad (a run commanding the fin, not the torque):
        a panel of its own, within +-``delta_max`` (rad) when given.
    """
    extra = 2 if fins is not None else 1
    fig, grid = plt.subplots(len(PANELS) + extra, 1,
                             figsize=(9, 12.5 if fins is None else 14.5))
    # The steady state, which the e axis of the whole run hides (0-80 m against centimetres):
    # the last FINAL_FRACTION of the time, zoomed in a panel of its own below e.
    zoom, axes = grid[1], [grid[0], *grid[2:2 + len(PANELS) - 1]]
    fin_axis = grid[-1] if fins is not None else None
    for ax in axes[1:]:
        ax.sharex(axes[0])
    for k_run, (label, t, x, N) in enumerate(runs):
        t = np.asarray(t)
        columns = np.column_stack((np.asarray(x), np.asarray(N)))
        # A line style per run, so that a run under another (identical for the first minutes
        # with and without observer) still shows.
        style = RUN_STYLES[k_run % len(RUN_STYLES)]
        for k, ax in enumerate(axes):
            ax.plot(t, columns[:, k], label=label, linewidth=1.2, linestyle=style)
        final = t >= t[-1] - FINAL_FRACTION * (t[-1] - t[0]) if t.size else t
        zoom.plot(t[final], columns[final, 0], linewidth=1.2, linestyle=style)
        if fin_axis is not None:
            fin_axis.plot(t, np.asarray(fins[k_run]), linewidth=1.2, linestyle=style)
    zoom.set_ylabel(f'e, last {FINAL_FRACTION:.0%} [m]')
    zoom.grid(True, alpha=0.3)
    for ax, (_, name) in zip(axes, PANELS):
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    if N_max is not None:
        for bound, label in ((N_max, '+-N_max'), (-N_max, None)):
            axes[-1].axhline(bound, color='k', linestyle='--', linewidth=0.8, label=label)
        axes[-1].legend(loc='upper right', fontsize=8)
    axes[0].legend(loc='upper right')
    if fin_axis is not None:
        fin_axis.sharex(axes[0])
        fin_axis.set_ylabel('fin angle sent [rad]')
        fin_axis.grid(True, alpha=0.3)
        if delta_max is not None:
            for bound, label in ((delta_max, '+-delta_max'), (-delta_max, None)):
                fin_axis.axhline(bound, color='k', linestyle='--', linewidth=0.8, label=label)
            fin_axis.legend(loc='upper right', fontsize=8)
        axes = [*axes, fin_axis]
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    zoom.set_xlabel('time [s]', fontsize=8)
    axes[-1].set_xlabel('time [s]')
    return _save(fig, path, title)


RUN_STYLES = ('-', '--', '-.', ':')
"""Line styles of overlaid runs, in order."""

FINAL_FRACTION = 0.2
"""Part of a run, at its end, zoomed in the inset of e, as a fraction of its duration."""


def plot_estimates(t_hat: npt.ArrayLike, w_hat: npt.ArrayLike, t_true: npt.ArrayLike,
                   w_true: npt.ArrayLike, path: str | Path, title: str = '') -> Path:
    """Disturbance estimate against truth, one panel per channel w1..w4; writes a PNG."""
    names = ('w1 current across line [m/s]', 'w2 heading rate [rad/s]',
             'w3 sway force / m22 [m/s^2]', 'w4 yaw moment / m33 [rad/s^2]')
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    w_hat, w_true = np.asarray(w_hat).reshape(-1, 4), np.asarray(w_true).reshape(-1, 4)
    for k, ax in enumerate(axes):
        ax.plot(t_true, w_true[:, k], 'k--', label='truth', linewidth=1.0)
        ax.plot(t_hat, w_hat[:, k], label='estimate', linewidth=1.2)
        ax.set_ylabel(names[k])
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc='upper right')
    axes[-1].set_xlabel('time [s]')
    return _save(fig, path, title)


def plot_route(runs: Sequence[tuple[str, npt.ArrayLike, npt.ArrayLike, npt.ArrayLike]],
               waypoints: npt.ArrayLike, path: str | Path, title: str = '',
               current: tuple[npt.ArrayLike, npt.ArrayLike] | None = None) -> Path:
    """Route runs: the track over the waypoints (world frame, x east, y north, m), the
    cross-track error to the active leg and the torque; writes a PNG.

    Parameters
    ----------
    runs : (label, t (n,) s, pose (n, 3) [X, Y, yaw], e (n,) m, N (n,) N m) for each run.
    waypoints : (k, 2) route waypoints, m.
    current : optional (t (n,) s, (n, 2) world current m/s) drawn as a third panel.
    """
    panels = 3 if current is not None else 2
    fig = plt.figure(figsize=(10, 10))
    grid = fig.add_gridspec(2, panels, height_ratios=(1.6, 1.0))
    ax_map = fig.add_subplot(grid[0, :])
    points = np.asarray(waypoints, dtype=float)
    ax_map.plot(points[:, 0], points[:, 1], 'k--', linewidth=0.9, label='route')
    ax_map.plot(points[:, 0], points[:, 1], 'ko', markersize=4)
    ax_e, ax_N = fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])
    for label, t, pose, e, N in runs:
        pose = np.asarray(pose)
        ax_map.plot(pose[:, 0], pose[:, 1], linewidth=1.2, label=label)
        ax_e.plot(t, e, linewidth=1.0, label=label)
        ax_N.plot(t, N, linewidth=0.8, label=label)
    ax_map.set_aspect('equal')
    ax_map.set_xlabel('x (east) [m]')
    ax_map.set_ylabel('y (north) [m]')
    ax_map.legend(loc='best')
    ax_e.set_ylabel('cross-track error to the active leg e [m]')
    ax_N.set_ylabel('rudder torque N [N m]')
    for ax in (ax_e, ax_N):
        ax.set_xlabel('time [s]')
    if current is not None:
        ax_c = fig.add_subplot(grid[1, 2])
        t_c, c = current
        c = np.asarray(c)
        ax_c.plot(t_c, c[:, 0], label='c_x (east)')
        ax_c.plot(t_c, c[:, 1], label='c_y (north)')
        ax_c.set_xlabel('time [s]')
        ax_c.set_ylabel('sea current [m/s]')
        ax_c.legend(loc='best')
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    return _save(fig, path, title)


VerticalRun = tuple[str, npt.ArrayLike, npt.ArrayLike, npt.ArrayLike, npt.ArrayLike,
                    npt.ArrayLike]
"""(label, t s, depth m, reference m, pitch rad, stern-plane angle rad) of one run."""


def plot_vertical(runs: Sequence[VerticalRun], path: str | Path, title: str = '',
                  theta_max: float | None = None,
                  stern_max: float | None = None,
                  envelope: tuple[float, float] | None = None) -> Path:
    """The vertical plane of runs: depth against its reference (depth down), the pitch and
    the stern-plane angle over time; writes a PNG.

    Parameters
    ----------
    runs : (label, t (n,) s, depth (n,) m, reference (n,) m, pitch (n,) rad, stern (n,) rad)
        for each run.
    theta_max, stern_max : the pitch and stern-plane limits drawn dashed, rad.
    envelope : (min_depth, max_depth) drawn dotted, m.
    """
    fig, (ax_z, ax_p, ax_s) = plt.subplots(3, 1, figsize=(9, 9), sharex=True,
                                           gridspec_kw={'height_ratios': (1.6, 1.0, 1.0)})
    for k, (label, t, depth, reference, pitch, stern) in enumerate(runs):
        if k == 0:
            ax_z.plot(t, reference, 'k--', linewidth=0.9, label='reference')
        ax_z.plot(t, depth, linewidth=1.2, label=label)
        ax_p.plot(t, pitch, linewidth=1.0, label=label)
        ax_s.plot(t, stern, linewidth=0.8, label=label)
    if envelope is not None:
        for bound in envelope:
            ax_z.axhline(bound, color='grey', linestyle=':', linewidth=0.8)
    for ax, bound in ((ax_p, theta_max), (ax_s, stern_max)):
        if bound is not None:
            for b in (-bound, bound):
                ax.axhline(b, color='k', linestyle='--', linewidth=0.8)
    low = min(float(np.min(r[2])) for r in runs)
    high = max(float(np.max(r[2])) for r in runs)
    margin = max(1.0, 0.1 * (high - low))
    ax_z.set_ylim(high + margin, low - margin)  # depth grows downwards
    ax_z.set_ylabel('depth [m] (down)')
    ax_p.set_ylabel('pitch theta [rad] (+ nose down)')
    ax_s.set_ylabel('stern-plane angle [rad]')
    ax_s.set_xlabel('time [s]')
    ax_z.legend(loc='best')
    for ax in (ax_z, ax_p, ax_s):
        ax.grid(True, alpha=0.3)
    return _save(fig, path, title)


def plot_sweep(rows: Sequence[dict], path: str | Path, title: str = '') -> Path:
    """Box plots of a robustness sweep per controller: |e_ss| (log scale), IAE and settling
    time (settled runs only); writes a PNG."""
    controllers = list(dict.fromkeys(row['controller'] for row in rows))
    panels = (('|e_ss| [m]', lambda r: abs(r['e_ss']), True),
              ('IAE [m s]', lambda r: r['iae'], True),
              ('settling time, |e| < 0.5 m [s]', lambda r: r['settling_time'], False))
    fig, axes = plt.subplots(1, len(panels), figsize=(13, 5))
    for ax, (name, value, log) in zip(axes, panels):
        data = [[value(r) for r in rows if r['controller'] == c and value(r) is not None]
                for c in controllers]
        # Two-line labels, so that 'MPC without observer' does not run into its neighbours.
        ax.boxplot([d if d else [np.nan] for d in data],
                   tick_labels=[c.replace(' without ', '\nwithout ') for c in controllers])
        ax.set_ylabel(name)
        if log:
            ax.set_yscale('log')
        ax.tick_params(axis='x', labelsize=9)
        ax.grid(True, alpha=0.3)
    return _save(fig, path, title)


def plot_worst_cases(runs: Sequence[tuple[str, npt.ArrayLike, npt.ArrayLike, npt.ArrayLike]],
                     path: str | Path, title: str = '') -> Path:
    """One panel per controller with its worst run's cross-track error (and torque on a
    second axis); ``runs`` holds (label, t s, e m, N N m)."""
    fig, axes = plt.subplots(len(runs), 1, figsize=(9, 2.6 * len(runs)), sharex=True,
                             squeeze=False)
    for ax, (label, t, e, N) in zip(axes[:, 0], runs):
        ax.plot(t, e, linewidth=1.1, label='e')
        ax.set_ylabel('e [m]')
        ax.set_title(label, fontsize=10)
        ax.grid(True, alpha=0.3)
        twin = ax.twinx()
        twin.plot(t, N, color='tab:orange', linewidth=0.6, alpha=0.7)
        twin.set_ylabel('N [N m]', color='tab:orange')
    axes[-1, 0].set_xlabel('time [s]')
    return _save(fig, path, title)


def plot_vertical_identification(windows: Sequence[dict], path: str | Path,
                                 title: str = '') -> Path:
    """Measured against predicted on held-out data, the vertical plane: each window of
    :func:`auv_domp.vertical_identification.identify_vertical` (``t`` s, ``meas`` and
    ``pred`` (n, 2) [depth m, pitch rad]) as depth and pitch over time, and the depth error
    over the horizon."""
    fig, (depth, pitch, error) = plt.subplots(3, 1, figsize=(9, 10))
    for k, window in enumerate(windows):
        meas, pred, t = np.asarray(window['meas']), np.asarray(window['pred']), window['t']
        label = (('measured', 'predicted (open loop)') if k == 0 else (None, None))
        for ax, column in ((depth, 0), (pitch, 1)):
            ax.plot(t, meas[:, column], color='k', linewidth=1.0, label=label[0])
            ax.plot(t, pred[:, column], color='C1', linestyle='--', linewidth=1.0,
                    label=label[1])
        error.plot(t - t[0], np.abs(pred[:, 0] - meas[:, 0]), color='C0', linewidth=0.8,
                   alpha=0.6)
    depth.set_ylabel('depth [m] (down)')
    depth.invert_yaxis()
    pitch.set_ylabel('pitch [rad] (+ nose down)')
    error.set_xlabel('time into the prediction [s]')
    error.set_ylabel('depth error [m]')
    for ax in (depth, pitch):
        ax.set_xlabel('time [s]')
    for ax in (depth, pitch, error):
        ax.grid(True, alpha=0.3)
    depth.legend(loc='best')
    return _save(fig, path, title)


def plot_identification(windows: Sequence[dict], path: str | Path, title: str = '') -> Path:
    """Measured against predicted on held-out data: each validation window of
    :func:`auv_domp.identification.held_out_errors` (``t`` s, ``meas`` and ``pred`` (n, 3) world
    [X, Y, yaw]) as the track, the heading and the position error over the horizon."""
    fig, (track, heading, error) = plt.subplots(3, 1, figsize=(9, 11))
    for k, window in enumerate(windows):
        meas, pred, t = np.asarray(window['meas']), np.asarray(window['pred']), window['t']
        label = (('measured', 'predicted (open loop)') if k == 0 else (None, None))
        track.plot(meas[:, 0], meas[:, 1], color='k', linewidth=1.0, label=label[0])
        track.plot(pred[:, 0], pred[:, 1], color='C1', linestyle='--', linewidth=1.0,
                   label=label[1])
        heading.plot(t, meas[:, 2], color='k', linewidth=1.0, label=label[0])
        heading.plot(t, pred[:, 2], color='C1', linestyle='--', linewidth=1.0, label=label[1])
        error.plot(t - t[0], np.hypot(*(pred[:, :2] - meas[:, :2]).T), color='C0',
                   linewidth=0.8, alpha=0.6)
    track.set_xlabel('X [m]')
    track.set_ylabel('Y [m]')
    track.set_aspect('equal', adjustable='datalim')
    heading.set_xlabel('time [s]')
    heading.set_ylabel('yaw [rad]')
    error.set_xlabel('time into the prediction [s]')
    error.set_ylabel('position error [m]')
    for ax in (track, heading, error):
        ax.grid(True, alpha=0.3)
    track.legend(loc='best')
    return _save(fig, path, title)
