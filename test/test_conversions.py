"""Messages built by the ROS layer, without DDS: the odometry's covariance, the vertical
plane's fields."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from auv_domp.config import Config

from auv_domp.ros import conversions


def test_odometry_covariance_comes_from_the_navigation_noise():
    pose, twist = conversions.covariances([0.2, 0.3, 0.01, 0.02, 0.004])
    msg = conversions.odometry([1.0, 2.0, 0.1, 0.05, 0.01], 2.5, 3.0, 'odom', 'base_link',
                               (pose, twist))
    P, T = np.reshape(msg.pose.covariance, (6, 6)), np.reshape(msg.twist.covariance, (6, 6))
    np.testing.assert_allclose(np.diag(P), [0.04, 0.09, 1e-6, 1e-6, 1e-6, 1e-4])
    np.testing.assert_allclose(np.diag(T), [1e-6, 4e-4, 1e-6, 1e-6, 1e-6, 1.6e-5])
    assert np.count_nonzero(P) == 6 and np.count_nonzero(T) == 6
    # Noise-free navigation still says how well it is known (a zero means 'unknown').
    pose, _ = conversions.covariances([0.0] * 5)
    assert min(v for v in pose if v) == conversions.COVARIANCE_FLOOR


def test_the_vertical_state_goes_through_odometry_in_rep103_axes():
    # Yaw 2.0 rad, pitch 0.3 rad nose down, 12 m deep (z = -12 up), heave 0.1, pitch rate 0.02.
    msg = conversions.odometry([1.0, 2.0, 2.0, 0.05, 0.01], 2.5, 3.0, 'odom', 'base_link',
                               vertical=[-12.0, 0.3, 0.1, 0.02])
    np.testing.assert_allclose(conversions.pose_twist(msg), [1.0, 2.0, 2.0, 0.05, 0.01])
    np.testing.assert_allclose(conversions.vertical_state(msg), [-12.0, 0.3, 0.1, 0.02])
    # Positive pitch puts the nose down: the body x axis has a negative world z component.
    q = msg.pose.pose.orientation
    x_z = 2.0 * (q.x * q.z - q.w * q.y)  # third row, first column of the rotation matrix
    assert x_z == pytest.approx(-math.sin(0.3))
    # Without the vertical plane the vehicle is level at z = 0, as before.
    level = conversions.odometry([1.0, 2.0, 2.0, 0.05, 0.01], 2.5, 3.0, 'odom', 'base_link')
    np.testing.assert_allclose(conversions.vertical_state(level), 0.0, atol=1e-15)


def test_the_stern_plane_command_and_moment_have_their_own_fields():
    wrench = conversions.torque_command(-3.0, 1.0, 'base_link', M=1.5)
    assert (wrench.wrench.torque.z, wrench.wrench.torque.y) == (-3.0, 1.5)
    stern = conversions.stern_command(0.12, 1.0, 'base_link')
    assert list(stern.name) == ['stern_plane'] and conversions.stern_angle(stern) == 0.12
    # Neither joint is taken for the other.
    assert conversions.fin_angle(stern) is None
    assert conversions.stern_angle(conversions.fin_command(0.2, 1.0, 'base_link')) is None


def test_the_gate_checks_the_vertical_motion_only_where_it_is_used():
    # The nodes pass the vertical motion only with vertical.enabled: a horizontal-only
    # controller takes odometry whose depth is unknown (NaN), as before.
    msg = conversions.odometry([0.0, 5.0, 0.0, 0.0, 0.0], 2.5, 100.0, 'odom', 'base_link')
    msg.pose.pose.position.z = math.nan
    clock = SimpleNamespace(now=lambda: SimpleNamespace(nanoseconds=int(200e9)))
    for enabled, reason in ((False, None), (True, 'non-finite value (NaN or Inf)')):
        config = Config().replace(vertical__enabled=enabled)
        assert conversions.gate_odometry(msg, conversions.odometry_gate(config), clock) == (
            reason, False)
