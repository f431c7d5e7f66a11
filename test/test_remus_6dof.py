"""benchmarks/remus_6dof.py's vehicle and figures: the signs its plant node relies on (the
package's fin signs are Prestero's) and the line ends it reports, without ROS; and, in one
rclpy process, that its plant waits for the recorder."""

import math

import numpy as np
import pytest


@pytest.fixture(scope='module')
def remus(benchmark_script):
    return benchmark_script('remus_6dof')


def fly(remus, rudder, stern, seconds):
    s = np.zeros(12)
    s[6] = 2.0
    thrust = -remus.X_UU * 4.0
    for _ in range(round(seconds / remus.DT)):
        s = remus.rk4(s, remus.DT, rudder, stern, thrust, np.zeros(3))
    return s


def test_a_positive_rudder_turns_to_port_and_a_positive_stern_plane_pitches_down(remus):
    turn = fly(remus, 0.1, 0.0, 5.0)
    assert turn[11] < -0.1  # NED yaw rate: to port, positive about the package's z up
    dive = fly(remus, 0.0, 0.1, 1.0)
    assert dive[4] < -0.05 and dive[10] < 0.0  # NED pitch: nose down (positive in REP-103)
    level = fly(remus, 0.0, 0.0, 1.0)
    assert level[6] == pytest.approx(2.0, abs=0.01)  # the thrust holds the speed


def test_the_quaternion_is_the_packages_of_its_euler_angles(remus):
    from auv_domp.geometry import (pitch_from_quaternion, quaternion_from_pitch_yaw,
                                   yaw_from_quaternion)
    q = remus.quaternion(0.0, 0.2, 0.7)
    assert q == pytest.approx(quaternion_from_pitch_yaw(0.2, 0.7))
    assert (pitch_from_quaternion(*q), yaw_from_quaternion(*q)) == pytest.approx((0.2, 0.7))
    assert math.isclose(sum(c * c for c in remus.quaternion(0.3, -0.2, 2.0)), 1.0)


def test_a_line_end_is_taken_before_the_switch(remus):
    # Along the x axis at 1 m/s, 0.2 m to the left and 0.1 m above 10 m, then the turn.
    t = np.arange(0.0, 600.0, 0.5)
    log = np.zeros((t.size, 13))
    log[:, 0], log[:, 1] = t, np.minimum(t, 500.0)
    log[:, 2], log[:, 3] = -0.2, 9.9  # NED: y right, z down
    rows = remus.line_end_errors(log, np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 150.0]]),
                                 np.array([10.0, 10.0, 10.0]), 50.0)
    assert rows == [{'leg': 0, 't': 450.0, 'e': pytest.approx(0.2),
                     'e_z': pytest.approx(0.1)}]


@pytest.mark.ros
def test_the_plant_waits_for_the_recorder_before_it_moves(remus):
    # A recorder that matched the odometry late missed a recording's first 29 s, and identify
    # fitted what was left: with a bag, the plant starts only once recorder_node/ready (as
    # mpc_node/ready) has said so, as auv-domp run --bag does.
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    context = rclpy.context.Context()
    rclpy.init(context=context)
    ready = {'mpc_node': True, 'recorder_node': False}
    nodes = []
    try:
        plant = remus.remus_plant(context, 10.0, 2.0, (0.0, 0.0), 10.0, (0.0, 0.0, 0.0),
                                  recorded=True)
        services = rclpy.create_node('services', context=context)
        nodes += [plant, services]
        for name in ready:
            services.create_service(
                Trigger, f'{name}/ready',
                lambda request, response, name=name: Trigger.Response(success=ready[name]))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(plant)
        executor.add_node(services)
        plant.answered = [0.0, 0.0]  # both commands of t = 0 received

        def spin(seconds):
            end = time.monotonic() + seconds
            while time.monotonic() < end and not plant.running:
                executor.spin_once(timeout_sec=0.01)
                plant.tick()

        spin(2.0)
        assert not plant.running and plant.t == 0.0
        ready['recorder_node'] = True
        spin(10.0)
        assert plant.running
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
