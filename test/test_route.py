"""Routes: leg switching rules, the current memory, stage targets across a corner, and a
route followed in closed loop with the MPC turning before the switch."""

import math

import numpy as np
import pytest

from auv_domp.geometry import Line
from auv_domp.control.guidance import Guidance
from auv_domp.config import Config, ConfigError
from auv_domp.route import CurrentMemory, LegTracker, Route, route_config
from auv_domp.simulator import simulate

L_ROUTE = [0.0, 0.0, 200.0, 0.0, 200.0, 200.0]
"""Two legs: east 200 m, then north 200 m (a 90 degree left turn)."""


def route(switch='progress', radius=10.0, points=L_ROUTE):
    return Route.from_config(Config().replace(guidance__waypoints=points,
                                              guidance__switch=switch,
                                              guidance__acceptance_radius=radius))


def test_without_waypoints_the_route_is_the_line():
    r = Route.from_config(Config().replace(line__start=[5.0, 1.0], line__end=[50.0, 1.0]))
    assert r.is_single_line and r.legs[0] == Line((5.0, 1.0), (50.0, 1.0))


def test_progress_rule_switches_at_the_acceptance_distance_before_the_end():
    tracker = LegTracker(route('progress', 10.0))
    assert not tracker.update(189.0, 30.0)   # 11 m left along the leg, 30 m off: stay
    assert tracker.update(190.5, 30.0)       # 9.5 m left: switch, however far off
    assert tracker.index == 1 and tracker.previous == 0 and tracker.switches == 1


def test_radius_rule_switches_inside_the_circle_or_past_the_end():
    tracker = LegTracker(route('radius', 10.0))
    assert not tracker.update(195.0, 30.0)   # 5 m before the end but 30 m off the waypoint
    assert tracker.update(193.0, 5.0)        # 8.6 m from the waypoint
    tracker = LegTracker(route('radius', 10.0))
    assert tracker.update(201.0, -40.0)      # missed the circle, but past the end


def test_the_last_leg_is_never_left_and_short_legs_are_skipped_at_once():
    points = [0.0, 0.0, 100.0, 0.0, 105.0, 0.0, 105.0, 100.0]
    tracker = LegTracker(route('progress', 10.0, points))
    assert tracker.update(99.0, 0.0)
    assert tracker.index == 2 and tracker.switches == 2   # the 5 m leg is done at once
    assert not tracker.update(105.0, 1000.0)
    assert tracker.index == 2


@pytest.mark.parametrize('points, message', [
    ([0.0, 0.0, 1.0], 'pairs'), ([0.0, 0.0], 'pairs'),
    ([0.0, 0.0, 10.0, 0.0, 10.0, 0.0], 'repeats')])
def test_bad_waypoints_are_refused_with_the_parameter_name(points, message):
    with pytest.raises(ConfigError, match=f'guidance.waypoints.*{message}'):
        Config().replace(guidance__waypoints=points)


def test_point_ahead_walks_around_the_corner_and_beyond_the_end():
    r = route()
    assert r.point_ahead(0, 190.0, 30.0) == pytest.approx((200.0, 20.0, 1))
    assert r.point_ahead(1, 190.0, 30.0) == pytest.approx((200.0, 220.0, 1))  # extended
    np.testing.assert_allclose(r.distance([100.0, 210.0, 250.0], [5.0, 100.0, 300.0]),
                               [5.0, 10.0, math.hypot(50.0, 100.0)])


def test_current_memory_carries_the_current_to_a_new_leg():
    east, west = Line((0.0, 0.0), (1.0, 0.0)), Line((1.0, 0.0), (0.0, 0.0))
    north = Line((0.0, 0.0), (0.0, 1.0))
    memory = CurrentMemory()
    memory.observe(east, 0.3)                     # 0.3 m/s towards the north
    assert memory.across(west) == pytest.approx(-0.3)
    assert memory.across(north) == pytest.approx(0.0)  # unseen component: zero at first
    memory.observe(north, 0.2)                    # 0.2 m/s across north-bound: towards west
    np.testing.assert_allclose(memory.c, [-0.2, 0.3])
    assert memory.across(east) == pytest.approx(0.3)
    # An estimate carried from the north-bound leg to the west-bound one.
    np.testing.assert_allclose(memory.carry([0.25, 0.01, 0.4, 0.0], north, west),
                               [-0.3, 0.01, 0.4, 0.0])
    np.testing.assert_allclose(memory.c, [-0.25, 0.3])


def test_stage_targets_follow_the_next_leg_in_this_legs_frame():
    config = Config().replace(guidance__waypoints=L_ROUTE, mpc__Np=10)
    guidance = Guidance(config)
    w = np.zeros(4)
    x_t, N_t = guidance.stage_targets(180.0, 0.0, w)   # 20 m before the corner, 2.5 m/stage
    before, after = x_t[:8], x_t[8:]
    np.testing.assert_allclose(before, 0.0, atol=1e-12)
    np.testing.assert_allclose(after[:, 1], math.pi / 2)       # heading of the next leg
    np.testing.assert_allclose(after[:, 0], [2.5, 5.0])        # its points, left of this leg
    np.testing.assert_allclose(N_t, 0.0)


@pytest.fixture(scope='module')
def turn_runs():
    base = Config().replace(guidance__waypoints=L_ROUTE, guidance__acceptance_radius=5.0,
                            plant__initial_pose=[0.0, 0.0, 0.0], plant__sway_force=0.0,
                            plant__current=[0.0, 0.0], mpc__Np=20, mpc__Nc=5,
                            sim__duration=200.0)
    return base, simulate(base)


def test_the_mpc_turns_before_the_switch_and_follows_the_next_leg(turn_runs):
    config, result = turn_runs
    first_switch = np.flatnonzero(result.leg == 1)[0]
    # Before the switch the vehicle has already turned towards the north-bound leg.
    assert result.x[first_switch - 1, 1] > 0.3
    assert result.pose[:first_switch, 0].max() < 200.0 + 5.0
    metrics = result.metrics()
    assert [leg['leg'] for leg in metrics['legs']] == [0, 1]
    assert abs(result.x[-1, 0]) < 0.5                       # on the second leg at the end
    assert metrics['route_deviation']['max'] < 35.0


def test_without_corner_prediction_the_turn_starts_only_at_the_switch(turn_runs):
    config, with_corner = turn_runs
    without = simulate(config.replace(guidance__predict_corners=False))
    first_switch = np.flatnonzero(without.leg == 1)[0]
    assert abs(without.x[first_switch - 1, 1]) < 0.05
    assert (without.metrics()['route_deviation']['rms']
            > 1.5 * with_corner.metrics()['route_deviation']['rms'])


def test_an_estimate_from_an_unknown_leg_is_taken_for_the_active_one():
    guidance = Guidance(Config().replace(guidance__waypoints=L_ROUTE))
    np.testing.assert_allclose(guidance.leg_disturbance([0.2, 0.0, 0.0, 0.0], 7),
                               [0.2, 0.0, 0.0, 0.0])


def test_a_route_received_at_run_time_is_checked_as_a_params_file_is():
    config = Config().replace(vertical__enabled=True, vertical__max_depth=40.0,
                              guidance__max_route_poses=4)
    flown = route_config([(0.0, 5.0, -10.0), (500.0, 5.0, -12.0)], 'odom', config)
    assert flown.guidance.waypoints == [0.0, 5.0, 500.0, 5.0]
    assert flown.vertical.depths == [10.0, 12.0]  # z up: depth is -z
    refused = {
        'map': ([(0.0, 0.0, -10.0), (1.0, 0.0, -10.0)], 'map'),
        'a route has 2 to 4 poses': ([(float(i), 0.0, -10.0) for i in range(5)], 'odom'),
        'pose 1 is not finite': ([(0.0, 0.0, -10.0), (1.0, 0.0, math.nan)], 'odom'),
        'outside the envelope': ([(0.0, 0.0, -10.0), (1.0, 0.0, -41.0)], 'odom'),
        'repeats waypoint 0': ([(0.0, 0.0, -10.0), (0.0, 0.0, -10.0)], 'odom'),
    }
    for reason, (points, frame) in refused.items():
        with pytest.raises(ConfigError, match=reason):
            route_config(points, frame, config)
    # Without the vertical plane z is not used: a planner's NaN depth is no reason to refuse.
    level = route_config([(0.0, 0.0, math.nan), (1.0, 0.0, math.nan)], 'odom', Config())
    assert level.guidance.waypoints == [0.0, 0.0, 1.0, 0.0] and level.vertical.depths == []
