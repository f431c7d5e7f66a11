"""Simulated vehicle in the world frame, shared by the pure simulator and the plant node.

The plant integrates :func:`auv_domp.model.plant_dynamics` (the cross-track model with the
world x axis as its line) with RK4 at ``plant.dt`` and a zero-order hold on the command. Its
vehicle is :attr:`~auv_domp.params.Config.simulated_vehicle` (the controller's, or the
``plant_vehicle`` group for a vehicle the controller does not know), driven through its fin:
a torque command becomes the fin angle ``N / (k u^2)`` of the plant's own rudder gain,
saturated at its ``delta_max``, lagged by its ``fin_time_constant``. Its surge speed follows
``plant.surge_steps``. The environment is given as the ROS plant takes it: a world-frame
current, an external sway force and yaw moment, and a heading-rate disturbance.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from auv_domp.control.codegen import Buffered
from auv_domp.currents import CurrentModel
from auv_domp.geometry import Line
from auv_domp.model import plant_step_function
from auv_domp.config import Config, VehicleParams

Array = npt.NDArray[np.float64]


def lagged_mean(start: npt.ArrayLike, command: float, tau: float, period: float):
    """Mean over ``period`` (s) of a first-order lag of time constant ``tau`` (s) that starts
    at ``start`` and is driven by the held ``command`` (the same unit, rad for a fin): exact
    for the continuous lag."""
    return command + (start - command) * tau / period * (1.0 - np.exp(-period / tau))


def lumped_disturbance(config: Config, line: Line) -> Array:
    """The plant's environment as the model's lumped ``w = [w1, w2, w3, w4]`` for ``line``
    (forces divided by the simulated vehicle's masses)."""
    plant, vehicle = config.plant, config.simulated_vehicle
    return np.array([line.normal_current(tuple(plant.current)), plant.yaw_rate_disturbance,
                     plant.sway_force / vehicle.m22, plant.yaw_moment / vehicle.m33])


NOISE_STREAM = 2
"""Random stream of the odometry noise, ``default_rng([plant.seed, NOISE_STREAM])``."""


def surge_speed(config: Config, t: float) -> float:
    """The plant's surge speed at time ``t`` (s): the last ``plant.surge_steps`` entry whose
    time has come, else the simulated vehicle's ``u``, m/s."""
    steps = config.plant.surge_steps
    u = config.simulated_vehicle.u
    for t_k, u_k in zip(steps[0::2], steps[1::2]):
        if t + 1e-9 >= t_k:
            u = u_k
    return u


class Plant:
    """World-frame vehicle state ``s = [X, Y, yaw, v, r]`` advanced in fixed periods.

    Parameters
    ----------
    config : vehicle and plant parameters.
    period : time advanced by one :meth:`advance` call, s; a whole multiple of ``plant.dt``.
    vehicle : the plant's own vehicle coefficients when they differ from the controller's
        (model mismatch); default ``config.simulated_vehicle``.

    Attributes
    ----------
    s : (5,) state [X, Y, yaw, v, r] in m, m, rad, m/s, rad/s (yaw not wrapped).
    fin : fin angle acting now, rad.
    fin_mean : mean fin angle over the last period, rad (what an actuator's feedback at the
        end of the period reports as applied).
    fin_means : (periods,) the mean fin angle over each period of the last advance, rad.
    u : surge speed of the period being integrated, m/s.
    attitude : (pitch rad, positive nose down; heave velocity m/s, up) of the vehicle over
        the next period, set by the vertical plane's plant: the position moves at the
        horizontal part ``u cos(pitch) + w sin(pitch)`` of the body velocity and the heading
        turns at ``r / cos(pitch)``. (0, 0): level.
    t : simulated time, s.
    current : (2,) world current of the period being integrated, m/s.
    """

    def __init__(self, config: Config, period: float, vehicle: VehicleParams | None = None
                 ) -> None:
        vehicle = config.simulated_vehicle if vehicle is None else vehicle
        substeps = max(1, round(period / config.plant.dt))
        self.period = period
        self.vehicle = vehicle
        self._config = config
        self._step = plant_step_function(vehicle, period / substeps, substeps)
        self._steps: dict = {}
        plant = config.plant
        self.currents = CurrentModel(plant, period)
        self._d = np.array([plant.current[0], plant.current[1], plant.yaw_rate_disturbance,
                            plant.sway_force / vehicle.m22, plant.yaw_moment / vehicle.m33])
        self.s = np.array([*plant.initial_pose, *plant.initial_twist], dtype=float)
        self.fin = 0.0
        self.fin_mean = 0.0
        self.fin_means = np.zeros(0)
        self.attitude = (0.0, 0.0)
        self.t = 0.0
        self.u = surge_speed(config, 0.0)
        self._k = 0
        self.current = self.currents.at(0, self.s[0], self.s[1])
        self._noise_std = np.array(plant.noise_std, dtype=float)
        self._noise = np.random.default_rng([plant.seed, NOISE_STREAM])

    def advance(self, N: float, periods: int = 1) -> Array:
        """Integrate ``periods`` periods with torque command ``N`` (N m) held: the fin angle
        that produces it at the present speed; see :meth:`advance_fin`."""
        self.u = surge_speed(self._config, self.t)
        return self.advance_fin(self.vehicle.fin_angle(N, self.u), periods)

    def advance_fin(self, delta: float, periods: int = 1) -> Array:
        """Integrate ``periods`` periods with the fin command ``delta`` (rad, saturated at the
        plant's ``delta_max``) held; a varying current and the surge schedule are sampled at
        the start of each period (the current at the vehicle's position).

        Returns
        -------
        (periods, 5) state at the end of each period; the last row is the new ``s``.
        """
        limit = self.vehicle.delta_max
        if not math.isfinite(delta):
            delta = self.fin  # no command: the fin stays where it is (never a NaN state)
        delta = min(max(float(delta), -limit), limit)
        if not self.currents.is_constant or self._config.plant.surge_steps:
            states, means = np.empty((periods, 5)), np.empty(periods)
            for k in range(periods):
                states[k] = self._integrate(delta, 1)[-1]
                means[k] = self.fin_mean
            self.fin_means = means
            return states
        return self._integrate(delta, periods)

    @property
    def torque(self) -> float:
        """Torque the fin produces now, N m: ``k u^2 delta_f``, capped at ``torque_limit``."""
        return self.vehicle.fin_torque(self.fin, self.u)

    def _integrate(self, delta: float, periods: int) -> Array:
        self.current = self.currents.at(self._k, self.s[0], self.s[1])
        self.u = surge_speed(self._config, self.t)
        self._d[:2] = self.current
        step = self._steps.get(periods)
        if step is None:
            # Evaluated in place: CasADi's own call, converting the arrays, took most of the
            # simulation's time (70-90 us a call against 15).
            step = self._steps[periods] = Buffered(
                self._step.mapaccum(periods),
                [np.zeros(6), np.zeros(periods), np.zeros((periods, 5)), np.zeros(periods),
                 np.zeros(periods), np.zeros(periods)], [np.zeros((periods, 6))])
        s = np.append(self.s, self.fin)
        pitch, heave = self.attitude
        u_h = self.u * math.cos(pitch) + heave * math.sin(pitch)
        states = step(s, delta, np.tile(self._d, periods), self.u, u_h,
                      1.0 / math.cos(pitch))[0]
        self.s = states[-1, :5].copy()
        # Without a lag the fin is the command itself (plant_dynamics); with one, its mean
        # over each period is exact for the held command.
        tau = self.vehicle.fin_time_constant
        if tau > 0.0:
            starts = np.concatenate(([self.fin], states[:-1, 5]))
            self.fin_means = lagged_mean(starts, delta, tau, self.period)
            self.fin = float(states[-1, 5])
        else:
            self.fin, self.fin_means = delta, np.full(periods, float(delta))
        self.fin_mean = float(self.fin_means[-1])
        self.t += self.period * periods
        self._k += periods
        return states[:, :5]

    def noise(self, samples: int = 1) -> Array:
        """(samples, 5) odometry noise to add to states: white Gaussian with standard
        deviations ``plant.noise_std`` (zeros, and no random draw, when they are zero)."""
        if not np.any(self._noise_std):
            return np.zeros((samples, 5))
        return self._noise_std * self._noise.standard_normal((samples, 5))

    def measured(self) -> Array:
        """The state as odometry reports it: ``s`` plus one sample of :meth:`noise`, the sway
        velocity over ground with ``plant.twist: ground``."""
        return self.reported(self.s[None, :] + self.noise())[0]

    def reported(self, states: Array) -> Array:
        """States (n, 5) as the odometry reports them: with ``plant.twist: ground`` the sway
        velocity over ground, ``v + c . (-sin yaw, cos yaw)`` for the present current ``c``."""
        if self._config.plant.twist != 'ground':
            return states
        out = np.array(states, dtype=float)
        yaw = out[:, 2]
        out[:, 3] += -np.sin(yaw) * self.current[0] + np.cos(yaw) * self.current[1]
        return out

    def reported_surge(self, u: float, yaw: float) -> float:
        """The surge speed (m/s) the odometry reports for speed ``u`` through the water at
        heading ``yaw``: itself, or over ground (``u + c . (cos yaw, sin yaw)``)."""
        if self._config.plant.twist != 'ground':
            return u
        return u + math.cos(yaw) * self.current[0] + math.sin(yaw) * self.current[1]

    def path_state(self, line: Line) -> Array:
        """True path-frame state [e, psi, v, r] with respect to ``line``."""
        X, Y, yaw, v, r = self.s
        return line.path_state(X, Y, yaw, v, r)
