"""Test-wide settings: DDS isolation for every process the tests start, and markers.

DDS stays on this machine: localhost discovery range, shared memory, a Fast DDS profile that
keeps UDP on 127.0.0.1 (auv_domp/runtime/dds.py says what each does), and a ROS domain of its own
for this pytest process so parallel runs never cross-talk. Subprocesses inherit the
environment set here.
"""

import os

import pytest

from auv_domp.runtime.dds import isolated_dds_environment

os.environ.update(isolated_dds_environment(os.environ))


@pytest.fixture
def dds_env() -> dict:
    """Environment for a subprocess that joins this test process's DDS domain."""
    return dict(os.environ)
