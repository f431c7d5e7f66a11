"""The loop's topics with their message types: what the recorder records and the live view
serves by default (names relative, as the nodes publish them)."""

LOOP_TOPICS = {
    'odom': 'nav_msgs/msg/Odometry',
    'rudder_torque': 'geometry_msgs/msg/WrenchStamped',
    'rudder_angle': 'sensor_msgs/msg/JointState',
    'joint_states': 'sensor_msgs/msg/JointState',
    'disturbance/current': 'geometry_msgs/msg/TwistStamped',
    'disturbance/wrench': 'geometry_msgs/msg/WrenchStamped',
    'truth/disturbance/current': 'geometry_msgs/msg/TwistStamped',
    'truth/disturbance/wrench': 'geometry_msgs/msg/WrenchStamped',
    'mpc/predicted_path': 'nav_msgs/msg/Path',
    'mpc/markers': 'visualization_msgs/msg/MarkerArray',
    'mpc/tracking': 'std_msgs/msg/Float64MultiArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
"""The loop's topics and their types, recorded and viewed by default."""
