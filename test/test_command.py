"""The last guard of every command (core, no ROS): N_max(u) of the speed of the moment, the
fin rate, a NaN, and a planned command that passes unchanged."""

import math

import pytest

from auv_domp.config import Config
from auv_domp.control.command import CommandLimiter
from auv_domp.estimation.speed_filter import SurgeSpeed

VEHICLE = Config().vehicle


def test_a_command_is_limited_at_the_speed_it_is_sent_at():
    limiter = CommandLimiter(VEHICLE)
    fast = limiter.limit(-VEHICLE.N_max, 2.5, 0.0)
    assert fast.N == -VEHICLE.N_max and not fast.limited
    held = limiter.limit(-VEHICLE.N_max, 0.5, 0.5)  # the same torque held at 0.5 m/s
    assert held.N == pytest.approx(-0.40252, abs=1e-5) and held.N_max == held.N * -1
    assert held.limited and held.delta == pytest.approx(-VEHICLE.delta_max)
    assert limiter.limit(math.nan, 2.5, 1.0).N == 0.0 and limiter.limited == 2


def test_torque_limit_binds_before_the_fin():
    vehicle = Config().replace(vehicle__torque_limit=4.0).vehicle
    command = CommandLimiter(vehicle).limit(9.0, 2.5, 0.0)
    assert command.N == 4.0 and command.N_max == 4.0
    assert command.delta == pytest.approx(4.0 / (vehicle.rudder_gain * 2.5 ** 2))


def test_the_fin_set_point_moves_at_most_rate_times_the_time_since_it_changed():
    limiter = CommandLimiter(VEHICLE, fin_rate_limit=0.05)
    k = VEHICLE.rudder_gain * 2.5 ** 2  # N m per rad at 2.5 m/s
    assert limiter.limit(0.0, 2.5, 0.0).N == 0.0
    step = limiter.limit(10.0, 2.5, 1.0)  # asks for 0.163 rad after 1 s: 0.05 allowed
    assert step.delta == pytest.approx(0.05) and step.N == pytest.approx(0.05 * k)
    assert limiter.limit(step.N, 2.5, 1.05).N == pytest.approx(step.N)  # a hold moves nothing
    planned = limiter.limit(step.N + 0.05 * k, 2.5, 2.0)  # within the bound: unchanged
    assert not planned.limited and planned.delta == pytest.approx(0.1)
    back = limiter.limit(0.0, 2.5, 2.5)  # the stale zero ramps towards zero
    assert back.delta == pytest.approx(0.075) and back.limited


def test_a_rebuilt_limiter_goes_on_from_the_fin_set_point():
    old = CommandLimiter(VEHICLE, fin_rate_limit=0.05)
    old.limit(0.0, 2.5, 0.0)
    new = CommandLimiter(VEHICLE, fin_rate_limit=0.05)
    new.continue_from(old)
    assert new.limit(10.0, 2.5, 1.0).delta == pytest.approx(0.05)


def test_a_rebuilt_speed_filter_keeps_the_filtered_speed_not_an_outlier():
    config = Config()
    speed = SurgeSpeed(config)
    for _ in range(50):
        speed.update(2.5, 0.05)
    speed.update(9.9, 0.05)  # one outlier: filtered (1 s), the speed rises a little
    assert speed.value < 3.0
    rebuilt = SurgeSpeed(config)
    rebuilt.continue_from(speed)
    assert rebuilt.value == speed.value and rebuilt.measured == 9.9
