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


def test_both_horizons_change_at_once_in_one_atomic_request(graph):
    # Np = Nc = 10 to 20 each: Nc alone first is refused (Nc > Np, with how to do it), both
    # in one request (what ros2 param load sends) are checked together and taken.
    from rcl_interfaces.srv import SetParametersAtomically
    node, client, executor = graph
    refused = set_remote(client, executor, 'mpc.Nc', 20)
    assert not refused.successful and 'set_parameters_atomically' in refused.reason
    service = client.create_client(SetParametersAtomically,
                                   '/mpc_node/set_parameters_atomically')
    for _ in range(200):
        if service.service_is_ready():
            break
        executor.spin_once(timeout_sec=0.05)
    future = service.call_async(SetParametersAtomically.Request(parameters=[
        Parameter('mpc.Nc', value=20).to_parameter_msg(),
        Parameter('mpc.Np', value=20).to_parameter_msg()]))
    for _ in range(200):
        if future.done():
            break
        executor.spin_once(timeout_sec=0.05)
    result = future.result().result
    assert result.successful, result.reason
    assert (node.get_parameter('mpc.Np').value, node.get_parameter('mpc.Nc').value) == (20, 20)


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


def test_each_node_declares_only_its_groups_and_keeps_the_others_for_the_rules(tmp_path):
    from auv_domp.ros.observer_node import ObserverNode
    from auv_domp.ros.plant_node import PlantNode
    # Valid only together: a 7 Hz observer needs the plant step of this file, not the default.
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    observer:\n      rate: 7.0\n'
                      '    plant:\n      dt: 0.014285714285714285\n    mpc:\n      Np: 12\n')
    context = rclpy.context.Context()
    rclpy.init(args=['--ros-args', '--params-file', str(params)], context=context)
    try:
        declared = {}
        for cls in (MpcNode, ObserverNode, PlantNode):
            node = cls(context=context)
            declared[node.get_name()] = {name.split('.')[0] for name in node._parameters
                                         if '.' in name}
            assert node.config.plant.dt == pytest.approx(1 / 70)
            assert node.config.observer.rate == 7.0 and node.config.mpc.Np == 12
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert 'plant' not in declared['mpc_node'] and 'mpc' in declared['mpc_node']
    assert {'mpc', 'plant', 'ilos'}.isdisjoint(declared['observer_node'])
    assert {'mpc', 'safety'}.isdisjoint(declared['plant_node']) and 'plant' in declared[
        'plant_node']
