"""Real-time scheduling of a node's threads (``ros.thread_priority``).

As ros2_control's controller_manager does for its update thread: SCHED_FIFO at the given
priority when the process may (root, CAP_SYS_NICE, or an ``rtprio`` limit in
/etc/security/limits.conf), otherwise a warning and the normal scheduler. Every thread of the
process is raised, the DDS receive threads with the executor's, because an odometry sample
waits for both; a worker that may compute for seconds (the MPC's controller builder, the
compiler it starts) lowers itself with :func:`normal_scheduling` first. A real-time thread that
spins would hold a core: the kernel's RT throttling (``sched_rt_runtime_us``, 95 % by default)
is what then leaves the rest of the machine its share.
"""

from __future__ import annotations

import os

NEEDS = 'SCHED_FIFO needs root, CAP_SYS_NICE or an rtprio limit (/etc/security/limits.conf)'
UNAVAILABLE = 'SCHED_FIFO is not available on this platform'


def raise_priority(priority: int) -> str | None:
    """Put every thread of this process at SCHED_FIFO ``priority`` (1-99); 0 leaves the
    scheduler alone. Returns None, or why it could not (the threads are then unchanged or,
    on a partial failure, reset)."""
    if priority <= 0:
        return None
    if not hasattr(os, 'sched_setscheduler'):
        return UNAVAILABLE
    threads = [int(tid) for tid in os.listdir('/proc/self/task')]
    try:
        for tid in threads:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            except ProcessLookupError:
                pass  # the thread ended since the listing
    except OSError as err:
        for tid in threads:
            try:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            except OSError:
                pass
        return f'{err.strerror}: {NEEDS}'
    return None


def normal_scheduling() -> None:
    """The calling thread back on the normal scheduler (its children inherit it)."""
    if hasattr(os, 'sched_setscheduler'):
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass


def fifo_refused(priority: int) -> str | None:
    """Why this user may not run threads at SCHED_FIFO ``priority``, or None: tried on the
    calling thread, which is put back on the normal scheduler."""
    if not hasattr(os, 'sched_setscheduler'):
        return UNAVAILABLE
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as err:
        return f'{err.strerror}: {NEEDS}'
    normal_scheduling()
    return None
