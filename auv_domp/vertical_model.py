"""Vertical-plane model of the AUV (depth and pitch), written once for NumPy and CasADi.

The twin of :mod:`auv_domp.model` for the stern planes. REP-103 axes: ``odom`` z up, body
``base_link`` x forward, y left, z up, so a positive pitch ``theta`` (about y) puts the nose
down, and a positive stern-plane moment pitches it further down. Path frame of a leg with
flight-path pitch ``theta_p`` (positive descending): state ``x = [e_z, theta_r, w, q]``:

- ``e_z``     signed vertical cross-track distance, m, normal to the leg in the vertical
  plane (positive: above the leg)
- ``theta_r`` pitch relative to the leg, ``theta - theta_p``, rad
- ``w``       heave velocity (body z, up) relative to the water, m/s
- ``q``       pitch rate, rad/s

Input: the stern-plane pitch moment ``M = k_s u^2 delta_s``, N m, ``|M| <= M_max(u)``. Lumped
disturbance ``w = [w1, w2, w3, w4]``: the current normal to the leg (m/s, up), a pitch-rate
disturbance (rad/s), heave force / m_w (m/s^2), pitch moment / m_q (rad/s^2)::

    de_z/dt     = -u sin(theta_r) + w cos(theta_r) + w1
    dtheta_r/dt = q + w2
    dw/dt = (-d_w u w + c_q u q - d_ww |w| w + (B - W) + b_s M) / m_w + w3
    dq/dt = (c_w u w - d_q u q - d_qq |q| q - z_BG W sin(theta_r + theta_p) + M) / m_q + w4

with Prestero's coefficients (:class:`~auv_domp.config.VerticalParams`). Neglected: roll, the
cross added masses ``Z_qdot`` and ``M_wdot`` (-1.93), the pitch moment of the heave's
quadratic damping ``M_ww |w| w`` (3.18), the heave-pitch terms of sway and yaw, and the effect
of pitch on the horizontal plane. ``u`` (m/s) and ``theta_p`` (rad) are inputs
of the compiled functions, so a change of speed or of leg needs no rebuild.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import casadi as ca
import numpy as np
import numpy.typing as npt

from auv_domp.config import VerticalParams
from auv_domp.model import rk4

NX = 4
"""Number of states in ``x = [e_z, theta_r, w, q]``."""

TARGET_ITERATIONS = 8
"""Newton steps of the steady-state heave velocity (a scalar equation; converged to
rounding in four from zero)."""

Array = npt.NDArray[np.float64]


def dynamics(x, M, w, p: VerticalParams, u, theta_p=0.0):
    """Continuous-time vertical-plane model ``dx/dt`` (module docstring).

    Parameters
    ----------
    x : (4,) [e_z, theta_r, w, q] in m, rad, m/s, rad/s (NumPy or CasADi).
    M : stern-plane pitch moment, N m.
    w : (4,) lumped disturbance.
    p : vertical-plane coefficients.
    u : surge speed through the water, m/s.
    theta_p : pitch of the leg, rad (positive descending).
    """
    f = _functions(x, M, w, u, theta_p)
    return _rates(x, M, w, p, u, f.sin(theta_p), f.cos(theta_p), f)


def _rates(x, M, w, p: VerticalParams, u, sin_p, cos_p, f: _Functions):
    """:func:`dynamics` with the leg's pitch given as its sine ``sin_p`` and cosine
    ``cos_p``."""
    theta, heave, q = x[1], x[2], x[3]
    sin_theta, cos_theta = f.sin(theta), f.cos(theta)
    # sin(theta_r + theta_p) by the angle sum: theta_p is constant over a prediction, so the
    # compiled stage takes one sine and cosine per evaluation, not two (exact for a level
    # leg, where cos(theta_p) = 1 and sin(theta_p) = 0; 19 % of the vertical stage's time),
    # and none of theta_p's where they are given (prediction_model).
    sin_pitch = sin_theta * cos_p + cos_theta * sin_p
    return f.vector([
        -u * sin_theta + heave * cos_theta + w[0],
        q + w[1],
        (-p.heave_damping * u * heave + p.heave_coupling * u * q
         - p.heave_damping_quadratic * f.fabs(heave) * heave + p.net_buoyancy
         + p.stern_lift * M) / p.heave_mass + w[2],
        (p.munk * u * heave - p.pitch_damping * u * q
         - p.pitch_damping_quadratic * f.fabs(q) * q - p.restoring * sin_pitch + M)
        / p.pitch_inertia + w[3],
    ])


def plant_dynamics(s, delta, d, p: VerticalParams, u):
    """World-frame vertical plane for simulation: :func:`dynamics` with the level line
    ``z = 0`` (``e_z = Z``, ``theta_p = 0``), driven by the stern plane through its lag.

    ``s = [Z, theta, w, q, delta_f]`` (m up, rad, m/s, rad/s, rad); ``delta`` the commanded
    stern-plane angle, rad; ``d = [c_z, w2, w3, w4]`` the environment (vertical current m/s,
    then as in :func:`dynamics`); ``u`` the surge speed, m/s.
    """
    lag = p.stern_time_constant
    fin = s[4] if lag > 0.0 else delta
    M = p.stern_gain * u ** 2 * fin
    rate = dynamics(s[0:4], M, d, p, u)
    fin_rate = (delta - s[4]) / lag if lag > 0.0 else 0.0 * s[4]
    return _functions(s, delta, d, u).vector([rate[k] for k in range(NX)] + [fin_rate])


def plant_step_function(p: VerticalParams, dt: float, substeps: int) -> ca.Function:
    """``G(s, delta, d, u) -> s+`` over ``dt * substeps`` s (RK4, zero-order hold)."""
    s, delta, d, u = ca.SX.sym('s', 5), ca.SX.sym('delta'), ca.SX.sym('d', 4), ca.SX.sym('u')
    s_next = rk4(lambda si: plant_dynamics(si, delta, d, p, u), s, dt, substeps)
    return ca.Function('G_vertical', [s, delta, d, u], [s_next],
                       ['s', 'delta', 'd', 'u'], ['s_next'])


def discrete_model(p: VerticalParams, Ts: float, substeps: int) -> ca.Function:
    """One control period as ``F(x, M, w, c) -> x+`` with ``c = [u, theta_p]`` (RK4 with
    ``substeps`` steps, zero-order hold on M and w): :func:`prediction_model` with the leg's
    sine and cosine taken inside."""
    x, M, w, c = ca.SX.sym('x', NX), ca.SX.sym('M'), ca.SX.sym('w', NX), ca.SX.sym('c', 2)
    inputs = ca.vertcat(c[0], c[1], ca.sin(c[1]), ca.cos(c[1]))
    return ca.Function('F_vertical', [x, M, w, c],
                       [prediction_model(p, Ts, substeps)(x, M, w, inputs)],
                       ['x', 'M', 'w', 'c'], ['x_next'])


PREDICTION_INPUTS = 4
"""Size of the scheduled inputs ``c = [u, theta_p, sin(theta_p), cos(theta_p)]`` of
:func:`prediction_model` (and of :func:`steady_state_function` for it)."""


def prediction_model(p: VerticalParams, Ts: float, substeps: int) -> ca.Function:
    """One control period as ``F(x, M, w, c) -> x+`` with ``c = [u, theta_p, sin(theta_p),
    cos(theta_p)]`` (RK4 with ``substeps`` steps, zero-order hold on M and w): the prediction
    model of :class:`~auv_domp.control.vertical_mpc.VerticalMpc`. The leg's pitch is constant
    over a prediction, so its sine and cosine are taken once a step rather than in every stage
    (a fifth of the compiled stage's sines and cosines, 5 % of the vertical step); ``theta_p``
    itself is there for the target, which the native step hands the same inputs."""
    x, M, w = ca.SX.sym('x', NX), ca.SX.sym('M'), ca.SX.sym('w', NX)
    c = ca.SX.sym('c', PREDICTION_INPUTS)
    h = Ts / substeps
    x_next = rk4(lambda xi: _rates(xi, M, w, p, c[0], c[2], c[3], _SYMBOLIC), x, h, substeps)
    return ca.Function('F_vertical', [x, M, w, c], [x_next], ['x', 'M', 'w', 'c'],
                       ['x_next'])


def prediction_inputs(u: float, theta_p: float) -> tuple[float, float, float, float]:
    """The scheduled inputs of :func:`prediction_model` at surge speed ``u`` (m/s) on a leg of
    pitch ``theta_p`` (rad)."""
    return u, theta_p, math.sin(theta_p), math.cos(theta_p)


def steady_state(w: npt.ArrayLike, p: VerticalParams, u: float, theta_p: float = 0.0
                 ) -> tuple[Array, float]:
    """State and moment that hold the leg (``e_z = 0``) under a constant disturbance ``w``
    at surge speed ``u`` (m/s) on a leg of pitch ``theta_p`` (rad).

    ``q = -w2``; the heave velocity solves the heave equation with the moment of the pitch
    equation (Newton on one scalar); the pitch follows from the kinematics,
    ``theta_r = atan2(w, u) + asin(w1 / sqrt(u^2 + w^2))``. The same formulas, as compiled
    code for the native step: :func:`steady_state_function`.

    Returns
    -------
    x_ss : (4,) [0, theta_r, w, q]; M_ss : moment, N m (may exceed M_max).

    Raises
    ------
    ValueError
        when the current normal to the leg is not below the vehicle's speed.
    """
    # Plain floats and the math module: NumPy's scalar calls made this 0.34 ms a step, ten
    # times the vertical solve itself.
    w = [float(a) for a in np.asarray(w, dtype=float)]
    u, theta_p = float(u), float(theta_p)
    q = -w[1]
    heave = 0.0
    for _ in range(TARGET_ITERATIONS):
        residual, slope = _heave_balance(heave, w, q, p, u, theta_p)
        step = residual / slope
        heave -= step
        if abs(step) <= 1e-15 * (1.0 + abs(heave)):
            break  # converged to rounding
    speed = math.hypot(u, heave)
    if abs(w[0]) >= speed:
        raise ValueError(f'vertical current across the leg {w[0]:g} m/s is not below the '
                         f'vehicle speed {speed:g} m/s')
    theta = _pitch(heave, w[0], u, _FLOAT)
    M = _moment(theta, heave, q, w, p, u, theta_p, _FLOAT)
    return np.array([0.0, theta, heave, q]), float(M)


def steady_state_function(p: VerticalParams, inputs: int = 2) -> ca.Function:
    """:func:`steady_state` as a CasADi Function ``(w, c) -> (x_t, M_t, ok)`` with
    ``c = [u, theta_p, ...]`` of size ``inputs`` (the rest unused: those of
    :func:`prediction_model`), for the native step: :data:`TARGET_ITERATIONS` Newton steps
    with the exact slope; ``ok`` is 0 where the current normal to the leg is not below the
    speed (then ``x_t`` is not meaningful)."""
    w, c, h = ca.SX.sym('w', NX), ca.SX.sym('c', inputs), ca.SX.sym('h')
    u, theta_p, q = c[0], c[1], -w[1]
    residual = _heave_residual(h, w, q, p, u, theta_p, _SYMBOLIC)
    balance = ca.Function('balance', [h, w, c], [residual, ca.jacobian(residual, h)])
    heave = ca.SX(0.0)
    for _ in range(TARGET_ITERATIONS):
        value, slope = balance(heave, w, c)
        heave = heave - ca.if_else(slope != 0, value / slope, 0.0)
    ok = ca.sqrt(u ** 2 + heave ** 2) - ca.fabs(w[0]) > 0
    theta = _pitch(heave, w[0], u, _SYMBOLIC)
    M = _moment(theta, heave, q, w, p, u, theta_p, _SYMBOLIC)
    return ca.Function('auv_domp_target', [w, c], [ca.vertcat(0.0, theta, heave, q), M, ok],
                       ['w', 'c'], ['x_t', 'M_t', 'ok'])


class _Functions(NamedTuple):
    """The elementary functions of the model's formulas, for floats, NumPy arrays or CasADi
    expressions, and how a list of its values becomes one vector."""

    sin: Callable
    cos: Callable
    asin: Callable
    atan2: Callable
    hypot: Callable
    fabs: Callable
    clip: Callable
    vector: Callable


def _array(values) -> Array:
    return np.array(values, dtype=float)


_FLOAT = _Functions(math.sin, math.cos, math.asin, math.atan2, math.hypot, abs,
                    lambda x, lo, hi: min(max(x, lo), hi), _array)
_NUMPY = _Functions(np.sin, np.cos, np.arcsin, np.arctan2, np.hypot, np.abs, np.clip, _array)
_SYMBOLIC = _Functions(ca.sin, ca.cos, ca.asin, ca.atan2, lambda a, b: ca.sqrt(a ** 2 + b ** 2),
                       ca.fabs, lambda x, lo, hi: ca.fmin(ca.fmax(x, lo), hi),
                       lambda values: ca.vertcat(*values))


def _functions(*args) -> _Functions:
    """:data:`_SYMBOLIC` when an argument is a CasADi value, else :data:`_NUMPY`."""
    return (_SYMBOLIC if any(isinstance(a, (ca.SX, ca.MX, ca.DM)) for a in args)
            else _NUMPY)


def _pitch(heave, w1, u, f: _Functions):
    """Pitch relative to the leg that holds it with heave velocity ``heave``, rad."""
    return f.atan2(heave, u) + f.asin(f.clip(w1 / f.hypot(u, heave), -1.0, 1.0))


def _moment(theta, heave, q, w, p: VerticalParams, u, theta_p, f: _Functions):
    """Moment that zeroes the pitch equation, N m."""
    return (-p.munk * u * heave + p.pitch_damping * u * q + p.pitch_damping_quadratic
            * f.fabs(q) * q + p.restoring * f.sin(theta + theta_p) - p.pitch_inertia * w[3])


def _heave_balance(heave, w, q, p: VerticalParams, u, theta_p) -> tuple[float, float]:
    """The heave residual at ``heave`` (floats) and its slope in ``heave`` (a central
    difference)."""
    h = 1e-6
    return (_heave_residual(heave, w, q, p, u, theta_p, _FLOAT),
            (_heave_residual(heave + h, w, q, p, u, theta_p, _FLOAT)
             - _heave_residual(heave - h, w, q, p, u, theta_p, _FLOAT)) / (2 * h))


def _heave_residual(heave, w, q, p: VerticalParams, u, theta_p, f: _Functions):
    """Residual of the heave equation at ``heave`` with the moment that balances pitch."""
    theta = _pitch(heave, w[0], u, f)
    M = _moment(theta, heave, q, w, p, u, theta_p, f)
    return (-p.heave_damping * u * heave + p.heave_coupling * u * q
            - p.heave_damping_quadratic * f.fabs(heave) * heave + p.net_buoyancy
            + p.stern_lift * M + p.heave_mass * w[2])
