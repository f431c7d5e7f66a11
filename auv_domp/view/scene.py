"""What a viewer draws of a run, in the world frame (odom): the route, its waypoints, the
active leg, the acceptance circle around the active leg's end, and the vehicle.

Plain arrays; :func:`auv_domp.ros.conversions.markers` turns them into a
``visualization_msgs/MarkerArray``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
import numpy.typing as npt

from auv_domp.route import Route

Array = npt.NDArray[np.float64]

CIRCLE_POINTS = 48
"""Vertices of the acceptance circle."""


@dataclass(frozen=True)
class Scene:
    """One frame of the view.

    Attributes
    ----------
    route : (k + 1, 2) waypoints of the route (a single line: its start and end), m.
    active_leg : (2, 2) start and end of the leg being followed, m.
    circle : (CIRCLE_POINTS + 1, 2) closed acceptance circle around the active leg's end, m.
    vehicle : (X, Y, yaw) pose of the vehicle, m, m, rad.
    """

    route: Array
    active_leg: Array
    circle: Array
    vehicle: tuple[float, float, float]


def scene(route: Route, active_index: int, pose: tuple[float, float, float]) -> Scene:
    """The view of ``route`` with leg ``active_index`` active and the vehicle at ``pose``
    (X, Y, yaw; m, m, rad)."""
    points = np.array([route.legs[0].start] + [leg.end for leg in route.legs], dtype=float)
    active = route.legs[active_index]
    angles = np.linspace(0.0, 2.0 * math.pi, CIRCLE_POINTS + 1)
    radius = route.acceptance_radius
    circle = np.column_stack((active.end[0] + radius * np.cos(angles),
                              active.end[1] + radius * np.sin(angles)))
    return Scene(route=points, active_leg=np.array([active.start, active.end], dtype=float),
                 circle=circle, vehicle=(float(pose[0]), float(pose[1]), float(pose[2])))
