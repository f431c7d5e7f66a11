"""The core library imports no ROS: a fresh interpreter imports every core module, found by
walking the package (all but ``auv_domp.ros``), so that a moved module cannot drop out of the
check. Reading a params file loads no solver."""

from pathlib import Path
import pkgutil
import subprocess
import sys

import auv_domp

PACKAGE = Path(auv_domp.__file__).resolve().parent

CORE_MODULES = 88
"""Modules of the core (packages' ``__init__`` included): a move or a new module changes it,
and this test with it."""


def core_modules():
    names = [info.name for info in pkgutil.walk_packages([str(PACKAGE)], 'auv_domp.')]
    return sorted(['auv_domp'] + [name for name in names
                                  if not name.startswith('auv_domp.ros')
                                  and not name.endswith('__main__')])


def _run(code):
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)


def test_core_modules_import_no_ros():
    modules = core_modules()
    assert len(modules) == CORE_MODULES, modules
    assert {'auv_domp.control.mpc', 'auv_domp.estimation.observer', 'auv_domp.config.schema',
            'auv_domp.recording.writer', 'auv_domp.cli.run'} <= set(modules)
    code = ('import sys\n' + ''.join(f'import {m}\n' for m in modules)
            + 'bad = [m for m in sys.modules if m.split(".")[0] in '
              '("rclpy", "rosidl_runtime_py", "nav_msgs", "geometry_msgs", "std_msgs")]\n'
              'print(bad); sys.exit(1 if bad else 0)\n')
    proc = _run(code)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_a_params_file_is_read_without_casadi_or_the_estimator():
    config = PACKAGE.parent / 'config' / 'paper.yaml'
    proc = _run('import sys\n'
                'from auv_domp.params import Config, load_config\n'
                f'load_config({str(config)!r}); Config()\n'
                'print(sorted(m for m in sys.modules if m.split(".")[0] == "casadi" or m in '
                '("auv_domp.model", "auv_domp.estimation.observer", "scipy.linalg")))\n')
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == '[]'
