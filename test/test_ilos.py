"""The ILOS + PD baseline: zero steady-state error in a constant current, where a plain
LOS (no integral) keeps an offset; the same saturation as the MPC."""

import numpy as np
import pytest

from auv_domp.control.ilos import Ilos
from auv_domp.config import Config
from auv_domp.simulator import simulate

CURRENT_ONLY = Config().replace(guidance__controller='ilos', plant__sway_force=0.0,
                                plant__current=[0.0, 0.3], sim__duration=600.0)


@pytest.mark.parametrize('config', [CURRENT_ONLY, CURRENT_ONLY.replace(
    plant__sway_force=26.4, plant__current=[0.0, 0.1], sim__duration=900.0)],
    ids=['current', 'paper'])
def test_ilos_holds_the_line_in_a_constant_current_without_offset(config):
    result = simulate(config)
    metrics = result.metrics()
    assert abs(metrics['e_ss']) < 0.01
    assert metrics['settling_time'] is not None
    assert metrics['max_abs_N'] <= config.vehicle.N_max + 1e-12


def test_plain_los_without_integral_keeps_an_offset():
    metrics = simulate(CURRENT_ONLY.replace(ilos__kappa=0.0)).metrics()
    assert abs(metrics['e_ss']) > 1.0


def test_ilos_command_is_saturated_and_never_nan():
    ilos = Ilos(Config().ilos, N_max=10.0, Ts=1.0)
    assert ilos.step([500.0, 0.0, 0.0, 0.0]) == pytest.approx(-10.0)  # far left: turn right
    assert ilos.step([np.nan, 0.0, 0.0, 0.0]) == 0.0
    assert ilos.desired_heading(1e6) == pytest.approx(-np.pi / 2, abs=1e-4)
