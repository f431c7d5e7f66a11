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
# The vertical plane recorded at once (issue 21), a vertical zig-zag on a vehicle whose
# vertical coefficients the controller does not know: pitch inertia and damping x0.5, stern
# gain x0.7, restoring moment x1.5; in a vertical current and with a pitch moment.
PRIOR = RECORDING.vertical
VERTICAL = {'vertical.enabled': True, 'vertical.controller': 'zigzag',
            'plant.own_vertical': True, 'vertical.current': 0.1, 'vertical.pitch_moment': 1.5,
            'plant_vertical.pitch_inertia': 0.5 * PRIOR.pitch_inertia,
            'plant_vertical.pitch_damping': 0.5 * PRIOR.pitch_damping,
            'plant_vertical.pitch_damping_quadratic': 0.5 * PRIOR.pitch_damping_quadratic,
            'plant_vertical.stern_gain': 0.7 * PRIOR.stern_gain,
            'plant_vertical.restoring': 1.5 * PRIOR.restoring}


def auv_domp(*args):
    exe = Path(sys.executable).with_name('auv-domp')
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600,
                          env=dict(os.environ))


@pytest.fixture(scope='module')
def identified(tmp_path_factory):
    """The bag of a 200 s PRBS run (and a vertical zig-zag) through the three nodes and the
    recorder, and the params file identified from it."""
    folder = tmp_path_factory.mktemp('identification')
    bag, params = folder / 'prbs', folder / 'identified.yaml'
    both = [item for name, value in VERTICAL.items() for item in ('--set', f'{name}={value}')]
    # In lockstep (the run's plant waits a second for each answer, loop.LOCKSTEP_WAIT): with
    # 4 ticks at x20 on a loaded machine a late command let the plant go on with the held one,
    # so the bag's commands were not what the plant applied; the identified pitch damping
    # came out 11 % low once.
    proc = auv_domp('run', '--params', str(CONFIG_DIR / 'identification.yaml'), '--duration',
                    '200', '--speed', '20', '--bag', str(bag), '--json', *both,
                    '--plot', str(folder / 'run.png'))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout)['unanswered_ticks'] == 0
    proc = auv_domp('identify', str(bag), '--out', str(params), '--plot',
                    str(folder / 'fit.png'), '--json')
    assert proc.returncode == 0, proc.stderr[-3000:]
    return bag, params, json.loads(proc.stdout)


def test_the_fin_angle_sent_is_in_the_trace_and_the_figures(identified):
    # A PRBS run steers by the fin angle: the live trace and the bag's both carry it, and
    # run's figure gets the panel (14.5 in tall at 110 dpi, 12.5 without it).
    import matplotlib.image
    from auv_domp.analysis import read_run

    bag = identified[0]
    run = read_run(bag)
    assert run.fin is not None and run.fin.shape == run.t.shape
    assert np.max(np.abs(run.fin)) == pytest.approx(0.25, abs=1e-9)  # the PRBS amplitude
    assert np.count_nonzero(np.diff(np.sign(run.fin[run.t > 1.0]))) > 10
    height = matplotlib.image.imread(bag.parent / 'run.png').shape[0]
    assert height == round(14.5 * 110)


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


def test_the_vertical_plane_is_identified_and_holds_the_depth_better(identified, tmp_path):
    # Issue 21's mismatch acceptance: the vertical zig-zag of the same bag -> identify
    # --plane vertical -> hold 10 m from 2 m above in the vertical current, against the
    # defaults on the same vehicle (pure simulation; the nodes equal it, test_ros_bags).
    bag, out = identified[0], tmp_path / 'vertical.yaml'
    figure = tmp_path / 'vertical.png'
    proc = auv_domp('identify', str(bag), '--plane', 'vertical', '--out', str(out), '--plot',
                    str(figure), '--json')
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout)
    c, true = summary['coefficients'], load_config(out).plant_vertical
    m_q = c['pitch_inertia']['value']
    assert c['pitch_inertia']['from_prior']  # stern-plane angles: only ratios to m_q
    # Measured 0.7 %, 0.6 %, 0.8 % and 0.5 % off.
    for name in ('stern_gain', 'restoring', 'munk', 'pitch_damping'):
        assert c[name]['value'] / m_q == pytest.approx(
            getattr(true, name) / true.pitch_inertia, rel=0.03), name
    assert summary['validation']['pitch_rad']['median'] < 0.005  # measured 0.0002
    assert summary['plot'] == str(figure) and figure.stat().st_size > 10_000
    # The prior's weight on the moment, in the identified model's units: the law it gives is
    # slower (measured IAE 74.9 m s against 7.22 for the chosen 0.0375).
    assert summary['R'] < PRIOR.R
    hold = ['--set', 'vertical.initial_state=[8.0,0.0,0.0,0.0]', '--set', 'sim.duration=200.0',
            '--json']
    defaults = [item for name, value in {**VERTICAL, 'vertical.controller': 'mpc',
                                         'guidance.controller': 'mpc'}.items()
                for item in ('--set', f'{name}={value}')]
    # Without compiling the two vertical solvers (15 s each): the same steps, in Python.
    env = {'AUV_DOMP_NO_CODEGEN': '1'}
    ours = _simulate('--params', str(out), *hold, env=env)['vertical']
    theirs = _simulate('--params', str(CONFIG_DIR / 'identification.yaml'), *defaults, *hold,
                       env=env)['vertical']
    assert abs(ours['e_z_ss']) < 0.05 and abs(ours['final']['e_z']) < 0.05
    assert ours['depth']['max'] < 10.5 and ours['max_abs_pitch'] <= PRIOR.theta_max + 0.01
    # Measured IAE 7.40 against 12.0 m s (7.41 with two RK4 steps a period).
    assert ours['iae_z'] < 0.8 * theirs['iae_z']


def _simulate(*args, env):
    exe = Path(sys.executable).with_name('auv-domp')
    proc = subprocess.run([str(exe), 'simulate', *args], capture_output=True, text=True,
                          timeout=600, env={**os.environ, **env})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)
