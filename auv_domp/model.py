"""Cross-track model of an underactuated AUV, written once for NumPy and CasADi.

Path frame (REP-103): x along the reference line, y to the left, yaw counter-clockwise.
State ``x = [e, psi, v, r]``:

- ``e``   signed cross-track distance, m (positive: left of the line)
- ``psi`` heading relative to the line, rad
- ``v``   sway velocity (body y), m/s
- ``r``   yaw rate, rad/s

Input: the rudder yaw torque ``N``, N m, with ``|N| <= N_max(u)``. Lumped disturbance
``w = [w1, w2, w3, w4]``: current normal to the line (m/s), heading-rate disturbance (rad/s),
sway force / m22 (m/s^2), yaw moment / m33 (rad/s^2). The model (spec 'Model')::

    de/dt   = u sin(psi) + v cos(psi) + w1
    dpsi/dt = r + w2
    dv/dt   = (-d22 v - c_r u r) / m22 + w3
    dr/dt   = (c_v u v - d33 r - d33q |r| r + N) / m33 + w4

with the paper's coupling ``c_r = m11`` and Munk coefficient ``c_v = m22 - m11`` unless the
vehicle gives them directly (:class:`~auv_domp.params.VehicleParams`), and ``d33q = 0`` unless
set. ``u`` is the surge speed through the water, m/s: the vehicle's nominal ``u`` or, where a
function takes it, the measured one, so that a compiled solver follows speed changes without
being rebuilt. ``v`` and ``r`` are relative to the water (the current enters through ``w1``).

Every function here takes NumPy arrays or CasADi symbols alike; :func:`discrete_model` wraps
the RK4 discretisation in a CasADi ``Function`` for the MPC, and :func:`plant_step_function`
does the same for the world-frame simulator.
"""

from __future__ import annotations

import functools
from typing import Callable

import casadi as ca
import numpy as np
import numpy.typing as npt

from auv_domp.config import VehicleParams

NX = 4
"""Number of states in ``x = [e, psi, v, r]``."""

Array = npt.NDArray[np.float64]


def _is_symbolic(*args: object) -> bool:
    return any(isinstance(a, (ca.SX, ca.MX, ca.DM)) for a in args)


def _vector(items: list, symbolic: bool):
    return ca.vertcat(*items) if symbolic else np.array(items, dtype=float)


def dynamics(x, N, w, p: VehicleParams, u=None):
    """Continuous-time cross-track model ``dx/dt = f(x, N) + w`` (spec 'Model').

    Parameters
    ----------
    x : (4,) state [e, psi, v, r] in m, rad, m/s, rad/s (NumPy or CasADi).
    N : rudder torque, N m.
    w : (4,) lumped disturbance [w1, w2, w3, w4].
    p : vehicle parameters.
    u : surge speed, m/s (a number or a CasADi symbol); default the nominal ``p.u``.

    Returns
    -------
    (4,) time derivative of the state, same library as the inputs.
    """
    symbolic = _is_symbolic(x, N, w, u)
    sin, cos, fabs = (ca.sin, ca.cos, ca.fabs) if symbolic else (np.sin, np.cos, np.abs)
    _, psi, v, r = x[0], x[1], x[2], x[3]
    u = p.u if u is None else u
    return _vector([
        u * sin(psi) + v * cos(psi) + w[0],
        r + w[1],
        (-p.d22 * v - p.c_r * u * r) / p.m22 + w[2],
        (p.c_v * u * v - p.d33 * r - p.yaw_damping_quadratic * fabs(r) * r + N) / p.m33
        + w[3],
    ], symbolic)


def plant_dynamics(s, delta, d, p: VehicleParams, u=None, u_h=None, yaw_rate_scale=None):
    """World-frame vehicle for simulation: the same model with the line along the world x axis,
    driven by the fin through a first-order lag.

    Parameters
    ----------
    s : (6,) state [X, Y, yaw, v, r, delta_f]: position in the world frame (m), yaw (rad),
        sway velocity (m/s), yaw rate (rad/s), fin angle (rad).
    delta : commanded fin angle, rad, within +-delta_max.
    d : (5,) environment [c_x, c_y, w2, w3, w4]: world current (m/s), heading-rate
        disturbance (rad/s), sway force / m22 (m/s^2), yaw moment / m33 (rad/s^2).
    u : surge speed through the water, m/s; default ``p.u``.
    u_h : the body velocity's horizontal component along the heading, m/s: ``u cos(theta) +
        w sin(theta)`` of a vehicle pitched by ``theta`` (nose down) with heave velocity ``w``
        (up); default ``u`` (level). It moves the position; the sway and yaw dynamics take
        ``u``.
    yaw_rate_scale : ``1 / cos(theta)`` of a vehicle pitched by ``theta`` without roll: the
        heading turns at ``r / cos(theta)`` (the Euler-angle kinematics); default 1 (level).

    Returns
    -------
    (6,) time derivative. ``Y, yaw, v, r`` follow :func:`dynamics` with ``e = Y``,
    ``w1 = c_y``, ``u_h`` for ``u`` in the rate of ``Y`` and the torque ``N = k u^2 delta_f``
    (capped at ``torque_limit``); ``X`` adds the along-line kinematics ``u_h cos(yaw) -
    v sin(yaw) + c_x``; ``delta_f`` follows
    ``(delta - delta_f) / fin_time_constant``, or is the command itself without a lag (its
    derivative is then zero and the torque comes from ``delta``).
    """
    symbolic = _is_symbolic(s, delta, d, u)
    cos, sin = (ca.cos, ca.sin) if symbolic else (np.cos, np.sin)
    u = p.u if u is None else u
    x = s[1:5] if symbolic else np.asarray(s)[1:5]
    w = _vector([d[1], d[2], d[3], d[4]], symbolic)
    lag = p.fin_time_constant
    fin = s[5] if lag > 0.0 else delta
    N = p.rudder_gain * u ** 2 * fin
    if p.torque_limit > 0.0:
        fmin, fmax = (ca.fmin, ca.fmax) if symbolic else (np.minimum, np.maximum)
        N = fmin(fmax(N, -p.torque_limit), p.torque_limit)
    rate = dynamics(x, N, w, p, u)
    if yaw_rate_scale is not None:
        rate[1] = x[3] * yaw_rate_scale + w[1]
    if u_h is None:
        u_h = u
    else:
        rate[0] = rate[0] + (u_h - u) * sin(s[2])  # the position moves at u_h
    along = u_h * cos(s[2]) - s[3] * sin(s[2]) + d[0]
    fin_rate = (delta - s[5]) / lag if lag > 0.0 else 0.0 * s[5]
    if symbolic:
        return ca.vertcat(along, rate, fin_rate)
    return np.concatenate(([along], rate, [fin_rate]))


def rk4(f: Callable, x, h: float, substeps: int):
    """Integrate ``dx/dt = f(x)`` over ``h * substeps`` with classic RK4 steps of ``h``."""
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def linearise(p: VehicleParams, Ts: float, u=None):
    """Forward-Euler linear model ``x+ = A0 x + B0 N`` at ``sin psi = psi, cos psi = 1``,
    ``r = 0`` (the quadratic yaw damping has no slope there).

    ``u`` is the surge speed (m/s, a number or a CasADi symbol), default ``p.u``.

    Returns
    -------
    A0 : (4, 4) and B0 : (4, 1), exactly the matrices of spec 'Nonlinear MPC' (NumPy for a
    numeric ``u``, CasADi for a symbolic one).
    """
    if _is_symbolic(u):
        return _linear_matrices(p, Ts, u,
                                lambda rows: ca.vertcat(*[ca.horzcat(*r) for r in rows]))
    return _linear_matrices(p, Ts, p.u if u is None else u, np.array)


def _linear_matrices(p: VehicleParams, Ts: float, u, matrix):
    A0 = matrix([
        [1.0, u * Ts, Ts, 0.0],
        [0.0, 1.0, 0.0, Ts],
        [0.0, 0.0, 1.0 - p.d22 * Ts / p.m22, -p.c_r * u * Ts / p.m22],
        [0.0, 0.0, p.c_v * u * Ts / p.m33, 1.0 - p.d33 * Ts / p.m33],
    ])
    B0 = matrix([[0.0], [0.0], [0.0], [Ts / p.m33]])
    return A0, B0


def steady_state(w: npt.ArrayLike, p: VehicleParams, u: float | None = None
                 ) -> tuple[Array, float]:
    """State and torque that hold the vehicle on the line under a constant disturbance.

    Solves ``f(x, N) + w = 0`` with ``e = 0``: ``r = -w2``, ``v`` from the sway equation,
    ``N`` from the yaw equation and ``psi`` from ``u sin psi + v cos psi = -w1``, at the surge
    speed ``u`` (m/s, default the nominal ``p.u``).

    Returns
    -------
    x_ss : (4,) [0, psi, v, r] in m, rad, m/s, rad/s.
    N_ss : torque, N m (may exceed N_max: then the line cannot be held).

    Raises
    ------
    ValueError
        when the current across the line is faster than the vehicle can crab against.
    """
    w = np.asarray(w, dtype=float)
    u = p.u if u is None else u
    r, v, N, speed = _steady_terms(w, p, u)
    if abs(w[0]) >= speed:
        raise ValueError(f'current across the line {w[0]:g} m/s is not below the vehicle '
                         f'speed {speed:g} m/s: no heading holds the line')
    psi = np.arcsin(-w[0] / speed) - np.arctan2(v, u)
    return np.array([0.0, psi, v, r]), float(N)


def _steady_terms(w, p: VehicleParams, u):
    """Yaw rate, sway velocity, torque and speed through the water of the steady state
    (:func:`steady_state`), for NumPy or CasADi ``w`` and ``u``."""
    r = -w[1]
    v = (p.m22 * w[2] - p.c_r * u * r) / p.d22
    quadratic = p.yaw_damping_quadratic * (ca.fabs(r) if _is_symbolic(r) else abs(r)) * r
    N = -p.c_v * u * v + p.d33 * r + quadratic - p.m33 * w[3]
    speed = ca.sqrt(u ** 2 + v ** 2) if _is_symbolic(v, u) else float(np.hypot(u, v))
    return r, v, N, speed


@functools.lru_cache(maxsize=16)
def steady_state_function(p: VehicleParams) -> ca.Function:
    """:func:`steady_state` as a CasADi Function ``(w, u) -> (x_t, N_t, ok)`` for compiled
    code: ``ok`` is 0 where no heading holds the line (then ``x_t`` is not meaningful).
    Built once per vehicle in a process, as :func:`discrete_model` (the native step's
    library is kept per pair of the two)."""
    w, u = ca.SX.sym('w', NX), ca.SX.sym('u')
    r, v, N, speed = _steady_terms(w, p, u)
    ok = speed - ca.fabs(w[0]) > 0
    ratio = ca.fmin(ca.fmax(-w[0] / speed, -1.0), 1.0)
    psi = ca.asin(ratio) - ca.atan2(v, u)
    return ca.Function('auv_domp_target', [w, u], [ca.vertcat(0.0, psi, v, r), N, ok],
                       ['w', 'u'], ['x_t', 'N_t', 'ok'])


@functools.lru_cache(maxsize=16)
def discrete_model(p: VehicleParams, Ts: float, substeps: int, kind: str = 'nonlinear'
                   ) -> ca.Function:
    """One control period of the prediction model as a CasADi Function
    ``F(x, N, w, u) -> x+`` with the surge speed ``u`` (m/s) an input. Built once per
    vehicle, period and discretisation in a process (a Function is immutable): a parameter
    change that keeps the model (a weight, a horizon) builds its controller without it.

    ``kind='nonlinear'``: RK4 with ``substeps`` steps on :func:`dynamics` (zero-order hold on N
    and w). ``kind='linear'``: forward Euler on the linearisation, composed over the same
    sub-steps, because one Euler step of Ts is unstable for the sway mode when
    ``Ts > 2 m22 / d22`` (0.50 s for REMUS).
    """
    x = ca.SX.sym('x', NX)
    N = ca.SX.sym('N')
    w = ca.SX.sym('w', NX)
    u = ca.SX.sym('u')
    h = Ts / substeps
    if kind == 'nonlinear':
        x_next = rk4(lambda xi: dynamics(xi, N, w, p, u), x, h, substeps)
    elif kind == 'linear':
        A0, B0 = linearise(p, h, u)
        x_next = x
        for _ in range(substeps):
            x_next = ca.mtimes(A0, x_next) + B0 * N + h * w
    else:
        raise ValueError(f'kind = {kind!r} must be nonlinear or linear')
    return ca.Function('F', [x, N, w, u], [x_next], ['x', 'N', 'w', 'u'], ['x_next'])


@functools.lru_cache(maxsize=16)
def plant_step_function(p: VehicleParams, dt: float, substeps: int) -> ca.Function:
    """World-frame plant over ``dt * substeps`` seconds: ``G(s, delta, d, u, u_h, k_psi) ->
    s+`` on the state ``[X, Y, yaw, v, r, delta_f]`` of :func:`plant_dynamics` (RK4, ZOH on
    the fin command, the environment, the surge speed, its horizontal component ``u_h`` and
    the yaw-rate scale ``k_psi = 1 / cos(pitch)``: ``u`` and 1 for a level vehicle). Built
    once per vehicle and step in a process, as :func:`discrete_model`: over the bench's 1 s
    period (100 RK4 steps) the expression took 0.47 s to build."""
    s = ca.SX.sym('s', 6)
    delta = ca.SX.sym('delta')
    d = ca.SX.sym('d', 5)
    u = ca.SX.sym('u')
    u_h = ca.SX.sym('u_h')
    k_psi = ca.SX.sym('k_psi')
    s_next = rk4(lambda si: plant_dynamics(si, delta, d, p, u, u_h, k_psi), s, dt, substeps)
    return ca.Function('G', [s, delta, d, u, u_h, k_psi], [s_next],
                       ['s', 'delta', 'd', 'u', 'u_h', 'k_psi'], ['s_next'])
