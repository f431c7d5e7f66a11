"""Property test: over random states, disturbances and parameters the controller returns a
finite command within the limit, or the configuration is refused with a ConfigError."""

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

from auv_domp.control.mpc import Mpc
from auv_domp.config import Config, ConfigError

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
STATE_BOX = (100.0, 4.0, 3.0, 2.0)
_CONTROLLERS: dict = {}


def controller(Np: int, Nc: int, R: float, solver: str) -> Mpc:
    key = (Np, Nc, R, solver)
    if key not in _CONTROLLERS:
        config = Config().replace(mpc__Np=Np, mpc__Nc=Nc, mpc__R=R, mpc__solver=solver)
        _CONTROLLERS[key] = Mpc(config.mpc, config.vehicle)
    return _CONTROLLERS[key]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=st.tuples(*(st.floats(-b, b) for b in STATE_BOX)),
       w=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.05, 0.05), st.floats(-1.0, 1.0),
                   st.floats(-0.2, 0.2)),
       horizon=st.sampled_from([(5, 5), (10, 10), (10, 3)]),
       R=st.sampled_from([0.01, 1.0]), solver=st.sampled_from(['condensed', 'sqp']))
def test_command_is_finite_and_bounded(x, w, horizon, R, solver):
    mpc = controller(*horizon, R, solver)
    step = mpc.step(np.array(x), np.array(w))
    assert np.isfinite(step.N) and abs(step.N) <= mpc.N_max
    assert step.success or step.fallback


@settings(max_examples=40, deadline=None)
@given(x=st.tuples(anything, anything, anything, anything),
       w=st.tuples(anything, anything, anything, anything))
def test_garbage_input_never_escapes_as_nan(x, w):
    mpc = controller(10, 10, 1.0, 'condensed')
    step = mpc.step(np.array(x), np.array(w))
    assert np.isfinite(step.N) and abs(step.N) <= mpc.N_max


@given(m=finite, eps=st.lists(finite, min_size=4, max_size=4), Np=st.integers(-5, 600))
@settings(max_examples=60, deadline=None)
def test_parameters_are_valid_or_refused_by_name(m, eps, Np):
    # The schema checks in its own order (vehicle, observer, mpc): the first field out of
    # its range is the one named, at the start of the message.
    expected = ('vehicle.m' if not m > 0 else
                'observer.eps' if not all(1e-4 <= e <= 1e3 for e in eps) else
                'mpc.Np' if not 1 <= Np <= 500 else None)
    try:
        config = Config().replace(vehicle__m=m, observer__eps=eps, mpc__Np=Np, mpc__Nc=1)
    except ConfigError as err:
        assert expected is not None and str(err).startswith(f'{expected} = '), (expected, err)
        return
    assert expected is None
    assert config.vehicle.m > 0 and config.mpc.Np >= 1
    with pytest.raises(ConfigError, match='mpc.Nc'):
        config.replace(mpc__Nc=config.mpc.Np + 1)


def test_an_overflowing_prediction_is_a_failed_step_on_the_python_path(monkeypatch):
    # Without a C compiler: a finite but absurd pitch-moment estimate (found by the test
    # above run with AUV_DOMP_NO_CODEGEN) overflowed the prediction, and CasADi's QP raised
    # a RuntimeError on its NaN bounds out of Mpc.step; now a failed step, as natively.
    monkeypatch.setenv('AUV_DOMP_NO_CODEGEN', '1')
    config = Config().replace(mpc__Np=10, mpc__Nc=10, mpc__R=1.0)
    mpc = Mpc(config.mpc, config.vehicle)
    assert not mpc.uses_native
    step = mpc.step(np.zeros(4), np.array([0.0, 0.0, 0.0, 1.5284983738634847e+80]))
    assert not step.success and step.status == 'non-finite prediction'
    assert np.isfinite(step.N) and abs(step.N) <= mpc.N_max
