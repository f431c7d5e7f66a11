"""The figures the README and docs/ quote, recomputed by the commands that print them
(``make docs``, ``python -m auv_domp.docs_figures [--check]``).

Each generated block sits in its page between ``<!-- make docs: NAME -->`` and
``<!-- end: NAME -->`` (on one line for a figure inside a sentence). :func:`render` computes
every block from the runs the pages describe: the paper table of ``auv-domp reproduce``, the
3-D survey of ``auv-domp simulate --params config/survey3d.yaml`` with its two baselines, the
identification protocol of docs/vehicle.md (in the pure simulation) with its closed loops,
the robustness sweep's tables and findings (from its stored rows, docs/data/sweep200.csv:
``make sweep-docs`` runs the sweep again) and the suite's size. :func:`update` writes them
in place; ``--check`` writes nothing and exits 1 naming each block that differs (the suite
runs it, so a figure that drifts from what its command prints fails a test). Only
deterministic figures are generated: solve times and real-time factors depend on the machine
and are quoted from ``auv-domp bench`` with the machine said.
"""

from __future__ import annotations

import argparse
from functools import lru_cache
from pathlib import Path
import re
import subprocess
import sys
from typing import Callable

from auv_domp.config import Config, load_config
from auv_domp.metrics import compute_metrics, line_end_samples
from auv_domp.reproduce import experiments, steady_state_table
from auv_domp.simulator import SimResult, simulate

ROOT = Path(__file__).resolve().parents[1]
"""The checkout whose pages are generated."""

SURVEY3D_RUNS = (('DO-MPC', {}), ('MPC, no observer', {'observer__enabled': False}),
                 ('PID depth autopilot', {'vertical__controller': 'pid'}),
                 ('DO-MPC, LQR terminal cost', {'vertical__terminal': 'lqr'}))
"""The 3-D survey's rows: the vertical controller and the overrides of config/survey3d.yaml
(``--no-observer``, ``--set vertical.controller=pid``, ``--set vertical.terminal=lqr``)."""


def paper_table() -> str:
    """The table ``auv-domp reproduce --params config/paper.yaml`` prints."""
    config = load_config(ROOT / 'config' / 'paper.yaml')
    summary: dict = {}
    for experiment, label, cfg in experiments(config):
        result = simulate(cfg)
        summary.setdefault(experiment, {})[label] = compute_metrics(
            result.t, result.x, result.N, result.N_max, result.solve_times,
            int(result.fallbacks.sum()))
    return steady_state_table(summary).rstrip('\n')


@lru_cache(maxsize=1)
def survey3d_runs() -> tuple[Config, tuple[SimResult, ...]]:
    """config/survey3d.yaml and its runs, one per row of :data:`SURVEY3D_RUNS` (computed
    once per process: the suite's 3-D survey tests take the same runs)."""
    config = load_config(ROOT / 'config' / 'survey3d.yaml')
    return config, tuple(simulate(config.replace(**changes)) for _, changes in SURVEY3D_RUNS)


def _line_end_errors(config: Config, result: SimResult) -> tuple[float, float]:
    """The largest |e_z| and |e| (m) at the survey lines' ends (where the next leg enters
    the horizontal MPC's horizon)."""
    horizon = config.mpc.Np * config.mpc.Ts * config.vehicle.u
    ends = line_end_samples(result.route, result.leg, result.pose, horizon)
    return (max(abs(result.vertical.x[k, 0]) for k in ends),
            max(abs(result.x[k, 0]) for k in ends))


def survey3d_table() -> str:
    """docs/vertical.md's table of the 3-D survey (880 s of ``auv-domp simulate``)."""
    config, results = survey3d_runs()
    lines = ['| vertical controller | max \\|e_z\\| at line ends, m | max \\|e\\| at line ends, '
             'm | max \\|pitch\\|, rad | max \\|stern\\|, rad | depth, m | IAE of e_z, m s |',
             '|---|---|---|---|---|---|---|']
    for (label, _), result in zip(SURVEY3D_RUNS, results):
        m = result.metrics()['vertical']
        e_z, e = _line_end_errors(config, result)
        lines.append(f'| {label} | {e_z:.3f} | {e:.3f} | {m["max_abs_pitch"]:.3f} | '
                     f'{m["max_abs_stern"]:.3f} | {m["depth"]["min"]:.2f} - '
                     f'{m["depth"]["max"]:.2f} | {m["iae_z"]:.1f} |')
    return '\n'.join(lines)


def survey3d_summary() -> str:
    """The README's sentence on the 3-D survey's line ends."""
    config, results = survey3d_runs()
    (mpc_z, mpc_e), (open_z, open_e), (pid_z, _) = (_line_end_errors(config, r)
                                                    for r in results[:3])
    return (f'both planes end every line within {max(mpc_z, mpc_e):.0e} m (depth and '
            f'cross-track), against {open_z:.2f} m and {open_e:.1f} m without the observer and '
            f'{pid_z:.2f} m in depth for a PID depth autopilot')


@lru_cache(maxsize=1)
def identification_runs():
    """docs/vehicle.md's protocol in the pure simulation: the 300 s PRBS recording of
    config/identification.yaml, what ``identify`` makes of it, and the closed loops on the
    true vehicle (0.5 m/s across, from 10 m off at 30 deg, 300 s) with the identified file and
    with config/paper.yaml (its controller, the recording's plant). Returns (config,
    identification, {row: SimResult})."""
    import numpy as np

    from auv_domp.config import config_from_flat, flatten
    from auv_domp.identification import identify, Recording

    config = load_config(ROOT / 'config' / 'identification.yaml').replace(sim__duration=300.0)
    run = simulate(config)
    recording = Recording(t=run.t, pose=run.pose,
                          twist=np.column_stack((run.u, run.x[:, 2], run.x[:, 3])),
                          command_t=run.t, command=run.delta, kind='fin')
    result = identify(recording, config)
    scenario = {'plant.current': [0.0, 0.5], 'plant.initial_pose': [0.0, 10.0, 0.5236],
                'sim.duration': 300.0}
    paper = flatten(load_config(ROOT / 'config' / 'paper.yaml'))
    paper.update({name: value for name, value in flatten(config).items()
                  if name.startswith(('plant.', 'plant_vehicle.'))})
    paper.update({**scenario, 'vehicle.u': config.plant_vehicle.u})
    ours = flatten(result.config)
    ours.update(scenario)
    return config, result, {'identified': simulate(config_from_flat(ours)),
                            '`config/paper.yaml` (its time constants, Ts = 1 s)':
                            simulate(config_from_flat(paper))}


def identification_table() -> str:
    """docs/vehicle.md's coefficients: true (scaled to the prior's masses where only ratios
    are identifiable) against identified with 95 % intervals, the held-out prediction and the
    settings chosen, as ``auv-domp identify`` prints them."""
    config, result, _ = identification_runs()
    true, c = config.plant_vehicle, result.coefficients
    m22, m33 = c['m22'].value, c['m33'].value

    def ratio(name: str, over: float, digits: int) -> str:
        return f'{c[name].value / over:.{digits}f} +- {c[name].ci / over:.{digits}f}'

    current = result.disturbances[0]['current']
    lines = ['| coefficient | true | identified (95 % interval) |', '|---|---|---|',
             f'| `k/m33` (1/(m^2 rad)) | {true.rudder_gain / true.m33:.4f} | '
             f'{ratio("k/m33", 1.0, 5)} |',
             f'| `d33/m33` (1/s) | {true.d33 / true.m33:.3f} | {ratio("d33", m33, 3)} |',
             f'| `d33q/m33` (1/rad) | {true.yaw_damping_quadratic / true.m33:.2f} | '
             f'{ratio("d33q", m33, 2)} |',
             f'| `c_v/m33` (Munk, 1/m) | {true.c_v / true.m33:.3g} | {ratio("c_v", m33, 3)} |',
             f'| `d22/m22` (1/s) | {true.d22 / true.m22:.4f} | {ratio("d22", m22, 4)} |',
             f'| `c_r/m22` (coupling) | {true.c_r / true.m22:.4f} | {ratio("c_r", m22, 5)} |',
             f'| fin time constant (s) | {true.fin_time_constant:.3f} | '
             f'{result.fin_time_constant:.3f} |',
             f'| current `[c_x, c_y]` (m/s) | [{config.plant.current[0]:g}, '
             f'{config.plant.current[1]:g}] | [{round(current[0], 3) + 0.0:.3f}, '
             f'{round(current[1], 3) + 0.0:.3f}] |']  # + 0.0: no '-0.000'
    val, mpc, fit = result.validation, result.config.mpc, result.fit
    v = result.config.vehicle
    effective = v.m33 / (v.d33 + v.yaw_damping_quadratic * fit['turn_rate_rms'])
    lines += ['', f'Held-out prediction over the {val["horizon_s"]:g} s horizon: position '
              f'{val["position_m"]["median"]:.3f} m median, {val["position_m"]["p95"]:.3f} m '
              f'p95; heading {val["heading_rad"]["median"]:.4f} rad median, '
              f'{val["heading_rad"]["p95"]:.4f} rad p95. The settings it chose, each with its '
              f'reason in the file\'s header: `mpc.Ts = {mpc.Ts:g} s` (at most a quarter of the '
              f'effective yaw time constant, {effective:.2f} s at the recorded turn rate of '
              f'{fit["turn_rate_rms"]:.3f} rad/s; m33/d33 alone {v.m33 / v.d33:.2f} s), '
              f'`Np = {mpc.Np}`, `Nc = {mpc.Nc}` (a {mpc.Np * mpc.Ts:g} s horizon), '
              f'{mpc.substeps} RK4 sub-step{"s" if mpc.substeps > 1 else ""} (the '
              f'{v.m22 / v.d22:.2f} s sway mode), `mpc.R = 25 / N_max^2`, the observer at the '
              'odometry rate with the default gains.']
    return '\n'.join(lines)


def vehicle_closed_loop_table() -> str:
    """docs/vehicle.md's closed loops on the true vehicle with the identified file and with
    the paper's."""
    _, _, runs = identification_runs()
    lines = ['| params file | e_ss [m] | settling (abs e < 0.5 m) [s] | IAE 0-300 s [m s] |',
             '|---|---|---|---|']
    for label, run in runs.items():
        m = run.metrics()
        settling = ('not settled' if m['settling_time'] is None
                    else f'{m["settling_time"]:.1f}')
        lines.append(f'| {label} | {m["e_ss"]:.4f} | {settling} | {m["iae"]:.1f} |')
    return '\n'.join(lines)


def test_count() -> str:
    """The number of tests ``make test`` runs (pytest's collection), as "N tests"."""
    proc = subprocess.run([sys.executable, '-m', 'pytest', '--collect-only', '-q',
                           '-p', 'no:cacheprovider'], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    found = re.search(r'(\d+) tests? collected', proc.stdout)
    if found is None:
        raise RuntimeError(f'pytest collected nothing: {proc.stdout[-500:]}{proc.stderr[-500:]}')
    return f'{found.group(1)} tests'


SWEEP_ROWS = ROOT / 'docs' / 'data' / 'sweep200.csv'
"""The rows of docs/routes.md's sweep (``make sweep-docs`` writes them: 200 scenarios of
config/paper.yaml, seed 0, 500 s; 800 runs take minutes, so ``make docs`` reads them)."""


@lru_cache(maxsize=1)
def _sweep_rows() -> tuple[dict, ...]:
    from auv_domp.sweep_report import read_rows
    return tuple(read_rows(SWEEP_ROWS))


def sweep_table() -> str:
    """The table ``auv-domp sweep`` prints (and writes to table.md) for the stored rows."""
    from auv_domp.sweep import markdown_table, summarise
    return markdown_table(summarise(list(_sweep_rows())))


def sweep_feasible() -> str:
    """The sweep's scenarios by authority and the controllers where the line can be held."""
    from auv_domp.sweep_report import feasible_section
    return feasible_section(list(_sweep_rows()))


def sweep_findings() -> str:
    """Where DO-MPC wins in the sweep and where it does not, with its counts."""
    from auv_domp.sweep_report import findings
    return findings(list(_sweep_rows()))


BLOCKS: dict[str, tuple[str, Callable[[], str]]] = {
    'paper-table': ('README.md', paper_table),
    'survey3d-summary': ('README.md', survey3d_summary),
    'test-count': ('README.md', test_count),
    'survey3d-table': ('docs/vertical.md', survey3d_table),
    'identification-table': ('docs/vehicle.md', identification_table),
    'vehicle-closed-loop': ('docs/vehicle.md', vehicle_closed_loop_table),
    'sweep-table': ('docs/routes.md', sweep_table),
    'sweep-feasible': ('docs/routes.md', sweep_feasible),
    'sweep-findings': ('docs/routes.md', sweep_findings),
}
"""Each block's name: its page (relative to the checkout) and what computes it."""


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf'(<!-- make docs: {re.escape(name)} -->)(.*?)(<!-- end: '
                      rf'{re.escape(name)} -->)', re.DOTALL)


def render(names: list[str] | None = None) -> dict[str, str]:
    """Every block's text (or those named), computed now."""
    return {name: BLOCKS[name][1]() for name in names or BLOCKS}


def update(blocks: dict[str, str], write: bool) -> list[str]:
    """Put ``blocks`` into their pages (``write``) or only compare; returns the names of
    the blocks whose text in the page differs (or whose markers are missing)."""
    differ = []
    for name, text in blocks.items():
        page = ROOT / BLOCKS[name][0]
        content = page.read_text()
        found = _pattern(name).search(content)
        if found is None:
            differ.append(f'{name} (no markers in {BLOCKS[name][0]})')
            continue
        multiline = '\n' in found.group(2)
        body = f'\n{text}\n' if multiline else text
        if found.group(2) != body:
            differ.append(name)
            content = content[:found.start(2)] + body + content[found.end(2):]
            if write:
                page.write_text(content)
    return differ


def main(argv: list[str] | None = None) -> int:
    """``python -m auv_domp.docs_figures``: regenerate the pages' figures, or check them."""
    parser = argparse.ArgumentParser(prog='python -m auv_domp.docs_figures',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--check', action='store_true',
                        help='write nothing; exit 1 naming every block that differs')
    parser.add_argument('blocks', nargs='*', metavar='BLOCK',
                        help=f'only these ({", ".join(BLOCKS)}); default all')
    args = parser.parse_args(argv)
    unknown = [name for name in args.blocks if name not in BLOCKS]
    if unknown:
        parser.error(f'no block {", ".join(unknown)}: the blocks are {", ".join(BLOCKS)}')
    differ = update(render(args.blocks), write=not args.check)
    for name in differ:
        print(f'{"differs" if args.check else "updated"}: {name}')
    return 1 if args.check and differ else 0


if __name__ == '__main__':
    sys.exit(main())
