"""The feasibility monitor: the steady torque that holds the line against N_max."""

import numpy as np
import pytest

from auv_domp.control.guidance import feasibility, Guidance
from auv_domp.config import Config
from auv_domp.simulator import simulate

VEHICLE = Config().vehicle


def test_the_paper_disturbance_can_be_held():
    verdict = feasibility([0.1, 0.0, 0.4, 0.0], VEHICLE)
    assert verdict.feasible and verdict.N_ss == pytest.approx(-8.708, abs=1e-3)
    assert verdict.reason == ''


def test_a_strong_sway_force_cannot_be_held_and_says_why():
    verdict = feasibility([0.1, 0.0, 40.0 / VEHICLE.m22, 0.0], VEHICLE)
    assert not verdict.feasible and abs(verdict.N_ss) > VEHICLE.N_max
    assert 'cannot be held' in verdict.reason and 'N_max' in verdict.reason


def test_a_current_faster_than_the_vehicle_is_infeasible():
    verdict = feasibility([3.0, 0.0, 0.0, 0.0], VEHICLE)
    assert not verdict.feasible and np.isnan(verdict.N_ss)
    assert 'current across the line' in verdict.reason


def test_the_simulation_counts_the_steps_the_monitor_flags():
    held = simulate(Config().replace(sim__duration=60.0)).metrics()
    lost = simulate(Config().replace(sim__duration=60.0, plant__sway_force=40.0)).metrics()
    assert held['infeasible_steps'] == 0
    # The observer converges within seconds; from then on every step is flagged.
    assert lost['infeasible_steps'] >= 50


def test_a_missing_estimate_neither_clears_nor_restarts_the_verdict():
    config = Config()
    guidance = Guidance(config)
    pose = [0.0, 0.0, 0.0, 0.0, 0.0]
    lost = [0.1, 0.0, 40.0 / VEHICLE.m22, 0.0]
    delay = int(config.safety.feasibility_delay / config.mpc.Ts) + 1

    def verdict(w, estimated=True):
        return guidance.step(pose, w, estimated=estimated).feasibility.feasible

    assert [verdict(lost) for _ in range(delay)] == [True] * (delay - 1) + [False]
    # The node's fallback for a stale estimate (the nominal model, w = 0) keeps the verdict,
    # and the next estimate continues it instead of waiting out the delay again.
    assert not verdict(np.zeros(4), estimated=False)
    assert not verdict(lost)
    # A current estimate that can be held clears it at once.
    assert verdict(np.zeros(4))
