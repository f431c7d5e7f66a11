"""The core library imports no ROS: a fresh interpreter imports every core module."""

from pathlib import Path
import subprocess
import sys

PACKAGE = Path(__file__).resolve().parents[1] / 'auv_domp'


def core_modules():
    top = [f'auv_domp.{p.stem}' for p in PACKAGE.glob('*.py') if p.stem != '__init__']
    recording = [f'auv_domp.recording.{p.stem}' for p in (PACKAGE / 'recording').glob('*.py')
                 if p.stem != '__init__']
    return sorted(top + recording)


def test_core_modules_import_no_ros():
    modules = core_modules()
    assert 'auv_domp.mpc' in modules and 'auv_domp.recording.writer' in modules
    code = ('import sys\n' + ''.join(f'import {m}\n' for m in modules)
            + 'bad = [m for m in sys.modules if m.split(".")[0] in '
              '("rclpy", "rosidl_runtime_py", "nav_msgs", "geometry_msgs", "std_msgs")]\n'
              'print(bad); sys.exit(1 if bad else 0)\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
