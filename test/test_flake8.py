"""Code style: flake8 with the ROS line length (configuration in setup.cfg)."""

from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.linter
def test_flake8():
    proc = subprocess.run([sys.executable, '-m', 'flake8', 'auv_domp', 'test', 'setup.py'],
                          cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
