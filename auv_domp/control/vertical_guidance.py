"""The vertical plane's guidance: the depth profile, the vertical observer and the vertical
controller (DO-MPC, the PID baseline, or the vertical zig-zag) stepped together, for the
simulator and mpc_node.

:meth:`VerticalGuidance.sample` is the plane's loop, the same for :func:`auv_domp.simulator.
simulate` and mpc_node: at each measurement it books the last period in the observer, and at
each control instant (every ``vertical.Ts`` of the measurements' time) it steps the controller.
Every observer period :meth:`VerticalGuidance.observe` takes the measured vertical state
(``[Z, theta, w, q]`` in ``odom``, REP-103) and updates the estimate of the vertical
disturbances ``[w1, w2, w3, w4]`` (the current normal to the leg, a pitch-rate disturbance,
heave force / m_w, pitch moment / m_q); every ``vertical.Ts`` :meth:`VerticalGuidance.step`
returns the stern-plane moment. The estimate restarts from the measurement (keeping its
disturbances) when the vehicle moves onto another segment of the profile, where ``e_z`` and
``theta_r`` change frame, as the horizontal estimate does at a corner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from auv_domp.config import Config, ObserverParams
from auv_domp.control.depth_pid import DepthPid
from auv_domp.control.vertical_excitation import VerticalZigzag
from auv_domp.control.vertical_mpc import VerticalMpc
from auv_domp.estimation.observer import DisturbanceObserver
from auv_domp.route import Route
from auv_domp.vertical_model import dynamics
from auv_domp.vertical_route import DepthProfile, VerticalSegment

Array = npt.NDArray[np.float64]

_ZERO = np.zeros(4)


@dataclass(frozen=True)
class VerticalCommand:
    """One step of the vertical controller.

    Attributes
    ----------
    M : stern-plane moment, N m; delta : its stern-plane angle, rad.
    success : the solver converged (always True for the PID).
    solve_time : wall time, s; iterations : solver iterations (0 for the PID).
    M_max : the moment limit, N m.
    """

    M: float
    delta: float
    success: bool
    solve_time: float
    iterations: int
    M_max: float


class VerticalGuidance:
    """Depth profile, observer and controller of the vertical plane.

    Parameters
    ----------
    config : validated configuration with ``vertical.enabled``.
    route : the route whose legs the profile follows.
    """

    def __init__(self, config: Config, route: Route) -> None:
        vertical = config.vertical
        self.params = vertical
        self.profile = DepthProfile.from_config(config, route.legs)
        self.estimating = config.observer.enabled
        observer = config.observer
        self.observer = DisturbanceObserver(
            ObserverParams(a1=vertical.a1, a2=vertical.a2, eps=vertical.eps,
                           rate=observer.rate, method=observer.method,
                           substeps=observer.substeps),
            vertical, rates=lambda x, M, u: dynamics(x, M, _ZERO, vertical, u, self.pitch))
        if vertical.controller == 'pid':
            self.controller: VerticalMpc | DepthPid | VerticalZigzag = DepthPid(vertical)
        elif vertical.controller == 'zigzag':
            self.controller = VerticalZigzag(vertical, vertical.Ts)
        else:
            self.controller = VerticalMpc(vertical, config.mpc.offset_free, config.mpc.max_iter)
        self.pitch = 0.0  # of the segment the vehicle is on, rad
        self.w_hat = np.zeros(4)
        self._segment: VerticalSegment | None = None
        self.command: VerticalCommand | None = None  # the last step's
        self._next_time: float | None = None  # the next control instant, s
        self._last: tuple[Array, float, float] | None = None  # (x, M, u) of the last sample
        self._last_time = -np.inf  # its time, s

    def continue_from(self, previous: 'VerticalGuidance') -> None:
        """Take over from the guidance of an earlier configuration: its estimate, segment,
        last command and schedule (a parameter change must not restart the observer)."""
        self.observer.x_hat = previous.observer.x_hat.copy()
        self.observer.w_hat = previous.observer.w_hat.copy()
        self.w_hat, self.pitch = previous.w_hat.copy(), previous.pitch
        self._segment, self.command = previous._segment, previous.command
        self._next_time, self._last = previous._next_time, previous._last
        self._last_time = previous._last_time

    def follow(self, config: Config, route: Route) -> None:
        """The depth profile of ``config`` along ``route`` (received at run time): the
        estimate moves to its segment at the next sample, the controller is kept."""
        self.profile = DepthProfile.from_config(config, route.legs)
        self._segment = None

    def restart(self) -> None:
        """Forget the last sample and the schedule (an odometry source that restarted its
        clock): the next sample starts the estimate from its measurement and is a control
        instant."""
        self._last, self._next_time, self._segment = None, None, None

    def sample(self, t: float, leg: int, X: float, Y: float, s_vertical: Array, u: float
               ) -> tuple[Array, VerticalCommand | None]:
        """One measurement at time ``t`` (s) on leg ``leg`` at (X, Y) with vertical state
        ``s_vertical = [Z, theta, w, q]`` and surge speed ``u`` (m/s): the period since the
        last one is booked in the observer with the moment held over it, then at a control
        instant the controller steps. Returns the path state and the new command (None
        between control instants)."""
        if self._last is not None and t <= self._last_time + 1e-6:
            return self._last[0], None  # a repeated stamp (a paused source): nothing new
        if self._last is not None:
            self.observe(*self._last)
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

    def path_state(self, leg: int, X: float, Y: float, s_vertical: Array) -> Array:
        """Vertical path state ``[e_z, theta_r, w, q]`` on leg ``leg`` at (X, Y); moves the
        estimate to a new segment when the vehicle has reached one."""
        x, segment = self.profile.path_state(leg, X, Y, s_vertical)
        if segment != self._segment:
            self._segment, self.pitch = segment, segment.pitch
            self.observer.reset(x, self.w_hat)
        return x

    def observe(self, x: Array, M: float, u: float) -> Array:
        """Update the estimate over one observer period from the vertical path state ``x``
        and the moment ``M`` (N m) held over it at surge speed ``u`` (m/s); the estimate the
        controller uses (zero without the observer)."""
        self.observer.update(x, M, u=u)
        self.observer.guard(x, self.params.w_bound)
        if self.estimating:
            self.w_hat = np.array(self.observer.w_hat)
        return self.w_hat

    def step(self, leg: int, X: float, Y: float, x: Array, u: float) -> VerticalCommand:
        """The stern-plane command for the vertical path state ``x`` on leg ``leg`` at
        (X, Y) and surge speed ``u`` (m/s)."""
        vertical = self.params
        if isinstance(self.controller, VerticalZigzag):
            M, delta = self.controller.step(x, u)
            return VerticalCommand(M, delta, True, 0.0, 0, vertical.n_max_at(u))
        if isinstance(self.controller, DepthPid):
            M, _ = self.controller.step(x, u, self.pitch)
            return VerticalCommand(M, vertical.fin_angle(M, u), True, 0.0, 0,
                                   vertical.n_max_at(u))
        e_z_range = self.profile.error_range(leg, X, Y, vertical.min_depth, vertical.max_depth)
        step = self.controller.step(x, self.w_hat, u, self.pitch, e_z_range)
        return VerticalCommand(step.M, vertical.fin_angle(step.M, u), step.success,
                               step.solve_time, step.iterations, step.M_max)
