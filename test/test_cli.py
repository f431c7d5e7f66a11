"""The auv-domp command run as a user runs it, in a subprocess."""

import json
import os
from pathlib import Path
import subprocess
import sys

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'


def auv_domp(*args, cwd=None):
    exe = Path(sys.executable).with_name('auv-domp')
    return subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600, env=dict(os.environ))


def test_simulate_json_has_the_documented_fields(tmp_path):
    plot = tmp_path / 'run.png'
    proc = auv_domp('simulate', '--params', str(CONFIG_DIR / 'paper.yaml'), '--duration',
                    '60', '--json', '--plot', str(plot))
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert set(out['final']) == {'e', 'psi', 'v', 'r', 'N'}
    for key in ('e_ss', 'max_abs_e', 'iae', 'settling_time', 'max_abs_N', 'N_max',
                'solver_failures'):
        assert key in out
    assert set(out['solve_ms']) == {'median', 'p90', 'p99', 'max'}
    assert out['max_abs_N'] <= out['N_max']
    assert plot.stat().st_size > 10_000


def test_simulate_prints_a_table_without_observer():
    proc = auv_domp('simulate', '--no-observer', '--controller', 'lmpc', '--duration', '20')
    assert proc.returncode == 0, proc.stderr
    assert 'LMPC without observer' in proc.stdout
    assert 'e_ss (last 10 %)' in proc.stdout


def test_reproduce_writes_figures_and_table(tmp_path):
    proc = auv_domp('reproduce', '--out', str(tmp_path / 'rep'), '--json')
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert set(summary['A']) == {'DO-MPC (with observer)', 'MPC without observer'}
    assert set(summary['B']) == {'NMPC', 'LMPC'}
    for name in ('run_A.png', 'run_B.png', 'steady_state.md'):
        assert (tmp_path / 'rep' / name).stat().st_size > 0
    table = (tmp_path / 'rep' / 'steady_state.md').read_text()
    assert table.count('\n') == 6 and '| A | MPC without observer |' in table


def test_bad_parameter_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    mpc:\n      Np: 5\n      Nc: 8\n')
    proc = auv_domp('simulate', '--params', str(bad))
    assert proc.returncode == 2
    assert 'Traceback' not in proc.stderr
    assert 'mpc.Nc = 8 must be <= mpc.Np = 5' in proc.stderr
    proc = auv_domp('simulate', '--params', str(tmp_path / 'absent.yaml'))
    assert proc.returncode == 2 and 'parameter file not found' in proc.stderr


def test_help_on_every_command():
    commands = ('simulate', 'reproduce', 'run', 'analyze', 'compare', 'recover', 'replay',
                'bench', 'layout', 'foxglove', 'identify', 'sweep', 'params')
    for args in (['--help'], *([command, '--help'] for command in commands)):
        proc = auv_domp(*args)
        assert proc.returncode == 0 and 'usage: auv-domp' in proc.stdout


def test_run_refuses_a_bag_path_it_cannot_use_before_starting_a_node(tmp_path):
    stray = tmp_path / 'used'
    stray.mkdir()
    (stray / 'other.mcap').write_bytes(b'someone else\'s recording')
    blocker = tmp_path / 'file'
    blocker.write_text('not a directory')
    for path, message in ((stray, 'already exists and holds other.mcap'),
                          (blocker / 'bag', 'cannot write the bag there'),
                          (blocker, 'is not a directory')):
        proc = auv_domp('run', '--duration', '1', '--bag', str(path))
        assert proc.returncode == 2, proc.stderr
        assert message in proc.stderr and proc.stderr.count('\n') == 1, proc.stderr
    assert sorted(p.name for p in stray.iterdir()) == ['other.mcap']


def test_a_set_value_is_read_as_safely_as_a_file():
    # --set VALUE is YAML: the reader of files, so no alias is followed (a billion laughs
    # fits on a command line).
    proc = auv_domp('params', '--set', 'plant.current=&a [0.1, *a]')
    assert proc.returncode == 2, proc.stderr
    assert 'aliases are not accepted' in proc.stderr and proc.stderr.count('\n') == 1


def test_params_lists_the_schema_and_checks_a_file(tmp_path):
    from auv_domp.config import SPECS

    proc = auv_domp('params', '--params', str(CONFIG_DIR / 'default.yaml'), '--set',
                    'mpc.Np=60', '--json')
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert list(rows) == list(SPECS)
    assert rows['mpc.Np']['value'] == 60 and rows['mpc.Np']['default'] == 10
    assert rows['mpc.Ts'] == {'value': 0.2, 'default': 1.0, 'range': '> 0, <= 10',
                              'read_only': True, 'description': SPECS['mpc.Ts'].description}
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    mpc:\n      Np: 0\n')
    proc = auv_domp('params', '--params', str(bad))
    assert proc.returncode == 2
    assert proc.stderr.count('\n') == 1 and 'mpc.Np = 0 must be >= 1' in proc.stderr


def test_version_and_a_compare_without_a_figure():
    proc = auv_domp('--version')
    assert proc.returncode == 0 and proc.stdout.strip() == 'auv-domp 0.1.0'
    samples = CONFIG_DIR.parent / 'bags' / 'samples'
    proc = auv_domp('compare', str(samples / 'paper_A_observer'),
                    str(samples / 'paper_A_no_observer'), '--json')
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out['plot'] is None and len(out['runs']) == 2
