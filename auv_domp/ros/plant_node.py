"""plant_node: the simulated vehicle, publishing odometry and sim time.

Topics (names relative, so namespaces and remapping work):
- out ``odom`` (nav_msgs/Odometry): pose in ``ros.world_frame`` (odom), twist in
  ``ros.body_frame`` (base_link) relative to the water: ``linear.x = u`` (the surge speed of
  ``plant.surge_steps``), ``linear.y = v`` (m/s), ``angular.z = r``.
- out ``truth/disturbance/current`` (geometry_msgs/TwistStamped) and
  ``truth/disturbance/wrench`` (geometry_msgs/WrenchStamped): the true lumped disturbance
  for the reference line, in the layout of the observer's estimate (with the vertical plane
  also its truth on a level leg: the vertical current, the heave force, the pitch moment).
- out ``joint_states`` (sensor_msgs/JointState): joint ``rudder`` with the fin angle applied
  over the period ending at the stamp (``position``, rad, its mean) and the torque it gave
  (``effort``, N m), stamped like the odometry: the actuator feedback a vehicle reports
  (``observer.input: feedback``); with the vertical plane also joint ``stern_plane`` (the
  stern-plane angle over the same period, rad, its mean, and its pitch moment, N m).
- With ``vertical.enabled`` the vertical plane is simulated beside the horizontal one
  (:class:`~auv_domp.vertical_plant.VerticalPlant`: the ``vertical`` group's coefficients, or
  ``plant_vertical``'s with ``plant.own_vertical``, and the ``vertical`` group's
  environment): the odometry carries ``position.z`` (m, up), the pitch in the orientation,
  ``linear.z = w`` and ``angular.y = q``; the stern planes take ``torque.y`` of
  ``rudder_torque`` (N m, turned into the plant's own stern-plane angle), or with
  ``plant.input: fin`` ``stern_angle`` (sensor_msgs/JointState, joint ``stern_plane``, rad).
- out ``/clock`` (rosgraph_msgs/Clock) when ``ros.publish_clock``.
- out ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): status ``plant_node: lockstep``
  every ``ros.diagnostics_period`` s of steady time and when the plant pauses at
  ``ros.pause_at``: ``sim_time`` (s), ``ticks``, ``waited_ticks`` (ticks spent waiting for an
  answer), ``unanswered_ticks`` (ticks that went on with the held command, since the start),
  ``command_wait``; WARN when a tick went on unanswered since the last report.
- in ``rudder_torque`` (geometry_msgs/WrenchStamped): ``torque.z = N`` (N m), held; or, with
  ``plant.input: fin``, ``rudder_angle`` (sensor_msgs/JointState, joint ``rudder``, rad).
  Either drives the simulated vehicle's fin (``plant.own_vehicle``: the ``plant_vehicle``
  group, else ``vehicle``) through its lag and limits.
- service ``~/start`` (std_srvs/Trigger) when ``ros.start_paused``: refused until a first
  ``rudder_torque`` has arrived; until then the initial state is published every tick.
  With ``ros.pause_at`` the plant pauses again at that sim time and publishes its last state
  every tick from then on.

The plant steps on a steady wall-clock timer, ``1 / observer.rate`` simulated seconds per tick,
``ros.speed`` times faster than real time. Each tick integrates the last period with the
newest torque (RK4 at ``plant.dt``) and publishes the state, with the odometry noise of
``plant.noise_std``; the current follows ``plant.current_model`` (docs/routes.md 'Currents and
noise'). A tick waits (up to ``ros.command_wait`` ticks) for the command that answers the
last odometry, so that a run faster than real time stays in step with the controller.
Parameters: docs/parameters.md.
"""

from __future__ import annotations

import math
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from auv_domp import topics
from auv_domp.plant import lumped_disturbance, Plant, surge_speed
from auv_domp.route import Route
from auv_domp.ros import conversions, qos
from auv_domp.ros.node_main import run_node
from auv_domp.ros.parameters import declare_config
from auv_domp.runtime.throttle import ThrottledLogger
from auv_domp.vertical_plant import VerticalPlant


class PlantNode(Node):
    """Simulated AUV; a Node subclass so tests can run it in one executor with the others."""

    def __init__(self, **kwargs) -> None:
        super().__init__('plant_node', **kwargs)
        self.log = ThrottledLogger(self.get_logger())
        self.config = config = declare_config(self, 'plant_node')
        self.period = 1.0 / config.observer.rate
        self.plant = Plant(config, self.period)
        self.line = Route.from_config(config).legs[0]
        self.N = 0.0
        self.delta = 0.0  # fin command (plant.input: fin), rad
        self.vertical = (VerticalPlant(config, self.period) if config.vertical.enabled
                         else None)
        self.M = 0.0  # stern-plane moment command, N m
        self.stern = 0.0  # stern-plane angle command (plant.input: fin), rad
        # The stern-plane angle comes on a topic of its own: a tick waits for both answers.
        self._stern_stamp = math.inf if self.vertical is None or config.plant.input != 'fin' \
            else -1.0
        self._N_stamp = -1.0  # stamp of the odometry the newest command answers, s
        self._waited = 0
        self.waits = 0
        # Running ticks that went on with the held command (the answer did not come within
        # ros.command_wait ticks): a run with any is not the pure simulation.
        self.unanswered = 0
        self._reported_unanswered = 0
        self.ticks = 0
        self.commanded = False
        self.running = not config.ros.start_paused

        # The odometry's covariance from the simulated navigation noise (plant.noise_std).
        self._covariance = conversions.covariances(config.plant.noise_std)
        self.odom_pub = self.create_publisher(Odometry, topics.ODOM, qos.PUBLISHER)
        self.fin_pub = self.create_publisher(JointState, topics.JOINT_STATES, qos.PUBLISHER)
        self.truth_pubs = (
            self.create_publisher(TwistStamped, topics.TRUTH_CURRENT, qos.PUBLISHER),
            self.create_publisher(WrenchStamped, topics.TRUTH_WRENCH, qos.PUBLISHER))
        self.clock_pub = (self.create_publisher(ClockMsg, topics.CLOCK, qos.CLOCK)
                          if config.ros.publish_clock else None)
        if config.plant.input == 'fin':
            self.create_subscription(JointState, topics.RUDDER_ANGLE, self._on_fin, qos.COMMAND)
            if self.vertical is not None:
                self.create_subscription(JointState, topics.STERN_ANGLE, self._on_stern,
                                         qos.COMMAND)
        else:
            self.create_subscription(WrenchStamped, topics.RUDDER_TORQUE, self._on_torque,
                                     qos.COMMAND)
        self.create_service(Trigger, '~/start', self._on_start)
        # On the steady clock, as the other nodes' diagnostics: they go on while paused.
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.PUBLISHER)
        self.create_timer(config.ros.diagnostics_period, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        # The plant is the clock source: its timer runs on the steady wall clock.
        self.timer = self.create_timer(self.period / config.ros.speed, self._on_timer,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'plant at {config.observer.rate:g} Hz sim time, x{config.ros.speed:g} real time, '
            f'current {config.plant.current} m/s, sway force {config.plant.sway_force:g} N, '
            f'{"paused until ~/start" if not self.running else "running"}')

    @property
    def sim_time(self) -> float:
        """Simulated time of the present state, s."""
        return self.ticks * self.period

    def _on_start(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        # Starting before the controller is heard would run the first periods uncontrolled.
        if not self.commanded:
            response.success = False
            response.message = 'no rudder command received yet; call again when the MPC runs'
            return response
        self.running = True
        response.success, response.message = True, f'running from t = {self.sim_time:g} s'
        return response

    def _on_torque(self, msg: WrenchStamped) -> None:
        if not math.isfinite(msg.wrench.torque.z):
            # The simulated vehicle would integrate it into a NaN state for ever.
            self.log.warn(f'non-finite rudder_torque ({msg.wrench.torque.z}) ignored', 5.0)
            return
        self.N = msg.wrench.torque.z
        if math.isfinite(msg.wrench.torque.y):
            self.M = msg.wrench.torque.y
        self._N_stamp = max(self._N_stamp, conversions.to_seconds(msg.header.stamp))
        self.commanded = True

    def _on_fin(self, msg: JointState) -> None:
        delta = conversions.fin_angle(msg)
        if delta is None:
            self.log.warn('rudder_angle without a finite "rudder" position ignored', 5.0)
            return
        self.delta = delta
        self._N_stamp = max(self._N_stamp, conversions.to_seconds(msg.header.stamp))
        self.commanded = True

    def _on_stern(self, msg: JointState) -> None:
        delta = conversions.stern_angle(msg)
        if delta is None:
            self.log.warn('stern_angle without a finite "stern_plane" position ignored', 5.0)
            return
        self.stern = delta
        self._stern_stamp = max(self._stern_stamp, conversions.to_seconds(msg.header.stamp))

    def _on_timer(self) -> None:
        # While paused the initial state is published again and again, so that late joiners
        # of the graph see it; time starts when ~/start is called. Each running tick
        # integrates the period just ended with the newest torque, which answers the
        # previous odometry.
        pause_at = self.config.ros.pause_at
        if self.running and pause_at > 0.0 and self.sim_time >= pause_at - 1e-9:
            self.running = False
            self.get_logger().info(f'paused at t = {self.sim_time:g} s (ros.pause_at)')
            self._publish_diagnostics()  # the run's account, at once
        if self.running:
            # Faster than real time a tick can come before the controller has answered the
            # last odometry: wait up to ros.command_wait ticks for it, then go on with the
            # held command (a dead controller slows the simulation, it does not stop it).
            answered = min(self._N_stamp, self._stern_stamp) >= self.sim_time - 1e-6
            if not answered and self._waited < self.config.ros.command_wait:
                self._waited += 1
                self.waits += 1
                return
            self._waited = 0
            self.unanswered += not answered
            if self.vertical is not None:
                # The horizontal plane moves at the pitch and heave velocity of the period's
                # start (the 3-D kinematics), as in simulate.
                self.plant.attitude = (float(self.vertical.s[1]), float(self.vertical.s[2]))
            self._advance_vertical()
            if self.config.plant.input == 'fin':
                self.plant.advance_fin(self.delta)
            else:
                self.plant.advance(self.N)
            self.ticks += 1
        self._publish(self.sim_time)

    def _advance_vertical(self) -> None:
        """The vertical plane over the period about to be integrated, at the surge speed of
        its start, with the stern-plane angle commanded or the one giving the moment."""
        if self.vertical is None:
            return
        u = surge_speed(self.config, self.plant.t)
        delta = (self.stern if self.config.plant.input == 'fin'
                 else self.vertical.vehicle.fin_angle(self.M, u))
        self.vertical.advance(delta, u)

    def _publish(self, seconds: float) -> None:
        stamp = conversions.to_stamp(seconds)
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        ros = self.config.ros
        measured = self.plant.measured()
        surge = self.plant.reported_surge(self.plant.u, measured[2])
        vertical = None if self.vertical is None else self.vertical.s
        self.odom_pub.publish(conversions.odometry(measured, surge, seconds, ros.world_frame,
                                                   ros.body_frame, self._covariance, vertical))
        fin = conversions.fin_command(self.plant.fin_mean, seconds, ros.body_frame)
        fin.effort = [self.plant.vehicle.fin_torque(self.plant.fin_mean, self.plant.u)]
        if self.vertical is not None:
            stern = self.vertical.fin_mean
            fin.name.append(conversions.STERN_JOINT)
            fin.position.append(stern)
            fin.effort.append(self.vertical.vehicle.stern_moment(stern, self.plant.u))
        self.fin_pub.publish(fin)
        # Truth across the first leg (the line), with the current of the present period.
        truth = lumped_disturbance(self.config, self.line)
        truth[0] = self.line.normal_current(tuple(self.plant.current))
        vertical = None if self.vertical is None else (
            self.vertical.lumped_disturbance(self.config.vertical.current),
            self.config.simulated_vertical)
        for pub, msg in zip(self.truth_pubs, conversions.disturbance_messages(
                truth, self.config.simulated_vehicle, seconds, ros.path_frame,
                ros.body_frame, vertical)):
            pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f'{self.get_name()}: lockstep', hardware_id='auv_domp')
        status.level, status.message = DiagnosticStatus.OK, 'in step with the controller'
        if not self.running:
            status.message = 'paused'
        # WARN for what happened since the last report, not for the life of the process.
        new = self.unanswered - self._reported_unanswered
        if new:
            status.level = DiagnosticStatus.WARN
            status.message = (f'{new} ticks went on with the held command: no answer within '
                              f'ros.command_wait = {self.config.ros.command_wait} ticks')
        self._reported_unanswered = self.unanswered
        values = {'sim_time': self.sim_time, 'ticks': self.ticks, 'waited_ticks': self.waits,
                  'unanswered_ticks': self.unanswered,
                  'command_wait': self.config.ros.command_wait, 'running': self.running}
        self.diag_pub.publish(conversions.diagnostics(status, values,
                                                      self.get_clock().now().to_msg()))


def main(args=None) -> int:
    """Entry point of ``plant_node``."""
    return run_node(PlantNode, args, node_name='plant_node', doc=__doc__)


if __name__ == '__main__':
    sys.exit(main())
