"""Routes received at run time on the ``route`` topic, for mpc_node and observer_node.

A mission planner sends ``nav_msgs/Path`` in ``ros.world_frame`` (odom, z up): the poses'
positions are the waypoints, ``-z`` their depths (with ``vertical.enabled``). A route is
checked by :func:`auv_domp.route.route_config` (frame, number of poses, finite, the parameter
rules of ``guidance.waypoints`` and ``vertical.depths``); a good one is flown from the
node's next step (mpc_node: between two control steps, the controller kept, nothing built;
observer_node: at the next odometry) and stays in force across later parameter changes; a bad
one is refused with the reason (log, diagnostics) and the route in force is kept.
``guidance.waypoints`` stays read-only: ``ros2 param get`` shows the params file's route, the
diagnostics the one flown (``route_source``, ``route_poses``).
"""

from __future__ import annotations

from typing import Any

from nav_msgs.msg import Path
import numpy as np

from auv_domp.config import Config, ConfigError
from auv_domp.route import route_config


class RouteInput:
    """The routes one node has received.

    Attributes
    ----------
    updates : routes taken; rejected : routes refused; last_rejection : the last reason.
    """

    def __init__(self) -> None:
        self.updates = self.rejected = 0
        self.last_rejection = ''
        self._reported = 0
        self._changes: dict[str, Any] | None = None  # the received route, as parameters

    def receive(self, msg: Path, config: Config) -> Config | None:
        """The configuration that flies the route of ``msg`` on top of ``config``, or None
        when it is refused (the reason in :attr:`last_rejection`)."""
        points = np.array([(p.pose.position.x, p.pose.position.y, p.pose.position.z)
                           for p in msg.poses], dtype=float).reshape(-1, 3)
        try:
            new = route_config(points, msg.header.frame_id, config)
        except ConfigError as err:
            self.rejected += 1
            self.last_rejection = str(err)
            return None
        self.updates += 1
        self._changes = {'guidance__waypoints': new.guidance.waypoints}
        if config.vertical.enabled:
            self._changes['vertical__depths'] = new.vertical.depths
        return new

    def apply(self, config: Config) -> tuple[Config, str]:
        """``config`` (a parameter change) with the received route in force, and '' or the
        reason the route no longer fits it (it is then dropped for the params file's)."""
        if self._changes is None:
            return config, ''
        try:
            return config.replace(**self._changes), ''
        except ConfigError as err:
            self._changes = None
            return config, f'the received route does not fit the new parameters ({err})'

    def refused_since_report(self) -> str:
        """The last refusal's reason if one came since the last call, else ''."""
        fresh = self.rejected > self._reported
        self._reported = self.rejected
        return self.last_rejection if fresh else ''

    def values(self, config: Config) -> dict[str, Any]:
        """Diagnostics key/values of the route in force and the routes received."""
        waypoints = config.guidance.waypoints
        return {'route_source': 'topic' if self._changes is not None else 'parameters',
                'route_poses': len(waypoints) // 2 if waypoints else 2,
                'route_updates': self.updates, 'rejected_routes': self.rejected,
                'last_route_rejection': self.last_rejection}
