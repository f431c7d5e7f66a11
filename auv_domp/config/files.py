"""ROS 2 params files in and out: ``node_name: ros__parameters: ...`` YAML read into a
:class:`~auv_domp.config.schema.Config` as ``--params-file`` reads it (blocks merged in
file order, nested maps as dotted names, no integer for a double), and written back for every
node (``/**``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterator

import yaml

from auv_domp import safe_yaml
from auv_domp.config.errors import ConfigError
from auv_domp.config.schema import Config, config_from_flat, flatten, shown, SPECS


def dump_config(config: Config, path: str | Path, omit: tuple[str, ...] = ()) -> Path:
    """Write ``config`` as a ROS 2 params file that applies to every node (``/**``), without
    the parameters named in ``omit`` (their defaults apply when it is read)."""
    nested: dict[str, dict[str, Any]] = {}
    for name, value in flatten(config).items():
        if value == [] or name in omit:
            continue  # ROS params files cannot hold an empty array; empty is the default
        group, key = name.split('.', 1)
        nested.setdefault(group, {})[key] = value
    path = Path(path)
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': nested}}, sort_keys=False))
    return path


def load_config(path: str | Path, node_name: str | None = None) -> Config:
    """Read a ROS 2 params file (``node: ros__parameters: ...``) into a Config.

    Blocks are merged in file order; a block applies when its key is ``/**``, a wildcard, or
    ends with ``node_name`` (any block when ``node_name`` is None). Nested maps become dotted
    names, as ``--params-file`` does.

    Raises
    ------
    ConfigError
        when the file is missing, is not YAML of that shape, or holds a bad parameter.
    """
    path = Path(path)
    try:
        text = safe_yaml.read(path)
    except FileNotFoundError:
        raise ConfigError(f'{path}: parameter file not found') from None
    except safe_yaml.UnsafeYaml as err:
        raise ConfigError(f'{path}: refused ({err})') from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f'{path}: cannot read parameter file ({err})') from None
    return config_from_text(text, str(path), node_name)


def config_from_text(text: str, source: str, node_name: str | None = None) -> Config:
    """Like :func:`load_config` for the text of a params file; ``source`` names it in errors."""
    path = Path(source)
    try:
        document = safe_yaml.load(text)
    except safe_yaml.UnsafeYaml as err:
        raise ConfigError(f'{path}: refused ({err})') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{path}: not valid YAML ({err})') from None
    values = {}
    for key, block in _param_blocks(document, path):
        if node_name is None or key in ('/**', '**') or key.rstrip('/').endswith(node_name):
            values.update(_flatten_yaml(block))
    values = {name: value for name, value in values.items() if name != 'use_sim_time'}
    _check_yaml_types(values, path)
    return config_from_flat(values, source=str(path))


def _check_yaml_types(values: dict[str, Any], path: Path) -> None:
    """Refuse a YAML integer where the schema has a float, as rclpy does for a params file
    (``--params-file``), so that ``simulate`` and the nodes agree on every file."""
    for name, value in values.items():
        spec = SPECS.get(name)
        if spec is None or spec.kind not in (float, list):
            continue
        items = value if isinstance(value, list) else [value]
        if any(isinstance(v, int) and not isinstance(v, bool) for v in items):
            raise ConfigError(f'{path}: {name} = {shown(value)} must be written with a decimal '
                              f'point (ROS refuses an integer for a double; {spec.description})')


def block_names(path: str | Path) -> list[str]:
    """The node keys of the ``ros__parameters`` blocks of a params file (it must be valid:
    :func:`load_config` first)."""
    document = safe_yaml.load(safe_yaml.read(path))
    return [key for key, _ in _param_blocks(document, Path(path))]


def _param_blocks(document: Any, path: Path) -> Iterator[tuple[str, dict]]:
    """Yield (node key, parameter mapping) for each ``ros__parameters`` block."""
    if not isinstance(document, dict):
        raise ConfigError(f'{path}: expected a mapping "node_name: ros__parameters: ..." '
                          'at the top level')
    blocks = list(_find_blocks(document, path))
    if not blocks:
        raise ConfigError(f'{path}: no "ros__parameters" block found; expected '
                          '"node_name: ros__parameters: ..." or "/**: ros__parameters: ..."')
    yield from blocks


def _find_blocks(document: dict, path: Path, prefix: str = '') -> Iterator[tuple[str, dict]]:
    for key, value in document.items():
        if not isinstance(value, dict):
            continue
        if 'ros__parameters' in value:
            if not isinstance(value['ros__parameters'], dict):
                raise ConfigError(f'{path}: {prefix}{key}.ros__parameters must be a mapping')
            yield f'{prefix}{key}', value['ros__parameters']
        else:
            yield from _find_blocks(value, path, f'{prefix}{key}/')


def _flatten_yaml(block: dict, prefix: str = '') -> dict[str, Any]:
    values = {}
    for key, value in block.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            values.update(_flatten_yaml(value, name + '.'))
        else:
            values[name] = value
    return values
