"""DDS isolation settings shared by the run command, the tests and the benchmarks.

Imports no ROS: it only builds environment variables, which must be in place before rclpy is
imported by any process of a run.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import tempfile
from typing import Mapping

FASTDDS_PROFILE = Path(__file__).with_name('fastdds_loopback.xml')
"""Fast DDS profile of isolated runs: UDP limited to 127.0.0.1."""

DOMAIN_ID_RANGE = (1, 101)
"""Domain ids handed out for isolated runs (0 is left to the user's own graph)."""


CLAIMS = Path(tempfile.gettempdir()) / 'auv_domp_domains'
"""One lock file per domain id: a process that picked an id holds its lock while it lives."""

_claimed: list = []  # the open lock files of this process's claims


def pick_domain_id(seed: int | None = None) -> int:
    """A ROS_DOMAIN_ID in DOMAIN_ID_RANGE that no other living process of this machine picked:
    the first free from the one ``seed`` (default: this process id) gives, claimed for this
    process's life (a lock on its file in :data:`CLAIMS`; two test workers and a run each
    derived theirs from their process ids, and two such ids met once in CI: the run's nodes
    took the other test's lifecycle transitions). When every id is held, the derived one."""
    low, high = DOMAIN_ID_RANGE
    start = (os.getpid() if seed is None else seed) % (high - low)
    for k in range(high - low):
        domain = low + (start + k) % (high - low)
        if _claim(domain):
            return domain
    return low + start


def _claim(domain: int) -> bool:
    """Lock ``domain``'s claim for this process; False when another holds it (or the claims
    cannot be written here)."""
    try:
        CLAIMS.mkdir(exist_ok=True)
        handle = open(CLAIMS / f'{domain}.lock', 'a')
    except OSError:
        return False
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return False
    _claimed.append(handle)
    return True


def isolated_dds_environment(base: Mapping[str, str], domain_id: int | None = None
                             ) -> dict[str, str]:
    """Variables that keep DDS traffic on this machine and in a domain of its own.

    The localhost discovery range sends discovery to 127.0.0.1 only (no multicast). With it,
    rmw_fastrtps (Jazzy, ``participant.cpp``) ignores ``FASTDDS_BUILTIN_TRANSPORTS=SHM``: it
    installs shared memory plus a UDP transport of its own, which listened on 0.0.0.0 and
    announced every interface's address. ``FASTRTPS_DEFAULT_PROFILES_FILE`` adds
    :data:`FASTDDS_PROFILE`, a UDP transport limited to 127.0.0.1, so that the participants
    listen on and announce loopback only; rmw's transport still opens its send sockets on
    every interface and sends to 127.0.0.1 (docs/ros.md 'Running the nodes'). SHM stays set for
    any participant created outside rmw's localhost path. The domain: ``domain_id``, else
    ``AUV_DOMP_DOMAIN_ID`` from ``base``, else :func:`pick_domain_id` (a ``ROS_DOMAIN_ID``
    in ``base`` is replaced: an inherited one would put every run of a test process in one
    domain).
    """
    env = {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'FASTDDS_BUILTIN_TRANSPORTS': 'SHM',
        'FASTRTPS_DEFAULT_PROFILES_FILE': str(FASTDDS_PROFILE),
        'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
    }
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    else:
        env['ROS_DOMAIN_ID'] = base.get('AUV_DOMP_DOMAIN_ID') or str(pick_domain_id())
    return env
