"""Killing (SIGKILL) and restarting the observer and the MPC of a running loop: the loop
recovers by itself, and a recorder running throughout keeps what it had and goes on. The two
scenarios run at once, each in a ROS domain of its own (most of their time is waiting for
wall-clock timeouts)."""

from concurrent.futures import ThreadPoolExecutor
import math
import os
import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
import numpy as np
import pytest

from auv_domp.config import Config, dump_config
from auv_domp.recording.reader import BagReader
from auv_domp.ros.loop import node_command
from auv_domp.ros.loop import call_until_success
from test_ros_faults import Harness, N_MAX, RELIABLE

pytestmark = pytest.mark.ros

NODES = ('plant_node', 'observer_node', 'mpc_node')


class Loop:
    """The three nodes (and a recorder) as processes, each logging to a file in ``logs``."""

    def __init__(self, params, env, logs, bag=None):
        self.params, self.env, self.logs, self.procs = params, env, logs, {}
        self.recorder = None
        if bag is not None:
            # Ready once the topics the test reads back have reached it: a match seen by the
            # recorder alone did not mean the observer had matched it (in CI the first
            # observer's estimates never reached the bag before its kill).
            self.recorder = self._popen('recorder_node', [
                sys.executable, '-m', 'auv_domp.ros.recorder_node', '--output', str(bag),
                '--ready-after', 'odom', 'disturbance/current', 'rudder_torque',
                '--ros-args', '-p', 'use_sim_time:=true'])
        for name in NODES:
            self.start(name)

    def _popen(self, name, command):
        log = open(self.logs / f'{name}_{len(list(self.logs.iterdir()))}.log', 'w')
        return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=self.env)

    def start(self, name):
        sim_time = 'false' if name == 'plant_node' else 'true'
        self.procs[name] = self._popen(name, node_command(name, self.params, '-p',
                                                          f'use_sim_time:={sim_time}'))

    def kill(self, name, sig=signal.SIGKILL):
        # A node that died by itself before the kill is a failure of its own.
        assert self.procs[name].poll() is None, (name, self.procs[name].returncode,
                                                 self.tail(name))
        self.procs[name].send_signal(sig)
        self.procs[name].wait(timeout=10)

    def tail(self, name):
        path = max(self.logs.glob(f'{name}_*.log'), key=lambda p: p.stat().st_mtime)
        return path.read_text()[-3000:]

    def stop(self):
        codes = {}
        for name, proc in self.procs.items():   # one at a time, as auv-domp run stops them
            proc.send_signal(signal.SIGINT)
            codes[name] = proc.wait(timeout=30)
        if self.recorder is not None:   # last, so that it has every message
            self.recorder.send_signal(signal.SIGINT)
            codes['recorder_node'] = self.recorder.wait(timeout=30)
        return codes


@pytest.fixture(scope='module')
def restarts(tmp_path_factory):
    """The two scenarios' records: (observer and MPC restarted, plant restarted)."""
    base = int(os.environ['ROS_DOMAIN_ID'])
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = [pool.submit(scenario, tmp_path_factory.mktemp(scenario.__name__.strip('_')),
                            (base + offset) % 100 + 1)
                for scenario, offset in ((_observer_and_mpc, 20), (_plant, 30))]
        return [run.result() for run in runs]


def _environment(domain):
    return {**os.environ, 'ROS_DOMAIN_ID': str(domain)}


def _observer_and_mpc(tmp_path, domain):
    dds_env = _environment(domain)
    # Start near the line, in a current but without the paper's sway force (which leaves
    # almost no rudder authority to recover), so that "keeps tracking" shows within seconds.
    config = Config().replace(plant__initial_pose=[0.0, 0.5, -0.04], ros__speed=2.0,
                              plant__sway_force=0.0,
                              ros__diagnostics_period=0.2, safety__odom_timeout=0.5,
                              safety__estimate_timeout=0.5)
    params = dump_config(config, tmp_path / 'params.yaml')
    bag = tmp_path / 'bag'
    harness = Harness(domain)
    odometry = []
    harness.node.create_subscription(Odometry, 'odom', lambda m: odometry.append(
        (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.pose.pose.position.y)), RELIABLE)
    loop = Loop(params, dds_env, tmp_path, bag)
    try:
        def flowing(extra=20):
            count = len(harness.torques)
            return lambda: len(harness.torques) >= count + extra

        harness.spin_until(flowing(), 60, 'commands')
        # The recorder has matched every publisher, received the topics checked below, and
        # has had a second of sim time to record them, before the first kill.
        call_until_success(harness.node, harness.executor, 'recorder_node/ready')
        harness.spin_until(flowing(), 60, 'commands while the recorder records')
        loop.kill('observer_node')
        harness.spin_until(lambda: harness.statuses and harness.statuses[-1][2].get(
            'estimate_stale') == 'True', 10, 'the MPC to notice the missing estimate')
        loop.start('observer_node')
        harness.spin_until(lambda: harness.statuses[-1][2].get('estimate_stale') == 'False',
                           60, 'estimates to return')
        loop.kill('mpc_node')
        loop.start('mpc_node')
        harness.spin_until(flowing(), 60, 'commands from the restarted MPC')
        restarted = len(odometry)
        # A restarted plant is not covered: in some runs its new participant was not matched
        # by all running ones (no odometry at the test node, or no commands at the plant).
        harness.spin_until(flowing(300), 120, 'tracking after the restarts')

        def recovered():
            after = [abs(y) for _, y in odometry[restarted:]]
            return after[-1] < 1.0 and after[-1] < 0.9 * max(after)

        # Under load a restart takes longer, the plant goes on longer with the held command,
        # and the vehicle drifts further before it turns back (alone: back from the first
        # second on; beside two busy processes: 0.54 to 0.62 m in 8 s before turning; in a
        # suite run 6.5 % back from its farthest after 300 commands, where 10 % is asserted):
        # on until then.
        harness.spin_until(recovered, 60, lambda: 'the vehicle to turn back towards the line '
                           f'({[round(abs(y), 3) for _, y in odometry[restarted::20]]})')
    finally:
        codes = loop.stop()
        harness.close()
    return harness.torques, odometry, restarted, codes, bag


def test_observer_and_mpc_killed_and_restarted_mid_run(restarts):
    torques, odometry, restarted, codes, bag = restarts[0]
    assert all(math.isfinite(n) and abs(n) <= N_MAX + 1e-12 for n in torques)
    # Keeps tracking: after the restarts (each about 2 s of wall time, 4 s of sim time without
    # a working observer or controller) the vehicle is brought back to the line.
    after = [abs(y) for _, y in odometry[restarted:]]
    assert after[-1] < 1.0 and after[-1] < 0.9 * max(after), (after[::20], after[-1])
    assert codes == {name: 0 for name in (*NODES, 'recorder_node')}
    # The recorder, running throughout, kept everything: odometry without a gap, estimates
    # and commands from before each kill and from the restarted nodes after it.
    # Header stamps (sim time of the sample each message is for), not the recorder's log
    # times: those follow its own /clock subscription, which may lag.
    stamps = {}
    reader = BagReader(bag)
    topics = {'/odom', '/disturbance/current', '/rudder_torque'}
    for message in reader.messages(topics):
        stamp = reader.decode(message).header.stamp
        stamps.setdefault(message.topic, set()).add(round(stamp.sec + stamp.nanosec * 1e-9, 6))
    odom = np.array(sorted(stamps['/odom']))
    np.testing.assert_allclose(np.diff(odom), 0.05, atol=1e-6)   # every sample, none missing
    for topic in ('/disturbance/current', '/rudder_torque'):
        times = np.array(sorted(stamps[topic]))
        # The plant slows down while nobody answers (ros.command_wait): a gap of a few
        # samples of sim time, where the topic otherwise has one per odometry sample (two or
        # more missing: a CI run's observer kill left 0.3 s, five samples, which the bound of
        # 0.3 s missed by rounding; the MPC's 0.95 s).
        gaps = np.flatnonzero(np.diff(times) > 0.15)
        # ... the kill shows as a gap (what was recorded, should it not):
        assert gaps.size >= 1, (topic, times.size, times[:3], times[-3:],
                                np.max(np.diff(times)) if times.size > 1 else None)
        assert times[-1] > times[gaps[-1]] + 10.0, topic   # ... and recording went on
    # The plant's account says so too: while the MPC was dead, ticks went on with the held
    # command (after ros.command_wait ticks of waiting each), reported as they happened.
    lockstep = [(status.level, {kv.key: kv.value for kv in status.values})
                for message in reader.messages({'/diagnostics'})
                for status in reader.decode(message).status
                if status.name == 'plant_node: lockstep']
    counts = [int(values['unanswered_ticks']) for _, values in lockstep]
    assert counts and counts[-1] > counts[0], counts
    # (The level is a byte field: the bag's reader decodes it as an int.)
    assert DiagnosticStatus.WARN[0] in {level for level, _ in lockstep}, lockstep[-3:]


def _plant(tmp_path, domain):
    dds_env = _environment(domain)
    # A restarted simulator starts its clock and its vehicle again; the observer and the MPC
    # take the new clock after the odometry timeout, and the loop runs on. It starts 3 m off
    # and parallel to the line, where the uncontrolled vehicle stays (and the current carries
    # it away): back on the line means the restarted loop steers it there.
    config = Config().replace(plant__initial_pose=[0.0, 3.0, 0.0], ros__speed=2.0,
                              plant__sway_force=0.0, ros__diagnostics_period=0.2,
                              safety__odom_timeout=0.5, safety__estimate_timeout=0.5)
    params = dump_config(config, tmp_path / 'params.yaml')
    harness = Harness(domain)
    odometry = []
    harness.node.create_subscription(Odometry, 'odom', lambda m: odometry.append(
        (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.pose.pose.position.y)), RELIABLE)
    loop = Loop(params, dds_env, tmp_path)
    try:
        harness.spin_until(lambda: len(odometry) > 100, 60, 'odometry')
        loop.kill('plant_node')
        harness.spin_until(lambda: harness.statuses and harness.statuses[-1][0] == 2, 10,
                           'the MPC to report stale odometry')
        before = len(odometry)
        loop.start('plant_node')
        harness.spin_until(lambda: len(odometry) > before + 100, 60,
                           'odometry from the restarted plant')
        count = len(harness.torques)
        harness.spin_until(lambda: len(harness.torques) > count + 100, 60,
                           'commands for the restarted plant')
        harness.spin_until(lambda: harness.statuses[-1][0] != 2, 10, 'the MPC to resume')
        harness.spin_until(lambda: len(odometry) > before + 40 and all(
            abs(y) < 0.5 for _, y in odometry[-40:]), 60, 'the vehicle back on the line')
    finally:
        codes = loop.stop()
        harness.close()
    return harness.torques, odometry, before, codes


def test_plant_killed_and_restarted_mid_run(restarts):
    torques, odometry, before, codes = restarts[1]
    # The new plant's clock started again, once (its first samples may reach this test node
    # a discovery announcement later, 3 s of wall time). Not at index ``before`` itself: the
    # dead plant's last samples can be taken here after the MPC's stale status (seen with
    # two ROS tests at once: 5.05 s, then 5.1 s from the dead plant).
    backs = [k for k in range(1, len(odometry)) if odometry[k][0] < odometry[k - 1][0]]
    assert len(backs) == 1 and backs[0] >= before, (backs, before)
    assert all(abs(y) < 0.5 for _, y in odometry[-40:])  # brought back to the line
    assert all(math.isfinite(n) and abs(n) <= N_MAX + 1e-12 for n in torques)
    assert codes == {name: 0 for name in NODES}
