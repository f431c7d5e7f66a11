"""Simulated vehicle in the world frame, shared by the pure simulator and the plant node.

The plant integrates :func:`auv_domp.model.plant_dynamics` (the cross-track model with the
world x axis as its line) with RK4 at ``plant.dt`` and a zero-order hold on the torque. Its
environment is given as the ROS plant takes it: a world-frame current, an external sway force
and yaw moment, and a heading-rate disturbance.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from auv_domp.currents import CurrentModel
from auv_domp.geometry import Line
from auv_domp.model import plant_step_function
from auv_domp.params import Config, VehicleParams

Array = npt.NDArray[np.float64]


def lumped_disturbance(config: Config, line: Line) -> Array:
    """The plant's environment as the model's lumped ``w = [w1, w2, w3, w4]`` for ``line``."""
    plant, vehicle = config.plant, config.vehicle
    return np.array([line.normal_current(tuple(plant.current)), plant.yaw_rate_disturbance,
                     plant.sway_force / vehicle.m22, plant.yaw_moment / vehicle.m33])


NOISE_STREAM = 2
"""Random stream of the odometry noise, ``default_rng([plant.seed, NOISE_STREAM])``."""


class Plant:
    """World-frame vehicle state ``s = [X, Y, yaw, v, r]`` advanced in fixed periods.

    Parameters
    ----------
    config : vehicle and plant parameters.
    period : time advanced by one :meth:`advance` call, s; a whole multiple of ``plant.dt``.
    vehicle : the plant's own vehicle coefficients when they differ from the controller's
        (model mismatch); default ``config.vehicle``.

    Attributes
    ----------
    s : (5,) state [X, Y, yaw, v, r] in m, m, rad, m/s, rad/s (yaw not wrapped).
    t : simulated time, s.
    current : (2,) world current of the period being integrated, m/s.
    """

    def __init__(self, config: Config, period: float, vehicle: VehicleParams | None = None
                 ) -> None:
        vehicle = config.vehicle if vehicle is None else vehicle
        substeps = max(1, round(period / config.plant.dt))
        self.period = period
        self._step = plant_step_function(vehicle, period / substeps, substeps)
        self._steps: dict = {}
        plant = config.plant
        self.currents = CurrentModel(plant, period)
        self._d = np.array([plant.current[0], plant.current[1], plant.yaw_rate_disturbance,
                            plant.sway_force / vehicle.m22, plant.yaw_moment / vehicle.m33])
        self.s = np.array([*plant.initial_pose, *plant.initial_twist], dtype=float)
        self.t = 0.0
        self._k = 0
        self.current = self.currents.at(0, self.s[0], self.s[1])
        self._noise_std = np.array(plant.noise_std, dtype=float)
        self._noise = np.random.default_rng([plant.seed, NOISE_STREAM])

    def advance(self, N: float, periods: int = 1) -> Array:
        """Integrate ``periods`` periods with torque ``N`` (N m) held; a varying current is
        sampled at the start of each period (at the vehicle's position).

        Returns
        -------
        (periods, 5) state at the end of each period; the last row is the new ``s``.
        """
        if not self.currents.is_constant:
            states = np.empty((periods, 5))
            for k in range(periods):
                states[k] = self._integrate(N, 1)[-1]
            return states
        return self._integrate(N, periods)

    def _integrate(self, N: float, periods: int) -> Array:
        self.current = self.currents.at(self._k, self.s[0], self.s[1])
        self._d[:2] = self.current
        step = self._steps.get(periods)
        if step is None:
            step = self._steps[periods] = self._step.mapaccum(periods)
        states = step(self.s, np.full((1, periods), N), np.tile(self._d[:, None], periods))
        states = states.full().T
        self.s = states[-1].copy()
        self.t += self.period * periods
        self._k += periods
        return states

    def noise(self, samples: int = 1) -> Array:
        """(samples, 5) odometry noise to add to states: white Gaussian with standard
        deviations ``plant.noise_std`` (zeros, and no random draw, when they are zero)."""
        if not np.any(self._noise_std):
            return np.zeros((samples, 5))
        return self._noise_std * self._noise.standard_normal((samples, 5))

    def measured(self) -> Array:
        """The state as odometry reports it: ``s`` plus one sample of :meth:`noise`."""
        return self.s + self.noise()[0]

    def path_state(self, line: Line) -> Array:
        """True path-frame state [e, psi, v, r] with respect to ``line``."""
        X, Y, yaw, v, r = self.s
        return line.path_state(X, Y, yaw, v, r)
