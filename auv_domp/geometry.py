"""Reference-line geometry: world-frame pose to the path-frame state ``[e, psi, v, r]``.

World frame: ``odom`` (REP-105), ENU, yaw counter-clockwise from the x axis. The line runs from
``start`` towards ``end``; the path frame has its x axis along it and y to its left, so ``e > 0``
is left of the line (REP-103).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
import numpy.typing as npt


def wrap_angle(angle: float) -> float:
    """Smallest signed angle equal to ``angle`` modulo 2 pi, in [-pi, pi), rad."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about z) of a quaternion, rad; the quaternion need not be normalised."""
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw`` rad about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def pitch_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Pitch (about the body y axis after the yaw, z-y-x Euler angles) of a quaternion, rad,
    positive nose down (REP-103, z up); the quaternion need not be normalised."""
    sine = 2.0 * (w * y - z * x) / (w * w + x * x + y * y + z * z)
    return math.asin(min(1.0, max(-1.0, sine)))


def quaternion_from_pitch_yaw(pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of the yaw ``yaw`` about z followed by the pitch ``pitch``
    about the new y axis (rad; no roll)."""
    cy, sy = math.cos(yaw / 2.0), math.sin(yaw / 2.0)
    cp, sp = math.cos(pitch / 2.0), math.sin(pitch / 2.0)
    return -sy * sp, cy * sp, sy * cp, cy * cp


@dataclass(frozen=True)
class Line:
    """A straight reference line in the world frame.

    Attributes
    ----------
    start, end : (x, y) points, m.
    """

    start: tuple[float, float]
    end: tuple[float, float]

    @property
    def angle(self) -> float:
        """Direction of the line in the world frame, rad."""
        return math.atan2(self.end[1] - self.start[1], self.end[0] - self.start[0])

    @property
    def normal(self) -> tuple[float, float]:
        """Unit vector pointing left of the line, in the world frame."""
        return -math.sin(self.angle), math.cos(self.angle)

    def cross_track(self, x: float, y: float) -> float:
        """Signed distance of the point (x, y) from the line, m (positive: left)."""
        nx, ny = self.normal
        return nx * (x - self.start[0]) + ny * (y - self.start[1])

    def along_track(self, x: float, y: float) -> float:
        """Distance of the point's projection from ``start`` along the line, m."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return c * (x - self.start[0]) + s * (y - self.start[1])

    def path_state(self, x: float, y: float, yaw: float, v: float, r: float
                   ) -> npt.NDArray[np.float64]:
        """Path-frame state [e, psi, v, r] of a vehicle at pose (x, y, yaw) with body sway v, m/s,
        and yaw rate r, rad/s."""
        return np.array([self.cross_track(x, y), wrap_angle(yaw - self.angle), v, r])

    def pose_from_path(self, s: float, e: float, psi: float) -> tuple[float, float, float]:
        """World pose (x, y, yaw) at along-track ``s``, cross-track ``e`` and relative heading."""
        c, sn = math.cos(self.angle), math.sin(self.angle)
        return (self.start[0] + c * s - sn * e, self.start[1] + sn * s + c * e,
                wrap_angle(psi + self.angle))

    def normal_current(self, current: tuple[float, float]) -> float:
        """Component of a world-frame current across the line (w1 of the model), m/s."""
        nx, ny = self.normal
        return nx * current[0] + ny * current[1]
