"""The rules that tie parameters together: horizons, rates that divide each other, a line
with a length, waypoint and surge-speed lists of pairs, and an observer that is stable at its
rate. Each field's own range is checked by its spec (:mod:`auv_domp.config.schema`)."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import TYPE_CHECKING

from auv_domp.config.errors import ConfigError
from auv_domp.estimation.stability import discrete_stability_problem

if TYPE_CHECKING:
    from auv_domp.config.schema import Config


def check_rules(config: Config) -> None:
    """Check the rules that tie parameters of one or more groups together (each field's own
    range is checked by its :class:`~auv_domp.config.schema.ParamSpec`).

    Raises
    ------
    ConfigError
        naming the first parameter that breaks a rule.
    """
    mpc, obs = config.mpc, config.observer
    if mpc.Nc > mpc.Np:
        raise ConfigError(f'mpc.Nc = {mpc.Nc} must be <= mpc.Np = {mpc.Np} '
                          '(control horizon within the prediction horizon; to change both, '
                          'set them in one request: ros2 param load, or '
                          'set_parameters_atomically; or shorten mpc.Nc first)')
    steps = config.mpc.Ts * obs.rate
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        raise ConfigError(f'observer.rate = {obs.rate:g} Hz must be a whole multiple of the '
                          f'control rate 1/mpc.Ts = {1.0 / mpc.Ts:g} Hz')
    plant_steps = 1.0 / (obs.rate * config.plant.dt)
    if abs(plant_steps - round(plant_steps)) > 1e-6 or round(plant_steps) < 1:
        raise ConfigError(f'plant.dt = {config.plant.dt:g} s must divide the observer period '
                          f'1/observer.rate = {1.0 / obs.rate:g} s')
    start, end = config.line.start, config.line.end
    if math.hypot(end[0] - start[0], end[1] - start[1]) < 1e-6:
        raise ConfigError(f'line.end = {end} must differ from line.start = {start}')
    _check_waypoints(config.guidance.waypoints)
    _check_surge_steps(config.plant.surge_steps)
    _check_vertical(config)
    fastest = max([config.vehicle.u, config.simulated_vehicle.u,
                   *config.plant.surge_steps[1::2]])
    if fastest > config.safety.max_speed:
        raise ConfigError(f'safety.max_speed = {config.safety.max_speed:g} m/s is below the '
                          f'vehicle\'s speed of {fastest:g} m/s (vehicle.u, plant_vehicle.u '
                          'or plant.surge_steps): every odometry sample would be refused')
    # Observer discrete stability is a property of gains and rate together.
    problem = discrete_stability_problem(obs)
    if problem:
        raise ConfigError(problem)


def _check_waypoints(values: list) -> None:
    if not values:
        return
    if len(values) % 2 or len(values) < 4:
        raise ConfigError(f'guidance.waypoints has {len(values)} values; it takes pairs '
                          '[x0, y0, x1, y1, ...] of at least two waypoints, m')
    points = list(zip(values[0::2], values[1::2]))
    for k, (a, b) in enumerate(zip(points, points[1:])):
        if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-6:
            raise ConfigError(f'guidance.waypoints: waypoint {k + 1} {list(b)} repeats '
                              f'waypoint {k} {list(a)} (a leg needs a length)')


def _check_surge_steps(values: list) -> None:
    if not values:
        return
    if len(values) % 2:
        raise ConfigError(f'plant.surge_steps has {len(values)} values; it takes pairs '
                          '[t0, u0, t1, u1, ...] (s, m/s)')
    times, speeds = values[0::2], values[1::2]
    if any(b <= a for a, b in zip(times, times[1:])) or times[0] < 0.0:
        raise ConfigError(f'plant.surge_steps times {times} must be >= 0 and increasing, s')
    if any(not 0.0 < u <= 10.0 for u in speeds):
        raise ConfigError(f'plant.surge_steps speeds {speeds} must be > 0 and <= 10, m/s')


VERTICAL_CHANNELS = ('e_z', 'theta', 'w', 'q')
"""The vertical observer's channels, in the order of its per-channel gains."""


def _check_vertical(config: Config) -> None:
    vertical = config.vertical
    if vertical.enabled:
        # The vertical observer: its own gains at the observer's rate and method.
        obs = config.observer
        gains = SimpleNamespace(a1=vertical.a1, a2=vertical.a2, eps=vertical.eps,
                                rate=obs.rate, method=obs.method, substeps=obs.substeps)
        problem = discrete_stability_problem(gains, 'vertical', VERTICAL_CHANNELS)
        if problem:
            raise ConfigError(problem)
    if vertical.Nc > vertical.Np:
        raise ConfigError(f'vertical.Nc = {vertical.Nc} must be <= vertical.Np = {vertical.Np} '
                          '(to change both, set them in one request, or shorten '
                          'vertical.Nc first)')
    steps = vertical.Ts * config.observer.rate
    if vertical.enabled and (abs(steps - round(steps)) > 1e-6 or round(steps) < 1):
        raise ConfigError(f'vertical.Ts = {vertical.Ts:g} s must be a whole number of observer '
                          f'periods 1/observer.rate = {1.0 / config.observer.rate:g} s')
    if vertical.min_depth >= vertical.max_depth:
        raise ConfigError(f'vertical.min_depth = {vertical.min_depth:g} m must be below '
                          f'vertical.max_depth = {vertical.max_depth:g} m')
    depths = vertical.depths or [vertical.depth]
    waypoints = len(config.guidance.waypoints) // 2 or 2
    if vertical.depths and len(vertical.depths) != waypoints:
        raise ConfigError(f'vertical.depths has {len(vertical.depths)} values; it takes one '
                          f'depth per waypoint ({waypoints}: guidance.waypoints, or line.start '
                          'and line.end), m')
    outside = [d for d in depths if not vertical.min_depth <= d <= vertical.max_depth]
    if vertical.enabled and outside:
        name = 'vertical.depths' if vertical.depths else 'vertical.depth'
        raise ConfigError(f'{name} {outside[0]:g} m is outside the envelope vertical.min_depth '
                          f'= {vertical.min_depth:g} to vertical.max_depth = '
                          f'{vertical.max_depth:g} m')
