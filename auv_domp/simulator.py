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
from auv_domp.control.vertical_guidance import VerticalGuidance
from auv_domp.metrics import compute_metrics, leg_metrics, vertical_metrics
from auv_domp.estimation.observer import DisturbanceObserver
from auv_domp.config import Config, ConfigError, VehicleParams
from auv_domp.plant import lumped_disturbance, Plant, surge_speed
from auv_domp.route import Route
from auv_domp.estimation.speed_filter import SurgeSpeed
from auv_domp.vertical_plant import VerticalPlant

Array = npt.NDArray[np.float64]

MAX_SAMPLES = 2e7
"""Most samples a run keeps (about 150 bytes each: 3 GB)."""


@dataclass(frozen=True)
class VerticalTrace:
    """The vertical plane of a simulated run (``vertical.enabled``), at the observer rate.

    Attributes
    ----------
    x : (n, 4) true vertical path states [e_z, theta_r, w, q] (m, rad, m/s, rad/s).
    depth : (n,) depth, m; reference : (n,) the profile's depth at the vehicle, m.
    pitch : (n,) pitch, rad (positive nose down).
    M : (n,) commanded stern-plane moment, N m; delta : (n,) its stern-plane angle, rad.
    M_limit : (n,) the moment limit, N m.
    w_hat : (n, 4) the vertical estimate the controller used.
    solve_times : (K,) wall time per vertical control step, s.
    failures : number of vertical steps that did not converge.
    """

    x: Array
    depth: Array
    reference: Array
    pitch: Array
    M: Array
    delta: Array
    M_limit: Array
    w_hat: Array
    solve_times: Array
    failures: int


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
    vertical : the vertical plane (``vertical.enabled``), else None.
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
    vertical: VerticalTrace | None = None

    def metrics(self) -> dict[str, Any]:
        """Metrics of the run (see :func:`auv_domp.metrics.compute_metrics`), with
        ``infeasible_steps``; on a route also ``legs`` (:func:`auv_domp.metrics.leg_metrics`)
        and ``route_deviation`` (max, rms, p95 distance from the route's polyline until its
        end, m); with the vertical plane ``vertical``
        (:func:`auv_domp.metrics.vertical_metrics`)."""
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
        if self.vertical is not None:
            v = self.vertical
            metrics['vertical'] = vertical_metrics(self.t, v.x, v.depth, v.pitch, v.delta,
                                                   self.leg, v.solve_times)
            metrics['vertical']['solver_failures'] = v.failures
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
    # observer.input: feedback books over each period the torque of the fin angle the plant
    # reports for it (its mean, at the controller's rudder gain), as observer_node does.
    feedback = config.observer.input == 'feedback'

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
    vertical = _VerticalRun(config, guidance, period, n) if config.vertical.enabled else None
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
        if vertical is None:
            start = plant.s
            advanced = (plant.advance_fin(delta, ticks) if fin_input
                        else plant.advance(step.N, ticks))
            states = np.vstack((start, advanced[:-1]))
            measured, fin_means = plant.reported(states + noise), plant.fin_means
        else:
            states, measured, fin_means = np.empty((ticks, 5)), np.empty((ticks, 5)), []
        for j in range(ticks):
            if vertical is not None:
                # Period by period, as plant_node: the horizontal plane moves at the pitch and
                # heave velocity of the period's start (the vertical plane's 3-D kinematics).
                states[j] = plant.s
                measured[j] = plant.reported(plant.s[None, :] + noise[j:j + 1])[0]
                plant.attitude = (float(vertical.plant.s[1]), float(vertical.plant.s[2]))
                if fin_input:
                    plant.advance_fin(delta, 1)
                else:
                    plant.advance(step.N, 1)
                fin_means.append(plant.fin_mean)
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
            booked = (config.vehicle.fin_torque(fin_means[j], speed.value) if feedback
                      else step.N)
            estimate = observer.update(guidance.leg.path_state(*measured[j]), booked,
                                       u=speed.value)
            if config.observer.enabled:
                w_hat = estimate
            if vertical is not None:
                vertical.tick(i, states[j], u_log[i], speed.value)
            i += 1
        if progress is not None:
            progress((k + 1) / steps)
    t[i], x_log[i], N_log[i], w_log[i], pose[i] = (plant.t, guidance.leg.path_state(*plant.s),
                                                   N_log[i - 1], w_hat, plant.s[:3])
    legs[i], currents[i] = guidance.tracker.index, plant.current
    u_log[i], limit_log[i], delta_log[i] = plant.u, limit_log[i - 1], delta_log[i - 1]
    if vertical is not None:
        vertical.log(i, plant.s)
    return SimResult(t=t, x=x_log, N=N_log, w_hat=w_log,
                     w_true=lumped_disturbance(config, guidance.route.legs[0]), pose=pose,
                     leg=legs, current=currents, solve_times=solve_times,
                     iterations=iterations, fallbacks=fallbacks, infeasible=infeasible,
                     N_ss=N_ss, N_max=guidance.N_max, route=guidance.route, u=u_log,
                     N_limit=limit_log, delta=delta_log,
                     vertical=None if vertical is None else vertical.trace())


class _VerticalRun:
    """The vertical plane of :func:`simulate`: its plant, guidance and log, advanced one
    observer period per :meth:`tick` beside the horizontal plane (the stern-plane command
    held for ``vertical.Ts``)."""

    def __init__(self, config: Config, guidance: Guidance, period: float, n: int) -> None:
        self.plant = VerticalPlant(config, period)
        self.guidance = VerticalGuidance(config, guidance.route)
        self.horizontal = guidance
        self.period = period
        self.fin_input = config.plant.input == 'fin'
        # observer.input: feedback books the stern-plane angle the plant reports for a period
        # (its mean), as the nodes do.
        self.feedback = config.observer.input == 'feedback'
        self.M, self.delta, self.M_max = 0.0, 0.0, 0.0
        self.x, self.depth, self.reference, self.pitch = (np.empty((n, 4)), np.empty(n),
                                                          np.empty(n), np.empty(n))
        self.M_log, self.delta_log, self.limit, self.w_hat = (np.empty(n), np.empty(n),
                                                              np.empty(n), np.empty((n, 4)))
        self.solve_times: list[float] = []
        self.failures = 0

    def tick(self, i: int, s: Array, u_true: float, u_measured: float) -> None:
        """Sample ``i``: the horizontal state ``s`` at its start, the plant's surge speed
        and the one the controller sees (m/s)."""
        leg = self.horizontal.tracker.index
        x, command = self.guidance.sample(i * self.period, leg, s[0], s[1], self.plant.s,
                                          u_measured,
                                          self.plant.fin_mean if self.feedback else None)
        if command is not None:
            self.M, self.delta, self.M_max = command.M, command.delta, command.M_max
            self.solve_times.append(command.solve_time)
            self.failures += not command.success
        self.log(i, s, x)
        # The plant turns the moment into its stern-plane angle at its own speed, as the
        # plant node does; with plant.input: fin it takes the controller's angle.
        self.plant.advance(self.delta if self.fin_input
                           else self.plant.vehicle.fin_angle(self.M, u_true), u_true)

    def log(self, i: int, s: Array, x: Array | None = None) -> None:
        """Record sample ``i`` (the path state of the present plant state by default)."""
        leg = self.horizontal.tracker.index
        if x is None:
            x = self.guidance.profile.path_state(leg, s[0], s[1], self.plant.s)[0]
        progress = self.guidance.profile.progress(leg, s[0], s[1])
        self.x[i], self.depth[i], self.pitch[i] = x, self.plant.depth, self.plant.s[1]
        self.reference[i] = self.guidance.profile.reference_depth(progress)
        self.M_log[i], self.delta_log[i], self.limit[i] = self.M, self.delta, self.M_max
        self.w_hat[i] = self.guidance.w_hat

    def trace(self) -> VerticalTrace:
        """The log as a :class:`VerticalTrace`."""
        return VerticalTrace(x=self.x, depth=self.depth, reference=self.reference,
                             pitch=self.pitch, M=self.M_log, delta=self.delta_log,
                             M_limit=self.limit, w_hat=self.w_hat,
                             solve_times=np.array(self.solve_times), failures=self.failures)
