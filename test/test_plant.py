"""The world-frame plant: free motion, current drift, the applied torque's sign."""

import numpy as np
import pytest

from auv_domp.geometry import Line
from auv_domp.params import Config
from auv_domp.plant import lumped_disturbance, Plant

CALM = Config().replace(plant__current=[0.0, 0.0], plant__sway_force=0.0,
                        plant__initial_pose=[0.0, 0.0, 0.0])


def test_straight_run_without_disturbance():
    plant = Plant(CALM, period=0.1)
    states = plant.advance(0.0, 100)
    assert states.shape == (100, 5)
    np.testing.assert_allclose(plant.s, [25.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert plant.t == pytest.approx(10.0)


def test_current_drifts_the_vehicle():
    plant = Plant(CALM.replace(plant__current=[0.0, 0.2]), period=0.1)
    plant.advance(0.0, 50)
    assert plant.s[1] == pytest.approx(1.0)


def test_positive_torque_turns_left():
    plant = Plant(CALM, period=0.1)
    plant.advance(5.0, 10)
    assert plant.s[4] > 0 and plant.s[2] > 0


def test_lumped_disturbance_of_the_paper():
    config = Config()
    w = lumped_disturbance(config, Line((0.0, 0.0), (1.0, 0.0)))
    np.testing.assert_allclose(w, [0.1, 0.0, 0.4, 0.0])


def test_own_vehicle_group_and_fin_lag():
    config = CALM.replace(plant__own_vehicle=True, plant_vehicle__rudder_gain=0.68,
                          plant_vehicle__fin_time_constant=0.1, plant_vehicle__u=2.0)
    plant = Plant(config, period=0.05)
    assert plant.vehicle.rudder_gain == 0.68 and plant.u == 2.0
    plant.advance_fin(0.2, 2)  # 0.1 s: one lag time constant
    assert plant.fin == pytest.approx(0.2 * (1 - np.exp(-1.0)), rel=1e-3)
    assert plant.torque == pytest.approx(0.68 * 4.0 * plant.fin)
    plant.advance_fin(1.0, 40)  # beyond delta_max: saturated
    assert plant.fin == pytest.approx(config.plant_vehicle.delta_max, rel=1e-6)


def test_torque_command_becomes_the_plants_fin_angle():
    config = CALM.replace(plant__own_vehicle=True, plant_vehicle__rudder_gain=0.68,
                          plant_vehicle__u=2.0)
    plant = Plant(config, period=0.05)
    plant.advance(0.5, 1)
    assert plant.torque == pytest.approx(0.5)  # within the true fin's 0.71 N m
    plant.advance(5.0, 1)
    assert plant.torque == pytest.approx(0.68 * 4.0 * config.plant_vehicle.delta_max)


def test_surge_schedule():
    plant = Plant(CALM.replace(plant__surge_steps=[1.0, 1.5, 2.0, 3.0]), period=0.5)
    speeds = []
    for _ in range(6):
        plant.advance(0.0)
        speeds.append(plant.u)
    assert speeds == [2.5, 2.5, 1.5, 1.5, 3.0, 3.0]
    assert plant.s[0] == pytest.approx(0.5 * (2.5 * 2 + 1.5 * 2 + 3.0 * 2))
