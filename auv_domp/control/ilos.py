"""Integral line-of-sight guidance with a PD heading controller: the classic baseline.

ILOS (Borhaug, Pavlov and Pettersen, CDC 2008; Fossen, Handbook of Marine Craft
Hydrodynamics and Motion Control, 2nd ed., section 12.4) steers towards a point a
lookahead distance ``Delta`` ahead on the line, shifted by an integral of the cross-track
error that learns the crab angle a current needs::

    psi_d   = -atan((e + kappa y_int) / Delta)
    dy_int  = Delta e / ((e + kappa y_int)^2 + Delta^2)
    N       = sat(-Kp wrap(psi - psi_d) - Kd r, N_max)

In the path frame of :mod:`auv_domp.model` (``e > 0`` left of the line, ``psi`` relative to
it). A constant current across the line makes ``y_int`` settle where ``psi_d`` is the
crab angle that holds ``e = 0``: zero steady-state error without a disturbance model. The
integral's rate is bounded by ``Delta / (2 |e + kappa y_int|)``, which keeps it from
winding up while far from the line.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from auv_domp.geometry import wrap_angle
from auv_domp.config import IlosParams

Array = npt.NDArray[np.float64]


class Ilos:
    """ILOS + PD controller stepped once per control period.

    Parameters
    ----------
    params : lookahead, integral gain, PD gains.
    N_max : torque limit, N m (the same saturation as the MPC).
    Ts : control period, s; the integral advances by one period per :meth:`step`.

    Attributes
    ----------
    y_int : cross-track integral, m.
    """

    def __init__(self, params: IlosParams, N_max: float, Ts: float) -> None:
        self.params, self.N_max, self.Ts = params, N_max, Ts
        self.y_int = 0.0

    def reset(self) -> None:
        """Forget the integral (a new leg: the crab angle it learnt belongs to the old one)."""
        self.y_int = 0.0

    def desired_heading(self, e: float) -> float:
        """Line-of-sight heading relative to the line for cross-track ``e`` (m), rad."""
        p = self.params
        return -math.atan((e + p.kappa * self.y_int) / p.lookahead)

    def step(self, x: npt.ArrayLike) -> float:
        """Torque (N m, saturated) for the path-frame state ``x = [e, psi, v, r]``; then the
        integral advances over the period."""
        e, psi, _, r = (float(a) for a in x)
        p = self.params
        if not all(math.isfinite(a) for a in (e, psi, r)):
            return 0.0
        psi_d = self.desired_heading(e)
        N = -p.Kp * wrap_angle(psi - psi_d) - p.Kd * r
        shifted = e + p.kappa * self.y_int
        self.y_int += self.Ts * p.lookahead * e / (shifted ** 2 + p.lookahead ** 2)
        return float(np.clip(N, -self.N_max, self.N_max))
