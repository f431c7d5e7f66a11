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
