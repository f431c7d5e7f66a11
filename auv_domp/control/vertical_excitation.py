"""The vertical zig-zag: the stern planes at ``+-vertical.zigzag_amplitude``, reversed when the
pitch passes ``+-vertical.zigzag_pitch`` about a base pitch that points back into the depth
corridor ``+-vertical.zigzag_corridor`` about the reference (``vertical.controller: zigzag``).

It is the horizontal zig-zag of :mod:`auv_domp.control.excitation` turned into the vertical
plane: ``e_z > 0`` (above the reference) is ``e > 0`` (left of the line), and pitching up
(``-theta_r``) is turning to port, so the same sequence drives the stern planes with the sign
turned (a positive stern-plane angle pitches the nose down)::

    theta_b = zigzag_pitch * sat(e_z / zigzag_corridor, 2)      base pitch, rad
    the stern plane reverses when theta_r - theta_b passes +-zigzag_pitch
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy.typing as npt

from auv_domp.config import ExcitationParams, VerticalParams
from auv_domp.control.excitation import Excitation


@dataclass(frozen=True)
class _SternPlanes:
    """The stern planes as the fin an :class:`Excitation` drives: their limit and moment."""

    params: VerticalParams

    @property
    def delta_max(self) -> float:
        return self.params.stern_max

    def fin_torque(self, delta: float, u: float) -> float:
        return self.params.stern_gain * u ** 2 * delta


class VerticalZigzag:
    """The vertical zig-zag, stepped once per vertical control period.

    Parameters
    ----------
    params : the ``vertical`` group (``zigzag_*``, the stern-plane gain and limit).
    Ts : control period, s.
    """

    def __init__(self, params: VerticalParams, Ts: float) -> None:
        self.params = params
        self.excitation = Excitation(
            ExcitationParams(amplitude=params.zigzag_amplitude,
                             heading_switch=params.zigzag_pitch,
                             corridor=params.zigzag_corridor),
            'zigzag', _SternPlanes(params), Ts)

    @property
    def reversals(self) -> int:
        """Stern-plane reversals so far."""
        return self.excitation.reversals

    def step(self, x: npt.ArrayLike, u: float) -> tuple[float, float]:
        """(moment N m, stern-plane angle rad) for the vertical path state ``x = [e_z,
        theta_r, w, q]`` at surge speed ``u`` (m/s)."""
        delta = -self.excitation.fin_angle([x[0], -x[1]])
        return self.params.stern_gain * u ** 2 * delta, delta
