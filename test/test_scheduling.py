"""ros.thread_priority: every thread of a process at SCHED_FIFO, or a reason and no change."""

import os
import subprocess
import sys
import textwrap

from auv_domp.runtime.scheduling import fifo_refused, raise_priority

PROBE = textwrap.dedent('''
    import os, threading
    from auv_domp.runtime.scheduling import normal_scheduling, raise_priority
    started = threading.Event()
    stop = threading.Event()
    def worker():
        started.set()
        stop.wait()
    thread = threading.Thread(target=worker)
    thread.start()
    started.wait()
    why_not = raise_priority(10)
    policies = {int(t): os.sched_getscheduler(int(t)) for t in os.listdir('/proc/self/task')}
    normal_scheduling()
    print(repr((why_not, sorted(set(policies.values())), os.sched_getscheduler(0))))
    stop.set()
''')


def test_priority_zero_changes_nothing():
    assert raise_priority(0) is None
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def test_every_thread_is_raised_or_none_and_the_reason_is_given():
    out = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                         check=True).stdout
    why_not, policies, after = eval(out)  # noqa: S307 - our own probe's repr
    if fifo_refused(10) is None:
        assert why_not is None
        assert policies == [os.SCHED_FIFO]  # the worker thread too
    else:
        assert 'CAP_SYS_NICE' in why_not
        assert policies == [os.SCHED_OTHER]
    assert after == os.SCHED_OTHER  # normal_scheduling put the calling thread back
