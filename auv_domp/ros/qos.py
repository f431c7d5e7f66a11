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
"""

from rclpy.qos import (HistoryPolicy, QoSProfile, qos_profile_sensor_data, ReliabilityPolicy)

ODOMETRY_PUB = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST)
ODOMETRY_OBSERVER = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                               history=HistoryPolicy.KEEP_LAST)
ODOMETRY_CONTROL = QoSProfile(depth=1, reliability=qos_profile_sensor_data.reliability,
                              history=HistoryPolicy.KEEP_LAST)
COMMAND = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST)
ESTIMATE = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST)
PATH = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                  history=HistoryPolicy.KEEP_LAST)
CLOCK = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                   history=HistoryPolicy.KEEP_LAST)
DIAGNOSTICS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
