"""Reference-line geometry: signs (REP-103), wrapping, world <-> path frame."""

import math

import numpy as np
import pytest

from auv_domp.geometry import Line, quaternion_from_yaw, wrap_angle, yaw_from_quaternion


def test_left_of_the_line_is_positive():
    line = Line((0.0, 0.0), (10.0, 0.0))
    assert line.cross_track(5.0, 2.0) == pytest.approx(2.0)
    assert line.cross_track(5.0, -2.0) == pytest.approx(-2.0)
    diagonal = Line((1.0, 1.0), (2.0, 2.0))
    assert diagonal.cross_track(0.0, 2.0) == pytest.approx(math.sqrt(2.0))


@pytest.mark.parametrize('angle', [0.0, 0.7, 2.5, -2.0])
def test_path_state_and_pose_round_trip(angle):
    line = Line((3.0, -4.0), (3.0 + math.cos(angle), -4.0 + math.sin(angle)))
    X, Y, yaw = line.pose_from_path(12.0, -3.0, 0.2)
    state = line.path_state(X, Y, yaw, 0.1, 0.01)
    np.testing.assert_allclose(state, [-3.0, 0.2, 0.1, 0.01], atol=1e-12)
    assert line.along_track(X, Y) == pytest.approx(12.0)


def test_normal_current_is_w1():
    line = Line((0.0, 0.0), (0.0, 5.0))  # towards north: left is west (-x)
    assert line.normal_current((-0.3, 1.0)) == pytest.approx(0.3)


def test_wrap_and_quaternions():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-0.1) == pytest.approx(-0.1)
    for yaw in (-3.0, -0.5, 0.0, 1.2, 3.1):
        assert yaw_from_quaternion(*quaternion_from_yaw(yaw)) == pytest.approx(yaw)
    x, y, z, w = quaternion_from_yaw(0.4)
    assert yaw_from_quaternion(2 * x, 2 * y, 2 * z, 2 * w) == pytest.approx(0.4)
