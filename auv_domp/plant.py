"""Simulated vehicle in the world frame, shared by the pure simulator and the plant node.

The plant integrates :func:`auv_domp.model.plant_dynamics` (the cross-track model with the
world x axis as its line) with RK4 at ``plant.dt`` and a zero-order hold on the torque. Its
environment is given as the ROS plant takes it: a world-frame current, an external sway force
and yaw moment, and a heading-rate disturbance.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from auv_domp.geometry import Line
from auv_domp.model import plant_step_function
from auv_domp.params import Config

Array = npt.NDArray[np.float64]


def lumped_disturbance(config: Config, line: Line) -> Array:
    """The plant's environment as the model's lumped ``w = [w1, w2, w3, w4]`` for ``line``."""
    plant, vehicle = config.plant, config.vehicle
    return np.array([line.normal_current(tuple(plant.current)), plant.yaw_rate_disturbance,
                     plant.sway_force / vehicle.m22, plant.yaw_moment / vehicle.m33])


class Plant:
    """World-frame vehicle state ``s = [X, Y, yaw, v, r]`` advanced in fixed periods.

    Parameters
    ----------
    config : vehicle and plant parameters.
    period : time advanced by one :meth:`advance` call, s; a whole multiple of ``plant.dt``.

    Attributes
    ----------
    s : (5,) state [X, Y, yaw, v, r] in m, m, rad, m/s, rad/s (yaw not wrapped).
    t : simulated time, s.
    """

    def __init__(self, config: Config, period: float) -> None:
        substeps = max(1, round(period / config.plant.dt))
        self.period = period
        self._step = plant_step_function(config.vehicle, period / substeps, substeps)
        self._steps: dict = {}
        plant = config.plant
        self._d = np.array([plant.current[0], plant.current[1], plant.yaw_rate_disturbance,
                            plant.sway_force / config.vehicle.m22,
                            plant.yaw_moment / config.vehicle.m33])
        self.s = np.array([*plant.initial_pose, *plant.initial_twist], dtype=float)
        self.t = 0.0

    def advance(self, N: float, periods: int = 1) -> Array:
        """Integrate ``periods`` periods with torque ``N`` (N m) held.

        Returns
        -------
        (periods, 5) state at the end of each period; the last row is the new ``s``.
        """
        step = self._steps.get(periods)
        if step is None:
            step = self._steps[periods] = self._step.mapaccum(periods)
        states = step(self.s, np.full((1, periods), N), np.tile(self._d[:, None], periods))
        states = states.full().T
        self.s = states[-1].copy()
        self.t += self.period * periods
        return states

    def path_state(self, line: Line) -> Array:
        """Measured path-frame state [e, psi, v, r] with respect to ``line``."""
        X, Y, yaw, v, r = self.s
        return line.path_state(X, Y, yaw, v, r)
