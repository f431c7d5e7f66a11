"""The most exciting part of a recording too long to identify whole.

Identification holds its samples in memory (the fit takes them all at once), so a recording
of more than :data:`MAX_SAMPLES` messages (odometry samples and commands) is identified on
one part of at most that many: the one over which the commands move most (their total
variation, the sum of ``|change|`` between successive commands), counted in bins of
:data:`BIN` s while the bag is read. The excitation's own checks then judge that part as
they would a whole recording.
"""

from __future__ import annotations

import math

import numpy as np

MAX_SAMPLES = 600_000
"""The most odometry samples and commands identification keeps: 200000 odometry samples with
a command of each kind (2.8 h at 20 Hz), 300000 with one kind (4.2 h; measured: 29 s and 314
MB resident at the peak for ``auv-domp identify`` of such a part)."""

BIN = 10.0
"""The bins in which a recording's messages and command activity are counted, s."""

MAX_BINS = 1_000_000
"""The most bins counted (116 days of recording): stamps scattered by a faulty clock make no
more (their messages go uncounted, and a part that then holds too many is refused)."""

KINDS = ('fin', 'torque')


class Activity:
    """Per bin of :data:`BIN` s from the first odometry stamp: the messages (odometry samples
    and commands) and the total variation of each kind of command (rad, N m), one entry a bin
    that holds any."""

    def __init__(self) -> None:
        self.origin: float | None = None
        self.bins: dict[int, list[float]] = {}  # bin -> [messages, *KINDS' variation]
        self.seen = dict.fromkeys(KINDS, 0)  # commands of each kind
        self._last: dict[str, float] = {}

    def odometry(self, stamp: float) -> None:
        """Count an odometry sample stamped ``stamp`` (s); the first fixes the bins."""
        if self.origin is None:
            self.origin = stamp
        entry = self._entry(stamp)
        if entry is not None:
            entry[0] += 1.0

    def command(self, kind: str, stamp: float, value: float) -> None:
        """Count a ``kind`` command of ``value`` at ``stamp`` (s), and its change."""
        self.seen[kind] += 1
        last, self._last[kind] = self._last.get(kind), value
        entry = self._entry(stamp)
        if entry is None:
            return
        entry[0] += 1.0
        change = math.inf if last is None else abs(value - last)
        if math.isfinite(change):
            entry[1 + KINDS.index(kind)] += change

    def _entry(self, stamp: float) -> list[float] | None:
        if self.origin is None:
            return None
        offset = (stamp - self.origin) / BIN
        if not 0.0 <= offset < math.inf:  # (before the first odometry, or not finite)
            return None
        key = int(offset)
        if key not in self.bins and len(self.bins) >= MAX_BINS:
            return None
        return self.bins.setdefault(key, [0.0] * (1 + len(KINDS)))


def most_exciting(activity: Activity, kind: str,
                  limit: int = MAX_SAMPLES) -> tuple[float, float]:
    """The part ``(start, duration)`` (s from the first odometry stamp) of whole bins holding
    at most ``limit`` messages over which the ``kind`` commands vary most; the earliest of
    equal ones (the first such part of a recording that never moves them).

    Raises
    ------
    ValueError
        when no bin holds at most ``limit`` messages (more than ``limit`` per :data:`BIN`
        s).
    """
    keys = np.array(sorted(activity.bins), dtype=float)
    table = np.array([activity.bins[k] for k in sorted(activity.bins)]).reshape(-1, 3)
    held = np.concatenate(([0.0], np.cumsum(table[:, 0])))
    moved = np.concatenate(([0.0], np.cumsum(table[:, 1 + KINDS.index(kind)])))
    # Bins first .. end - 1 of each first bin: the most whose samples stay within the limit.
    first = np.arange(keys.size)
    end = np.searchsorted(held, held[:-1] + limit, side='right') - 1
    gain = np.where(end > first, moved[end] - moved[:-1], -math.inf)
    if not keys.size or not np.isfinite(gain.max()):
        raise ValueError(f'more than {limit} messages come in {BIN:g} s')
    best = int(np.argmax(gain))
    start = float(keys[best]) * BIN
    return start, float(keys[end[best] - 1] + 1.0) * BIN - start
