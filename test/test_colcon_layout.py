"""The ``ros2 run`` layout: colcon builds the package into a temporary install."""

from pathlib import Path
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
NODES = ('plant_node', 'observer_node', 'mpc_node')


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    root = tmp_path_factory.mktemp('colcon')
    colcon = Path(sys.executable).with_name('colcon')
    proc = subprocess.run([str(colcon), 'build', '--base-paths', str(REPO), '--packages-select',
                           'auv_domp', '--build-base', str(root / 'build'), '--install-base',
                           str(root / 'install')], cwd=root, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return root / 'install' / 'auv_domp'


def test_executables_where_ros2_run_looks(install):
    for name in NODES:
        exe = install / 'lib' / 'auv_domp' / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'auv_domp').is_file()
    assert (install / 'share' / 'auv_domp' / 'package.xml').is_file()
    assert {p.name for p in (install / 'share' / 'auv_domp' / 'config').glob('*.yaml')} >= {
        'paper.yaml', 'default.yaml'}


def test_installed_mpc_node_starts_and_stops(install, dds_env):
    site = next((install / 'lib').glob('python3*/site-packages'))
    env = {**dds_env, 'PYTHONPATH': f'{site}{os.pathsep}{dds_env.get("PYTHONPATH", "")}',
           'AMENT_PREFIX_PATH': str(install)}
    params = install / 'share' / 'auv_domp' / 'config' / 'paper.yaml'
    proc = subprocess.Popen([str(install / 'lib' / 'auv_domp' / 'mpc_node'), '--ros-args',
                             '--params-file', str(params)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env)
    deadline = time.monotonic() + 60
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if 'nonlinear MPC' in line or time.monotonic() > deadline:
            break
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=20) == 0, ''.join(lines)
    assert any('nonlinear MPC, Ts 1 s, Np 10' in line for line in lines), ''.join(lines)
