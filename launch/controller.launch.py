"""Observer and MPC for a vehicle stack: your navigation publishes the odometry, your
actuator takes the command.

    ros2 launch auv_domp controller.launch.py [params_file:=FILE] [namespace:=NS]
        [odom_topic:=odom] [command_topic:=rudder_torque] [fin_topic:=rudder_angle]
        [use_sim_time:=false] [autostart:=true]

The odometry (nav_msgs/Odometry: pose in odom, twist in base_link relative to the water) is
remapped from ``odom_topic``; the commands go to ``command_topic`` (geometry_msgs/
WrenchStamped, torque.z in N m) and ``fin_topic`` (sensor_msgs/JointState, joint ``rudder``,
rad). On a vehicle the nodes run on the wall clock (``use_sim_time:=false``, the default).
Both are managed (lifecycle) nodes: ``autostart:=false`` leaves them unconfigured for a
lifecycle manager (nav2's, or ``ros2 lifecycle set /mpc_node configure``, then ``activate``);
the MPC commands only while active, and a deactivation sends one zero command.
docs/ros.md 'On a vehicle stack'.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    odom_topic = LaunchConfiguration('odom_topic')
    command_topic = LaunchConfiguration('command_topic')
    fin_topic = LaunchConfiguration('fin_topic')
    use_sim_time = LaunchConfiguration('use_sim_time')
    autostart = LaunchConfiguration('autostart')

    arguments = [
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution([FindPackageShare('auv_domp'), 'config',
                                                'default.yaml']),
            description='params file of both nodes (your vehicle\'s: auv-domp identify)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the nodes and their topics'),
        DeclareLaunchArgument('odom_topic', default_value='odom',
                              description='the vehicle\'s odometry'),
        DeclareLaunchArgument('command_topic', default_value='rudder_torque',
                              description='rudder torque command'),
        DeclareLaunchArgument('fin_topic', default_value='rudder_angle',
                              description='rudder (fin) angle command'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='true only against a simulator publishing /clock'),
        DeclareLaunchArgument('autostart', default_value='true', choices=['true', 'false'],
                              description='configure and activate the managed nodes at start '
                              '(false: a lifecycle manager does)'),
    ]
    parameters = [params_file, {'use_sim_time': use_sim_time, 'ros.autostart': autostart}]
    odometry = ('odom', odom_topic)
    nodes = [
        Node(package='auv_domp', executable='observer_node', name='observer_node',
             namespace=namespace, output='screen', parameters=parameters,
             remappings=[odometry, ('rudder_torque', command_topic)]),
        Node(package='auv_domp', executable='mpc_node', name='mpc_node',
             namespace=namespace, output='screen', parameters=parameters,
             remappings=[odometry, ('rudder_torque', command_topic),
                         ('rudder_angle', fin_topic)]),
    ]
    return LaunchDescription(arguments + nodes)
