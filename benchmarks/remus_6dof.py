#!/usr/bin/env python3
"""The 3-D DO-MPC on a vehicle it was not written for: a 6-DOF REMUS 100, through the nodes.

Usage: ``.venv/bin/python benchmarks/remus_6dof.py [--duration 200] [--survey] [--out DIR]
[--json]`` (about 100 s on 2 cores; 5 minutes with ``--survey``). The vehicle is Prestero's
six-degree-of-freedom REMUS model (T. Prestero, "Verification of a six-degree of freedom
simulation model for the REMUS autonomous underwater vehicle", MIT/WHOI, 2001: the body
origin at the centre of buoyancy, NED axes, the coefficients of his tables with the
propeller's thrust set to hold the surge speed and his propeller roll moment), integrated
here with RK4 at 0.01 s and driven by its fin angles, 15 deg at most behind a 0.1 s lag. It
rolls, its heave and pitch enter sway and yaw, and the cross added masses couple the planes:
what the package's model neglects (docs/vertical.md). It runs in this process as
``plant_node`` in lockstep with ``observer_node`` and ``mpc_node``, which run as processes
of their own with a ``recorder_node``, in a DDS domain of their own, as ``auv-domp run``
runs them.

The README's three commands, one plane at a time:

1. record a horizontal PRBS (``config/identification.yaml``) with the depth held by the
   vertical DO-MPC on its defaults, and identify the horizontal model;
2. record a vertical zig-zag with that file holding the line, and identify the vertical
   model onto it (``--plane vertical --params``);
3. hold a line at 10 m from 10 m off and 2 m above in a 0.3 m/s current across it and
   0.1 m/s up, with the identified file and with the defaults (``identification.yaml``
   with the vertical plane on).

It prints the identified figures and the errors at the end of each hold. Measured (200 s
each, two runs equal to the bit): held-out heading 0.011 rad and pitch 0.005 rad off
(median); the stern-plane gain 6 % low, the restoring moment 3 % high, the pitch damping
55 % high (of Prestero's, as ratios to the pitch inertia); the identified file ends the hold
under 1e-9 m off the line and 2e-7 m off the depth, pitch within 0.341 rad, roll up to 0.17
rad; the defaults, whose horizontal model is another vehicle's, 50 m off the line (the depth
0.003 m: the vertical defaults are Prestero's). ``--survey`` also flies
``config/survey3d.yaml``'s route with the identified file: every line ends within 3e-7 m in
both planes, pitch within 0.343 rad, 5 horizontal steps of 11600 fell back. A
figure-printing script, not a timed test.

Why one plane at a time: with the PRBS and the zig-zag recorded at once (pitch swinging to
0.43 rad, roll to 0.16) identify refused the horizontal fit, its held-out heading 0.10 rad
off (median). The heading then also turns at ``q sin(roll) / cos(pitch)``, which the
horizontal model does not have: 0.03 rad of it over the 10 s windows; the rest is the fit's
(sway R^2 0.71 against 0.92), the zig-zag's heave and pitch entering sway and yaw. The
vertical fit of that recording was taken (held-out pitch 0.017 rad). (Measured with the
roll added mass mistyped, -0.0141 for -0.0704 kg m^2; not repeated since.)
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from auv_domp import topics  # noqa: E402
from auv_domp.cli import options  # noqa: E402
from auv_domp.config import dump_config  # noqa: E402
from auv_domp.runtime.dds import isolated_dds_environment  # noqa: E402


CONFIG = ROOT / 'config' / 'identification.yaml'

# -- Prestero's REMUS (NED, body origin at the centre of buoyancy; SI units) -------------------
MASS, WEIGHT, BUOYANCY, Z_G = 30.48, 299.0, 306.0, 1.96e-2
I_XX, I_YY, I_ZZ = 0.177, 3.45, 3.45
X_UU, X_UDOT, X_WQ, X_QQ, X_VR, X_RR = -1.62, -0.93, -35.5, -1.93, 35.5, -1.93
Y_VV, Y_RR, Y_UV, Y_VDOT, Y_RDOT, Y_UR, Y_WP, Y_PQ, Y_UUDR = (
    -1310.0, 0.632, -28.6, -35.5, 1.93, 5.22, 35.5, 1.93, 9.64)
Z_WW, Z_QQ, Z_UW, Z_WDOT, Z_QDOT, Z_UQ, Z_VP, Z_RP, Z_UUDS = (
    -131.0, -0.632, -28.6, -35.5, -1.93, -5.22, -35.5, 1.93, -9.64)
K_PP, K_PDOT, K_PROP = -0.130, -0.0704, -0.543
M_WW, M_QQ, M_UW, M_WDOT, M_QDOT, M_UQ, M_VP, M_RP, M_UUDS = (
    3.18, -188.0, 24.0, -1.93, -4.88, -2.0, -1.93, 4.86, -6.15)
N_VV, N_RR, N_UV, N_VDOT, N_RDOT, N_UR, N_WP, N_PQ, N_UUDR = (
    -3.18, -94.0, -24.0, 1.93, -4.88, -2.0, -1.93, -4.86, -6.15)
FIN_MAX, FIN_LAG = math.radians(15.0), 0.1  # rad, s
DT, PERIOD = 0.01, 0.05  # integration step and odometry period, s

_MASS_MATRIX = np.array([
    [MASS - X_UDOT, 0, 0, 0, MASS * Z_G, 0],
    [0, MASS - Y_VDOT, 0, -MASS * Z_G, 0, -Y_RDOT],
    [0, 0, MASS - Z_WDOT, 0, -Z_QDOT, 0],
    [0, -MASS * Z_G, 0, I_XX - K_PDOT, 0, 0],
    [MASS * Z_G, 0, -M_WDOT, 0, I_YY - M_QDOT, 0],
    [0, -N_VDOT, 0, 0, 0, I_ZZ - N_RDOT]])
_MASS_INVERSE = np.linalg.inv(_MASS_MATRIX)


def derivative(s: np.ndarray, rudder: float, stern: float, thrust: float,
               current: np.ndarray) -> np.ndarray:
    """ds/dt of ``s = [x, y, z, roll, pitch, yaw, u, v, w, p, q, r]`` (NED position, m; Euler
    angles, rad; body velocities relative to the water, m/s and rad/s) with the fin angles
    (rad, Prestero's signs), the propeller's ``thrust`` (N) and the ``current`` (NED, m/s)."""
    _, _, _, ph, th, ps, u, v, w, p, q, r = s
    sph, cph, sth, cth, sps, cps = (math.sin(ph), math.cos(ph), math.sin(th), math.cos(th),
                                    math.sin(ps), math.cos(ps))
    net, zw = WEIGHT - BUOYANCY, Z_G * WEIGHT
    forces = np.array([
        -net * sth + X_UU * u * abs(u) + X_WQ * w * q + X_QQ * q * q + X_VR * v * r
        + X_RR * r * r + thrust + MASS * (v * r - w * q - Z_G * p * r),
        net * cth * sph + Y_VV * v * abs(v) + Y_RR * r * abs(r) + Y_UV * u * v + Y_UR * u * r
        + Y_WP * w * p + Y_PQ * p * q + Y_UUDR * u * u * rudder
        + MASS * (w * p - u * r - Z_G * q * r),
        net * cth * cph + Z_WW * w * abs(w) + Z_QQ * q * abs(q) + Z_UW * u * w + Z_UQ * u * q
        + Z_VP * v * p + Z_RP * r * p + Z_UUDS * u * u * stern
        + MASS * (u * q - v * p + Z_G * (p * p + q * q)),
        -zw * cth * sph + K_PP * p * abs(p) + K_PROP - (I_ZZ - I_YY) * q * r
        + MASS * Z_G * (u * r - w * p),
        -zw * sth + M_WW * w * abs(w) + M_QQ * q * abs(q) + M_UW * u * w + M_UQ * u * q
        + M_VP * v * p + M_RP * r * p + M_UUDS * u * u * stern - (I_XX - I_ZZ) * r * p
        - MASS * Z_G * (w * q - v * r),
        N_VV * v * abs(v) + N_RR * r * abs(r) + N_UV * u * v + N_UR * u * r + N_WP * w * p
        + N_PQ * p * q + N_UUDR * u * u * rudder - (I_YY - I_XX) * p * q])
    rotation = np.array([
        [cps * cth, cps * sth * sph - sps * cph, sps * sph + cps * cph * sth],
        [sps * cth, cps * cph + sph * sth * sps, sth * sps * cph - cps * sph],
        [-sth, cth * sph, cth * cph]])
    angles = [p + (q * sph + r * cph) * math.tan(th), q * cph - r * sph, (q * sph + r * cph) / cth]
    return np.concatenate((rotation @ np.array([u, v, w]) + current, angles,
                           _MASS_INVERSE @ forces))


def rk4(s: np.ndarray, dt: float, *inputs) -> np.ndarray:
    """One RK4 step of :func:`derivative` over ``dt`` s."""
    k1 = derivative(s, *inputs)
    k2 = derivative(s + 0.5 * dt * k1, *inputs)
    k3 = derivative(s + 0.5 * dt * k2, *inputs)
    k4 = derivative(s + dt * k3, *inputs)
    return s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


# -- The plant node ----------------------------------------------------------------------------

def remus_plant(context, duration: float, speed: float, start: tuple[float, float],
                depth: float, current: tuple[float, float, float], recorded: bool = False):
    """The REMUS as ``plant_node`` for ``duration`` s of sim time at ``speed`` m/s, starting
    at ``start`` (odom x, y; m) heading along x at ``depth`` m, in ``current`` (odom x, y,
    z up; m/s):
    odometry in REP-103/105 (odom z up, base_link forward-left-up, twist relative to the
    water), ``/clock``, ``joint_states``; fin angles from ``rudder_angle`` and
    ``stern_angle`` (the package's signs are Prestero's: positive rudder turns to port,
    positive stern plane pitches the nose down); in the rclpy ``context``. Paused at t = 0
    until ``mpc_node/ready`` (and where ``recorded``, ``recorder_node/ready``, as ``auv-domp
    run --bag`` waits: without it a recorder that matched the odometry late missed the
    recording's first 29 s, and identify fitted another model; the recorder is ready once it
    has the odometry and both commands of t = 0); then each period waits for both commands
    answering the last odometry."""
    from builtin_interfaces.msg import Time
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock as ClockMsg
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    from auv_domp.ros import qos

    class RemusPlant(Node):
        def __init__(self) -> None:
            super().__init__('plant_node', context=context)
            self.s = np.zeros(12)
            self.s[0], self.s[1], self.s[2], self.s[6] = start[0], -start[1], depth, speed
            self.thrust = -X_UU * speed * speed  # holds the speed in level flight
            self.current = np.array([current[0], -current[1], -current[2]])
            self.t, self.fins, self.fin_mean = 0.0, np.zeros(2), np.zeros(2)
            self.command, self.answered = np.zeros(2), [-1.0, -1.0]
            self.running, self.asked, self.log = False, None, []
            self.odom_pub = self.create_publisher(Odometry, topics.ODOM, qos.PUBLISHER)
            self.joint_pub = self.create_publisher(JointState, topics.JOINT_STATES,
                                                   qos.PUBLISHER)
            self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, qos.CLOCK)
            for k, (topic, joint) in enumerate(((topics.RUDDER_ANGLE, 'rudder'),
                                                (topics.STERN_ANGLE, 'stern_plane'))):
                self.create_subscription(JointState, topic,
                                         lambda msg, k=k, j=joint: self.on_fin(msg, k, j),
                                         qos.COMMAND)
            self.gates = [self.create_client(Trigger, f'{name}/ready') for name in
                          ('mpc_node', 'recorder_node')[:2 if recorded else 1]]
            self.last_publish = self.last_asked = 0.0

        def on_fin(self, msg, k: int, joint: str) -> None:
            if joint in msg.name:
                self.command[k] = msg.position[msg.name.index(joint)]
                stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                self.answered[k] = max(self.answered[k], stamp)

        def tick(self) -> None:
            if not self.running:
                self.wait_for_the_gates()
            elif min(self.answered) >= self.t - 1e-6 and self.t < duration - 1e-9:
                self.advance()
                return
            if time.monotonic() - self.last_publish > PERIOD:
                self.publish()  # paused: the state again, for late joiners

        def wait_for_the_gates(self) -> None:
            """Ask each gate in turn (mpc_node/ready, then recorder_node/ready when recording)
            until every one has said ready, once the controller has answered the paused state;
            then the plant runs."""
            if min(self.answered) < 0.0:
                return
            gate = self.gates[0]
            if (self.asked is None and gate.service_is_ready()
                    and time.monotonic() - self.last_asked > 0.1):
                self.asked, self.last_asked = gate.call_async(Trigger.Request()), time.monotonic()
            elif self.asked is not None and self.asked.done():
                if self.asked.result().success:
                    self.gates.pop(0)
                self.running, self.asked = not self.gates, None

        def advance(self) -> None:
            command = np.clip(self.command, -FIN_MAX, FIN_MAX)
            applied = []
            for _ in range(round(PERIOD / DT)):
                self.fins += (command - self.fins) * (1.0 - math.exp(-DT / FIN_LAG))
                applied.append(self.fins.copy())
                self.s = rk4(self.s, DT, *self.fins, self.thrust, self.current)
            self.fin_mean = np.mean(applied, axis=0)
            self.t = round(self.t + PERIOD, 9)
            self.publish()
            self.log.append([self.t, *self.s])

        def publish(self) -> None:
            self.last_publish = time.monotonic()
            sec = math.floor(self.t + 1e-9)
            stamp = Time(sec=sec, nanosec=round((self.t - sec) * 1e9) % 1_000_000_000)
            self.clock_pub.publish(ClockMsg(clock=stamp))
            x, y, z, roll, pitch, yaw, u, v, w, p, q, r = self.s
            msg = Odometry()
            msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, 'odom', 'base_link'
            position = msg.pose.pose.position
            position.x, position.y, position.z = x, -y, -z  # NED -> z up, y left
            o = msg.pose.pose.orientation
            o.x, o.y, o.z, o.w = quaternion(roll, -pitch, -yaw)
            twist = msg.twist.twist
            twist.linear.x, twist.linear.y, twist.linear.z = u, -v, -w
            twist.angular.x, twist.angular.y, twist.angular.z = p, -q, -r
            self.odom_pub.publish(msg)
            joints = JointState(name=['rudder', 'stern_plane'],
                                position=[float(a) for a in self.fin_mean])
            joints.header.stamp, joints.header.frame_id = stamp, 'base_link'
            joints.effort = [-N_UUDR * u * u * float(self.fin_mean[0]),
                             -M_UUDS * u * u * float(self.fin_mean[1])]
            self.joint_pub.publish(joints)

    return RemusPlant()


def quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the Z-Y-X Euler angles, rad."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


# -- The loop ----------------------------------------------------------------------------------

def fly(params: Path, settings: list[str], duration: float, folder: Path,
        start: tuple[float, float] = (0.0, 0.0), depth: float = 10.0,
        current: tuple[float, float, float] = (0.0, 0.2, 0.0), bag: Path | None = None
        ) -> np.ndarray:
    """``observer_node`` and ``mpc_node`` on the params file ``params`` with the ``--set``
    ``settings`` (and a recorder of the loop's topics into ``bag``) against the REMUS; the
    plant's log ``[t, NED state (12)]`` per period (also written to ``folder/remus.npy``)."""
    import rclpy

    config = options.config_from_args(argparse.Namespace(params=str(params), set=settings))
    folder.mkdir(parents=True, exist_ok=True)
    params_file = dump_config(config, folder / 'params.yaml')
    procs = []
    if bag is not None:
        procs.append(_node(folder, 'recorder_node', '--output', str(bag), '--params-text',
                           str(params_file), '--topics', *recorded(config),
                           '--ready-after', topics.ODOM, topics.RUDDER_ANGLE,
                           topics.STERN_ANGLE, '--ros-args', '-p',
                           'use_sim_time:=true'))
    procs += [_node(folder, name, '--ros-args', '--params-file', str(params_file), '-p',
                    'use_sim_time:=true') for name in ('observer_node', 'mpc_node')]
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        from rclpy.executors import SingleThreadedExecutor
        plant = remus_plant(context, duration, config.vehicle.u, start, depth, current,
                            recorded=bag is not None)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(plant)
        stalled = time.monotonic()
        while plant.t < duration - 1e-9:
            executor.spin_once(timeout_sec=0.001)
            plant.tick()
            if plant.log and plant.log[-1][0] == plant.t:
                stalled = time.monotonic()
            if time.monotonic() - stalled > 60.0:
                raise RuntimeError(f'no answer for 60 s at t = {plant.t:g} s; logs in {folder}')
        log = np.array(plant.log)
        np.save(folder / 'remus.npy', log)
        return log
    finally:
        for proc in reversed(procs):  # the recorder last
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
        rclpy.try_shutdown(context=context)


def recorded(config) -> list[str]:
    """The loop's topics that this loop has: not the plant's truth (the REMUS has no
    disturbance of the package's model), which the recorder would wait for."""
    return [name for name in topics.loop_topics(config)
            if name not in (topics.TRUTH_CURRENT, topics.TRUTH_WRENCH)]


def _node(folder: Path, name: str, *args: str) -> subprocess.Popen:
    log = open(folder / f'{name}.log', 'w')
    return subprocess.Popen([sys.executable, '-m', f'auv_domp.ros.{name}', *args], stdout=log,
                            stderr=subprocess.STDOUT, env=dict(os.environ))


def identify(bag: Path, out: Path, *args: str) -> dict:
    """``auv-domp identify BAG ... --out OUT --json``: its summary, or the refusal."""
    proc = subprocess.run([sys.executable, '-m', 'auv_domp.cli', 'identify', str(bag), *args,
                           '--out', str(out), '--json'], capture_output=True, text=True)
    if proc.returncode:
        return {'refused': proc.stderr.strip().splitlines()[-1]}
    return json.loads(proc.stdout)


def hold_errors(log: np.ndarray, depth: float, window: float = 50.0) -> dict:
    """Cross-track and depth errors of a hold of the x axis at ``depth``: at the end and their
    largest over its last ``window`` s, m."""
    t, e, e_z = log[:, 0], -log[:, 2], depth - log[:, 3]
    last = t > t[-1] - window
    return {'e_final': float(e[-1]), 'e_z_final': float(e_z[-1]),
            'max_abs_e_last': float(np.max(np.abs(e[last]))),
            'max_abs_e_z_last': float(np.max(np.abs(e_z[last]))),
            'max_abs_pitch': float(np.max(np.abs(log[:, 5]))),
            'max_abs_roll': float(np.max(np.abs(log[:, 4])))}


SURVEY = ROOT / 'config' / 'survey3d.yaml'


def survey_settings() -> tuple[list[str], np.ndarray, np.ndarray]:
    """``--set`` items of ``config/survey3d.yaml``'s route (waypoints, depths, envelope,
    acceptance), its waypoints (n, 2) and depths (n,), m."""
    from auv_domp.config import load_config
    config = load_config(SURVEY)
    g, v = config.guidance, config.vertical
    settings = [f'guidance.waypoints={json.dumps(list(g.waypoints))}',
                f'guidance.acceptance_radius={g.acceptance_radius}',
                f'guidance.switch={g.switch}', f'vertical.depths={json.dumps(list(v.depths))}',
                f'vertical.min_depth={v.min_depth}', f'vertical.max_depth={v.max_depth}']
    return settings, np.reshape(g.waypoints, (-1, 2)), np.asarray(v.depths, dtype=float)


def line_end_errors(log: np.ndarray, waypoints: np.ndarray, depths: np.ndarray,
                    before: float) -> list[dict]:
    """Cross-track and depth errors (m) at the end of each survey line (the even legs) that
    the run reached: ``before`` m before the line's end waypoint (where the route switches
    legs or the next leg enters the MPC's horizon, whichever comes first, as the package's
    ``metrics.line_end_samples`` takes them)."""
    x, y, depth = log[:, 1], -log[:, 2], log[:, 3]
    rows = []
    for leg in range(0, len(waypoints) - 1, 2):
        a, b = waypoints[leg], waypoints[leg + 1]
        length = float(np.linalg.norm(b - a))
        d = (b - a) / length
        along = (x - a[0]) * d[0] + (y - a[1]) * d[1]
        across = -(x - a[0]) * d[1] + (y - a[1]) * d[0]
        end = length - before
        on = np.flatnonzero((np.abs(across) < 20.0) & (along <= end) & (along >= 0.0))
        if on.size == 0 or along[on].max() < end - 1.0:  # the run ended before it
            break
        k = on[np.argmax(along[on])]
        rows.append({'leg': leg, 't': float(log[k, 0]), 'e': float(across[k]),
                     'e_z': float(depths[leg] + (depths[leg + 1] - depths[leg])
                                  * along[k] / length - depth[k])})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=200.0,
                        help='sim seconds of each recording and each hold')
    parser.add_argument('--out', type=Path, help='folder of the bags, files and node logs '
                        '(default: a temporary one)')
    parser.add_argument('--survey', action='store_true', help='also fly config/survey3d.yaml\'s '
                        'route with the identified file (about 3 minutes more)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    args = parser.parse_args()
    os.environ.update(isolated_dds_environment(os.environ))  # before rclpy is imported
    out = args.out or Path(tempfile.mkdtemp(prefix='remus_6dof_'))
    say = (lambda text: None) if args.json else (lambda text: print(text, flush=True))
    held_depth = ['vertical.enabled=true', 'vertical.controller=mpc', 'vertical.depth=10.0']
    result: dict = {'folder': str(out)}

    say('1/5 horizontal PRBS, the depth held ...')
    fly(CONFIG, held_depth, args.duration, out / 'prbs', bag=out / 'prbs' / 'bag')
    horizontal = identify(out / 'prbs' / 'bag', out / 'horizontal.yaml')
    result['horizontal'] = _summary(horizontal)
    say(f'  {result["horizontal"]}')
    if 'refused' in horizontal:
        _finish(args, result)
        return
    say('2/5 vertical zig-zag, the line held by the identified file ...')
    fly(out / 'horizontal.yaml', ['vertical.controller=zigzag'], args.duration,
        out / 'zigzag', bag=out / 'zigzag' / 'bag')
    vertical = identify(out / 'zigzag' / 'bag', out / 'identified.yaml', '--plane',
                        'vertical', '--params', str(out / 'horizontal.yaml'))
    result['vertical'] = _summary(vertical)
    say(f'  {result["vertical"]}')
    if 'refused' in vertical:
        _finish(args, result)
        return
    hold = dict(start=(0.0, 10.0), depth=8.0, current=(0.0, 0.3, 0.1))
    for step, (name, params, settings) in enumerate((
            ('identified', out / 'identified.yaml', ['vertical.depth=10.0']),
            ('defaults', CONFIG, held_depth + ['guidance.controller=mpc'])), start=3):
        say(f'{step}/5 hold 10 m depth from 10 m off and 2 m above, {name} file ...')
        result[f'hold_{name}'] = hold_errors(
            fly(params, settings, args.duration, out / f'hold_{name}', **hold), 10.0)
        say(f'  {result[f"hold_{name}"]}')
    if args.survey:
        result['survey'] = survey(out)
        say(f'  {result["survey"]}')
    _finish(args, result)


def survey(out: Path) -> dict:
    """The identified file on the 3-D survey's route from its start (30 m before the first
    waypoint, 5 m above the depth) in 0.3 m/s across and 0.1 m/s up, through the last line's
    end: line-end errors, the largest pitch, roll and depth, the solver fallbacks."""
    settings, waypoints, depths = survey_settings()
    config = options.config_from_args(argparse.Namespace(params=str(out / 'identified.yaml'),
                                                         set=settings))
    u = config.vehicle.u
    length = float(np.sum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1)))
    log = fly(out / 'identified.yaml', settings, math.ceil(1.15 * length / u) + 30.0,
              out / 'survey', start=(-30.0, 0.0), depth=5.0, current=(0.0, 0.3, 0.1),
              bag=out / 'survey' / 'bag')
    proc = subprocess.run([sys.executable, '-m', 'auv_domp.cli', 'analyze',
                           str(out / 'survey' / 'bag'), '--json'], capture_output=True,
                          text=True)
    analyzed = json.loads(proc.stdout) if proc.returncode == 0 else {}
    before = max(config.mpc.Np * config.mpc.Ts * u, config.guidance.acceptance_radius)
    return {'line_ends': line_end_errors(log, waypoints, depths, before),
            'max_abs_pitch': float(np.max(np.abs(log[:, 5]))),
            'max_abs_roll': float(np.max(np.abs(log[:, 4]))),
            'depth': [float(log[:, 3].min()), float(log[:, 3].max())],
            'fallbacks': analyzed.get('solver_failures'),
            'vertical_fallbacks': (analyzed.get('vertical') or {}).get('solver_failures'),
            'max_abs_stern': (analyzed.get('vertical') or {}).get('max_abs_stern')}


def _summary(identified: dict) -> dict:
    if 'refused' in identified:
        return identified
    keep = {k: round(v['value'], 4) for k, v in identified['coefficients'].items()
            if isinstance(v, dict) and 'value' in v}
    return {'coefficients': keep, 'validation': identified['validation']}


def _finish(args: argparse.Namespace, result: dict) -> None:
    if args.json:
        print(json.dumps(result))


if __name__ == '__main__':
    main()
