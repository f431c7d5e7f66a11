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
    # The package data beside the modules: the native step's driver, the DDS profile.
    site = next((install / 'lib').glob('python3*/site-packages'))
    for name in ('control/sqp_step.c', 'runtime/fastdds_loopback.xml'):
        assert (site / 'auv_domp' / name).is_file(), name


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


# -- Launch files ---------------------------------------------------------------------------
# launch and launch_ros cannot be installed here (launch_ros needs composition_interfaces,
# which has no wheel), so the launch files run against stand-ins that record what they are
# given: every executable, params file and launch argument they name is checked against the
# colcon install. `ros2 launch` itself is not run.

class _Recorded:
    """A launch entity or substitution: its arguments, kept for inspection."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _stub_modules():
    import types
    names = {
        'launch': ['LaunchDescription'],
        'launch.actions': ['DeclareLaunchArgument'],
        'launch.conditions': ['IfCondition', 'UnlessCondition'],
        'launch.substitutions': ['LaunchConfiguration', 'PathJoinSubstitution',
                                 'PythonExpression'],
        'launch_ros': [],
        'launch_ros.actions': ['Node'],
        'launch_ros.substitutions': ['FindPackageShare'],
    }
    modules = {}
    for module, classes in names.items():
        modules[module] = types.ModuleType(module)
        for cls in classes:
            setattr(modules[module], cls, type(cls, (_Recorded,), {}))
    return modules


def _walk(value):
    """Every recorded object inside ``value``."""
    if isinstance(value, _Recorded):
        yield value
        for item in (*value.args, *value.kwargs.values()):
            yield from _walk(item)
    elif isinstance(value, (list, tuple)):
        for item in value:
            yield from _walk(item)
    elif isinstance(value, dict):
        for item in value.values():
            yield from _walk(item)


def _resolve(value, install):
    """A path substitution resolved against the install (FindPackageShare: share/<pkg>)."""
    kind = type(value).__name__
    if kind == 'PathJoinSubstitution':
        return Path(*[_resolve(part, install) for part in value.args[0]])
    if kind == 'FindPackageShare':
        assert value.args[0] == 'auv_domp'
        return install / 'share' / 'auv_domp'
    return value


@pytest.mark.parametrize('name', ['simulation.launch.py', 'controller.launch.py'])
def test_launch_files_name_only_what_the_install_has(install, monkeypatch, name):
    import runpy
    path = install / 'share' / 'auv_domp' / 'launch' / name
    assert path.is_file()
    for module, stub in _stub_modules().items():
        monkeypatch.setitem(sys.modules, module, stub)
    description = runpy.run_path(str(path))['generate_launch_description']()
    entities = list(_walk(description))
    declared = {e.args[0]: e.kwargs for e in entities
                if type(e).__name__ == 'DeclareLaunchArgument'}
    used = {e.args[0] for e in entities if type(e).__name__ == 'LaunchConfiguration'}
    assert used == set(declared), (used, set(declared))
    assert all(kw.get('description') for kw in declared.values())
    params = _resolve(declared['params_file']['default_value'], install)
    assert params.is_file(), params
    nodes = [e.kwargs for e in entities if type(e).__name__ == 'Node']
    for node in nodes:
        assert node['package'] == 'auv_domp'
        exe = install / 'lib' / 'auv_domp' / node['executable']
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    expected = {'simulation.launch.py': {'plant_node', 'observer_node', 'mpc_node',
                                         'recorder_node', 'foxglove_node'},
                'controller.launch.py': {'observer_node', 'mpc_node'}}[name]
    assert {node['executable'] for node in nodes} == expected
    if name == 'controller.launch.py':
        mpc = next(node for node in nodes if node['executable'] == 'mpc_node')
        assert {source for source, _ in mpc['remappings']} == {'odom', 'rudder_torque',
                                                               'rudder_angle'}
