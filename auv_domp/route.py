"""Survey routes: legs between waypoints, the leg-switching rule, and the world current
remembered across legs.

A route is the polyline ``guidance.waypoints`` in the world frame (``odom``, ENU); without
waypoints it is the single line ``line.start -> line.end``. Each leg is a :class:`Line`; the
vehicle follows one leg at a time, and switches to the next when (``guidance.switch``):

- ``progress``: the along-track distance left to the leg's end is below
  ``guidance.acceptance_radius``;
- ``radius``: it is within ``acceptance_radius`` of the leg's end waypoint, or past the end
  along the leg (a vehicle that misses the circle still goes on).

The last leg is never left: past its end the vehicle keeps holding its line.

A route can also arrive at run time (the nodes' ``route`` topic): :func:`route_config` checks
it and returns the configuration that flies it, or says why it is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
import numpy.typing as npt

from auv_domp.geometry import Line
from auv_domp.config import Config, ConfigError

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Route:
    """Legs of a route and its switching rule.

    Attributes
    ----------
    legs : the lines between consecutive waypoints, in order.
    acceptance_radius : switching distance, m.
    switch : ``progress`` or ``radius`` (module docstring).
    """

    legs: tuple[Line, ...]
    acceptance_radius: float = 10.0
    switch: str = 'progress'

    @classmethod
    def from_config(cls, config: Config) -> 'Route':
        """The route of ``guidance.waypoints``, or the single line of the ``line`` group."""
        values = config.guidance.waypoints
        if values:
            points = list(zip(values[0::2], values[1::2]))
        else:
            points = [tuple(config.line.start), tuple(config.line.end)]
        legs = tuple(Line(tuple(a), tuple(b)) for a, b in zip(points, points[1:]))
        return cls(legs, config.guidance.acceptance_radius, config.guidance.switch)

    @property
    def is_single_line(self) -> bool:
        """True for a route of one leg."""
        return len(self.legs) == 1

    def leg_length(self, index: int) -> float:
        """Length of leg ``index``, m."""
        leg = self.legs[index]
        return math.hypot(leg.end[0] - leg.start[0], leg.end[1] - leg.start[1])

    def leg_done(self, index: int, x: float, y: float) -> bool:
        """Whether a vehicle at (x, y), m, has finished leg ``index`` by the switching rule."""
        if index >= len(self.legs) - 1:
            return False
        leg, length = self.legs[index], self.leg_length(index)
        along = leg.along_track(x, y)
        if self.switch == 'progress':
            return length - along <= self.acceptance_radius
        near = math.hypot(x - leg.end[0], y - leg.end[1]) <= self.acceptance_radius
        return near or along >= length

    def distance(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Distance of points (x, y) from the nearest point of the route's polyline, m."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        best = np.full(np.shape(x), np.inf)
        for k, leg in enumerate(self.legs):
            along = np.clip(leg.along_track(x, y), 0.0, self.leg_length(k))
            px, py, _ = leg.pose_from_path(along, 0.0, 0.0)
            best = np.minimum(best, np.hypot(x - px, y - py))
        return best

    def point_ahead(self, index: int, along: float, distance: float
                    ) -> tuple[float, float, int]:
        """The point ``distance`` m further along the route than along-track ``along`` on leg
        ``index``: (x, y, leg index of that point). Past the last waypoint the last leg is
        extended."""
        s = along + distance
        while index < len(self.legs) - 1 and s > self.leg_length(index):
            s -= self.leg_length(index)
            index += 1
        leg = self.legs[index]
        x, y, _ = leg.pose_from_path(s, 0.0, 0.0)
        return x, y, index


class LegTracker:
    """The active leg of a route, switched by :meth:`update`.

    Attributes
    ----------
    index : active leg.
    previous : the leg active before the last switch.
    switches : number of switches so far.
    """

    def __init__(self, route: Route) -> None:
        self.route = route
        self.index = self.previous = 0
        self.switches = 0

    @property
    def leg(self) -> Line:
        """The active leg."""
        return self.route.legs[self.index]

    def update(self, x: float, y: float) -> bool:
        """Switch legs as the rule says for a vehicle at (x, y), m; True when it switched (one
        or more legs at once, for legs shorter than the acceptance radius)."""
        start = self.index
        while self.route.leg_done(self.index, x, y):
            self.index += 1
        if self.index == start:
            return False
        self.previous = start
        self.switches += self.index - start
        return True


class CurrentMemory:
    """World-frame current ``c = [c_x, c_y]``, m/s, pieced together from the cross-track
    component ``w1`` that the observer sees on each leg.

    On one line only the component across it is observable; a new leg needs its own ``w1``
    before its observer has converged. Each observation replaces the component along the
    leg's normal and keeps the other one (from earlier legs, zero at first), so a reversed
    leg starts with ``-w1`` and a perpendicular one with what the earlier perpendicular leg
    saw.
    """

    def __init__(self) -> None:
        self.c = np.zeros(2)

    def observe(self, leg: Line, w1: float) -> None:
        """Record the current across ``leg`` (positive towards its left), m/s."""
        if not math.isfinite(w1):
            return
        n = np.array(leg.normal)
        self.c = self.c + n * (w1 - n @ self.c)

    def across(self, leg: Line) -> float:
        """The remembered current across ``leg``, m/s (``w1`` for that leg)."""
        return float(np.array(leg.normal) @ self.c)

    def carry(self, w: npt.ArrayLike, source: Line, target: Line) -> Array:
        """The lumped disturbance ``w`` (4,) estimated across ``source`` as seen across
        ``target``: ``w1`` is recorded for ``source`` and replaced by the remembered current
        across ``target``; ``w2, w3, w4`` (body-frame terms) stay."""
        w = np.array(w, dtype=float)
        self.observe(source, w[0])
        w[0] = self.across(target)
        return w


def route_config(points: npt.ArrayLike, frame_id: str, config: Config) -> Config:
    """The configuration that flies the route ``points`` received at run time.

    Parameters
    ----------
    points : (n, 3) waypoints [x, y, z] in ``frame_id``, m (z up: the depth is ``-z``, used
        with ``vertical.enabled`` as ``vertical.depths``, ignored without it).
    frame_id : the frame the points are given in; it must be ``ros.world_frame``.
    config : the configuration in force.

    Raises
    ------
    ConfigError
        saying why the route is refused: another frame, fewer than 2 or more than
        ``guidance.max_route_poses`` poses, a non-finite coordinate, or what the parameter
        rules refuse in ``guidance.waypoints`` and ``vertical.depths`` (a repeated waypoint,
        a depth outside the envelope), as for a params file.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    world, limit = config.ros.world_frame, config.guidance.max_route_poses
    if frame_id != world:
        raise ConfigError(f'route in frame {frame_id!r}; routes are taken in {world!r} '
                          '(ros.world_frame)')
    if not 2 <= len(points) <= limit:
        raise ConfigError(f'route of {len(points)} poses; a route has 2 to {limit} poses '
                          '(guidance.max_route_poses)')
    used = points if config.vertical.enabled else points[:, :2]
    bad = np.flatnonzero(~np.all(np.isfinite(used), axis=1))
    if bad.size:
        raise ConfigError(f'route pose {bad[0]} is not finite ({points[bad[0]].tolist()})')
    changes = {'guidance__waypoints': points[:, :2].ravel().tolist()}
    if config.vertical.enabled:
        changes['vertical__depths'] = (-points[:, 2]).tolist()
    return config.replace(**changes)
