"""Simulated closed loop: plant, observer and MPC, with the recorder and the live view on
request.

    ros2 launch auv_domp simulation.launch.py [params_file:=FILE] [namespace:=NS]
        [use_sim_time:=true|false] [bag:=DIR] [controller:=mpc|ilos|zigzag|prbs]
        [foxglove:=true|false] [autostart:=true|false]

The plant simulates on the wall clock and publishes /clock (``ros.speed`` times real time);
observer and MPC run on that clock with ``use_sim_time:=true`` (the default). One params file
serves all three nodes (docs/parameters.md); ``controller`` overrides
``guidance.controller`` of mpc_node. ``bag:=DIR`` records the loop's topics to a new rosbag2
MCAP directory; ``foxglove:=true`` serves them on ws://127.0.0.1:8765.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    use_sim_time = LaunchConfiguration('use_sim_time')
    bag = LaunchConfiguration('bag')
    controller = LaunchConfiguration('controller')
    foxglove = LaunchConfiguration('foxglove')
    autostart = LaunchConfiguration('autostart')

    arguments = [
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution([FindPackageShare('auv_domp'), 'config',
                                                'default.yaml']),
            description='params file of all nodes'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the nodes and their topics'),
        DeclareLaunchArgument('use_sim_time', default_value='true',
                              description='observer and MPC on the plant\'s /clock'),
        DeclareLaunchArgument('bag', default_value='',
                              description='record the loop to this new bag directory'),
        DeclareLaunchArgument('controller', default_value='mpc',
                              choices=['mpc', 'ilos', 'zigzag', 'prbs'],
                              description='guidance.controller of mpc_node'),
        DeclareLaunchArgument('foxglove', default_value='false', choices=['true', 'false'],
                              description='serve the topics live to Foxglove'),
        DeclareLaunchArgument('autostart', default_value='true', choices=['true', 'false'],
                              description='configure and activate observer and MPC at start '
                              '(false: a lifecycle manager does)'),
    ]
    sim_time = {'use_sim_time': use_sim_time, 'ros.autostart': autostart}
    nodes = [
        Node(package='auv_domp', executable='plant_node', name='plant_node',
             namespace=namespace, output='screen',
             parameters=[params_file, {'use_sim_time': False}]),
        Node(package='auv_domp', executable='observer_node', name='observer_node',
             namespace=namespace, output='screen', parameters=[params_file, sim_time]),
        Node(package='auv_domp', executable='mpc_node', name='mpc_node',
             namespace=namespace, output='screen',
             parameters=[params_file, sim_time, {'guidance.controller': controller}]),
        Node(package='auv_domp', executable='recorder_node', name='recorder_node',
             namespace=namespace, output='screen', arguments=['--output', bag],
             parameters=[sim_time],
             condition=IfCondition(PythonExpression(["'", bag, "' != ''"]))),
        Node(package='auv_domp', executable='foxglove_node', name='foxglove_node',
             namespace=namespace, output='screen', arguments=['--port', '8765'],
             condition=IfCondition(foxglove)),
    ]
    return LaunchDescription(arguments + nodes)
