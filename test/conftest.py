"""Test-wide settings: DDS isolation for every process the tests start, and markers.

DDS stays on this machine: localhost discovery range, shared memory, a Fast DDS profile that
keeps UDP on 127.0.0.1 (auv_domp/runtime/dds.py says what each does), and a ROS domain of its own
for this pytest process so parallel runs never cross-talk. Subprocesses inherit the
environment set here.

``make test`` runs the suite on two pytest-xdist workers (``-n 2 --dist loadgroup``), each a
process with a domain of its own: the ROS tests (marker ``ros``) in one group, so that one
worker runs them one after the other (two ROS loops at once on two cores would slow both),
while the other worker takes the core's files, each file whole (its module fixtures once).
"""

import os

import pytest

from auv_domp.runtime.dds import isolated_dds_environment

os.environ.update(isolated_dds_environment(os.environ))


@pytest.fixture
def dds_env() -> dict:
    """Environment for a subprocess that joins this test process's DDS domain."""
    return dict(os.environ)


def pytest_collection_modifyitems(config, items):
    """The xdist group of each test: one it names itself (tests that share a computation
    across files), ``ros`` for the ROS tests, else its file."""
    for item in items:
        if item.get_closest_marker('xdist_group'):
            continue
        group = 'ros' if item.get_closest_marker('ros') else item.path.name
        item.add_marker(pytest.mark.xdist_group(group))
