"""Offline analysis of a recorded run: the metrics of ``simulate``, estimate errors, timing.

Reads a bag without a ROS graph (:class:`auv_domp.recording.reader.BagReader`), rebuilds the
trace exactly as the live loop does (:func:`auv_domp.trace.build_trace`) and computes the
metrics with the one metrics function. The run's parameters (line, vehicle) are taken from the
bag's ``custom_data`` (``auv_domp.params``), written by ``auv-domp run --bag``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import yaml

from auv_domp import safe_yaml
from auv_domp.geometry import pitch_from_quaternion, yaw_from_quaternion
from auv_domp.config import Config, config_from_text
from auv_domp.recording.reader import BagReader
from auv_domp.recording.writer import BagError, EARLY_CUSTOM_DATA
from auv_domp.route import Route
from auv_domp.trace import build_trace, final_diagnostics, trace_metrics, vertical_trace_metrics
from auv_domp.estimation.gate import fin_position, RUDDER_JOINT, STERN_JOINT

if TYPE_CHECKING:
    from auv_domp.identification import Recording

Array = npt.NDArray[np.float64]

CHANNELS = ('w1', 'w2', 'w3', 'w4')
ODOM, TORQUE, DIAGNOSTICS = '/odom', '/rudder_torque', '/diagnostics'
FIN, STERN = '/rudder_angle', '/stern_angle'
ESTIMATE = ('/disturbance/current', '/disturbance/wrench')
TRUTH = ('/truth/disturbance/current', '/truth/disturbance/wrench')


@dataclass
class BagRun:
    """A run decoded from a bag.

    Attributes
    ----------
    t, x, N : the trace (s; [e, psi, v, r]; N m), as in :class:`auv_domp.simulator.SimResult`.
    w_hat, w_true : (stamp (m,), w (m, 4)) estimate and truth at their stamps.
    diagnostics : key/values of the MPC's last diagnostics status.
    config : the run's parameters.
    params_source : where they came from: ``bag`` (stored in it), ``given`` (``--params``) or
        ``defaults`` (neither: the embedded defaults, N_max included).
    truncated : the bag file ended before its summary.
    counts : messages per topic.
    vertical : the vertical plane's metrics (a run with ``vertical.enabled``,
        :func:`auv_domp.trace.vertical_trace_metrics`), else None.
    """

    t: Array
    x: Array
    N: Array
    w_hat: tuple[Array, Array]
    w_true: tuple[Array, Array]
    diagnostics: dict[str, str]
    config: Config
    truncated: bool
    counts: dict[str, int]
    params_source: str = 'bag'
    vertical: dict[str, Any] | None = None


def _stamp(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _mapping(text: str, source: Path) -> dict[str, Any]:
    """The YAML mapping of a bag's metadata ({} when it is not a mapping).

    Raises
    ------
    BagError
        when the text is refused (an alias, too long, too deep) or is not YAML.
    """
    try:
        document = safe_yaml.load(text)
    except yaml.YAMLError as err:
        raise BagError(f'{source}: the bag\'s metadata is refused ({err})') from None
    return document if isinstance(document, dict) else {}


def custom_data(bag: Path, reader: BagReader) -> dict[str, str]:
    """The bag's ``custom_data``: from the embedded metadata, else from metadata.yaml (a
    truncated file has no embedded record)."""
    rosbag2 = reader.metadata.get('rosbag2', {}).get('serialized_metadata')
    if rosbag2:
        return _mapping(rosbag2, bag).get('custom_data') or {}
    meta = (bag if bag.is_dir() else bag.parent) / 'metadata.yaml'
    if meta.is_file():
        info = _mapping(safe_yaml.read(meta), meta).get('rosbag2_bagfile_information', {})
        return info.get('custom_data') or {}
    # A recording cut short: the copy written at its start.
    return dict(reader.metadata.get(EARLY_CUSTOM_DATA, {}))


def _config(bag: Path, custom: dict[str, str], fallback: Config | None
            ) -> tuple[Config, str]:
    """The run's parameters and where they came from (see :class:`BagRun`)."""
    if fallback is not None:
        return fallback, 'given'
    text = custom.get('auv_domp.params')
    if not text:
        return Config(), 'defaults'
    return config_from_text(text, f'{bag} (custom_data auv_domp.params)'), 'bag'


def _disturbances(pairs: dict[float, dict[str, Any]], config: Config) -> tuple[Array, Array]:
    v = config.vehicle
    stamps = sorted(t for t, p in pairs.items() if len(p) == 2)
    w = [[pairs[t]['current'].twist.linear.y, pairs[t]['current'].twist.angular.z,
          pairs[t]['wrench'].wrench.force.y / v.m22, pairs[t]['wrench'].wrench.torque.z / v.m33]
         for t in stamps]
    return np.array(stamps), np.array(w).reshape(-1, 4)


def read_run(bag: str | Path, config: Config | None = None) -> BagRun:
    """Decode the loop's topics of a bag into a :class:`BagRun`.

    Raises
    ------
    BagError
        for a missing or non-MCAP path, or a bag without odometry and torque.
    """
    bag = Path(bag)
    reader = BagReader(bag)
    odometry, torques, statuses, vertical, moments = [], [], [], [], []
    estimates: dict[float, dict[str, Any]] = {}
    truths: dict[float, dict[str, Any]] = {}
    counts: dict[str, int] = {}
    for message in reader.messages():
        counts[message.topic] = counts.get(message.topic, 0) + 1
        if message.topic not in (ODOM, TORQUE, DIAGNOSTICS, *ESTIMATE, *TRUTH):
            continue
        msg = reader.decode(message)
        if message.topic == ODOM:
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            odometry.append((_stamp(msg), p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w),
                             msg.twist.twist.linear.y, msg.twist.twist.angular.z))
            vertical.append((odometry[-1][0], p.x, p.y, p.z,
                             pitch_from_quaternion(q.x, q.y, q.z, q.w), msg.twist.twist.linear.z,
                             msg.twist.twist.angular.y, msg.twist.twist.linear.x))
        elif message.topic == TORQUE:
            torques.append((_stamp(msg), msg.wrench.torque.z))
            moments.append((torques[-1][0], msg.wrench.torque.y))
        elif message.topic == DIAGNOSTICS:
            statuses.extend({kv.key: kv.value for kv in status.values} for status in msg.status
                            if status.name.startswith('mpc_node'))
        else:
            table = estimates if message.topic in ESTIMATE else truths
            part = 'current' if message.topic.endswith('current') else 'wrench'
            table.setdefault(_stamp(msg), {})[part] = msg
    missing = [topic for topic in (ODOM, TORQUE) if not counts.get(topic)]
    if missing:
        raise BagError(f'{bag}: no messages on {", ".join(missing)}; the bag holds '
                       f'{", ".join(sorted(counts)) or "no messages"}')
    custom = custom_data(bag, reader)
    config, source = _config(bag, custom, config)
    route = Route.from_config(config)
    # A bag of `auv-domp run` goes on while the nodes stop: analyse the run's own span.
    end = float(custom['auv_domp.run_duration']) if 'auv_domp.run_duration' in custom else None
    t, x, N = build_trace(odometry, torques, route, end=end)
    diagnostics = final_diagnostics(statuses, t[-1], config.mpc.Ts)
    return BagRun(t=t, x=x, N=N, w_hat=_disturbances(estimates, config),
                  w_true=_disturbances(truths, config), diagnostics=diagnostics, config=config,
                  truncated=reader.truncated, counts=counts, params_source=source,
                  vertical=vertical_trace_metrics(vertical, moments, config, diagnostics, end)
                  if config.vertical.enabled else None)


def estimate_errors(run: BagRun) -> dict[str, dict[str, float | None]]:
    """Per channel: final, RMS and max |estimate - truth| over the common stamps, and the
    error's RMS over the second half of the run (after convergence)."""
    (t_hat, w_hat), (t_true, w_true) = run.w_hat, run.w_true
    common, i_hat, i_true = np.intersect1d(t_hat, t_true, return_indices=True)
    out: dict[str, dict[str, float | None]] = {}
    for k, name in enumerate(CHANNELS):
        if common.size == 0:
            out[name] = {'final': None, 'rms': None, 'max_abs': None, 'rms_second_half': None}
            continue
        err = w_hat[i_hat, k] - w_true[i_true, k]
        late = common >= common[0] + 0.5 * (common[-1] - common[0])
        out[name] = {'final': float(err[-1]), 'rms': float(np.sqrt(np.mean(err ** 2))),
                     'max_abs': float(np.max(np.abs(err))),
                     'rms_second_half': float(np.sqrt(np.mean(err[late] ** 2)))}
    return out


def analyze(bag: str | Path, config: Config | None = None) -> dict[str, Any]:
    """The metrics of ``auv-domp simulate`` for a bag, with estimate errors and timing.

    Solver figures come from the MPC's last diagnostics, as in ``auv-domp run``.
    """
    run = read_run(bag, config)
    metrics = trace_metrics(run.t, run.x, run.N, run.config.vehicle.N_max, run.diagnostics)
    if run.vertical is not None:
        metrics['vertical'] = run.vertical
    metrics['estimate_error'] = estimate_errors(run)
    metrics['truncated'] = run.truncated
    metrics['message_counts'] = run.counts
    metrics['params_source'] = run.params_source
    return metrics


def read_recording(bag: str | Path, config: Config | None = None, kind: str = 'auto'
                   ) -> tuple[Recording, Config]:
    """Odometry and commands of a bag for :func:`auv_domp.identification.identify`, and the
    run's parameters (``config``, else the bag's stored ones, else the defaults).

    ``kind`` picks the command: ``fin`` (``rudder_angle``), ``torque`` (``rudder_torque``) or
    ``auto``: what the simulated plant took (``plant.input``) when the bag stores parameters,
    else the fin angle when the bag has one.

    Raises
    ------
    BagError
        for a missing or non-MCAP path, or a bag without odometry or the chosen command.
    """
    from auv_domp.identification import Recording

    def pose(msg):
        p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
        return (p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w), tw.linear.x, tw.linear.y,
                tw.angular.z)

    odom, command, kind, config = _samples(
        bag, config, kind, pose, lambda msg: msg.wrench.torque.z, FIN, RUDDER_JOINT,
        'identification needs odometry and the {kind} commands', TORQUE)
    return Recording(t=odom[:, 0], pose=odom[:, 1:4], twist=odom[:, 4:7],
                     command_t=command[:, 0], command=command[:, 1], kind=kind), config


def read_vertical_recording(bag: str | Path, config: Config | None = None,
                            kind: str = 'auto'):
    """The vertical odometry and stern-plane commands of a bag for
    :func:`auv_domp.vertical_identification.identify_vertical`, and the run's parameters.

    ``kind``: ``fin`` (``stern_angle``), ``torque`` (``torque.y`` of ``rudder_torque``) or
    ``auto`` (what the plant took, ``plant.input``, when the bag stores parameters, else the
    stern-plane angle when the bag has one).

    Raises
    ------
    BagError
        for a missing or non-MCAP path, or a bag without odometry or the chosen command.
    """
    from auv_domp.vertical_identification import VerticalRecording

    def state(msg):
        p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
        return (p.z, pitch_from_quaternion(q.x, q.y, q.z, q.w), tw.linear.z, tw.angular.y,
                tw.linear.x)

    odom, command, kind, config = _samples(
        bag, config, kind, state, lambda msg: msg.wrench.torque.y, STERN, STERN_JOINT,
        'vertical identification needs odometry and the stern-plane commands (a run with '
        'vertical.enabled)', f'{TORQUE} (torque.y)')
    return VerticalRecording(t=odom[:, 0], state=odom[:, 1:5], u=odom[:, 5],
                             command_t=command[:, 0], command=command[:, 1], kind=kind), config


def _samples(bag: str | Path, config: Config | None, kind: str, odometry_row, torque_of,
             fin_topic: str, fin_joint: str, need: str, torque_topic: str):
    """The odometry rows (stamp, then ``odometry_row(msg)``) and the chosen commands (stamp,
    value: ``torque_of`` of ``rudder_torque``, or ``fin_joint``'s position on ``fin_topic``)
    of a bag, the command kind chosen (``auto``: what the plant took, ``plant.input``, when
    the bag stores parameters, else the fin angle when it has one) and the run's parameters.

    Raises
    ------
    BagError
        for a bag without odometry or the chosen command (``need`` says why both are needed;
        ``{kind}`` in it is filled in).
    """
    bag = Path(bag)
    reader = BagReader(bag)
    odometry, commands = [], {'fin': [], 'torque': []}
    for message in reader.messages():
        if message.topic not in (ODOM, TORQUE, fin_topic):
            continue
        msg = reader.decode(message)
        if message.topic == ODOM:
            odometry.append((_stamp(msg), *odometry_row(msg)))
        elif message.topic == TORQUE:
            commands['torque'].append((_stamp(msg), torque_of(msg)))
        else:
            delta = fin_position(msg.name, msg.position, fin_joint)
            if delta is not None:
                commands['fin'].append((_stamp(msg), delta))
    custom = custom_data(bag, reader)
    stored = 'auv_domp.params' in custom
    config, _ = _config(bag, custom, config)
    if kind == 'auto':
        kind = config.plant.input if stored else ('fin' if commands['fin'] else 'torque')
    topic = fin_topic if kind == 'fin' else torque_topic
    if not odometry or not commands[kind]:
        missing = ', '.join(t for t, have in ((ODOM, odometry), (topic, commands[kind]))
                            if not have)
        raise BagError(f'{bag}: no messages on {missing}; {need.format(kind=kind)}')
    return np.array(odometry), np.array(commands[kind]), kind, config


def read_run_config(bag: str | Path, config: Config | None = None) -> Config:
    """The run's parameters: ``config``, else the bag's stored ones, else the defaults."""
    bag = Path(bag)
    return _config(bag, custom_data(bag, BagReader(bag)), config)[0]
