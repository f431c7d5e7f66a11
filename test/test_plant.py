"""The world-frame plant: free motion, current drift, the applied torque's sign."""

from pathlib import Path

import numpy as np
import pytest

from auv_domp.geometry import Line
from auv_domp.config import Config
from auv_domp.plant import lumped_disturbance, Plant

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'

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


def test_the_plant_integrates_its_model_as_casadi_does():
    # The plant evaluates its CasADi step in place on NumPy buffers (column-major: a mixed-up
    # layout would still run); k periods at once, and the vertical plane's step, equal to the
    # bit the model's functions called directly, period by period.
    from auv_domp.model import plant_step_function
    from auv_domp.vertical_model import plant_step_function as vertical_step
    from auv_domp.vertical_plant import VerticalPlant
    config = Config().replace(plant__current=[0.1, -0.3], plant__yaw_rate_disturbance=0.01,
                              vehicle__fin_time_constant=0.4, vertical__enabled=True,
                              vertical__current=0.1, vertical__pitch_moment=1.5)
    plant, period = Plant(config, period=0.1), 0.1
    vehicle = plant.vehicle
    step = plant_step_function(vehicle, config.plant.dt, round(period / config.plant.dt))
    s = np.array([*plant.s, plant.fin])
    states = plant.advance_fin(0.2, 7)
    for k in range(7):
        s = np.asarray(step(s, 0.2, plant._d, vehicle.u, vehicle.u, 1.0)).ravel()
        assert np.array_equal(states[k], s[:5]), k
    vertical = VerticalPlant(config, period)
    G = vertical_step(config.simulated_vertical, config.plant.dt,
                      round(period / config.plant.dt))
    s = np.array([*vertical.s, vertical.fin])
    for k in range(3):
        s = np.asarray(G(s, 0.1, vertical._d, 2.5)).ravel()
        assert np.array_equal(vertical.advance(0.1, 2.5), s[:4]), k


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


def test_a_ground_relative_twist_adds_the_current_in_body_axes():
    config = Config().replace(plant__twist='ground', plant__current=[0.3, 0.5])
    plant = Plant(config, 0.05)
    yaw = 0.4
    states = np.array([[0.0, 0.0, yaw, 0.1, 0.0]])
    reported = plant.reported(states)
    c = np.array(plant.current)
    assert reported[0, 3] == pytest.approx(0.1 - np.sin(yaw) * c[0] + np.cos(yaw) * c[1])
    assert plant.reported_surge(2.0, yaw) == pytest.approx(
        2.0 + np.cos(yaw) * c[0] + np.sin(yaw) * c[1])
    water = Plant(Config(), 0.05)
    np.testing.assert_array_equal(water.reported(states), states)


def test_over_a_ground_relative_twist_the_current_is_lumped_and_the_line_still_held():
    from auv_domp.config import load_config
    from auv_domp.simulator import simulate
    config = load_config(CONFIG_DIR / 'default.yaml').replace(
        plant__twist='ground', plant__current=[0.0, 0.5], mpc__speed_source='nominal',
        sim__duration=400.0)
    result = simulate(config)
    late = result.t > 300.0
    assert abs(result.metrics()['e_ss']) < 0.1
    # The kinematics hold without a current term: w1 reads zero, w3 takes the current.
    assert abs(result.w_hat[late, 0].mean()) < 0.05 and result.w_true[0] == pytest.approx(0.5)
    assert result.w_hat[late, 2].mean() > 2 * result.w_true[2]


def test_a_non_finite_command_holds_the_fin_and_never_poisons_the_state():
    plant = Plant(Config(), period=0.05)
    plant.advance(5.0, 20)
    command = plant.vehicle.fin_angle(5.0, plant.u)
    plant.advance_fin(float('nan'), 20)  # a NaN fin command: the fin held where it is
    assert np.all(np.isfinite(plant.s)) and plant.fin == pytest.approx(command, abs=1e-6)
    plant.advance(float('nan'))  # a NaN torque: the same
    assert np.all(np.isfinite(plant.s))


@pytest.mark.parametrize('yaw', [0.0, 0.7])
def test_a_pitched_vehicle_moves_at_the_horizontal_part_of_its_velocity(yaw):
    # 10 s at 2.5 m/s pitched 0.2 rad nose down with a heave velocity of 0.1 m/s up: the
    # position moves 10 (2.5 cos 0.2 + 0.1 sin 0.2) m along the heading, the sway and yaw
    # stay at rest (their dynamics take u).
    plant = Plant(CALM.replace(plant__initial_pose=[0.0, 0.0, yaw]), period=0.1)
    plant.attitude = (0.2, 0.1)
    plant.advance(0.0, 100)
    along = 10.0 * (2.5 * np.cos(0.2) + 0.1 * np.sin(0.2))
    np.testing.assert_allclose(plant.s, [along * np.cos(yaw), along * np.sin(yaw), yaw, 0.0,
                                         0.0], atol=1e-12)
