"""Messages to NumPy and back; the only place that knows the message layouts.

- ``nav_msgs/Odometry``: pose in the world frame (``odom``), twist in the body frame
  (``base_link``, FLU): ``linear.x = u``, ``linear.y = v`` (m/s), ``angular.z = r`` (rad/s).
  With the vertical plane (``vertical.enabled``) also ``position.z = Z`` (m, up: depth is
  ``-Z``), the pitch in the orientation (z-y-x Euler angles, positive nose down),
  ``linear.z = w`` (m/s, body z up) and ``angular.y = q`` (rad/s).
- ``geometry_msgs/WrenchStamped`` rudder torque: ``torque.z = N`` (N m), body frame; with the
  vertical plane ``torque.y = M``, the stern-plane pitch moment (N m, positive nose down).
- ``sensor_msgs/JointState`` fin command: one joint ``rudder`` with ``position = delta``
  (rad), positive turning the vehicle to port (a positive yaw torque), body frame; the stern
  planes as joint ``stern_plane`` (rad, positive pitching the nose down).
- Disturbance: ``TwistStamped`` in the path frame with ``linear.y = w1`` (m/s) and
  ``angular.z = w2`` (rad/s); on a route the path frame of leg ``k`` is ``<path_frame>_<k>``
  (:func:`leg_frame`), so a consumer knows which leg ``w1`` is across; ``WrenchStamped`` in
  the body frame with ``force.y = m22 w3`` (N) and ``torque.z = m33 w4`` (N m). With the
  vertical plane also its estimate (:mod:`auv_domp.estimation.vertical_estimator`): the
  current normal to the leg in its vertical plane ``linear.z = w1`` (m/s, up; on a level leg
  the vertical current) and ``angular.y = w2`` (rad/s), the heave force ``force.z = m_w w3``
  (N, body z up) and the pitch moment ``torque.y = m_q w4`` (N m, positive nose down).
"""

from __future__ import annotations

import math
import time
from typing import Callable

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
import numpy.typing as npt
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

from auv_domp.geometry import (Line, pitch_from_quaternion, quaternion_from_pitch_yaw,
                               quaternion_from_yaw, yaw_from_quaternion)
from auv_domp.config import VehicleParams, VerticalParams
from auv_domp.view.scene import Scene
from auv_domp.estimation.gate import (fin_position, GateLimits, OdometryGate, OdometryLimits,
                                      RUDDER_JOINT, STERN_JOINT)

Array = npt.NDArray[np.float64]


def to_stamp(seconds: float) -> Time:
    """ROS time from seconds."""
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def to_seconds(stamp: Time) -> float:
    """Seconds from a ROS time."""
    return stamp.sec + stamp.nanosec * 1e-9


COVARIANCE_FLOOR = 1e-6
"""Smallest variance in an odometry covariance: a zero reads as 'unknown' to a consumer such
as robot_localization, whatever noise the simulated vehicle has (m^2, rad^2, ...)."""


def covariances(noise_std: npt.ArrayLike) -> tuple[list[float], list[float]]:
    """Row-major 6x6 pose and twist covariances of odometry whose noise standard deviations
    are ``noise_std = [X m, Y m, yaw rad, v m/s, r rad/s]`` (``plant.noise_std``): each
    variance at least :data:`COVARIANCE_FLOOR`, the planar motion's other axes at it."""
    X, Y, yaw, v, r = (max(float(a) ** 2, COVARIANCE_FLOOR) for a in noise_std)
    floor = COVARIANCE_FLOOR
    pose, twist = [0.0] * 36, [0.0] * 36
    for index, value in enumerate((X, Y, floor, floor, floor, yaw)):
        pose[7 * index] = value
    for index, value in enumerate((floor, v, floor, floor, floor, r)):
        twist[7 * index] = value
    return pose, twist


def odometry(s: npt.ArrayLike, u: float, seconds: float, world_frame: str,
             body_frame: str, covariance: tuple[list[float], list[float]] | None = None,
             vertical: npt.ArrayLike | None = None) -> Odometry:
    """Odometry of the world-frame state ``s = [X, Y, yaw, v, r]`` with surge speed ``u``;
    ``covariance``: the pose and twist covariances (:func:`covariances`), else zeros;
    ``vertical``: the vertical state ``[Z, theta, w, q]`` (m up, rad, m/s, rad/s), else a
    level vehicle at ``Z = 0``."""
    X, Y, yaw, v, r = (float(a) for a in s)
    Z, pitch, heave, pitch_rate = (0.0,) * 4 if vertical is None else (
        float(a) for a in vertical)
    msg = Odometry()
    msg.header.stamp = to_stamp(seconds)
    msg.header.frame_id = world_frame
    msg.child_frame_id = body_frame
    position = msg.pose.pose.position
    position.x, position.y, position.z = X, Y, Z
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = quaternion_from_pitch_yaw(pitch, yaw)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = u, v
    msg.twist.twist.linear.z = heave
    msg.twist.twist.angular.y, msg.twist.twist.angular.z = pitch_rate, r
    if covariance is not None:
        msg.pose.covariance, msg.twist.covariance = covariance
    return msg


def pose_twist(msg: Odometry) -> tuple[float, float, float, float, float]:
    """(X, Y, yaw, v, r) of an odometry message: world position (m), yaw (rad), body sway
    velocity (m/s) and yaw rate (rad/s)."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return (p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w), msg.twist.twist.linear.y,
            msg.twist.twist.angular.z)


def vertical_state(msg: Odometry) -> Array:
    """The vertical state ``[Z, theta, w, q]`` of an odometry message: height in the world
    frame (m, up), pitch (rad, positive nose down), heave velocity (m/s, body z up) and pitch
    rate (rad/s, about body y)."""
    p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    return np.array([p.z, pitch_from_quaternion(q.x, q.y, q.z, q.w), t.linear.z, t.angular.y])


def path_state(msg: Odometry, line: Line) -> Array:
    """Path-frame state [e, psi, v, r] of an odometry message with respect to ``line``."""
    return line.path_state(*pose_twist(msg))


def leg_frame(path_frame: str, leg: int, single_line: bool) -> str:
    """Frame id of the path frame of leg ``leg``: ``path_frame`` itself for a single line,
    ``path_frame_<leg>`` on a route."""
    return path_frame if single_line else f'{path_frame}_{leg}'


def leg_from_frame(frame_id: str, path_frame: str) -> int | None:
    """The leg index in a frame id made by :func:`leg_frame`; None for the plain path frame
    or an unknown frame."""
    prefix = f'{path_frame}_'
    if frame_id.startswith(prefix) and frame_id[len(prefix):].isdigit():
        return int(frame_id[len(prefix):])
    return None


def torque_command(N: float, seconds: float, body_frame: str, M: float = 0.0
                   ) -> WrenchStamped:
    """Rudder torque command ``torque.z = N`` (N m) in the body frame, and the stern-plane
    pitch moment ``torque.y = M`` (N m, positive nose down)."""
    msg = WrenchStamped()
    msg.header.stamp = to_stamp(seconds)
    msg.header.frame_id = body_frame
    msg.wrench.torque.y = float(M)
    msg.wrench.torque.z = float(N)
    return msg


def stern_command(delta: float, seconds: float, body_frame: str) -> JointState:
    """Stern-plane angle command: joint ``stern_plane`` at ``position = delta`` (rad,
    positive pitching the nose down)."""
    msg = JointState()
    msg.header.stamp = to_stamp(seconds)
    msg.header.frame_id = body_frame
    msg.name = [STERN_JOINT]
    msg.position = [float(delta)]
    return msg


def stern_angle(msg: JointState) -> float | None:
    """The stern-plane angle (rad) of a ``stern_angle`` or ``joint_states`` message: its
    ``stern_plane`` joint (or its only, unnamed position); None without a finite one."""
    return fin_position(msg.name, msg.position, STERN_JOINT)


def fin_command(delta: float, seconds: float, body_frame: str) -> JointState:
    """Fin angle command: joint ``rudder`` at ``position = delta`` (rad)."""
    msg = JointState()
    msg.header.stamp = to_stamp(seconds)
    msg.header.frame_id = body_frame
    msg.name = [RUDDER_JOINT]
    msg.position = [float(delta)]
    return msg


def forward_command(delta: float, joints: list[str]) -> Float64MultiArray:
    """Fin angle command for a ros2_control forward command controller: ``delta`` (rad) for
    each of its ``joints``, in its order (the joint names as the layout's label)."""
    msg = Float64MultiArray(data=[float(delta)] * len(joints))
    msg.layout.dim = [MultiArrayDimension(label=','.join(joints), size=len(joints),
                                          stride=len(joints))]
    return msg


def fin_angle(msg: JointState) -> float | None:
    """The fin angle (rad) of a ``rudder_angle`` message (:func:`auv_domp.estimation.gate.
    fin_position`)."""
    return fin_position(msg.name, msg.position)


def disturbance_messages(w: npt.ArrayLike, vehicle: VehicleParams, seconds: float,
                         path_frame: str, body_frame: str,
                         vertical: tuple[npt.ArrayLike, VerticalParams] | None = None
                         ) -> tuple[TwistStamped, WrenchStamped]:
    """The lumped disturbance ``w = [w1, w2, w3, w4]`` as (current, wrench) messages; with
    ``vertical = (w_v, params)`` also the vertical plane's (module docstring)."""
    w1, w2, w3, w4 = (float(a) for a in w)
    current = TwistStamped()
    current.header.stamp = to_stamp(seconds)
    current.header.frame_id = path_frame
    current.twist.linear.y, current.twist.angular.z = w1, w2
    wrench = WrenchStamped()
    wrench.header.stamp = current.header.stamp
    wrench.header.frame_id = body_frame
    wrench.wrench.force.y = vehicle.m22 * w3
    wrench.wrench.torque.z = vehicle.m33 * w4
    if vertical is not None:
        (v1, v2, v3, v4), params = (float(a) for a in vertical[0]), vertical[1]
        current.twist.linear.z, current.twist.angular.y = v1, v2
        wrench.wrench.force.z = params.heave_mass * v3
        wrench.wrench.torque.y = params.pitch_inertia * v4
    return current, wrench


def vertical_disturbance(current: TwistStamped, wrench: WrenchStamped,
                         params: VerticalParams) -> Array:
    """The vertical plane's lumped disturbance ``[w1, w2, w3, w4]`` from (current, wrench)
    messages (the inverse of :func:`disturbance_messages`)."""
    return np.array([current.twist.linear.z, current.twist.angular.y,
                     wrench.wrench.force.z / params.heave_mass,
                     wrench.wrench.torque.y / params.pitch_inertia])


def disturbance(current: TwistStamped, wrench: WrenchStamped, vehicle: VehicleParams) -> Array:
    """The lumped disturbance ``w`` from (current, wrench) messages."""
    return np.array([current.twist.linear.y, current.twist.angular.z,
                     wrench.wrench.force.y / vehicle.m22, wrench.wrench.torque.z / vehicle.m33])


def predicted_path(x_pred: npt.ArrayLike, line: Line, along: float, u: float, Ts: float,
                   seconds: float, world_frame: str,
                   height: Callable[[float, float], float] | None = None) -> Path:
    """The MPC prediction as a world-frame path.

    ``x_pred`` (Np + 1, 4) holds [e, psi, v, r]; the along-track position starts at
    ``along`` (m) and advances with the path-frame speed ``u cos psi - v sin psi``, the current
    along the line being unknown to the controller. ``height(t, s)``: the pose's ``z`` (m,
    up) at ``t`` s into the prediction and ``s`` m along the line (the vertical plan), else 0.
    """
    msg = Path()
    msg.header.stamp = to_stamp(seconds)
    msg.header.frame_id = world_frame
    s = along
    for i, (e, psi, v, _) in enumerate(np.asarray(x_pred)):
        pose = PoseStamped()
        pose.header.stamp = to_stamp(seconds + i * Ts)
        pose.header.frame_id = world_frame
        X, Y, yaw = line.pose_from_path(s, e, psi)
        pose.pose.position.x, pose.pose.position.y = X, Y
        if height is not None:
            pose.pose.position.z = float(height(i * Ts, s))
        q = pose.pose.orientation
        q.x, q.y, q.z, q.w = quaternion_from_yaw(yaw)
        msg.poses.append(pose)
        s += Ts * (u * math.cos(psi) - v * math.sin(psi))
    return msg


TRACKING_LABEL = 'e [m], psi [rad], v [m/s], r [rad/s], N [N m], N_max [N m]'
"""Label of the one dimension of ``mpc/tracking``: what each entry holds."""


def tracking(x: npt.ArrayLike, N: float, N_max: float) -> Float64MultiArray:
    """The control step for plots: path-frame state ``x`` [e, psi, v, r], the command ``N``
    and its limit ``N_max`` (N m), labelled by :data:`TRACKING_LABEL`."""
    data = [float(a) for a in np.asarray(x)[:4]] + [float(N), float(N_max)]
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=TRACKING_LABEL, size=6, stride=6)]
    return msg


VERTICAL_LABEL = ('e_z [m], theta_r [rad], w [m/s], q [rad/s], M [N m], M_max [N m], '
                  'depth [m], depth_reference [m], w1 [m/s], w2 [rad/s], w3 [m/s^2], '
                  'w4 [rad/s^2]')
"""Label of the one dimension of ``mpc/vertical``: what each entry holds."""


def vertical_tracking(x: npt.ArrayLike, M: float, M_max: float, depth: float,
                      reference: float, w_hat: npt.ArrayLike) -> Float64MultiArray:
    """The vertical step for plots and analysis: path state ``x`` [e_z, theta_r, w, q], the
    moment ``M`` and its limit (N m), the depth and the reference's (m, positive down) and the
    vertical estimate ``w_hat``, labelled by :data:`VERTICAL_LABEL`."""
    data = ([float(a) for a in np.asarray(x)[:4]] + [float(M), float(M_max), float(depth),
                                                     float(reference)]
            + [float(a) for a in np.asarray(w_hat)[:4]])
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=VERTICAL_LABEL, size=12, stride=12)]
    return msg


MARKER_NAMESPACE = 'auv_domp'
"""Namespace of every marker in :func:`markers`."""

VEHICLE_LENGTH = 1.6
"""Length of the vehicle arrow, m (about a REMUS 100)."""


def _marker(kind: int, marker_id: int, stamp: Time, frame: str, color: tuple, scale: float
            ) -> Marker:
    marker = Marker(type=kind, id=marker_id, ns=MARKER_NAMESPACE, action=Marker.ADD)
    marker.header.stamp, marker.header.frame_id = stamp, frame
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = marker.scale.z = scale
    marker.color = ColorRGBA(r=color[0], g=color[1], b=color[2], a=color[3])
    return marker


def _points(marker: Marker, xy: npt.ArrayLike, z: npt.ArrayLike = 0.0) -> Marker:
    xy = np.asarray(xy)
    heights = np.broadcast_to(np.asarray(z, dtype=float), (len(xy),))
    marker.points = [Point(x=float(x), y=float(y), z=float(h)) for (x, y), h in zip(xy, heights)]
    return marker


def vehicle_marker(pose: tuple[float, float, float], seconds: float, world_frame: str,
                   vertical: tuple[float, float] | None = None) -> Marker:
    """The vehicle as marker 4 of :func:`markers`: an arrow of length ``VEHICLE_LENGTH`` at
    ``pose`` (X, Y, yaw; m, m, rad) in ``world_frame``, stamped ``seconds``, with
    ``vertical`` = (Z m up, pitch rad) at its height and pitch (else level at z = 0).
    Published alone it moves the vehicle and leaves the rest of the view (markers replace
    those of the same namespace and id)."""
    vehicle = _marker(Marker.ARROW, 4, to_stamp(seconds), world_frame, (1.0, 0.3, 0.1, 1.0),
                      0.0)
    X, Y, yaw = pose
    Z, pitch = vertical if vertical is not None else (0.0, 0.0)
    position = vehicle.pose.position
    position.x, position.y, position.z = X, Y, float(Z)
    q = vehicle.pose.orientation
    q.x, q.y, q.z, q.w = quaternion_from_pitch_yaw(float(pitch), yaw)
    vehicle.scale.x, vehicle.scale.y, vehicle.scale.z = VEHICLE_LENGTH, 0.4, 0.4
    return vehicle


def markers(view: Scene, seconds: float, world_frame: str,
            vertical: tuple[float, float] | None = None,
            heights: npt.ArrayLike | None = None) -> MarkerArray:
    """The scene as markers in ``world_frame`` stamped ``seconds``: 0 route (grey line strip),
    1 waypoints (spheres), 2 active leg (green), 3 acceptance circle (yellow), 4 vehicle
    (:func:`vehicle_marker`, ``vertical`` its height and pitch). ``heights``: z of each
    waypoint (m, up: minus its depth, with the vertical plane), else 0."""
    stamp = to_stamp(seconds)
    vehicle = vehicle_marker(view.vehicle, seconds, world_frame, vertical)
    z = 0.0 if heights is None else np.asarray(heights, dtype=float)
    route = _points(_marker(Marker.LINE_STRIP, 0, stamp, world_frame, (0.6, 0.6, 0.6, 1.0),
                            0.3), view.route, z)
    waypoints = _points(_marker(Marker.SPHERE_LIST, 1, stamp, world_frame,
                                (0.2, 0.4, 1.0, 1.0), 2.0), view.route, z)
    leg = _points(_marker(Marker.LINE_STRIP, 2, stamp, world_frame, (0.1, 0.9, 0.2, 1.0),
                          0.6), view.active_leg, 0.05)
    circle = _points(_marker(Marker.LINE_STRIP, 3, stamp, world_frame, (1.0, 0.85, 0.1, 1.0),
                             0.2), view.circle)
    return MarkerArray(markers=[route, waypoints, leg, circle, vehicle])


def gate_odometry(msg: Odometry, gate: OdometryGate, clock) -> tuple[str | None, bool]:
    """:meth:`auv_domp.estimation.gate.OdometryGate.check` of an odometry message arriving now,
    against the node's ``clock`` (sim time under use_sim_time); the gate counts refusals."""
    p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    vertical = (p.z, t.linear.z, t.angular.y) if gate.vertical else None
    return gate.check(to_seconds(msg.header.stamp), msg.header.frame_id, msg.child_frame_id,
                      (p.x, p.y), (q.x, q.y, q.z, q.w), t.linear.x, t.linear.y, t.angular.z,
                      clock.now().nanoseconds * 1e-9, time.monotonic(), vertical)


def odometry_gate(config) -> OdometryGate:
    """The gate of a node's configuration (frames, ``safety.max_stamp_ahead``,
    ``safety.max_speed``)."""
    return OdometryGate(config.ros.world_frame, config.ros.body_frame,
                        GateLimits(max_ahead=config.safety.max_stamp_ahead or math.inf),
                        OdometryLimits(max_surge=config.safety.max_speed),
                        vertical=config.vertical.enabled)


def diagnostics(status: DiagnosticStatus, values: dict, stamp: Time) -> DiagnosticArray:
    """A one-status DiagnosticArray; ``values`` become key/value strings (floats with six
    significant digits, None as an empty string)."""
    status.values = [KeyValue(key=key, value='' if value is None else f'{value:.6g}'
                              if isinstance(value, float) else str(value))
                     for key, value in values.items()]
    msg = DiagnosticArray(status=[status])
    msg.header.stamp = stamp
    return msg
