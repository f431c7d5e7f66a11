"""Actuator feedback: the fin angles a vehicle reports as applied (``joint_states``), kept by
stamp and found for the end of an observer interval.

With ``observer.input: feedback`` the observer books over an interval the angle the vehicle
reports for it, stamped with the interval's end, instead of the command. A driver stamps its
joint_states with its own clock, not the odometry's: a report within ``tolerance`` of the end
is the interval's (the nearest one), so the tolerance must stay below half a period.
"""

from __future__ import annotations

HISTORY = 50
"""Reports kept (the newest), enough for the samples an observer keeps waiting."""


def _ns(seconds: float) -> int:
    """A stamp in seconds as integer nanoseconds (a dictionary key)."""
    return round(seconds * 1e9)


class ReportedAngles:
    """Angles reported by stamp.

    Parameters
    ----------
    tolerance : largest distance of a report's stamp from an interval's end, s (an attribute:
        a parameter change sets it).
    """

    def __init__(self, tolerance: float) -> None:
        self.tolerance = tolerance
        self.missing = 0  # intervals booked without a report (:meth:`applied`)
        self._angles: dict[int, float] = {}

    def __bool__(self) -> bool:
        """Whether any report has come (before one, nothing is waited for)."""
        return bool(self._angles)

    def add(self, stamp: float, angle: float) -> None:
        """Keep the ``angle`` (rad) reported at ``stamp`` (s)."""
        self._angles[_ns(stamp)] = angle
        while len(self._angles) > HISTORY:
            self._angles.pop(next(iter(self._angles)))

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


def missing_text(joint: str, end: float) -> str:
    """The warning for an interval ending at ``end`` (s) booked without the report of
    ``joint``."""
    return (f'no {joint} angle on joint_states for the interval ending at {end:.3f} s: '
            'booking the commanded moment instead')
