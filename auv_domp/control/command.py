"""The last guard of every command that leaves the controller, whoever computed it (the MPC,
ILOS, an excitation) and however it is sent (the step's own, held between steps, repeated on
stale odometry): saturated at ``N_max(u)``, the torque the fin gives at the speed of the
moment, and, with ``mpc.fin_rate_limit``, moved no faster than the fin may move.

A command computed at one speed and held while the vehicle slows would otherwise ask for more
torque than the fin can give (a torque-commanded actuator would take it). The rate limit
bounds the fin set-point: it moves at most ``rate (t - t_set)`` from the set-point last
changed at ``t_set``, which is the bound the MPC's plan already keeps per period
(``|N_i+1 - N_i| <= k u^2 rate Ts``), so a planned command passes unchanged. The stern
planes' moment goes through the same guard (:class:`SternPlane`, ``vertical.stern_rate_limit``).
"""

from __future__ import annotations

from dataclasses import dataclass

from auv_domp.config import VehicleParams, VerticalParams

TOLERANCE = 1e-9
"""A command beyond its bound by less than this (N m, rad) passes as it is: the solvers keep
their bounds to their own tolerance."""


@dataclass(frozen=True)
class Command:
    """A command as it leaves the controller.

    Attributes
    ----------
    N : torque, N m, within [-N_max, N_max].
    delta : the fin angle that gives it at the speed, rad, within +-delta_max.
    N_max : the limit applied, N m.
    limited : True when the command asked was changed.
    """

    N: float
    delta: float
    N_max: float
    limited: bool


@dataclass(frozen=True)
class SternPlane:
    """The stern planes as the fin of a :class:`CommandLimiter`: the pitch moment (N m) in
    the place of the rudder's torque, ``M_max(u)`` and ``stern_max`` as its limits."""

    vertical: VerticalParams

    def n_max_at(self, u: float) -> float:
        return self.vertical.n_max_at(u)

    def fin_angle(self, M: float, u: float) -> float:
        return self.vertical.fin_angle(M, u)

    def fin_torque(self, delta: float, u: float) -> float:
        return self.vertical.stern_moment(delta, u)


class CommandLimiter:
    """Limits each command at ``N_max(u)`` and (``fin_rate_limit`` > 0, rad/s) the fin rate,
    for the rudder (``vehicle`` a VehicleParams) or the stern planes (a :class:`SternPlane`).

    Attributes
    ----------
    limited : commands changed so far.
    last : the last command, or None.
    """

    def __init__(self, vehicle: VehicleParams, fin_rate_limit: float = 0.0) -> None:
        self.vehicle = vehicle
        self.rate = fin_rate_limit
        self.limited = 0
        self.last: Command | None = None
        self._set: tuple[float, float] | None = None  # (fin set-point rad, time s)

    def limit(self, N: float, u: float, t: float) -> Command:
        """The command to send for the torque ``N`` (N m) asked at speed ``u`` (m/s) and time
        ``t`` (s, the command's stamp)."""
        vehicle = self.vehicle
        N_max = vehicle.n_max_at(u)
        sent = min(max(N, -N_max), N_max) if N == N else 0.0  # NaN: no torque
        delta = vehicle.fin_angle(sent, u)
        if self.rate > 0.0 and self._set is not None:
            delta_set, t_set = self._set
            if t < t_set:  # a source that restarted its clock: a new time base
                t_set = t
            move = self.rate * (t - t_set)
            if abs(delta - delta_set) > move + TOLERANCE:
                delta = delta_set + (move if delta > delta_set else -move)
                sent = min(max(vehicle.fin_torque(delta, u), -N_max), N_max)
                delta = vehicle.fin_angle(sent, u)
        changed = abs(sent - N) > TOLERANCE or N != N
        if self._set is None or abs(delta - self._set[0]) > TOLERANCE:
            self._set = (delta, t)
        self.limited += changed
        self.last = Command(float(sent), float(delta), float(N_max), changed)
        return self.last

    def centred(self, u: float, t: float) -> Command:
        """The zero command of a controller that stops commanding (the fin centred at once,
        whatever the rate limit: the set-point is the controller's last word)."""
        self._set = (0.0, t)
        self.last = Command(0.0, 0.0, float(self.vehicle.n_max_at(u)), False)
        return self.last

    def continue_from(self, other: 'CommandLimiter') -> None:
        """Carry the fin set-point of ``other`` (a rebuilt controller moves on from where the
        fin is)."""
        self._set, self.last = other._set, other.last
