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


def plot_runs(runs: Sequence[tuple[str, npt.ArrayLike, npt.ArrayLike, npt.ArrayLike]],
              path: str | Path, title: str = '', N_max: float | None = None) -> Path:
    """Overlay runs on the five panels of the paper's figures and write a PNG.

    Parameters
    ----------
    runs : (label, t (n,) s, x (n, 4) [e, psi, v, r], N (n,) N m) for each run.
    path : output file.
    title : figure title.
    N_max : torque limit drawn as dashed lines on the N panel, N m.
    """
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(9, 11), sharex=True)
    for label, t, x, N in runs:
        columns = np.column_stack((np.asarray(x), np.asarray(N)))
        for k, ax in enumerate(axes):
            ax.plot(t, columns[:, k], label=label, linewidth=1.2)
    for ax, (_, name) in zip(axes, PANELS):
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    if N_max is not None:
        for bound in (-N_max, N_max):
            axes[-1].axhline(bound, color='k', linestyle='--', linewidth=0.8)
    axes[0].legend(loc='upper right')
    axes[-1].set_xlabel('time [s]')
    return _save(fig, path, title)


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
