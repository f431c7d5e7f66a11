"""The vertical plane's guidance: the depth profile, the vertical observer and the vertical
controller (DO-MPC, the PID baseline, or the vertical zig-zag) stepped together, for the
simulator and mpc_node.

:meth:`VerticalGuidance.sample` is the plane's loop, the same for :func:`auv_domp.simulator.
simulate` and mpc_node: at each measurement it books the last period in the observer
(:class:`auv_domp.estimation.vertical_estimator.VerticalEstimator`, the estimate of the
vertical disturbances along the profile), and at each control instant (every ``vertical.Ts``
of the measurements' time) it steps the controller, which returns the stern-plane moment.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from auv_domp.config import Config
from auv_domp.control.depth_pid import DepthPid
from auv_domp.control.vertical_excitation import VerticalZigzag
from auv_domp.control.vertical_mpc import VerticalMpc
from auv_domp.estimation.vertical_estimator import VerticalEstimator
from auv_domp.route import Route

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class VerticalCommand:
    """One step of the vertical controller.

    Attributes
    ----------
    M : stern-plane moment, N m; delta : its stern-plane angle, rad.
    success : the solver converged (always True for the PID).
    solve_time : wall time, s; iterations : solver iterations (0 for the PID).
    M_max : the moment limit, N m.
    e_z_pred : (Np + 1,) planned vertical cross-track errors at ``vertical.Ts``, m (the
        DO-MPC's; None for the PID and the zig-zag).
    """

    M: float
    delta: float
    success: bool
    solve_time: float
    iterations: int
    M_max: float
    e_z_pred: Array | None = None


class VerticalGuidance(VerticalEstimator):
    """Depth profile, observer and controller of the vertical plane.

    Parameters
    ----------
    config : validated configuration with ``vertical.enabled``.
    route : the route whose legs the profile follows.
    """

    def __init__(self, config: Config, route: Route) -> None:
        super().__init__(config, route)
        vertical = config.vertical
        if vertical.controller == 'pid':
            self.controller: VerticalMpc | DepthPid | VerticalZigzag = DepthPid(vertical)
        elif vertical.controller == 'zigzag':
            self.controller = VerticalZigzag(vertical, vertical.Ts)
        else:
            self.controller = VerticalMpc(vertical, config.mpc.offset_free, config.mpc.max_iter,
                                          speed=config.vehicle.u)
        self.command: VerticalCommand | None = None  # the last step's
        self._next_time: float | None = None  # the next control instant, s
        self._last: tuple[Array, float, float] | None = None  # (x, M, u) of the last sample
        self._last_time = -np.inf  # its time, s

    def continue_from(self, previous: 'VerticalGuidance') -> None:
        """Take over from the guidance of an earlier configuration: its estimate, segment,
        last command and schedule (a parameter change must not restart the observer)."""
        super().continue_from(previous)
        self.command = previous.command
        self._next_time, self._last = previous._next_time, previous._last
        self._last_time = previous._last_time

    def restart(self) -> None:
        """Forget the last sample and the schedule (an odometry source that restarted its
        clock): the next sample starts the estimate from its measurement and is a control
        instant."""
        super().restart()
        self._last, self._next_time = None, None

    def sample(self, t: float, leg: int, X: float, Y: float, s_vertical: Array, u: float,
               applied: float | None = None) -> tuple[Array, VerticalCommand | None]:
        """One measurement at time ``t`` (s) on leg ``leg`` at (X, Y) with vertical state
        ``s_vertical = [Z, theta, w, q]`` and surge speed ``u`` (m/s): the period since the
        last one is booked in the observer with the moment held over it (or, ``applied``,
        the moment of the stern-plane angle the vehicle reports as applied over it, rad, at
        the speed of the period's start: ``observer.input: feedback``), then at a control
        instant the controller steps. Returns the path state and the new command (None
        between control instants)."""
        if self._last is not None and t <= self._last_time + 1e-6:
            return self._last[0], None  # a repeated stamp (a paused source): nothing new
        if self._last is not None:
            # Over the time since the last sample (a sample the node missed is not a period).
            x, M, u_last = self._last
            if applied is not None:
                M = self.params.stern_moment(applied, u_last)
            self.observe(x, M, u_last, t - self._last_time)
        x = self.path_state(leg, X, Y, s_vertical)
        command = None
        if self._next_time is None or t + 1e-6 >= self._next_time:
            command = self.command = self.step(leg, X, Y, x, u)
            self._next_time = (t if self._next_time is None else self._next_time) \
                + self.params.Ts
            if self._next_time <= t:
                self._next_time = t + self.params.Ts
        self._last, self._last_time = (x, self.command.M, u), t
        return x, command

    def applied(self, M: float, u: float) -> None:
        """The moment sent for the last sample was ``M`` (N m, at surge speed ``u``, m/s),
        not the one commanded: a guard after the controller changed it (mpc_node's, at
        ``M_max(u)`` of a speed that fell or at the stern rate between steps). It is held
        from now on (as the rudder's sent torque is), the period after that sample books it,
        and the next step's move starts from it."""
        if self._last is not None:
            self._last = (self._last[0], M, self._last[2])
        if self.command is not None:
            self.command = replace(self.command, M=M, delta=self.params.fin_angle(M, u))

    def books_period(self, t: float) -> bool:
        """Whether a sample at ``t`` (s) books a period in the observer (one came before it,
        and ``t`` is not its stamp repeated): only then is a feedback for it awaited."""
        return self._last is not None and t > self._last_time + 1e-6

    def step(self, leg: int, X: float, Y: float, x: Array, u: float) -> VerticalCommand:
        """The stern-plane command for the vertical path state ``x`` on leg ``leg`` at
        (X, Y) and surge speed ``u`` (m/s)."""
        vertical = self.params
        previous = None if self.command is None else self.command.M
        if isinstance(self.controller, (VerticalZigzag, DepthPid)):
            if isinstance(self.controller, VerticalZigzag):
                M, _ = self.controller.step(x, u)
            else:
                M, _ = self.controller.step(x, u, self.pitch)
            M = self._rate_limited(M, u, previous)
            return VerticalCommand(M, vertical.fin_angle(M, u), True, 0.0, 0,
                                   vertical.n_max_at(u))
        e_z_range = self.profile.error_range(leg, X, Y, vertical.min_depth, vertical.max_depth)
        step = self.controller.step(x, self.w_hat, u, self.pitch, e_z_range, previous)
        M = self._rate_limited(step.M, u, previous)  # a fallback plan is not rate-limited
        return VerticalCommand(M, vertical.fin_angle(M, u), step.success,
                               step.solve_time, step.iterations, step.M_max,
                               step.x_pred[:, 0].copy())

    def _rate_limited(self, M: float, u: float, previous: float | None) -> float:
        """``M`` (N m) moved at most ``vertical.stern_rate_limit * Ts`` of stern-plane angle
        from the last command ``previous`` at surge speed ``u`` (m/s), and within the moment
        limit at ``u`` (the limit before the rate: a speed that fell lowers it at once)."""
        vertical = self.params
        if vertical.stern_rate_limit <= 0.0 or previous is None:
            return M
        move = vertical.stern_gain * u ** 2 * vertical.stern_rate_limit * vertical.Ts
        limit = vertical.n_max_at(u)
        return min(max(M, previous - move, -limit), previous + move, limit)

    def planned_height(self, leg: int, t: float, along: float) -> float:
        """Height (m, up, odom) the last plan expects at ``t`` s after its step and ``along``
        m along leg ``leg``: the profile's depth there and the planned ``e_z`` at ``t`` (held
        past the vertical horizon; the last measured one without a plan), for drawing the
        horizontal prediction in 3-D. ``e_z`` is taken as a height: on a leg of pitch
        ``theta_p`` it is ``cos theta_p`` of it (1.5 % at 10 deg)."""
        progress = float(self.profile.starts[leg]) + along
        plan = None if self.command is None else self.command.e_z_pred
        if plan is not None:
            e_z = float(np.interp(t, self.params.Ts * np.arange(len(plan)), plan))
        else:
            e_z = 0.0 if self._last is None else float(self._last[0][0])
        return -self.profile.reference_depth(progress) + e_z
