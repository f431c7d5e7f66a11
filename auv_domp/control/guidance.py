"""Guidance: from the vehicle's world state and the disturbance estimate to the rudder torque.

One object for the simulator and the MPC node. Per control period :meth:`Guidance.step`

1. switches legs by the route's rule (:mod:`auv_domp.route`),
2. turns the estimate into the active leg's ``w`` (the current across a new leg comes from
   the :class:`~auv_domp.route.CurrentMemory` until the observer has seen it),
3. checks feasibility: the steady-state torque that holds the leg under ``w`` against
   ``N_max`` (:func:`feasibility`), reported once it has held for
   ``safety.feasibility_delay``,
4. runs the controller: the MPC with per-stage targets that follow the route around the next
   corner, the ILOS baseline, or an excitation manoeuvre (:mod:`auv_domp.control.excitation`) that
   records identification data.

Everything speed-dependent (the prediction model, ``N_max(u)``, the target, the stage points
ahead) takes the surge speed of the step: the measured one when the caller gives it, else the
nominal ``vehicle.u``. Below ``safety.min_speed`` the rudder has no authority: the step
commands zero torque and says so in its status.

Across a corner: the reference point of stage ``i`` lies ``i Ts u`` metres ahead along the
route. On the active leg its target is the leg's steady state; on a later leg it is that
leg's steady state expressed in the active leg's frame, ``e_t`` the point's cross-track
offset and ``psi_t`` the leg's relative direction plus its crab angle, so the MPC starts the
turn before the switch instead of after it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import time

import numpy as np
import numpy.typing as npt

from auv_domp.control.excitation import Excitation, KINDS as EXCITATIONS
from auv_domp.geometry import wrap_angle
from auv_domp.control.ilos import Ilos
from auv_domp.model import steady_state
from auv_domp.control.mpc import Mpc, MpcStep
from auv_domp.config import Config, VehicleParams
from auv_domp.route import CurrentMemory, LegTracker, Route

Array = npt.NDArray[np.float64]


def controller_label(config: Config) -> str:
    """Name of the configured controller for tables and figures: DO-MPC, DO-LMPC, MPC
    without observer, LMPC without observer, ILOS, zig-zag or PRBS."""
    labels = {'ilos': 'ILOS', 'zigzag': 'zig-zag', 'prbs': 'PRBS'}
    if config.guidance.controller in labels:
        return labels[config.guidance.controller]
    kind = 'MPC' if config.mpc.model == 'nonlinear' else 'LMPC'
    return f'DO-{kind}' if config.observer.enabled else f'{kind} without observer'


@dataclass(frozen=True)
class Feasibility:
    """Whether the active line can be held in the estimated disturbance.

    Attributes
    ----------
    feasible : the steady-state torque is within the limit.
    N_ss : steady-state torque that holds the line, N m (nan when no heading holds it).
    N_max : torque limit, N m.
    reason : empty when feasible, else why the line cannot be held.
    """

    feasible: bool
    N_ss: float
    N_max: float
    reason: str


def feasibility(w: npt.ArrayLike, vehicle: VehicleParams, u: float | None = None
                ) -> Feasibility:
    """The feasibility monitor: can the line be held under the lumped disturbance ``w`` at
    surge speed ``u`` (m/s, default the nominal one)?"""
    N_max = vehicle.N_max if u is None else vehicle.n_max_at(u)
    try:
        _, N_ss = steady_state(w, vehicle, u)
    except ValueError as err:
        return Feasibility(False, float('nan'), N_max, str(err))
    if abs(N_ss) > N_max:
        return Feasibility(False, N_ss, N_max,
                           f'holding the line needs {N_ss:.2f} N m of rudder torque, beyond '
                           f'N_max = {N_max:.2f} N m: the line cannot be held in this current')
    return Feasibility(True, N_ss, N_max, '')


@dataclass(frozen=True)
class GuidanceStep:
    """One control period's decision.

    Attributes
    ----------
    N : torque to apply, N m, within [-N_max, N_max].
    x : (4,) path-frame state [e, psi, v, r] on the active leg.
    w : (4,) disturbance used, for the active leg.
    leg : active leg index.
    feasibility : the monitor's verdict for the active leg.
    mpc : the controller's step: the MPC's, or for ILOS and the excitations one with the
        controller's name as status, zero iterations and its computing time as
        ``solve_time``.
    u : surge speed of the step, m/s.
    """

    N: float
    x: Array
    w: Array
    leg: int
    feasibility: Feasibility
    mpc: MpcStep
    u: float = float('nan')


class Guidance:
    """Route following with the configured controller (``guidance.controller``).

    Parameters
    ----------
    config : validated configuration.
    """

    def __init__(self, config: Config) -> None:
        self.config = config
        self.route = Route.from_config(config)
        self.tracker = LegTracker(self.route)
        self.memory = CurrentMemory()
        controller = config.guidance.controller
        self.mpc = Mpc(config.mpc, config.vehicle) if controller == 'mpc' else None
        self.ilos = Ilos(config.ilos, config.vehicle.N_max, config.mpc.Ts) \
            if controller == 'ilos' else None
        self.excitation = Excitation(config.excitation, controller, config.vehicle,
                                     config.mpc.Ts, config.mpc.fin_rate_limit
                                     ) if controller in EXCITATIONS else None
        self.N_max = config.vehicle.N_max
        self._infeasible_for = 0.0  # s the raw verdict has been 'cannot hold'
        self._verdict: Feasibility | None = None  # the monitor's last verdict

    def follow(self, config: Config) -> None:
        """Fly the route of ``config`` from its first leg (a route received at run time, the
        rest of ``config`` as in force): the controller is kept, the world current
        remembered; nothing is rebuilt."""
        self.config = config
        self.route = Route.from_config(config)
        self.tracker = LegTracker(self.route)
        if self.ilos is not None:
            self.ilos.reset()

    @property
    def leg(self):
        """The active leg (a :class:`~auv_domp.geometry.Line`)."""
        return self.tracker.leg

    def track(self, X: float, Y: float) -> bool:
        """Apply the switching rule at world position (X, Y), m; True when the leg changed."""
        switched = self.tracker.update(X, Y)
        if switched and self.ilos is not None:
            self.ilos.reset()
        return switched

    def leg_disturbance(self, w_hat: npt.ArrayLike, estimate_leg: int | None = None) -> Array:
        """``w_hat`` estimated in the frame of leg ``estimate_leg`` (default, or a leg this
        route does not have: the active one) as the active leg's ``w``; the estimate's ``w1``
        updates the current memory."""
        legs = self.route.legs
        known = estimate_leg is not None and 0 <= estimate_leg < len(legs)
        source = legs[estimate_leg] if known else self.leg
        return self.memory.carry(w_hat, source, self.leg)

    def step(self, s: npt.ArrayLike, w_hat: npt.ArrayLike,
             estimate_leg: int | None = None, u: float | None = None,
             estimated: bool = True) -> GuidanceStep:
        """Torque for the world state ``s = [X, Y, yaw, v, r]`` (m, m, rad, m/s, rad/s) and the
        estimate ``w_hat`` (4,) made on leg ``estimate_leg`` (default: the active leg), at the
        surge speed ``u`` (m/s; default the nominal ``vehicle.u``). ``estimated`` False: ``w_hat``
        is a fallback for a missing estimate, which says nothing of feasibility."""
        X, Y, yaw, v, r = (float(a) for a in s)
        u = self.config.vehicle.u if u is None else float(u)
        self.track(X, Y)
        w = self.leg_disturbance(w_hat, estimate_leg)
        x = self.leg.path_state(X, Y, yaw, v, r)
        if not u >= self.config.safety.min_speed:
            step = self._simple_step(x, 0.0, f'surge speed {u:.2f} m/s below safety.min_speed '
                                     f'= {self.config.safety.min_speed:g} m/s: no rudder '
                                     'authority, zero torque', 0.0, u, success=False)
            verdict = Feasibility(True, float('nan'), 0.0, '')
            if self.mpc is not None:
                self.mpc.applied(0.0, u)
            return GuidanceStep(0.0, x, w, self.tracker.index, verdict, step, u)
        verdict = self._monitor(feasibility(w, self.config.vehicle, u), estimated)
        N_max = self.config.vehicle.n_max_at(u)
        if self.mpc is None:
            start = time.perf_counter()
            if self.ilos is not None:
                N = float(np.clip(self.ilos.step(x), -N_max, N_max))
            else:
                N = self.excitation.step(x, u)
            step = self._simple_step(x, N, self.config.guidance.controller,
                                     time.perf_counter() - start, u)
            return GuidanceStep(N, x, w, self.tracker.index, verdict, step, u)
        corners = self.config.guidance.predict_corners and not self.route.is_single_line
        targets = self.stage_targets(X, Y, w, u) if corners else None
        step = self.mpc.step(x, w, targets, u)
        return GuidanceStep(step.N, x, w, self.tracker.index, verdict, step, u)

    def _simple_step(self, x: Array, N: float, status: str, seconds: float, u: float,
                     success: bool = True) -> MpcStep:
        """The step record of a controller without a prediction (ILOS, excitation, none)."""
        return MpcStep(N=N, success=success, status=status, fallback=not success,
                       solve_time=seconds, iterations=0, x_pred=x[None, :],
                       N_pred=np.array([N]), u=u, N_max=self.config.vehicle.n_max_at(u))

    def _monitor(self, verdict: Feasibility, estimated: bool = True) -> Feasibility:
        """The verdict once it has held for ``safety.feasibility_delay``; before that an
        infeasible verdict is reported feasible (with its ``N_ss``). A step without a current
        estimate (``estimated`` False) repeats the last verdict: the nominal model's
        ``w = 0`` would otherwise read as 'feasible' and restart the delay."""
        if not estimated and self._verdict is not None:
            return self._verdict
        self._infeasible_for = 0.0 if verdict.feasible else self._infeasible_for + \
            self.config.mpc.Ts
        if not (verdict.feasible or self._infeasible_for > self.config.safety.feasibility_delay):
            verdict = dataclasses.replace(verdict, feasible=True, reason='')
        self._verdict = verdict
        return verdict

    def continue_from(self, other: 'Guidance') -> None:
        """Take over the active leg and the current memory of ``other`` (a rebuild after a
        parameter change must not restart the route); a new route starts at its first leg,
        with the world current remembered."""
        same = self.route.legs == other.route.legs
        self.tracker.index = min(other.tracker.index, len(self.route.legs) - 1) if same else 0
        self.tracker.switches = other.tracker.switches
        self.memory.c = other.memory.c.copy()
        if self.mpc is not None and other.mpc is not None and other.mpc.last_command:
            self.mpc.applied(*other.mpc.last_command)

    def stage_targets(self, X: float, Y: float, w: Array, u: float | None = None
                      ) -> tuple[Array, Array]:
        """Per-stage MPC targets (x_t (Np, 4), N_t (Np,)) along the route from (X, Y), in the
        active leg's frame (module docstring), at surge speed ``u`` (m/s, default nominal)."""
        u = self.config.vehicle.u if u is None else u
        mpc, legs, index = self.config.mpc, self.route.legs, self.tracker.index
        leg = legs[index]
        along = leg.along_track(X, Y)
        x_t, N_t = np.empty((mpc.Np, 4)), np.empty(mpc.Np)
        cache: dict[int, tuple[Array, float]] = {}
        for i in range(mpc.Np):
            px, py, j = self.route.point_ahead(index, along, (i + 1) * mpc.Ts * u)
            if j not in cache:
                w_j = w.copy()
                w_j[0] = w[0] if j == index else self.memory.across(legs[j])
                cache[j] = self.mpc.target(w_j, u)
            target, N_t[i] = cache[j]
            x_t[i] = target
            if j != index:
                x_t[i, 0] = leg.cross_track(px, py)
                x_t[i, 1] += wrap_angle(legs[j].angle - leg.angle)
        return x_t, N_t
