"""``auv-domp analyze`` of a recording of any length in bounded memory.

The bag is read once; the numbers of each loop topic go to a flat store that spills to an
anonymous temporary file (:class:`auv_domp.trace.Rows`). The stores are then taken window by
window in stamp order (:class:`StampWindows`): each window gives its samples of the trace
(the path states, the held torque), of the vertical plane and of the estimate errors by the
same per-sample functions as :func:`auv_domp.analysis.read_run`, into stores of their own;
the figures are reduced from those a block at a time (:func:`auv_domp.metrics.
trace_reduction` and the others), as the in-memory analysis reduces its arrays. So the result
is :func:`auv_domp.analysis.analyze`'s to the bit, with a few windows and blocks in memory
instead of the whole recording.

A topic whose stamps go back further than :data:`LOOKAHEAD` (a plant restarted inside one
bag) cannot be windowed: the stores are then read whole and analysed in memory.
"""

from __future__ import annotations

from dataclasses import dataclass
import itertools
import math
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np
import numpy.typing as npt

from auv_domp.analysis import (bag_run, BagNumbers, BagRun, diagnostics_at, disturbances,
                               error_figures, ESTIMATE, estimate_differences, FIN,
                               HORIZONTAL_COLUMNS, ODOM, read_numbers, run_metrics, TORQUE,
                               TRUTH, VERTICAL_COLUMNS)
from auv_domp.config import Config
from auv_domp.metrics import BLOCK, trace_reduction, vertical_reduction
from auv_domp.route import LegTracker, Route
from auv_domp.trace import (held_values, MAX_TS, path_states, Rows, STAMP_TOLERANCE,
                            unique_samples, VerticalTrace, with_diagnostics,
                            with_vertical_diagnostics)

Array = npt.NDArray[np.float64]

SPILL = 1 << 16
"""Rows of a store kept in memory before they go to its file (and read back at a time)."""
WINDOW = 1 << 16
"""Odometry samples per window."""
LOOKAHEAD = MAX_TS + 1.0
"""How far a topic's messages may arrive out of stamp order, s (the observer publishes an
estimate ahead and confirms it after the next one: one period)."""


class Unordered(Exception):
    """A topic's stamps go back further than :data:`LOOKAHEAD`."""


class StampWindows:
    """The rows (stamp, ...) of a store, in arrival order, taken by windows of stamps.

    ``repeats``: which of several rows with one stamp counts, ``'last'`` (a state or an
    estimate) or ``'first'`` (a command: the later ones repeat it, and one that comes after
    its stamp's window is dropped).
    """

    def __init__(self, rows: Rows, repeats: str) -> None:
        self._pieces = rows.blocks(SPILL)
        self._pending = np.empty((0, rows.width))
        self._exhausted = False
        self._until = -math.inf  # the windows taken so far end here, s
        self._newest = -math.inf  # the newest stamp taken, s
        self.repeats = repeats

    def _read(self) -> bool:
        piece = next(self._pieces, None)
        if piece is None:
            self._exhausted = True
            return False
        self._pending = np.concatenate((self._pending, piece))
        return True

    def boundary(self, count: int) -> float:
        """A window end that takes about ``count`` more rows and leaves a later stamp
        pending (inf: the rest is the last window)."""
        while len(self._pending) <= count and self._read():
            pass
        if len(self._pending) <= count:
            return math.inf
        until = float(self._pending[count - 1, 0])
        # (a paused plant repeats a stamp: its rows until a later one came)
        while self._pending[count:, 0].max() <= until:
            if not self._read():
                return math.inf
        return until

    def take(self, until: float) -> Array:
        """The rows stamped at or before ``until`` s (all that are left for inf), in arrival
        order.

        Raises
        ------
        Unordered
            for a row of a window already taken (one of the newest stamp is dropped with
            ``repeats='first'``).
        """
        while (not self._exhausted and (not len(self._pending)
                                        or self._pending[:, 0].max() <= until + LOOKAHEAD)):
            self._read()
        stamps = self._pending[:, 0]
        late = stamps <= self._until
        if late.any() and not (self.repeats == 'first'
                               and np.all(stamps[late] == self._newest)):
            raise Unordered
        taken = ~late & (stamps <= until)
        rows = self._pending[taken]
        self._pending = self._pending[~late & ~taken]
        self._until = until
        if len(rows):
            self._newest = max(self._newest, float(rows[:, 0].max()))
        return rows


class _Held:
    """Commands (stamp, value) held over windows: each window's with the one in force at its
    start (the first of its stamp)."""

    def __init__(self) -> None:
        self._carry: Array | None = None  # the first row of the newest stamp so far

    def rows(self, new: Array) -> Array:
        """The commands a window needs: the one in force at its start, then its own."""
        rows = new if self._carry is None else np.concatenate((self._carry, new))
        if len(rows):
            newest = rows[:, 0] == rows[:, 0].max()
            self._carry = rows[np.flatnonzero(newest)[:1]]
        return rows


@dataclass
class Series:
    """What the figures of a run draw, at most :data:`PLOT_POINTS` samples a curve (of a
    longer run the first, last, largest and smallest of each channel per stretch).

    Attributes
    ----------
    t, x, N : the trace (s; [e, psi, v, r]; N m), as in :class:`auv_domp.analysis.BagRun`.
    fin : the rudder angle sent, held at ``t`` (rad; None: no fin angle in the bag).
    w_hat, w_true : (stamps (m,), w (m, 4)) estimate and truth.
    config : the run's parameters.
    """

    t: Array
    x: Array
    N: Array
    fin: Array | None
    w_hat: tuple[Array, Array]
    w_true: tuple[Array, Array]
    config: Config


PLOT_POINTS = 20_000
"""The most samples a curve of :class:`Series` holds (a figure is some 1000 pixels wide); a
longer run gives the extremes of each channel per stretch of it (:func:`_extremes`)."""


def analyze_streamed(bag: str | Path, config: Config | None = None,
                     progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """:func:`auv_domp.analysis.analyze` of ``bag`` in bounded memory (the same figures),
    reporting ``progress(bytes read, file size)``.

    Raises
    ------
    BagError
        as :func:`auv_domp.analysis.read_run`.
    """
    return _analyze(bag, config, progress, None)[0]


def analyze_with_series(bag: str | Path, config: Config | None = None,
                        progress: Callable[[int, int], None] | None = None
                        ) -> tuple[dict[str, Any], Series]:
    """:func:`analyze_streamed` and the run's :class:`Series` for its figures, in bounded
    memory too."""
    return _analyze(bag, config, progress, PLOT_POINTS)


def _analyze(bag: str | Path, config: Config | None,
             progress: Callable[[int, int], None] | None, points: int | None):
    """The metrics and, with ``points``, the :class:`Series` thinned to that many."""
    numbers = read_numbers(bag, config, progress, spill=SPILL)
    outputs: dict[str, Rows] = {}
    try:
        try:
            end = _windows(numbers, outputs, points is not None)
        except Unordered:  # read whole, in memory
            run = bag_run(numbers)
            series = None if points is None else _thinned_run(run, points)
            return run_metrics(run), series
        metrics = _figures(numbers, outputs, end)
        series = None if points is None else _series(numbers, outputs, points)
    finally:
        numbers.close()
        for rows in outputs.values():
            rows.close()
    metrics['truncated'] = numbers.reader.truncated
    metrics['message_counts'] = numbers.counts
    metrics['params_source'] = numbers.source
    return metrics, series


def _extremes(blocks: Iterable[Array], count: int, width: int, points: int) -> Array:
    """Of ``count`` rows (stamp, then ``width - 1`` channels) coming in ``blocks``: all of
    them when they are at most ``points``, else, per bucket of consecutive rows, its first
    and last and those where a channel is largest or smallest: at most ``points`` rows that
    still show every excursion."""
    if count <= points:
        return np.concatenate([np.empty((0, width)), *blocks])
    size = math.ceil(count / max(1, points // (2 * width)))  # 2 + 2 (width - 1) a bucket
    kept, pending = [np.empty((0, width))], np.empty((0, width))
    for block in itertools.chain(blocks, [None]):
        rows = pending if block is None else np.concatenate((pending, block))
        end = len(rows) if block is None else len(rows) // size * size
        for start in range(0, end, size):
            bucket = rows[start:start + size]
            picked = np.concatenate(([0, len(bucket) - 1], np.argmax(bucket[:, 1:], axis=0),
                                     np.argmin(bucket[:, 1:], axis=0)))
            kept.append(bucket[np.unique(picked)])
        pending = rows[end:]
    return np.concatenate(kept)


def _series(numbers: BagNumbers, outputs: dict[str, Rows], points: int) -> Series:
    def extremes(rows: Rows) -> Array:
        return _extremes(rows.blocks(BLOCK), len(rows), rows.width, points)

    return _as_series(extremes(outputs['trace']), len(numbers.stores[FIN]) > 0,
                      extremes(outputs['w_hat']), extremes(outputs['w_true']), numbers.config)


def _thinned_run(run: BagRun, points: int) -> Series:
    """The :class:`Series` of a run read whole."""
    def extremes(*columns: Array) -> Array:
        rows = np.column_stack(columns)
        return _extremes([rows], len(rows), rows.shape[1], points)

    fin = () if run.fin is None else (run.fin,)
    return _as_series(extremes(run.t, run.x, run.N, *fin), run.fin is not None,
                      extremes(*run.w_hat), extremes(*run.w_true), run.config)


def _as_series(trace: Array, fin: bool, w_hat: Array, w_true: Array, config: Config
               ) -> Series:
    """The :class:`Series` of the thinned rows: trace (t, e, psi, v, r, N and with ``fin``
    the fin angle), estimate and truth (stamp, w (4))."""
    return Series(t=trace[:, 0], x=trace[:, 1:5], N=trace[:, 5],
                  fin=trace[:, 6] if fin else None,
                  w_hat=(w_hat[:, 0], w_hat[:, 1:]), w_true=(w_true[:, 0], w_true[:, 1:]),
                  config=config)


def _windows(numbers: BagNumbers, out: dict[str, Rows], series: bool) -> float:
    """Fill ``out`` with the per-sample stores of the trace (t, e, psi, v, r, N, then with
    ``series`` the fin angle sent or NaN), the vertical plane (t, x (4), depth, pitch, stern
    angle, leg), the estimate errors (stamp, 4 errors) and with ``series`` the estimate and
    truth (stamp, w (4)), window by window; the trace's last time, s."""
    config, stores, end = numbers.config, numbers.stores, numbers.end
    odometry = StampWindows(stores[ODOM], 'last')
    torques, fins = StampWindows(stores[TORQUE], 'first'), StampWindows(stores[FIN], 'first')
    estimates = {topic: StampWindows(stores[topic], 'last') for topic in (*ESTIMATE, *TRUTH)}
    out.update(trace=Rows(7 if series else 6, SPILL), errors=Rows(5, SPILL))
    if series:
        out.update(w_hat=Rows(5, SPILL), w_true=Rows(5, SPILL))
    tracker = LegTracker(Route.from_config(config))
    vertical = VerticalTrace(config) if config.vertical.enabled else None
    if vertical is not None:
        out['vertical'] = Rows(9, SPILL)
    held, held_fin = _Held(), _Held()
    last = math.nan
    while True:
        until = odometry.boundary(WINDOW)
        rows = odometry.take(until)
        commands = held.rows(torques.take(until + STAMP_TOLERANCE))
        samples = unique_samples(rows[:, HORIZONTAL_COLUMNS], 6, end)
        stamps = samples[:, 0]
        columns = [stamps, path_states(tracker, samples), held_values(stamps, commands[:, :2])]
        if series:
            fin = held_fin.rows(fins.take(until + STAMP_TOLERANCE))
            columns.append(held_values(stamps, fin) if len(fin) else np.full(len(stamps), np.nan))
        out['trace'].extend(np.column_stack(columns))
        if len(samples):
            last = float(samples[-1, 0])
        if vertical is not None:
            columns = vertical.samples(unique_samples(rows[:, VERTICAL_COLUMNS], 8, end),
                                       commands[:, [0, 2]])
            out['vertical'].extend(np.column_stack(columns))
        w_hat, w_true = (_disturbances([estimates[t].take(until) for t in pair], config)
                         for pair in (ESTIMATE, TRUTH))
        out['errors'].extend(np.column_stack(estimate_differences(w_hat, w_true)))
        if series:
            out['w_hat'].extend(np.column_stack(w_hat))
            out['w_true'].extend(np.column_stack(w_true))
        if until == math.inf:
            return last


def _disturbances(pair: list[Array], config: Config) -> tuple[Array, Array]:
    """:func:`auv_domp.analysis.disturbances` of a window's rows."""
    return disturbances(*(unique_samples(rows, 3) for rows in pair), config)


def _source(rows: Rows, split: Callable[[Array], tuple[Array, ...]]
            ) -> Callable[[], Iterator[tuple[Array, ...]]]:
    """A source of :data:`~auv_domp.metrics.BLOCK`-row blocks of a store, as columns."""
    def blocks() -> Iterator[tuple[Array, ...]]:
        for block in rows.blocks(BLOCK):
            yield split(block)
    return blocks


def _figures(numbers: BagNumbers, outputs: dict[str, Rows], end: float) -> dict[str, Any]:
    """The figures of :func:`auv_domp.analysis.run_metrics` but the bag's own, from the
    per-sample stores of a run whose trace ends at ``end`` s."""
    config = numbers.config
    diagnostics = diagnostics_at(numbers, end)
    N_max = config.vehicle.N_max
    metrics = with_diagnostics(trace_reduction(_source(outputs['trace'], lambda b: (
        b[:, 0], b[:, 1:5], b[:, 5], np.full(len(b), N_max))), N_max), diagnostics)
    if 'vertical' in outputs:
        metrics['vertical'] = with_vertical_diagnostics(vertical_reduction(_source(
            outputs['vertical'], lambda b: (b[:, 0], b[:, 1:5], *b[:, 5:].T))), diagnostics)
    metrics['estimate_error'] = error_figures(_source(outputs['errors'],
                                                      lambda b: (b[:, 0], b[:, 1:])))
    return metrics
