"""Closed-loop simulation without ROS: plant, observer and MPC at their own rates.

Per control period ``Ts`` the MPC takes the measured path-frame state and the latest estimate
and returns the torque, held over the period (zero-order hold). Within the period the observer
runs at ``observer.rate`` from the measured state, and the plant integrates at ``plant.dt``.
Samples are logged at the observer rate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import numpy.typing as npt

from auv_domp.geometry import Line
from auv_domp.metrics import compute_metrics
from auv_domp.mpc import Mpc
from auv_domp.observer import DisturbanceObserver
from auv_domp.params import Config
from auv_domp.plant import lumped_disturbance, Plant

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SimResult:
    """Trace of a simulated run.

    Attributes
    ----------
    t : (n,) sample times at the observer rate, s.
    x : (n, 4) measured states [e, psi, v, r].
    N : (n,) applied torque, N m.
    w_hat : (n, 4) disturbance estimate used by the MPC at that time.
    w_true : (4,) the plant's lumped disturbance for the line.
    pose : (n, 3) world pose [X, Y, yaw], m, m, rad.
    solve_times : (K,) solver wall time per control step, s.
    iterations : (K,) solver iterations per control step.
    fallbacks : (K,) True where the step fell back to the previous plan.
    N_max : torque limit, N m.
    """

    t: Array
    x: Array
    N: Array
    w_hat: Array
    w_true: Array
    pose: Array
    solve_times: Array
    iterations: Array
    fallbacks: npt.NDArray[np.bool_]
    N_max: float

    def metrics(self) -> dict[str, Any]:
        """Metrics of the run (see :func:`auv_domp.metrics.compute_metrics`)."""
        return compute_metrics(self.t, self.x, self.N, self.N_max, self.solve_times,
                               int(self.fallbacks.sum()))


def simulate(config: Config, progress: Callable[[float], None] | None = None) -> SimResult:
    """Run the closed loop for ``config.sim.duration`` seconds.

    Parameters
    ----------
    config : validated configuration; ``observer.enabled`` false feeds ``what = 0``.
    progress : optional callback with the fraction done, called once per control step.
    """
    line = Line(tuple(config.line.start), tuple(config.line.end))
    ticks = round(config.mpc.Ts * config.observer.rate)
    period = 1.0 / config.observer.rate
    plant = Plant(config, period=period)
    observer = DisturbanceObserver(config.observer, config.vehicle)
    mpc = Mpc(config.mpc, config.vehicle)
    steps = int(np.ceil(config.sim.duration / config.mpc.Ts - 1e-9))

    n = steps * ticks + 1
    t, x_log, N_log = np.empty(n), np.empty((n, 4)), np.empty(n)
    w_log, pose = np.empty((n, 4)), np.empty((n, 3))
    solve_times, iterations = np.empty(steps), np.empty(steps, dtype=int)
    fallbacks = np.zeros(steps, dtype=bool)
    w_hat = np.zeros(4)
    observer.reset(plant.path_state(line))
    i = 0
    for k in range(steps):
        step = mpc.step(plant.path_state(line), w_hat)
        solve_times[k], iterations[k], fallbacks[k] = (step.solve_time, step.iterations,
                                                       step.fallback)
        states = np.vstack((plant.s, plant.advance(step.N, ticks)[:-1]))
        for j in range(ticks):
            x = line.path_state(*states[j])
            t[i], x_log[i], N_log[i], w_log[i] = (k * ticks + j) * period, x, step.N, w_hat
            pose[i] = states[j, :3]
            estimate = observer.update(x, step.N)
            if config.observer.enabled:
                w_hat = estimate
            i += 1
        if progress is not None:
            progress((k + 1) / steps)
    t[i], x_log[i], N_log[i], w_log[i], pose[i] = (plant.t, plant.path_state(line), N_log[i - 1],
                                                   w_hat, plant.s[:3])
    return SimResult(t=t, x=x_log, N=N_log, w_hat=w_log, w_true=lumped_disturbance(config, line),
                     pose=pose, solve_times=solve_times, iterations=iterations,
                     fallbacks=fallbacks, N_max=mpc.N_max)
