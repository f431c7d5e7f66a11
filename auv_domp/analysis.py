"""Offline analysis of a recorded run: the metrics of ``simulate``, estimate errors, timing.

Reads a bag without a ROS graph (:class:`auv_domp.recording.reader.BagReader`), rebuilds the
trace exactly as the live loop does (:func:`auv_domp.trace.build_trace`) and computes the
metrics with the one metrics function. The run's parameters (line, vehicle) are taken from the
bag's ``custom_data`` (``auv_domp.params``), written by ``auv-domp run --bag``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Callable, Iterator, NamedTuple, TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import yaml

from auv_domp import safe_yaml
from auv_domp import exciting_part
from auv_domp.geometry import pitch_from_quaternion, yaw_from_quaternion
from auv_domp.config import Config, config_from_text
from auv_domp.metrics import array_blocks
from auv_domp.recording import cdr
from auv_domp.recording.reader import BagMessage, BagReader
from auv_domp.recording.writer import BagError, EARLY_CUSTOM_DATA
from auv_domp.route import Route
from auv_domp.trace import (build_trace, covers_end, held_values, Rows,
                            StatusWindow, trace_metrics, unique_samples,
                            vertical_trace_metrics)
from auv_domp.estimation.gate import fin_position, RUDDER_JOINT, STERN_JOINT

if TYPE_CHECKING:
    from auv_domp.identification import Recording

Array = npt.NDArray[np.float64]

CHANNELS = ('w1', 'w2', 'w3', 'w4')
ODOM, TORQUE, DIAGNOSTICS = '/odom', '/rudder_torque', '/diagnostics'
FIN, STERN = '/rudder_angle', '/stern_angle'
ESTIMATE = ('/disturbance/current', '/disturbance/wrench')
TRUTH = ('/truth/disturbance/current', '/truth/disturbance/wrench')
READ_TYPES = {ODOM: 'nav_msgs/msg/Odometry', TORQUE: 'geometry_msgs/msg/WrenchStamped',
              DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
              FIN: 'sensor_msgs/msg/JointState', STERN: 'sensor_msgs/msg/JointState',
              ESTIMATE[0]: 'geometry_msgs/msg/TwistStamped',
              ESTIMATE[1]: 'geometry_msgs/msg/WrenchStamped',
              TRUTH[0]: 'geometry_msgs/msg/TwistStamped',
              TRUTH[1]: 'geometry_msgs/msg/WrenchStamped'}
"""The topics the analysis reads (their fields straight from the CDR bytes) and their types."""
RUN_TOPICS = (ODOM, TORQUE, FIN, DIAGNOSTICS, *ESTIMATE, *TRUTH)
"""What :func:`read_run` reads."""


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
    fin : (n,) the rudder angle sent on ``rudder_angle`` held at each stamp of ``t``, rad
        (None: a torque-commanded run, no fin angle in the bag).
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
    fin: Array | None = None


def _loop_messages(reader: BagReader, topics: set[str] | None,
                   progress: Callable[[int, int], None] | None) -> Iterator[BagMessage]:
    """The bag's messages (of ``topics``, default all), each of a loop topic checked to be of
    the type the loop publishes (its fields are read straight from the CDR bytes).

    Raises
    ------
    BagError
        for a loop topic of another type.
    """
    for message in reader.messages(topics, progress=progress):
        expected = READ_TYPES.get(message.topic, message.type)
        if message.type != expected:
            raise BagError(f'{reader.path}: {message.topic} holds {message.type}, not '
                           f'{expected}; the analysis reads the topics of the auv_domp loop')
        yield message


def _mpc_statuses(reader: BagReader, message: BagMessage) -> Iterator[dict[str, str]]:
    """The mpc_node statuses of a diagnostics message as dictionaries."""
    for status in reader.decode(message).status:
        if status.name.startswith('mpc_node'):
            yield {kv.key: kv.value for kv in status.values}


def final_status(reader: BagReader, end: float, Ts: float) -> dict[str, str]:
    """:func:`~auv_domp.trace.final_diagnostics` of a bag's MPC statuses for a run ending at
    ``end`` s with control period ``Ts`` s, read again without keeping them."""
    last: dict[str, str] = {}
    for message in _loop_messages(reader, {DIAGNOSTICS}, None):
        for status in _mpc_statuses(reader, message):
            if covers_end(status, end, Ts):
                return status  # the first that covers the end (the rest is not read)
            last = status
    return last


def _damaged(reader: BagReader, message: BagMessage, err: cdr.CdrError) -> BagError:
    """The one-line error for a payload too short for its type."""
    return BagError(f'{reader.path}: the {message.topic} message logged at '
                    f'{message.log_time * 1e-9:.9f} s is damaged ({err})')


def _odometry_row(data: bytes) -> tuple[float, ...]:
    """(stamp, X, Y, Z, yaw, pitch, u, v, w, q, r) of an Odometry payload (s, m, rad, m/s,
    rad/s; REP-103 world and body axes)."""
    t, px, py, pz, qx, qy, qz, qw, vx, vy, vz, wx, wy, wz = cdr.odometry(data)
    return (t, px, py, pz, yaw_from_quaternion(qx, qy, qz, qw),
            pitch_from_quaternion(qx, qy, qz, qw), vx, vy, vz, wy, wz)


# Columns of _odometry_row for the horizontal trace (build_trace) and the vertical one
# (vertical_trace_metrics).
HORIZONTAL_COLUMNS = [0, 1, 2, 4, 7, 10]
VERTICAL_COLUMNS = [0, 1, 2, 3, 5, 8, 9, 6]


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


def _disturbances(current: Rows, wrench: Rows, config: Config) -> tuple[Array, Array]:
    """(stamps, w (m, 4)) at the stamps that have both a current (stamp, linear.y,
    angular.z) and a wrench (stamp, force.y, torque.z) sample, the last of each per stamp."""
    return disturbances(*(unique_samples(rows.array(), 3) for rows in (current, wrench)),
                        config)


def disturbances(current: Array, wrench: Array, config: Config) -> tuple[Array, Array]:
    """:func:`_disturbances` of current and wrench rows already one per stamp in order."""
    v = config.vehicle
    stamps, i, j = np.intersect1d(current[:, 0], wrench[:, 0], return_indices=True)
    w = np.column_stack([current[i, 1], current[i, 2], wrench[j, 1] / v.m22,
                         wrench[j, 2] / v.m33])
    return stamps, w.reshape(-1, 4)


@dataclass
class BagNumbers:
    """The numbers of a bag's loop topics, as :func:`read_numbers` gathered them: per topic
    a store of rows (odometry: :func:`_odometry_row`; torque: (stamp, N, M); fin: (stamp,
    delta); estimates and truth: (stamp, y, z)), the MPC statuses that may describe the end,
    the messages per topic, the run's parameters and span."""

    reader: BagReader
    stores: dict[str, Rows]
    statuses: StatusWindow
    counts: dict[str, int]
    config: Config
    source: str
    end: float | None

    def close(self) -> None:
        """Drop the stores' temporary files."""
        for rows in self.stores.values():
            rows.close()


def read_numbers(bag: str | Path, config: Config | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 spill: int | None = None) -> BagNumbers:
    """Read the loop's topics of a bag once, reporting ``progress(bytes read, file size)``,
    into stores that keep ``spill`` rows in memory (None: all; see
    :class:`~auv_domp.trace.Rows`).

    Raises
    ------
    BagError
        for a missing or non-MCAP path, a loop topic of another type or a message cut
        short, or a bag without odometry and torque.
    """
    bag = Path(bag)
    reader = BagReader(bag)
    widths = {ODOM: 11, TORQUE: 3, FIN: 2, **{topic: 3 for topic in (*ESTIMATE, *TRUTH)}}
    stores = {topic: Rows(width, spill) for topic, width in widths.items()}
    statuses = StatusWindow()  # the MPC's statuses that may describe the end
    counts: dict[str, int] = {}
    try:
        for message in _loop_messages(reader, None, progress):
            counts[message.topic] = counts.get(message.topic, 0) + 1
            if message.topic not in RUN_TOPICS:
                continue
            data = message.data
            if message.topic == ODOM:
                stores[ODOM].append(_odometry_row(data))
            elif message.topic == TORQUE:
                t, _, _, _, _, M, N = cdr.vector_pair_stamped(data)
                stores[TORQUE].append((t, N, M))
            elif message.topic == FIN:
                t, names, positions = cdr.joint_state(data)
                delta = fin_position(names, positions, RUDDER_JOINT)
                if delta is not None:
                    stores[FIN].append((t, delta))
            elif message.topic == DIAGNOSTICS:
                for status in _mpc_statuses(reader, message):
                    statuses.add(status)
            else:  # current: (linear.y, angular.z); wrench: (force.y, torque.z)
                t, _, y, _, _, _, z = cdr.vector_pair_stamped(data)
                stores[message.topic].append((t, y, z))
    except cdr.CdrError as err:
        raise _damaged(reader, message, err) from None
    missing = [topic for topic in (ODOM, TORQUE) if not counts.get(topic)]
    if missing:
        raise BagError(f'{bag}: no messages on {", ".join(missing)}; the bag holds '
                       f'{", ".join(sorted(counts)) or "no messages"}')
    custom = custom_data(bag, reader)
    config, source = _config(bag, custom, config)
    # A bag of `auv-domp run` goes on while the nodes stop: analyse the run's own span.
    end = float(custom['auv_domp.run_duration']) if 'auv_domp.run_duration' in custom else None
    return BagNumbers(reader, stores, statuses, counts, config, source, end)


def read_run(bag: str | Path, config: Config | None = None,
             progress: Callable[[int, int], None] | None = None) -> BagRun:
    """Decode the loop's topics of a bag into a :class:`BagRun`, reporting ``progress(bytes
    read, file size)``.

    Only the numbers are kept, in flat arrays, not the messages, and of the MPC's
    diagnostics the statuses that may describe the end (:class:`~auv_domp.trace.
    StatusWindow`): at the peak, with the trace built, about 420 bytes per odometry sample
    with its command and estimates (measured on 24 h with benchmarks/large_bag.py; the
    figures alone in bounded memory: :mod:`auv_domp.streamed_analysis`).

    Raises
    ------
    BagError
        as :func:`read_numbers`.
    """
    return bag_run(read_numbers(bag, config, progress))


def diagnostics_at(numbers: BagNumbers, end: float) -> dict[str, str]:
    """The MPC status that describes a run ending at ``end`` s (read again when it was
    dropped)."""
    Ts = numbers.config.mpc.Ts
    diagnostics = numbers.statuses.final(end, Ts)
    return final_status(numbers.reader, end, Ts) if diagnostics is None else diagnostics


def bag_run(numbers: BagNumbers) -> BagRun:
    """The :class:`BagRun` of a bag's numbers (in memory)."""
    config, stores, end = numbers.config, numbers.stores, numbers.end
    rows, commands = stores[ODOM].array(), stores[TORQUE].array()
    t, x, N = build_trace(rows[:, HORIZONTAL_COLUMNS], commands[:, :2],
                          Route.from_config(config), end=end)
    diagnostics = diagnostics_at(numbers, t[-1])
    fins = stores[FIN]
    return BagRun(t=t, x=x, N=N, w_hat=_disturbances(*(stores[k] for k in ESTIMATE), config),
                  w_true=_disturbances(*(stores[k] for k in TRUTH), config),
                  diagnostics=diagnostics, config=config,
                  truncated=numbers.reader.truncated, counts=numbers.counts,
                  params_source=numbers.source,
                  vertical=vertical_trace_metrics(rows[:, VERTICAL_COLUMNS], commands[:, [0, 2]],
                                                  config, diagnostics, end)
                  if config.vertical.enabled else None,
                  fin=held_values(t, fins.array()) if len(fins) else None)


def estimate_errors(run: BagRun) -> dict[str, dict[str, float | None]]:
    """Per channel: final, RMS and max |estimate - truth| over the common stamps, and the
    error's RMS over the second half of the run (after convergence)."""
    return error_figures(array_blocks(*estimate_differences(run.w_hat, run.w_true)))


def estimate_differences(w_hat: tuple[Array, Array], w_true: tuple[Array, Array]
                         ) -> tuple[Array, Array]:
    """(stamps (m,), estimate - truth (m, 4)) at the stamps both have."""
    (t_hat, hat), (t_true, true) = w_hat, w_true
    common, i_hat, i_true = np.intersect1d(t_hat, t_true, return_indices=True)
    return common, (hat[i_hat] - true[i_true]).reshape(-1, 4)


def error_figures(blocks: Callable[[], Iterator[tuple[Array, ...]]]
                  ) -> dict[str, dict[str, float | None]]:
    """:func:`estimate_errors` from a source of blocks (stamps (m,), errors (m, 4)) in stamp
    order (:func:`auv_domp.metrics.array_blocks`)."""
    count, first, last = 0, None, None
    squares, largest = np.zeros(len(CHANNELS)), np.full(len(CHANNELS), -np.inf)
    for stamps, err in blocks():
        if first is None:
            first = float(stamps[0])
        for k in range(len(CHANNELS)):
            squares[k] += float(np.sum(err[:, k] ** 2))
            largest[k] = np.maximum(largest[k], np.max(np.abs(err[:, k])))  # NaN stays
        count += len(stamps)
        last = float(stamps[-1]), err[-1]
    if not count:
        return {name: {'final': None, 'rms': None, 'max_abs': None, 'rms_second_half': None}
                for name in CHANNELS}
    start = first + 0.5 * (last[0] - first)
    late, late_squares = 0, np.zeros(len(CHANNELS))
    for stamps, err in blocks():
        if stamps[-1] >= start:
            on = stamps >= start
            late += int(np.sum(on))
            for k in range(len(CHANNELS)):
                late_squares[k] += float(np.sum(err[on, k] ** 2))
    return {name: {'final': float(last[1][k]), 'rms': math.sqrt(squares[k] / count),
                   'max_abs': float(largest[k]),
                   'rms_second_half': math.sqrt(late_squares[k] / late)}
            for k, name in enumerate(CHANNELS)}


def analyze(bag: str | Path, config: Config | None = None) -> dict[str, Any]:
    """The metrics of ``auv-domp simulate`` for a bag, with estimate errors and timing
    (:func:`run_metrics` of :func:`read_run`)."""
    return run_metrics(read_run(bag, config))


def run_metrics(run: BagRun) -> dict[str, Any]:
    """The metrics of ``auv-domp simulate`` for a decoded bag, with estimate errors and timing.

    Solver figures come from the MPC's last diagnostics, as in ``auv-domp run``.
    """
    metrics = trace_metrics(run.t, run.x, run.N, run.config.vehicle.N_max, run.diagnostics)
    if run.vertical is not None:
        metrics['vertical'] = run.vertical
    metrics['estimate_error'] = estimate_errors(run)
    metrics['truncated'] = run.truncated
    metrics['message_counts'] = run.counts
    metrics['params_source'] = run.params_source
    return metrics


def read_recording(bag: str | Path, config: Config | None = None, kind: str = 'auto',
                   progress: Callable[[int, int], None] | None = None,
                   span: tuple[float, float] | None = None) -> tuple[Recording, Config]:
    """Odometry and commands of a bag for :func:`auv_domp.identification.identify`, and the
    run's parameters (``config``, else the bag's stored ones, else the defaults).

    ``kind`` picks the command: ``fin`` (``rudder_angle``), ``torque`` (``rudder_torque``) or
    ``auto``: what the simulated plant took (``plant.input``) when the bag stores parameters,
    else the fin angle when the bag has one. ``span``: (start, duration) s from the first
    odometry stamp, the part kept (default all; a recording of more than
    :data:`~auv_domp.exciting_part.MAX_SAMPLES` odometry samples and commands: its most
    exciting part of that many, :attr:`Recording.part`).

    Raises
    ------
    BagError
        for a missing or non-MCAP path, a bag without odometry or the chosen command, or a
        ``span`` of more than ``MAX_SAMPLES`` odometry samples and commands.
    """
    from auv_domp.identification import Recording

    odom, command, kind, config, part = _samples(
        bag, config, kind, [1, 2, 4, 6, 7, 10], 6, FIN, RUDDER_JOINT,
        'identification needs odometry and the {kind} commands', TORQUE, progress,
        derived=_horizontal_kinematics, span=span)
    return Recording(t=odom[:, 0], pose=odom[:, 1:4], twist=odom[:, 4:7],
                     command_t=command[:, 0], command=command[:, 1], kind=kind,
                     horizontal=odom[:, 7], yaw_rate_scale=odom[:, 8], part=part), config


def _horizontal_kinematics(row: tuple[float, ...]) -> tuple[float, float]:
    """Of an odometry row of :func:`_odometry_row`: the horizontal part of the body velocity
    along the heading, ``u cos(pitch) + w sin(pitch)``, m/s (the surge speed itself for a
    level vehicle), and the yaw-rate scale ``1 / cos(pitch)`` (the heading turns at ``r``
    times it)."""
    pitch = row[5]
    cos = math.cos(pitch)
    return row[6] * cos + row[8] * math.sin(pitch), 1.0 / cos


def read_vertical_recording(bag: str | Path, config: Config | None = None,
                            kind: str = 'auto',
                            progress: Callable[[int, int], None] | None = None,
                            span: tuple[float, float] | None = None):
    """The vertical odometry and stern-plane commands of a bag for
    :func:`auv_domp.vertical_identification.identify_vertical`, and the run's parameters.

    ``kind``: ``fin`` (``stern_angle``), ``torque`` (``torque.y`` of ``rudder_torque``) or
    ``auto`` (what the plant took, ``plant.input``, when the bag stores parameters, else the
    stern-plane angle when the bag has one); ``span`` as in :func:`read_recording`.

    Raises
    ------
    BagError
        as :func:`read_recording`.
    """
    from auv_domp.vertical_identification import VerticalRecording

    odom, command, kind, config, part = _samples(
        bag, config, kind, [3, 5, 8, 9, 6], 5, STERN, STERN_JOINT,
        'vertical identification needs odometry and the stern-plane commands (a run with '
        'vertical.enabled)', f'{TORQUE} (torque.y)', progress, span=span)
    return VerticalRecording(t=odom[:, 0], state=odom[:, 1:5], u=odom[:, 5],
                             command_t=command[:, 0], command=command[:, 1], kind=kind,
                             part=part), config


def _samples(bag: str | Path, config: Config | None, kind: str, odometry_columns: list[int],
             torque_field: int, fin_topic: str, fin_joint: str, need: str, torque_topic: str,
             progress: Callable[[int, int], None] | None = None,
             derived: Callable[[tuple[float, ...]], tuple[float, ...]] | None = None,
             span: tuple[float, float] | None = None):
    """The odometry rows (stamp, then the ``odometry_columns`` of :func:`_odometry_row`, and
    the two values ``derived`` of the row when given) and
    the chosen commands (stamp, value: field ``torque_field`` of
    :func:`auv_domp.recording.cdr.vector_pair_stamped` of ``rudder_torque``, or
    ``fin_joint``'s position on ``fin_topic``) of a bag, the command kind chosen (``auto``:
    what the plant took, ``plant.input``, when the bag stores parameters, else the fin angle
    when it has one), the run's parameters, and the part kept. ``span`` (start, duration),
    s from the first odometry stamp: only the samples within it and the commands in force
    over it are kept (the memory of that part only). Without ``span``, a recording of more
    than :data:`~auv_domp.exciting_part.MAX_SAMPLES` odometry samples and commands is read
    again for its most exciting part (:func:`~auv_domp.exciting_part.most_exciting`),
    returned as the part kept (else None).

    Raises
    ------
    BagError
        for a bag without odometry or the chosen command (``need`` says why both are needed;
        ``{kind}`` in it is filled in), or a ``span`` of more samples than that.
    """
    read = (Path(bag), fin_topic, fin_joint, torque_field, odometry_columns, progress, derived)
    limit = exciting_part.MAX_SAMPLES
    gathered = _gather(*read, span, limit)
    if not gathered.whole and span is not None:
        raise BagError(f'{bag}: the part asked for holds more than {limit} odometry samples '
                       'and commands, more than identification keeps in memory; ask for a '
                       'shorter one (--start, --duration)')
    custom = custom_data(Path(bag), gathered.reader)
    stored = 'auv_domp.params' in custom
    config, _ = _config(Path(bag), custom, config)
    if kind == 'auto':
        kind = config.plant.input if stored else ('fin' if gathered.activity.seen['fin']
                                                  else 'torque')
    part = None
    if not gathered.whole:
        part = _most_exciting(bag, gathered.activity, kind, limit)
        # (twice the limit: the commands before the first odometry sample are not binned)
        gathered = _gather(*read, part, 2 * limit)
        if not gathered.whole:
            raise BagError(f'{bag}: more than {2 * limit} odometry samples and commands fall '
                           f'in its most exciting part ({part[1]:g} s from {part[0]:g} s), '
                           'more than identification keeps in memory')
    odometry, commands = gathered.odometry, gathered.commands[kind]
    topic = fin_topic if kind == 'fin' else torque_topic
    if not len(odometry) or not len(commands):
        missing = ', '.join(t for t, have in ((ODOM, odometry), (topic, commands)) if not have)
        raise BagError(f'{bag}: no messages on {missing}; {need.format(kind=kind)}')
    return odometry.array(), commands.array(gathered.window), kind, config, part


def _most_exciting(bag: str | Path, activity: exciting_part.Activity, kind: str,
                   limit: int) -> tuple[float, float]:
    """:func:`~auv_domp.exciting_part.most_exciting`, its refusal a :class:`BagError`."""
    try:
        return exciting_part.most_exciting(activity, kind, limit)
    except ValueError as err:
        raise BagError(f'{bag}: {err}, more than identification keeps in memory') from None


SPAN_SETTLE = 60.0
"""A span's reading stops once :data:`SPAN_BEYOND` odometry samples in a row are stamped this
long after its end, s (a command of the span arrives within a control period or two)."""

SPAN_BEYOND = 100
"""Odometry samples in a row beyond the span that end its reading (one junk sample stamped
ahead, as a faulty driver sends, does not)."""


class _Gathered(NamedTuple):
    """What one pass of :func:`_gather` kept."""

    odometry: Rows
    commands: dict[str, _SpanCommands]  # by kind
    window: _Span
    activity: exciting_part.Activity
    whole: bool  # every message of the span kept (False: more than the limit)
    reader: BagReader  # with the metadata records met on the way


def _gather(bag: Path, fin_topic: str, fin_joint: str, torque_field: int,
            odometry_columns: list[int], progress, derived, span: tuple[float, float] | None,
            limit: int | None) -> _Gathered:
    """One pass over the bag for :func:`_samples`, keeping the odometry samples and commands
    of ``span`` up to ``limit`` of them; beyond it none are kept and only the recording's
    :class:`~auv_domp.exciting_part.Activity` is counted on. The pass ends
    :data:`SPAN_SETTLE` after the span (:data:`SPAN_BEYOND`)."""
    reader = BagReader(bag)
    columns = [0, *odometry_columns]
    odometry = Rows(len(columns) + (2 if derived is not None else 0))
    window = _Span(span)
    commands = {'fin': _SpanCommands(), 'torque': _SpanCommands()}
    activity, whole, kept, beyond = exciting_part.Activity(), True, 0, 0
    try:
        for message in _loop_messages(reader, {ODOM, TORQUE, fin_topic}, progress):
            if message.topic == ODOM:
                row = _odometry_row(message.data)
                beyond = beyond + 1 if row[0] > window.end + SPAN_SETTLE else 0
                if beyond >= SPAN_BEYOND:  # the rest is beyond the span
                    reader.read_metadata()  # (the records at the file's end, by its index)
                    break
                activity.odometry(row[0])
                if whole and window.holds(row[0], first=True):
                    odometry.append([row[k] for k in columns]
                                    + (list(derived(row)) if derived is not None else []))
                    kept += 1
            else:
                if message.topic == TORQUE:
                    fields = cdr.vector_pair_stamped(message.data)
                    kind, stamp, value = 'torque', fields[0], fields[torque_field]
                else:
                    stamp, names, positions = cdr.joint_state(message.data)
                    kind, value = 'fin', fin_position(names, positions, fin_joint)
                    if value is None:
                        continue
                activity.command(kind, stamp, value)
                if whole and commands[kind].add(window, stamp, value):
                    kept += 1
            if whole and kept > limit:  # none kept from here on: the activity alone
                whole, odometry = False, Rows(odometry.width)
                commands = {'fin': _SpanCommands(), 'torque': _SpanCommands()}
    except cdr.CdrError as err:
        raise _damaged(reader, message, err) from None
    if span is not None and whole and not len(odometry) and window.start is not None:
        part = f'{span[0]:g} s' + (f' for {span[1]:g} s' if math.isfinite(span[1]) else '')
        raise BagError(f'{bag}: no odometry from {part} after the first odometry sample; the '
                       'recording is shorter')
    return _Gathered(odometry, commands, window, activity, whole, reader)


class _Span:
    """The part of a recording to keep: (start, duration) s from its first odometry stamp
    (None: all of it)."""

    def __init__(self, span: tuple[float, float] | None) -> None:
        self.span = span
        self.start: float | None = None if span is not None else -math.inf
        self.end = math.inf

    def holds(self, stamp: float, first: bool = False) -> bool:
        """Whether ``stamp`` (s) is within the span; ``first``: an odometry stamp, the
        first of which fixes the span."""
        if self.start is None:
            if not first:
                return True  # (before the first odometry: kept as the span may start here)
            self.start = stamp + self.span[0]
            self.end = self.start + self.span[1]
        return self.start <= stamp <= self.end


class _SpanCommands:
    """Commands (stamp, value) of a span: those stamped within it, after the one in force at
    its start."""

    def __init__(self) -> None:
        self.rows = Rows(2)
        self.early: list[tuple[float, float]] = []  # before the first odometry (a few)
        self.before: tuple[float, float] | None = None  # the newest before the span

    def add(self, window: _Span, stamp: float, value: float) -> bool:
        """Take a command; whether it added a row (not one in place of the one before)."""
        if window.start is None:
            self.early.append((stamp, value))
        elif stamp < window.start:
            self.before = (stamp, value)
            return False
        elif stamp <= window.end:
            self.rows.append((stamp, value))
        else:
            return False
        return True

    def __len__(self) -> int:
        return len(self.rows) + len(self.early) + (self.before is not None)

    def array(self, window: _Span) -> Array:
        """The rows in arrival order, the one in force at the span's start first."""
        before = [row for row in self.early if row[0] < window.start]
        within = [row for row in self.early if window.start <= row[0] <= window.end]
        first = [self.before] if self.before is not None else before[-1:]
        return np.concatenate((np.array(first + within).reshape(-1, 2), self.rows.array()))


def read_run_config(bag: str | Path, config: Config | None = None) -> Config:
    """The run's parameters: ``config``, else the bag's stored ones, else the defaults (the
    bag's metadata read without its messages)."""
    bag = Path(bag)
    if config is not None:
        return config
    reader = BagReader(bag)
    reader.read_metadata()
    return _config(bag, custom_data(bag, reader), None)[0]
