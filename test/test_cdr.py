"""The CDR field readers of the bag analysis against mcap-ros2-support's full decoder: random
frame ids (every string length, so every alignment), values and joint lists, in both byte
orders, and every message of a recorded run."""

from __future__ import annotations

from io import BytesIO
import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
from mcap_ros2._cdr import CdrWriter, EncapsulationKind
from mcap_ros2._dynamic import _for_each_msgdef, _write_complex_type, generate_dynamic
import pytest

from auv_domp.recording import cdr
from auv_domp.recording.definitions import full_text
from auv_domp.recording.reader import BagReader

SAMPLE = Path(__file__).resolve().parent.parent / 'bags' / 'samples' / 'paper_A_observer'

names = st.text(max_size=12)
floats = st.floats(allow_nan=False, width=64)
stamps = st.fixed_dictionaries({'sec': st.integers(-2 ** 31, 2 ** 31 - 1),
                                'nanosec': st.integers(0, 999_999_999)})


def header():
    return st.fixed_dictionaries({'stamp': stamps, 'frame_id': names})


def vector():
    return st.fixed_dictionaries({'x': floats, 'y': floats, 'z': floats})


def encode(type_name: str, message: dict, little_endian: bool) -> bytes:
    """A payload of ``message`` (nested dicts) in the given byte order."""
    msgdefs = {}
    _for_each_msgdef(type_name, full_text(type_name),
                     lambda name, short, msgdef: msgdefs.update({name: msgdef, short: msgdef}))
    output = BytesIO()
    writer = CdrWriter(output, EncapsulationKind.CDR_LE if little_endian
                       else EncapsulationKind.CDR_BE)
    msgdef = msgdefs[type_name]
    _write_complex_type(msgdef.msg_name, msgdef.fields, msgdefs, message, writer)
    return output.getvalue()


def decode(type_name: str, data: bytes):
    return generate_dynamic(type_name, full_text(type_name))[type_name](data)


def seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


odometries = st.fixed_dictionaries({
    'header': header(), 'child_frame_id': names,
    'pose': st.fixed_dictionaries({
        'pose': st.fixed_dictionaries({
            'position': vector(),
            'orientation': st.fixed_dictionaries({'x': floats, 'y': floats, 'z': floats,
                                                  'w': floats})}),
        'covariance': st.lists(floats, min_size=36, max_size=36)}),
    'twist': st.fixed_dictionaries({
        'twist': st.fixed_dictionaries({'linear': vector(), 'angular': vector()}),
        'covariance': st.lists(floats, min_size=36, max_size=36)})})


@settings(max_examples=60, deadline=None)
@given(odometries, st.booleans())
def test_odometry_fields_are_the_decoded_ones(message, little_endian):
    data = encode('nav_msgs/msg/Odometry', message, little_endian)
    full = decode('nav_msgs/msg/Odometry', data)
    p, q, tw = full.pose.pose.position, full.pose.pose.orientation, full.twist.twist
    assert cdr.odometry(data) == (seconds(full.header.stamp), p.x, p.y, p.z, q.x, q.y, q.z, q.w,
                                  tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x,
                                  tw.angular.y, tw.angular.z)


@settings(max_examples=40, deadline=None)
@given(header(), vector(), vector(), st.booleans(), st.booleans())
def test_wrench_and_twist_fields_are_the_decoded_ones(head, first, second, twist,
                                                      little_endian):
    type_name, parts = (('geometry_msgs/msg/TwistStamped', ('twist', 'linear', 'angular'))
                        if twist else
                        ('geometry_msgs/msg/WrenchStamped', ('wrench', 'force', 'torque')))
    data = encode(type_name, {'header': head, parts[0]: {parts[1]: first, parts[2]: second}},
                  little_endian)
    full = decode(type_name, data)
    body = getattr(full, parts[0])
    a, b = getattr(body, parts[1]), getattr(body, parts[2])
    assert cdr.vector_pair_stamped(data) == (seconds(full.header.stamp), a.x, a.y, a.z,
                                             b.x, b.y, b.z)


@settings(max_examples=40, deadline=None)
@given(header(), st.lists(names, max_size=4), st.lists(floats, max_size=4),
       st.lists(floats, max_size=3), st.booleans())
def test_joint_state_fields_are_the_decoded_ones(head, joints, positions, velocities,
                                                 little_endian):
    data = encode('sensor_msgs/msg/JointState',
                  {'header': head, 'name': joints, 'position': positions,
                   'velocity': velocities, 'effort': []}, little_endian)
    full = decode('sensor_msgs/msg/JointState', data)
    stamp, got_names, got_positions = cdr.joint_state(data)
    assert (stamp, got_names, list(got_positions)) == (seconds(full.header.stamp),
                                                       list(full.name), list(full.position))


def test_every_message_of_a_recorded_run_reads_as_decoded():
    reader = BagReader(SAMPLE)
    checked = 0
    for message in reader.messages():
        full = reader.decode(message)
        if message.type == 'nav_msgs/msg/Odometry':
            p, tw = full.pose.pose.position, full.twist.twist
            fields = cdr.odometry(message.data)
            assert fields[:4] == (seconds(full.header.stamp), p.x, p.y, p.z)
            assert fields[8:] == (tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x,
                                  tw.angular.y, tw.angular.z)
        elif message.type in ('geometry_msgs/msg/WrenchStamped',
                              'geometry_msgs/msg/TwistStamped'):
            body = getattr(full, 'wrench' if 'Wrench' in message.type else 'twist')
            a, b = ((body.force, body.torque) if 'Wrench' in message.type
                    else (body.linear, body.angular))
            assert cdr.vector_pair_stamped(message.data) == (
                seconds(full.header.stamp), a.x, a.y, a.z, b.x, b.y, b.z)
        else:
            continue
        checked += 1
    assert checked > 30_000


@pytest.mark.parametrize('reader', [cdr.odometry, cdr.vector_pair_stamped, cdr.joint_state])
def test_a_cut_payload_is_a_cdr_error(reader):
    full = encode('nav_msgs/msg/Odometry', {
        'header': {'stamp': {'sec': 1, 'nanosec': 2}, 'frame_id': 'odom'},
        'child_frame_id': 'base_link'}, True)
    for length in (3, 11, 20, 40):
        with pytest.raises(cdr.CdrError):
            reader(full[:length])
