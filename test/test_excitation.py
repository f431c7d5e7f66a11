"""Excitation manoeuvres for identification: zig-zag and PRBS (core, no ROS)."""

import numpy as np
import pytest

from auv_domp.control.excitation import Excitation
from auv_domp.identification import MIN_YAW_RATE_STD
from auv_domp.config import Config
from auv_domp.simulator import simulate

CONFIG = Config()


def test_zigzag_reverses_the_rudder_at_the_heading_switch():
    p = CONFIG.excitation
    zigzag = Excitation(p, 'zigzag', CONFIG.vehicle, 0.2)
    assert zigzag.fin_angle([0.0, 0.0, 0.0, 0.0]) == pytest.approx(p.amplitude)
    assert zigzag.fin_angle([0.0, p.heading_switch - 0.01, 0.0, 0.0]) > 0  # still turning
    assert zigzag.fin_angle([0.0, p.heading_switch, 0.0, 0.0]) == pytest.approx(-p.amplitude)
    assert zigzag.fin_angle([0.0, 0.0, 0.0, 0.0]) < 0  # held until the other switch
    assert zigzag.fin_angle([0.0, -p.heading_switch, 0.0, 0.0]) > 0
    assert zigzag.reversals == 2


def test_base_heading_points_back_at_the_corridor_edge():
    p = CONFIG.excitation
    zigzag = Excitation(p, 'zigzag', CONFIG.vehicle, 0.2)
    assert zigzag.base_heading(0.0) == 0.0
    assert zigzag.base_heading(-p.corridor) == pytest.approx(p.heading_switch)
    assert zigzag.base_heading(3 * p.corridor) == pytest.approx(-2 * p.heading_switch)


def test_torque_gives_the_fin_angle_back_and_stays_within_the_limit():
    vehicle = CONFIG.replace(excitation__amplitude=1.0).vehicle
    zigzag = Excitation(CONFIG.replace(excitation__amplitude=1.0).excitation, 'zigzag',
                        vehicle, 0.2)
    N = zigzag.step([0.0, 0.0, 0.0, 0.0], 2.0)
    assert N == pytest.approx(vehicle.n_max_at(2.0))  # amplitude clipped to delta_max
    assert vehicle.fin_angle(N, 2.0) == pytest.approx(vehicle.delta_max)


def test_prbs_levels_and_band():
    p = CONFIG.replace(excitation__prbs_period=0.2).excitation
    prbs = Excitation(p, 'prbs', CONFIG.vehicle, 0.2)
    angles = np.array([prbs.fin_angle([0.0, 0.0, 0.0, 0.0]) for _ in range(400)])
    assert prbs.reversals > 100
    levels = np.abs(angles) / p.amplitude
    assert levels.min() >= 0.25 - 1e-12 and levels.max() <= 1.0 + 1e-12
    assert np.unique(np.round(levels, 6)).size > 20  # multi-level
    # Outside the band it is forced back, whatever the random sequence says.
    assert all(prbs.fin_angle([0.0, p.heading_switch + 0.1, 0.0, 0.0]) < 0 for _ in range(20))


@pytest.mark.parametrize('kind', ['zigzag', 'prbs'])
def test_manoeuvres_stay_in_the_corridor_in_a_half_metre_current(kind):
    config = CONFIG.replace(guidance__controller=kind, mpc__Ts=0.2, plant__current=[0.0, 0.5],
                            plant__sway_force=0.0, plant__initial_pose=[0.0, 0.0, 0.0],
                            sim__duration=300.0, vehicle__u=2.0,
                            excitation__amplitude=0.25)
    run = simulate(config)
    corridor = config.excitation.corridor
    assert np.max(np.abs(run.x[:, 0])) < 1.5 * corridor
    assert np.max(np.abs(run.delta)) <= config.vehicle.delta_max + 1e-12
    assert np.std(run.x[:, 3]) > MIN_YAW_RATE_STD  # it turned enough to identify


@pytest.mark.parametrize('kind', ['zigzag', 'prbs'])
def test_the_fin_moves_no_faster_than_the_rate_limit(kind):
    # 0.05 rad/s at 0.2 s periods: 0.01 rad per period (the PRBS moved 0.397 rad in one, the
    # zig-zag 0.5, before the limit applied to them).
    params = CONFIG.replace(excitation__amplitude=0.25, excitation__prbs_period=0.2).excitation
    free = Excitation(params, kind, CONFIG.vehicle, 0.2)
    bounded = Excitation(params, kind, CONFIG.vehicle, 0.2, fin_rate_limit=0.05)
    states = [[0.0, psi, 0.0, 0.0] for psi in np.linspace(-0.5, 0.5, 200)]
    unlimited = np.diff([0.0] + [free.fin_angle(x) for x in states])
    limited = np.diff([0.0] + [bounded.fin_angle(x) for x in states])
    assert np.max(np.abs(unlimited)) > 0.3
    assert np.max(np.abs(limited)) <= 0.01 + 1e-12
    assert np.max(np.abs(limited)) == pytest.approx(0.01)
