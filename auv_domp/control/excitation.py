"""Excitation manoeuvres that record identification data: the zig-zag test and a PRBS rudder.

Both command the fin angle ``+-amplitude`` (rad) about a base heading, in the path frame of
:mod:`auv_domp.model` (``e > 0`` left of the line, ``psi`` relative to it)::

    psi_b = -heading_switch * sat(e / corridor, 2)       base heading, rad
    zigzag: the rudder reverses when wrap(psi - psi_b) passes +-heading_switch
    prbs:   the rudder reverses with probability 1/2 every prbs_period, and is forced
            back when wrap(psi - psi_b) leaves +-heading_switch; each reversal draws a new
            level between a quarter of the amplitude and the amplitude (a multi-level
            sequence: at one level the turn rate only takes two values, and the linear
            and quadratic yaw damping cannot be told apart)

Near the line ``psi_b`` is the line's direction and the zig-zag is the standard
ship-manoeuvring test (ITTC, Fossen 2021 section 13.1); at the corridor's edge the base
heading points back towards the line at ``heading_switch``, and beyond it at up to twice
that, which, with the vehicle faster across the line than the current, brings it back into
the corridor without a disturbance model (``sat(z, 2)`` clips ``z`` to ``[-2, 2]``).
A positive fin angle turns the vehicle to port (``r > 0``), as a positive torque does.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from auv_domp.geometry import wrap_angle
from auv_domp.config import ExcitationParams, VehicleParams

KINDS = ('zigzag', 'prbs')
"""The manoeuvres, as ``guidance.controller`` names them."""

PRBS_STREAM = 3
"""Random stream of the PRBS, ``default_rng([excitation.seed, PRBS_STREAM])``."""


class Excitation:
    """A zig-zag or PRBS fin sequence stepped once per control period.

    Parameters
    ----------
    params : amplitude, heading band, corridor, PRBS period and seed.
    kind : ``zigzag`` or ``prbs``.
    vehicle : rudder gain and limit, to turn the fin angle into the torque the controller
        interface carries (``N = k u^2 delta``, so the published fin angle is exact).
    Ts : control period, s.
    fin_rate_limit : largest fin rate, rad/s (``mpc.fin_rate_limit``; 0: none): the fin
        moves at most ``fin_rate_limit Ts`` per period towards the sequence's angle.

    Attributes
    ----------
    sign : present rudder direction, +1 (port) or -1.
    reversals : rudder reversals so far.
    """

    def __init__(self, params: ExcitationParams, kind: str, vehicle: VehicleParams,
                 Ts: float, fin_rate_limit: float = 0.0) -> None:
        if kind not in KINDS:
            raise ValueError(f'kind = {kind!r} must be one of {", ".join(KINDS)}')
        self.params, self.kind, self.vehicle = params, kind, vehicle
        self.hold = max(1, round(params.prbs_period / Ts))
        self.sign = 1.0
        self.level = 1.0
        self.reversals = 0
        self._rng = np.random.default_rng([params.seed, PRBS_STREAM])
        self._k = 0
        self._move = fin_rate_limit * Ts  # rad per period, 0: unbounded
        self._delta = 0.0  # the fin angle of the last period, rad

    def base_heading(self, e: float) -> float:
        """Heading the manoeuvre is centred on for cross-track ``e`` (m), rad."""
        p = self.params
        return -p.heading_switch * max(-2.0, min(2.0, e / p.corridor))

    def fin_angle(self, x: npt.ArrayLike) -> float:
        """Fin angle for the path-frame state ``x = [e, psi, v, r]``, rad; advances the
        sequence by one period."""
        e, psi = float(x[0]), float(x[1])
        if not (math.isfinite(e) and math.isfinite(psi)):
            return 0.0
        p = self.params
        relative = wrap_angle(psi - self.base_heading(e))
        sign = self.sign
        if self.kind == 'prbs' and self._k % self.hold == 0 and self._rng.random() < 0.5:
            sign = -sign
        if relative >= p.heading_switch:
            sign = -1.0
        elif relative <= -p.heading_switch:
            sign = 1.0
        if sign != self.sign:
            self.reversals += 1
            if self.kind == 'prbs':
                self.level = self._rng.uniform(0.25, 1.0)
        self.sign = sign
        self._k += 1
        delta = sign * self.level * min(p.amplitude, self.vehicle.delta_max)
        if self._move > 0.0:
            delta = min(max(delta, self._delta - self._move), self._delta + self._move)
        self._delta = delta
        return delta

    def step(self, x: npt.ArrayLike, u: float) -> float:
        """Torque (N m) that the fin angle of :meth:`fin_angle` gives at speed ``u`` (m/s),
        within ``N_max(u)``."""
        return self.vehicle.fin_torque(self.fin_angle(x), u)
