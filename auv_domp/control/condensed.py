"""Condensed Gauss-Newton SQP: the MPC problem of :mod:`auv_domp.control.mpc` with the states
eliminated, compiled to C once and cached.

The problem is the same (same model ``F``, cost, bounds, held inputs after ``Nc``): the states
are a function of the inputs, ``x_{i+1} = F(x_i, N_i, what)``, so only the ``Nc`` torques
remain, under box constraints. Writing the cost as ``0.5 |r(U)|^2`` with the stacked weighted
residuals ``r = [sqrt(Q)(x_i - x_t); sqrt(R)(N_i - N_t); L'(x_Np - x_t)]``, each iteration
solves the box-constrained QP with the Gauss-Newton Hessian ``J'J`` and gradient ``J'r``
(``J = dr/dU``), then takes the step, halved until the cost decreases enough (Armijo). At a
solution the QP step is zero, so the fixed point is a KKT point of the original problem, the
one IPOPT finds on the multiple-shooting transcription.

One compiled CasADi function returns cost, gradient, Hessian and the predicted states in a
single call; the QP has ``Nc`` variables and is solved by a primal active-set method in NumPy.
The surge speed ``u`` and the torque bound ``N_max`` are inputs of the compiled code, so a
change of speed (measured, with ``N_max(u)`` following it) needs no new compilation.

With a rate limit (:class:`RateLimit`, ``mpc.fin_rate_limit``) the QP also bounds every move
``|N_{i+1} - N_i|`` and the first move from the last command: general inequalities, solved
by the dual active-set method of Goldfarb and Idnani (``quadprog``), in place of the box QP.
"""

from __future__ import annotations

import time

from dataclasses import dataclass

import casadi as ca
import numpy as np
import numpy.typing as npt
import quadprog

from auv_domp.control.codegen import Buffered, compile_function

Array = npt.NDArray[np.float64]

ARMIJO = 1e-4
"""Sufficient-decrease constant of the line search."""

QP_TOLERANCE = 1e-8
"""Largest relative KKT residual of a QP step taken from the compiled solver."""

NOT_FINITE = 'non-finite prediction'
"""Status of a solve whose prediction overflowed (the native step's text for it)."""

BUDGET_EXCEEDED = 'time budget exceeded'
"""Status of a solve stopped at ``mpc.time_budget`` (the native step's text for it); such a
step tries no cold start after its warm one."""

STEP_TOLERANCE = 1e-6
"""Converged when the QP step is below this in every torque, N m (a ten-thousandth of the
1e-2 N m agreement asked of the solvers)."""


def converged_after(step: float, previous: float) -> bool:
    """Whether the point after a QP step whose largest torque is ``step`` (N m) is converged,
    the step before it in the solve having been ``previous`` (inf: none): the steps contract
    by ``theta = step / previous``, so that point's distance to the solution is about
    ``theta / (1 - theta) step``, asked to be below :data:`STEP_TOLERANCE` (the simplified
    Newton stopping rule of Hairer and Wanner, *Solving Ordinary Differential Equations II*,
    IV.8). The native step's rule too (``converged_after`` in ``sqp_step.c``), which checks
    that point's cost by the stage map alone, without the Jacobians and the QP a further
    iteration would take."""
    if not previous < np.inf:  # a first step: no contraction measured
        return False
    theta = step / previous
    return theta < 1.0 and theta / (1.0 - theta) * step < STEP_TOLERANCE


EXACT_FROM = 4
"""The SQP iteration of a solve from which its QP takes the exact Hessian (the model's second
derivatives weighted by the adjoints), in both planes' MPCs. Where the residual is large,
Gauss-Newton alone converges at a rate near 1. In the vertical plane, a soft bound far beyond
reach: a cold start 1 m past the surface envelope was 8 units of cost short of IPOPT's
optimum after 6000 iterations with one RK4 step per period; with it, IPOPT's plan in 71 over
the three cold guesses. In the horizontal plane, the turns of a route flown with an
identified file (Ts 0.1 s, Np 100, Nc 10, a yaw damping all quadratic): on the 3-D survey's
route in simulation 88 steps of 11500 fell back at the 50 iterations, 7 with it (those at a
leg switch, the QP's). From the first iteration it would cost every step the stage Hessians
(the vertical step 24.2 -> 33.7 us, median of the bench's run); from the fourth only the
steps that need it."""


def projected_gradient(gradient: Array, d: Array, lower: Array, upper: Array) -> Array:
    """The gradient with the components that push out of the box at an active bound zeroed."""
    out = gradient.copy()
    out[(d <= lower) & (gradient > 0)] = 0.0
    out[(d >= upper) & (gradient < 0)] = 0.0
    return out


def box_qp(H: Array, g: Array, lower: Array, upper: Array, max_iter: int = 100,
           tolerance: float = 1e-10) -> tuple[Array, bool]:
    """Minimise ``0.5 d'Hd + g'd`` subject to ``lower <= d <= upper`` (``lower <= 0 <=
    upper``, ``H`` positive definite) by projected Newton steps (Bertsekas 1982).

    Each iteration frees the variables that are off their bounds or pulled inwards, takes the
    Newton step on them, and backtracks along the projection of that step onto the box, so
    many bounds can become active or inactive at once (a saturated torque sequence of 50
    inputs costs a few iterations, not fifty).

    Returns the step and whether the projected gradient fell below the tolerance.
    """
    d = np.zeros_like(g)
    scale = tolerance * (1.0 + np.max(np.abs(g)))
    value = 0.0
    for _ in range(max_iter):
        gradient = H @ d + g
        if np.max(np.abs(projected_gradient(gradient, d, lower, upper))) <= scale:
            return d, True
        # Binding: at a bound with the gradient pushing outwards. Newton on the others.
        binding = ((d <= lower) & (gradient > 0)) | ((d >= upper) & (gradient < 0))
        free = np.flatnonzero(~binding)
        direction = np.zeros_like(d)
        direction[free] = -np.linalg.solve(H[free[:, None], free], gradient[free])
        alpha = 1.0
        while True:
            trial = np.clip(d + alpha * direction, lower, upper)
            change = trial - d
            trial_value = value + gradient @ change + 0.5 * change @ (H @ change)
            if trial_value <= value + 1e-4 * (gradient @ change) or alpha < 1e-12:
                break
            alpha *= 0.5
        d, value = trial, trial_value
    return d, False


@dataclass(frozen=True)
class RateLimit:
    """Largest move of the planned torque per control period, N m: ``|N_{i+1} - N_i| <=
    step``, and ``|N_0 - previous| <= step`` when the last command is known (N m)."""

    step: float
    previous: float | None = None


def rate_system(Nc: int, N_max: float, rate: RateLimit) -> tuple[Array, Array]:
    """``(A, b)`` with ``A U >= b`` for the torques ``U`` (Nc,) within ``|U| <= N_max`` and the
    rate limit."""
    identity = np.eye(Nc)
    moves = np.diff(identity, axis=0)  # rows e_{i+1} - e_i
    rows = [identity, -identity, moves, -moves]
    bounds = [np.full(Nc, -N_max), np.full(Nc, -N_max), np.full(Nc - 1, -rate.step),
              np.full(Nc - 1, -rate.step)]
    if rate.previous is not None:
        rows += [identity[:1], -identity[:1]]
        bounds += [[rate.previous - rate.step], [-rate.previous - rate.step]]
    return np.vstack(rows), np.concatenate(bounds)


def rate_qp(H: Array, g: Array, U: Array, N_max: float, rate: RateLimit
            ) -> tuple[Array, bool]:
    """The step ``d`` minimising ``0.5 d'Hd + g'd`` with ``U + d`` within the torque bound and
    the rate limit (``H`` positive definite); and whether the QP was solved."""
    A, b = rate_system(len(U), N_max, rate)
    try:
        d = quadprog.solve_qp(H, -g, A.T, b - A @ U)[0]
    except ValueError:  # inconsistent constraints or a Hessian that is not definite
        return np.zeros_like(U), False
    return d, bool(np.all(np.isfinite(d)))


def rate_project(U0: Array, N_max: float, rate: RateLimit) -> Array:
    """The torques nearest to ``U0`` (Nc,) within the torque bound and the rate limit (a warm
    start from a faster period, or a cold guess, that breaks them)."""
    A, b = rate_system(len(U0), N_max, rate)
    if np.all(A @ U0 >= b - 1e-12):
        return U0.copy()
    return quadprog.solve_qp(np.eye(len(U0)), U0, A.T, b)[0]


def qp_step_function(Nc: int) -> ca.Function:
    """``(hess, grad, U, N_max) -> (step, kkt)``: the box QP of one SQP iteration with qrqp,
    and the step's KKT residual (qrqp reports no status once compiled): infeasibility and
    projected gradient relative to the gradient's size."""
    hess, grad, U = ca.MX.sym('hess', Nc, Nc), ca.MX.sym('grad', Nc), ca.MX.sym('U', Nc)
    N_max = ca.MX.sym('N_max')
    qp = ca.conic('auv_domp_box_qp', 'qrqp',
                  {'h': ca.Sparsity.dense(Nc, Nc), 'a': ca.Sparsity(0, Nc)},
                  {'print_iter': False, 'print_header': False, 'print_info': False,
                   'error_on_fail': False})
    lower, upper = -N_max - U, N_max - U
    step = qp(h=hess, g=grad, lbx=lower, ubx=upper)['x']
    gradient = ca.mtimes(hess, step) + grad
    at_lower, at_upper = step <= lower + 1e-9, step >= upper - 1e-9
    projected = ca.if_else(at_lower, ca.fmin(gradient, 0),
                           ca.if_else(at_upper, ca.fmax(gradient, 0), gradient))
    infeasible = ca.fmax(ca.mmax(lower - step), ca.mmax(step - upper))
    residual = ca.fmax(ca.norm_inf(projected) / (1 + ca.norm_inf(grad)), infeasible)
    return ca.Function('auv_domp_qp_step', [hess, grad, U, N_max], [step, residual],
                       ['hess', 'grad', 'U', 'N_max'], ['step', 'kkt'])


class _FusedEvaluation:
    """Short horizons: the whole condensed problem expanded symbolically, with the QP, in one
    compiled function (a few microseconds; its code grows with Np * Nc, so gcc needs minutes
    beyond about 20 x 20)."""

    def __init__(self, F: ca.Function, Np: int, Nc: int, Q: Array, R: float, P: Array,
                 soft: float = 0.0, exact: bool = False) -> None:
        n_c = F.size1_in(3)  # the surge speed, and for the vertical plane the leg's pitch
        x0, w, u = ca.SX.sym('x0', 4), ca.SX.sym('w', 4), ca.SX.sym('u', n_c)
        # One target per stage (a route's next leg may enter the horizon).
        x_t, N_t = ca.SX.sym('x_t', 4, Np), ca.SX.sym('N_t', Np)
        U = ca.SX.sym('U', Nc)
        lower, upper = ca.SX.sym('lower', 4), ca.SX.sym('upper', 4)
        sqrt_Q, sqrt_R = ca.DM(np.sqrt(Q)), np.sqrt(R)
        x, states, residuals = x0, [x0], []
        for i in range(Np):
            N_i = U[min(i, Nc - 1)]
            x = F(x, N_i, w, u)
            states.append(x)
            residuals += [sqrt_Q * (x - x_t[:, i]), sqrt_R * (N_i - N_t[i])]
            if soft > 0.0:
                residuals.append(np.sqrt(soft) * (x - ca.fmin(ca.fmax(x, lower), upper)))
        residuals.append(ca.mtimes(ca.DM(_terminal_factor(P).T), x - x_t[:, Np - 1]))
        r = ca.vertcat(*residuals)
        J = ca.jacobian(r, U)
        inputs = [x0, w, x_t, N_t, U, u] + ([lower, upper] if soft > 0.0 else [])
        gn = ca.Function('gn', inputs,
                         [0.5 * ca.dot(r, r), ca.densify(ca.mtimes(J.T, r)),
                          ca.densify(ca.mtimes(J.T, J)), ca.densify(ca.horzcat(*states))])
        args = [ca.MX.sym(f'a{k}', gn.size_in(k)) for k in range(len(inputs))]
        N_max = ca.MX.sym('N_max')
        cost, grad, hess, X = gn(*args)
        step, kkt = qp_step_function(Nc)(hess, grad, args[4], N_max)
        fused = ca.Function('auv_domp_condensed_sqp', [*args[:6], N_max, *args[6:]],
                            [cost, grad, hess, X, step, kkt])
        buffers = [np.zeros(4), np.zeros(4), np.zeros((Np, 4)), np.zeros(Np), np.zeros(Nc),
                   np.zeros(n_c), np.zeros(1)] + ([np.zeros(4), np.zeros(4)] if soft else [])
        self._call = Buffered(compile_function(fused), buffers,
                              [np.zeros(1), np.zeros(Nc), np.zeros((Nc, Nc)),
                               np.zeros((Np + 1, 4)), np.zeros(Nc), np.zeros(1)])
        # The exact Hessian of the cost, for the iterations where Gauss-Newton's falls short
        # (built only for a solver that asks for it).
        self.exact = exact
        if exact:
            hessian = ca.Function('auv_domp_condensed_hessian', inputs,
                                  [ca.densify(ca.hessian(0.5 * ca.dot(r, r), U)[0])])
            # Not compiled (gcc would add 24 s to the build at Np = 15, Nc = 10): it serves only
            # the iterations where Gauss-Newton's Hessian falls short.
            self._exact = Buffered(hessian, [b.copy() for b in buffers[:6]]
                                   + [b.copy() for b in buffers[7:]], [np.zeros((Nc, Nc))])

    def exact_hessian(self, x0, w, x_t, N_t, U, u, bounds=None) -> Array:
        """The exact Hessian of the cost at ``U`` (Nc, Nc); built with ``exact``."""
        return self._exact(x0, w, x_t, N_t, U, u, *(bounds or ()))[0]

    def __call__(self, x0, w, x_t, N_t, U, u, N_max, bounds=None):
        cost, grad, hess, X, step, kkt = self._call(x0, w, x_t, N_t, U, u, N_max,
                                                    *(bounds or ()))
        # Column-major buffers: X was stored (4, Np + 1); the Hessian is symmetric.
        return float(cost[0]), grad, hess, X, step, float(kkt[0])


class _RolloutEvaluation:
    """Long horizons: a compiled rollout returns the states and the stage Jacobians
    ``A_i = dF/dx``, ``B_i = dF/dN``; NumPy builds the condensed Jacobian by the recursion
    ``S_{i+1} = A_i S_i + B_i e_i'`` and the Gauss-Newton terms with one matrix product, and
    solves the QP by projected Newton steps (:func:`box_qp`; the active-set qrqp needs one
    iteration per bound that changes, milliseconds for 50 saturated inputs). Code size no
    longer grows with the horizon."""

    def __init__(self, F: ca.Function, Np: int, Nc: int, Q: Array, R: float, P: Array,
                 soft: float = 0.0, exact: bool = False) -> None:
        n_c = F.size1_in(3)
        x, S, N, e, w, u = (ca.SX.sym('x', 4), ca.SX.sym('S', 4, Nc), ca.SX.sym('N'),
                            ca.SX.sym('e', 1, Nc), ca.SX.sym('w', 4), ca.SX.sym('u', n_c))
        x_next = F(x, N, w, u)
        # The sensitivity recursion runs inside the compiled loop; dense outputs, because the
        # buffers below assume every entry is stored.
        S_next = ca.densify(ca.mtimes(ca.jacobian(x_next, x), S)
                            + ca.mtimes(ca.jacobian(x_next, N), e))
        stage = ca.Function('stage', [x, S, N, e, w, u], [x_next, S_next])
        rollout = stage.mapaccum('auv_domp_rollout', Np, 2)
        self.Np, self.Nc, self.R, self.sqrt_soft = Np, Nc, R, np.sqrt(soft)
        self.sqrt_Q, self.L = np.sqrt(Q), _terminal_factor(P)
        self.index = np.minimum(np.arange(Np), Nc - 1)
        # One-hot rows e_i (column-major (1, Nc Np)): stage i moves input index[i].
        self._selection = np.zeros((Np, Nc))
        self._selection[np.arange(Np), self.index] = 1.0
        self._rollout = Buffered(compile_function(rollout),
                                 [np.zeros(4), np.zeros((Nc, 4)), np.zeros(Np),
                                  np.zeros((Np, Nc)), np.zeros((Np, 4)),
                                  np.zeros((Np, n_c))],
                                 [np.zeros((Np, 4)), np.zeros((Np, Nc, 4))])
        self._counts = np.bincount(self.index, minlength=Nc).astype(float)
        self.exact = exact
        if exact:
            self._exact = self._hessian_function(F, soft, n_c)

    def _hessian_function(self, F: ca.Function, soft: float, n_c: int) -> Buffered:
        """The exact Hessian of the cost in the torques, by CasADi's MX over the stage map
        called once per stage (its code grows with the stage, not with Np * Nc)."""
        Np, Nc = self.Np, self.Nc
        x0, w, u = ca.MX.sym('x0', 4), ca.MX.sym('w', 4), ca.MX.sym('u', n_c)
        x_t, N_t, U = ca.MX.sym('x_t', 4, Np), ca.MX.sym('N_t', Np), ca.MX.sym('U', Nc)
        lower, upper = ca.MX.sym('lower', 4), ca.MX.sym('upper', 4)
        x, cost = x0, 0.0
        for i in range(Np):
            N_i = U[int(self.index[i])]
            x = F(x, N_i, w, u)
            cost += (ca.sumsqr(self.sqrt_Q * (x - x_t[:, i])) + self.R * (N_i - N_t[i]) ** 2
                     + soft * ca.sumsqr(x - ca.fmin(ca.fmax(x, lower), upper)))
        cost += ca.sumsqr(ca.mtimes(ca.DM(self.L.T), x - x_t[:, Np - 1]))
        hessian = ca.Function('auv_domp_rollout_hessian', [x0, w, x_t, N_t, U, u, lower, upper],
                              [ca.densify(ca.hessian(0.5 * cost, U)[0])])
        # Not compiled: gcc takes most of a minute over its code (49 s at Np = 30, Nc = 14),
        # and it serves only the iterations where Gauss-Newton's Hessian falls short.
        return Buffered(hessian,
                        [np.zeros(4), np.zeros(4), np.zeros((Np, 4)), np.zeros(Np),
                         np.zeros(Nc), np.zeros(n_c), np.zeros(4), np.zeros(4)],
                        [np.zeros((Nc, Nc))])

    def exact_hessian(self, x0, w, x_t, N_t, U, u, bounds=None) -> Array:
        """The exact Hessian of the cost at ``U`` (Nc, Nc); built with ``exact``."""
        lower, upper = bounds if bounds is not None else (np.full(4, -np.inf),
                                                          np.full(4, np.inf))
        return self._exact(x0, w, x_t, N_t, U, u, lower, upper)[0]

    def __call__(self, x0, w, x_t, N_t, U, u, N_max, bounds=None):
        N = U[self.index]
        states, S = self._rollout(x0, 0.0, N, self._selection, np.tile(w, (self.Np, 1)),
                                  np.tile(u, (self.Np, 1)))
        # Column-major (4, Nc Np) output: S[i] holds S_{i+1}' = (dx_{i+1}/dU)'.
        S = S.transpose(0, 2, 1)
        J = np.concatenate((self.sqrt_Q[None, :, None] * S, (self.L.T @ S[-1])[None]))
        dx = states - x_t
        r = np.concatenate(((self.sqrt_Q * dx).ravel(), self.L.T @ dx[-1]))
        J = J.reshape(-1, self.Nc)
        if bounds is not None:  # soft bounds: the stages' excess over them, and its slope
            excess = states - np.clip(states, *bounds)
            r = np.concatenate((r, self.sqrt_soft * excess.ravel()))
            J = np.vstack((J, (self.sqrt_soft * (excess != 0.0)[:, :, None] * S)
                           .reshape(-1, self.Nc)))
        du = N - N_t
        grad = J.T @ r + self.R * np.bincount(self.index, du, minlength=self.Nc)
        hess = J.T @ J + self.R * np.diag(self._counts)
        cost = 0.5 * (r @ r + self.R * du @ du)
        step, converged = box_qp(hess, grad, -N_max - U, N_max - U)
        return (float(cost), grad, hess, np.vstack((x0, states)), step,
                0.0 if converged else np.inf)


def _terminal_factor(P: Array) -> Array:
    """``L`` with ``L L' = P`` (zero for no terminal cost)."""
    return np.linalg.cholesky(P + 1e-12 * np.eye(4)) if np.any(P) else np.zeros((4, 4))


FUSED_LIMIT = 400
"""Largest Np * Nc solved by the fully expanded (fused) evaluation."""


class CondensedSolver:
    """Gauss-Newton SQP on the condensed problem; built once, called every step.

    Parameters
    ----------
    F : one control period of the prediction model, ``F(x, N, w) -> x+``.
    Np, Nc : prediction and control horizons.
    Q : (4,) state weights; R : input weight; P : (4, 4) terminal weight.
    max_iter : SQP iterations per solve.
    soft : weight of soft state bounds (0: none), the squared excess of each predicted state
        over the ``bounds`` given to :meth:`solve` added to the cost with this weight.
    exact_from : the iteration of a solve from which its QP takes the exact Hessian where
        it is positive definite (0: Gauss-Newton always), as the native step's.
    """

    def __init__(self, F: ca.Function, Np: int, Nc: int, Q: npt.ArrayLike, R: float,
                 P: Array, max_iter: int, soft: float = 0.0, exact_from: int = 0) -> None:
        self.Np, self.Nc, self.max_iter, self.exact_from = Np, Nc, max_iter, exact_from
        kind = _FusedEvaluation if Np * Nc <= FUSED_LIMIT else _RolloutEvaluation
        self._call = kind(F, Np, Nc, np.asarray(Q, dtype=float), R, P, soft,
                          exact=exact_from > 0)

    def solve(self, x0: Array, w: Array, x_t: Array, N_t: Array, U0: Array, u,
              N_max: float, deadline: float | None = None, rate: RateLimit | None = None,
              bounds: tuple[Array, Array] | None = None
              ) -> tuple[Array, Array, bool, int, str, float]:
        """Optimal torques from the initial guess ``U0`` (Nc,) for the stage targets ``x_t``
        (Np, 4) and ``N_t`` (Np,), at surge speed ``u`` (m/s; for a model whose last input
        is a vector, that vector) within ``|N| <= N_max`` (N m), the optional rate limit and
        the soft state ``bounds`` (lower, upper), each (4,); iterations stop unconverged once
        ``time.perf_counter()`` passes ``deadline``.

        Returns
        -------
        U (Nc,), X (Np + 1, 4) predicted states, success, iterations, status text, cost.
        """
        U = np.clip(U0, -N_max, N_max) if rate is None else rate_project(U0, N_max, rate)
        values = self._evaluate(x0, w, x_t, N_t, U, u, N_max, bounds)
        if values is None:
            return U, np.full((self.Np + 1, 4), np.nan), False, 0, NOT_FINITE, np.inf
        cost, grad, hess, X, d, kkt = values
        previous = np.inf  # the last QP step's largest torque, N m
        for iteration in range(1, self.max_iter + 1):
            if deadline is not None and time.perf_counter() > deadline:
                return U, X, False, iteration, BUDGET_EXCEEDED, cost
            lower, upper = -N_max - U, N_max - U
            exact = self._exact_hessian(iteration, x0, w, x_t, N_t, U, u, bounds)
            if exact is not None:  # the QP again with it (the fused step was Gauss-Newton's)
                hess, kkt = exact, np.inf
            if rate is not None:
                d, qp_ok = rate_qp(hess, grad, U, N_max, rate)
                if not qp_ok:
                    return U, X, False, iteration, 'QP did not converge', cost
            elif not kkt <= QP_TOLERANCE:  # also catches NaN
                # The compiled QP reports no status: a step that fails the optimality check
                # is recomputed with the NumPy active-set method.
                d, qp_ok = box_qp(hess, grad, lower, upper)
                if not qp_ok:
                    return U, X, False, iteration, 'QP did not converge', cost
            slope, alpha, dmax = float(grad @ d), 1.0, float(np.max(np.abs(d)))
            # Converged: no step left, or none that could lower the cost above rounding.
            if dmax < STEP_TOLERANCE or -slope < 1e-13 * (1.0 + cost):
                return U, X, True, iteration, 'Solve_Succeeded', cost
            last = converged_after(dmax, previous)
            while True:
                trial = np.clip(U + alpha * d, -N_max, N_max)
                values = self._evaluate(x0, w, x_t, N_t, trial, u, N_max, bounds)
                if values is None:
                    return U, X, False, iteration, NOT_FINITE, cost
                if values[0] <= cost + ARMIJO * alpha * slope or alpha < 1e-6:
                    break
                alpha *= 0.5
            if alpha < 1e-6:
                return U, X, False, iteration, 'line search failed', cost
            U, (cost, grad, hess, X, d, kkt) = trial, values
            if last and alpha == 1.0:
                return U, X, True, iteration, 'Solve_Succeeded', cost
            # A contraction is measured between whole steps only (a damped one's size says
            # nothing of the next full step's).
            previous = dmax if alpha == 1.0 else np.inf
        return U, X, False, self.max_iter, 'Maximum_Iterations_Exceeded', cost

    def _evaluate(self, *point) -> list[Array] | None:
        """The cost, gradient, Hessian, prediction and QP step at ``point``; None where the
        prediction overflows: CasADi's QP then refuses its NaN bounds with a RuntimeError
        (a finite disturbance of 1.5e80 did), which the native step reports as a status."""
        try:
            return self._call(*point)
        except RuntimeError as err:
            if 'Ill-posed problem' not in str(err):
                raise
            return None

    def _exact_hessian(self, iteration: int, *point) -> Array | None:
        """The exact Hessian at ``point`` from iteration :attr:`exact_from` on, where it is
        positive definite; else None (the Gauss-Newton one stands)."""
        if not (0 < self.exact_from <= iteration and self._call.exact):
            return None
        hess = self._call.exact_hessian(*point)
        try:
            np.linalg.cholesky(hess)
        except np.linalg.LinAlgError:
            return None
        return hess

    def solve_from(self, previous: Array | None, x0: Array, w: Array, x_t: Array, N_t: Array,
                   u, N_max: float, deadline: float | None = None,
                   rate: RateLimit | None = None, bounds: tuple[Array, Array] | None = None
                   ) -> tuple[Array, Array, bool, int, str]:
        """:meth:`solve` warm from the ``previous`` solution (Nc,) shifted by one period, the
        last input held; or, without one or where the warm start fails (other than at the
        time budget), cold from zero and from both saturations, keeping the cheapest
        converged solution: over long horizons the problem is not convex, and from a zero
        guess alone the paper's first step (Np = 50, Nc = 10) ended in a local minimum twice
        as costly as IPOPT's. (A warm start fails at a leg switch 50 m off the new leg with
        the last torque held for 90 stages; the cold one converges there, as the next step's
        would.) The native step does the same (``sqp_step.c``).

        Returns U (Nc,), X (Np + 1, 4), success, iterations (of every start), status text.
        """
        cold = [np.zeros(self.Nc), np.full(self.Nc, -N_max), np.full(self.Nc, N_max)]
        guesses = [np.concatenate((previous[1:], previous[-1:]))] if previous is not None \
            else cold
        results = [self.solve(x0, w, x_t, N_t, U0, u, N_max, deadline, rate, bounds)
                   for U0 in guesses]
        if previous is not None and not results[0][2] and results[0][4] != BUDGET_EXCEEDED:
            results += [self.solve(x0, w, x_t, N_t, U0, u, N_max, deadline, rate, bounds)
                        for U0 in cold]
        converged = [r for r in results if r[2]] or results
        U, X, success, _, status, _ = min(converged, key=lambda r: r[5])
        return U, X, success, sum(r[3] for r in results), status
