"""Current models and odometry noise of the plant (docs/routes.md 'Currents and noise')."""

import math

import numpy as np
import pytest

from auv_domp.currents import CurrentModel
from auv_domp.config import Config
from auv_domp.plant import Plant

PERIOD = 0.05


def model(kind, **plant):
    config = Config().replace(plant__current_model=kind, plant__current=[0.1, -0.2],
                              plant__current_amplitude=[0.05, 0.02], **plant)
    return CurrentModel(config.plant, PERIOD)


def test_constant_current_is_the_mean_everywhere():
    c = model('constant')
    np.testing.assert_allclose(c.at(1234, 50.0, -7.0), [0.1, -0.2])
    assert c.is_constant


def test_sinusoidal_current_peaks_a_quarter_period_in():
    c = model('sinusoidal', plant__current_period=100.0)
    np.testing.assert_allclose(c.at(0, 0.0, 0.0), [0.1, -0.2])
    np.testing.assert_allclose(c.at(round(25.0 / PERIOD), 0.0, 0.0), [0.15, -0.18])
    np.testing.assert_allclose(c.at(round(75.0 / PERIOD), 0.0, 0.0), [0.05, -0.22])


def test_gauss_markov_current_has_the_set_spread_and_correlation_time():
    tau = 20.0
    c = model('gauss_markov', plant__current_tau=tau, plant__seed=3)
    samples = np.array([c.at(k, 0.0, 0.0) for k in range(200_000)]) - [0.1, -0.2]
    np.testing.assert_allclose(samples.std(axis=0), [0.05, 0.02], rtol=0.1)
    lag = round(tau / PERIOD)
    correlation = np.corrcoef(samples[:-lag, 0], samples[lag:, 0])[0, 1]
    assert correlation == pytest.approx(math.exp(-1.0), abs=0.08)
    again = model('gauss_markov', plant__current_tau=tau, plant__seed=3)
    np.testing.assert_array_equal([again.at(k, 0.0, 0.0) for k in range(100)],
                                  samples[:100] + [0.1, -0.2])


def test_spatial_field_changes_with_position_not_time():
    c = model('field', plant__current_wavelength=400.0)
    np.testing.assert_allclose(c.at(0, 0.0, 100.0), [0.15, -0.2])    # a_x sin(pi/2)
    np.testing.assert_allclose(c.at(999, 100.0, 0.0), [0.1, -0.18])  # a_y sin(pi/2)
    np.testing.assert_allclose(c.at(5, 0.0, 100.0), c.at(500, 0.0, 100.0))


def test_plant_samples_a_varying_current_at_the_vehicle():
    config = Config().replace(plant__current_model='field', plant__current=[0.0, 0.0],
                              plant__current_amplitude=[0.0, 0.3],
                              plant__current_wavelength=400.0, plant__sway_force=0.0,
                              plant__initial_pose=[100.0, 0.0, 0.0])
    plant = Plant(config, PERIOD)
    plant.advance(0.0, 20)
    assert plant.current == pytest.approx([0.0, 0.3], abs=2e-3)   # sin(pi/2) at x ~ 100 m
    assert plant.s[1] == pytest.approx(0.3, rel=0.05)             # drifted 0.3 m in 1 s


def test_odometry_noise_has_the_configured_spread_and_none_by_default():
    std = [0.2, 0.1, 0.01, 0.02, 0.005]
    plant = Plant(Config().replace(plant__noise_std=std, plant__seed=5), PERIOD)
    np.testing.assert_allclose(plant.noise(50_000).std(axis=0), std, rtol=0.03)
    quiet = Plant(Config(), PERIOD)
    np.testing.assert_array_equal(quiet.measured(), quiet.s)
