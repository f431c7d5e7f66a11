"""Plausibility checks of navigation input before it reaches the observer or the MPC.

A rejected sample must never corrupt the estimate or the command; :func:`check_odometry`
returns the reason a sample is refused (or None when it is usable), so that the nodes can
count, report and warn with that reason.
"""

from __future__ import annotations

from dataclasses import dataclass
import math


@dataclass(frozen=True)
class OdometryLimits:
    """Physical range of accepted odometry.

    Attributes
    ----------
    max_sway : largest |v| accepted, m/s (REMUS sways at 0.1 m/s in the paper's current).
    max_yaw_rate : largest |r| accepted, rad/s.
    max_surge : largest |u| accepted, m/s.
    quaternion_tolerance : largest | |q| - 1 | accepted.
    max_position : largest |x|, |y| accepted, m (float32 precision, REP-103).
    """

    max_sway: float = 5.0
    max_yaw_rate: float = 3.0
    max_surge: float = 10.0
    quaternion_tolerance: float = 0.01
    max_position: float = 1e7


def check_odometry(stamp: float, previous_stamp: float | None, frame_id: str,
                   child_frame_id: str, position: tuple[float, float],
                   quaternion: tuple[float, float, float, float], surge: float, sway: float,
                   yaw_rate: float, world_frame: str, body_frame: str,
                   limits: OdometryLimits = OdometryLimits()) -> str | None:
    """The reason an odometry sample is refused, or None.

    Checked in order: non-finite values, a zero or unnormalised quaternion, speeds or rates far
    outside the model's range, frame ids other than the configured ones, a stamp that goes
    backwards (an equal stamp is a repeat, not an error).
    """
    values = (stamp, *position, *quaternion, surge, sway, yaw_rate)
    if not all(math.isfinite(v) for v in values):
        return 'non-finite value (NaN or Inf)'
    norm = math.sqrt(sum(q * q for q in quaternion))
    if norm < 1e-9:
        return 'zero quaternion'
    if abs(norm - 1.0) > limits.quaternion_tolerance:
        return f'unnormalised quaternion (norm {norm:.4g})'
    if abs(sway) > limits.max_sway or abs(surge) > limits.max_surge:
        return f'speed out of range (u {surge:.3g} m/s, v {sway:.3g} m/s)'
    if abs(yaw_rate) > limits.max_yaw_rate:
        return f'yaw rate out of range ({yaw_rate:.3g} rad/s)'
    if max(abs(position[0]), abs(position[1])) > limits.max_position:
        return 'position out of range'
    if frame_id != world_frame or child_frame_id != body_frame:
        return (f'frames {frame_id!r} -> {child_frame_id!r}, expected {world_frame!r} -> '
                f'{body_frame!r}')
    if previous_stamp is not None and stamp < previous_stamp:
        return f'timestamp went backwards ({stamp:.3f} s after {previous_stamp:.3f} s)'
    return None


RUDDER_JOINT = 'rudder'
"""Joint name of the fin in a ``rudder_angle`` JointState."""


def fin_position(names: list[str], positions: list[float]) -> float | None:
    """The fin angle (rad) of a JointState's ``name`` and ``position`` lists: the ``rudder``
    joint, or the only position of an unnamed one; None when it holds neither or the value
    is not finite."""
    names, positions = list(names), list(positions)
    if RUDDER_JOINT in names and names.index(RUDDER_JOINT) < len(positions):
        value = positions[names.index(RUDDER_JOINT)]
    elif not names and len(positions) == 1:
        value = positions[0]
    else:
        return None
    return float(value) if math.isfinite(value) else None
