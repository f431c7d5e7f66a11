"""Cross-track model of an underactuated AUV, written once for NumPy and CasADi.

Path frame (REP-103): x along the reference line, y to the left, yaw counter-clockwise.
State ``x = [e, psi, v, r]``:

- ``e``   signed cross-track distance, m (positive: left of the line)
- ``psi`` heading relative to the line, rad
- ``v``   sway velocity (body y), m/s
- ``r``   yaw rate, rad/s

Input: the rudder yaw torque ``N``, N m, with ``|N| <= N_max``. Lumped disturbance
``w = [w1, w2, w3, w4]``: current normal to the line (m/s), heading-rate disturbance (rad/s),
sway force / m22 (m/s^2), yaw moment / m33 (rad/s^2). The model (spec 'Model')::

    de/dt   = u sin(psi) + v cos(psi) + w1
    dpsi/dt = r + w2
    dv/dt   = (-d22 v - m11 u r) / m22 + w3
    dr/dt   = ((m22 - m11) u v - d33 r + N) / m33 + w4

Every function here takes NumPy arrays or CasADi symbols alike; :func:`discrete_model` wraps
the RK4 discretisation in a CasADi ``Function`` for the MPC, and :func:`plant_step_function`
does the same for the world-frame simulator.
"""

from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np
import numpy.typing as npt

from auv_domp.params import VehicleParams

NX = 4
"""Number of states in ``x = [e, psi, v, r]``."""

Array = npt.NDArray[np.float64]


def _is_symbolic(*args: object) -> bool:
    return any(isinstance(a, (ca.SX, ca.MX, ca.DM)) for a in args)


def _vector(items: list, symbolic: bool):
    return ca.vertcat(*items) if symbolic else np.array(items, dtype=float)


def dynamics(x, N, w, p: VehicleParams):
    """Continuous-time cross-track model ``dx/dt = f(x, N) + w`` (spec 'Model').

    Parameters
    ----------
    x : (4,) state [e, psi, v, r] in m, rad, m/s, rad/s (NumPy or CasADi).
    N : rudder torque, N m.
    w : (4,) lumped disturbance [w1, w2, w3, w4].
    p : vehicle parameters.

    Returns
    -------
    (4,) time derivative of the state, same library as the inputs.
    """
    symbolic = _is_symbolic(x, N, w)
    sin, cos = (ca.sin, ca.cos) if symbolic else (np.sin, np.cos)
    _, psi, v, r = x[0], x[1], x[2], x[3]
    u = p.u
    return _vector([
        u * sin(psi) + v * cos(psi) + w[0],
        r + w[1],
        (-p.d22 * v - p.m11 * u * r) / p.m22 + w[2],
        ((p.m22 - p.m11) * u * v - p.d33 * r + N) / p.m33 + w[3],
    ], symbolic)


def plant_dynamics(s, N, d, p: VehicleParams):
    """World-frame vehicle for simulation: the same model with the line along the world x axis.

    Parameters
    ----------
    s : (5,) state [X, Y, yaw, v, r]: position in the world frame (m), yaw (rad), sway
        velocity (m/s), yaw rate (rad/s).
    N : rudder torque, N m.
    d : (5,) environment [c_x, c_y, w2, w3, w4]: world current (m/s), heading-rate
        disturbance (rad/s), sway force / m22 (m/s^2), yaw moment / m33 (rad/s^2).

    Returns
    -------
    (5,) time derivative. ``Y, yaw, v, r`` follow :func:`dynamics` with ``e = Y`` and
    ``w1 = c_y``; ``X`` adds the along-line kinematics ``u cos(yaw) - v sin(yaw) + c_x``.
    """
    symbolic = _is_symbolic(s, N, d)
    cos, sin = (ca.cos, ca.sin) if symbolic else (np.cos, np.sin)
    x = s[1:5] if symbolic else np.asarray(s)[1:5]
    w = _vector([d[1], d[2], d[3], d[4]], symbolic)
    rate = dynamics(x, N, w, p)
    along = p.u * cos(s[2]) - s[3] * sin(s[2]) + d[0]
    return ca.vertcat(along, rate) if symbolic else np.concatenate(([along], rate))


def rk4(f: Callable, x, h: float, substeps: int):
    """Integrate ``dx/dt = f(x)`` over ``h * substeps`` with classic RK4 steps of ``h``."""
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def linearise(p: VehicleParams, Ts: float) -> tuple[Array, Array]:
    """Forward-Euler linear model ``x+ = A0 x + B0 N`` at ``sin psi = psi, cos psi = 1``.

    Returns
    -------
    A0 : (4, 4) and B0 : (4, 1), exactly the matrices of spec 'Nonlinear MPC'.
    """
    u = p.u
    A0 = np.array([
        [1.0, u * Ts, Ts, 0.0],
        [0.0, 1.0, 0.0, Ts],
        [0.0, 0.0, 1.0 - p.d22 * Ts / p.m22, -p.m11 * u * Ts / p.m22],
        [0.0, 0.0, (p.m22 - p.m11) * u * Ts / p.m33, 1.0 - p.d33 * Ts / p.m33],
    ])
    B0 = np.array([[0.0], [0.0], [0.0], [Ts / p.m33]])
    return A0, B0


def n_max(p: VehicleParams) -> float:
    """Rudder torque limit ``N_max = k u^2 delta_max``, N m (about 10.06 N m for REMUS)."""
    return p.N_max


def steady_state(w: npt.ArrayLike, p: VehicleParams) -> tuple[Array, float]:
    """State and torque that hold the vehicle on the line under a constant disturbance.

    Solves ``f(x, N) + w = 0`` with ``e = 0``: ``r = -w2``, ``v`` from the sway equation,
    ``N`` from the yaw equation and ``psi`` from ``u sin psi + v cos psi = -w1``.

    Returns
    -------
    x_ss : (4,) [0, psi, v, r] in m, rad, m/s, rad/s.
    N_ss : torque, N m (may exceed N_max: then the line cannot be held).

    Raises
    ------
    ValueError
        when the current across the line is faster than the vehicle can crab against.
    """
    w1, w2, w3, w4 = np.asarray(w, dtype=float)
    u = p.u
    r = -w2
    v = (p.m22 * w3 - p.m11 * u * r) / p.d22
    N = -(p.m22 - p.m11) * u * v + p.d33 * r - p.m33 * w4
    speed = np.hypot(u, v)
    if abs(w1) >= speed:
        raise ValueError(f'current across the line {w1:g} m/s is not below the vehicle speed '
                         f'{speed:g} m/s: no heading holds the line')
    psi = np.arcsin(-w1 / speed) - np.arctan2(v, u)
    return np.array([0.0, psi, v, r]), float(N)


def discrete_model(p: VehicleParams, Ts: float, substeps: int, kind: str = 'nonlinear'
                   ) -> ca.Function:
    """One control period of the prediction model as a CasADi Function ``F(x, N, w) -> x+``.

    ``kind='nonlinear'``: RK4 with ``substeps`` steps on :func:`dynamics` (zero-order hold on N
    and w). ``kind='linear'``: forward Euler on the linearisation, composed over the same
    sub-steps, because one Euler step of Ts is unstable for the sway mode when
    ``Ts > 2 m22 / d22`` (0.50 s for REMUS).
    """
    x = ca.SX.sym('x', NX)
    N = ca.SX.sym('N')
    w = ca.SX.sym('w', NX)
    h = Ts / substeps
    if kind == 'nonlinear':
        x_next = rk4(lambda xi: dynamics(xi, N, w, p), x, h, substeps)
    elif kind == 'linear':
        A0, B0 = linearise(p, h)
        x_next = x
        for _ in range(substeps):
            x_next = ca.mtimes(ca.DM(A0), x_next) + ca.DM(B0) * N + h * w
    else:
        raise ValueError(f'kind = {kind!r} must be nonlinear or linear')
    return ca.Function('F', [x, N, w], [x_next], ['x', 'N', 'w'], ['x_next'])


def plant_step_function(p: VehicleParams, dt: float, substeps: int) -> ca.Function:
    """World-frame plant over ``dt * substeps`` seconds: ``G(s, N, d) -> s+`` (RK4, ZOH on N)."""
    s = ca.SX.sym('s', 5)
    N = ca.SX.sym('N')
    d = ca.SX.sym('d', 5)
    s_next = rk4(lambda si: plant_dynamics(si, N, d, p), s, dt, substeps)
    return ca.Function('G', [s, N, d], [s_next], ['s', 'N', 'd'], ['s_next'])
