"""The DO-MPC in the vertical plane: the stern-plane moment that brings the vehicle onto the
leg's depth and holds it under the estimated vertical disturbances.

Problem at each step, with the estimate ``what`` held over the horizon (the twin of
:mod:`auv_domp.control.mpc`)::

    min  sum_{i=1..Np} |x_i - x_t|_Q^2 + R (M_i - M_t)^2 + rho |x_i - clip(x_i, lo, hi)|^2
    s.t. x_0 = x(k),  x_{i+1} = F(x_i, M_i, what, [u, theta_p]),  |M_i| <= M_max(u),
         M_i = M_{Nc-1} for i >= Nc,
         |M_{i+1} - M_i| <= k_s u^2 rate Ts, |M_0 - M_prev| <= k_s u^2 rate Ts  (rate > 0)

``(x_t, M_t)`` is the steady state that holds the leg under ``what``
(:func:`auv_domp.vertical_model.steady_state`, computed inside the native call; zero without
``mpc.offset_free``): offset-free in depth. The pitch limit ``|theta| <= theta_max`` and the
depth envelope are soft (the weight ``rho = vertical.envelope_weight``), because a hard state
bound can be infeasible after a disturbance; ``lo, hi`` bound ``theta_r`` to ``+-theta_max -
theta_p`` and ``e_z`` to the envelope at the vehicle's position. Solved by the condensed
Gauss-Newton SQP in one native call (:mod:`auv_domp.control.native`, the horizontal plane's
step with the leg's pitch, its sine and cosine as scheduled inputs, the soft bounds and, under
``vertical.stern_rate_limit``, the moves as its QP's variables), or by the Python-driven path
of :mod:`auv_domp.control.condensed` where that cannot be built.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import casadi as ca
import numpy as np
import numpy.typing as npt
import scipy.linalg

from auv_domp.config import ConfigError, VerticalParams
from auv_domp.control.condensed import CondensedSolver, EXACT_FROM, RateLimit
from auv_domp.control.native import NativeStep, NativeUnavailable
from auv_domp.vertical_model import (dynamics, NX, prediction_inputs, prediction_model,
                                     PREDICTION_INPUTS, steady_state, steady_state_function)

Array = npt.NDArray[np.float64]

UNBOUNDED = 1e9
"""Bound of the states that have none (heave velocity, pitch rate)."""

MAX_GROWTH = 12.0
"""The largest growth over the horizon of the unstable pitch mode, as a natural log, that
the single-shooting SQP solves reliably: on the 3-D survey at 2.5 m/s (+1.56 1/s, Nc = 10,
one RK4 step per period, 1000 steps) 35 steps of 0.2 s (e^10.9) fail 1, 38 (e^11.8) 16, 40
(e^12.5) 23 and 41 (e^12.8) 54; 45 (e^14.0) 743 and 50 (e^15.6) 703. (With two RK4 steps a
period 38 failed 10, 40 18 and 41 26: the bound was e^13 then.)"""

PITCH_MARGIN = 0.01
"""The plan keeps the pitch this far inside ``theta_max``, rad: the soft bound lets a stage
exceed it by the weight's trade-off, and the prediction model (RK4 over ``vertical.Ts``) by
its error; without it the survey's dive went 0.0007 rad past 0.35."""


class VerticalStep(NamedTuple):
    """One step of the vertical controller.

    Attributes
    ----------
    M : stern-plane moment to apply, N m, within [-M_max(u), M_max(u)].
    success : the solver converged and its plan was used.
    status : the solver's status text, or the reason for a fallback.
    solve_time : wall time of the step (the target, the bounds and the solve), s.
    iterations : solver iterations.
    x_pred : (Np + 1, 4) predicted [e_z, theta_r, w, q].
    M_pred : (Np,) planned moments, N m.
    M_max : the moment limit at the step's speed, N m.
    """

    M: float
    success: bool
    status: str
    solve_time: float
    iterations: int
    x_pred: Array
    M_pred: Array
    M_max: float


class VerticalMpc:
    """The vertical-plane MPC, built once from validated parameters.

    Parameters
    ----------
    vertical : the vertical plane's coefficients, limits and weights.
    offset_free : track the steady state under the estimate (else zero).
    max_iter : SQP iterations per solve.
    speed : the vehicle's nominal surge speed, m/s, at which the horizon is checked
        (:func:`check_horizon`) and ``vertical.terminal: lqr`` linearised; None: not checked
        (and the terminal weight linearised at 2.5 m/s, REMUS's).

    Raises
    ------
    ConfigError
        for a horizon beyond :func:`check_horizon`'s.
    """

    def __init__(self, vertical: VerticalParams, offset_free: bool = True,
                 max_iter: int = 50, speed: float | None = None) -> None:
        self.params = vertical
        self.offset_free = offset_free
        self._F = prediction_model(vertical, vertical.Ts, vertical.substeps)
        if speed is not None:
            check_horizon(vertical, speed)
        self.terminal = (terminal_weight(self._F, vertical, LQR_SPEED if speed is None else speed)
                         if vertical.terminal == 'lqr' else np.zeros((NX, NX)))
        self._native: NativeStep | None = None
        try:
            target = steady_state_function(vertical, PREDICTION_INPUTS)
            self._native = NativeStep(self._F, target, vertical.Np,
                                      vertical.Nc, vertical.Q, vertical.R, self.terminal,
                                      max_iter, offset_free, 0.0,
                                      soft=vertical.envelope_weight, exact_from=EXACT_FROM)
        except NativeUnavailable:
            self._native = None
        self._solver: CondensedSolver | None = None
        if self._native is None:
            self._solver = CondensedSolver(self._F, vertical.Np, vertical.Nc, vertical.Q,
                                           vertical.R, self.terminal, max_iter,
                                           soft=vertical.envelope_weight,
                                           exact_from=EXACT_FROM)
        self._index = np.minimum(np.arange(vertical.Np), vertical.Nc - 1)
        self._bounds_key: tuple | None = None  # (theta_p, e_z range) of self._bounds
        self._bounds: tuple[Array, Array] | None = None
        self._leg_inputs: tuple = ()  # prediction_inputs past u, at self._bounds_key's pitch
        self.failures = 0
        self.reset()

    @property
    def uses_native(self) -> bool:
        """True when the step runs as one compiled native call; False on the Python-driven
        solver (no C compiler)."""
        return self._native is not None

    def reset(self) -> None:
        """Forget the warm start and the previous plan."""
        self._U: Array | None = None
        self._plan: Array | None = None

    def rate_limit(self, u: float, M_max: float, previous: float | None) -> RateLimit | None:
        """The move limit at surge speed ``u`` (m/s) from the last moment commanded
        ``previous`` (N m, None: unknown); None without ``vertical.stern_rate_limit``."""
        prm = self.params
        if prm.stern_rate_limit <= 0.0:
            return None
        start = None if previous is None else min(max(previous, -M_max), M_max)
        return RateLimit(prm.stern_gain * u ** 2 * prm.stern_rate_limit * prm.Ts, start)

    def target(self, w_hat: npt.ArrayLike, u: float, theta_p: float) -> tuple[Array, float]:
        """Tracking target (x_t, M_t) for the estimate at speed ``u`` (m/s) on a leg of pitch
        ``theta_p`` (rad): the steady state, or zero (not offset-free, or no steady state)."""
        if not self.offset_free:
            return np.zeros(NX), 0.0
        try:
            return steady_state(w_hat, self.params, u, theta_p)
        except ValueError:
            return np.zeros(NX), 0.0

    def bounds(self, theta_p: float, e_z_range: tuple[float, float]) -> tuple[Array, Array]:
        """Soft bounds (lower, upper) of ``[e_z, theta_r, w, q]``: the envelope as a range of
        ``e_z`` (m) and the pitch limit relative to a leg of pitch ``theta_p`` (rad)."""
        limit = self.params.theta_max - PITCH_MARGIN
        return (np.array([e_z_range[0], -limit - theta_p, -UNBOUNDED, -UNBOUNDED]),
                np.array([e_z_range[1], limit - theta_p, UNBOUNDED, UNBOUNDED]))

    def step(self, x: npt.ArrayLike, w_hat: npt.ArrayLike, u: float, theta_p: float = 0.0,
             e_z_range: tuple[float, float] = (-UNBOUNDED, UNBOUNDED),
             previous: float | None = None) -> VerticalStep:
        """Solve for the measured state ``x`` (4,) and estimate ``w_hat`` (4,) at surge speed
        ``u`` (m/s) on a leg of pitch ``theta_p`` (rad), with the envelope as the range of
        ``e_z`` (m) the plan must stay within and ``previous`` the moment last commanded
        (N m; the start of the first move under ``vertical.stern_rate_limit``)."""
        start = time.perf_counter()
        prm = self.params
        u = float(u)  # a NumPy scalar makes every product below a NumPy call
        M_max = prm.n_max_at(u)
        # The bounds built and handed over only when they change (a level leg keeps them):
        # that was a twentieth of the step.
        key = (theta_p, e_z_range[0], e_z_range[1])
        changed = key != self._bounds_key
        if changed:
            self._bounds_key, self._bounds = key, self.bounds(theta_p, e_z_range)
            self._leg_inputs = prediction_inputs(u, theta_p)[1:]
        inputs = (u, *self._leg_inputs)
        rate = self.rate_limit(u, M_max, previous)
        if self._native is not None:  # the target computed inside, as the horizontal one's
            # A finite answer is part of the native step's success (its cost sums every
            # predicted state), as in Mpc.step. The warm start stays in the native buffers.
            success, status, iterations, X, plan = self._native.solve(
                x, w_hat, inputs, M_max, None, self._U is not None,
                self._bounds if changed else None, rate)
            U = self._native.U
        else:
            x, w_hat = np.asarray(x, dtype=float), np.asarray(w_hat, dtype=float)
            x_t, M_t = self.target(w_hat, u, theta_p)
            U, X, success, iterations, status = self._solver.solve_from(
                self._U, x, w_hat, np.tile(x_t, (prm.Np, 1)), np.full(prm.Np, M_t),
                np.array(inputs), M_max, rate=rate, bounds=self._bounds)
            success = success and bool(np.all(np.isfinite(U)) and np.all(np.isfinite(X)))
            plan = U[self._index]
        solve_time = time.perf_counter() - start
        if success:
            self._U = U
            M_pred = self._plan = plan
        else:
            self.failures += 1
            self._U = None
            previous = self._plan if self._plan is not None else np.zeros(prm.Np)
            M_pred = self._plan = np.clip(np.concatenate((previous[1:], previous[-1:])),
                                          -M_max, M_max)
        M = min(max(float(M_pred[0]), -M_max), M_max)
        return VerticalStep(M, success, status, solve_time, iterations, X, M_pred, M_max)


LQR_SPEED = 2.5
"""Surge speed of the LQR terminal weight when no nominal speed is given, m/s (REMUS's)."""


def terminal_weight(F: ca.Function, vertical: VerticalParams, u: float) -> Array:
    """The LQR cost-to-go ``P`` (4, 4) of ``vertical.Q``, ``vertical.R`` for the prediction
    model ``F`` (:func:`~auv_domp.vertical_model.prediction_model`) linearised about level
    flight at surge speed ``u`` (m/s): the terminal weight of ``vertical.terminal: lqr``."""
    x, M = ca.SX.sym('x', NX), ca.SX.sym('M')
    x_next = F(x, M, np.zeros(NX), ca.vertcat(*prediction_inputs(u, 0.0)))
    AB = ca.Function('AB', [x, M], [ca.jacobian(x_next, x), ca.jacobian(x_next, M)])
    A, B = (np.array(m) for m in AB(np.zeros(NX), 0.0))
    return scipy.linalg.solve_discrete_are(A, B, np.diag(vertical.Q), np.array([[vertical.R]]))


def unstable_rate(vertical: VerticalParams, u: float) -> float:
    """The growth rate of the vertical model linearised about level flight at surge speed
    ``u`` (m/s): the largest real part of its eigenvalues, 1/s (0 when nothing grows)."""
    x = ca.SX.sym('x', NX)
    A = ca.Function('A', [x], [ca.jacobian(dynamics(x, 0.0, np.zeros(NX), vertical, u), x)])
    return max(0.0, float(np.linalg.eigvals(np.array(A(np.zeros(NX)))).real.max()))


def largest_horizon(vertical: VerticalParams, u: float) -> int | None:
    """The largest ``vertical.Np`` :func:`check_horizon` takes at surge speed ``u`` (m/s);
    None: any (nothing grows)."""
    rate = unstable_rate(vertical, u) * vertical.Ts
    return math.floor(MAX_GROWTH / rate) if rate > 0.0 else None


def check_horizon(vertical: VerticalParams, u: float) -> None:
    """Refuse a vertical horizon over which the unstable pitch mode grows beyond
    :data:`MAX_GROWTH` at surge speed ``u`` (m/s): single shooting cannot solve it.

    Raises
    ------
    ConfigError
        naming ``vertical.Np``, the growth and the largest horizon allowed.
    """
    largest = largest_horizon(vertical, u)
    if largest is None or vertical.Np <= largest:
        return
    rate = unstable_rate(vertical, u)
    raise ConfigError(
        f'vertical.Np = {vertical.Np} predicts {vertical.Np * vertical.Ts:g} s of the unstable '
        f'pitch mode (+{rate:.2f} 1/s at vehicle.u = {u:g} m/s), a growth of '
        f'e^{rate * vertical.Ts * vertical.Np:.1f}; the single-shooting solver holds up to '
        f'e^{MAX_GROWTH:g}: vertical.Np at most {largest} at this speed (vertical.terminal: '
        f'lqr gives a short horizon the view of an infinite one)')
