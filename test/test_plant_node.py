"""plant_node's lockstep account, driven by calling its callbacks in order (one process, no
message exchange): a tick waits up to ros.command_wait ticks for the answer to the last
odometry, then goes on with the held command, and the diagnostics count those ticks."""

from diagnostic_msgs.msg import DiagnosticStatus
import pytest

from auv_domp.config import Config
from auv_domp.ros import conversions
from auv_domp.ros.plant_node import PlantNode

pytestmark = pytest.mark.ros

CONFIG = Config().replace(ros__start_paused=False, ros__command_wait=2)


@pytest.fixture
def plant(node_alone):
    node = node_alone(PlantNode, CONFIG)
    statuses = []
    node.diag_pub.publish = lambda msg: statuses.append(
        (msg.status[0].level, msg.status[0].message,
         {kv.key: kv.value for kv in msg.status[0].values}))
    return node, statuses


def answer(node):
    """The controller's command for the plant's last odometry."""
    node._on_torque(conversions.torque_command(1.0, node.sim_time, 'base_link'))


def test_ticks_that_go_on_without_an_answer_are_counted_and_reported(plant):
    node, statuses = plant
    answer(node)
    node._on_timer()                      # answered: the tick goes on
    assert (node.ticks, node.waits, node.unanswered) == (1, 0, 0)
    node._publish_diagnostics()
    assert statuses[-1][0] == DiagnosticStatus.OK and statuses[-1][2]['unanswered_ticks'] == '0'
    for _ in range(3):                    # no answer: waits twice, then goes on
        node._on_timer()
    assert (node.ticks, node.waits, node.unanswered) == (2, 2, 1)
    node._publish_diagnostics()
    level, message, values = statuses[-1]
    assert level == DiagnosticStatus.WARN
    assert message.startswith('1 ticks went on with the held command'), message
    assert (values['unanswered_ticks'], values['waited_ticks'], values['ticks'],
            values['command_wait']) == ('1', '2', '2', '2')
    answer(node)
    node._on_timer()                      # in step again: OK, the count kept
    node._publish_diagnostics()
    level, message, values = statuses[-1]
    assert (level, values['unanswered_ticks'], values['ticks']) == (DiagnosticStatus.OK, '1', '3')
