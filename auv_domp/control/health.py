"""Whether the controller can steer at all, judged from its recent steps.

A single fallback is a WARN (the previous plan carries on); a controller that has not solved
for many steps in a row, or whose solves take longer than its control period, steers with a
stale plan or a zero command indefinitely: that is an ERROR on /diagnostics, whatever the
reason (an impossible ``mpc.time_budget``, a horizon too long for the machine).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

FAILING_STEPS = 10
"""Consecutive failed steps after which the controller is reported as not steering."""

MIN_STEPS = 5
"""Steps needed before the solve time is judged against the period."""


def controller_health(successes: Sequence[bool], solve_times: Sequence[float],
                      period: float) -> str | None:
    """Why the controller cannot steer, or None.

    Parameters
    ----------
    successes : whether each recent step solved, oldest first.
    solve_times : wall time of each recent step, s.
    period : the control period, s.
    """
    failing = 0
    for success in reversed(successes):
        if success:
            break
        failing += 1
    if failing >= FAILING_STEPS:
        return (f'controller not steering: the last {failing} steps failed, every command is '
                'the fallback')
    if len(solve_times) >= MIN_STEPS:
        median = float(np.median(solve_times))
        if median > period:
            return (f'controller cannot keep its period: median solve {median * 1e3:.0f} ms > '
                    f'mpc.Ts = {period * 1e3:.0f} ms')
    return None
