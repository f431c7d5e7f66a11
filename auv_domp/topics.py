"""The loop's topics: their names (relative, as the nodes publish them, except the global
``/diagnostics`` and ``/clock``), their types, and which node of the loop takes which, so that
the nodes, the recorder, the live view and ``auv-domp run``'s readiness check share one
table."""

from __future__ import annotations

from typing import Any

ODOM = 'odom'
RUDDER_TORQUE = 'rudder_torque'
RUDDER_ANGLE = 'rudder_angle'
STERN_ANGLE = 'stern_angle'
ROUTE = 'route'
"""Routes sent at run time (nav_msgs/Path in ``ros.world_frame``; not in LOOP_TOPICS: a
mission planner publishes it, the loop does not)."""
JOINT_STATES = 'joint_states'
CURRENT = 'disturbance/current'
WRENCH = 'disturbance/wrench'
TRUTH_CURRENT = 'truth/disturbance/current'
TRUTH_WRENCH = 'truth/disturbance/wrench'
PREDICTED_PATH = 'mpc/predicted_path'
MARKERS = 'mpc/markers'
TRACKING = 'mpc/tracking'
VERTICAL = 'mpc/vertical'
FIN_COMMANDS = 'fin_commands'
"""The fin angle for a ros2_control forward command controller (``ros.fin_command_joints``;
not in LOOP_TOPICS: published only when asked for)."""
DIAGNOSTICS = '/diagnostics'
CLOCK = '/clock'

LOOP_TOPICS = {
    ODOM: 'nav_msgs/msg/Odometry',
    RUDDER_TORQUE: 'geometry_msgs/msg/WrenchStamped',
    RUDDER_ANGLE: 'sensor_msgs/msg/JointState',
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    CURRENT: 'geometry_msgs/msg/TwistStamped',
    WRENCH: 'geometry_msgs/msg/WrenchStamped',
    TRUTH_CURRENT: 'geometry_msgs/msg/TwistStamped',
    TRUTH_WRENCH: 'geometry_msgs/msg/WrenchStamped',
    PREDICTED_PATH: 'nav_msgs/msg/Path',
    MARKERS: 'visualization_msgs/msg/MarkerArray',
    TRACKING: 'std_msgs/msg/Float64MultiArray',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}
"""The loop's topics and their types, recorded and viewed by default."""

VERTICAL_TOPICS = {
    STERN_ANGLE: 'sensor_msgs/msg/JointState',
    VERTICAL: 'std_msgs/msg/Float64MultiArray',
}
"""The vertical plane's topics (``vertical.enabled``): published, recorded and viewed only
with it."""

KNOWN_TOPICS = {**LOOP_TOPICS, **VERTICAL_TOPICS}
"""Every topic the recorder and the live view know the type of."""


def loop_topics(config: Any) -> dict[str, str]:
    """The topics of the loop under ``config`` (a Config) and their types: LOOP_TOPICS, and
    VERTICAL_TOPICS with the vertical plane."""
    return {**LOOP_TOPICS, **(VERTICAL_TOPICS if config.vertical.enabled else {})}


def subscriptions(config: Any) -> dict[str, tuple[str, ...]]:
    """The topics each control-loop node subscribes to under ``config`` (a Config): the plant
    takes the torque or the fin angle (``plant.input``), the observer the fin feedback only
    with ``observer.input: feedback``."""
    plant_input = (RUDDER_ANGLE,) if config.plant.input == 'fin' else (RUDDER_TORQUE,)
    if config.plant.input == 'fin' and config.vertical.enabled:
        plant_input += (STERN_ANGLE,)
    feedback = (JOINT_STATES,) if config.observer.input == 'feedback' else ()
    return {
        'plant_node': plant_input,
        'observer_node': (RUDDER_TORQUE, ODOM, *feedback),
        'mpc_node': (CURRENT, WRENCH, ODOM),
    }


def recording_starts_after(config: Any) -> tuple[str, ...]:
    """The topics a recorder of the loop under ``config`` must have had a message on before the
    paused plant starts (``recorder_node --ready-after``): its odometry, the commands
    answering it, the torque and what the plant takes (the fin angles identify reads: one of
    t = 0 missing from the bag, the fit would differ from run to run), and the estimates they
    are planned with (a CI run's bag began at the third, 0.1 s, while the controller's plan
    at t = 0 was recorded)."""
    return tuple(dict.fromkeys((ODOM, RUDDER_TORQUE, *subscriptions(config)['plant_node'],
                                CURRENT, WRENCH)))


def expected_subscribers(config: Any, own: tuple[str, ...] = (),
                         listeners: int = 0) -> dict[str, int]:
    """How many subscribers each topic has once the loop is up: the nodes'
    (:func:`subscriptions`), ``own`` (the caller's), and ``listeners`` processes that take
    every topic of :func:`loop_topics` (a recorder, a live view)."""
    counts = {name: listeners for name in loop_topics(config)}
    for topics in (*subscriptions(config).values(), own):
        for name in topics:
            counts[name] = counts.get(name, 0) + 1
    return counts
