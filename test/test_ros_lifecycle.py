"""mpc_node as a managed node (real process, real DDS): with ros.autostart false it waits
unconfigured; configure builds it without commanding; only the active state commands;
deactivate sends one zero command, then silence; a later activation commands again; cleanup
takes it back to unconfigured. Commands are counted in every state."""

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
import pytest

from test_ros_faults import Harness, odometry, start_mpc, stop

pytestmark = pytest.mark.ros


@pytest.fixture
def manager():
    """A test node in the role of a lifecycle manager, counting the commands."""
    harness = Harness()
    yield harness
    harness.close()


def call(harness, service_type, name, request, timeout=30.0):
    client = harness.node.create_client(service_type, name)
    try:
        harness.spin_until(client.service_is_ready, timeout, f'{name} to be offered')
        future = client.call_async(request)
        harness.spin_until(future.done, timeout, f'{name} to answer')
        return future.result()
    finally:
        harness.node.destroy_client(client)


def transition(harness, transition_id):
    request = ChangeState.Request()
    request.transition.id = transition_id
    assert call(harness, ChangeState, '/mpc_node/change_state', request).success


def test_commands_only_in_the_active_state(manager, dds_env):
    harness = manager
    proc = start_mpc(dds_env, 'ros.autostart:=false', 'observer.enabled:=false')
    k = 0

    def publish(count, answered=False):
        # answered: wait for the command answering the last sample (one that comes after
        # the publishing, under load, would be counted with the next phase's).
        nonlocal k
        harness.publish([odometry(i) for i in range(k + 1, k + count + 1)])
        k += count
        if answered:
            last = 0.05 * k - 1e-6
            harness.spin_until(lambda: harness.torque_stamps
                               and max(harness.torque_stamps) >= last, 10,
                               'the command answering the last sample')
        return len(harness.torques)

    try:
        assert harness.state() == 'unconfigured'
        assert publish(20) == 0  # nobody is subscribed yet: nothing to command from
        transition(harness, Transition.TRANSITION_CONFIGURE)
        assert harness.state() == 'inactive'
        harness.spin_until(lambda: harness.matched >= 1, 30, 'the configured node to subscribe')
        assert publish(20) == 0  # configured, taking odometry, silent
        transition(harness, Transition.TRANSITION_ACTIVATE)
        active = publish(20, answered=True)
        assert active >= 15  # one per odometry sample (held between steps)
        transition(harness, Transition.TRANSITION_DEACTIVATE)
        harness.spin_until(lambda: len(harness.torques) > active, 5, 'the zero command')
        assert harness.torques[active:] == [0.0]
        assert publish(20) == active + 1  # then silence
        transition(harness, Transition.TRANSITION_ACTIVATE)
        again = publish(20, answered=True)
        assert again >= active + 1 + 15 and any(n != 0.0 for n in harness.torques[active + 1:])
        transition(harness, Transition.TRANSITION_DEACTIVATE)
        transition(harness, Transition.TRANSITION_CLEANUP)
        assert harness.state() == 'unconfigured'
        count = publish(20)
        assert count == again + 1
        harness.spin_until(lambda: harness.statuses and 'unconfigured' in
                           harness.statuses[-1][1], 5, 'the unconfigured status')
    finally:
        stop(proc)


def test_the_fin_angle_for_a_ros2_control_forward_command_controller(manager, dds_env):
    # ros.fin_command_joints: fin_commands carries the fin angle of rudder_angle once for each
    # joint of the controller, in its order, with every command.
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from test_ros_faults import RELIABLE
    harness = manager
    forward, joint = [], []
    harness.node.create_subscription(Float64MultiArray, 'fin_commands',
                                     lambda m: forward.append(m), RELIABLE)
    harness.node.create_subscription(JointState, 'rudder_angle',
                                     lambda m: joint.append(m.position[0]), RELIABLE)
    proc = start_mpc(dds_env, 'observer.enabled:=false',
                     'ros.fin_command_joints:=rudder_upper,rudder_lower')
    try:
        harness.wait_for_node()
        harness.publish([odometry(i) for i in range(1, 21)])
        harness.spin_until(lambda: len(forward) >= 15 and len(joint) >= len(forward), 10,
                           'the forward commands')
    finally:
        stop(proc)
    assert forward[0].layout.dim[0].label == 'rudder_upper,rudder_lower'
    assert all(len(m.data) == 2 and m.data[0] == m.data[1] for m in forward)
    assert [m.data[0] for m in forward] == joint[:len(forward)]
    assert any(m.data[0] != 0.0 for m in forward)


def test_a_failed_configure_goes_through_error_processing_with_its_reason(monkeypatch):
    # In-process: the controller cannot be built; the transition ends unconfigured, the
    # reason in last_error and the diagnostics' ERROR, and a later configure can succeed.
    import rclpy
    from lifecycle_msgs.msg import State
    from rclpy.lifecycle import TransitionCallbackReturn
    from auv_domp.config import Config
    from auv_domp.control.health import controller_status, ERROR
    from auv_domp.ros import mpc_node
    from auv_domp.ros.parameters import overrides

    def broken(config):
        raise RuntimeError('no solver today')

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = None
    try:
        node = mpc_node.MpcNode(context=context, parameter_overrides=overrides(
            Config().replace(ros__autostart=False)))
        real = mpc_node.Guidance
        monkeypatch.setattr(mpc_node, 'Guidance', broken)
        assert node.trigger_configure() == TransitionCallbackReturn.ERROR
        assert node._state_machine.current_state[0] == State.PRIMARY_STATE_UNCONFIGURED
        assert node.last_error == 'building the controller failed: no solver today'
        assert controller_status(
            lifecycle=node.lifecycle_state, error=node.last_error, odom_stale=False,
            stale_command='zero', health=None, step_status=None, fallback=False,
            infeasible=None, estimate_stale=False, estimate_fallback='nominal', clamped=False,
            rejection=None)[0] == ERROR
        monkeypatch.setattr(mpc_node, 'Guidance', real)
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert node.lifecycle_state == 'inactive' and node.last_error == ''
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
