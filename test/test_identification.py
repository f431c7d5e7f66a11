"""Identification of the prediction model from recorded runs (core, no ROS)."""

import numpy as np
import pytest

from auv_domp import docs_figures
from auv_domp.identification import (choose_settings, identify, IdentificationError,
                                     lagged, Recording)
from auv_domp.config import Config, load_config
from auv_domp.simulator import simulate

from pathlib import Path

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'
RECORDING = load_config(CONFIG_DIR / 'identification.yaml')
TRUE = RECORDING.plant_vehicle


def record(config: Config, noise=None, seed: int = 5) -> Recording:
    """A simulated run as the odometry and fin commands a bag would hold."""
    run = simulate(config)
    pose = run.pose.copy()
    twist = np.column_stack((run.u, run.x[:, 2], run.x[:, 3]))
    if noise is not None:
        draw = np.random.default_rng(seed).standard_normal((run.t.size, 5)) * noise
        pose += draw[:, :3]
        twist[:, 1:] += draw[:, 3:]
    kind = config.plant.input
    command = run.delta if kind == 'fin' else run.N
    return Recording(t=run.t, pose=pose, twist=twist, command_t=run.t, command=command,
                     kind=kind)


# The PRBS recording is docs/vehicle.md's (make docs), computed once per process and shared
# with test_docs_figures.py (one xdist group).
pytestmark = pytest.mark.xdist_group('test_vertical.py')


@pytest.fixture(scope='module')
def prbs():
    """The identification of 300 s of config/identification.yaml's PRBS."""
    return docs_figures.identification_runs()[1]


def test_prbs_recording_recovers_the_true_ratios(prbs):
    # With a fin command only k/m33 (and damping / m33) are identifiable: compare ratios.
    c, m33, m22 = prbs.coefficients, prbs.vehicle.m33, prbs.vehicle.m22
    assert c['m33'].prior and c['m22'].prior
    assert c['k'].value / m33 == pytest.approx(TRUE.rudder_gain / TRUE.m33, rel=0.03)
    assert c['d33'].value / m33 == pytest.approx(TRUE.d33 / TRUE.m33, rel=0.05)
    assert c['d33q'].value / m33 == pytest.approx(TRUE.yaw_damping_quadratic / TRUE.m33,
                                                  rel=0.15)
    assert abs(c['c_v'].value / m33) < 0.05  # the true vehicle has no Munk moment
    assert c['d22'].value / m22 == pytest.approx(TRUE.d22 / TRUE.m22, rel=0.01)
    assert c['c_r'].value / m22 == pytest.approx(TRUE.c_r / TRUE.m22, rel=0.01)
    assert prbs.fin_time_constant == pytest.approx(TRUE.fin_time_constant, rel=0.15)
    assert prbs.fit['quadratic_yaw_damping']
    # The constant current of the recording, estimated beside the coefficients.
    np.testing.assert_allclose(prbs.disturbances[0]['current'], RECORDING.plant.current,
                               atol=2e-3)


def test_a_fin_that_stops_short_of_the_command_gives_its_limit():
    # The plant's fin stops at 0.18 rad while the PRBS commands up to 0.25 rad.
    config = RECORDING.replace(sim__duration=250.0, plant_vehicle__delta_max=0.18)
    result = identify(record(config), config)
    limit = result.actuator_limit
    assert limit['reached'] and limit['parameter'] == 'vehicle.delta_max'
    assert limit['value'] == pytest.approx(0.18, rel=0.03)
    assert result.vehicle.delta_max == limit['value']
    assert result.coefficients['k'].value / result.vehicle.m33 == pytest.approx(
        TRUE.rudder_gain / TRUE.m33, rel=0.03)


def test_an_unsaturated_recording_reports_the_limit_not_reached(prbs):
    limit = prbs.actuator_limit
    assert not limit['reached'] and limit['value'] == pytest.approx(
        RECORDING.excitation.amplitude)
    assert prbs.vehicle.delta_max == RECORDING.vehicle.delta_max


def test_validation_predicts_the_held_out_data_over_the_horizon(prbs):
    val = prbs.validation
    assert val['horizon_s'] == pytest.approx(prbs.config.mpc.Np * prbs.config.mpc.Ts)
    assert val['windows'] >= 10
    # 0.0048 m and 0.00059 rad measured: about twice that.
    assert val['position_m']['p95'] < 0.01
    assert val['heading_rad']['p95'] < 0.0012


def test_settings_follow_the_identified_time_constants(prbs):
    mpc, vehicle = prbs.config.mpc, prbs.vehicle
    # The effective yaw time constant at the recorded turn rate, the quadratic damping in it.
    turn = prbs.fit['turn_rate_rms']
    assert 0.01 < turn < 0.5  # 0.036 rad/s RMS measured
    yaw = vehicle.m33 / (vehicle.d33 + vehicle.yaw_damping_quadratic * turn)
    sway = vehicle.m22 / vehicle.d22
    assert mpc.Ts <= yaw / 4 and mpc.Ts * 2 > yaw / 4  # the longest that fits
    assert mpc.Ts / mpc.substeps <= min(yaw, sway) / 2
    assert mpc.Np * mpc.Ts >= 10.0
    assert prbs.config.guidance.controller == 'mpc'
    assert prbs.config.vehicle.coefficients == 'direct'
    assert prbs.config.observer.rate == RECORDING.observer.rate
    assert len(prbs.reasons) >= 5


def test_choose_settings_for_a_slow_vehicle():
    vehicle = Config().replace(vehicle__coefficients='direct', vehicle__yaw_inertia=50.0,
                               vehicle__yaw_damping=10.0, vehicle__sway_mass=60.0,
                               vehicle__sway_damping=20.0).vehicle
    config, _ = choose_settings(Config(), vehicle, 0.05)
    # Time constants 5 s (yaw) and 3 s (sway): Ts = 1 s (<= 1.25 s), a horizon of 10 time
    # constants = 50 s, RK4 steps of at most 1.5 s.
    assert config.mpc.Ts == 1.0 and config.mpc.substeps == 1
    assert config.mpc.Np == 50 and config.mpc.Nc == 50


def test_torque_commands_identify_the_inertia():
    # A torque actuator: the commanded torque reaches the water (the excitation's torques
    # stay within the true fin's limit when the prior knows its gain).
    config = RECORDING.replace(plant__input='torque', sim__duration=250.0,
                               vehicle__rudder_gain=TRUE.rudder_gain)
    result = identify(record(config), config)
    c = result.coefficients
    assert not c['m33'].prior and c['k'].prior
    assert c['m33'].value == pytest.approx(TRUE.m33, rel=0.03)
    assert c['d33'].value == pytest.approx(TRUE.d33, rel=0.05)
    assert c['m33'].ci > 0


def test_noisy_navigation_still_gives_a_usable_model():
    noise = np.array(RECORDING.replace().plant.noise_std) + [0.2, 0.2, 0.0087, 0.01, 0.0035]
    result = identify(record(RECORDING.replace(sim__duration=250.0), noise), RECORDING)
    c, m33 = result.coefficients, result.vehicle.m33
    # Measured: k/m33 3.3 % low, d33/m33 0.8 % low; the held-out error is dominated by the
    # 0.2 m position noise it is measured against (p95 0.81 m, heading 0.029 rad).
    assert c['k'].value / m33 == pytest.approx(TRUE.rudder_gain / TRUE.m33, rel=0.07)
    assert c['d33'].value / m33 == pytest.approx(TRUE.d33 / TRUE.m33, rel=0.02)
    assert result.validation['position_m']['p95'] < 1.6
    assert result.validation['heading_rad']['p95'] < 0.06
    assert c['k'].ci > 0 and c['d33'].ci > 0


def test_fin_commands_no_fin_can_take_are_named():
    run = record(RECORDING.replace(sim__duration=60.0))
    degrees = Recording(t=run.t, pose=run.pose, twist=run.twist, command_t=run.t,
                        command=run.command * 200.0, kind='fin')
    with pytest.raises(IdentificationError, match='beyond the [+]-pi/2 a fin can turn'):
        identify(degrees, RECORDING)


@pytest.mark.parametrize('change, message', [
    (dict(sim__duration=20.0), 'too short'),
    (dict(excitation__amplitude=1e-9), 'rudder never moved'),
])
def test_recordings_that_do_not_excite_are_refused(change, message):
    config = RECORDING.replace(**change)
    with pytest.raises(IdentificationError, match=message):
        identify(record(config), config)


def test_saturated_and_straight_recordings_are_refused():
    run = record(RECORDING.replace(sim__duration=60.0))
    limit = RECORDING.vehicle.delta_max
    saturated = Recording(t=run.t, pose=run.pose, twist=run.twist, command_t=run.t,
                          command=np.full(run.t.size, limit), kind='fin')
    with pytest.raises(IdentificationError, match='saturated throughout'):
        identify(saturated, RECORDING)
    straight = Recording(t=run.t, pose=run.pose, twist=run.twist * [1.0, 0.0, 0.0],
                         command_t=run.t, command=run.command, kind='fin')
    with pytest.raises(IdentificationError, match='went straight'):
        identify(straight, RECORDING)


def test_lag_is_the_exact_discretisation():
    dt, tau = 0.05, 0.1
    step = lagged(np.ones(21), dt, tau)
    t = np.arange(21) * dt
    # Held at 1 from t = 0 with the lag starting at the first value: no motion.
    np.testing.assert_allclose(step, 1.0)
    rise = lagged(np.concatenate(([0.0], np.ones(20))), dt, tau)
    np.testing.assert_allclose(rise[1:], 1.0 - np.exp(-t[:-1] / tau), atol=1e-12)


@pytest.fixture(scope='module')
def torque_recording():
    """Torque commands up to 0.68 N m into an actuator that stops at 0.408 N m."""
    config = RECORDING.replace(plant__input='torque', sim__duration=250.0,
                               vehicle__rudder_gain=TRUE.rudder_gain,
                               plant_vehicle__torque_limit=0.408)
    return config, record(config)


def test_identify_never_writes_a_limit_above_the_stated_one(torque_recording):
    config, recording = torque_recording
    free = identify(recording, config)  # no torque limit stated: the one found is written
    assert free.actuator_limit['value'] == pytest.approx(0.408, rel=0.02)
    assert free.vehicle.torque_limit == free.actuator_limit['value'] and not free.warnings
    stated = config.replace(vehicle__torque_limit=0.272)
    kept = identify(recording, stated)
    assert kept.vehicle.torque_limit == 0.272  # the user's word over the recording's
    assert kept.config.vehicle.N_max <= 0.272
    assert any('commands exceed the stated limit' in w for w in kept.warnings)
    assert any('the prior\'s is kept' in w for w in kept.warnings)
    raised = identify(recording, stated, allow_limit_increase=True)
    assert raised.vehicle.torque_limit == pytest.approx(0.408, rel=0.02)


def test_non_finite_samples_are_dropped_and_counted(prbs):
    run = record(RECORDING.replace(sim__duration=250.0))
    twist, command = run.twist.copy(), run.command.copy()
    twist[100, 1], twist[200, 2], command[300] = np.nan, np.inf, np.nan
    hostile = Recording(t=run.t, pose=run.pose, twist=twist, command_t=run.command_t,
                        command=command, kind='fin')
    result = identify(hostile, RECORDING)
    assert result.warnings == ['dropped 2 odometry samples and 1 commands that were not finite']
    assert result.coefficients['k'].value == pytest.approx(prbs.coefficients['k'].value,
                                                           rel=3e-3)  # measured 1.1e-3


def test_a_prior_no_vehicle_has_is_refused_by_name():
    # The probe: direct coefficients with a yaw inertia of 1e-7 kg m^2 (valid by the
    # schema) gave rudder_gain 8.6e-9 and N_max 8.4e-9 N m: a file that never steered.
    prior = RECORDING.replace(vehicle__coefficients='direct', vehicle__yaw_inertia=1e-7)
    with pytest.raises(IdentificationError, match=r'vehicle.yaw_inertia \(m33\) = 1e-07'):
        identify(record(RECORDING.replace(sim__duration=60.0)), prior)


def test_an_implausible_identified_vehicle_is_refused():
    from auv_domp.identification import check_plausible
    good = Config().vehicle
    check_plausible(good, 0.05)
    for change, name in ((dict(yaw_damping=1e-5), 'yaw time constant'),
                         (dict(sway_damping=1e4), 'sway time constant'),
                         (dict(rudder_gain=1e-8), 'torque limit N_max')):
        vehicle = Config().replace(vehicle__coefficients='direct',
                                   **{f'vehicle__{k}': v for k, v in change.items()}).vehicle
        with pytest.raises(IdentificationError, match=name):
            check_plausible(vehicle, 0.05)


def test_a_yaw_damping_that_is_all_quadratic_is_plausible_at_the_recorded_turn_rate():
    # On a 6-DOF REMUS (Prestero's coefficients: linear yaw damping small against N_rr) with
    # the depth held, the linear term was fitted at -5.8 and kept at a millionth of m33:
    # m33/d33 read 1e6 s and the file was refused, though the turns showed 0.55 s at their
    # 0.19 rad/s (the held-out heading then 0.018 rad off).
    from auv_domp.identification import check_plausible, yaw_time_constant
    vehicle = Config().replace(vehicle__coefficients='direct', vehicle__yaw_inertia=66.0,
                               vehicle__yaw_damping=6.6e-5,
                               vehicle__yaw_damping_quadratic=631.0).vehicle
    assert yaw_time_constant(vehicle, 0.19) == pytest.approx(0.55, abs=0.01)
    check_plausible(vehicle, 0.05, turn_rate=0.19)
    with pytest.raises(IdentificationError, match=r'yaw time constant .* = 1e\+06 s'):
        check_plausible(vehicle, 0.05)  # no turns recorded: the linear term alone
    # The same through identify, on a plant of this package with the linear yaw damping
    # 1e-3 and the quadratic 40: refused before the turn rate was taken. The linear term,
    # fitted at -5.5 beside the quadratic, is left out and the rest refitted, as the
    # vertical fit does (damping_fit): held-out heading 0.0012 rad; 0.022 rad with it kept
    # at the floor after the fit (the Munk ratio 0.087 for 0, now 0.011).
    plant = RECORDING.replace(plant_vehicle__yaw_damping=1e-3,
                              plant_vehicle__yaw_damping_quadratic=40.0, sim__duration=150.0)
    result = identify(record(plant), RECORDING)
    assert result.refusal() is None
    assert result.coefficients['d33'].value == 0.0 and not result.fit['linear_yaw_damping']
    assert result.validation['heading_rad']['median'] < 0.004
    assert any('yaw_damping came out negative' in w for w in result.warnings)


def test_a_model_far_off_on_held_out_data_is_not_written_without_force(prbs):
    import dataclasses
    assert prbs.refusal() is None  # 0.00017 rad median
    off = dataclasses.replace(prbs, validation={**prbs.validation, 'heading_rad': {
        **prbs.validation['heading_rad'], 'median': 0.098}})
    assert 'held-out heading 0.098 rad off' in off.refusal()


def test_a_fin_that_never_stops_is_never_given_a_limit_below_its_largest_command():
    # PRBS seed 4 (benchmarks/identification_repeat.py): the clipped fit at 0.2475 rad, just
    # below the 0.25 commanded, lowered the residual by more than 5 % although the plant's
    # fin (0.2618 rad) never stopped: the recording shows no such limit.
    config = RECORDING.replace(excitation__seed=4, plant__current=[0.0, 0.3])
    result = identify(record(config), config)
    limit = result.actuator_limit
    assert not limit['reached'] and limit['largest_command'] == pytest.approx(0.25)
    assert result.vehicle.delta_max == RECORDING.vehicle.delta_max


def test_the_written_file_holds_only_what_is_in_force(prbs, tmp_path):
    from auv_domp.identification import write_params
    import yaml
    path = write_params(prbs, tmp_path / 'identified.yaml', 'a test')
    vehicle = yaml.safe_load(path.read_text())['/**']['ros__parameters']['vehicle']
    assert vehicle['coefficients'] == 'direct' and 'yaw_inertia' in vehicle
    assert not {'m', 'X_udot', 'Y_vdot', 'Z_wdot', 'm33_override', 'Y_v', 'N_r'} & set(vehicle)
    assert load_config(path) == prbs.config  # the omitted ones were not in force


def test_identification_takes_memory_in_proportion_to_the_recording():
    # Twice the recording, twice the memory: each held-out window's trace once kept a copy
    # of its whole segment (14 GB for 4 h at 20 Hz). Measured: 1.18 and 2.28 MB traced at
    # the peak for 150 and 300 s (x1.93); with the copies 2.16 and 7.55 (x3.5).
    import tracemalloc
    peaks = []
    for duration in (150.0, 300.0):
        recording = record(RECORDING.replace(sim__duration=duration))
        tracemalloc.start()
        try:
            identify(recording, RECORDING)
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
    assert peaks[1] < 2.3 * peaks[0]
