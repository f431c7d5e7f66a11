"""Test-wide settings: DDS isolation for every process the tests start, markers, and two shared
fixtures (a node alone in a context of its own, a benchmark script as a module).

DDS stays on this machine: localhost discovery range, shared memory, a Fast DDS profile that
keeps UDP on 127.0.0.1 (auv_domp/runtime/dds.py says what each does), and a ROS domain of its own
for this pytest process so parallel runs never cross-talk. Subprocesses inherit the
environment set here.

``make test`` runs the suite on two pytest-xdist workers (``-n 2 --dist loadgroup``), each a
process with a domain of its own: the ROS tests (marker ``ros``) in one group, so that one
worker runs them one after the other (two ROS loops at once on two cores would slow both),
while the other worker takes the core's files, each file whole (its module fixtures once).
An xdist worker lowers its CPU priority (``nice`` +10) when it starts its first test that
starts no ROS node. The ROS tests check that the nodes answer each sample in time, and on two
cores the core's simulations beside them took the CPU a node needed at that moment (in CI a
0.36 s gap of mpc_node's commands while it built a new solver; 0.06 s at most alone). Raising
the priority back needs privileges, so a worker stays lowered; the ROS group, the largest, is
handed out first and runs before anything else on its worker.
"""

import importlib.util
import os
from pathlib import Path

import pytest

from auv_domp.runtime.dds import isolated_dds_environment

os.environ.update(isolated_dds_environment(os.environ))


@pytest.fixture
def dds_env() -> dict:
    """Environment for a subprocess that joins this test process's DDS domain."""
    return dict(os.environ)


CORE_NICENESS = 10
"""Niceness of a worker once it runs the core's tests (CPU share about a tenth of a node's
when both want the CPU)."""


def pytest_runtest_setup(item):
    if (os.environ.get('PYTEST_XDIST_WORKER') and item.get_closest_marker('ros') is None
            and os.nice(0) < CORE_NICENESS):
        os.nice(CORE_NICENESS - os.nice(0))


def pytest_collection_modifyitems(config, items):
    """The xdist group of each test: one it names itself (tests that share a computation
    across files), ``ros`` for the ROS tests, else its file."""
    for item in items:
        if item.get_closest_marker('xdist_group'):
            continue
        group = 'ros' if item.get_closest_marker('ros') else item.path.name
        item.add_marker(pytest.mark.xdist_group(group))


@pytest.fixture
def node_alone():
    """A factory of this package's nodes, each in an rclpy context of its own, never spun:
    ``node_alone(NodeClass, config)``; destroyed after the test. Its callbacks are called
    directly (one process, no message exchange)."""
    import rclpy
    from auv_domp.ros.parameters import overrides

    made = []

    def make(cls, config):
        context = rclpy.context.Context()
        rclpy.init(context=context)
        node = cls(context=context, parameter_overrides=overrides(config))
        made.append((node, context))
        return node

    yield make
    for node, context in made:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.fixture
def needs_compiler():
    """Skips a test of the native step where it cannot be built (no C compiler, or
    AUV_DOMP_NO_CODEGEN set): the Python path has tests of its own. With a compiler such a test
    still asserts that the native step is the one used."""
    from auv_domp.control.codegen import compiler
    if compiler() is None:
        pytest.skip('no C compiler: the native step is not built')


@pytest.fixture(scope='session')
def benchmark_script():
    """A loader of ``benchmarks/NAME.py`` as a module (the scripts are not a package)."""
    def load(name: str):
        path = Path(__file__).resolve().parents[1] / 'benchmarks' / f'{name}.py'
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    return load
