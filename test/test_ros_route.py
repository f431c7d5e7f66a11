"""Issue 7 features in the ROS loop (three node processes, real DDS): a two-leg route, the
ILOS controller in mpc_node, and the feasibility monitor on /diagnostics."""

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

# The turn in 3-D: level at 10 m on the first leg, descending to 15 m along the second (1.4
# deg) and level beyond; the vertical plane does not act on the horizontal one.
TURN = Config().replace(guidance__waypoints=[0.0, 0.0, 200.0, 0.0, 200.0, 200.0],
                        guidance__acceptance_radius=5.0, plant__initial_pose=[0.0, 0.0, 0.0],
                        plant__sway_force=0.0, plant__current=[0.0, 0.1], mpc__Np=20,
                        mpc__Nc=5, sim__duration=220.0, vertical__enabled=True,
                        vertical__depths=[10.0, 10.0, 15.0], vertical__current=0.05,
                        vertical__initial_state=[10.0, 0.0, 0.0, 0.0])


def run(config, tmp_path, *args):
    params = dump_config(config, tmp_path / f'params{abs(hash(args))}.yaml')
    exe = Path(sys.executable).with_name('auv-domp')
    proc = subprocess.run([str(exe), 'run', '--params', str(params), '--speed', '20', '--json',
                           *args], capture_output=True, text=True, timeout=600,
                          env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout)
    assert set(result['exit_codes'].values()) == {0}
    # In lockstep throughout, or the run is not the simulation it is compared with.
    assert result['unanswered_ticks'] == 0
    return result


ILOS = Config().replace(sim__duration=60.0, plant__sway_force=0.0, plant__current=[0.0, 0.3])


@pytest.fixture(scope='module')
def route_and_ilos(tmp_path_factory):
    """The route run and the ILOS run at once, each in a domain of its own (the loop keeps
    in step with its slowest node: sharing the cores slows the runs, it does not change
    them)."""
    base = int(os.environ['ROS_DOMAIN_ID'])
    tmp = tmp_path_factory.mktemp('route')
    with ThreadPoolExecutor(max_workers=2) as pool:
        turn = pool.submit(run, TURN, tmp, '--domain-id', str((base + 40) % 100 + 1))
        ilos = pool.submit(run, ILOS, tmp, '--controller', 'ilos', '--domain-id',
                           str((base + 60) % 100 + 1))
        return turn.result(), ilos.result()


def test_the_loop_follows_a_route_around_the_corner_as_the_simulation(route_and_ilos):
    ros = route_and_ilos[0]
    sim = simulate(TURN)
    # At the end both are on the second (north-bound) leg, near its line.
    assert np.flatnonzero(sim.leg == 1).size > 0
    assert abs(ros['final']['e']) < 0.5
    assert ros['final']['e'] == pytest.approx(sim.metrics()['final']['e'], abs=0.1)
    assert ros['final']['psi'] == pytest.approx(sim.metrics()['final']['psi'], abs=0.02)
    assert ros['max_abs_e'] == pytest.approx(sim.metrics()['max_abs_e'], rel=0.1)
    # The depth profile follows the same legs in mpc_node: level at 15 m at the end, as in the
    # pure simulation. The reference is a function of the progress along the route, which
    # jumps where the leg switches, so the errors at the corner follow the horizontal path
    # and the switching instant, which differ from the simulation's as max |e| does
    # (measured: max |e_z| 0.228 and 0.256 m against 0.269; the bottom equal to 1e-6 m).
    vertical, sim_vertical = ros['vertical'], sim.metrics()['vertical']
    assert abs(vertical['final']['e_z']) < 0.05
    assert vertical['e_z_ss'] == pytest.approx(sim_vertical['e_z_ss'], abs=0.01)
    assert vertical['depth']['max'] == pytest.approx(sim_vertical['depth']['max'], abs=0.01)
    assert 14.9 < vertical['depth']['max'] < 15.3  # 0.13 m past the bottom (measured)
    assert vertical['max_abs_e_z'] < 0.5


def test_mpc_node_runs_the_ilos_baseline(route_and_ilos):
    # A current without the sway force (test_ilos's scenario), where the two controllers part:
    # after 60 s ILOS heads at -0.031 rad and the MPC at -0.137 (simulated; in the paper's
    # scenario both sit at -N_max throughout and end in the same state).
    ros = route_and_ilos[1]
    ilos = simulate(ILOS.replace(guidance__controller='ilos')).metrics()
    mpc = simulate(ILOS).metrics()
    assert ros['controller'] == 'ilos'
    assert ros['final']['psi'] == pytest.approx(ilos['final']['psi'], abs=0.02)
    assert abs(ros['final']['psi'] - mpc['final']['psi']) > 0.08
    assert ros['final']['e'] == pytest.approx(ilos['final']['e'], abs=0.1)
    assert ros['max_abs_N'] <= ros['N_max'] + 1e-12


def test_the_feasibility_monitor_reports_a_line_that_cannot_be_held(tmp_path):
    config = Config().replace(sim__duration=30.0, plant__sway_force=40.0)
    ros = run(config, tmp_path)
    sim = simulate(config).metrics()
    # Every step once the estimate has converged (a few seconds) and the verdict has held
    # for safety.feasibility_delay = 5 s. The plant pauses at the run's end (ros.pause_at),
    # so the status the run's figures come from counts the simulation's steps (instants 0 to
    # 29 s) and the one answering the last sample, at 30 s.
    assert sim['infeasible_steps'] >= 15
    assert ros['control_steps'] == 31
    assert abs(ros['infeasible_steps'] - (sim['infeasible_steps'] + 1)) <= 1
