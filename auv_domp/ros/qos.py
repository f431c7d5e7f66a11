"""QoS profiles of the auv_domp topics, each with its reason.

Publishers keep 1000 samples (``PUBLISHER``): a reliable writer with a shorter keep-last
history overwrites samples that a slow reliable reader (the recorder, on 2 cores at x20) has
not acknowledged yet, and that reader silently loses them. 100 samples (5 s of sim time at
20 Hz, under a second of wall time at the loop's x5-x7) still lost one odometry sample of a
40 s run in the recorder when the machine was slow; 1000 keep several seconds of wall time.
Subscribers choose how much they keep:

- ``ODOMETRY_OBSERVER``: reliable, keep last 100. The observer integrates every sample (a
  lost one is a longer update and a missing estimate stamp), so it queues rather than skips
  when it falls behind.
- ``ODOMETRY_CONTROL``: best effort, keep last 50. The controller wants the freshest state,
  but with keep-last 1 a flood of junk on the topic overwrote the genuine samples before the
  node took them (docs/faults.md); 50 samples keep the genuine ones in the queue while the
  gate throws the junk away, and the node keeps up with the genuine rate, so nothing old
  piles up. A reliable publisher serves it.
- ``COMMAND``: reliable, keep last 1. The rudder torque must arrive, and only the newest counts.
- ``COMMAND_OBSERVER``: reliable, keep last 100, as ``ODOMETRY_OBSERVER``. The observer books
  each interval with the command stamped with its start, so it keeps them all, as deep as the
  odometry it books them for: with keep-last 1 a command that came while the node was busy
  was replaced by the next one before it was taken, and the interval was booked with the
  newer command (the vertical estimate 8.6e-4 off mpc_node's own); with 50, an observer
  whose executor was held while 60 samples came booked 11 of them so.
- ``ESTIMATE``: reliable, keep last 5. The controller pairs an estimate with the odometry of
  the same stamp, so a few stay queued.
- ``FEEDBACK``: reliable, keep last 100, as ``ODOMETRY_OBSERVER``: both observers book each
  interval with the fin angles ``joint_states`` reports at its end, so the reports queue as
  deep as the odometry. With keep-last 5 an observer that fell behind (starved under the
  suite's load in CI: 5 stern-plane fallbacks in a 40 s run) kept its odometry and lost the
  reports of the same ticks, and booked those intervals with the command (its executor held
  while 60 samples came: 56 of them).
- ``CLOCK``: best effort, keep last 1, as rclpy's own ``/clock`` subscription.
- ``DIAGNOSTICS``: reliable, keep last 10, as diagnostic_updater publishes.
- ``ROUTE``: reliable, keep last 1, volatile: a planner's route must arrive, only the newest
  counts, and a volatile reader matches a transient-local (latched) writer as well as a
  volatile one.

REP-2003 asks sensor sources for reliable (system default) QoS so that reliable and
best-effort subscribers both connect, which is why odometry is published reliable.
"""

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy


def _keep_last(depth: int, reliability: ReliabilityPolicy = ReliabilityPolicy.RELIABLE
               ) -> QoSProfile:
    return QoSProfile(depth=depth, reliability=reliability, history=HistoryPolicy.KEEP_LAST)


OBSERVER_QUEUE = 100
"""Samples an observer queues of each input it books an interval with, when it falls behind."""

PUBLISHER = _keep_last(1000)
ODOMETRY_OBSERVER = _keep_last(OBSERVER_QUEUE)
ODOMETRY_CONTROL = _keep_last(50, ReliabilityPolicy.BEST_EFFORT)
COMMAND = _keep_last(1)
COMMAND_OBSERVER = _keep_last(OBSERVER_QUEUE)
ESTIMATE = _keep_last(5)
FEEDBACK = _keep_last(OBSERVER_QUEUE)
CLOCK = _keep_last(1, ReliabilityPolicy.BEST_EFFORT)
DIAGNOSTICS = _keep_last(10)
ROUTE = _keep_last(1)
