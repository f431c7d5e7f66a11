"""Runtime parameter changes through the parameter services, validated as a whole."""

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from auv_domp.ros.mpc_node import MpcNode

pytestmark = pytest.mark.ros


@pytest.fixture
def graph():
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = MpcNode(context=context)
    client = Node('param_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(client)
    yield node, client, executor
    executor.shutdown()
    node.destroy_node()
    client.destroy_node()
    rclpy.try_shutdown(context=context)


def set_remote(client, executor, name, value):
    from rcl_interfaces.srv import SetParameters
    service = client.create_client(SetParameters, '/mpc_node/set_parameters')
    for _ in range(200):
        if service.service_is_ready():
            break
        executor.spin_once(timeout_sec=0.05)
    assert service.service_is_ready()
    future = service.call_async(SetParameters.Request(
        parameters=[Parameter(name, value=value).to_parameter_msg()]))
    for _ in range(200):
        if future.done():
            break
        executor.spin_once(timeout_sec=0.05)
    return future.result().results[0]


def test_invalid_runtime_change_is_refused_and_old_value_kept(graph):
    node, client, executor = graph
    result = set_remote(client, executor, 'mpc.Nc', 50)
    assert not result.successful
    assert 'mpc.Nc = 50 must be <= mpc.Np = 10' in result.reason
    assert node.get_parameter('mpc.Nc').value == 10
    result = set_remote(client, executor, 'mpc.Ts', 0.5)
    assert not result.successful and 'read-only' in result.reason.lower()


def test_valid_runtime_change_rebuilds_the_solver_between_steps(graph):
    node, client, executor = graph
    result = set_remote(client, executor, 'mpc.Np', 20)
    assert result.successful, result.reason
    # Built beside the running controller, which stays in charge until the next step.
    assert node.guidance.mpc.params.Np == 10
    for _ in range(1200):
        if node._built is not None:
            break
        executor.spin_once(timeout_sec=0.05)
    assert node._built is not None and node._built[0].mpc.Np == 20
    assert node.guidance.mpc.params.Np == 10
    node._take_over()
    assert node.guidance.mpc.params.Np == 20 and node.config.mpc.Np == 20
