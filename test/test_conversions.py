"""Messages built by the ROS layer, without DDS: the odometry's covariance."""

import numpy as np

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
