"""DDS isolation settings shared by the run command, the tests and the benchmarks.

Imports no ROS: it only builds environment variables, which must be in place before rclpy is
imported by any process of a run.
"""

from __future__ import annotations

import os
from typing import Mapping

DOMAIN_ID_RANGE = (1, 101)
"""Domain ids handed out for isolated runs (0 is left to the user's own graph)."""


def pick_domain_id(seed: int | None = None) -> int:
    """A ROS_DOMAIN_ID in DOMAIN_ID_RANGE derived from ``seed`` (default: this process id)."""
    low, high = DOMAIN_ID_RANGE
    return low + (os.getpid() if seed is None else seed) % (high - low)


def isolated_dds_environment(base: Mapping[str, str], domain_id: int | None = None
                             ) -> dict[str, str]:
    """Variables that keep DDS traffic on this machine and in a domain of its own.

    ``FASTDDS_BUILTIN_TRANSPORTS=SHM`` makes Fast DDS open no UDP socket at all; the localhost
    discovery range and the rmw choice make the intent explicit. A ``ROS_DOMAIN_ID`` already
    in ``base`` is kept unless ``domain_id`` is given.
    """
    env = {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'FASTDDS_BUILTIN_TRANSPORTS': 'SHM',
        'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
    }
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    else:
        env['ROS_DOMAIN_ID'] = base.get('AUV_DOMP_DOMAIN_ID') or str(pick_domain_id())
    return env
