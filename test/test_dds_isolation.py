"""DDS stays on this machine: what a node started with the isolated environment
(``auv_domp/runtime/dds.py``, set for every test process in conftest.py) opens and announces.

rmw_fastrtps' localhost range installs a UDP transport of its own whose send sockets are
bound on every interface; the profile keeps every receiving socket, and so every locator the
participant announces, on 127.0.0.1."""

import os
from pathlib import Path
import socket
import struct
import subprocess
import time

import pytest

from auv_domp.config import Config, dump_config
from auv_domp.ros.loop import node_command

pytestmark = pytest.mark.ros

RTPS_PORT_BASE, RTPS_DOMAIN_GAIN = 7400, 250
"""The RTPS well-known ports of domain d lie in [7400 + 250 d, 7400 + 250 (d + 1))."""


def udp_sockets(pid: int) -> list[tuple[str, int]]:
    """(local IPv4 address, port) of every UDP socket the process holds."""
    inodes = set()
    for fd in Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith('socket:['):
            inodes.add(target[8:-1])
    found = []
    for line in Path(f'/proc/{pid}/net/udp').read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            address, port = fields[1].split(':')
            found.append((socket.inet_ntoa(struct.pack('<I', int(address, 16))), int(port, 16)))
    return found


def test_a_node_listens_on_loopback_only(tmp_path, dds_env):
    params = dump_config(Config(), tmp_path / 'params.yaml')
    proc = subprocess.Popen(node_command('observer_node', params), env=dds_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 30
        while not udp_sockets(proc.pid):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.2)
        time.sleep(1.0)   # every transport registered
        sockets = udp_sockets(proc.pid)
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    domain = int(dds_env['ROS_DOMAIN_ID'])
    low = RTPS_PORT_BASE + RTPS_DOMAIN_GAIN * domain
    well_known = [(a, p) for a, p in sockets if low <= p < low + RTPS_DOMAIN_GAIN]
    assert well_known and all(a == '127.0.0.1' for a, _ in well_known), sockets
    # Beyond loopback only the kernel's ephemeral send sockets of rmw's own UDP transport.
    first, last = map(int, Path('/proc/sys/net/ipv4/ip_local_port_range').read_text().split())
    assert all(first <= p <= last for a, p in sockets if a != '127.0.0.1'), sockets


def test_processes_alive_at_once_never_pick_the_same_domain():
    # pick_domain_id derives an id from the process id: two living processes whose ids give
    # the same one (as a test worker and a run once did in CI) now get different ids, the
    # second the next free one (the claim is a lock the process holds while it lives).
    import sys
    code = ('import sys, time; from auv_domp.runtime.dds import pick_domain_id; '
            'print(pick_domain_id(seed=1000), flush=True); sys.stdin.read()')
    first = subprocess.Popen([sys.executable, '-c', code], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        held = int(first.stdout.readline())
        second = subprocess.run([sys.executable, '-c', code], input='', capture_output=True,
                                text=True, timeout=60)
        assert int(second.stdout) != held
    finally:
        first.communicate('', timeout=60)
