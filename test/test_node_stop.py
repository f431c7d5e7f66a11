"""A node whose way out hangs after SIGTERM still ends (``auv_domp/ros/node_main.py``).

Seen in the suite: a recorder still running 15 s after its parent ``auv-domp run`` was
SIGKILLed, and an observer stuck in ``destroy_node`` after peers had been SIGKILLed. The
node below hangs in its ``destroy_node`` on purpose, once where the stop watchdog
(faulthandler) sees it and once where it does not (as in the DDS library's static
destructors, after the interpreter has gone)."""

from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from auv_domp.ros.node_main import EXIT_DEADLINE, STOP_TIMEOUT

pytestmark = [pytest.mark.ros, pytest.mark.slow]

HANGING_NODE = textwrap.dedent('''
    import faulthandler, sys, time
    from pathlib import Path
    from rclpy.node import Node
    from auv_domp.ros.node_main import run_node

    class Hanging(Node):
        def __init__(self):
            super().__init__('hanging_node')
            self.create_timer(0.05, lambda: Path(sys.argv[1]).touch())

        def destroy_node(self):
            if sys.argv[2] == 'unwatched':
                faulthandler.cancel_dump_traceback_later()
            time.sleep(120)

    sys.exit(run_node(Hanging))
''')


@pytest.mark.parametrize('where, code, within', [
    ('watched', 1, STOP_TIMEOUT), ('unwatched', -signal.SIGALRM, EXIT_DEADLINE)])
def test_a_node_stuck_on_its_way_out_ends_anyway(tmp_path, dds_env, where, code, within):
    spinning = tmp_path / 'spinning'
    proc = subprocess.Popen([sys.executable, '-c', HANGING_NODE, str(spinning), where],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dds_env)
    try:
        deadline = time.monotonic() + 60
        while not spinning.exists():
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        start = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=within + 10)
        took = time.monotonic() - start
    finally:
        proc.kill()
    assert proc.returncode == code, out
    assert within - 0.5 < took < within + 5, took
    if where == 'watched':     # the watchdog says where it hung
        assert 'Timeout' in out and 'destroy_node' in out, out
    assert not Path(f'/proc/{proc.pid}').exists()
