"""High-gain observer: convergence at the rate its gains predict, discrete stability."""

import numpy as np
import pytest
import scipy.linalg

from auv_domp.model import rk4, dynamics, steady_state
from auv_domp.estimation.observer import check_discrete_stability, DisturbanceObserver, gains
from auv_domp.config import Config, ConfigError, ObserverParams

VEHICLE = Config().vehicle
W = np.array([0.1, 0.0, 0.4, 0.0])


@pytest.mark.parametrize('method, substeps', [('exact', 1), ('euler', 20)])
def test_error_decays_as_the_gains_predict(method, substeps):
    # At the steady state for W the measured state stays constant, so the estimation error
    # follows exactly the sampled linear error system exp([[-h1, 1], [-h2, 0]] t).
    params = ObserverParams(a1=[3.0, 2.0, 3.0, 4.0], a2=[2.0, 1.0, 2.0, 3.0],
                            eps=[1.0, 0.5, 0.8, 2.0], rate=20.0, method=method,
                            substeps=substeps)
    x_ss, N_ss = steady_state(W, VEHICLE)
    observer = DisturbanceObserver(params, VEHICLE)
    observer.reset(x_ss)
    steps = 100
    for _ in range(steps):
        observer.update(x_ss, N_ss)
    # The method's gains by hand: h1 = a1 / eps, h2 = a2 / eps^2, so s^2 + h1 s + h2 has the
    # poles -1 and -2 (channel e), -2 twice (psi), -1.25 and -2.5 (v), -0.5 and -1.5 (r).
    h1, h2 = [3.0, 4.0, 3.75, 2.0], [2.0, 4.0, 3.125, 0.75]
    poles = [(-1.0, -2.0), (-2.0, -2.0), (-1.25, -2.5), (-0.5, -1.5)]
    np.testing.assert_allclose(gains(params), [h1, h2])
    for i in range(4):
        A = np.array([[-h1[i], 1.0], [-h2[i], 0.0]])
        np.testing.assert_allclose(sorted(np.linalg.eigvals(A).real), sorted(poles[i]),
                                   atol=1e-6)
        if method == 'exact':
            transition = scipy.linalg.expm(A * steps / params.rate)
        else:
            step = np.eye(2) + A / params.rate / substeps
            transition = np.linalg.matrix_power(step, steps * substeps)
        predicted = transition @ np.array([0.0, W[i]])
        assert W[i] - observer.w_hat[i] == pytest.approx(predicted[1], abs=1e-12)


def test_estimate_converges_on_a_moving_vehicle():
    # The vehicle turns under a varying torque; after 10 time constants of the slowest pole
    # (-1/eps) the estimate must be within 1 % of the constant disturbance.
    params = ObserverParams(rate=50.0)
    observer = DisturbanceObserver(params, VEHICLE)
    x = np.array([10.0, 0.5, 0.0, 0.0])
    dt = 1.0 / params.rate
    observer.reset(x)
    for k in range(int(10.0 / dt)):
        N = 5.0 * np.sin(0.3 * k * dt)
        observer.update(x, N)
        x = rk4(lambda xi: dynamics(xi, N, W, VEHICLE), x, dt / 10, 10)
    np.testing.assert_allclose(observer.w_hat, W, atol=0.01 * 0.4)


def test_exact_discretisation_is_stable_at_any_rate():
    check_discrete_stability(ObserverParams(eps=[1e-3] * 4, rate=1.0))


def test_euler_observer_refused_when_unstable_and_accepted_with_enough_substeps():
    params = ObserverParams(eps=[0.05] * 4, rate=10.0, method='euler', substeps=1)
    expected = r'observer\.eps\[0\] = 0\.05 .*observer\.substeps >= (\d+)'
    with pytest.raises(ConfigError, match=expected) as err:
        check_discrete_stability(params)
    needed = int(str(err.value).split('substeps >= ')[1].split(',')[0])
    check_discrete_stability(ObserverParams(eps=[0.05] * 4, rate=10.0, method='euler',
                                            substeps=needed))
    with pytest.raises(ConfigError):
        Config().replace(observer__method='euler', observer__eps=[0.05] * 4,
                         observer__rate=10.0)
