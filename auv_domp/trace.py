"""A run's trace from timestamped samples, the same for the live loop and for bags.

Odometry samples are (stamp, X, Y, yaw, v, r) in the world frame; torque samples are
(stamp, N). The trace keeps one odometry sample per stamp (a paused plant repeats its first
state) and gives each the torque held at that instant: the newest command stamped at or
before it (zero-order hold; zero before the first command; of one stamp, the first).
"""

from __future__ import annotations

from array import array
import math
import os
import tempfile
from typing import Any, Iterator, Sequence

import numpy as np
import numpy.typing as npt

from auv_domp.metrics import compute_metrics, vertical_metrics
from auv_domp.route import LegTracker, Route
from auv_domp.vertical_route import DepthProfile

Array = npt.NDArray[np.float64]

STAMP_TOLERANCE = 1e-9
"""Stamps closer than this are one instant, s."""
BLOCK = 4096
"""Samples converted to Python floats at a time when walking a trace."""


class Rows:
    """Rows of floats gathered one at a time into a flat ``array('d')`` (8 bytes a value, not a
    Python float object each: a tuple of six floats is about 200 bytes), as an (n, width)
    array at the end, or read back in blocks.

    With ``spill`` (rows) the rows beyond that many go to an anonymous temporary file as
    they come, so that gathering a recording of any length takes ``spill`` rows of memory;
    :meth:`blocks` reads them back a block at a time.
    """

    def __init__(self, width: int, spill: int | None = None) -> None:
        self.width = width
        self.values = array('d')
        self._spill = spill
        self._file: Any = None
        self._spilled = 0  # rows in the file

    def append(self, row: Sequence[float]) -> None:
        self.values.extend(row)
        self._spill_full()

    def extend(self, block: Array) -> None:
        """Append the rows of a (m, width) array."""
        self.values.frombytes(np.ascontiguousarray(block, dtype=float).tobytes())
        self._spill_full()

    def _spill_full(self) -> None:
        if self._spill is not None and len(self.values) >= self._spill * self.width:
            if self._file is None:
                self._file = tempfile.TemporaryFile()
            self.values.tofile(self._file)
            self._file.flush()
            self._spilled += len(self.values) // self.width
            self.values = array('d')

    def __len__(self) -> int:
        return self._spilled + len(self.values) // self.width

    def array(self) -> Array:
        """All rows, (n, width) (read into memory when they were spilled)."""
        tail = np.frombuffer(self.values, dtype=float).reshape(-1, self.width)
        if not self._spilled:
            return tail
        return np.concatenate(list(self.blocks(len(self))))

    def blocks(self, rows: int) -> Iterator[Array]:
        """The rows in order, ``rows`` at a time (only the last block shorter)."""
        pending: list[Array] = []
        held = 0
        for piece in self._pieces(rows):
            while len(piece):
                take = piece[:rows - held]
                pending.append(take)
                held += len(take)
                piece = piece[len(take):]
                if held == rows:
                    yield pending[0] if len(pending) == 1 else np.concatenate(pending)
                    pending, held = [], 0
        if held:
            yield pending[0] if len(pending) == 1 else np.concatenate(pending)

    def _pieces(self, rows: int) -> Iterator[Array]:
        """The spilled rows read ``rows`` at a time, then the rows in memory."""
        size, stored = rows * self.width * 8, self._spilled * self.width * 8
        for offset in range(0, stored, size):
            data = os.pread(self._file.fileno(), min(size, stored - offset), offset)
            yield np.frombuffer(data, dtype=float).reshape(-1, self.width)
        yield np.frombuffer(self.values, dtype=float).reshape(-1, self.width)

    def close(self) -> None:
        """Drop the temporary file."""
        if self._file is not None:
            self._file.close()
            self._file, self._spilled = None, 0


def held_values(stamps: npt.ArrayLike, samples: npt.ArrayLike) -> Array:
    """The value of a zero-order-held signal given as (stamp, value) rows, in arrival order, at
    each of ``stamps``. Of several samples with one stamp the first counts: the command
    answering that odometry; the later ones repeat it, except the stale-odometry command of an
    MPC whose sim clock stopped with a paused plant, which came after the run had ended."""
    samples = np.asarray(samples, dtype=float).reshape(-1, 2)
    times, first = np.unique(samples[:, 0], return_index=True)
    values = samples[first, 1]
    index = np.searchsorted(times, np.asarray(stamps, dtype=float) + STAMP_TOLERANCE,
                            side='right') - 1
    return np.where(index >= 0, values[np.maximum(index, 0)] if values.size else 0.0, 0.0)


def unique_samples(samples: npt.ArrayLike, width: int, end: float | None = None) -> Array:
    """Rows (stamp, ...) of ``width`` values up to ``end`` s, sorted by stamp, one per stamp
    (of several, the last: a paused plant repeats its state)."""
    rows = np.asarray(samples, dtype=float).reshape(-1, width)
    if end is not None and rows.size and rows[:, 0].max() > end + STAMP_TOLERANCE:
        rows = rows[rows[:, 0] <= end + STAMP_TOLERANCE]
    if np.all(rows[1:, 0] > rows[:-1, 0]):
        return rows  # already one per stamp in order (a long recording: no copy)
    _, last = np.unique(rows[::-1, 0], return_index=True)
    return rows[::-1][last]


def build_trace(odometry: npt.ArrayLike, torques: npt.ArrayLike, route: Route,
                end: float | None = None) -> tuple[Array, Array, Array]:
    """(t (n,), x (n, 4) path-frame states, N (n,) held torque) up to ``end`` seconds, from
    odometry rows (stamp, X, Y, yaw, v, r) and torque rows (stamp, N).

    The states are taken against the active leg of ``route``, switched by its rule along the
    samples as the nodes switch it."""
    samples = unique_samples(odometry, 6, end)
    x = path_states(LegTracker(route), samples)
    t = samples[:, 0].copy()
    return t, x, held_values(t, torques)


def path_states(tracker: LegTracker, samples: Array) -> Array:
    """The path-frame states (n, 4) of odometry samples (stamp, X, Y, yaw, v, r) in order,
    against the leg ``tracker`` has active, switched along them."""
    x = np.empty((len(samples), 4))
    for start in range(0, len(samples), BLOCK):
        # Python floats, a block at a time (the whole list of a long recording is 250 B a
        # sample).
        for k, sample in enumerate(samples[start:start + BLOCK].tolist(), start):
            tracker.update(sample[1], sample[2])
            x[k] = tracker.leg.path_state(*sample[1:])
    return x


def vertical_trace_metrics(odometry: npt.ArrayLike, moments: npt.ArrayLike, config: Any,
                           diagnostics: dict[str, str], end: float | None = None
                           ) -> dict[str, Any]:
    """:func:`auv_domp.metrics.vertical_metrics` of a run with the vertical plane, from
    odometry samples (stamp, X, Y, Z, pitch, w, q, u) and the stern-plane moments (stamp, M),
    the same for the live loop and for bags: the vertical path states against the depth
    profile of ``config``'s route (the legs switched by the route's rule along the samples),
    the stern-plane angle of the moment held at each sample at its measured speed. The solver
    figures (``solve_ms``, ``solver_failures``) come from the MPC's diagnostics status."""
    trace = VerticalTrace(config)
    columns = trace.samples(unique_samples(odometry, 8, end), moments)
    metrics = vertical_metrics(*columns)
    return with_vertical_diagnostics(metrics, diagnostics)


class VerticalTrace:
    """The vertical path states of odometry samples taken in order, a block at a time (the
    legs switched by the route's rule as the nodes switch them)."""

    def __init__(self, config: Any) -> None:
        self.config = config
        route = Route.from_config(config)
        self.profile = DepthProfile.from_config(config, route.legs)
        self.tracker = LegTracker(route)

    def samples(self, samples: Array, moments: npt.ArrayLike) -> tuple[Array, ...]:
        """(t, x (n, 4) [e_z, theta_r, w, q], depth, pitch, stern angle, leg) of samples
        (stamp, X, Y, Z, pitch, w, q, u), one per stamp in order, with the moments (stamp, M)
        held at them."""
        legs, states = [], []
        for t, X, Y, Z, pitch, heave, q, _ in samples:
            self.tracker.update(X, Y)
            legs.append(self.tracker.index)
            states.append(self.profile.path_state(self.tracker.index, X, Y,
                                                  np.array([Z, pitch, heave, q]))[0])
        M = held_values(samples[:, 0], moments)
        delta = [self.config.vertical.fin_angle(m, u) for m, u in zip(M, samples[:, 7])]
        return (samples[:, 0], np.array(states).reshape(-1, 4), -samples[:, 3], samples[:, 4],
                np.asarray(delta, dtype=float), np.asarray(legs, dtype=float))


def with_vertical_diagnostics(metrics: dict[str, Any], diagnostics: dict[str, str]
                              ) -> dict[str, Any]:
    """Vertical ``metrics`` with the solver figures of the MPC's diagnostics status."""
    metrics['solve_ms'] = {k: float(diagnostics[f'vertical_solve_ms_{k}'])
                           if diagnostics.get(f'vertical_solve_ms_{k}') else None
                           for k in ('median', 'p90', 'p99', 'max')}
    metrics['solver_failures'] = int(diagnostics.get('vertical_failures') or 0)
    return metrics


def covers_end(status: dict[str, str], end: float, Ts: float) -> bool:
    """Whether an MPC diagnostics status has taken the last control instant of a run ending
    at ``end`` s: its last control step (``step_stamp``) is within one control period ``Ts``
    of the end. Statuses without ``step_stamp`` (bags recorded before it) go by the newest
    odometry (``odom_stamp``)."""
    stamp = status.get('step_stamp')
    if stamp:
        return float(stamp) > end - Ts + STAMP_TOLERANCE
    stamp = status.get('odom_stamp')
    return bool(stamp) and float(stamp) >= end - Ts


def final_diagnostics(statuses: Sequence[dict[str, str]], end: float, Ts: float
                      ) -> dict[str, str]:
    """The MPC diagnostics that describe a run ending at ``end`` s: the first status (in
    arrival order) that :func:`covers_end`, else the last one. The live loop and the bag
    analysis both pick it this way; with the plant paused at the end (``ros.pause_at``) its
    counts are exactly the run's."""
    for status in statuses:
        if covers_end(status, end, Ts):
            return dict(status)
    return dict(statuses[-1]) if statuses else {}


MAX_TS = 10.0
"""The largest ``mpc.Ts`` the parameters allow, s."""


def _status_stamp(status: dict[str, str]) -> float | None:
    """The stamp :func:`covers_end` judges a status by, s (None: it has none)."""
    stamp = status.get('step_stamp') or status.get('odom_stamp')
    return float(stamp) if stamp else None


class StatusWindow:
    """The MPC diagnostics statuses of a recording that may still describe its end
    (:func:`final_diagnostics`), kept while the recording is read instead of all of them (a
    day of statuses at 1 Hz is about half a gigabyte of dictionaries).

    A status whose stamp is more than ``margin`` s behind the newest one is dropped, unless it
    is the last: the end of a recording is not before its newest status, and a status covers
    an end only within ``Ts <= MAX_TS`` of it. A run cut earlier than its statuses (``end``
    given) may need a dropped one: :meth:`final` then says so.
    """

    KEEP = 256
    """Statuses gathered before the old ones are dropped."""

    def __init__(self, margin: float = MAX_TS + 1.0) -> None:
        self.margin = margin
        self.statuses: list[dict[str, str]] = []
        self.dropped_below = -math.inf  # every dropped status had a stamp under this, s
        self._newest = -math.inf

    def add(self, status: dict[str, str]) -> None:
        """Take the next status (in arrival order)."""
        self.statuses.append(status)
        stamp = _status_stamp(status)
        if stamp is not None:
            self._newest = max(self._newest, stamp)
        if len(self.statuses) >= self.KEEP:
            bound = self._newest - self.margin
            *older, last = self.statuses
            self.statuses = [s for s in older
                             if (_status_stamp(s) or -math.inf) >= bound] + [last]
            self.dropped_below = max(self.dropped_below, bound)

    def final(self, end: float, Ts: float) -> dict[str, str] | None:
        """:func:`final_diagnostics` of the statuses for a run ending at ``end`` s with
        control period ``Ts`` s; None when a dropped status might have been the one (read
        them again)."""
        if self.dropped_below > end - Ts:
            return None
        return final_diagnostics(self.statuses, end, Ts)


def trace_metrics(t: Array, x: Array, N: Array, N_max: float,
                  diagnostics: dict[str, str]) -> dict[str, Any]:
    """The metrics of ``auv-domp simulate`` for a trace from ROS, with the solver figures
    (``solve_ms``, ``solver_failures``) and the feasibility monitor's ``infeasible_steps``
    taken from the MPC's diagnostics status, and that status's ``control_steps`` and
    ``diagnostics_stamp`` (s)."""
    return with_diagnostics(compute_metrics(t, x, N, N_max), diagnostics)


def with_diagnostics(metrics: dict[str, Any], diagnostics: dict[str, str]) -> dict[str, Any]:
    """``metrics`` of a trace with the solver figures of the MPC's diagnostics status (see
    :func:`trace_metrics`)."""
    metrics['solve_ms'] = {k: float(diagnostics[f'solve_ms_{k}'])
                           if diagnostics.get(f'solve_ms_{k}') else None
                           for k in ('median', 'p90', 'p99', 'max')}
    metrics['solver_failures'] = int(diagnostics.get('solver_failures') or 0)
    metrics['infeasible_steps'] = int(diagnostics.get('infeasible_steps') or 0)
    metrics['controller'] = diagnostics.get('controller') or None  # guidance.controller
    # The status these counts come from: its control steps and the odometry stamp it had.
    metrics['control_steps'] = int(diagnostics.get('steps') or 0)
    metrics['diagnostics_stamp'] = (float(diagnostics['odom_stamp'])
                                    if diagnostics.get('odom_stamp') else None)
    return metrics
