"""The standard install route resolves: every key of package.xml has a rosdep rule for Jazzy's
platforms (Ubuntu noble, Debian bookworm) or names a package that Jazzy releases, and every
runtime requirement of setup.py and every ROS interface the code imports is covered by a key.

The rules are vendored from ros/rosdistro (test/data/rosdep.yaml says which commit)."""

import ast
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ElementTree

import yaml

REPO = Path(__file__).resolve().parents[1]
DATA = yaml.safe_load((REPO / 'test' / 'data' / 'rosdep.yaml').read_text())
PLATFORMS = {'ubuntu': 'noble', 'debian': 'bookworm'}

REQUIREMENT_KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'pyyaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm', 'quadprog': 'quadprog-pip',
    'casadi': 'casadi-pip', 'mcap-ros2-support': 'mcap-ros2-support',
    # rosdistro has no rule for mcap alone, nor for its compressors (zstandard, lz4):
    # mcap-ros2-support's pip install brings them.
    'mcap': 'mcap-ros2-support', 'zstandard': 'mcap-ros2-support', 'lz4': 'mcap-ros2-support',
}
"""The key that installs each requirement of setup.py's install_requires."""


def package_keys(kind: str = 'depend') -> dict[str, str]:
    """Every dependency key of package.xml, with its tag (exec_depend, test_depend...)."""
    root = ElementTree.parse(REPO / 'package.xml').getroot()
    return {element.text.strip(): element.tag for element in root
            if element.tag.endswith(kind)}


def resolves(key: str, os_name: str, codename: str) -> bool:
    """Whether the vendored rule of ``key`` installs something on that platform."""
    rule = DATA['rules'].get(key, {}).get(os_name)
    if isinstance(rule, list):
        return bool(rule)
    if isinstance(rule, dict):
        if 'pip' in rule:
            return True
        chosen = rule.get(codename, rule.get('*'))
        return bool(chosen)
    return False


def install_requires() -> list[str]:
    """The distribution names of setup.py's install_requires."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    call = next(node for node in ast.walk(tree) if isinstance(node, ast.Call)
                and getattr(node.func, 'id', '') == 'setup')
    value = next(k.value for k in call.keywords if k.arg == 'install_requires')
    return [re.split(r'[<>=!~ ]', item.value)[0].lower() for item in value.elts]


def test_every_key_resolves_for_jazzy_platforms():
    unresolved = [f'{key} ({os_name} {codename})' for key in package_keys()
                  if key not in DATA['jazzy_packages']
                  for os_name, codename in PLATFORMS.items()
                  if not resolves(key, os_name, codename)]
    assert not unresolved, f'no rosdep rule: {unresolved}'


def test_every_runtime_requirement_is_covered_by_an_exec_key():
    keys = {key for key, tag in package_keys().items() if tag == 'exec_depend'}
    missing = [name for name in install_requires() if REQUIREMENT_KEYS.get(name) not in keys]
    assert not missing, f'install_requires without a rosdep key: {missing}'


DISTRIBUTIONS = {'yaml': 'pyyaml', 'mcap_ros2': 'mcap-ros2-support', 'do_mpc': 'do-mpc',
                 'foxglove': 'foxglove-sdk'}
"""The distribution of each imported module whose name differs."""


def declared() -> set[str]:
    """The distribution names of setup.py's install_requires and extras."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    call = next(node for node in ast.walk(tree) if isinstance(node, ast.Call)
                and getattr(node.func, 'id', '') == 'setup')
    extras = next(k.value for k in call.keywords if k.arg == 'extras_require')
    items = [item for group in extras.values for item in group.elts]
    return set(install_requires()) | {re.split(r'[<>=!~ ]', item.value)[0].lower()
                                      for item in items}


def test_every_module_the_code_imports_is_declared():
    # A module imported directly must not come only as another package's dependency (the
    # bag reader imported zstandard, which only mcap declared).
    imported = set()
    for path in (REPO / 'auv_domp').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.module
                     and node.level == 0 else [])
            imported |= {name.split('.')[0] for name in names}
    third_party = {name for name in imported - set(sys.stdlib_module_names) - {'auv_domp'}
                   if not (name == 'rclpy' or name.endswith(('_msgs', '_srvs', '_interfaces')))}
    missing = sorted(name for name in third_party
                     if DISTRIBUTIONS.get(name, name) not in declared())
    assert third_party and not missing, f'imported but not declared in setup.py: {missing}'


def test_every_ros_interface_the_code_imports_is_an_exec_key():
    keys = {key for key, tag in package_keys().items() if tag == 'exec_depend'}
    imported = set()
    for path in (REPO / 'auv_domp').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                top = node.module.split('.')[0]
                if top == 'rclpy' or top.endswith(('_msgs', '_srvs', '_interfaces')):
                    imported.add(top)
    assert imported and imported <= keys, sorted(imported - keys)
    assert imported <= set(DATA['jazzy_packages']), sorted(imported - set(DATA['jazzy_packages']))


def test_what_the_launch_files_import_is_an_exec_key():
    keys = {key for key, tag in package_keys().items() if tag == 'exec_depend'}
    imported = {node.module.split('.')[0] for path in (REPO / 'launch').glob('*.launch.py')
                for node in ast.walk(ast.parse(path.read_text()))
                if isinstance(node, ast.ImportFrom) and node.module}
    assert imported == {'launch', 'launch_ros'} and imported <= keys, imported - keys
