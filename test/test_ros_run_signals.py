"""``auv-domp run`` killed as a user or a supervisor kills it: SIGTERM takes the Ctrl-C path
(nodes stopped, bag closed, temporary folder removed); after SIGKILL the nodes die with it
and the recorder still closes its bag."""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from auv_domp.recording.reader import BagReader
from auv_domp.recording.writer import BagError

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'paper.yaml'


def node_processes() -> dict[int, str]:
    """pid -> command line of every process started by a run (their params file lies in
    the run's temporary folder)."""
    found = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
        except OSError:
            continue
        if 'auv_domp_run_' in cmdline and 'auv_domp.ros.' in cmdline:
            found[int(entry.name)] = cmdline
    return found


def recorded_odometry(mcap: Path) -> bool:
    """Whether the recording in progress holds odometry from after the start (the file is
    read as a cut one: up to its last complete chunk)."""
    try:
        reader = BagReader(mcap)
        return any(reader.decode(m).header.stamp.sec >= 1 for m in reader.messages({'/odom'}))
    except BagError:
        return False


def start_run(bag: Path) -> tuple[subprocess.Popen, dict[int, str]]:
    exe = Path(sys.executable).with_name('auv-domp')
    proc = subprocess.Popen([str(exe), 'run', '--params', str(CONFIG), '--duration', '1000',
                             '--speed', '1', '--bag', str(bag), '--json'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    deadline = time.monotonic() + 90
    mcap = bag / f'{bag.name}_0.mcap'
    while time.monotonic() < deadline:
        nodes = node_processes()
        # The loop runs once a chunk of messages is in the file (the schemas and the run's
        # parameters are written at its start, before any message).
        if len(nodes) == 4 and mcap.is_file() and recorded_odometry(mcap):
            return proc, nodes
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    proc.kill()
    raise AssertionError('the run did not start recording')


def wait_gone(pids, timeout: float, folder: Path | None = None) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not any(Path(f'/proc/{pid}').exists() for pid in pids):
            return
        time.sleep(0.1)
    running = [p for p in pids if Path(f'/proc/{p}').exists()]
    states = {p: _state(p) for p in running}
    logs = {log.name: log.read_text()[-3000:] for log in sorted(folder.glob('*.log'))} \
        if folder is not None else {}
    raise AssertionError(f'still running: {states}; logs: {logs}')


def _state(pid: int) -> str:
    """The process's state letter and its threads' kernel wait channels (why it is stuck)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
        wchans = [(task / 'wchan').read_text() for task in Path(f'/proc/{pid}/task').iterdir()]
    except OSError as err:
        return str(err)
    return f'{state} {sorted(set(wchans))}'


def workdir(cmdline: str) -> Path:
    params = next(word for word in cmdline.split() if 'auv_domp_run_' in word)
    return Path(params).parent


def test_sigterm_stops_the_nodes_closes_the_bag_and_removes_the_folder(tmp_path):
    bag = tmp_path / 'bag'
    proc, nodes = start_run(bag)
    folder = workdir(next(iter(nodes.values())))
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert 'interrupted' in err and 'Traceback' not in err
    wait_gone(nodes, 5)
    assert (bag / 'metadata.yaml').is_file()
    assert not folder.exists()
    # The metrics of what ran: printed and kept with the bag.
    metrics = json.loads(out)
    assert 0 < metrics['interrupted_at'] < 1000 and metrics['duration'] > 0
    assert json.loads((bag / 'run_metrics.json').read_text())['interrupted_at'] == \
        metrics['interrupted_at']


def test_after_sigkill_the_nodes_die_with_it_and_the_bag_is_closed(tmp_path):
    bag = tmp_path / 'bag'
    proc, nodes = start_run(bag)
    folder = workdir(next(iter(nodes.values())))
    proc.kill()
    proc.communicate(timeout=30)
    wait_gone(nodes, 15, folder)
    assert (bag / 'metadata.yaml').is_file()  # the recorder took SIGTERM as a normal stop
    # The temporary folder outlives a SIGKILL (nothing runs in the killed process).
    subprocess.run(['rm', '-rf', str(folder)], check=True)
