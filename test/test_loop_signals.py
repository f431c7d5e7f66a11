"""SIGINT and SIGTERM during ``auv-domp run`` are taken between spins (``auv_domp/ros/loop.py``).

Seen in CI: a SIGTERM that landed while rclpy converted a message raised KeyboardInterrupt
inside the conversion, which pybind11 turned into ``RuntimeError: Unable to convert call
argument '0'``, and the run died with a traceback (exit 1) instead of stopping its nodes
(exit 130). The executor below stands for that spin: it gets the signal and then runs more
Python code, as a message's setters do.
"""

import os
import signal

import pytest

from auv_domp.ros import loop


class SignalledExecutor:
    """An executor whose spin is hit by ``sig`` halfway through."""

    def __init__(self, sig: signal.Signals):
        self.sig = sig
        self.spins_finished = 0

    def spin_once(self, timeout_sec: float) -> None:
        os.kill(os.getpid(), self.sig)
        sum(range(10_000))  # Python code after the signal, where the handler would run
        self.spins_finished += 1


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_a_spin_stops_the_run_after_that_spin(sig):
    executor = SignalledExecutor(sig)
    before = signal.getsignal(sig)
    with loop._signals_as_stop_request():
        with pytest.raises(KeyboardInterrupt):
            loop._spin_until(executor, lambda: False, 10.0, {}, {}, 'a test')
    assert executor.spins_finished == 1
    assert signal.getsignal(sig) is before
    # The request ends with the run: a later wait in this process is not interrupted by it.
    assert not loop._stop_requested.is_set()


def test_the_bounded_final_wait_is_not_interrupted():
    executor = SignalledExecutor(signal.SIGTERM)
    with loop._signals_as_stop_request():
        loop._spin_until(executor, lambda: executor.spins_finished >= 3, 10.0, {}, {},
                         'the final command', required=False, interruptible=False)
    assert executor.spins_finished == 3
