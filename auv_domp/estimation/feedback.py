"""Actuator feedback: the fin angles a vehicle reports as applied (``joint_states``), kept by
stamp and found for the end of an observer interval.

With ``observer.input: feedback`` the observer books over an interval the angle the vehicle
reports for it, stamped with the interval's end, instead of the command. A driver stamps its
joint_states with its own clock, not the odometry's: a report within ``tolerance`` of the end
is the interval's (the nearest one), so the tolerance must stay below half a period.
A report beyond :data:`REPORT_MARGIN` times the fin's command limit is no angle that fin
takes (a driver that reports degrees as radians): it is refused and counted, and its interval
books the command as one without a report does.
"""

from __future__ import annotations

HISTORY = 100
"""Reports kept (the newest): as many as the samples an observer node queues behind a stall
(``auv_domp.ros.qos.OBSERVER_QUEUE``), whatever order it takes them in."""

REPORT_MARGIN = 2.0
"""A reported angle beyond this many times the command limit is refused (15 deg reported as
15 rad would be booked as the fin at its stop, silently)."""


def _ns(seconds: float) -> int:
    """A stamp in seconds as integer nanoseconds (a dictionary key)."""
    return round(seconds * 1e9)


class ReportedAngles:
    """Angles reported by stamp.

    Parameters
    ----------
    tolerance : largest distance of a report's stamp from an interval's end, s (an attribute:
        a parameter change sets it).
    limit : the fin's command limit, rad (``vehicle.delta_max``, ``vertical.stern_max``; an
        attribute too): reports beyond :data:`REPORT_MARGIN` times it are refused.
    """

    def __init__(self, tolerance: float, limit: float) -> None:
        self.tolerance, self.limit = tolerance, limit
        self.missing = 0  # intervals booked without a report (:meth:`applied`)
        self.refused = 0  # reports beyond the fin's reach (:meth:`add`)
        self.last_refused: float | None = None  # the angle of the last one, rad
        self._angles: dict[int, float] = {}

    def __bool__(self) -> bool:
        """Whether any report has come (before one, nothing is waited for)."""
        return bool(self._angles)

    def add(self, stamp: float, angle: float) -> bool:
        """Keep the ``angle`` (rad) reported at ``stamp`` (s); False (and counted in
        :attr:`refused`) for one beyond the fin's reach."""
        if abs(angle) > REPORT_MARGIN * self.limit:
            self.refused += 1
            self.last_refused = angle
            return False
        self._angles[_ns(stamp)] = angle
        while len(self._angles) > HISTORY:
            self._angles.pop(next(iter(self._angles)))
        return True

    def at(self, end: float) -> float | None:
        """The angle reported for the interval ending at ``end`` (s), rad: the nearest report
        within the tolerance; None when there is none."""
        target, tolerance = _ns(end), _ns(self.tolerance)
        angle = self._angles.get(target)
        if angle is not None or tolerance <= 0:
            return angle
        near = [(abs(stamp - target), stamp) for stamp in self._angles
                if abs(stamp - target) <= tolerance]
        return self._angles[min(near)[1]] if near else None

    def applied(self, end: float) -> float | None:
        """As :meth:`at`, for an interval that is booked now: one without a report is counted
        in :attr:`missing` (the caller books the command and says so: :func:`missing_text`)."""
        angle = self.at(end)
        if angle is None:
            self.missing += 1
        return angle

    def newest(self) -> float | None:
        """Stamp of the newest report, s (None before one)."""
        return max(self._angles) * 1e-9 if self._angles else None

    def passed(self, end: float) -> bool:
        """Whether a report stamped beyond ``end`` (s) and its tolerance has come: the one for
        the interval ending at ``end`` will not (one topic's samples arrive in order)."""
        return bool(self._angles) and max(self._angles) > _ns(end) + _ns(self.tolerance)

    def clear(self) -> None:
        """Forget every report (a source that restarted its clock)."""
        self._angles.clear()


def refused_text(joint: str, angle: float, limit: float) -> str:
    """The warning for a report of ``joint`` at ``angle`` (rad) beyond the fin's reach."""
    return (f'joint_states {joint} at {angle:.4g} rad refused: beyond {REPORT_MARGIN:g} times '
            f'its limit {limit:.4g} rad (degrees reported as radians?); the interval books '
            'the command')


def missing_text(joint: str, end: float) -> str:
    """The warning for an interval ending at ``end`` (s) booked without the report of
    ``joint``."""
    return (f'no {joint} angle on joint_states for the interval ending at {end:.3f} s: '
            'booking the commanded moment instead')
