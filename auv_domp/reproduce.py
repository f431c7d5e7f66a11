"""The paper's experiments: run A (with and without observer) and run B (NMPC and LMPC).

:func:`reproduce` runs them from one params file, writes the figures and a markdown table of
the steady-state values beside the values the paper reports (spec 'Experiments to reproduce').
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from auv_domp.metrics import compute_metrics
from auv_domp.config import Config
from auv_domp.plots import plot_runs
from auv_domp.simulator import simulate, SimResult

PAPER_STEADY_STATE = {'psi': -0.08, 'v': 0.1, 'r': 0.0, 'abs_N': 8.7}
"""Steady state the paper reports for w = [0.1, 0, 0.4, 0] (spec 'Experiments')."""

PAPER_OFFSET_WITHOUT_OBSERVER = 19.0
"""Parallel offset without the observer read off the paper's figure, m."""


@dataclass(frozen=True)
class Run:
    """One simulated variant of an experiment."""

    experiment: str
    label: str
    result: SimResult


def experiments(config: Config) -> list[tuple[str, str, Config]]:
    """(experiment, label, config) for every run: A is 250 s, B is 500 s."""
    a = config.replace(sim__duration=250.0, mpc__model='nonlinear')
    b = config.replace(sim__duration=500.0, observer__enabled=True)
    return [
        ('A', 'DO-MPC (with observer)', a.replace(observer__enabled=True)),
        ('A', 'MPC without observer', a.replace(observer__enabled=False)),
        ('B', 'NMPC', b.replace(mpc__model='nonlinear')),
        ('B', 'LMPC', b.replace(mpc__model='linear')),
    ]


def reproduce(config: Config, out: Path,
              progress: Callable[[str, float], None] | None = None) -> dict[str, Any]:
    """Run both experiments, write ``run_A.png``, ``run_B.png`` and ``steady_state.md``.

    Returns
    -------
    dict: experiment -> label -> metrics, plus ``files`` (the written paths).
    """
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for experiment, label, cfg in experiments(config):
        report = (lambda f, name=f'{experiment}: {label}': progress(name, f)) if progress else None
        runs.append(Run(experiment, label, simulate(cfg, progress=report)))
    files = []
    for experiment, title in (('A', 'Run A: DO-MPC against MPC without observer'),
                              ('B', 'Run B: NMPC against LMPC, both with observer')):
        chosen = [(r.label, r.result.t, r.result.x, r.result.N) for r in runs
                  if r.experiment == experiment]
        files.append(plot_runs(chosen, out / f'run_{experiment}.png', title,
                               N_max=runs[0].result.N_max))
    summary: dict[str, Any] = {}
    for run in runs:
        summary.setdefault(run.experiment, {})[run.label] = compute_metrics(
            run.result.t, run.result.x, run.result.N, run.result.N_max, run.result.solve_times,
            int(run.result.fallbacks.sum()))
    table = out / 'steady_state.md'
    table.write_text(steady_state_table(summary))
    files.append(table)
    summary['files'] = [str(f) for f in files]
    return summary


def steady_state_table(summary: dict[str, Any]) -> str:
    """Markdown table of final values and tracking figures beside the paper's values."""
    lines = ['| run | variant | e_ss [m] | psi [rad] | v [m/s] | r [rad/s] | N [N m] | '
             'max abs e [m] | IAE [m s] | paper |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for experiment, variants in summary.items():
        for label, m in variants.items():
            f = m['final']
            paper = (f'e {PAPER_OFFSET_WITHOUT_OBSERVER:g} m (figure)' if 'without' in label
                     else 'e 0 ("precisely")')
            paper += (f', psi {PAPER_STEADY_STATE["psi"]}, v {PAPER_STEADY_STATE["v"]}, '
                      f'r 0, abs N {PAPER_STEADY_STATE["abs_N"]}')
            lines.append(f'| {experiment} | {label} | {m["e_ss"]:.4f} | {f["psi"]:.4f} | '
                         f'{f["v"]:.4f} | {f["r"]:.5f} | {f["N"]:.3f} | {m["max_abs_e"]:.2f} | '
                         f'{m["iae"]:.0f} | {paper} |')
    return '\n'.join(lines) + '\n'
