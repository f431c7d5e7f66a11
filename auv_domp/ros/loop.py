"""The scripted closed loop: the three nodes as processes, run for a given sim time.

This is the "launch" of auv_domp (the ``launch`` tools are not a PyPI dependency): it writes
the effective parameters to one params file, starts ``plant_node``, ``observer_node`` and
``mpc_node`` as separate processes in an isolated DDS domain, waits until their endpoints are
matched, starts the plant, follows the run on the topics, then stops the nodes (SIGINT, then
SIGTERM, then SIGKILL) and returns the trace for :func:`auv_domp.metrics.compute_metrics`.

The caller must have put the DDS isolation variables (:mod:`auv_domp.runtime.dds`) into
``os.environ`` before this module imported rclpy.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
import numpy as np
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger

from auv_domp import topics
from auv_domp.config import Config, dump_config, SPECS
from auv_domp.ros import conversions
from auv_domp.route import Route
from auv_domp.estimation.gate import fin_position
from auv_domp.trace import (build_trace, covers_end, final_diagnostics, held_values, Rows,
                            StatusWindow, trace_metrics, vertical_trace_metrics)

NODES = ('plant_node', 'observer_node', 'mpc_node')
RECORDER = 'recorder_node'
VIEWER = 'foxglove_node'
READY_TIMEOUT = 60.0
"""Wall seconds allowed for the nodes to start and match their endpoints."""

STALL_TIMEOUT = 30.0
"""Wall seconds without sim-time progress after which a run is given up."""

CALL_TIMEOUT = 2.0
"""Wall seconds to wait for one service answer before calling again."""

STOP_GRACE = (5.0, 3.0)
"""Wall seconds to wait after SIGINT, then after SIGTERM, before the next escalation."""

LOCKSTEP_WAIT = 1.0
"""Wall seconds the plant of a run waits at least for each answer (``ros.command_wait``
raised to as many ticks, within its range): a run is the pure simulation through the nodes only
if the plant never goes on with a held command. With the default 4 ticks (10 ms at x20) the
suite's loaded runs lost step: tests set 100 or 1000 ticks each to keep it."""


class LoopError(RuntimeError):
    """The loop could not be run; the message says which node and why."""


_stop_requested = threading.Event()
"""Set by SIGINT or SIGTERM during :func:`run_loop`; taken between two spins."""


@contextlib.contextmanager
def _signals_as_stop_request():
    """SIGINT and SIGTERM set :data:`_stop_requested` instead of raising where they land.

    A KeyboardInterrupt raised by a signal handler runs at whatever Python code is next; in
    rclpy's C++ message conversion (a generated message class's setter) pybind11 turns it into
    ``RuntimeError: Unable to convert call argument`` and the run died with a traceback instead
    of stopping its nodes (CI, a SIGTERM during a spin). :func:`_spin_until` raises the
    KeyboardInterrupt itself, between spins, where the run's own handling expects it. In a
    thread other than the main one (where handlers cannot be set): nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _stop_requested.clear()
    previous = {sig: signal.signal(sig, lambda *_: _stop_requested.set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        # The request belonged to this run: a later wait in this process (another run, a
        # test's call_until_success) must not take it for its own.
        _stop_requested.clear()


PR_SET_PDEATHSIG = 1
"""prctl option: the signal a process gets when its parent dies (Linux)."""


def _die_with_parent() -> None:
    """In a node process before it runs: SIGTERM when the process that started it dies, so a
    killed ``auv-domp run`` (even SIGKILL) leaves no node behind; SIGTERM is a normal stop of
    every node (the recorder closes its bag). Elsewhere than Linux: nothing."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _popen(command: list[str], log) -> subprocess.Popen:
    """A node process with its output in ``log``, tied to this process's life."""
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ),
                            preexec_fn=_die_with_parent if sys.platform == 'linux' else None)


@dataclass
class LoopTrace:
    """What the run command saw on the topics.

    Attributes
    ----------
    t : (n,) odometry stamps, s.
    x : (n, 4) path-frame states from odometry.
    N : (n,) torque applied at each stamp (the newest command stamped at or before it), N m.
    diagnostics : key/values of the MPC's last diagnostics status.
    exit_codes : exit code of each node process.
    failed_logs : the end of the log of each node that exited non-zero.
    interrupted_at : sim time at which Ctrl-C or SIGTERM stopped the run, s (None: ran to
        the end); the trace and metrics cover the run up to there.
    vertical : the vertical plane's metrics (``vertical.enabled``,
        :func:`auv_domp.trace.vertical_trace_metrics`), else None.
    fin : (n,) the rudder angle sent on ``rudder_angle`` held at each stamp, rad (None: a
        torque-commanded run, no fin angle sent).
    unanswered_ticks : the plant's ticks that went on with a held command because the
        controller's answer did not come in time (its last ``plant_node: lockstep`` status;
        None: no status seen). Above 0 the run left the pure simulation.
    """

    t: np.ndarray
    x: np.ndarray
    N: np.ndarray
    N_max: float
    diagnostics: dict[str, str] = field(default_factory=dict)
    exit_codes: dict[str, int] = field(default_factory=dict)
    failed_logs: dict[str, str] = field(default_factory=dict)
    interrupted_at: float | None = None
    vertical: dict[str, Any] | None = None
    fin: np.ndarray | None = None
    unanswered_ticks: int | None = None

    def metrics(self) -> dict[str, Any]:
        """The metrics of ``auv-domp simulate``, with solver figures from the diagnostics
        (and ``vertical`` with the vertical plane), and ``unanswered_ticks``."""
        metrics = trace_metrics(self.t, self.x, self.N, self.N_max, self.diagnostics)
        metrics['unanswered_ticks'] = self.unanswered_ticks
        if self.vertical is not None:
            metrics['vertical'] = self.vertical
        return metrics


def lockstep_ticks(config: Config, speed: float) -> int:
    """``ros.command_wait`` of a run at ``speed`` times real time: the configured ticks, or
    :data:`LOCKSTEP_WAIT` s of them at the plant's tick (``1 / observer.rate`` s of sim
    time), whichever is more, within the parameter's range."""
    ticks = math.ceil(LOCKSTEP_WAIT * speed * config.observer.rate)
    return min(max(config.ros.command_wait, ticks), int(SPECS['ros.command_wait'].high))


def node_command(name: str, params_file: Path, *extra: str) -> list[str]:
    """Command line that starts one node of this package with a params file."""
    return [sys.executable, '-m', f'auv_domp.ros.{name}', '--ros-args', '--params-file',
            str(params_file), *extra]


def run_loop(config: Config, duration: float, speed: float,
             progress: Callable[[float], None] | None = None,
             bag: str | Path | None = None,
             on_diagnostics: Callable[[dict[str, str]], None] | None = None,
             foxglove: int | None = None) -> LoopTrace:
    """Run the three nodes for ``duration`` simulated seconds at ``speed`` times real time.

    With ``bag``, a ``recorder_node`` records the loop's topics there; it is started first and
    stopped last, so the bag holds the whole run, and it stores the run's parameters.
    ``on_diagnostics`` receives each MPC diagnostics status (key/values) as it arrives.
    ``foxglove``: a ``foxglove_node`` serves the loop's topics live on this port of
    127.0.0.1 (docs/ros.md 'On a vehicle stack').

    Raises
    ------
    LoopError
        when a node exits early or the loop does not become ready in time; the message
        carries the end of that node's stderr.
    """
    # The run manages its nodes itself: observer and MPC configure and activate at start
    # (ros.autostart), whatever the file says for a vehicle's lifecycle manager. In lockstep
    # a silence of the odometry is the simulated plant's own stall (sim time stops with it),
    # never the vehicle's, and the run gives up after STALL_TIMEOUT of it: below that, the
    # MPC's safe command for stale odometry (stamped with the stopped sim time) was taken
    # by the plant as its answer, and a run whose plant stalled 1.5 s ended 0.27 m off the
    # simulation with no tick unanswered.
    config = config.replace(ros__speed=speed, ros__start_paused=True, ros__pause_at=duration,
                            ros__autostart=True, ros__command_wait=lockstep_ticks(config, speed),
                            safety__odom_timeout=max(config.safety.odom_timeout, STALL_TIMEOUT))
    with _signals_as_stop_request(), \
            tempfile.TemporaryDirectory(prefix='auv_domp_run_') as workdir:
        params_file = dump_config(config, Path(workdir) / 'params.yaml')
        names = ((*NODES, RECORDER) if bag is not None else NODES) + (
            (VIEWER,) if foxglove is not None else ())
        logs = {name: open(Path(workdir) / f'{name}.log', 'w+') for name in names}
        procs: dict[str, subprocess.Popen] = {}
        try:
            if bag is not None:
                procs[RECORDER] = _popen(
                    [sys.executable, '-m', f'auv_domp.ros.{RECORDER}', '--output', str(bag),
                     '--params-text', str(params_file),
                     '--topics', *topics.loop_topics(config), '--custom',
                     f'auv_domp.run_duration={duration!r}',
                     '--ready-after', *topics.recording_starts_after(config),
                     '--ros-args', '-p', 'use_sim_time:=true'], logs[RECORDER])
            if foxglove is not None:
                procs[VIEWER] = _popen([sys.executable, '-m', f'auv_domp.ros.{VIEWER}',
                                        '--port', str(foxglove),
                                        '--topics', *topics.loop_topics(config)], logs[VIEWER])
            for name in NODES:
                sim_time = 'false' if name == 'plant_node' else 'true'
                procs[name] = _popen(
                    node_command(name, params_file, '-p', f'use_sim_time:={sim_time}'),
                    logs[name])
            trace = _follow(config, duration, procs, logs, progress, on_diagnostics)
        finally:
            # One node at a time, the recorder last (so that it has every message of the run):
            # a Fast DDS 2.14 participant tearing down while a peer's endpoints are being
            # removed can deadlock (docs/faults.md), which stopping them all at once
            # invited.
            exit_codes = {name: _stop(procs[name]) for name in (*NODES, VIEWER, RECORDER)
                          if name in procs}
            failed_logs = {name: _tail(logs[name]) for name, code in exit_codes.items()
                           if code != 0}
            for log in logs.values():
                log.close()
        trace.exit_codes, trace.failed_logs = exit_codes, failed_logs
        return trace


def _follow(config: Config, duration: float, procs: dict[str, subprocess.Popen],
            logs: dict[str, Any], progress: Callable[[float], None] | None,
            on_diagnostics: Callable[[dict[str, str]], None] | None = None) -> LoopTrace:
    route = Route.from_config(config)
    # Flat rows and a window of statuses: a long run keeps 8 bytes a value, not a tuple of
    # Python floats a sample nor every diagnostics status.
    odometry = Rows(6)  # (stamp, X, Y, yaw, v, r)
    torques, moments = Rows(2), Rows(2)  # (stamp, N), (stamp, M)
    vertical = Rows(8)  # (stamp, X, Y, Z, pitch, w, q, u)
    fins = Rows(2)  # (stamp, rudder angle)
    statuses = StatusWindow()
    plant: dict[str, str] = {}  # the plant's newest lockstep status
    newest = {'odometry': 0.0, 'torque': -math.inf}  # stamps, s

    def on_odom(msg: Odometry) -> None:
        stamp = conversions.to_seconds(msg.header.stamp)
        pose_twist = conversions.pose_twist(msg)
        odometry.append((stamp, *pose_twist))
        newest['odometry'] = max(newest['odometry'], stamp)
        if config.vertical.enabled:
            vertical.append((stamp, *pose_twist[:2], *conversions.vertical_state(msg),
                             msg.twist.twist.linear.x))

    def on_torque(msg: WrenchStamped) -> None:
        stamp = conversions.to_seconds(msg.header.stamp)
        torques.append((stamp, msg.wrench.torque.z))
        moments.append((stamp, msg.wrench.torque.y))
        newest['torque'] = max(newest['torque'], stamp)

    def on_fin(msg: JointState) -> None:
        delta = fin_position(msg.name, msg.position)
        if delta is not None:
            fins.append((conversions.to_seconds(msg.header.stamp), delta))

    def diagnostics_arrived(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith('mpc_node'):
                values = {kv.key: kv.value for kv in status.values}
                statuses.add(values)
                if on_diagnostics is not None:
                    on_diagnostics(values)
            elif status.name.startswith('plant_node'):
                plant.clear()
                plant.update((kv.key, kv.value) for kv in status.values)

    context = rclpy.context.Context()
    # rclpy's own handlers would take SIGINT and SIGTERM from _signals_as_stop_request.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Node('auv_domp_run', context=context)
    # The EventsExecutor, as the nodes': with the SingleThreadedExecutor this process took
    # 11 s of CPU over a 300 s paper run at x100 (the nodes 9-10 s each, on two cores), 6 s
    # with it, and the run went from x13-14 to x16.
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    every = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    interrupted_at = None
    try:
        node.create_subscription(Odometry, topics.ODOM, on_odom, every)
        node.create_subscription(WrenchStamped, topics.RUDDER_TORQUE, on_torque, every)
        node.create_subscription(JointState, topics.RUDDER_ANGLE, on_fin, every)
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, diagnostics_arrived,
                                 every)
        start = node.create_client(Trigger, 'plant_node/start')
        recorder_ready = node.create_client(Trigger, f'{RECORDER}/ready')

        recorder = 1 if RECORDER in procs else 0
        # The recorder and the viewer subscribe to every loop topic: counted, or either could
        # stand in for a node's subscription.
        listeners = recorder + (1 if VIEWER in procs else 0)
        own = (topics.ODOM, topics.RUDDER_TORQUE, topics.RUDDER_ANGLE)
        wanted = topics.expected_subscribers(config, own=own, listeners=listeners)

        def ready() -> bool:
            return (all(node.count_subscribers(name) >= count for name, count in wanted.items())
                    and node.count_publishers(topics.RUDDER_TORQUE) >= 1
                    and start.service_is_ready()
                    and (not recorder or recorder_ready.service_is_ready()))

        _spin_until(executor, ready, READY_TIMEOUT, procs, logs, 'the nodes to start')
        # The plant refuses to start until the controller's first command reached it. Every
        # trace must hold the paused plant's samples too: a reader matched while the writer
        # has not matched it yet misses the first ones (the recorder did, and analyze's e_ss
        # differed from the run's), so this one and the recorder wait for messages.
        _spin_until(executor, lambda: bool(torques) and bool(odometry), READY_TIMEOUT, procs,
                    logs, "the controller's first command and the plant's odometry")
        # Likewise the observer's estimates must have reached the controller, or its first
        # seconds are planned without them, and the fin reports both observers book.
        call_until_success(node, executor, 'observer_node/ready', procs, logs)
        call_until_success(node, executor, 'mpc_node/ready', procs, logs)
        if recorder:
            call_until_success(node, executor, f'{RECORDER}/ready', procs, logs)
        call_until_success(node, executor, 'plant_node/start', procs, logs)

        # The loop runs as fast as the nodes answer (on 2 cores about x5 to x7 whatever
        # ros.speed asks), so a run fails when sim time stops advancing, not after a time
        # computed from the requested speed.
        advanced = [0.0, time.monotonic()]  # sim time seen, wall time it was first seen

        def done() -> bool:
            now = newest['odometry']
            if now > advanced[0]:
                advanced[:] = [now, time.monotonic()]
            elif time.monotonic() - advanced[1] > STALL_TIMEOUT:
                raise LoopError(f'sim time stopped at {now:g} s for {STALL_TIMEOUT:g} s of wall '
                                'time; node logs:\n' + '\n'.join(
                                    f'--- {n}\n{_tail(log)}' for n, log in logs.items()))
            if progress is not None and odometry:
                progress(min(1.0, now / duration))
            return bool(odometry) and now >= duration - 1e-9

        try:
            _spin_until(executor, done, math.inf, procs, logs, f'{duration:g} s of sim time')
        except KeyboardInterrupt:
            # Stopped by the user: what ran is still a run, with its metrics.
            if not odometry:
                raise
            interrupted_at = duration = newest['odometry']
        # The command answering the last odometry (the MPC answers each one), one more
        # diagnostics message, so that torque and solver figures cover the whole run, and the
        # plant's account of the run (sent when it pauses at the end: paused after ticks; its
        # sim_time has six digits only).
        _spin_until(executor, lambda: newest['torque'] >= duration - 1e-9 and any(
            covers_end(s, duration, config.mpc.Ts) for s in statuses.statuses)
            and plant.get('running') == 'False' and int(plant.get('ticks', 0)) > 0,
            # After Ctrl-C from a terminal the nodes got it too and may be gone already.
            1.0 if interrupted_at is not None else 10.0,
            {} if interrupted_at is not None else procs, logs,
            # A stop request during this bounded wait is taken by the stop that follows it.
            'the final command and diagnostics', required=False, interruptible=False)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)

    t, x, N = build_trace(odometry.array(), torques.array(), route, end=duration)
    # (None only for a status stamped well past the run's end, which a paused plant does
    # not give: then the newest statuses.)
    diagnostics = (statuses.final(duration, config.mpc.Ts)
                   or final_diagnostics(statuses.statuses, duration, config.mpc.Ts))
    return LoopTrace(t=t, x=x, N=N, N_max=config.vehicle.N_max, diagnostics=diagnostics,
                     interrupted_at=interrupted_at,
                     vertical=vertical_trace_metrics(vertical.array(), moments.array(), config,
                                                     diagnostics, end=duration)
                     if vertical else None,
                     fin=held_values(t, fins.array()) if fins else None,
                     unanswered_ticks=int(plant['unanswered_ticks']) if plant else None)


def call_until_success(node: Node, executor, service: str,
                       procs: dict[str, subprocess.Popen] | None = None,
                       logs: dict[str, Any] | None = None,
                       timeout: float = READY_TIMEOUT) -> None:
    """Call a Trigger service until it answers success (``timeout`` wall seconds at most).

    The services called here are idempotent, so a call whose answer does not come within
    CALL_TIMEOUT is made again: Fast DDS drops a response whose writer has not yet matched
    the client ("failed to send response (timeout)"), seen right after discovery. A process
    of ``procs`` that exits meanwhile ends the wait with its log (``logs``).

    Raises
    ------
    LoopError
        when the service has not succeeded within ``timeout`` or a process exited.
    """
    procs, logs = procs or {}, logs or {}
    client = node.create_client(Trigger, service)
    deadline = time.monotonic() + timeout
    message = 'no answer'
    while time.monotonic() < deadline:
        _spin_until(executor, client.service_is_ready, max(deadline - time.monotonic(), 0.0),
                    procs, logs, service)
        future = client.call_async(Trigger.Request())
        _spin_until(executor, future.done, CALL_TIMEOUT, procs, logs, f'{service} to answer',
                    required=False)
        if future.done():
            if future.result().success:
                return
            message = future.result().message
        else:
            client.remove_pending_request(future)
        _spin_until(executor, lambda: False, 0.1, procs, logs, '', required=False)
    raise LoopError(f'{service} did not succeed within {timeout:g} s: {message}')


def _spin_until(executor, condition: Callable[[], bool], timeout: float,
                procs: dict[str, subprocess.Popen], logs: dict[str, Any], what: str,
                required: bool = True, interruptible: bool = True) -> None:
    """Spin until ``condition()`` holds.

    Raises LoopError when a node exits or (``required``) ``timeout`` wall seconds pass, and
    (``interruptible``) KeyboardInterrupt when SIGINT or SIGTERM asked the run to stop."""
    deadline = time.monotonic() + timeout
    while not condition():
        if interruptible and _stop_requested.is_set():
            raise KeyboardInterrupt
        for name, proc in procs.items():
            if proc.poll() is not None:
                raise LoopError(f'{name} exited with code {proc.returncode} while waiting for '
                                f'{what}:\n{_tail(logs[name])}')
        if time.monotonic() > deadline:
            if not required:
                return
            raise LoopError(f'timed out after {timeout:g} s waiting for {what}; node logs:\n'
                            + '\n'.join(f'--- {n}\n{_tail(log)}' for n, log in logs.items()))
        executor.spin_once(timeout_sec=0.05)


def _tail(log, lines: int = 20) -> str:
    log.flush()
    log.seek(0)
    return ''.join(log.readlines()[-lines:])


def _stop(proc: subprocess.Popen) -> int:
    """SIGINT a node, then SIGTERM, then SIGKILL while it is still running; its exit code."""
    for sig, grace in ((signal.SIGINT, STOP_GRACE[0]), (signal.SIGTERM, STOP_GRACE[1]),
                       (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            break
        proc.send_signal(sig)
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            pass
    return proc.returncode
