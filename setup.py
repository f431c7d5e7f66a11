"""ament_python package auv_domp: DO-MPC cross-track guidance for underactuated AUVs."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'auv_domp'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    # The native control step's driver, compiled with the model's generated code at run time;
    # the Fast DDS profile of isolated runs (auv_domp/runtime/dds.py).
    package_data={f'{package_name}.control': ['sqp_step.c'],
                  f'{package_name}.runtime': ['fastdds_loopback.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        (os.path.join('share', package_name), ['package.xml']),
        (os.path.join('share', package_name, 'config'),
         sorted(glob('config/*.yaml') + glob('config/*.json') + glob('config/*.rviz'))),
        (os.path.join('share', package_name, 'launch'), sorted(glob('launch/*.launch.py'))),
    ],
    # The core runs on 3.11 to 3.13 (Jazzy's Ubuntu 24.04 ships 3.12); the ROS wheels of the
    # 'ros' extra exist for 3.11 only, where a ROS install brings its own rclpy.
    python_requires='>=3.11',
    # The core needs these everywhere. On a ROS 2 install rclpy and the messages come from the
    # distribution; from PyPI they are the 'ros' extra (the Jazzy meta-packages, pinned).
    install_requires=[
        'numpy>=1.26,<3',
        'scipy>=1.11,<2',
        'casadi>=3.6.5,<4',
        'pyyaml>=6,<7',
        'matplotlib>=3.8,<4',
        'tqdm>=4.66,<5',
        'quadprog>=0.1.11,<0.2',
        'mcap>=1.2,<2',
        'mcap-ros2-support>=0.5,<1',
        # Imported by the bag reader, which frames the chunks itself (mcap depends on both).
        'zstandard>=0.21,<1',
        'lz4>=4,<5',
    ],
    extras_require={
        'ros': [
            'ros-jazzy-rclpy==7.1.6',
            'ros-jazzy-common-interfaces==5.3.6',
            'ros-jazzy-rmw-fastrtps-cpp==8.4.3',
            # The live view (foxglove_node, auv-domp run --foxglove).
            'foxglove-sdk>=0.30,<0.31',
        ],
        # One BLAS thread per process (auv_domp/runtime/blas.py); rosdistro has no rule for
        # threadpoolctl, so a rosdep install goes without it unless pip brings it.
        'blas': [
            'threadpoolctl>=3.1,<4',
        ],
        'bench': [
            'do-mpc>=5,<6',
        ],
        # auv-domp sweep --scheduler: a Dask cluster through distributed's executor.
        'sweep': [
            'distributed>=2024.1',
        ],
        'test': [
            'threadpoolctl>=3.1,<4',
            'pytest>=8,<10',
            'pytest-xdist>=3.5,<4',
            'flake8>=7,<8',
            'hypothesis>=6.100,<7',
            'rosbags>=0.10,<1',
            'websockets>=13,<18',
            'colcon-core>=0.17,<1',
            'colcon-python-setup-py>=0.2.8,<1',
            'colcon-ros>=0.5,<1',
            'distributed>=2024.1',
        ],
    },
    zip_safe=True,
    maintainer='auv_domp developers',
    maintainer_email='auv-domp@example.org',
    description='Disturbance-observer-based nonlinear MPC for cross tracking of an '
                'underactuated AUV in sea currents.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'auv-domp = auv_domp.cli:main',
            'plant_node = auv_domp.ros.plant_node:main',
            'observer_node = auv_domp.ros.observer_node:main',
            'mpc_node = auv_domp.ros.mpc_node:main',
            'recorder_node = auv_domp.ros.recorder_node:main',
            'replay_node = auv_domp.ros.replay_node:main',
            'foxglove_node = auv_domp.ros.foxglove_node:main',
        ],
    },
)
