"""The surge speed the controller and the observer use: measured and filtered, or nominal.

``mpc.speed_source: measured`` takes the odometry's ``twist.linear.x``: a rise goes through a
first-order low-pass filter of time constant ``mpc.speed_filter`` (navigation noise must not
shake the torque limit ``N_max(u) = k u^2 delta_max``), a fall is taken at once, because the
limit must never promise more torque than the fin gives at the speed of the moment. Until the
first sample, and with ``nominal``, it is the constant ``vehicle.u``. A non-finite sample is
ignored.
"""

from __future__ import annotations

import math

from auv_domp.config import Config


class SurgeSpeed:
    """Filtered surge speed, updated with each odometry sample.

    Parameters
    ----------
    config : ``mpc.speed_source``, ``mpc.speed_filter`` and the nominal ``vehicle.u``.

    Attributes
    ----------
    value : the speed to plan with, m/s.
    measured : the last finite sample, m/s (None before the first).
    """

    def __init__(self, config: Config) -> None:
        self.nominal = config.vehicle.u
        self.tau = config.mpc.speed_filter
        self.enabled = config.mpc.speed_source == 'measured'
        self.value = self.nominal
        self.measured: float | None = None

    def update(self, u: float, dt: float) -> float:
        """Take the sample ``u`` (m/s) that came ``dt`` seconds after the previous one; the
        filtered value."""
        if not math.isfinite(u):
            return self.value
        first = self.measured is None
        self.measured = u
        if not self.enabled:
            return self.value
        if first or self.tau <= 0.0 or u < self.value:
            self.value = u
        else:
            self.value += (1.0 - math.exp(-max(dt, 0.0) / self.tau)) * (u - self.value)
        return self.value

    def continue_from(self, other: 'SurgeSpeed') -> None:
        """Go on from ``other``'s state (a controller rebuilt after a parameter change): its
        filtered speed, not its raw last sample, which may be the one outlier of the run."""
        self.measured = other.measured
        if self.enabled and other.measured is not None:
            self.value = other.value if other.enabled else other.measured
