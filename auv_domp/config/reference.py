"""The parameter reference, ``docs/parameters.md``, written from the schema so that it cannot
drift from it (``auv-domp params --markdown``; a test compares the file with the output)."""

from __future__ import annotations

import dataclasses
from typing import Any

from auv_domp.config.schema import Config, SPECS

HEADER = '''# Parameters

Generated from the schema (`auv_domp/config/schema.py`) by `auv-domp params --markdown >
docs/parameters.md`; do not edit by hand. One schema serves the YAML files, the simulator and
the nodes. Files are ROS 2 params files; `/**: ros__parameters:` applies to every node, and
each node declares the groups it uses (`ros2 param list /mpc_node`). Floats need a decimal
point (rclpy refuses an integer for a double). "restart" marks a parameter that a running
node cannot change (read-only). Rules across parameters (`mpc.Nc <= mpc.Np`, an observer rate
that is a whole multiple of the control rate, a plant step that divides the observer period,
a stable observer at its rate, distinct line ends, waypoint and speed pairs) are in
`auv_domp/config/rules.py`.
'''


def _value(value: Any) -> str:
    """A default as a params file writes it (a float with its decimal point)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, list):
        return '[' + ', '.join(_value(v) for v in value) + ']'
    if isinstance(value, float):
        text = f'{value:.6g}'
        return text if any(c in text for c in '.en') else text + '.0'
    return str(value)


def _cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def markdown() -> str:
    """The reference: one table per parameter group, in declaration order."""
    lines = [HEADER]
    for group in dataclasses.fields(Config):
        doc = (group.default_factory.__doc__ or '').strip().split('\n\n')[0]  # type: ignore
        lines += [f'## `{group.name}`', '', ' '.join(doc.split()), '',
                  '| parameter | default | range | change | description |',
                  '|---|---|---|---|---|']
        for name, spec in SPECS.items():
            if name.split('.')[0] != group.name:
                continue
            length = f', {spec.length} values' if spec.length else ''
            lines.append(f'| `{name}` | {_cell(_value(spec.default))} | '
                         f'{_cell(spec.range_text())}{length} | '
                         f'{"restart" if spec.read_only else "live"} | '
                         f'{_cell(spec.description)} |')
        lines.append('')
    return '\n'.join(lines)
