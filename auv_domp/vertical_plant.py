"""The simulated vehicle's vertical plane: depth, pitch, heave and pitch rate in ``odom``.

Integrates :func:`auv_domp.vertical_model.plant_dynamics` (the level line ``z = 0`` as its
reference, so ``e_z`` is the height ``Z``) with RK4 at ``plant.dt`` and a zero-order hold on
the stern-plane command, in step with the horizontal :class:`~auv_domp.plant.Plant` and at its
surge speed. The environment comes from the ``vertical`` group: a vertical current, an
external heave force and pitch moment. The horizontal plane takes this plane's pitch and heave
velocity for its kinematics (:attr:`auv_domp.plant.Plant.attitude`: the position moves at
``u cos theta + w sin theta``); roll and the effect of pitch on the yaw equation are not
modelled.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from auv_domp.config import Config
from auv_domp.control.codegen import Buffered
from auv_domp.plant import lagged_mean
from auv_domp.vertical_model import plant_step_function

Array = npt.NDArray[np.float64]


class VerticalPlant:
    """Vertical state ``s = [Z, theta, w, q]`` (m up, rad, m/s, rad/s) advanced in periods.

    Parameters
    ----------
    config : the coefficients of :attr:`~auv_domp.config.Config.simulated_vertical`, the
        ``vertical`` group's environment and initial state, and ``plant.dt``.
    period : time of one :meth:`advance` step, s (a whole multiple of ``plant.dt``).

    Attributes
    ----------
    s : (4,) the state; fin : stern-plane angle acting now, rad.
    fin_mean : mean stern-plane angle over the last period, rad (what an actuator's feedback
        at the period's end reports as applied over it; the command itself without a lag).
    """

    def __init__(self, config: Config, period: float) -> None:
        vertical, vehicle = config.vertical, config.simulated_vertical
        substeps = max(1, round(period / config.plant.dt))
        self.vehicle = vehicle
        self._step = Buffered.of(plant_step_function(vehicle, period / substeps, substeps))
        self._d = np.array([vertical.current, 0.0, vertical.heave_force / vehicle.heave_mass,
                            vertical.pitch_moment / vehicle.pitch_inertia])
        depth, pitch, heave, q = vertical.initial_state
        self.s = np.array([-depth, pitch, heave, q], dtype=float)
        self.fin = self.fin_mean = 0.0
        self.period = period

    @property
    def depth(self) -> float:
        """Depth, m (positive down)."""
        return -float(self.s[0])

    def advance(self, delta: float, u: float) -> Array:
        """One period with the stern-plane command ``delta`` (rad, saturated at
        ``stern_max``) held at surge speed ``u`` (m/s); returns the new state (4,)."""
        limit = self.vehicle.stern_max
        if not math.isfinite(delta):
            delta = self.fin
        delta = min(max(float(delta), -limit), limit)
        state = self._step(np.append(self.s, self.fin), delta, self._d, u)[0]
        self.s = state[:4]
        tau = self.vehicle.stern_time_constant
        if tau > 0.0:
            self.fin_mean = float(lagged_mean(self.fin, delta, tau, self.period))
            self.fin = float(state[4])
        else:
            self.fin = self.fin_mean = delta
        return self.s

    def lumped_disturbance(self, normal_current: float) -> Array:
        """The environment as the model's ``w`` for a segment with the given normal current
        (m/s): ``[w1, 0, heave force / m_w, pitch moment / m_q]``."""
        return np.array([normal_current, 0.0, self._d[2], self._d[3]])
