"""On a vehicle the controller does not know (issue 11's acceptance): record a PRBS
manoeuvre through the ROS loop to a bag, identify the model from it with ``auv-domp
identify``, and hold the line in a 0.5 m/s cross current with the identified params file
through the ROS loop. The paper's file on the same vehicle, in the pure simulation, rings
where the identified file settles."""

import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from auv_domp.config import config_from_flat, flatten, load_config
from auv_domp.simulator import simulate

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'
RECORDING = load_config(CONFIG_DIR / 'identification.yaml')
CROSS_CURRENT = ('plant.current=[0.0,0.5]', 'plant.initial_pose=[0.0,10.0,0.5236]')


def auv_domp(*args):
    exe = Path(sys.executable).with_name('auv-domp')
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600,
                          env=dict(os.environ))


@pytest.fixture(scope='module')
def identified(tmp_path_factory):
    """The bag of a 200 s PRBS run through the three nodes and the recorder, and the
    params file identified from it."""
    folder = tmp_path_factory.mktemp('identification')
    bag, params = folder / 'prbs', folder / 'identified.yaml'
    proc = auv_domp('run', '--params', str(CONFIG_DIR / 'identification.yaml'), '--duration',
                    '200', '--speed', '20', '--bag', str(bag), '--json')
    assert proc.returncode == 0, proc.stderr[-3000:]
    proc = auv_domp('identify', str(bag), '--out', str(params), '--plot',
                    str(folder / 'fit.png'), '--json')
    assert proc.returncode == 0, proc.stderr[-3000:]
    return bag, params, json.loads(proc.stdout)


def test_identify_recovers_the_vehicle_from_the_recorded_bag(identified):
    _, params, summary = identified
    true, c = RECORDING.plant_vehicle, summary['coefficients']
    m33 = c['m33']['value']
    assert c['m33']['from_prior']  # fin commands: only k/m33 is identifiable
    assert c['k']['value'] / m33 == pytest.approx(true.rudder_gain / true.m33, rel=0.05)
    # The linear yaw damping trades with the Munk coefficient (u v follows r in a turn):
    # their sum at the recorded turns is what the data fix; 200 s leave it within 15 %. (From
    # 150 s, k/m33 scattered 4.7-5.9 % low over four runs: too short for a 5 % bound; 200 s
    # gave -0.4 %.)
    assert c['d33']['value'] / m33 == pytest.approx(true.d33 / true.m33, rel=0.15)
    assert summary['fin_time_constant'] == pytest.approx(true.fin_time_constant, rel=0.25)
    assert summary['validation']['position_m']['p95'] < 0.3
    config = load_config(params)
    assert config.vehicle.coefficients == 'direct' and config.guidance.controller == 'mpc'
    assert config.plant.own_vehicle  # the recording's plant is kept: simulate runs it as is
    assert Path(summary['plot']).is_file()


def test_identify_takes_the_command_it_is_told_to(identified):
    # The bag holds both commands; --input picks one: with the torque the yaw inertia is
    # identified (the rudder gain is the prior's), with the fin angle only k/m33 is.
    bag = identified[0]
    torque = json.loads(auv_domp('identify', str(bag), '--input', 'torque', '--json').stdout)
    fin = json.loads(auv_domp('identify', str(bag), '--input', 'fin', '--json').stdout)
    assert not torque['coefficients']['m33']['from_prior']
    assert torque['coefficients']['k']['from_prior']
    assert fin['coefficients']['m33']['from_prior'] and not fin['coefficients']['k']['from_prior']
    assert torque['actuator_limit']['parameter'] == 'vehicle.torque_limit'
    assert fin['actuator_limit']['parameter'] == 'vehicle.delta_max'


def test_identified_file_holds_the_line_in_a_half_metre_current(identified):
    _, params, _ = identified
    args = [item for pair in zip(['--set'] * 2, CROSS_CURRENT) for item in pair]
    proc = auv_domp('run', '--params', str(params), *args, '--duration', '100', '--speed',
                    '10', '--json')
    assert proc.returncode == 0, proc.stderr[-3000:]
    ros = json.loads(proc.stdout)
    assert abs(ros['e_ss']) < 0.05
    assert ros['settling_time'] is not None and ros['settling_time'] < 80.0
    # Never beyond the plant's limit: the published fin angle N / (k u^2) within its
    # delta_max, the identified k being what the torque is measured in.
    config = load_config(params)
    assert ros['max_abs_N'] <= config.vehicle.N_max * (1 + 1e-9)
    assert config.vehicle.fin_angle(ros['max_abs_N'], 2.0) <= RECORDING.plant_vehicle.delta_max


def test_paper_file_on_the_same_vehicle_rings_in_the_simulation(identified):
    # The same vehicle, current and start, in the pure simulation (the ROS loop is the
    # simulation step for step, test_ros_loop): the paper's file (its time constants, Ts = 1 s)
    # rings for minutes where the identified one settles.
    scenario = {'plant.current': [0.0, 0.5], 'plant.initial_pose': [0.0, 10.0, 0.5236],
                'sim.duration': 150.0}
    paper = flatten(load_config(CONFIG_DIR / 'paper.yaml'))
    paper.update({name: value for name, value in flatten(RECORDING).items()
                  if name.startswith(('plant.', 'plant_vehicle.'))})
    paper.update({**scenario, 'vehicle.u': 2.0})
    baseline = simulate(config_from_flat(paper))
    ours = flatten(load_config(identified[1]))
    ours.update(scenario)
    run = simulate(config_from_flat(ours))
    late = run.t > 100.0
    assert np.max(np.abs(run.x[late, 0])) < 0.05
    assert np.max(np.abs(baseline.x[late, 0])) > 0.5
    assert baseline.metrics()['iae'] > 1.2 * run.metrics()['iae']


def test_identify_refuses_a_run_without_excitation():
    sample = Path(__file__).resolve().parents[1] / 'bags' / 'samples' / 'paper_A_observer'
    proc = auv_domp('identify', str(sample))
    assert proc.returncode == 2
    assert 'reversed only' in proc.stderr and 'zigzag' in proc.stderr
    assert 'Traceback' not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
