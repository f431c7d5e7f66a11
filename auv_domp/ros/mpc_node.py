"""mpc_node: the DO-MPC cross-track controller.

Topics (relative names, except ``/diagnostics``):
- in ``odom`` (nav_msgs/Odometry): world pose, body twist; ``[e, psi, v, r]`` is computed
  against the line ``line.start -> line.end``.
- in ``disturbance/current`` (geometry_msgs/TwistStamped, ``linear.y = w1`` m/s,
  ``angular.z = w2`` rad/s) and ``disturbance/wrench`` (geometry_msgs/WrenchStamped,
  ``force.y = m22 w3`` N, ``torque.z = m33 w4`` N m).
- out ``rudder_torque`` (geometry_msgs/WrenchStamped, ``torque.z = N`` in N m, body frame),
  stamped with the odometry it answers, and repeated with each later odometry stamp until
  the next control step (zero-order hold).
- out ``mpc/predicted_path`` (nav_msgs/Path, world frame) and ``/diagnostics``
  (diagnostic_msgs/DiagnosticArray: solve time, status, iterations, failures, input ages).

A control step runs every ``mpc.Ts`` of odometry time: on the first odometry whose stamp
reaches the next control instant, once the estimate with that stamp has arrived (with the
observer disabled it uses ``what = 0``). Parameter changes are validated as a whole and the
solver is rebuilt before the next step. Parameters: README 'Parameters'.
"""

from __future__ import annotations

from collections import deque
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node

from auv_domp.geometry import Line
from auv_domp.metrics import percentiles_ms
from auv_domp.mpc import Mpc, MpcStep
from auv_domp.params import Config
from auv_domp.ros import conversions, qos
from auv_domp.ros.node_main import run_node
from auv_domp.ros.parameters import add_validation, declare_config

SOLVE_TIME_WINDOW = 10_000
"""Solve times kept for the diagnostics percentiles (bounded memory on long missions)."""

STAMP_TOLERANCE = 1e-6
"""Stamps closer than this are the same instant, s."""


class MpcNode(Node):
    """The controller; a Node subclass so tests can compose it with the plant and observer."""

    def __init__(self, **kwargs) -> None:
        super().__init__('mpc_node', **kwargs)
        self.config = declare_config(self)
        self._build(self.config)
        self._rebuild: Config | None = None
        self._next_time: float | None = None
        self._pending: Odometry | None = None
        self._estimate_parts: dict[float, dict[str, object]] = {}
        self._estimate: tuple[float, np.ndarray] | None = None
        self._last_odom_time: float | None = None
        self._last_step: MpcStep | None = None
        self._solve_times: deque[float] = deque(maxlen=SOLVE_TIME_WINDOW)
        self.steps = 0
        self.late_estimates = 0

        self.torque_pub = self.create_publisher(WrenchStamped, 'rudder_torque', qos.PUBLISHER)
        self.path_pub = self.create_publisher(Path, 'mpc/predicted_path', qos.PUBLISHER)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', qos.PUBLISHER)
        self.create_subscription(TwistStamped, 'disturbance/current',
                                 lambda m: self._on_estimate_part('current', m), qos.ESTIMATE)
        self.create_subscription(WrenchStamped, 'disturbance/wrench',
                                 lambda m: self._on_estimate_part('wrench', m), qos.ESTIMATE)
        self.create_subscription(Odometry, 'odom', self._on_odom, qos.ODOMETRY_CONTROL)
        self.create_timer(self.config.ros.diagnostics_period, self._publish_diagnostics)
        add_validation(self, self._on_config)
        mpc = self.config.mpc
        self.get_logger().info(
            f'{mpc.model} MPC, Ts {mpc.Ts:g} s, Np {mpc.Np}, Nc {mpc.Nc}, solver {mpc.solver}, '
            f'offset-free {mpc.offset_free}, observer {self.config.observer.enabled}, '
            f'N_max {self.mpc.N_max:.3f} N m, line {self.config.line.start} -> '
            f'{self.config.line.end}')

    def _build(self, config: Config) -> None:
        self.line = Line(tuple(config.line.start), tuple(config.line.end))
        self.mpc = Mpc(config.mpc, config.vehicle)

    def _on_config(self, config: Config) -> None:
        self._rebuild = config

    # -- Inputs -------------------------------------------------------------------------------

    def _on_estimate_part(self, part: str, msg) -> None:
        seconds = conversions.to_seconds(msg.header.stamp)
        parts = self._estimate_parts.setdefault(seconds, {})
        parts[part] = msg
        if len(parts) == 2:
            w = conversions.disturbance(parts['current'], parts['wrench'], self.config.vehicle)
            self._estimate = (seconds, w)
            self._estimate_parts = {t: p for t, p in self._estimate_parts.items() if t > seconds}
            self._try_step()

    def _on_odom(self, msg: Odometry) -> None:
        seconds = conversions.to_seconds(msg.header.stamp)
        self._last_odom_time = seconds
        if self._pending is not None:
            # The estimate for the pending instant never came: act on what there is.
            self.late_estimates += 1
            self.get_logger().warn('no disturbance estimate for the control instant; using '
                                   'the latest one', throttle_duration_sec=5.0)
            self._step(self._pending)
        if self._next_time is None:
            self._next_time = seconds
        if seconds + STAMP_TOLERANCE >= self._next_time:
            self._pending = msg
            self._try_step()
        elif self._last_step is not None:
            # Between control instants the held command is repeated at the odometry rate, so
            # a consumer that joined late or dropped one still gets the current command.
            self.torque_pub.publish(conversions.torque_command(
                self._last_step.N, seconds, self.config.ros.body_frame))

    def _try_step(self) -> None:
        if self._pending is None:
            return
        seconds = conversions.to_seconds(self._pending.header.stamp)
        if (not self.config.observer.enabled or (
                self._estimate is not None
                and self._estimate[0] + STAMP_TOLERANCE >= seconds)):
            self._step(self._pending)

    # -- Control step -------------------------------------------------------------------------

    def _step(self, msg: Odometry) -> None:
        self._pending = None
        seconds = conversions.to_seconds(msg.header.stamp)
        if self._rebuild is not None:
            self.config, self._rebuild = self._rebuild, None
            self._build(self.config)
        w_hat = (self._estimate[1] if self.config.observer.enabled and self._estimate
                 is not None else np.zeros(4))
        x = conversions.path_state(msg, self.line)
        step = self.mpc.step(x, w_hat)
        ros = self.config.ros
        self.torque_pub.publish(conversions.torque_command(step.N, seconds, ros.body_frame))
        X, Y, _, _, _ = conversions.pose_twist(msg)
        self.path_pub.publish(conversions.predicted_path(
            step.x_pred, self.line, self.line.along_track(X, Y), self.config.vehicle.u,
            self.config.mpc.Ts, seconds, ros.world_frame))
        self._last_step = step
        self._solve_times.append(step.solve_time)
        self.steps += 1
        Ts = self.config.mpc.Ts
        self._next_time = self._next_time + Ts
        if self._next_time <= seconds:
            self._next_time = seconds + Ts

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f'{self.get_name()}: solver', hardware_id='auv_domp')
        step = self._last_step
        if step is None:
            status.level, status.message = DiagnosticStatus.WARN, 'waiting for odometry'
        elif step.fallback:
            status.level, status.message = DiagnosticStatus.WARN, f'fallback: {step.status}'
        else:
            status.level, status.message = DiagnosticStatus.OK, step.status
        solve = percentiles_ms(self._solve_times)
        now = self.get_clock().now().nanoseconds * 1e-9
        values = {
            'steps': self.steps, 'solver_failures': self.mpc.failures,
            'late_estimates': self.late_estimates,
            'last_solve_ms': None if step is None else step.solve_time * 1e3,
            'last_iterations': None if step is None else step.iterations,
            'last_N': None if step is None else step.N,
            **{f'solve_ms_{k}': v for k, v in solve.items()},
            'odom_stamp': self._last_odom_time,
            'estimate_stamp': None if self._estimate is None else self._estimate[0],
            # Ages on the node clock (sim time under use_sim_time): staleness of the inputs.
            'odom_age_s': None if self._last_odom_time is None else now - self._last_odom_time,
            'estimate_age_s': None if self._estimate is None else now - self._estimate[0],
        }
        status.values = [KeyValue(key=k, value='' if v is None else f'{v:.6g}'
                                  if isinstance(v, float) else str(v))
                         for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(msg)


def main(args=None) -> int:
    """Entry point of ``mpc_node``."""
    return run_node(MpcNode, args)


if __name__ == '__main__':
    sys.exit(main())
