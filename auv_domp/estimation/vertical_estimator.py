"""The estimate of the vertical plane's disturbances along a route's depth profile.

The high-gain observer of :mod:`auv_domp.estimation.observer` on the vertical-plane model
(:mod:`auv_domp.vertical_model`), with the vertical gains ``vertical.a1``, ``a2``, ``eps``:
it takes the measured vertical state (``[Z, theta, w, q]`` in ``odom``, REP-103) and the
stern-plane moment held over each period, and estimates ``[w1, w2, w3, w4]`` (the current
normal to the leg in its vertical plane, m/s, up; a pitch-rate disturbance, rad/s; heave
force / m_w, m/s^2; pitch moment / m_q, rad/s^2). The estimate restarts from the measurement
(keeping its disturbances) when the vehicle moves onto another segment of the profile, where
``e_z`` and ``theta_r`` change frame, as the horizontal estimate does at a corner.

One definition for the vertical controller (:class:`auv_domp.control.vertical_guidance.
VerticalGuidance` builds on it) and for observer_node, which publishes the estimate.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from auv_domp.config import Config, ObserverParams
from auv_domp.estimation.observer import DisturbanceObserver
from auv_domp.route import Route
from auv_domp.vertical_model import dynamics
from auv_domp.vertical_route import DepthProfile, VerticalSegment

Array = npt.NDArray[np.float64]

_ZERO = np.zeros(4)


class VerticalEstimator:
    """Depth profile and observer of the vertical plane.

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
        self.pitch = 0.0  # of the segment the vehicle is on, rad
        self.w_hat = np.zeros(4)
        self._segment: VerticalSegment | None = None

    def continue_from(self, previous: 'VerticalEstimator') -> None:
        """Take over the estimate and segment of an earlier configuration's estimator (a
        parameter change must not restart the observer)."""
        self.observer.x_hat = previous.observer.x_hat.copy()
        self.observer.w_hat = previous.observer.w_hat.copy()
        self.w_hat, self.pitch = previous.w_hat.copy(), previous.pitch
        self._segment = previous._segment

    def follow(self, config: Config, route: Route) -> None:
        """The depth profile of ``config`` along ``route`` (received at run time): the
        estimate moves to its segment at the next sample."""
        self.profile = DepthProfile.from_config(config, route.legs)
        self._segment = None

    def restart(self) -> None:
        """Start the estimate from the next sample's measurement (keeping the disturbances):
        an odometry source that restarted its clock."""
        self._segment = None

    def path_state(self, leg: int, X: float, Y: float, s_vertical: Array) -> Array:
        """Vertical path state ``[e_z, theta_r, w, q]`` on leg ``leg`` at (X, Y) (m, odom)
        from ``s_vertical = [Z, theta, w, q]``; moves the estimate to a new segment when the
        vehicle has reached one."""
        x, segment = self.profile.path_state(leg, X, Y, s_vertical)
        if segment != self._segment:
            self._segment, self.pitch = segment, segment.pitch
            self.observer.reset(x, self.w_hat)
        return x

    def observe(self, x: Array, M: float, u: float, dt: float | None = None) -> Array:
        """Update the estimate over one observer period (or ``dt``, s) from the vertical path
        state ``x`` and the moment ``M`` (N m) held over it at surge speed ``u`` (m/s); the
        estimate the controller uses (zero without the observer)."""
        self.observer.update(x, M, dt, u=u)
        self.observer.guard(x, self.params.w_bound)
        if self.estimating:
            self.w_hat = np.array(self.observer.w_hat)
        return self.w_hat
