"""The surge speed the controller plans with (core, no ROS)."""

import math

import numpy as np
import pytest

from auv_domp.config import Config, load_config
from auv_domp.simulator import simulate
from auv_domp.estimation.speed_filter import SurgeSpeed

from pathlib import Path

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'


def test_rises_are_filtered_and_falls_taken_at_once():
    speed = SurgeSpeed(Config().replace(mpc__speed_filter=1.0))
    assert speed.value == 2.5  # nominal until the first sample
    assert speed.update(2.0, 0.05) == 2.0  # the first sample is taken as it is
    assert speed.update(3.0, 1.0) == pytest.approx(2.0 + (1 - math.exp(-1.0)))
    assert speed.update(1.0, 0.05) == 1.0  # a fall: the fin gives less torque now
    assert speed.update(float('nan'), 0.05) == 1.0


def test_nominal_source_ignores_the_measurement():
    speed = SurgeSpeed(Config().replace(mpc__speed_source='nominal'))
    assert speed.update(1.0, 0.05) == 2.5
    assert speed.measured == 1.0


def test_speed_step_keeps_tracking_within_the_limit_of_the_moment():
    # 2.5 -> 1.5 m/s at 150 s: N_max falls from 10.06 to 3.62 N m.
    config = load_config(CONFIG_DIR / 'default.yaml').replace(
        plant__surge_steps=[150.0, 1.5], plant__sway_force=0.0, plant__current=[0.0, 0.5],
        sim__duration=400.0)
    run = simulate(config)
    limit = np.array([config.vehicle.n_max_at(u) for u in run.u])
    assert np.all(np.abs(run.N) <= limit + 1e-9)
    metrics = run.metrics()
    assert metrics['limit_violations'] == 0
    after = run.t > 150.0
    assert np.max(np.abs(run.x[after, 0])) < 2.0
    assert abs(metrics['e_ss']) < 0.01
    assert run.u[-1] == 1.5


def test_below_the_minimum_speed_the_rudder_is_idle():
    config = Config().replace(plant__surge_steps=[0.0, 0.2], sim__duration=20.0)
    run = simulate(config)
    assert np.all(run.N == 0.0)
    assert np.all(run.fallbacks)
