"""observer_node: the high-gain disturbance observer on odometry and the applied torque.

Topics (relative names):
- in ``odom`` (nav_msgs/Odometry, world pose, body twist) and ``rudder_torque``
  (geometry_msgs/WrenchStamped, ``torque.z = N`` in N m); with ``observer.input: feedback``
  also ``joint_states`` (sensor_msgs/JointState, joint ``rudder``: the fin angle the vehicle
  applies, rad, stamped like the odometry).
- out ``disturbance/current`` (geometry_msgs/TwistStamped, ``ros.path_frame``, or
  ``<ros.path_frame>_<leg>`` on a route): ``linear.y = w1`` (m/s) across the active leg,
  ``angular.z = w2`` (rad/s); and ``disturbance/wrench``
  (geometry_msgs/WrenchStamped, ``ros.body_frame``): ``force.y = m22 w3`` (N),
  ``torque.z = m33 w4`` (N m). Both carry the stamp of the odometry they are for.
- with ``vertical.enabled`` (docs/vertical.md): the odometry's ``position.z``, pitch,
  ``linear.z`` and ``angular.y`` and the stern-plane moment ``torque.y`` of
  ``rudder_torque`` drive the vertical plane's observer, whose estimate goes out in the same
  messages: ``linear.z = w1`` (m/s, up, normal to the leg in its vertical plane),
  ``angular.y = w2`` (rad/s), ``force.z = m_w w3`` (N), ``torque.y = m_q w4`` (N m, positive
  nose down). mpc_node runs the same estimator itself (the same code, odometry and moments)
  and does not wait for these; with ``observer.input: feedback`` both take the moment of the
  stern-plane angle that ``joint_states`` reports (joint ``stern_plane``), as for the
  rudder.
- service ``~/ready`` (std_srvs/Trigger): success once odometry and, with ``observer.input:
  feedback``, a fin report have arrived (``auv-domp run`` starts the plant only then).
- in ``route`` (nav_msgs/Path): a route sent at run time, checked and taken as mpc_node takes
  it (auv_domp/ros/route_input.py), at the next odometry: the estimate moves to the new
  route's first leg as at a leg switch.

On each odometry message the estimate is propagated over the interval since the previous one
from the previous measurement and the torque the plant applied over that interval (the
command stamped with the previous sample; a sample whose command has not come yet waits for
it, with up to ``BACKLOG`` later samples queued behind it, or until a later command shows that
it was never sent), then published. As soon as that command arrives, the
estimate for the next sample (one nominal period on) is computed and published ahead, so the
MPC does not wait for this node at its control instants; the next sample confirms it or
replaces it. With ``observer.input: feedback`` the torque over an interval is the fin angle
the vehicle reports as applied over it (stamped with its end, ``N = k u^2 delta``) instead
of the command, so a fin
that saturates below the controller's limit or moves late is not booked as a disturbance;
the estimate then waits for the feedback at the interval's end (none is published ahead),
with the vertical plane for the stern plane's too once one has been reported (an interval
without it books the command and counts it in ``stern_fallbacks``). On
a route the node follows the same legs as the MPC (same rule, same odometry) and moves its
estimate to the new leg at a switch. Parameters: docs/parameters.md.
"""

from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from auv_domp.estimation.feedback import missing_text, refused_text, ReportedAngles
from auv_domp.estimation.observer import DisturbanceObserver
from auv_domp.estimation.vertical_estimator import VerticalEstimator
from auv_domp import topics
from auv_domp.config import Config
from auv_domp.route import CurrentMemory, LegTracker, Route
from auv_domp.ros import conversions, qos
from auv_domp.ros.managed import Managed
from auv_domp.ros.node_main import run_node, start_managed
from auv_domp.ros.parameters import add_validation, declare_config
from auv_domp.ros.route_input import RouteInput
from auv_domp.runtime.throttle import ThrottledLogger
from auv_domp.estimation.speed_filter import SurgeSpeed


STAMP_TOLERANCE = 1e-6
"""Stamps closer than this are the same instant, s."""

BACKLOG = 20
"""Odometry samples kept in order behind a sample whose command has not come yet, before that
sample is booked with the newest command instead (one second at 20 Hz: a dead controller).
Under load the plant's next samples can reach this node before the command that answered the
last one (the plant had it: its joint_states report the new stern-plane angle over the
interval), and booking the newest then put the previous moment into the vertical estimate,
0.06 N m off mpc_node's own. A later-stamped command ends the wait at once (the one awaited
was never sent), and so does a new start after a silence."""

TORQUE_HISTORY = qos.OBSERVER_QUEUE
"""Commands kept by stamp, to find the one applied over an interval: as many as the samples
queued behind a stall, whatever order the executor takes them in."""


def _remember(table: dict[int, float], stamp: int, value: float) -> None:
    """Keep ``value`` under ``stamp`` (ns), the newest :data:`TORQUE_HISTORY` stamps only."""
    table[stamp] = value
    while len(table) > TORQUE_HISTORY:
        table.pop(next(iter(table)))


def _ns(seconds: float) -> int:
    """A stamp in seconds as integer nanoseconds (a dictionary key)."""
    return round(seconds * 1e9)


class ObserverNode(Managed, LifecycleNode):
    """Disturbance observer, a managed (lifecycle) node: configured, it estimates from
    odometry and commands; active, it publishes the estimates; deactivated, it goes on
    estimating without publishing, so that a later activation starts from a converged
    estimate (``ros.autostart`` configures and activates it at start). A Node subclass so
    tests can compose it with the others."""

    CONTROL = True
    """In the control path: ``ros.thread_priority`` applies (node_main)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('observer_node', **kwargs)
        self.log = ThrottledLogger(self.get_logger())
        self.config = declare_config(self, 'observer_node')
        self._init_managed()  # estimates go out only in the active state
        self.gate = conversions.odometry_gate(self.config)
        self._build(self.config)
        self.N = 0.0
        self.M = 0.0  # the last stern-plane moment, N m (vertical plane)
        self._moments: dict[int, float] = {}  # recent stern-plane moments by stamp, ns
        self._vertical_raw: dict[int, tuple] = {}  # (leg, X, Y, [Z, theta, w, q]) by stamp
        self._vertical_x = None  # vertical path state of the last accepted sample
        self.rejected_commands = 0  # non-finite rudder_torque samples dropped at input
        self._reported_commands = 0
        self.feedback_fallbacks = 0  # intervals booked with the command for want of feedback
        self.newest_commands = 0  # intervals booked with the newest command for want of theirs
        self._reported_fallbacks = self._reported_refusals = self._reported_newest = 0
        self._torques: dict[int, float] = {}  # recent commands by the stamp they answer, ns
        self.feedback = self.config.observer.input == 'feedback'
        window = self.config.observer.feedback_window
        # Reported rudder and stern-plane angles (feedback).
        self._fins = ReportedAngles(window, self.config.vehicle.delta_max)
        self._sterns = ReportedAngles(window, self.config.vertical.stern_max)
        # The estimate already published for the next stamp: (stamp, state before it).
        self._ahead: tuple[float, tuple] | None = None
        self._deferred: tuple[float, object] | None = None  # a sample awaiting its command
        self._backlog: list[tuple[Odometry, bool]] = []  # accepted samples behind it
        self.predictions = 0
        self._reported_rejections = 0
        self._reported_resets = 0
        # Steady time and stamp of the last odometry accepted, s.
        self._arrival: tuple[float, float] | None = None
        self._previous: tuple[float, object] | None = None
        self._rebuild: Config | None = None
        self.routes = RouteInput()

        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.PUBLISHER)
        # Diagnostics on the steady clock: they must go on when sim time stops (dead plant).
        self.create_timer(self.config.ros.diagnostics_period, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_service(Trigger, '~/ready', self._on_ready)
        add_validation(self, self._on_config)
        if self.config.ros.autostart:
            start_managed(self)

    def _on_ready(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        """``~/ready``: success once odometry and, with ``observer.input: feedback``, a fin
        report on ``joint_states`` have reached this node (its readers match the writers one
        by one: a run started before booked its first intervals with the command)."""
        missing = []
        if not self.active:
            missing.append(f'not active (lifecycle state {self.lifecycle_state})')
        if self._arrival is None:
            missing.append('no odometry received yet')
        if self.feedback and not self._fins:
            missing.append('no fin report on joint_states yet (observer.input: feedback)')
        response.success = not missing
        response.message = '; '.join(missing) or 'odometry (and fin reports) received'
        return response

    # -- Lifecycle (a managed node: ros2 lifecycle set /observer_node configure | ...) --------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A fresh estimator, and the subscriptions and publishers of the estimate."""
        try:
            self._build(self.config)
        except Exception as err:  # noqa: BLE001 - to ErrorProcessing, with the reason
            self.last_error = f'building the observer failed: {err}'
            return TransitionCallbackReturn.ERROR
        self.last_error = ''
        self._previous = self._ahead = self._deferred = None
        self._backlog = []
        self.current_pub = self.create_publisher(TwistStamped, topics.CURRENT, qos.PUBLISHER)
        self.wrench_pub = self.create_publisher(WrenchStamped, topics.WRENCH, qos.PUBLISHER)
        subscriptions = [
            self.create_subscription(WrenchStamped, topics.RUDDER_TORQUE, self._on_torque,
                                     qos.COMMAND_OBSERVER),
            self.create_subscription(Odometry, topics.ODOM, self._on_odom,
                                     qos.ODOMETRY_OBSERVER),
            self.create_subscription(Path, topics.ROUTE, self._on_route, qos.ROUTE)]
        if self.feedback:
            subscriptions.append(self.create_subscription(JointState, topics.JOINT_STATES,
                                                          self._on_fin, qos.FEEDBACK))
        self._entities = ([(self.destroy_publisher, e) for e in (self.current_pub,
                                                                 self.wrench_pub)]
                          + [(self.destroy_subscription, e) for e in subscriptions])
        obs = self.config.observer
        self.get_logger().info(f'observer a1 {obs.a1}, a2 {obs.a2}, eps {obs.eps} s, '
                               f'{obs.method} at {obs.rate:g} Hz')
        return self._entered('inactive')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        return self._entered('active')

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Silence; the estimator goes on, so that the next activation starts converged."""
        self.active = False
        return self._entered('inactive')

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return self._entered('unconfigured')

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._release()
        return self._entered('finalized')

    def _build(self, config: Config) -> None:
        previous = getattr(self, 'tracker', None)
        self.route = Route.from_config(config)
        self.tracker = LegTracker(self.route)
        if previous is not None and previous.route.legs == self.route.legs:
            self.tracker.index = min(previous.index, len(self.route.legs) - 1)
        else:
            self.memory = CurrentMemory()
        self.observer = DisturbanceObserver(config.observer, config.vehicle)
        vertical = getattr(self, 'vertical', None)
        self.vertical = (VerticalEstimator(config, self.route) if config.vertical.enabled
                         else None)
        if self.vertical is not None and vertical is not None:
            self.vertical.continue_from(vertical)  # a rebuild keeps the vertical estimate
        self._reported_resets = 0  # a new observer counts its resets from zero
        if getattr(self, 'gate', None) is None:
            self.gate = conversions.odometry_gate(config)
        self.speed = SurgeSpeed(config)
        self._u_prev: float | None = None  # surge speed at the last accepted sample, m/s
        if hasattr(self, '_fins'):  # a parameter change may move the tolerance, the limits
            self._fins.tolerance = self._sterns.tolerance = config.observer.feedback_window
            self._fins.limit, self._sterns.limit = config.vehicle.delta_max, \
                config.vertical.stern_max

    def _on_config(self, config: Config) -> None:
        config, dropped = self.routes.apply(config)
        if dropped:
            self.get_logger().warn(f'{dropped}: following the parameters\' route')
        self._rebuild = config

    def _on_route(self, msg: Path) -> None:
        config = self.routes.receive(msg, self._rebuild or self.config)
        if config is None:
            self.log.warn(f'route refused, the route in force kept: '
                          f'{self.routes.last_rejection}', 2.0, key='route refused')
            return
        self._rebuild = config

    def _on_torque(self, msg: WrenchStamped) -> None:
        if not math.isfinite(msg.wrench.torque.z):
            # Never booked: a NaN would have been taken for a diverged estimate and reset it.
            self.rejected_commands += 1
            self.log.warn(f'non-finite rudder_torque ({msg.wrench.torque.z}) ignored', 2.0,
                          key='command rejected')
            return
        self.N = msg.wrench.torque.z
        stamp = _ns(conversions.to_seconds(msg.header.stamp))
        _remember(self._torques, stamp, self.N)
        if self.vertical is not None and math.isfinite(msg.wrench.torque.y):
            self.M = msg.wrench.torque.y
            _remember(self._moments, stamp, self.M)
        if self._deferred is not None and (self._interval_known(self._deferred[0])
                                           or self._skipped()):
            self._complete(*self._deferred)
            self._drain()
        else:
            self._predict()

    def _on_fin(self, msg: JointState) -> None:
        seconds = conversions.to_seconds(msg.header.stamp)
        delta, stern = conversions.fin_angle(msg), conversions.stern_angle(msg)
        if delta is not None and not self._fins.add(seconds, delta):
            self.log.warn(refused_text('rudder', delta, self._fins.limit), 2.0,
                          key='report refused')
            delta = None
        if stern is not None and self.vertical is not None and not self._sterns.add(
                seconds, stern):
            self.log.warn(refused_text('stern_plane', stern, self._sterns.limit), 2.0,
                          key='report refused')
            stern = None
        if delta is None and (stern is None or self.vertical is None):
            return
        if self._deferred is not None and (self._interval_known(self._deferred[0])
                                           or self._skipped()):
            self._complete(*self._deferred)
            self._drain()

    @property
    def stern_fallbacks(self) -> int:
        """Intervals of the vertical plane booked with the command for want of feedback."""
        return self._sterns.missing

    @property
    def refused_reports(self) -> int:
        """Fin reports refused as beyond the fin's reach (rudder and stern plane)."""
        return self._fins.refused + self._sterns.refused

    def _skipped(self) -> bool:
        """Whether what the deferred sample waits for will not come: something stamped after
        it (the command after the interval's start, or the fin feedback after its end)
        arrived first, and one topic's samples arrive in order."""
        if self._deferred is None or self._previous is None:
            return False
        if self.feedback:
            end = self._deferred[0]
            return (self._fins.passed(end)
                    or (self._awaits_stern() and self._sterns.passed(end)))
        return bool(self._torques) and max(self._torques) > _ns(self._previous[0])

    def _awaits_stern(self) -> bool:
        """Whether a sample waits for the stern plane's feedback as well: with the vertical
        plane, once one has been reported (a vehicle that never reports it is not waited
        for; each interval books the command and counts it)."""
        return self.feedback and self.vertical is not None and bool(self._sterns)

    def _interval_known(self, end: float) -> bool:
        """Whether what the interval ending at ``end`` (s) books is known: its torque, and
        with stern feedback awaited the stern plane's angle at its end."""
        return (self._interval_torque(end) is not None
                and (not self._awaits_stern() or self._sterns.at(end) is not None))

    def _interval_torque(self, end: float | None = None) -> float | None:
        """The torque the plant applies after the last accepted sample, None until it is
        known: the command stamped with that sample (the controller answers every odometry),
        or with feedback the fin angle reported as applied over the interval, stamped with
        its end ``end`` (s; unknown ahead of it), as ``k u^2 delta``."""
        if self._previous is None:
            return None
        if not self.feedback:
            return self._torques.get(_ns(self._previous[0]))
        # Reported within observer.feedback_tolerance of an odometry period of the end (a
        # driver stamps its joint_states with its own clock): the nearest.
        delta = None if end is None else self._fins.at(end)
        if delta is None:
            return None
        u = self.config.vehicle.u if self._u_prev is None else self._u_prev
        return self.config.vehicle.fin_torque(delta, u)

    def _predict(self) -> None:
        """Publish the estimate for the next odometry stamp as soon as the torque over the
        interval is known (the command answering the last sample): the update over
        ``[t, t + 1/rate]`` needs only ``x(t)`` and that torque, so the MPC finds the estimate
        for its control instant already there when the odometry arrives, instead of waiting
        for this node's answer to the same odometry. The next sample confirms it, or (other
        interval, guard, leg switch) replaces it."""
        N = self._interval_torque()
        if self._ahead is not None or self._rebuild is not None or N is None:
            return
        t_prev, x_prev = self._previous
        t_next = t_prev + self.observer.period
        self._ahead = (t_next, (self.observer.x_hat.copy(), self.observer.w_hat.copy(),
                                self._vertical_snapshot()))
        self.observer.update(x_prev, N, u=self._u_prev)
        self._observe_vertical(None)
        self.predictions += 1
        self._publish(t_next)

    def _on_odom(self, msg: Odometry) -> None:
        """Gate the sample as it arrives, then take it in order (:meth:`_drain`)."""
        # After a silence longer than the odometry timeout the source may have restarted with
        # its clock: then a stamp before the last one starts a new estimate instead of being
        # refused. Samples that go on from the last one's stamp were late, not silent (this
        # node stalled, or their delivery did): they are booked in order. A new estimate for
        # them threw away the commands that had come for them meanwhile: an observer process
        # stopped (SIGSTOP) while 60 samples came, whose odometry then arrived 2.6 s late
        # (redelivered), booked 70 intervals with the newest command.
        now, seconds = time.monotonic(), conversions.to_seconds(msg.header.stamp)
        timeout = self.config.safety.odom_timeout
        silent = (self._arrival is not None and now - self._arrival[0] > timeout
                  and not 0.0 < seconds - self._arrival[1] <= timeout)
        # The same gate as the MPC's (docs/faults.md): a restarted source is followed once
        # confirmed, a sample ahead of the clock or off the track never.
        reason, restarted = conversions.gate_odometry(msg, self.gate, self.get_clock())
        if reason is not None:
            self.log.warn(f'odometry rejected: {reason}', 2.0, key='odometry rejected')
            return
        self._arrival = (now, seconds)
        if (self._backlog and not (silent or restarted) and seconds <= conversions.to_seconds(
                self._backlog[-1][0].header.stamp) + STAMP_TOLERANCE):
            # A repeat of a sample that waits (a paused plant's, every tick of wall time): it
            # books nothing, and counted in the backlog it made the waiting sample book the
            # newest command after BACKLOG repeats.
            return
        if silent or restarted:
            # A new start: the samples still waiting are the old clock's and go with it now,
            # before the new clock's commands come. Taken in turn behind them, it cleared the
            # commands that came meanwhile (their intervals booked with the newest) after
            # booking a new clock's command for an old interval.
            self._backlog.clear()
            self._deferred = None
        self._backlog.append((msg, silent or restarted))
        self._drain()

    def _drain(self) -> None:
        """Take the accepted odometry samples in order while none waits for its command; a
        sample that waited while :data:`BACKLOG` others came is booked with the newest
        command; a new start (after a silence, a restarted source) drops it with the old
        clock."""
        while self._backlog:
            _, fresh = self._backlog[0]
            if self._deferred is not None and not fresh:
                if len(self._backlog) <= BACKLOG:
                    return
                self._complete(*self._deferred)  # its command never came: the newest
            self._take(*self._backlog.pop(0))

    def _take(self, msg: Odometry, fresh: bool) -> None:
        """Book the interval before an accepted sample and publish its estimate (``fresh``:
        the first after a silence or a restarted source)."""
        seconds = conversions.to_seconds(msg.header.stamp)
        if fresh:
            # Everything tied to the old clock goes: the last sample, a sample waiting for its
            # command, an estimate published ahead, and the commands by stamp.
            self._previous, self._deferred, self._ahead = None, None, None
            self._torques.clear()
            self._fins.clear()
            self._sterns.clear()
            self._moments.clear()
            if self.vertical is not None:
                self.vertical.restart()
                self._vertical_x = None
        previous = None if self._previous is None else self._previous[0]
        self.speed.update(msg.twist.twist.linear.x,
                          0.0 if previous is None else seconds - previous)
        X, Y, _, _, _ = conversions.pose_twist(msg)
        old_leg = self.tracker.leg
        switched = self.tracker.update(X, Y)
        x = conversions.path_state(msg, self.tracker.leg)
        if switched or self._rebuild is not None:
            self._book_vertical(seconds)
        if switched:
            # The estimate moves to the new leg's frame (docs/routes.md): the state from this
            # measurement, the current across the new leg from the memory of earlier legs.
            w_hat = self.memory.carry(self.observer.w_hat, old_leg, self.tracker.leg)
            self._ahead = None  # a prediction made in the old leg's frame
            self.observer.reset(x, w_hat)
            self._previous = None
            self.get_logger().info(f'leg {self.tracker.index} of {len(self.route.legs)}')
        if self._rebuild is not None:
            self.config, w_hat, leg = self._rebuild, self.observer.w_hat, self.tracker.leg
            self._build(self.config)
            self._rebuild = None
            self._ahead = None
            if self.tracker.leg != leg:
                # A new route: its first leg, as at a switch.
                self.tracker.update(X, Y)
                w_hat = self.memory.carry(w_hat, leg, self.tracker.leg)
                x = conversions.path_state(msg, self.tracker.leg)
                self._previous, switched = None, True
            self.observer.reset(x, w_hat)
        if self.vertical is not None:
            # Its path state is taken when the sample is accepted, after the interval
            # before it is booked (a new segment restarts the estimate from it).
            self._vertical_raw[_ns(seconds)] = (self.tracker.index, X, Y,
                                                conversions.vertical_state(msg))
        if self._previous is None:
            self._ahead = None
            if not switched:
                self.observer.reset(x)
            self._accept(seconds, x, publish=True)
            return
        t_prev, _ = self._previous
        if seconds <= t_prev:
            # A repeated stamp (a paused plant) republishes the estimate unchanged.
            self._confirm(seconds)
            self._publish(seconds)
            self._predict()
            return
        if self._confirm(seconds):
            self._accept(seconds, x, publish=self._guard(x))
            return
        heard = self._fins if self.feedback else self._torques
        if not self._interval_known(seconds) and heard:
            # The command over the interval has not come yet (it answers the previous
            # sample), or the feedback at its end: finish this sample when it does, with the
            # later samples queued behind it (_drain), unless one stamped after it came.
            self._deferred = (seconds, x)
            if not self._skipped():
                return
        self._complete(seconds, x)

    def _complete(self, seconds: float, x) -> None:
        """Propagate the estimate from the last sample to this one and publish it."""
        self._deferred = None
        t_prev, x_prev = self._previous
        N = self._interval_torque(seconds)
        if N is None and self.feedback:
            # No fin reported for this interval: the command is booked instead, and said.
            self.feedback_fallbacks += 1
            self.log.warn('no joint_states for the interval ending at '
                          f'{seconds:.3f} s: booking the command instead', 5.0,
                          key='feedback fallback')
        elif N is None:
            self.newest_commands += 1
        self.observer.update(x_prev, self.N if N is None else N, seconds - t_prev,
                             u=self._u_prev)
        self._observe_vertical(seconds - t_prev, seconds)
        self._guard(x)
        self._accept(seconds, x, publish=True)

    def _accept(self, seconds: float, x, publish: bool) -> None:
        self._previous = (seconds, x)
        self._u_prev = self.speed.value
        if self.vertical is not None:
            raw = self._vertical_raw.pop(_ns(seconds), None)
            self._vertical_raw.clear()  # older samples were never accepted
            if raw is not None:
                self._vertical_x = self.vertical.path_state(*raw)
        if publish:
            self._publish(seconds)
        self._predict()

    def _guard(self, x) -> bool:
        """Clamp and restart a diverged estimate (True when it did)."""
        if not self.observer.guard(x, self.config.safety.w_bound):
            return False
        self.log.error(
            f'estimate beyond the physical bound {self.config.safety.w_bound}: clamped and '
            'observer restarted', 2.0)
        return True

    def _confirm(self, seconds: float) -> bool:
        """Whether the estimate published ahead is the one for this sample; if not, the
        observer goes back to the state before it."""
        if self._ahead is None:
            return False
        stamp, (x_hat, w_hat, vertical) = self._ahead
        self._ahead = None
        if abs(stamp - seconds) <= STAMP_TOLERANCE:
            return True
        self.observer.x_hat, self.observer.w_hat = x_hat, w_hat
        if vertical is not None:
            estimator = self.vertical
            estimator.observer.x_hat, estimator.observer.w_hat, estimator.w_hat = vertical
        return False

    def _vertical_snapshot(self) -> tuple | None:
        """The vertical estimate as it is (to go back to when a prediction is replaced)."""
        if self.vertical is None:
            return None
        return (self.vertical.observer.x_hat.copy(), self.vertical.observer.w_hat.copy(),
                self.vertical.w_hat.copy())

    def _book_vertical(self, seconds: float) -> None:
        """Book the vertical interval ending at ``seconds`` where the horizontal estimate
        restarts without booking its own (a leg switch, a rebuild): the vertical plane
        changes segment by its own rule, so its estimate goes on."""
        if self.vertical is None or self._previous is None or seconds <= self._previous[0]:
            return
        if self._ahead is not None:
            stamp, (_, _, before) = self._ahead
            if abs(stamp - seconds) <= STAMP_TOLERANCE:
                return  # booked by the prediction for this stamp
            if before is not None:
                estimator = self.vertical
                estimator.observer.x_hat, estimator.observer.w_hat, estimator.w_hat = before
        self._observe_vertical(seconds - self._previous[0], seconds)

    def _observe_vertical(self, dt: float | None, end: float | None = None) -> None:
        """Book the interval after the last accepted sample (``dt`` s, None: one observer
        period) in the vertical estimate, with the stern-plane moment stamped with that
        sample (the newest when it has not come), or with feedback the moment of the
        stern-plane angle reported at the interval's ``end`` (s) as mpc_node's estimator
        books it (:meth:`auv_domp.control.vertical_guidance.VerticalGuidance.sample`)."""
        if self.vertical is None or self._vertical_x is None or self._previous is None:
            return
        M = self._moments.get(_ns(self._previous[0]), self.M)
        u = self.config.vehicle.u if self._u_prev is None else self._u_prev
        if self.feedback and end is not None:
            stern = self._sterns.applied(end)
            if stern is None:
                self.log.warn(missing_text('stern-plane', end), 5.0, key='stern fallback')
            else:
                M = self.config.vertical.stern_moment(stern, u)
        self.vertical.observe(self._vertical_x, M, u, dt)

    def _publish(self, seconds: float) -> None:
        if not self.active:
            return  # inactive: estimating, not publishing
        frame = conversions.leg_frame(self.config.ros.path_frame, self.tracker.index,
                                      self.route.is_single_line)
        vertical = (None if self.vertical is None
                    else (self.vertical.w_hat, self.config.vertical))
        current, wrench = conversions.disturbance_messages(
            self.observer.w_hat, self.config.vehicle, seconds, frame,
            self.config.ros.body_frame, vertical)
        self.current_pub.publish(current)
        self.wrench_pub.publish(wrench)

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f'{self.get_name()}: estimator', hardware_id='auv_domp')
        status.level = DiagnosticStatus.OK
        status.message = 'estimating'
        # WARN for what happened since the last report, not for the life of the process.
        if self.lifecycle_state != 'active':
            status.message = {'inactive': 'inactive: estimating, not publishing'}.get(
                self.lifecycle_state, f'{self.lifecycle_state}: not estimating')
            if self.last_error:
                status.level = DiagnosticStatus.ERROR
                status.message = f'unconfigured after an error: {self.last_error}'
        elif self.observer.resets > self._reported_resets:
            status.level, status.message = DiagnosticStatus.WARN, 'estimate was reset'
        elif self.gate.rejected > self._reported_rejections:
            status.level = DiagnosticStatus.WARN
            status.message = f'odometry rejected: {self.gate.last_rejection}'
        elif self.rejected_commands > self._reported_commands:
            status.level, status.message = DiagnosticStatus.WARN, 'non-finite command rejected'
        elif self.refused_reports > self._reported_refusals:
            status.level = DiagnosticStatus.WARN
            status.message = 'fin report refused: beyond the fin\'s reach'
        elif self.feedback_fallbacks + self.stern_fallbacks > self._reported_fallbacks:
            status.level = DiagnosticStatus.WARN
            status.message = 'no fin feedback for an interval: the command was booked'
        elif self.newest_commands > self._reported_newest:
            status.level = DiagnosticStatus.WARN
            status.message = 'no command for an interval: the newest was booked'
        refused = self.routes.refused_since_report()
        if refused and status.level == DiagnosticStatus.OK:
            status.level, status.message = DiagnosticStatus.WARN, f'route refused: {refused}'
        self._reported_fallbacks = self.feedback_fallbacks + self.stern_fallbacks
        self._reported_newest = self.newest_commands
        self._reported_resets = self.observer.resets
        self._reported_rejections = self.gate.rejected
        self._reported_commands = self.rejected_commands
        self._reported_refusals = self.refused_reports
        values = {'rejected_odometry': self.gate.rejected,
                  'rejected_commands': self.rejected_commands,
                  'lifecycle_state': self.lifecycle_state, 'last_error': self.last_error,
                  'feedback_fallbacks': self.feedback_fallbacks,
                  'newest_commands': self.newest_commands,
                  'refused_reports': self.refused_reports,
                  'stern_fallbacks': self.stern_fallbacks,
                  'last_rejection': self.gate.last_rejection, 'resets': self.observer.resets,
                  'leg': self.tracker.index,
                  'source_restarts': self.gate.restarts,
                  'predictions': self.predictions, **self.routes.values(self.config),
                  **{f'w{k + 1}': float(v) for k, v in enumerate(self.observer.w_hat)}}
        if self.vertical is not None:
            values.update({f'vertical_w{k + 1}': float(v)
                           for k, v in enumerate(self.vertical.w_hat)})
        self.diag_pub.publish(conversions.diagnostics(status, values,
                                                      self.get_clock().now().to_msg()))


def main(args=None) -> int:
    """Entry point of ``observer_node``."""
    return run_node(ObserverNode, args, node_name='observer_node', doc=__doc__)


if __name__ == '__main__':
    sys.exit(main())
