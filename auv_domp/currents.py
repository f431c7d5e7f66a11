"""Sea current models of the simulated plant (``plant.current_model``), world frame, m/s.

- ``constant``: ``c = plant.current`` (the paper).
- ``sinusoidal``: ``c(t) = c0 + a sin(2 pi t / T)`` per axis, ``T = plant.current_period``.
- ``gauss_markov``: ``c(t) = c0 + g(t)`` with ``dg = -g / tau dt + noise`` per axis, sampled
  exactly at the plant period: ``g+ = phi g + a sqrt(1 - phi^2) xi``, ``phi = exp(-T / tau)``,
  ``xi ~ N(0, 1)``, so ``a`` is the stationary standard deviation and ``tau =
  plant.current_tau`` the correlation time. Starts at ``g = 0``; seeded by ``plant.seed``.
- ``field``: ``c(x, y) = c0 + [a_x sin(2 pi y / L), a_y sin(2 pi x / L)]``, a steady field
  that changes with position (``L = plant.current_wavelength``; divergence-free).

``c0 = plant.current`` and ``a = plant.current_amplitude`` throughout.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from auv_domp.config import PlantParams

Array = npt.NDArray[np.float64]

CURRENT_STREAM = 1
"""Random stream of the Gauss-Markov current, ``default_rng([plant.seed, CURRENT_STREAM])``."""


class CurrentModel:
    """The current of ``plant`` sampled once per plant period.

    Parameters
    ----------
    plant : plant parameters (model, mean, amplitude, period, tau, wavelength, seed).
    period : sample period of :meth:`at`, s.
    """

    def __init__(self, plant: PlantParams, period: float) -> None:
        self.kind = plant.current_model
        self.mean = np.array(plant.current, dtype=float)
        self.amplitude = np.array(plant.current_amplitude, dtype=float)
        self.plant, self.period = plant, period
        self._rng = np.random.default_rng([plant.seed, CURRENT_STREAM])
        self._phi = math.exp(-period / plant.current_tau)
        self._g = np.zeros(2)
        self._k = 0

    @property
    def is_constant(self) -> bool:
        """True when the current never changes."""
        return self.kind == 'constant' or not np.any(self.amplitude)

    def at(self, k: int, x: float, y: float) -> Array:
        """Current at the start of period ``k`` (time ``k * period``) at (x, y), m/s.

        Gauss-Markov samples must be asked for in order (k = 0, 1, 2, ...); the others may
        be asked in any order.
        """
        if self.kind == 'sinusoidal':
            return self.mean + self.amplitude * math.sin(2.0 * math.pi * k * self.period
                                                         / self.plant.current_period)
        if self.kind == 'gauss_markov':
            while self._k < k:
                xi = self._rng.standard_normal(2)
                self._g = self._phi * self._g + self.amplitude * math.sqrt(
                    1.0 - self._phi ** 2) * xi
                self._k += 1
            return self.mean + self._g
        if self.kind == 'field':
            phase = 2.0 * math.pi / self.plant.current_wavelength
            return self.mean + self.amplitude * np.array([math.sin(phase * y),
                                                          math.sin(phase * x)])
        return self.mean.copy()
