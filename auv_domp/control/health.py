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


OK, WARN, ERROR = 0, 1, 2
"""Status levels, as diagnostic_msgs/DiagnosticStatus numbers them."""


def controller_status(*, odom_stale: bool, stale_command: str, health: str | None,
                      step_status: str | None, fallback: bool, infeasible: str | None,
                      estimate_stale: bool, estimate_fallback: str, clamped: bool,
                      rejection: str | None, lifecycle: str = 'active',
                      error: str = '') -> tuple[int, str]:
    """The level and message of the controller's status: the gravest condition first.

    Parameters
    ----------
    lifecycle : the managed node's state; only an active controller commands, and the rest
        of the ladder applies to it alone.
    error : why the last transition failed ('' for none): ERROR while unconfigured by it.
    odom_stale : odometry older than ``safety.odom_timeout``; ``stale_command`` is then sent.
    health : why the controller cannot steer (:func:`controller_health`), or None.
    step_status : the last step's solver status, None before the first step.
    fallback : the last step fell back to the previous plan.
    infeasible : the feasibility monitor's reason when the line cannot be held, or None.
    estimate_stale : the disturbance estimate is stale; ``estimate_fallback`` plans instead.
    clamped : an estimate was clamped to ``safety.w_bound`` since the last status.
    rejection : the last odometry rejection when one happened since the last status.
    """
    if lifecycle != 'active':
        if error and lifecycle == 'unconfigured':
            return ERROR, f'unconfigured after an error: {error}'
        return OK, f'{lifecycle}: not commanding'
    if odom_stale:
        return ERROR, f'odometry stale: {stale_command} command'
    if health is not None:
        return ERROR, health
    if step_status is None:
        return WARN, 'waiting for odometry'
    if fallback:
        return WARN, f'fallback: {step_status}'
    if infeasible is not None:
        return WARN, infeasible
    if estimate_stale:
        return WARN, f'estimate stale: {estimate_fallback} model'
    if clamped:
        return WARN, 'disturbance estimate beyond safety.w_bound: clamped'
    if rejection is not None:
        return WARN, f'odometry rejected: {rejection}'
    return OK, step_status
