"""mpc_node: the DO-MPC cross-track controller.

Topics (relative names, except ``/diagnostics``):
- in ``odom`` (nav_msgs/Odometry): world pose, body twist relative to the water;
  ``[e, psi, v, r]`` is computed against the active leg of the route (``guidance.waypoints``,
  or the line ``line.start -> line.end``), switched by the route's rule at every accepted
  odometry. ``twist.linear.x`` is the measured surge speed (``mpc.speed_source``).
- in ``disturbance/current`` (geometry_msgs/TwistStamped, ``linear.y = w1`` m/s,
  ``angular.z = w2`` rad/s) and ``disturbance/wrench`` (geometry_msgs/WrenchStamped,
  ``force.y = m22 w3`` N, ``torque.z = m33 w4`` N m).
- out ``rudder_torque`` (geometry_msgs/WrenchStamped, ``torque.z = N`` in N m, body frame),
  stamped with the odometry it answers, and repeated with each later odometry stamp until
  the next control step (zero-order hold).
- out ``rudder_angle`` (sensor_msgs/JointState, joint ``rudder``, ``position = delta`` in
  rad, body frame): the same command as a fin angle ``delta = N / (k u^2)`` at the measured
  speed, within ``+-vehicle.delta_max``; positive turns to port. Same stamps and hold.
- with ``vertical.enabled`` (docs/vertical.md): the odometry's ``position.z``, pitch,
  ``linear.z`` and ``angular.y`` drive the vertical plane (its observer and its DO-MPC, or
  the PID baseline, in this node), every ``vertical.Ts`` of odometry time. Out: the
  stern-plane moment as ``torque.y = M`` of ``rudder_torque`` (N m, positive pitching the
  nose down), the stern-plane angle as ``stern_angle`` (sensor_msgs/JointState, joint
  ``stern_plane``, rad, at the measured speed, within ``+-vertical.stern_max``), both with
  the rudder's stamps and hold (every moment sent through the rudder's last guard: at
  ``M_max(u)`` of the moment's speed and, with ``vertical.stern_rate_limit``, that angle
  rate), and
  ``mpc/vertical`` (std_msgs/Float64MultiArray, every vertical step: ``[e_z, theta_r, w, q,
  M, M_max, depth, depth_reference, w1, w2, w3, w4]`` in m, rad, m/s, rad/s, N m, N m, m, m,
  and the vertical estimate in the model's units). With ``observer.input: feedback`` also in
  ``joint_states`` (sensor_msgs/JointState, joint ``stern_plane``, rad, stamped with the end
  of the interval it was applied over): the vertical observer books its moment instead of
  the command, and a sample waits for it (up to the next odometry, or a later report) while
  reports come; an interval without it books the command, counted (``stern_fallbacks``).
- out ``fin_commands`` (std_msgs/Float64MultiArray, with ``ros.fin_command_joints``): the same
  fin angle for each joint of a ros2_control forward command controller, in its order
  (remap to the controller's ``~/commands``).
- out ``mpc/predicted_path`` (nav_msgs/Path, world frame; with the vertical plane the poses
  at the heights of its plan), ``mpc/markers``
  (visualization_msgs/MarkerArray, world frame: the vehicle arrow every control step; route,
  waypoints, active leg and acceptance circle at a leg change and every second),
  ``mpc/tracking`` (std_msgs/Float64MultiArray, every control step: ``[e, psi, v, r, N,
  N_max]`` in m, rad, m/s, rad/s, N m, N m, for plots) and ``/diagnostics``
  (diagnostic_msgs/DiagnosticArray: solve time, status, iterations, failures, input ages).
- in ``route`` (nav_msgs/Path in ``ros.world_frame``, z up): a route sent at run time,
  flown from the next control step on from its first leg; refused with the reason (log,
  ``/diagnostics``) and the route in force kept when it is in another frame, has fewer than 2
  or more than ``guidance.max_route_poses`` poses, a non-finite coordinate, a repeated
  waypoint or (``vertical.enabled``) a depth outside the envelope (auv_domp/ros/route_input.py).
- service ``~/ready`` (std_srvs/Trigger): success once odometry and, with the observer
  enabled, a current disturbance estimate have arrived, and with ``observer.input: feedback``
  and the vertical plane a stern-plane report (``auv-domp run`` starts the plant only then).

The controller is the DO-MPC or the ILOS baseline (``guidance.controller``); the
feasibility monitor reports on ``/diagnostics`` (WARN, and a log line) when the estimated
disturbance needs more than ``N_max`` to hold the line. A control step runs every ``mpc.Ts``
of odometry time: on the first odometry whose stamp
reaches the next control instant, once the estimate with that stamp has arrived (with the
observer disabled it uses ``what = 0``). Parameter changes are validated as a whole; the new
controller is built in a worker thread while the running one keeps commanding, and takes over
at the next step once ready. Implausible odometry is rejected, stale inputs make it
publish a safe command or plan with a fallback estimate (docs/faults.md). Parameters:
docs/parameters.md.
"""

from __future__ import annotations

from collections import deque
import queue
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from auv_domp.control.guidance import Feasibility, Guidance
from auv_domp.control.vertical_guidance import VerticalCommand, VerticalGuidance
from auv_domp.control.command import Command, CommandLimiter, SternPlane
from auv_domp.control.health import controller_health, controller_status, ERROR, OK, WARN
from auv_domp.metrics import percentiles_ms
from auv_domp.control.mpc import MpcStep
from auv_domp import topics
from auv_domp.config import Config
from auv_domp.ros import conversions, qos
from auv_domp.ros.managed import Managed
from auv_domp.ros.node_main import run_node, start_managed
from auv_domp.ros.parameters import add_validation, declare_config
from auv_domp.ros.route_input import RouteInput
from auv_domp.runtime.scheduling import normal_scheduling
from auv_domp.runtime.throttle import ThrottledLogger
from auv_domp.view.scene import scene
from auv_domp.estimation.feedback import missing_text, refused_text, ReportedAngles
from auv_domp.estimation.speed_filter import SurgeSpeed

SOLVE_TIME_WINDOW = 10_000
"""Solve times kept for the diagnostics percentiles (bounded memory on long missions)."""
HEALTH_WINDOW = 20
"""Recent steps whose solve times are judged against the control period."""

STAMP_TOLERANCE = 1e-6
"""Stamps closer than this are the same instant, s."""

MARKER_PERIOD = 1.0
"""Steady-clock seconds between full marker arrays (route, leg, circle), s."""

STALE_CHECK_PERIOD = 0.1
"""How often the input ages are checked, steady-clock seconds."""

REBUILD_SETTLE = 0.1
"""A parameter change is built once no other has come for this long, s."""
REBUILD_WAIT = 1.0
"""...or once changes have kept coming for this long, s (a storm still takes effect)."""
LEVELS = {OK: DiagnosticStatus.OK, WARN: DiagnosticStatus.WARN, ERROR: DiagnosticStatus.ERROR}
"""The status levels of :func:`auv_domp.control.health.controller_status` as diagnostic
levels."""


def limiters(config: Config) -> tuple[CommandLimiter, CommandLimiter]:
    """The last guards of the rudder's and the stern planes' commands."""
    return (CommandLimiter(config.vehicle, config.mpc.fin_rate_limit),
            CommandLimiter(SternPlane(config.vertical), config.vertical.stern_rate_limit))


class MpcNode(Managed, LifecycleNode):
    """The controller, a managed (lifecycle) node: configured, it has built its solver and
    takes odometry and estimates; active, it commands (``ros.autostart`` does both at start).
    A Node subclass so tests can compose it with the plant and the observer."""

    CONTROL = True
    """In the control path: ``ros.thread_priority`` applies (node_main)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('mpc_node', **kwargs)
        self.log = ThrottledLogger(self.get_logger())
        self.config = declare_config(self, 'mpc_node')
        self.gate = conversions.odometry_gate(self.config)
        self.speed = SurgeSpeed(self.config)
        self.limiter, self.stern_limiter = limiters(self.config)
        self.guidance: Guidance | None = None  # built at configure
        self.vertical: VerticalGuidance | None = None  # with vertical.enabled
        self._vertical_step: VerticalCommand | None = None
        self._vertical_x: np.ndarray | None = None
        self._vertical_state: np.ndarray | None = None  # [Z, theta, w, q] of the last sample
        self._vertical_times: deque[float] = deque(maxlen=SOLVE_TIME_WINDOW)
        self.vertical_steps = 0
        self.vertical_failures = 0
        self._sterns: ReportedAngles | None = None  # stern-plane feedback (observer.input)
        self._parked: tuple[Odometry, float, float, float] | None = None  # waits for it
        self._reported_stern_fallbacks = self._reported_stern_refusals = 0
        self._init_managed()  # commands go out only in the active state
        # Runtime parameter changes: a new controller is built by a worker thread while the
        # running one keeps commanding, and takes over at the next control step once ready.
        self._requests: queue.Queue[Config] = queue.Queue()
        self._requested: Config | None = None  # the newest configuration asked for
        self._route: Config | None = None  # a received route waiting for the next step
        self.routes = RouteInput()
        self._built: tuple[Config, Guidance, float] | None = None
        self._built_lock = threading.Lock()
        self.rebuilds = 0
        threading.Thread(target=self._builder, name='controller_builder', daemon=True).start()
        self._next_time: float | None = None
        self._pending: Odometry | None = None
        self._estimate_parts: dict[float, dict[str, object]] = {}
        self._estimate: tuple[float, np.ndarray] | None = None
        self._last_odom_time: float | None = None
        self._last_step: MpcStep | None = None
        self._step_stamp: float | None = None  # odometry stamp of the last control step, s
        self._feasibility: Feasibility | None = None
        self.infeasible_steps = 0
        self._solve_times: deque[float] = deque(maxlen=SOLVE_TIME_WINDOW)
        self._successes: deque[bool] = deque(maxlen=SOLVE_TIME_WINDOW)
        self.steps = 0
        self.late_estimates = 0
        self._reported_rejections = 0
        # Fault handling (docs/faults.md): input ages on the steady clock, because sim time
        # stops with a dead plant.
        self._odom_arrival: float | None = None
        self._estimate_arrival: float | None = None
        self._good_estimate: np.ndarray | None = None
        self.odom_stale = False
        self.stale_events = 0
        self.estimate_stale = False
        self.estimate_fallbacks = 0
        self.clamped_estimates = 0
        self._reported_clamps = 0

        self._marker_leg, self._marker_time = None, -MARKER_PERIOD
        # In every state: the diagnostics (on the steady clock: they must go on when sim time
        # stops with a dead plant), ~/ready and the parameter validation.
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.PUBLISHER)
        self.create_timer(self.config.ros.diagnostics_period, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_service(Trigger, '~/ready', self._on_ready)
        add_validation(self, self._on_config)
        if self.config.ros.autostart:
            start_managed(self)

    # -- Lifecycle (a managed node: ros2 lifecycle set /mpc_node configure | activate ...) ----

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Build the controller (the solver compiled or taken from the cache) and create the
        command path's publishers, subscriptions and timers; nothing is commanded yet."""
        try:
            self.guidance = Guidance(self.config)
            self.vertical = (VerticalGuidance(self.config, self.guidance.route)
                             if self.config.vertical.enabled else None)
        except Exception as err:  # noqa: BLE001 - to ErrorProcessing, with the reason
            self.last_error = f'building the controller failed: {err}'
            return TransitionCallbackReturn.ERROR
        self.last_error = ''
        self.gate = conversions.odometry_gate(self.config)
        self.speed = SurgeSpeed(self.config)
        self.limiter, self.stern_limiter = limiters(self.config)
        self._next_time, self._pending, self._parked = None, None, None
        self._sterns, self._reported_stern_fallbacks = None, 0
        self._reported_stern_refusals = 0
        if self.vertical is not None and self.config.observer.input == 'feedback':
            self._sterns = ReportedAngles(self.config.observer.feedback_window,
                                          self.config.vertical.stern_max)
        self.torque_pub = self.create_publisher(WrenchStamped, topics.RUDDER_TORQUE, qos.PUBLISHER)
        self.fin_pub = self.create_publisher(JointState, topics.RUDDER_ANGLE, qos.PUBLISHER)
        self.path_pub = self.create_publisher(Path, topics.PREDICTED_PATH, qos.PUBLISHER)
        self.marker_pub = self.create_publisher(MarkerArray, topics.MARKERS, qos.PUBLISHER)
        self.tracking_pub = self.create_publisher(Float64MultiArray, topics.TRACKING,
                                                  qos.PUBLISHER)
        publishers = [self.torque_pub, self.fin_pub, self.path_pub, self.marker_pub,
                      self.tracking_pub]
        self.stern_pub = self.vertical_pub = None
        if self.vertical is not None:
            self.stern_pub = self.create_publisher(JointState, topics.STERN_ANGLE, qos.PUBLISHER)
            self.vertical_pub = self.create_publisher(Float64MultiArray, topics.VERTICAL,
                                                      qos.PUBLISHER)
            publishers += [self.stern_pub, self.vertical_pub]
        self.fin_joints = [j.strip() for j in self.config.ros.fin_command_joints.split(',')
                           if j.strip()]
        self.forward_pub = None
        if self.fin_joints:  # a ros2_control forward command controller takes the fin
            self.forward_pub = self.create_publisher(Float64MultiArray, topics.FIN_COMMANDS,
                                                     qos.PUBLISHER)
            publishers.append(self.forward_pub)
        # The feedback first: in one pass of the executor it is taken before an estimate
        # that came after it (the estimate waited for the same joint_states).
        subscriptions = [] if self._sterns is None else [
            self.create_subscription(JointState, topics.JOINT_STATES, self._on_joint_states,
                                     qos.FEEDBACK)]
        subscriptions += [
            self.create_subscription(TwistStamped, topics.CURRENT,
                                     lambda m: self._on_estimate_part('current', m),
                                     qos.ESTIMATE),
            self.create_subscription(WrenchStamped, topics.WRENCH,
                                     lambda m: self._on_estimate_part('wrench', m),
                                     qos.ESTIMATE),
            self.create_subscription(Odometry, topics.ODOM, self._on_odom,
                                     qos.ODOMETRY_CONTROL),
            self.create_subscription(Path, topics.ROUTE, self._on_route, qos.ROUTE)]
        timer = self.create_timer(STALE_CHECK_PERIOD, self._check_stale,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._entities = ([(self.destroy_publisher, e) for e in publishers]
                          + [(self.destroy_subscription, e) for e in subscriptions]
                          + [(self.destroy_timer, timer)])
        mpc, controller = self.config.mpc, self.config.guidance.controller
        route = self.guidance.route
        what = (f'{mpc.model} MPC, Ts {mpc.Ts:g} s, Np {mpc.Np}, Nc {mpc.Nc}, solver '
                f'{mpc.solver}, offset-free {mpc.offset_free}, observer '
                f'{self.config.observer.enabled}' if controller == 'mpc'
                else f'no prediction, Ts {mpc.Ts:g} s')
        self.get_logger().info(
            f'{controller}: {what}, N_max {self.guidance.N_max:.3f} N m, '
            + (f'line {self.config.line.start} -> {self.config.line.end}'
               if route.is_single_line else f'route of {len(route.legs)} legs'))
        return self._entered('inactive')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Command from the next control instant on."""
        self._next_time, self._pending, self._parked = None, None, None
        if self.vertical is not None:
            self.vertical.restart()  # no moment was applied while inactive
        self.active = True
        self.get_logger().info('active: commanding')
        return self._entered('active')

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """One zero command (the fin centred), then silence; the inputs are still taken."""
        self.active = False
        now = self.get_clock().now().nanoseconds * 1e-9
        self._send(self.limiter.centred(self.speed.value, now), now,
                   self.stern_limiter.centred(self.speed.value, now))
        if self.guidance.mpc is not None:
            self.guidance.mpc.applied(0.0, self.speed.value)
        self.get_logger().info('inactive: one zero command sent, then silence')
        return self._entered('inactive')

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop the controller and the command path (back to unconfigured)."""
        self._release()
        return self._entered('unconfigured')

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.active:
            self.on_deactivate(state)
        self._release()
        return self._entered('finalized')

    def _release(self) -> None:
        super()._release()
        self.guidance = self.vertical = None

    def _builder(self) -> None:
        """Worker thread: build the controller of the newest requested configuration (a new
        solver may need gcc for seconds) and hand it over."""
        while True:
            config = self._newest_request()
            normal_scheduling()  # a build (gcc for seconds) must not hold a real-time core
            start = time.monotonic()
            try:
                guidance = Guidance(config)
                vertical = (VerticalGuidance(config, guidance.route)
                            if config.vertical.enabled else None)
            except Exception as err:  # noqa: BLE001 - the running controller must go on
                self.get_logger().error(f'building the new controller failed ({err}); the '
                                        'running one keeps commanding')
                continue
            with self._built_lock:
                self._built = (config, guidance, vertical, time.monotonic() - start)

    def _newest_request(self) -> Config:
        """The newest configuration requested once the requests pause for
        :data:`REBUILD_SETTLE` s (or after :data:`REBUILD_WAIT` s of a storm): only the
        newest matters, and a build per change of a dragged slider would take the
        interpreter from the control steps."""
        config = self._requests.get()
        deadline = time.monotonic() + REBUILD_WAIT
        while (remaining := deadline - time.monotonic()) > 0.0:
            try:
                config = self._requests.get(timeout=min(REBUILD_SETTLE, remaining))
            except queue.Empty:
                break
        return config

    def _take_over(self) -> None:
        """Put a controller built by :meth:`_builder` in charge, between two steps."""
        with self._built_lock:
            built, self._built = self._built, None
        if built is None:
            return
        config, guidance, vertical, seconds = built
        config, _ = self.routes.apply(config)  # a route received while it was being built
        if config.guidance.waypoints != guidance.config.guidance.waypoints:
            guidance.follow(config)
            if vertical is not None:
                vertical.follow(config, guidance.route)
        guidance.continue_from(self.guidance)
        if vertical is not None and self.vertical is not None:
            vertical.continue_from(self.vertical)
        self.vertical = vertical
        speed = SurgeSpeed(config)
        speed.continue_from(self.speed)
        limiter, stern_limiter = limiters(config)
        limiter.continue_from(self.limiter)
        stern_limiter.continue_from(self.stern_limiter)
        self.config, self.guidance, self.speed, self.limiter = config, guidance, speed, limiter
        self.stern_limiter = stern_limiter
        if self._sterns is not None:
            self._sterns.tolerance = config.observer.feedback_window
            self._sterns.limit = config.vertical.stern_max
        self.rebuilds += 1
        self.log.info(f'new controller in charge (built in {seconds:.2f} s while the previous '
                      f'one kept commanding; {self.rebuilds} so far)', 1.0, key='rebuilt')

    def _publish_command(self, N: float, seconds: float, u: float, stern: bool = True
                         ) -> Command:
        """Send ``N`` (N m) stamped ``seconds``, limited at ``N_max(u)`` of the speed ``u``
        (m/s) and the fin rate (:class:`~auv_domp.control.command.CommandLimiter`), as torque
        and as the fin angle that gives it, with the held stern-plane moment (``stern``
        false: zero) through the same guard; the rudder command sent."""
        command = self.limiter.limit(N, u, seconds)
        self._send(command, seconds, self._stern_command(u, seconds, stern))
        return command

    def _stern_command(self, u: float, seconds: float, hold: bool = True) -> Command | None:
        """The stern-plane command to send at ``seconds`` (s): the last vertical step's
        moment (``hold`` false: zero), limited at ``M_max(u)`` of the speed ``u`` (m/s) of
        the moment and at ``vertical.stern_rate_limit``; None without the plane or before
        its first step. A moment the guard changed is what the vertical observer books and
        the next step's move starts from."""
        if self.vertical is None or self.vertical.command is None:
            return None
        held = self.vertical.command.M
        command = self.stern_limiter.limit(held if hold else 0.0, u, seconds)
        if command.N != held:
            self.vertical.applied(command.N, u)
        return command

    def _send(self, command: Command, seconds: float, stern: Command | None = None) -> None:
        """Publish the rudder command (and with the vertical plane the stern-plane
        ``stern``'s moment and angle; None: zero)."""
        frame = self.config.ros.body_frame
        M, angle = (0.0, 0.0) if stern is None else (stern.N, stern.delta)
        self.torque_pub.publish(conversions.torque_command(command.N, seconds, frame, M))
        self.fin_pub.publish(conversions.fin_command(command.delta, seconds, frame))
        if self.stern_pub is not None:
            self.stern_pub.publish(conversions.stern_command(angle, seconds, frame))
        if self.forward_pub is not None:
            self.forward_pub.publish(conversions.forward_command(command.delta, self.fin_joints))

    @property
    def failures(self) -> int:
        """Solver steps that fell back since the controller was built."""
        if self.guidance is None or self.guidance.mpc is None:
            return 0
        return self.guidance.mpc.failures

    def _on_config(self, config: Config) -> None:
        config, dropped = self.routes.apply(config)
        if dropped:
            self.get_logger().warn(f'{dropped}: flying the parameters\' route')
        self._request(config, 'parameters changed')

    def _request(self, config: Config, why: str) -> None:
        """Fly ``config`` from the next control step (built beside the running controller)."""
        self._requested = config
        if self.guidance is None:  # unconfigured: the next configure builds with it
            self.config = config
            return
        # Throttled: a storm of changes (SetParameters at 100 Hz) must not flood the log.
        self.log.info(f'{why}: building the new controller beside the running one', 1.0,
                      key='rebuild requested')
        self._requests.put(config)

    def _on_route(self, msg: Path) -> None:
        config = self.routes.receive(msg, self._requested or self.config)
        if config is None:
            self.log.warn(f'route refused, the route in force kept: '
                          f'{self.routes.last_rejection}', 2.0, key='route refused')
            return
        self.get_logger().info(f'route of {len(msg.poses)} poses received: flown from the '
                               'next control step')
        self._requested = config
        if self.guidance is None:  # unconfigured: the next configure builds with it
            self.config = config
            return
        self._route = config  # taken between two steps; nothing to build

    def _follow_route(self) -> None:
        """Put a received route in force, between two steps (the controller is kept)."""
        config, self._route = self._route, None
        if config is None:
            return
        self.config = self.config.replace(guidance__waypoints=config.guidance.waypoints,
                                          vertical__depths=config.vertical.depths)
        self.guidance.follow(self.config)
        if self.vertical is not None:
            self.vertical.follow(self.config, self.guidance.route)

    def _on_ready(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        """``~/ready``: success once odometry and (observer enabled) a current disturbance
        estimate have reached this node. A match seen by another node does not mean this
        node's reader has matched the writer: a run started before that planned its first
        seconds without the estimate."""
        missing = []
        if not self.active:
            missing.append(f'not active (lifecycle state {self.lifecycle_state})')
        if self._odom_arrival is None:
            missing.append('no odometry received yet')
        if self.config.observer.enabled and self._estimate_is_stale():
            missing.append('no disturbance estimate received yet' if self._estimate is None
                           else 'disturbance estimate stale (older than '
                           f'safety.estimate_timeout = {self.config.safety.estimate_timeout:g} s)')
        if self._sterns is not None and not self._sterns:
            # Its reader may match the vehicle's writer after the others: a run started before
            # booked the commanded moment for 627 of its 800 intervals (CI).
            missing.append('no stern-plane report on joint_states yet (observer.input: '
                           'feedback)')
        response.success = not missing
        response.message = '; '.join(missing) or (
            'odometry and a current estimate received' if self.config.observer.enabled
            else 'odometry received (observer disabled)')
        return response

    # -- Inputs -------------------------------------------------------------------------------

    def _on_estimate_part(self, part: str, msg) -> None:
        seconds = conversions.to_seconds(msg.header.stamp)
        parts = self._estimate_parts.setdefault(seconds, {})
        parts[part] = msg
        if len(parts) == 2:
            w = conversions.disturbance(parts['current'], parts['wrench'], self.config.vehicle)
            if not np.all(np.isfinite(w)):
                self.log.warn('non-finite disturbance estimate ignored', 5.0)
                self._estimate_parts.pop(seconds, None)
                return
            bound = np.asarray(self.config.safety.w_bound)
            if np.any(np.abs(w) > bound):
                # Beyond what the sea can produce: a diverged or hostile estimate is never
                # planned with as it is.
                self.clamped_estimates += 1
                self.log.warn(f'disturbance estimate {np.round(w, 4).tolist()} beyond '
                              f'safety.w_bound {bound.tolist()}: clamped', 5.0, key='clamp')
                w = np.clip(w, -bound, bound)
            leg = conversions.leg_from_frame(parts['current'].header.frame_id,
                                             self.config.ros.path_frame)
            self._estimate = (seconds, w, leg)
            self._estimate_arrival = time.monotonic()
            self._estimate_parts = {t: p for t, p in self._estimate_parts.items() if t > seconds}
            self._try_step()

    def _on_odom(self, msg: Odometry) -> None:
        seconds = conversions.to_seconds(msg.header.stamp)
        # The gate (docs/faults.md): plausible, not ahead of this node's clock, and on the
        # track of the accepted samples; a restarted source or a relocalisation is followed
        # once it has held for a few samples and half a second, junk never.
        reason, restarted = conversions.gate_odometry(msg, self.gate, self.get_clock())
        if reason is not None:
            self.log.warn(f'odometry rejected: {reason}', 2.0, key='odometry rejected')
            return
        if restarted:
            self.get_logger().warn(
                f'odometry source restarted or relocalised (stamp {seconds:.3f} s, '
                f'{self.gate.restarts} so far): following the new track')
            self._next_time, self._pending, self._parked = None, None, None
            if self.guidance.mpc is not None:
                self.guidance.mpc.reset()
            if self.vertical is not None:
                self.vertical.restart()
            if self._sterns is not None:
                self._sterns.clear()
        if self.odom_stale:
            self.get_logger().info('odometry is back; control resumes')
            self.odom_stale = False
        self._odom_arrival = time.monotonic()
        dt = 0.0 if self._last_odom_time is None else seconds - self._last_odom_time
        self.speed.update(msg.twist.twist.linear.x, dt)
        self._last_odom_time = seconds
        X, Y, _, _, _ = conversions.pose_twist(msg)
        if self.guidance.track(X, Y):
            self.get_logger().info(f'leg {self.guidance.tracker.index} of '
                                   f'{len(self.guidance.route.legs)} from ({X:.1f}, {Y:.1f})')
        if not self.active:
            return  # inactive: the inputs are taken, nothing is commanded
        if self._parked is not None:
            if seconds <= self._parked[1] + STAMP_TOLERANCE and self._awaits_stern(seconds):
                return  # a repeat of the sample that waits for its stern-plane feedback
            self._release_parked()  # its feedback did not come before this sample
        if (self._pending is not None and seconds
                > conversions.to_seconds(self._pending.header.stamp) + STAMP_TOLERANCE):
            # The estimate for the pending instant never came: act on what there is (before
            # the vertical plane takes this sample, so that the late command carries the
            # stern-plane moment of its own instant). Not on a repeat of the pending sample
            # (a paused plant's): its estimate may still come. A 300 s run's last command was
            # planned with the estimate before its own when the paused plant's repeat beat it.
            self.late_estimates += 1
            self.log.warn('no disturbance estimate for the control instant; using the latest '
                          'one', 5.0)
            self._step(self._pending)
        if self.vertical is not None:
            if self._awaits_stern(seconds):
                # The vertical step and the command answering this sample wait for it.
                self._parked = (msg, seconds, X, Y)
                return
            self._vertical_sample(msg, seconds, X, Y)
        self._control(msg, seconds)

    def _control(self, msg: Odometry, seconds: float) -> None:
        """The control step at a control instant (once its estimate is there), else the
        held command repeated."""
        if self._next_time is None:
            self._next_time = seconds
        if seconds + STAMP_TOLERANCE >= self._next_time:
            self._pending = msg
            self._try_step()
        elif self._last_step is not None:
            # Between control instants the held command is repeated at the odometry rate, so
            # a consumer that joined late or dropped one still gets the current command.
            self._publish_command(self.limiter.last.N, seconds, self.speed.value)

    def _on_joint_states(self, msg: JointState) -> None:
        """Stern-plane feedback (``observer.input: feedback``): a sample waiting for the
        angle over the interval it ends goes on when it comes, or when a later one does."""
        stern = conversions.stern_angle(msg)
        if stern is None or self._sterns is None:
            return
        if not self._sterns.add(conversions.to_seconds(msg.header.stamp), stern):
            self.log.warn(refused_text('stern_plane', stern, self._sterns.limit), 2.0,
                          key='report refused')
            return
        if self._parked is not None:
            seconds = self._parked[1]
            if self._sterns.at(seconds) is not None or self._sterns.passed(seconds):
                self._release_parked()

    @property
    def stern_fallbacks(self) -> int:
        """Vertical intervals booked with the command for want of stern-plane feedback."""
        return 0 if self._sterns is None else self._sterns.missing

    def _awaits_stern(self, seconds: float) -> bool:
        """Whether the sample at ``seconds`` waits for the stern-plane angle reported over
        the interval it ends: with feedback, while reports come (a vehicle that never reports
        it, or whose last report is older than ``safety.odom_timeout``, is not waited for:
        each sample would be a period late)."""
        newest = self._sterns.newest() if self._sterns else None
        return (newest is not None
                and newest >= seconds - self.config.safety.odom_timeout
                and self.vertical.books_period(seconds) and self._sterns.at(seconds) is None)

    def _release_parked(self) -> None:
        """Go on with the sample that waited for its stern-plane feedback."""
        if self._parked is None:
            return
        (msg, seconds, X, Y), self._parked = self._parked, None
        if self.vertical is not None:
            self._vertical_sample(msg, seconds, X, Y)
        self._control(msg, seconds)

    def _vertical_sample(self, msg: Odometry, seconds: float, X: float, Y: float) -> None:
        """The vertical plane's observer and, at its control instants, its controller, on
        this odometry (its command goes out with the rudder's); with feedback the interval
        before it books the stern-plane angle reported for it."""
        state = conversions.vertical_state(msg)
        applied = None
        if self._sterns is not None and self.vertical.books_period(seconds):
            applied = self._sterns.applied(seconds)
            if applied is None:
                self.log.warn(missing_text('stern-plane', seconds), 5.0, key='stern fallback')
        x, command = self.vertical.sample(seconds, self.guidance.tracker.index, X, Y, state,
                                          self.speed.value, applied)
        self._vertical_x, self._vertical_state = x, state
        if command is None:
            return
        self._vertical_step = command
        self.vertical_steps += 1
        self.vertical_failures += not command.success
        self._vertical_times.append(command.solve_time)
        profile = self.vertical.profile
        progress = profile.progress(self.guidance.tracker.index, X, Y)
        self.vertical_pub.publish(conversions.vertical_tracking(
            x, command.M, command.M_max, -state[0], profile.reference_depth(progress),
            self.vertical.w_hat))

    def _try_step(self) -> None:
        if self._pending is None or not self.active:
            return
        seconds = conversions.to_seconds(self._pending.header.stamp)
        if (not self.config.observer.enabled or self._estimate_is_stale() or (
                self._estimate is not None
                and self._estimate[0] + STAMP_TOLERANCE >= seconds)):
            self._step(self._pending)

    def _estimate_is_stale(self) -> bool:
        return (self._estimate_arrival is None or time.monotonic() - self._estimate_arrival
                > self.config.safety.estimate_timeout)

    def _disturbance(self) -> tuple[np.ndarray, int | None]:
        """The estimate to plan with and the leg it was made on (None: the active one): the
        newest, or the configured fallback when stale."""
        if not self.config.observer.enabled:
            return np.zeros(4), None
        self.estimate_stale = self._estimate_is_stale()
        if not self.estimate_stale:
            self._good_estimate = self._estimate[1]
            return self._estimate[1], self._estimate[2]
        self.estimate_fallbacks += 1
        if self._estimate is None:
            self.log.warn('no disturbance estimate received yet: planning with the nominal '
                          'model (what = 0)', 5.0)
            return np.zeros(4), None
        self.log.warn('disturbance estimate stale; planning with the '
                      f'{self.config.safety.estimate_fallback} fallback', 5.0)
        if self.config.safety.estimate_fallback == 'last' and self._good_estimate is not None:
            return self._good_estimate, self._estimate[2]
        return np.zeros(4), None

    def _check_stale(self) -> None:
        """The safe command while odometry is stale; an inactive node commands nothing."""
        if self._odom_arrival is None or not self.active:
            return
        if time.monotonic() - self._odom_arrival <= self.config.safety.odom_timeout:
            return
        if not self.odom_stale:
            self.odom_stale = True
            self.stale_events += 1
            self.get_logger().error(
                f'no odometry for {self.config.safety.odom_timeout:g} s: publishing the '
                f'{self.config.safety.stale_command} command until it returns')
        held = self.limiter.last.N if self.limiter.last is not None else 0.0
        N = held if self.config.safety.stale_command == 'hold' else 0.0
        now = self.get_clock().now().nanoseconds * 1e-9
        self._publish_command(N, now, self.speed.value,
                              stern=self.config.safety.stale_command == 'hold')
        if self.guidance.mpc is not None:
            self.guidance.mpc.applied(N, self.speed.value)

    # -- Control step -------------------------------------------------------------------------

    def _step(self, msg: Odometry) -> None:
        self._pending = None
        seconds = conversions.to_seconds(msg.header.stamp)
        self._take_over()
        self._follow_route()
        w_hat, estimate_leg = self._disturbance()
        pose = conversions.pose_twist(msg)
        decision = self.guidance.step(pose, w_hat, estimate_leg, u=self.speed.value,
                                      estimated=not self.estimate_stale)
        step = decision.mpc
        ros = self.config.ros
        command = self._publish_command(step.N, seconds, decision.u)
        if command.limited and self.guidance.mpc is not None:
            self.guidance.mpc.applied(command.N, decision.u)
        self._report_feasibility(decision.feasibility)
        if self.guidance.mpc is not None:
            leg, index = self.guidance.leg, self.guidance.tracker.index
            height = None if self.vertical is None else (
                lambda t, along: self.vertical.planned_height(index, t, along))
            self.path_pub.publish(conversions.predicted_path(
                step.x_pred, leg, leg.along_track(pose[0], pose[1]), decision.u,
                self.config.mpc.Ts, seconds, ros.world_frame, height))
        self._publish_markers(pose, seconds)
        self.tracking_pub.publish(conversions.tracking(decision.x, command.N, command.N_max))
        self._last_step, self._step_stamp = step, seconds
        self._solve_times.append(step.solve_time)
        self._successes.append(step.success)
        self.steps += 1
        Ts = self.config.mpc.Ts
        self._next_time = self._next_time + Ts
        if self._next_time <= seconds:
            self._next_time = seconds + Ts

    def _publish_markers(self, pose, seconds: float) -> None:
        """The vehicle arrow every step; the route, the active leg and the circle when the
        leg changes and every ``MARKER_PERIOD`` (steady clock), for viewers that join late
        (building them every step cost about 0.5 ms, a fifth of a x20 loop's tick)."""
        leg = self.guidance.tracker.index
        now = time.monotonic()
        full = leg != self._marker_leg or now - self._marker_time >= MARKER_PERIOD
        frame = self.config.ros.world_frame
        state = self._vertical_state
        vertical = None if state is None else (float(state[0]), float(state[1]))
        if not full:
            self.marker_pub.publish(MarkerArray(
                markers=[conversions.vehicle_marker(pose[:3], seconds, frame, vertical)]))
            return
        self._marker_leg, self._marker_time = leg, now
        view = scene(self.guidance.route, leg, pose[:3])
        heights = None if self.vertical is None else -np.asarray(self.vertical.profile.depths)
        self.marker_pub.publish(conversions.markers(view, seconds, frame, vertical, heights))

    def _report_feasibility(self, verdict: Feasibility) -> None:
        if not verdict.feasible:
            self.infeasible_steps += 1
            self.log.warn(verdict.reason, 10.0, key='infeasible')
        elif self._feasibility is not None and not self._feasibility.feasible:
            self.get_logger().info(f'the line can be held again (N_ss {verdict.N_ss:.2f} N m)')
        self._feasibility = verdict

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f'{self.get_name()}: solver', hardware_id='auv_domp')
        step, sent = self._last_step, self.limiter.last
        health = None
        guidance = self.guidance
        if guidance is not None and guidance.mpc is not None:
            recent = list(self._solve_times)[-HEALTH_WINDOW:]
            health = controller_health(self._successes, recent, self.config.mpc.Ts)
        level, status.message = controller_status(
            lifecycle=self.lifecycle_state, error=self.last_error,
            odom_stale=self.odom_stale, stale_command=self.config.safety.stale_command,
            health=health, step_status=None if step is None else step.status,
            fallback=step is not None and step.fallback,
            infeasible=(self._feasibility.reason if self._feasibility is not None
                        and not self._feasibility.feasible else None),
            estimate_stale=self.estimate_stale,
            estimate_fallback=self.config.safety.estimate_fallback,
            clamped=self.clamped_estimates > self._reported_clamps,
            rejection=(self.gate.last_rejection if self.gate.rejected > self._reported_rejections
                       else None))
        status.level = LEVELS[level]
        self._reported_rejections = self.gate.rejected
        self._reported_clamps = self.clamped_estimates
        solve = percentiles_ms(self._solve_times)
        arrived = time.monotonic()
        values = {
            'steps': self.steps, 'solver_failures': self.failures,
            'controller_health': health or 'ok', 'rebuilds': self.rebuilds,
            'controller': self.config.guidance.controller,
            'lifecycle_state': self.lifecycle_state, 'last_error': self.last_error,
            'leg': None if guidance is None else guidance.tracker.index,
            'legs': None if guidance is None else len(guidance.route.legs),
            'feasible': None if self._feasibility is None else self._feasibility.feasible,
            'N_ss': None if self._feasibility is None else self._feasibility.N_ss,
            'infeasible_steps': self.infeasible_steps,
            'late_estimates': self.late_estimates, 'rejected_odometry': self.gate.rejected,
            'last_rejection': self.gate.last_rejection, 'odometry_stale': self.odom_stale,
            'source_restarts': self.gate.restarts,
            'stale_events': self.stale_events, 'estimate_stale': self.estimate_stale,
            'estimate_fallbacks': self.estimate_fallbacks,
            'clamped_estimates': self.clamped_estimates,
            'last_solve_ms': None if step is None else step.solve_time * 1e3,
            'last_iterations': None if step is None else step.iterations,
            # The command as sent and the limit applied to it (held commands are limited
            # again at the speed of the moment, docs/faults.md).
            'last_N': None if sent is None else sent.N,
            'last_delta': None if sent is None else sent.delta,
            'surge_speed': self.speed.value, 'N_max': None if sent is None else sent.N_max,
            'limited_commands': self.limiter.limited,
            **{f'solve_ms_{k}': v for k, v in solve.items()},
            'odom_stamp': self._last_odom_time,
            'step_stamp': self._step_stamp,
            'estimate_stamp': None if self._estimate is None else self._estimate[0],
            # Ages since arrival on the steady clock, as staleness is judged: a source stamping
            # in another time base (sim time against a wall-clock node) read 1.8e9 s here.
            'odom_age_s': None if self._odom_arrival is None else arrived - self._odom_arrival,
            'estimate_age_s': (None if self._estimate_arrival is None
                               else arrived - self._estimate_arrival),
        }
        values.update(self.routes.values(self.config))
        refused = self.routes.refused_since_report()
        if refused and status.level == DiagnosticStatus.OK:
            status.level, status.message = DiagnosticStatus.WARN, f'route refused: {refused}'
        if self.vertical is not None:
            values.update(self._vertical_values())
            warning = self._vertical_warning()
            if warning and status.level == DiagnosticStatus.OK:
                status.level, status.message = DiagnosticStatus.WARN, warning
        self.diag_pub.publish(conversions.diagnostics(status, values,
                                                      self.get_clock().now().to_msg()))

    def _vertical_values(self) -> dict:
        """The vertical plane's diagnostics: depth, pitch, the command and its use of the
        stern planes, the solver's figures and the estimate."""
        step, state, x = self._vertical_step, self._vertical_state, self._vertical_x
        sent = self.stern_limiter.last  # the command as sent, and the limit applied to it
        M = None if step is None or sent is None else sent.N
        return {
            'depth': None if state is None else float(-state[0]),
            'pitch': None if state is None else float(state[1]),
            'e_z': None if x is None else float(x[0]),
            'stern_moment': M, 'stern_moment_max': None if M is None else sent.N_max,
            'stern_angle': None if M is None else sent.delta,
            'stern_saturated': None if M is None else abs(M) >= 0.999 * sent.N_max,
            'vertical_steps': self.vertical_steps,
            'vertical_failures': self.vertical_failures,
            'stern_fallbacks': self.stern_fallbacks,
            'refused_stern_reports': 0 if self._sterns is None else self._sterns.refused,
            **{f'vertical_solve_ms_{k}': v
               for k, v in percentiles_ms(self._vertical_times).items()},
            **{f'vertical_w{k + 1}': float(v) for k, v in enumerate(self.vertical.w_hat)},
        }

    def _vertical_warning(self) -> str:
        """Why the vertical plane needs attention ('' when it does not): a failed step, an
        interval booked without its stern-plane feedback since the last report, a pitch
        beyond ``vertical.theta_max``, a depth outside the envelope."""
        vertical, state, step = self.config.vertical, self._vertical_state, self._vertical_step
        fallbacks, self._reported_stern_fallbacks = (
            self.stern_fallbacks - self._reported_stern_fallbacks, self.stern_fallbacks)
        refused = 0 if self._sterns is None else self._sterns.refused
        refused, self._reported_stern_refusals = (refused - self._reported_stern_refusals,
                                                  refused)
        if step is not None and not step.success:
            return 'vertical: the stern-plane solver did not converge (previous plan used)'
        if refused:
            return (f'vertical: {refused} stern-plane report(s) refused, beyond the plane\'s '
                    f'reach (last {self._sterns.last_refused:.4g} rad)')
        if fallbacks:
            return (f'vertical: no stern-plane feedback for {fallbacks} interval(s): the '
                    'command was booked')
        if state is None:
            return ''
        if abs(state[1]) > vertical.theta_max + 1e-3:
            return f'vertical: pitch {state[1]:.3f} rad beyond theta_max {vertical.theta_max:g}'
        if not vertical.min_depth - 0.5 <= -state[0] <= vertical.max_depth + 0.5:
            return (f'vertical: depth {-state[0]:.2f} m outside the envelope '
                    f'[{vertical.min_depth:g}, {vertical.max_depth:g}] m')
        return ''


def main(args=None) -> int:
    """Entry point of ``mpc_node``."""
    return run_node(MpcNode, args, node_name='mpc_node', doc=__doc__)


if __name__ == '__main__':
    sys.exit(main())
