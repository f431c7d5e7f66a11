"""The sweep's findings from its rows: read back from ``results.csv``, the scenarios sorted by
the rudder authority they leave, the controllers compared where the line can be held.

docs/routes.md quotes these (``make docs`` renders them from the stored
``docs/data/sweep200.csv``; ``make sweep-docs`` runs the sweep again first): the summary table
of :func:`auv_domp.sweep.markdown_table`, :func:`feasible_section` and :func:`findings`.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from auv_domp.sweep import authority, MARGIN

TEXT_COLUMNS = ('controller', 'reason', 'current_model')
FLAG_COLUMNS = ('held', 'held_depth')
COUNT_COLUMNS = ('scenario', 'monitor_infeasible_steps', 'fallbacks')

OBSERVER_BASED = ('DO-MPC', 'DO-LMPC', 'ILOS')
"""The controllers that estimate the disturbance."""


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a sweep's ``results.csv`` with their types (floats round-trip exactly:
    the file holds their repr; an empty cell is None)."""
    rows = []
    with open(path, newline='') as handle:
        for raw in csv.DictReader(handle):
            row: dict[str, Any] = {}
            for key, value in raw.items():
                if key in TEXT_COLUMNS:
                    row[key] = value
                elif key in FLAG_COLUMNS:
                    row[key] = value == 'True'
                elif key in COUNT_COLUMNS:
                    row[key] = int(value)
                else:
                    row[key] = None if value == '' else float(value)
            rows.append(row)
    return rows


def scenario_authority(rows: list[dict[str, Any]]) -> dict[int, str]:
    """Per scenario: 'infeasible', 'marginal' or 'enough' (:func:`auv_domp.sweep.authority`
    of its true steady need and limit, the same in every controller's row)."""
    return {row['scenario']: authority(row['N_ss_true'], row['N_max_true']) for row in rows}


def _by_controller(rows: list[dict[str, Any]], scenarios: set[int]
                   ) -> dict[str, dict[int, dict[str, Any]]]:
    table: dict[str, dict[int, dict[str, Any]]] = {}
    for row in rows:
        if row['scenario'] in scenarios:
            table.setdefault(row['controller'], {})[row['scenario']] = row
    return table


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else float('nan')


def feasible_section(rows: list[dict[str, Any]]) -> str:
    """How many scenarios no controller can hold, how many leave little authority, and a
    table of each controller on the others."""
    kinds = scenario_authority(rows)
    infeasible = {k for k, kind in kinds.items() if kind == 'infeasible'}
    marginal = {k for k, kind in kinds.items() if kind == 'marginal'}
    enough = set(kinds) - infeasible - marginal
    held_infeasible = sum(row['held'] for row in rows if row['scenario'] in infeasible)
    sway = _median([abs(row['sway_force']) for row in rows if row['scenario'] in infeasible])
    text = (f'Of the {len(kinds)} scenarios, {len(infeasible)} need more than `N_max` to hold '
            f'the line in their true mean disturbance (median \\|sway force\\| {sway:.0f} N; '
            f'{held_infeasible} of their runs held it) and {len(marginal)} leave less than '
            f'{MARGIN:g} N m over the steady need; on the other {len(enough)}:\n\n'
            '| controller | held the line | IAE median [m s] | settling median [s] | '
            '\\|e_ss\\| median [m] |\n|---|---|---|---|---|\n')
    for controller, runs in _by_controller(rows, enough).items():
        mine = list(runs.values())
        settled = [r['settling_time'] for r in mine if r['settling_time'] is not None]
        text += (f'| {controller} | {sum(r["held"] for r in mine)} / {len(mine)} | '
                 f'{_median([r["iae"] for r in mine]):.0f} | {_median(settled):.0f} | '
                 f'{_median([abs(r["e_ss"]) for r in mine]):.3g} |\n')
    return text.rstrip('\n')


def _pair(table: dict[str, dict[int, dict[str, Any]]], a: str, b: str) -> dict[str, Any]:
    """``a`` against ``b`` on the scenarios both hold: how many, where ``a`` has the lower
    IAE, and their median settling times over those (s)."""
    both = [k for k in table[a] if table[a][k]['held'] and table[b][k]['held']]

    def settling(name: str) -> float:
        return _median([table[name][k]['settling_time'] for k in both
                        if table[name][k]['settling_time'] is not None])
    return {'both': len(both),
            'a_lower_iae': sum(table[a][k]['iae'] < table[b][k]['iae'] for k in both),
            'settling': (settling(a), settling(b))}


def findings(rows: list[dict[str, Any]]) -> str:
    """Where DO-MPC wins and where it does not, with the sweep's own counts."""
    kinds = scenario_authority(rows)
    enough = {k for k, kind in kinds.items() if kind == 'enough'}
    infeasible = {k for k, kind in kinds.items() if kind == 'infeasible'}
    marginal = {k for k, kind in kinds.items() if kind == 'marginal'}
    table = _by_controller(rows, set(kinds))
    feasible = _by_controller(rows, enough)
    no_observer = feasible['MPC without observer']
    offsets = sum(r['reason'] == 'steady offset' for r in table['MPC without observer'].values())
    ilos, lmpc = _pair(feasible, 'DO-MPC', 'ILOS'), _pair(feasible, 'DO-MPC', 'DO-LMPC')
    missed = {name: len(enough) - sum(r['held'] for r in feasible[name].values())
              for name in ('DO-MPC', 'ILOS')}
    marginal_failed = [sum(not table[name][k]['held'] for k in marginal)
                       for name in OBSERVER_BASED]
    held_infeasible = sum(table[name][k]['held'] for name in table for k in infeasible)
    flagged = {k for k, r in table['DO-MPC'].items() if r['monitor_infeasible_steps'] > 0}
    unheld = sorted(k for k in enough
                    if not any(table[name][k]['held'] for name in ('DO-MPC', 'DO-LMPC')))
    lines = [
        '- **Against the MPC without observer it wins outright**: without the estimate the MPC '
        'keeps a parallel offset (median '
        f'{_median([abs(r["e_ss"]) for r in no_observer.values()]):.0f} m where the line can '
        f'be held) in {offsets} scenarios; the observer plus the offset-free target remove it.',
        '- **Against ILOS it wins on the transient, not on holding the line**: of the '
        f'{len(enough)} lines with authority to spare DO-MPC misses {missed["DO-MPC"]} and ILOS '
        f'{missed["ILOS"]}; DO-MPC settles faster (median {ilos["settling"][0]:.0f} s against '
        f'{ilos["settling"][1]:.0f} s) with a lower IAE in {ilos["a_lower_iae"]} of the '
        f'{ilos["both"]} scenarios both hold. ILOS needs no model, no observer and no solver, '
        'and is as good at the end.',
        '- **Against DO-LMPC it does not win**: the LMPC has the lower IAE in '
        f'{lmpc["both"] - lmpc["a_lower_iae"]} of the {lmpc["both"]} scenarios both hold. The '
        'nonlinearity (`sin psi`) matters little at these headings, as in the paper scenario '
        '(see [the paper scenario](../README.md#the-paper-scenario) in the README).',
        f'- **Infeasible and marginal lines**: {held_infeasible} runs of the '
        f'{len(infeasible)} infeasible scenarios held the line, and '
        f'{min(marginal_failed)} to {max(marginal_failed)} of the {len(marginal)} marginal ones '
        f'(less than {MARGIN:g} N m of rudder left) fail for each observer-based controller. '
        f'In the DO-MPC runs the feasibility monitor flagged {len(flagged & infeasible)} of the '
        f'{len(infeasible)} infeasible scenarios, {len(flagged & marginal)} of the marginal ones '
        f'and {len(flagged & enough)} with authority to spare (false alarms).',
    ]
    if unheld:
        cases = ', '.join(
            f'{k} ({table["DO-MPC"][k]["current_model"]} current, final rms '
            f'{table["DO-MPC"][k]["rms_final"]:.1f} m)' for k in unheld)
        lines.append(f'- The lines with authority to spare that no MPC holds: {cases}.')
    return '\n'.join(lines)
