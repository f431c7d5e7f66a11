"""Closed-loop simulation without ROS: plant, observer and MPC at their own rates.

Per control period ``Ts`` the guidance (:mod:`auv_domp.control.guidance`: route, feasibility
monitor, MPC or ILOS) takes the measured state and the latest estimate and returns the torque, held
over the period (zero-order hold); a plant that takes the fin angle (``plant.input: fin``)
gets ``delta = N / (k u^2)`` of the controller's rudder gain, as mpc_node publishes it.
Within the period the observer runs at ``observer.rate`` from the measured state (odometry
noise added when configured), the leg-switching rule is applied at every sample, and the plant
integrates at ``plant.dt``. The controller and the observer see the plant's surge speed as
odometry reports it (:class:`~auv_domp.estimation.speed_filter.SurgeSpeed`). Samples are
logged at the observer rate, with the true (noise-free) state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import numpy.typing as npt

from auv_domp.control.guidance import Guidance
from auv_domp.metrics import compute_metrics, leg_metrics
from auv_domp.estimation.observer import DisturbanceObserver
from auv_domp.config import Config, ConfigError, VehicleParams
from auv_domp.plant import lumped_disturbance, Plant, surge_speed
from auv_domp.route import Route
from auv_domp.estimation.speed_filter import SurgeSpeed

Array = npt.NDArray[np.float64]

MAX_SAMPLES = 2e7
"""Most samples a run keeps (about 150 bytes each: 3 GB)."""


@dataclass(frozen=True)
class SimResult:
    """Trace of a simulated run.

    Attributes
    ----------
    t : (n,) sample times at the observer rate, s.
    x : (n, 4) true states [e, psi, v, r] with respect to the active leg.
    N : (n,) commanded torque, N m.
    w_hat : (n, 4) disturbance estimate used by the controller at that time (active leg).
    w_true : (4,) the plant's mean lumped disturbance for the first leg.
    pose : (n, 3) true world pose [X, Y, yaw], m, m, rad.
    leg : (n,) active leg index.
    current : (n, 2) true world current, m/s.
    solve_times : (K,) solver (or ILOS) wall time per control step, s.
    iterations : (K,) solver iterations per control step.
    fallbacks : (K,) True where the step fell back to the previous plan.
    infeasible : (K,) True where the feasibility monitor said the line cannot be held.
    N_ss : (K,) steady-state torque the monitor computed, N m.
    N_max : torque limit at the nominal speed, N m.
    route : the route followed.
    u : (n,) the plant's surge speed, m/s.
    N_limit : (n,) the controller's torque limit N_max(u) at the speed it planned with, N m.
    delta : (n,) commanded fin angle N / (k u^2), rad.
    """

    t: Array
    x: Array
    N: Array
    w_hat: Array
    w_true: Array
    pose: Array
    leg: npt.NDArray[np.int_]
    current: Array
    solve_times: Array
    iterations: Array
    fallbacks: npt.NDArray[np.bool_]
    infeasible: npt.NDArray[np.bool_]
    N_ss: Array
    N_max: float
    route: Route
    u: Array | None = None
    N_limit: Array | None = None
    delta: Array | None = None

    def metrics(self) -> dict[str, Any]:
        """Metrics of the run (see :func:`auv_domp.metrics.compute_metrics`), with
        ``infeasible_steps``; on a route also ``legs`` (:func:`auv_domp.metrics.leg_metrics`)
        and ``route_deviation`` (max, rms, p95 distance from the route's polyline until its
        end, m)."""
        metrics = compute_metrics(self.t, self.x, self.N, self.N_max, self.solve_times,
                                  int(self.fallbacks.sum()), self.N_limit)
        metrics['infeasible_steps'] = int(self.infeasible.sum())
        if not self.route.is_single_line:
            metrics['legs'] = leg_metrics(self.t, self.x[:, 0], self.leg)
            # Until the end of the route: past the last waypoint the vehicle holds the
            # last leg's line, which is no longer part of the route.
            last = self.route.legs[-1]
            on_route = ((self.leg < len(self.route.legs) - 1)
                        | (last.along_track(self.pose[:, 0], self.pose[:, 1])
                           <= self.route.leg_length(len(self.route.legs) - 1)))
            deviation = self.route.distance(self.pose[on_route, 0], self.pose[on_route, 1])
            metrics['route_deviation'] = {'max': float(deviation.max()),
                                          'rms': float(np.sqrt(np.mean(deviation ** 2))),
                                          'p95': float(np.percentile(deviation, 95))}
        return metrics


def simulate(config: Config, progress: Callable[[float], None] | None = None,
             plant_vehicle: VehicleParams | None = None) -> SimResult:
    """Run the closed loop for ``config.sim.duration`` seconds.

    Parameters
    ----------
    config : validated configuration; ``observer.enabled`` false feeds ``what = 0``;
        ``guidance.controller`` picks the MPC or the ILOS baseline.
    progress : optional callback with the fraction done, called once per control step.
    plant_vehicle : the plant's coefficients when they differ from the controller's model.
    """
    ticks = round(config.mpc.Ts * config.observer.rate)
    period = 1.0 / config.observer.rate
    samples = config.sim.duration * config.observer.rate
    if samples > MAX_SAMPLES:
        raise ConfigError(
            f'sim.duration = {config.sim.duration:g} s is {samples:.3g} samples at '
            f'observer.rate = {config.observer.rate:g} Hz; at most {MAX_SAMPLES:.0e} are kept '
            f'in memory ({MAX_SAMPLES / config.observer.rate:g} s at this rate)')
    plant = Plant(config, period=period, vehicle=plant_vehicle)
    observer = DisturbanceObserver(config.observer, config.vehicle)
    guidance = Guidance(config)
    speed = SurgeSpeed(config)
    fin_input = config.plant.input == 'fin'

    steps = int(np.ceil(config.sim.duration / config.mpc.Ts - 1e-9))

    n = steps * ticks + 1
    t, x_log, N_log = np.empty(n), np.empty((n, 4)), np.empty(n)
    w_log, pose, legs, currents = (np.empty((n, 4)), np.empty((n, 3)),
                                   np.empty(n, dtype=int), np.empty((n, 2)))
    solve_times, iterations = np.zeros(steps), np.zeros(steps, dtype=int)
    fallbacks, infeasible = np.zeros(steps, dtype=bool), np.zeros(steps, dtype=bool)
    N_ss = np.empty(steps)
    u_log, limit_log, delta_log = np.empty(n), np.empty(n), np.empty(n)
    w_hat = np.zeros(4)
    observer.reset(guidance.leg.path_state(*plant.measured()))
    i = 0
    for k in range(steps):
        noise = plant.noise(ticks)
        speed.update(plant.reported_surge(surge_speed(config, plant.t), plant.s[2]), period)
        step = guidance.step(plant.reported(plant.s[None, :] + noise[:1])[0], w_hat,
                             u=speed.value)
        infeasible[k], N_ss[k] = not step.feasibility.feasible, step.feasibility.N_ss
        solve_times[k], iterations[k], fallbacks[k] = (step.mpc.solve_time,
                                                       step.mpc.iterations, step.mpc.fallback)
        delta = config.vehicle.fin_angle(step.N, step.u)
        start = plant.s
        advanced = plant.advance_fin(delta, ticks) if fin_input else plant.advance(step.N, ticks)
        states = np.vstack((start, advanced[:-1]))
        measured = plant.reported(states + noise)
        for j in range(ticks):
            if guidance.track(*measured[j, :2]):
                # The estimate moves to the new leg's frame: its own state from the
                # measurement, the current across it from the memory of earlier legs.
                w_hat = guidance.leg_disturbance(w_hat, guidance.tracker.previous) \
                    if config.observer.enabled else w_hat
                observer.reset(guidance.leg.path_state(*measured[j]), w_hat)
            t[i], N_log[i], w_log[i] = (k * ticks + j) * period, step.N, w_hat
            x_log[i], pose[i] = guidance.leg.path_state(*states[j]), states[j, :3]
            legs[i], currents[i] = guidance.tracker.index, plant.current
            u_log[i], limit_log[i] = surge_speed(config, t[i]), step.mpc.N_max
            delta_log[i] = delta
            if j:
                speed.update(plant.reported_surge(u_log[i], states[j, 2]), period)
            estimate = observer.update(guidance.leg.path_state(*measured[j]), step.N,
                                       u=speed.value)
            if config.observer.enabled:
                w_hat = estimate
            i += 1
        if progress is not None:
            progress((k + 1) / steps)
    t[i], x_log[i], N_log[i], w_log[i], pose[i] = (plant.t, guidance.leg.path_state(*plant.s),
                                                   N_log[i - 1], w_hat, plant.s[:3])
    legs[i], currents[i] = guidance.tracker.index, plant.current
    u_log[i], limit_log[i], delta_log[i] = plant.u, limit_log[i - 1], delta_log[i - 1]
    return SimResult(t=t, x=x_log, N=N_log, w_hat=w_log,
                     w_true=lumped_disturbance(config, guidance.route.legs[0]), pose=pose,
                     leg=legs, current=currents, solve_times=solve_times,
                     iterations=iterations, fallbacks=fallbacks, infeasible=infeasible,
                     N_ss=N_ss, N_max=guidance.N_max, route=guidance.route, u=u_log,
                     N_limit=limit_log, delta=delta_log)
