"""Whether the sampled high-gain observer's estimation error decays: the error dynamics of
one channel, ``d/dt [ex, ew] = [[-h1, 1], [-h2, 0]] [ex, ew]`` with ``h1 = a1 / eps`` and
``h2 = a2 / eps^2``, stepped over one observer period exactly (matrix exponential) or by
forward-Euler sub-steps, and the spectral radius of that step (spec 'High-gain disturbance
observer').

A leaf of NumPy only, so that checking a parameter file needs no estimator, model
or CasADi; ``params`` is anything with the fields of ``ObserverParams`` (``a1``, ``a2``,
``eps`` per channel, ``rate`` Hz, ``method``, ``substeps``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

CHANNELS = ('e', 'psi', 'v', 'r')
"""The observer's channels, in the order of the per-channel parameters."""
MAX_SUBSTEPS = 1 << 20
"""Upper end of the sub-step search for an unstable Euler setting."""


def error_matrix(h1: float, h2: float) -> Array:
    """Continuous error dynamics of one channel, (2, 2): ``[[-h1, 1], [-h2, 0]]``."""
    return np.array([[-h1, 1.0], [-h2, 0.0]])


def gains(params: Any) -> tuple[Array, Array]:
    """Per-channel injection gains ``h1 = a1 / eps`` (1/s) and ``h2 = a2 / eps^2`` (1/s^2)."""
    eps = np.asarray(params.eps)
    return np.asarray(params.a1) / eps, np.asarray(params.a2) / eps ** 2


def spectral_radius(params: Any) -> Array:
    """Spectral radius of each channel's discrete error transition over one observer period,
    (4,). Exact discretisation: the eigenvalues of ``expm(A T)`` are ``exp(lambda T)``, so the
    radius is ``exp(max Re(lambda) T)``; Euler sub-steps: ``max |1 + lambda T / s|^s``."""
    h1, h2 = gains(params)
    period = 1.0 / params.rate
    radius = np.empty(len(CHANNELS))
    for i in range(len(CHANNELS)):
        lambdas = np.linalg.eigvals(error_matrix(h1[i], h2[i]))
        if params.method == 'exact':
            radius[i] = np.exp(np.max(lambdas.real) * period)
        else:
            step = np.abs(1.0 + lambdas * period / params.substeps)
            radius[i] = np.max(step) ** params.substeps
    return radius


def discrete_stability_problem(params: Any, group: str = 'observer',
                               channels: tuple[str, ...] = CHANNELS) -> str | None:
    """Why these observer settings are not asymptotically stable at their rate, or None.

    The text names the channel, its gains, the spectral radius and the fix; ``group`` is the
    parameter group of the gains (``vertical`` for the vertical plane's, whose channels are
    ``channels``), the rate and the method are always the observer's.
    """
    radius = spectral_radius(params)
    for i in np.flatnonzero(radius >= 1.0 - 1e-9):
        needed = _euler_substeps_needed(params, i)
        return (f'{group}.eps[{i}] = {params.eps[i]:g} s ({channels[i]} channel, a1 = '
                f'{params.a1[i]:g}, a2 = {params.a2[i]:g}) is unstable at observer.rate = '
                f'{params.rate:g} Hz with method {params.method} and {params.substeps} '
                f'sub-steps (spectral radius {radius[i]:.3g} >= 1); set observer.substeps >= '
                f'{needed}, raise {group}.eps, or use observer.method: exact')
    return None


def _euler_substeps_needed(params: Any, channel: int) -> int:
    h1, h2 = gains(params)
    lambdas = np.linalg.eigvals(error_matrix(h1[channel], h2[channel]))
    period = 1.0 / params.rate
    substeps = 1
    while (np.max(np.abs(1.0 + lambdas * period / substeps)) >= 1.0 - 1e-9
           and substeps < MAX_SUBSTEPS):
        substeps *= 2
    return substeps
