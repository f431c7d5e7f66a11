# Vendored from ros/rosdistro at commit 8468e88ccd523427f9131e39d2af0938f1c298b2 (2026-08-22):
# the rules of rosdep/python.yaml for the keys package.xml uses (debian and ubuntu
# only), and which jazzy/distribution.yaml repository releases each ROS package it uses.
# test/test_rosdep.py checks package.xml and setup.py against them.
commit: 8468e88ccd523427f9131e39d2af0938f1c298b2
rules:
  python3-numpy:
    debian:
    - python3-numpy
    ubuntu:
    - python3-numpy
  python3-scipy:
    debian:
    - python3-scipy
    ubuntu:
    - python3-scipy
  python3-yaml:
    debian:
    - python3-yaml
    ubuntu:
    - python3-yaml
  python3-matplotlib:
    debian:
    - python3-matplotlib
    ubuntu:
    - python3-matplotlib
  python3-tqdm:
    debian:
    - python3-tqdm
    ubuntu:
      '*':
      - python3-tqdm
  quadprog-pip:
    debian:
      pip:
      - quadprog
    ubuntu:
      pip:
      - quadprog
  casadi-pip:
    debian:
      pip:
        packages:
        - casadi
    ubuntu:
      pip:
        packages:
        - casadi
  mcap-ros2-support:
    debian:
      pip:
        packages:
        - mcap-ros2-support
    ubuntu:
      pip:
        packages:
        - mcap-ros2-support
  python3-pytest:
    debian:
    - python3-pytest
    ubuntu:
    - python3-pytest
  python3-hypothesis:
    debian:
    - python3-hypothesis
    ubuntu:
    - python3-hypothesis
  python3-rosbags-pip:
    debian:
      pip:
        packages:
        - rosbags
    ubuntu:
      pip:
        packages:
        - rosbags
  python3-websockets:
    debian:
    - python3-websockets
    ubuntu:
    - python3-websockets
jazzy_packages:
  builtin_interfaces: rcl_interfaces
  diagnostic_msgs: common_interfaces
  geometry_msgs: common_interfaces
  launch: launch
  launch_ros: launch_ros
  lifecycle_msgs: rcl_interfaces
  nav_msgs: common_interfaces
  rcl_interfaces: rcl_interfaces
  rclpy: rclpy
  rosgraph_msgs: rcl_interfaces
  sensor_msgs: common_interfaces
  std_msgs: common_interfaces
  std_srvs: common_interfaces
  visualization_msgs: common_interfaces
