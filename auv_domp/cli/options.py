"""Options that several subcommands share, how they become a Config, and the JSON-or-text
ending of every subcommand that reports figures."""

from __future__ import annotations

import argparse
import contextlib
import json
import re
import sys
from typing import Any, Callable, Iterator

from auv_domp.config import Config, ConfigError, load_config

EXIT_USAGE = 2
"""Exit code of a user's mistake (a bad option, parameter or file)."""

DOMAIN_IDS = (0, 232)
"""ROS_DOMAIN_ID values Fast DDS can map to ports (0 to 101 are safe on Linux)."""


def add_params(parser: argparse.ArgumentParser,
               help: str = 'ROS 2 params file (default: embedded paper scenario)') -> None:
    """``--params FILE``."""
    parser.add_argument('--params', metavar='FILE', help=help)


def add_set(parser: argparse.ArgumentParser) -> None:
    """``--set NAME=VALUE`` (repeatable)."""
    parser.add_argument('--set', action='append', metavar='NAME=VALUE',
                        help='override one parameter, the value as YAML (repeatable), for '
                        'example --set plant.current=[0.0,0.5]')


def add_controller(parser: argparse.ArgumentParser) -> None:
    """``--no-observer`` and ``--controller``."""
    parser.add_argument('--no-observer', action='store_true', help='feed what = 0 to the MPC')
    parser.add_argument('--controller', choices=('nmpc', 'lmpc', 'ilos'),
                        help='override mpc.model (nmpc, lmpc) or use the ILOS baseline')


def add_json(parser: argparse.ArgumentParser) -> None:
    """``--json``."""
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def add_domain_id(parser: argparse.ArgumentParser, help: str) -> None:
    """``--domain-id ID``, a whole number within DOMAIN_IDS."""
    parser.add_argument('--domain-id', type=domain_id, metavar='ID', help=help)


NAMESPACE = re.compile(r'(/[A-Za-z_][A-Za-z0-9_]*)*/?')
"""A ROS namespace: ``/auv1``, ``/fleet/auv1``; ``''`` or ``/``: the root."""


def add_namespace(parser: argparse.ArgumentParser, help: str) -> None:
    """``--namespace NS``, a ROS namespace."""
    parser.add_argument('--namespace', type=namespace, default='', metavar='NS', help=help)


def namespace(text: str) -> str:
    """``--namespace``: an absolute ROS namespace (``/auv1``), without its trailing slash."""
    if not NAMESPACE.fullmatch(text):
        raise argparse.ArgumentTypeError(
            f'{text!r} is not an absolute ROS namespace (for example /auv1: "/" then letters, '
            'digits and underscores, not starting with a digit)')
    return text.rstrip('/')


def domain_id(text: str) -> int:
    """``--domain-id``: a whole number within DOMAIN_IDS."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not DOMAIN_IDS[0] <= value <= DOMAIN_IDS[1]:
        raise argparse.ArgumentTypeError(
            f'{text!r} must be a whole number from {DOMAIN_IDS[0]} to {DOMAIN_IDS[1]} '
            '(0 to 101 are safe on Linux)')
    return value


def config_from_args(args: argparse.Namespace, node_name: str | None = None) -> Config:
    """The Config of ``--params`` (or the embedded defaults) with the overrides of
    ``--no-observer``, ``--controller``, ``--duration`` and ``--set`` applied."""
    config = load_config(args.params, node_name) if args.params else Config()
    overrides: dict[str, Any] = {}
    if getattr(args, 'no_observer', False):
        overrides['observer__enabled'] = False
    if getattr(args, 'controller', None) == 'ilos':
        overrides['guidance__controller'] = 'ilos'
    elif getattr(args, 'controller', None):
        overrides['mpc__model'] = {'nmpc': 'nonlinear', 'lmpc': 'linear'}[args.controller]
    if getattr(args, 'duration', None) is not None:
        overrides['sim__duration'] = args.duration
    for item in getattr(args, 'set', None) or []:
        name, value = _assignment(item)
        overrides[name.replace('.', '__')] = value
    return config.replace(**overrides) if overrides else config


def bag_config(args: argparse.Namespace) -> Config | None:
    """The Config of ``--params`` for a bag command, or None (the bag's stored one)."""
    return load_config(args.params) if getattr(args, 'params', None) else None


@contextlib.contextmanager
def bag_progress(args: argparse.Namespace, desc: str) -> Iterator[Callable[[int, int], None]]:
    """A ``progress(bytes read, file size)`` callback for reading a bag, drawn as a bar on
    stderr (not with ``--json`` or when stderr is not a terminal)."""
    from tqdm import tqdm

    with tqdm(total=0, desc=desc, unit='B', unit_scale=True, unit_divisor=1024, leave=False,
              disable=getattr(args, 'json', False) or None, file=sys.stderr) as bar:
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        yield progress


def emit(args: argparse.Namespace, result: Any, show_text: Callable[[], None]) -> int:
    """Print ``result`` as one JSON object with ``--json``, else call ``show_text``; 0."""
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        show_text()
    return 0


def _assignment(item: str) -> tuple[str, Any]:
    """``NAME=VALUE`` of ``--set``, the value read as YAML (``[0.0, 0.5]``, ``2.0``, ``true``)
    by the same safe reader as files (no aliases, bounded size and depth)."""
    import yaml

    from auv_domp import safe_yaml

    name, sep, text = item.partition('=')
    if not sep or not name:
        raise ConfigError(f'--set {item!r} must be NAME=VALUE, for example '
                          'plant.current=[0.0,0.5]')
    try:
        return name.strip(), safe_yaml.load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f'--set {item!r}: the value is not read ({err})') from None
