"""The robustness sweep: deterministic scenarios, the CLI as a user runs it, and identical
results from the local process pool and a Dask cluster (a LocalCluster on this machine)."""

import json
from pathlib import Path
import subprocess
import sys

import pytest

from auv_domp import sweep
from auv_domp.config import Config

N, DURATION = 2, 40.0


def run_cli(*args, timeout=600):
    return subprocess.run([sys.executable, '-m', 'auv_domp.cli', 'sweep', *args],
                          capture_output=True, text=True, timeout=timeout)


def test_scenarios_are_a_function_of_seed_and_index_only():
    base = Config()
    assert sweep.scenario(base, 4, 7) == sweep.scenario(base, 4, 7)
    assert sweep.scenario(base, 4, 7) != sweep.scenario(base, 4, 8)
    case = sweep.scenario(base, 0, 3)
    config, vehicle = sweep.scenario_config(base, case, 'ILOS', 10.0)
    assert config.guidance.controller == 'ilos' and config.sim.duration == 10.0
    assert 0.8 * base.vehicle.Y_v >= vehicle.Y_v >= 1.2 * base.vehicle.Y_v  # Y_v < 0
    assert config.vehicle == base.vehicle   # the controller keeps the nominal model


def test_failure_reasons_name_the_cause():
    assert sweep.failure_reason(True, 5.0, 0.1, 0.0, 1.0, 10.0) == ''
    assert sweep.failure_reason(False, 50.0, 30.0, 30.0, -13.0, 10.0).startswith(
        'infeasible: holding the line needs 13.0 N m')
    assert sweep.failure_reason(False, 900.0, 30.0, 30.0, 9.0, 10.0).startswith('marginal')
    assert sweep.failure_reason(False, 900.0, 5.0, 0.0, 1.0, 10.0).startswith('lost')
    assert sweep.failure_reason(False, 50.0, 5.0, 5.0, 1.0, 10.0) == 'steady offset'
    assert sweep.failure_reason(False, 50.0, 5.0, 0.1, 1.0, 10.0).startswith('not settled')
    assert '|' not in sweep.failure_reason(False, 900.0, 5.0, 0.0, 1.0, 10.0)  # table-safe


@pytest.fixture(scope='module')
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('local')
    result = run_cli('--n', str(N), '--duration', str(DURATION), '--jobs', '2', '--seed', '11',
                     '--out', str(out), '--json')
    assert result.returncode == 0, result.stderr
    return out, json.loads(result.stdout)


def test_cli_writes_the_table_csv_and_figures(local_run):
    out, report = local_run
    assert [s['controller'] for s in report['summary']] == list(sweep.CONTROLLERS)
    for entry in report['summary']:
        assert entry['runs'] == N and 0.0 <= entry['success_rate'] <= 1.0
        assert set(entry['iae']) == {'median', 'p90', 'max'}
    for name in ('results.csv', 'summary.json', 'table.md', 'boxplots.png', 'worst_cases.png'):
        assert (out / name).stat().st_size > 0
    rows = (out / 'results.csv').read_text().splitlines()
    assert len(rows) == 1 + N * len(sweep.CONTROLLERS)
    assert (out / 'table.md').read_text().startswith('| controller | runs | held the line')


def test_a_dask_cluster_gives_identical_results(local_run, tmp_path):
    distributed = pytest.importorskip('distributed')
    out, _ = local_run
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host='127.0.0.1', dashboard_address=None) as cluster:
        result = run_cli('--n', str(N), '--duration', str(DURATION), '--seed', '11',
                         '--scheduler', cluster.scheduler_address, '--out', str(tmp_path),
                         '--no-plots')
    assert result.returncode == 0, result.stderr
    assert 'dask tcp://127.0.0.1' in result.stdout
    assert (tmp_path / 'results.csv').read_text() == (out / 'results.csv').read_text()


def test_an_unreachable_scheduler_is_a_user_error():
    result = run_cli('--n', '1', '--scheduler', 'tcp://127.0.0.1:9', '--connect-timeout', '2',
                     '--out', str(Path('/nonexistent')))
    assert result.returncode == 2
    assert 'tcp://127.0.0.1:9' in result.stderr and 'Traceback' not in result.stderr


def test_with_the_vertical_plane_the_sweep_draws_and_judges_the_depth():
    # The vertical disturbances are drawn after the rest: the horizontal scenario is the 2-D
    # one. Measured (seed 11, scenario 0, 100 s): DO-MPC |e_z_ss| 3e-7 m, RMS 1e-5 m; the MPC
    # without observer 1.79 m off in the pitch moment of 1.9 N m.
    from auv_domp.config import flatten
    base = Config().replace(vertical__enabled=True)
    case, plain = sweep.scenario(base, 11, 0), sweep.scenario(Config(), 11, 0)
    drawn = {k: v for k, v in case['overrides'].items() if k.startswith('vertical.')}
    assert set(drawn) == {'vertical.current', 'vertical.pitch_moment', 'vertical.heave_force'}
    assert {k: v for k, v in case['overrides'].items() if k not in drawn} == plain['overrides']
    rows = [sweep.run_case((flatten(base), case, controller, 100.0))
            for controller in ('DO-MPC', 'MPC without observer')]
    assert rows[0]['held_depth'] and abs(rows[0]['e_z_ss']) < 1e-4
    assert not rows[1]['held_depth'] and abs(rows[1]['e_z_ss']) > 1.0
    summary = sweep.summarise(rows)
    assert [s['depth_success_rate'] for s in summary] == [1.0, 0.0]
    assert 'held the depth' in sweep.markdown_table(summary).splitlines()[0]


def test_the_stored_sweep_is_what_the_sweep_gives_now():
    # docs/routes.md quotes the rows of docs/data/sweep200.csv (make sweep-docs writes them,
    # make docs renders the pages from them): two of its scenarios run again give their
    # rows, so a change that moves the sweep's figures fails here until the sweep is re-run.
    from auv_domp.config import flatten, load_config
    from auv_domp.docs_figures import ROOT, SWEEP_ROWS
    from auv_domp.sweep_report import read_rows
    meta = json.loads(SWEEP_ROWS.with_suffix('.json').read_text())
    base = load_config(ROOT / meta['params'])
    stored = {(row['scenario'], row['controller']): row for row in read_rows(SWEEP_ROWS)}
    assert len(stored) == meta['n'] * len(sweep.CONTROLLERS)
    for index, controller in ((0, 'DO-MPC'), (1, 'ILOS')):
        case = sweep.scenario(base, meta['seed'], index)
        row = sweep.run_case((flatten(base), case, controller, meta['duration']))
        for key, value in row.items():
            old = stored[(index, controller)][key]
            if isinstance(value, float):
                assert old == pytest.approx(value, rel=1e-9, abs=1e-12, nan_ok=True), key
            else:
                assert old == value, key


def test_the_sweep_findings_count_what_the_stored_rows_hold():
    # The findings that docs/routes.md quotes, counted again from the stored CSV by plain
    # loops over its text cells (not sweep_report's reading or sets): the scenario classes
    # from the true steady need against the true limit, and each count the findings print.
    import csv
    import re
    from auv_domp.docs_figures import SWEEP_ROWS
    from auv_domp.sweep_report import findings, read_rows
    with open(SWEEP_ROWS, newline='') as handle:
        cells = list(csv.DictReader(handle))
    need = {int(c['scenario']): (float(c['N_ss_true']), float(c['N_max_true'])) for c in cells}
    kind = {}
    for scenario, (N_ss, N_max) in need.items():
        if N_ss != N_ss or abs(N_ss) > N_max:
            kind[scenario] = 'infeasible'
        elif N_max - abs(N_ss) < sweep.MARGIN:
            kind[scenario] = 'marginal'
        else:
            kind[scenario] = 'enough'
    held = {(int(c['scenario']), c['controller']): c['held'] == 'True' for c in cells}
    iae = {(int(c['scenario']), c['controller']): float(c['iae']) for c in cells}

    def count(names, scenarios, test):
        return [sum(1 for k in scenarios if test(k, name)) for name in names]

    enough = [k for k in kind if kind[k] == 'enough']
    infeasible = [k for k in kind if kind[k] == 'infeasible']
    marginal = [k for k in kind if kind[k] == 'marginal']
    offsets = sum(1 for c in cells
                  if c['controller'] == 'MPC without observer' and c['reason'] == 'steady offset')
    missed_mpc, missed_ilos = count(('DO-MPC', 'ILOS'), enough,
                                    lambda k, name: not held[(k, name)])
    both = {rival: [k for k in enough if held[(k, 'DO-MPC')] and held[(k, rival)]]
            for rival in ('ILOS', 'DO-LMPC')}
    mpc_lower_vs_ilos = sum(1 for k in both['ILOS'] if iae[(k, 'DO-MPC')] < iae[(k, 'ILOS')])
    lmpc_lower = sum(1 for k in both['DO-LMPC'] if not iae[(k, 'DO-MPC')] < iae[(k, 'DO-LMPC')])
    marginal_failed = count(('DO-MPC', 'DO-LMPC', 'ILOS'), marginal,
                            lambda k, name: not held[(k, name)])
    held_infeasible = sum(1 for (k, _), h in held.items() if h and kind[k] == 'infeasible')
    expected = [offsets, len(enough), missed_mpc, missed_ilos, mpc_lower_vs_ilos,
                len(both['ILOS']), lmpc_lower, len(both['DO-LMPC']), held_infeasible,
                len(infeasible), min(marginal_failed), max(marginal_failed), len(marginal)]

    text = findings(read_rows(SWEEP_ROWS))
    printed = [int(re.search(pattern, text).group(1)) for pattern in (
        r'offset \(median \d+ m where the line can be held\) in (\d+) scenarios',
        r'of the (\d+) lines with authority to spare', r'DO-MPC misses (\d+)',
        r'and ILOS (\d+);', r'lower IAE in (\d+) of the', r'of the (\d+) scenarios both hold\. '
        'ILOS', r'LMPC has the lower IAE in (\d+) of', r'in \d+ of the (\d+) scenarios both '
        r'hold\. The', r'(\d+) runs of the', r'runs of the (\d+) infeasible', r'and (\d+) to',
        r'to (\d+) of the', r'of the (\d+) marginal')]
    assert printed == expected
