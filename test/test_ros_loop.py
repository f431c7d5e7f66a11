"""The ROS closed loop: three node processes over real DDS (shared memory, own domain)."""

from concurrent.futures import ThreadPoolExecutor
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from auv_domp.config import Config, dump_config
from auv_domp.simulator import simulate

pytestmark = pytest.mark.ros

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'


def auv_domp(*args):
    exe = Path(sys.executable).with_name('auv-domp')
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600,
                          env=dict(os.environ))


LINE = Config().replace(line__start=[100.0, -50.0], line__end=[-600.0, 650.0],
                        plant__initial_pose=[100.0 - 20.0 / np.sqrt(2), -50.0 - 20.0
                                             / np.sqrt(2), 3 * np.pi / 4],
                        plant__current=[0.0, 0.0], plant__sway_force=0.0, sim__duration=60.0)
"""A line at 135 degrees through (100, -50); the vehicle starts 20 m to its left."""


@pytest.fixture(scope='module')
def paper_and_line(tmp_path_factory):
    """The paper's run and the line's at once, each in a domain of its own (the loop keeps in
    step with its slowest node: sharing the cores slows the runs, it does not change them)."""
    base = int(os.environ['ROS_DOMAIN_ID'])
    params = dump_config(LINE, tmp_path_factory.mktemp('line') / 'line.yaml')
    with ThreadPoolExecutor(max_workers=2) as pool:
        paper = pool.submit(auv_domp, 'run', '--params', str(CONFIG_DIR / 'paper.yaml'),
                            '--duration', '500', '--speed', '25', '--json', '--domain-id',
                            str((base + 40) % 100 + 1))
        line = pool.submit(auv_domp, 'run', '--params', str(params), '--speed', '20',
                           '--json', '--domain-id', str((base + 60) % 100 + 1))
        return paper.result(), line.result()


def test_ros_loop_agrees_with_the_pure_simulation(paper_and_line):
    proc = paper_and_line[0]
    assert proc.returncode == 0, proc.stderr[-3000:]
    ros = json.loads(proc.stdout)
    assert ros['exit_codes'] == {'plant_node': 0, 'observer_node': 0, 'mpc_node': 0}
    # The plant never went on with a held command: the run is the simulation step for step.
    assert ros['unanswered_ticks'] == 0
    sim = simulate(Config()).metrics()
    assert ros['final']['e'] == pytest.approx(sim['final']['e'], abs=0.05)
    for key in ('psi', 'v', 'N'):
        assert ros['final'][key] == pytest.approx(sim['final'][key], rel=0.02), key
    assert abs(ros['e_ss']) < 0.05
    assert ros['max_abs_N'] <= ros['N_max'] + 1e-12
    assert ros['solve_ms']['median'] > 0 and ros['solver_failures'] == 0


def test_mpc_follows_a_line_that_is_not_the_x_axis(paper_and_line):
    proc = paper_and_line[1]
    assert proc.returncode == 0, proc.stderr[-3000:]
    ros = json.loads(proc.stdout)
    assert ros['unanswered_ticks'] == 0
    sim = simulate(LINE).metrics()
    assert ros['final']['e'] == pytest.approx(sim['final']['e'], abs=0.05)
    # From 20 m to the left it crossed the line and is turning back, 3.68 m to the right
    # after 60 s (simulated): the line's frame is the one at 135 degrees.
    assert ros['final']['e'] == pytest.approx(-3.68, abs=0.2)


def test_bad_params_file_exits_nonzero_naming_the_parameter(tmp_path, dds_env):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    mpc:\n      Np: 5\n      Nc: 8\n')
    out_of_range = tmp_path / 'range.yaml'
    out_of_range.write_text('mpc_node:\n  ros__parameters:\n    observer:\n      rate: 5000.0\n')
    cases = ((bad, 'mpc.Nc = 8 must be <= mpc.Np = 5'), (out_of_range, 'observer.rate'))
    for path, name in cases:
        proc = subprocess.run([sys.executable, '-m', 'auv_domp.ros.mpc_node', '--ros-args',
                               '--params-file', str(path)], capture_output=True, text=True,
                              timeout=60, env=dds_env)
        assert proc.returncode == 2, proc.stderr
        assert name in proc.stderr and 'Traceback' not in proc.stderr


@pytest.mark.parametrize('text, message', [
    ('', 'expected a mapping'),
    ('/**:\n  ros__parameters:\n    mpc:\n      NP: 5\n', "unknown parameter 'mpc.NP'"),
    ('/**:\n  ros__parameters:\n    mcp:\n      Np: 5\n', "unknown parameter 'mcp.Np'"),
    ('mcp_node:\n  ros__parameters:\n    mpc:\n      Np: 5\n', "block 'mcp_node' is not"),
    ('/**:\n  ros__parameters:\n    mpc:\n      Ts: 1\n', 'mpc.Ts = 1 must be written with'),
    (None, 'parameter file not found'),
])
def test_nodes_refuse_bad_files_as_simulate_does(tmp_path, dds_env, text, message):
    path = tmp_path / 'params.yaml'
    if text is not None:
        path.write_text(text)
    node = subprocess.run([sys.executable, '-m', 'auv_domp.ros.mpc_node', '--ros-args',
                           '--params-file', str(path)], capture_output=True, text=True,
                          timeout=60, env=dds_env)
    assert node.returncode == 2 and message in node.stderr, node.stderr
    assert len(node.stderr.strip().splitlines()) == 1
    if 'block' not in message:  # simulate merges every block: a node name is no error there
        sim = auv_domp('simulate', '--params', str(path), '--duration', '1')
        assert sim.returncode == 2 and message in sim.stderr, sim.stderr


@pytest.mark.parametrize('node', ['plant_node', 'observer_node', 'mpc_node'])
def test_node_help_prints_usage_and_exits(node, dds_env):
    proc = subprocess.run([sys.executable, '-m', f'auv_domp.ros.{node}', '--help'],
                          capture_output=True, text=True, timeout=60, env=dds_env)
    assert proc.returncode == 0 and proc.stdout.startswith(f'usage: {node}')
    assert 'Topics' in proc.stdout and '--params-file' in proc.stdout
