"""The cross-track model: NumPy and CasADi agree, steady state, linearisation, integration."""

import casadi as ca
import numpy as np
import pytest

from auv_domp.model import (discrete_model, dynamics, linearise, plant_dynamics, rk4,
                            steady_state)
from auv_domp.config import Config

VEHICLE = Config().vehicle


def analytic_steady_state(w, p):
    """The steady state derived by hand from the model equations with e = 0.

    dpsi = 0 -> r = -w2; dv = 0 -> v = (m22 w3 - m11 u r) / d22;
    dr = 0 -> N = -(m22 - m11) u v + d33 r - m33 w4;
    de = 0 -> sqrt(u^2 + v^2) sin(psi + atan(v / u)) = -w1.
    """
    w1, w2, w3, w4 = w
    r = -w2
    v = (p.m22 * w3 - p.m11 * p.u * r) / p.d22
    N = -(p.m22 - p.m11) * p.u * v + p.d33 * r - p.m33 * w4
    psi = np.arcsin(-w1 / np.hypot(p.u, v)) - np.arctan(v / p.u)
    return np.array([0.0, psi, v, r]), N


def test_n_max_from_the_rudder_limit():
    assert VEHICLE.N_max == pytest.approx(10.06, abs=0.005)


def test_paper_steady_state():
    x_ss, N_ss = steady_state([0.1, 0.0, 0.4, 0.0], VEHICLE)
    assert x_ss[1] == pytest.approx(-0.0803, abs=5e-5)
    assert x_ss[2] == pytest.approx(0.1008, abs=5e-5)
    assert x_ss[3] == 0.0
    assert N_ss == pytest.approx(-8.71, abs=0.005)


def test_steady_state_for_random_disturbances():
    rng = np.random.default_rng(7)
    for w in rng.uniform([-0.5, -0.05, -1.0, -0.1], [0.5, 0.05, 1.0, 0.1], size=(50, 4)):
        x_ss, N_ss = steady_state(w, VEHICLE)
        expected_x, expected_N = analytic_steady_state(w, VEHICLE)
        np.testing.assert_allclose(x_ss, expected_x, atol=1e-12)
        assert N_ss == pytest.approx(expected_N, abs=1e-9)
        np.testing.assert_allclose(dynamics(x_ss, N_ss, w, VEHICLE), 0.0, atol=1e-12)


def test_numpy_and_casadi_evaluations_agree():
    rng = np.random.default_rng(1)
    x_sym, N_sym, w_sym = ca.SX.sym('x', 4), ca.SX.sym('N'), ca.SX.sym('w', 4)
    f = ca.Function('f', [x_sym, N_sym, w_sym], [dynamics(x_sym, N_sym, w_sym, VEHICLE)])
    for _ in range(20):
        x, N, w = rng.normal(size=4), rng.normal() * 5, rng.normal(size=4) * 0.1
        np.testing.assert_allclose(f(x, N, w).full().ravel(), dynamics(x, N, w, VEHICLE),
                                   rtol=1e-12, atol=1e-14)


def test_plant_dynamics_is_the_model_in_world_axes():
    s = np.array([5.0, 3.0, 0.3, 0.05, -0.01, 0.0])
    d = np.array([0.2, 0.1, 0.0, 0.4, 0.01])
    delta = 2.0 / (VEHICLE.rudder_gain * VEHICLE.u ** 2)  # the fin angle of 2 N m
    rate = plant_dynamics(s, delta, d, VEHICLE)
    np.testing.assert_allclose(rate[1:5], dynamics(s[1:5], 2.0, [0.1, 0.0, 0.4, 0.01],
                                                   VEHICLE))
    assert rate[0] == pytest.approx(2.5 * np.cos(0.3) - 0.05 * np.sin(0.3) + 0.2)
    assert rate[5] == 0.0  # no fin lag: the fin is the command


def test_plant_fin_lag_and_torque_limit():
    vehicle = Config().replace(vehicle__fin_time_constant=0.1,
                               vehicle__torque_limit=1.0).vehicle
    s = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.05])
    rate = plant_dynamics(s, 0.15, np.zeros(5), vehicle)
    assert rate[5] == pytest.approx((0.15 - 0.05) / 0.1)
    # k u^2 delta_f = 6.15 * 6.25 * 0.05 = 1.92 N m, capped at 1 N m
    assert rate[4] == pytest.approx(1.0 / vehicle.m33)


def test_linearisation_is_the_euler_jacobian_at_zero():
    Ts = 0.1
    A0, B0 = linearise(VEHICLE, Ts)
    delta = 1e-7
    J = np.empty((4, 5))
    for k in range(5):
        z = np.zeros(5)
        z[k] = delta
        J[:, k] = Ts * (dynamics(z[:4], z[4], np.zeros(4), VEHICLE)
                        - dynamics(np.zeros(4), 0.0, np.zeros(4), VEHICLE)) / delta
    np.testing.assert_allclose(A0, np.eye(4) + J[:, :4], atol=1e-7)
    np.testing.assert_allclose(B0.ravel(), J[:, 4], atol=1e-9)
    assert A0[2, 2] == pytest.approx(1 - 262 * Ts / 66)


def test_rk4_is_fourth_order():
    def f(x):
        return -2.0 * x

    errors = [abs(rk4(f, 1.0, 1.0 / n, n) - np.exp(-2.0)) for n in (40, 80)]
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.05)


def test_discrete_models_agree_near_the_origin():
    nonlinear = discrete_model(VEHICLE, 1.0, 40, 'nonlinear')
    linear = discrete_model(VEHICLE, 1.0, 40, 'linear')
    x = np.array([0.1, 0.001, 0.0, 0.0])
    a = nonlinear(x, 0.1, np.zeros(4), VEHICLE.u).full().ravel()
    b = linear(x, 0.1, np.zeros(4), VEHICLE.u).full().ravel()
    # Measured 1.4e-5; without the rudder input the difference is 4.6e-4, with its gain x1.3
    # about 1e-4: the tolerance tells them apart.
    np.testing.assert_allclose(a, b, atol=5e-5)


def test_direct_coefficients_reproduce_the_masses_form():
    direct = Config().replace(vehicle__coefficients='direct').vehicle
    x, w = np.array([1.0, 0.2, 0.1, -0.05]), np.array([0.1, 0.0, 0.4, 0.01])
    np.testing.assert_allclose(dynamics(x, 3.0, w, direct), dynamics(x, 3.0, w, VEHICLE))
    other = Config().replace(vehicle__coefficients='direct', vehicle__munk=0.0,
                             vehicle__sway_coupling=10.0).vehicle
    rate = dynamics(x, 3.0, w, other)
    assert rate[2] == pytest.approx((-262.0 * 0.1 - 10.0 * 2.5 * -0.05) / 66.0 + 0.4)
    assert rate[3] == pytest.approx((188.0 * 0.05 + 3.0) / 66.0 + 0.01)  # no Munk moment


def test_quadratic_yaw_damping_enters_the_steady_state():
    vehicle = Config().replace(vehicle__yaw_damping_quadratic=50.0).vehicle
    w = [0.0, 0.02, 0.0, 0.0]  # a heading-rate disturbance: r = -0.02 rad/s on the line
    x_ss, N_ss = steady_state(w, vehicle)
    assert np.allclose(dynamics(x_ss, N_ss, w, vehicle), 0.0, atol=1e-12)


def test_speed_is_an_input_of_the_discrete_model():
    F = discrete_model(VEHICLE, 0.5, 4)
    slow = Config().replace(vehicle__u=1.5).vehicle
    G = discrete_model(slow, 0.5, 4)
    x, w = np.array([1.0, 0.2, 0.1, -0.05]), np.zeros(4)
    np.testing.assert_allclose(F(x, 2.0, w, 1.5).full(), G(x, 2.0, w, 1.5).full())
    # e advances with u sin(psi): 0.5 s * 1.0 m/s * sin(0.2) more at 2.5 m/s
    assert np.max(np.abs(F(x, 2.0, w, 1.5).full() - F(x, 2.0, w, 2.5).full())) > 0.09


def test_torque_limit_follows_the_speed_and_the_cap():
    assert VEHICLE.n_max_at(1.5) == pytest.approx(6.15 * 1.5 ** 2 * np.radians(15))
    capped = Config().replace(vehicle__torque_limit=5.0).vehicle
    assert capped.N_max == 5.0 and capped.n_max_at(1.0) == pytest.approx(6.15 * np.radians(15))
    assert capped.fin_angle(100.0, 2.5) == capped.delta_max
    assert capped.fin_torque(capped.delta_max, 2.5) == 5.0  # the cap, not 10.06 N m
    assert capped.fin_torque(-0.01, 2.5) == pytest.approx(-6.15 * 2.5 ** 2 * 0.01)
