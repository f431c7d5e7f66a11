"""Plausibility checks of navigation input before it reaches the observer or the MPC.

A rejected sample must never corrupt the estimate or the command; :func:`check_odometry`
returns the reason a sample is refused (or None when it is usable), so that the nodes can
count, report and warn with that reason.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

from auv_domp.geometry import yaw_from_quaternion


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
                   limits: OdometryLimits = OdometryLimits(),
                   vertical: tuple[float, float, float] | None = None) -> str | None:
    """The reason an odometry sample is refused, or None.

    Checked in order: non-finite values, a zero or unnormalised quaternion, speeds or rates far
    outside the model's range, frame ids other than the configured ones, a stamp that goes
    backwards (an equal stamp is a repeat, not an error). ``vertical``: the height, heave
    velocity and pitch rate (m, m/s, rad/s) of a vehicle whose vertical plane is controlled,
    checked like their horizontal twins (None: not used, not checked).
    """
    values = (stamp, *position, *quaternion, surge, sway, yaw_rate, *(vertical or ()))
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
    if vertical is not None:
        height, heave, pitch_rate = vertical
        if abs(heave) > limits.max_sway or abs(pitch_rate) > limits.max_yaw_rate:
            return (f'vertical motion out of range (w {heave:.3g} m/s, q {pitch_rate:.3g} '
                    'rad/s)')
        if abs(height) > limits.max_position:
            return 'position out of range'
    if frame_id != world_frame or child_frame_id != body_frame:
        return (f'frames {frame_id!r} -> {child_frame_id!r}, expected {world_frame!r} -> '
                f'{body_frame!r}')
    if previous_stamp is not None and stamp < previous_stamp:
        return f'timestamp went backwards ({stamp:.3f} s after {previous_stamp:.3f} s)'
    return None


RUDDER_JOINT = 'rudder'
"""Joint name of the fin in a ``rudder_angle`` JointState."""

STERN_JOINT = 'stern_plane'
"""Joint name of the stern planes in a ``stern_angle`` JointState (both planes move as one:
positive pitches the nose down)."""


def fin_position(names: list[str], positions: list[float], joint: str = RUDDER_JOINT
                 ) -> float | None:
    """The fin angle (rad) of a JointState's ``name`` and ``position`` lists: the ``joint``
    (the rudder by default), or the only position of an unnamed one; None when it holds
    neither or the value is not finite."""
    names, positions = list(names), list(positions)
    if joint in names and names.index(joint) < len(positions):
        value = positions[names.index(joint)]
    elif not names and len(positions) == 1:
        value = positions[0]
    else:
        return None
    return float(value) if math.isfinite(value) else None


@dataclass(frozen=True)
class GateLimits:
    """How far a sample may stray from the track of the accepted ones.

    Attributes
    ----------
    max_ahead : largest lead of a stamp over the node's clock, s (a sample from the future
        would become the reference that every genuine sample is then "older" than).
    position : position innovation always accepted, m (navigation noise and fixes).
    speed : speed margin of the position gate, m/s (current and unmodelled motion): the gate
        is ``position + speed * min(dt, horizon)`` about the dead-reckoned position.
    horizon : longest interval the margins grow over, s (a sample stamped far ahead must
        not earn itself a gate wide enough to pass).
    yaw : yaw innovation always accepted, rad.
    yaw_rate : yaw-rate margin of the heading gate, rad/s.
    confirm : consecutive, mutually consistent samples that establish a new track (a
        restarted source or a relocalisation) while the old track receives none...
    confirm_time : ...arriving over at least this long, s of the arrival (steady) clock, so
        that a burst between two genuine samples cannot.
    surge_margin : largest difference between the reported surge speed and the speed at which
        the accepted positions advance along the heading, m/s (the current and the sway
        make the two differ; a speed log that says 9.9 m/s while the track moves at 2.5
        does not come from the vehicle, and its N_max(u) would promise torque the fin does
        not have).
    surge_window : the track the surge speed is compared with, s of stamps...
    surge_span : ...once it covers at least this long, s.
    """

    max_ahead: float = 1.0
    position: float = 5.0
    speed: float = 5.0
    yaw: float = 0.5
    yaw_rate: float = 3.0
    horizon: float = 2.0
    confirm: int = 5
    confirm_time: float = 0.5
    surge_margin: float = 2.0
    surge_window: float = 2.0
    surge_span: float = 1.0


@dataclass
class _Track:
    stamp: float
    x: float
    y: float
    yaw: float
    u: float
    v: float
    r: float
    count: int = 1
    since: float = 0.0  # arrival of the track's first sample, s

    def consistent(self, stamp, x, y, yaw, limits: GateLimits) -> str | None:
        """Why a sample does not continue this track, or None."""
        dt = stamp - self.stamp
        if dt < 0.0:
            return f'timestamp went backwards ({stamp:.3f} s after {self.stamp:.3f} s)'
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        px = self.x + (self.u * c - self.v * s) * dt
        py = self.y + (self.u * s + self.v * c) * dt
        jump = math.hypot(x - px, y - py)
        grown = min(dt, limits.horizon)
        if jump > limits.position + limits.speed * grown:
            return f'position jump of {jump:.1f} m from the dead-reckoned track'
        turn = abs(math.remainder(yaw - self.yaw - self.r * dt, math.tau))
        if turn > limits.yaw + limits.yaw_rate * grown:
            return f'heading jump of {turn:.2f} rad from the track'
        return None


class OdometryGate:
    """Which odometry samples may drive the observer and the controller.

    A sample passes when it is plausible (:func:`check_odometry`), its stamp is not ahead of
    the node's clock by more than ``limits.max_ahead``, and it continues the track of the
    accepted samples: not older than the last one, and within the position and heading
    gates about the dead-reckoned prediction. A sample that breaks the track starts a
    candidate track; when ``limits.confirm`` consecutive samples continue the candidate and
    none has continued the old track meanwhile, the candidate becomes the track (a source
    that restarted its clock, or a real relocalisation): counted in ``restarts``. Junk, a
    flood of it or a single sample, thus never drives a step while the genuine source is
    alive, and a source that really restarted is followed after ``confirm`` samples.

    Attributes
    ----------
    rejected : samples refused.
    restarts : candidate tracks accepted.
    last_rejection : the reason of the last refusal.
    """

    def __init__(self, world_frame: str, body_frame: str,
                 limits: GateLimits = GateLimits(),
                 plausible: OdometryLimits = OdometryLimits(), vertical: bool = False
                 ) -> None:
        self.world_frame, self.body_frame = world_frame, body_frame
        self.vertical = vertical  # the vertical motion is used, so checked
        self.limits, self.plausible = limits, plausible
        self._track: _Track | None = None
        self._candidate: _Track | None = None
        self._history: deque[tuple[float, float, float, float]] = deque()  # (t, x, y, yaw)
        self.rejected = 0
        self.restarts = 0
        self.last_rejection = ''

    @property
    def stamp(self) -> float | None:
        """Stamp of the last accepted sample, s."""
        return None if self._track is None else self._track.stamp

    def reset(self) -> None:
        """Forget the track (the next plausible sample starts a new one)."""
        self._track = self._candidate = None
        self._history.clear()

    def check(self, stamp: float, frame_id: str, child_frame_id: str,
              position: tuple[float, float], quaternion: tuple[float, float, float, float],
              surge: float, sway: float, yaw_rate: float, now: float | None,
              arrival: float, vertical: tuple[float, float, float] | None = None
              ) -> tuple[str | None, bool]:
        """``(reason, restarted)``: why the sample is refused (None when it passes), and
        whether it passes as the first sample of a new track. ``now`` is the node's clock,
        s (None: not checked); ``arrival`` the steady-clock time it arrived, s;
        ``vertical`` as in :func:`check_odometry`."""
        reason = check_odometry(stamp, None, frame_id, child_frame_id, position, quaternion,
                                surge, sway, yaw_rate, self.world_frame, self.body_frame,
                                self.plausible, vertical)
        if reason is None and now is not None and stamp > now + self.limits.max_ahead:
            reason = (f'stamp {stamp - now:.3f} s ahead of the clock (more than '
                      f'{self.limits.max_ahead:g} s)')
        if reason is not None:
            return self._refuse(reason), False
        yaw = yaw_from_quaternion(*quaternion)  # z-y-x yaw, of a vehicle that rolls too
        sample = _Track(stamp, position[0], position[1], yaw, surge, sway, yaw_rate,
                        since=arrival)
        if self._track is None:
            self._track, self._candidate = sample, None
            self._history = deque([(stamp, *position, yaw)])
            return None, False
        reason = self._track.consistent(stamp, *position, yaw, self.limits)
        if reason is None:
            reason = self._surge_mismatch(stamp, position, yaw, surge)
            if reason is not None:
                return self._refuse(reason), False
            self._track, self._candidate = sample, None
            self._history.append((stamp, *position, yaw))
            return None, False
        # Off the track: the start, or the continuation, of a candidate track.
        candidate = self._candidate
        if (candidate is not None and stamp > candidate.stamp
                and candidate.consistent(stamp, *position, yaw, self.limits) is None):
            sample.count, sample.since = candidate.count + 1, candidate.since
        self._candidate = sample
        if (sample.count >= self.limits.confirm
                and arrival - sample.since >= self.limits.confirm_time):
            self._track, self._candidate = sample, None
            self._history = deque([(stamp, *position, yaw)])
            self.restarts += 1
            return None, True
        return self._refuse(reason), False

    def _surge_mismatch(self, stamp: float, position: tuple[float, float], yaw: float,
                        surge: float) -> str | None:
        """Why the reported ``surge`` (m/s) cannot be the vehicle's, judged against the
        speed along the heading at which the accepted positions advanced over the last
        ``surge_window`` seconds; None when it fits or the track is too short to judge."""
        history, limits = self._history, self.limits
        while history and stamp - history[0][0] > limits.surge_window:
            history.popleft()
        if not history or stamp - history[0][0] < limits.surge_span:
            return None
        t0, x0, y0, yaw0 = history[0]
        heading = yaw0 + 0.5 * math.remainder(yaw - yaw0, math.tau)  # the chord's heading
        along = ((position[0] - x0) * math.cos(heading)
                 + (position[1] - y0) * math.sin(heading)) / (stamp - t0)
        if abs(surge - along) > limits.surge_margin:
            return (f'surge speed {surge:.3g} m/s while the track advances at {along:.3g} m/s '
                    f'(more than {limits.surge_margin:g} m/s apart)')
        return None

    def _refuse(self, reason: str) -> str:
        self.rejected += 1
        self.last_rejection = reason
        return reason
