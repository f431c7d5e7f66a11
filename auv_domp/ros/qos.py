"""QoS profiles of the auv_domp topics, each with its reason.

- ``ODOMETRY_PUB``: reliable, keep last 10. REP-2003 asks sensor sources for system-default
  (reliable) QoS so that reliable and best-effort subscribers both connect; 10 samples cover a
  subscriber busy for half a second at 20 Hz.
- ``ODOMETRY_OBSERVER``: reliable, keep last 10. The observer integrates every sample; a lost
  sample is a longer update, so it asks for all of them.
- ``ODOMETRY_CONTROL``: sensor data (best effort, keep last 1). The controller only wants the
  freshest state; an old one is worse than none.
- ``COMMAND``: reliable, keep last 1. The rudder torque must arrive, and only the newest counts.
- ``ESTIMATE``: reliable, keep last 5. The controller pairs an estimate with the odometry of
  the same stamp, so a few stay queued.
- ``PATH``: reliable, keep last 1, for visualisation.
- ``CLOCK``: best effort, keep last 1, as rclpy's own ``/clock`` subscription.
- ``DIAGNOSTICS``: reliable, keep last 10, as diagnostic_updater publishes.
"""

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy


def _keep_last(depth: int, reliability: ReliabilityPolicy = ReliabilityPolicy.RELIABLE
               ) -> QoSProfile:
    return QoSProfile(depth=depth, reliability=reliability, history=HistoryPolicy.KEEP_LAST)


ODOMETRY_PUB = _keep_last(10)
ODOMETRY_OBSERVER = _keep_last(10)
ODOMETRY_CONTROL = _keep_last(1, ReliabilityPolicy.BEST_EFFORT)  # as qos_profile_sensor_data
COMMAND = _keep_last(1)
ESTIMATE = _keep_last(5)
PATH = _keep_last(1)
CLOCK = _keep_last(1, ReliabilityPolicy.BEST_EFFORT)
DIAGNOSTICS = _keep_last(10)
