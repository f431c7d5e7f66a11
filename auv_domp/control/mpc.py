"""Model predictive control of the cross-track error with the rudder torque as the only input.

:class:`Mpc` builds the optimal control problem once and is stepped every control period
with the measured state and the latest disturbance estimate; each :meth:`Mpc.step` returns an
:class:`MpcStep` (command, status, solve time, iterations, prediction). ``model: nonlinear`` is
the NMPC (RK4 on the nonlinear model), ``model: linear`` the LMPC on the linearisation
(spec 'Nonlinear MPC'); both share the transcription, the cost and the solver.

Problem at each step, with the estimate ``what`` held over the horizon::

    min  sum_{i=1..Np} |x_i - x_t,i|_Q^2 + sum_{i=0..Np-1} R (N_i - N_t,i)^2
         + |x_Np - x_t,Np|_P^2
    s.t. x_0 = x(k),  x_{i+1} = F(x_i, N_i, what, u),  |N_i| <= N_max(u),
         N_i = N_{Nc-1} for i >= Nc

With ``fin_rate_limit`` the moves are bounded too: ``|N_{i+1} - N_i| <= k u^2 rate Ts`` and
``|N_0 - N_prev| <= k u^2 rate Ts`` from the torque the last command's fin angle gives at
this speed (callers that publish another command, a stale zero for example, say so with
:meth:`Mpc.applied`).

``(x_t, N_t)`` is zero, or with ``offset_free`` the steady state that holds the line under
``what`` (:func:`auv_domp.model.steady_state`), which removes the offset that penalising
``psi, v`` towards zero leaves; on a route the stages past a corner take the next leg's
target instead (:mod:`auv_domp.control.guidance`). ``P`` is zero or the discrete LQR cost-to-go (at
the nominal speed). The surge speed ``u`` of a step (the measured one, or the nominal
``vehicle.u``) is an input of the built problem: the model, ``N_max(u)`` and the target follow
it without a rebuild.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import casadi as ca
import numpy as np
import numpy.typing as npt
import scipy.linalg

from auv_domp.control.condensed import BUDGET_EXCEEDED, CondensedSolver, EXACT_FROM, RateLimit
from auv_domp.control.native import NativeStep, NativeUnavailable
from auv_domp.model import (discrete_model, linearise, NX, steady_state,
                            steady_state_function)
from auv_domp.config import MpcParams, VehicleParams

Array = npt.NDArray[np.float64]


class MpcStep(NamedTuple):
    """Result of one controller step (immutable; a NamedTuple, because a frozen dataclass
    took 7.5 us to build, an eighth of a native control step).

    Attributes
    ----------
    N : torque to apply, N m; always finite and within [-N_max(u), N_max(u)].
    success : the solver reported success and its solution was used.
    status : the solver's return status text (or the reason for a fallback).
    fallback : the command came from the shifted previous plan, not from this solve.
    solve_time : wall time of the solver call, s.
    iterations : solver iterations.
    x_pred : (Np + 1, 4) predicted states [e, psi, v, r].
    N_pred : (Np,) predicted torques, N m.
    u : surge speed the step planned with, m/s (nan where no speed applies).
    N_max : torque limit at that speed, N m.
    """

    N: float
    success: bool
    status: str
    fallback: bool
    solve_time: float
    iterations: int
    x_pred: Array
    N_pred: Array
    u: float = float('nan')
    N_max: float = float('nan')


class Mpc:
    """NMPC or LMPC with warm start, built once from validated parameters.

    Parameters
    ----------
    params : horizon, weights, model kind, solver.
    vehicle : vehicle parameters of the prediction model.
    """

    def __init__(self, params: MpcParams, vehicle: VehicleParams) -> None:
        self.params = params
        self.vehicle = vehicle
        self.N_max = vehicle.N_max
        self._F = discrete_model(vehicle, params.Ts, params.substeps, params.model)
        self._condensed: CondensedSolver | None = None
        self._native: NativeStep | None = None
        if params.solver == 'condensed':
            # The whole step in one native call (auv_domp/control/native.py); the Python-driven
            # solver where that cannot be built.
            try:
                self._native = NativeStep(self._F, steady_state_function(vehicle), params.Np,
                                          params.Nc, params.Q, params.R,
                                          self._terminal_weight(), params.max_iter,
                                          params.offset_free, params.time_budget, params.rti,
                                          exact_from=EXACT_FROM)
            except NativeUnavailable:
                self._native = None
            if self._native is None:
                self._condensed = CondensedSolver(self._F, params.Np, params.Nc, params.Q,
                                                  params.R, self._terminal_weight(),
                                                  params.max_iter, exact_from=EXACT_FROM)
        else:
            self._solver, self._lbg, self._ubg = self._build()
        self.failures = 0
        self._last: tuple[float, float] | None = None  # (N, u) of the last command
        self.reset()

    @property
    def uses_native(self) -> bool:
        """True when the step runs as one compiled native call (:mod:`auv_domp.control.native`);
        False on the Python-driven solvers (no C compiler, another ``mpc.solver``)."""
        return self._native is not None

    @property
    def last_command(self) -> tuple[float, float] | None:
        """(N, u) of the last command: torque (N m) and the surge speed (m/s) it was given
        at; None before the first. It survives :meth:`reset`, because the fin is still where
        the last command put it."""
        return self._last

    @property
    def previous_fin(self) -> float | None:
        """Fin angle of the last command, rad (None: none yet)."""
        return None if self._last is None else self.vehicle.fin_angle(*self._last)

    def reset(self) -> None:
        """Forget the warm start and the previous plan."""
        self._z0: Array | None = None
        self._lam_g: Array | None = None
        self._lam_x: Array | None = None
        self._plan: Array | None = None
        self._U: Array | None = None
        self._warm = False  # the native step starts from its previous solution

    def applied(self, N: float, u: float) -> None:
        """Record that torque ``N`` (N m) at surge speed ``u`` (m/s) was commanded, the
        start of the next plan's first move under ``fin_rate_limit``."""
        self._last = (N, u)

    def rate_limit(self, u: float, N_max: float) -> RateLimit | None:
        """The move limit at surge speed ``u`` (m/s) and torque bound ``N_max`` (N m); None
        without ``fin_rate_limit``."""
        rate = self.params.fin_rate_limit
        if rate <= 0.0:
            return None
        previous = None
        if self.previous_fin is not None:
            N_prev = self.vehicle.fin_torque(self.previous_fin, u)
            previous = min(max(N_prev, -N_max), N_max)  # (np.clip: 5 us of a 30 us step)
        return RateLimit(self.vehicle.rudder_gain * u ** 2 * rate * self.params.Ts, previous)

    def target(self, w_hat: npt.ArrayLike, u: float | None = None) -> tuple[Array, float]:
        """Tracking target (x_t, N_t): zero, or the steady state for ``w_hat`` at surge speed
        ``u`` (m/s, default nominal) (offset-free)."""
        if not self.params.offset_free:
            return np.zeros(NX), 0.0
        try:
            return steady_state(w_hat, self.vehicle, u)
        except ValueError:
            return np.zeros(NX), 0.0

    def step(self, x: npt.ArrayLike, w_hat: npt.ArrayLike,
             targets: tuple[Array, Array] | None = None, u: float | None = None) -> MpcStep:
        """Solve for the measured state ``x`` (4,) and disturbance estimate ``w_hat`` (4,) at
        surge speed ``u`` (m/s; default the nominal ``vehicle.u``).

        ``targets`` are per-stage ``(x_t (Np, 4), N_t (Np,))`` for stages 1..Np, for example
        a route's next leg in this leg's frame (:mod:`auv_domp.control.guidance`); by default every
        stage has :meth:`target`.
        """
        x = np.asarray(x, dtype=float)
        w_hat = np.asarray(w_hat, dtype=float)
        u = self.vehicle.u if u is None else float(u)
        N_max = self.vehicle.n_max_at(u)
        rate = self.rate_limit(u, N_max)
        if self._native is not None:
            # One native call: the target (offset-free or the given stage targets), the warm
            # start, every SQP iteration.
            start = time.perf_counter()
            success, status, iterations, x_pred, N_pred = self._native.solve(
                x, w_hat, u, N_max, targets, self._warm, rate=rate)
            solve_time = time.perf_counter() - start
            self._warm = success
        else:
            if targets is None:
                x_t, N_t = self.target(w_hat, u)
                targets = np.tile(x_t, (self.params.Np, 1)), np.full(self.params.Np, N_t)
            x_t, N_t = (np.asarray(a, dtype=float) for a in targets)
            solve = self._solve_condensed if self._condensed is not None else self._solve_nlp
            start = time.perf_counter()
            success, status, iterations, x_pred, N_pred = solve(x, w_hat, x_t, N_t, u, N_max,
                                                                rate)
            solve_time = time.perf_counter() - start
            # A finite answer is part of the native step's success (its cost sums every
            # predicted state); the other paths are checked here.
            success = success and bool(np.isfinite(N_pred).all() and np.isfinite(x_pred).all())
        budget = self.params.time_budget
        if success and budget > 0 and solve_time > budget:
            # The solvers stop at the budget where they can; a late answer counts as failed.
            success, status = False, f'{BUDGET_EXCEEDED} ({solve_time * 1e3:.3f} ms)'
            self._U, self._warm = None, False
        if success:
            self._plan = N_pred
            N = min(max(float(N_pred[0]), -N_max), N_max)
        else:
            self.failures += 1
            N, x_pred, N_pred = self._fallback(x, w_hat, u, N_max)
        if rate is not None and rate.previous is not None:
            # The fallback's shifted plan may break the limit after a change of speed.
            N = min(max(N, rate.previous - rate.step), rate.previous + rate.step)
        self._last = (N, u)
        # Positional: keywords cost a NamedTuple twice the time (1.5 us).
        return MpcStep(N, success, status, not success, solve_time, iterations, x_pred, N_pred,
                       u, N_max)

    def _solve_nlp(self, x: Array, w_hat: Array, x_t: Array, N_t: Array, u: float,
                   N_max: float, rate: RateLimit | None):
        prm, nx = self.params, NX
        previous = rate.previous if rate is not None and rate.previous is not None else 0.0
        p = np.concatenate((x, w_hat, x_t.ravel(), N_t, [u, previous]))
        lbx = np.concatenate((np.full(nx * (prm.Np + 1), -np.inf), np.full(prm.Nc, -N_max)))
        # Move constraints: N_0 - N_prev, then N_{i+1} - N_i; unbounded where not limited.
        moves = np.full(prm.Nc, np.inf)
        if rate is not None:
            moves[1:] = rate.step
            if rate.previous is not None:
                moves[0] = rate.step
        lbg = np.concatenate((self._lbg, -moves))
        ubg = np.concatenate((self._ubg, moves))
        args = dict(x0=self._initial_guess(x, w_hat, u), p=p, lbg=lbg, ubg=ubg,
                    lbx=lbx, ubx=-lbx)
        if self._lam_g is not None:
            args.update(lam_g0=self._lam_g, lam_x0=self._lam_x)
        sol = self._solver(**args)
        stats = self._solver.stats()
        z = np.asarray(sol['x']).ravel()
        success = bool(stats.get('success', False)) and bool(np.all(np.isfinite(z)))
        if success:
            self._z0 = z
            self._lam_g = np.asarray(sol['lam_g']).ravel()
            self._lam_x = np.asarray(sol['lam_x']).ravel()
        x_pred, N_pred = self._unpack(z)
        return (success, str(stats.get('return_status', 'unknown')),
                int(stats.get('iter_count', 0)), x_pred, N_pred)

    def _solve_condensed(self, x: Array, w_hat: Array, x_t: Array, N_t: Array, u: float,
                         N_max: float, rate: RateLimit | None):
        deadline = (time.perf_counter() + self.params.time_budget
                    if self.params.time_budget > 0 else None)
        U, X, success, iterations, status = self._condensed.solve_from(
            self._U, x, w_hat, x_t, N_t, u, N_max, deadline, rate)
        self._U = U if success else None
        N_pred = U[np.minimum(np.arange(self.params.Np), self.params.Nc - 1)]
        return success, status, iterations, X, N_pred

    # -- Transcription ------------------------------------------------------------------------
    # Multiple shooting: the decision vector is z = [x_0 .. x_Np, N_0 .. N_{Nc-1}]; the states
    # are tied by equality constraints x_{i+1} - F(x_i, N_i, w) = 0 and x_0 - x(k) = 0, which
    # keeps the problem sparse and well conditioned against the unstable open-loop e mode.

    def _build(self):
        prm, nx = self.params, NX
        Np, Nc = prm.Np, prm.Nc
        X = ca.SX.sym('X', nx, Np + 1)
        U = ca.SX.sym('U', Nc)
        x0, w, u = ca.SX.sym('x0', nx), ca.SX.sym('w', nx), ca.SX.sym('u')
        N_prev = ca.SX.sym('N_prev')
        x_t, N_t = ca.SX.sym('x_t', nx, Np), ca.SX.sym('N_t', Np)
        Q = ca.diag(ca.DM(prm.Q))
        P = ca.DM(self._terminal_weight())

        cost = 0
        constraints = [X[:, 0] - x0]
        for i in range(Np):
            N_i = U[min(i, Nc - 1)]
            constraints.append(X[:, i + 1] - self._F(X[:, i], N_i, w, u))
            dx = X[:, i + 1] - x_t[:, i]
            cost += ca.bilin(Q, dx, dx) + prm.R * (N_i - N_t[i]) ** 2
        dx = X[:, Np] - x_t[:, Np - 1]
        cost += ca.bilin(P, dx, dx)

        z = ca.vertcat(ca.vec(X), U)
        moves = ca.vertcat(U[0] - N_prev, U[1:] - U[:-1])
        nlp = {'x': z, 'f': cost, 'g': ca.vertcat(*constraints, moves),
               'p': ca.vertcat(x0, w, ca.vec(x_t), N_t, u, N_prev)}
        solver = ca.nlpsol('mpc', self._solver_name(), nlp, self._solver_options())
        n_g = nx * (Np + 1)
        return solver, np.zeros(n_g), np.zeros(n_g)

    def _terminal_weight(self) -> Array:
        if self.params.terminal == 'none':
            return np.zeros((NX, NX))
        # The linear prediction model over one period: Euler sub-steps composed.
        n = self.params.substeps
        A_h, B_h = linearise(self.vehicle, self.params.Ts / n)
        A = np.linalg.matrix_power(A_h, n)
        B = sum(np.linalg.matrix_power(A_h, k) for k in range(n)) @ B_h
        return scipy.linalg.solve_discrete_are(A, B, np.diag(self.params.Q),
                                               np.array([[self.params.R]]))

    def _solver_name(self) -> str:
        return 'ipopt' if self.params.solver == 'ipopt' else 'sqpmethod'

    def _solver_options(self) -> dict:
        common = {'print_time': False, 'error_on_fail': False}
        if self.params.solver == 'ipopt':
            options = {'print_level': 0, 'sb': 'yes', 'max_iter': self.params.max_iter,
                       'tol': 1e-8, 'warm_start_init_point': 'yes', 'mu_init': 1e-3}
            if self.params.time_budget > 0:
                options['max_wall_time'] = self.params.time_budget
            return {**common, 'ipopt': options}
        return {**common, 'qpsol': 'qrqp', 'max_iter': self.params.max_iter,
                'print_header': False, 'print_iteration': False, 'print_status': False,
                'tol_pr': 1e-8, 'tol_du': 1e-8,
                'qpsol_options': {'print_iter': False, 'print_header': False,
                                  'print_info': False, 'error_on_fail': False}}

    # -- Warm start and fallback --------------------------------------------------------------
    # The previous solution shifted by one period is the initial guess; the new first state is
    # the measurement and the new last state is the old last state propagated with the held
    # input. After a failed solve the failed iterate is never reused (it may hold NaN).

    def _initial_guess(self, x: Array, w_hat: Array, u: float) -> Array:
        prm, nx = self.params, NX
        if self._z0 is None:
            X = np.tile(x, prm.Np + 1)
            return np.concatenate((X, np.zeros(prm.Nc)))
        X_prev, _ = self._unpack(self._z0)
        U_prev = self._z0[nx * (prm.Np + 1):]
        X = np.vstack((X_prev[1:], self._F(X_prev[-1], U_prev[-1], w_hat, u).full().ravel()))
        X[0] = x
        U = np.concatenate((U_prev[1:], U_prev[-1:]))
        return np.concatenate((X.ravel(), U))

    def _fallback(self, x: Array, w_hat: Array, u: float, N_max: float
                  ) -> tuple[float, Array, Array]:
        """Next input of the previous plan, saturated at ``N_max`` (zero when there is
        none)."""
        if self._plan is None or not np.all(np.isfinite(self._plan)):
            N_pred = np.zeros(self.params.Np)
        else:
            N_pred = np.concatenate((self._plan[1:], self._plan[-1:]))
        N_pred = np.clip(N_pred, -N_max, N_max)
        self._plan = N_pred
        self._z0, self._lam_g, self._lam_x, self._U = None, None, None, None
        self._warm = False
        x_pred = [x]
        for N_i in N_pred:
            x_pred.append(self._F(x_pred[-1], N_i, w_hat, u).full().ravel())
        return float(N_pred[0]), np.array(x_pred), N_pred

    def _unpack(self, z: Array) -> tuple[Array, Array]:
        prm, nx = self.params, NX
        X = z[:nx * (prm.Np + 1)].reshape(prm.Np + 1, nx)
        U = z[nx * (prm.Np + 1):]
        N_pred = U[np.minimum(np.arange(prm.Np), prm.Nc - 1)]
        return X, N_pred
