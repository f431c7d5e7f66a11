"""The odometry gate: plausibility, stamps ahead of the clock, jumps, restarted sources."""

import math

import pytest

from auv_domp.config import Config, ConfigError
from auv_domp.estimation.gate import check_odometry, GateLimits, OdometryGate, OdometryLimits
from auv_domp.geometry import quaternion_from_yaw

LIMITS = GateLimits(confirm=5, confirm_time=0.5)


def sample(k, x0=0.0, y=5.0, stamp0=100.0, yaw=0.0, dt=0.05):
    """Sample k of a vehicle going straight along x at 2.5 m/s."""
    t = stamp0 + k * dt
    return (t, 'odom', 'base_link', (x0 + 2.5 * k * dt, y), quaternion_from_yaw(yaw), 2.5,
            0.0, 0.0)


def feed(gate, samples, now=1e9, arrival0=0.0, period=0.05):
    return [gate.check(*s, now=now, arrival=arrival0 + i * period)
            for i, s in enumerate(samples)]


def test_a_steady_track_passes_and_a_jump_does_not():
    gate = OdometryGate('odom', 'base_link', LIMITS)
    assert all(r == (None, False) for r in feed(gate, [sample(k) for k in range(20)]))
    jumped = list(sample(20))
    jumped[3] = (jumped[3][0] + 50.0, jumped[3][1])
    reason, _ = gate.check(*jumped, now=1e9, arrival=1.0)
    assert 'position jump of 50.0 m' in reason
    turned = list(sample(20))
    turned[4] = quaternion_from_yaw(1.5)
    assert 'heading jump' in gate.check(*turned, now=1e9, arrival=1.0)[0]
    assert gate.check(*sample(20), now=1e9, arrival=1.0) == (None, False)
    assert gate.rejected == 2


def test_a_stamp_ahead_of_the_clock_never_becomes_the_reference():
    gate = OdometryGate('odom', 'base_link', LIMITS)
    feed(gate, [sample(k) for k in range(5)], now=100.3)
    future = list(sample(5))
    future[0] += 1000.0
    assert 'ahead of the clock' in gate.check(*future, now=100.3, arrival=0.3)[0]
    assert gate.check(*sample(6), now=100.35, arrival=0.35) == (None, False)


def test_interleaved_junk_never_takes_over():
    # A consistent, monotonic junk source at 1 kHz between the genuine 20 Hz samples.
    gate = OdometryGate('odom', 'base_link', LIMITS)
    arrival = 0.0
    for k in range(100):
        assert gate.check(*sample(k), now=1e9, arrival=arrival) == (None, False)
        for j in range(50):
            junk = sample(k * 50 + j, x0=5000.0, stamp0=200.0, dt=0.001)
            reason, restarted = gate.check(*junk, now=1e9, arrival=arrival + 0.001 * j)
            assert reason is not None and not restarted
        arrival += 0.05
    assert gate.restarts == 0


def test_repeated_junk_stamps_never_confirm():
    gate = OdometryGate('odom', 'base_link', LIMITS)
    feed(gate, [sample(k) for k in range(5)])
    junk = sample(0, x0=1e5, stamp0=0.0)
    assert all(gate.check(*junk, now=1e9, arrival=1.0 + 0.01 * i)[0] for i in range(200))
    assert gate.restarts == 0


def test_a_restarted_source_is_followed_after_the_confirmation():
    gate = OdometryGate('odom', 'base_link', LIMITS)
    feed(gate, [sample(k) for k in range(20)])
    # The source comes back with its clock at zero, 300 m away (a new simulation).
    results = feed(gate, [sample(k, x0=300.0, stamp0=0.0) for k in range(12)], arrival0=5.0)
    accepted = [i for i, (reason, _) in enumerate(results) if reason is None]
    assert results[accepted[0]][1] and gate.restarts == 1
    # Five consistent samples and half a second of them: the eleventh sample, then all.
    assert accepted == list(range(10, 12))
    assert math.isclose(gate.stamp, sample(11, stamp0=0.0)[0])


def test_a_far_future_stamp_fails_the_track_without_a_clock():
    gate = OdometryGate('odom', 'base_link', LIMITS)
    feed(gate, [sample(k) for k in range(5)], now=None)
    future = list(sample(5))
    future[0] += 1000.0
    assert 'position jump' in gate.check(*future, now=None, arrival=0.3)[0]


def with_surge(s, u):
    s = list(s)
    s[5] = u
    return tuple(s)


def test_a_surge_speed_the_track_does_not_show_is_refused():
    # The probe: odometry claiming 9.9 m/s while the positions advance at 2.5.
    gate = OdometryGate('odom', 'base_link', LIMITS)
    assert all(r == (None, False) for r in feed(gate, [sample(k) for k in range(40)]))
    reason, _ = gate.check(*with_surge(sample(40), 9.9), now=1e9, arrival=2.0)
    assert 'surge speed 9.9 m/s while the track advances at 2.5 m/s' in reason
    # Within the margin (a current along the heading, a speed change): accepted.
    assert gate.check(*with_surge(sample(41), 1.0), now=1e9, arrival=2.05) == (None, False)
    assert gate.rejected == 1


def test_the_surge_check_waits_for_a_track_of_a_second():
    gate = OdometryGate('odom', 'base_link', LIMITS)
    results = feed(gate, [with_surge(sample(k), 9.0) for k in range(10)])
    assert all(r == (None, False) for r in results)  # 0.45 s: too short to judge
    assert gate.check(*with_surge(sample(30), 9.0), now=1e9, arrival=1.5)[0] is not None


def test_max_speed_comes_from_the_parameters():
    assert 'speed out of range' in check_odometry(
        0.0, None, 'odom', 'base_link', (0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 6.0, 0.0, 0.0,
        'odom', 'base_link', OdometryLimits(max_surge=Config().safety.max_speed))
    with pytest.raises(ConfigError, match='safety.max_speed = 2 m/s is below'):
        Config().replace(safety__max_speed=2.0)


def test_the_vertical_motion_is_checked_like_the_horizontal():
    # A pitching vehicle (a descent) continues its track; its height, heave and pitch rate
    # are refused when not finite or out of range.
    from auv_domp.geometry import quaternion_from_pitch_yaw
    gate = OdometryGate('odom', 'base_link', LIMITS, vertical=True)
    level = [sample(k, yaw=1.0) for k in range(10)]
    pitched = [(*s[:4], quaternion_from_pitch_yaw(0.3, 1.0), *s[5:]) for s in
               (sample(k, yaw=1.0) for k in range(10, 20))]
    assert all(r == (None, False) for r in feed(gate, level + pitched))
    checks = [gate.check(*sample(20 + k, yaw=1.0), now=1e9, arrival=2.0 + 0.05 * k,
                         vertical=v)
              for k, v in enumerate([(-10.0, 0.1, 0.02), (math.nan, 0.0, 0.0),
                                     (-10.0, 9.0, 0.0), (-10.0, 0.0, 4.0)])]
    assert checks[0] == (None, False)
    assert checks[1][0] == 'non-finite value (NaN or Inf)'
    assert checks[2][0].startswith('vertical motion out of range')
    assert checks[3][0].startswith('vertical motion out of range')
