"""Message definitions in rosbag2's concatenated ``ros2msg`` form, and RIHS01 type hashes.

rosbag2 Jazzy stores, for each topic type, the root ``.msg`` text verbatim, followed by every
type it depends on, depth first, each once: a newline, a line of 80 ``=``, ``MSG: pkg/Type``
and that type's text. Dependencies are the non-primitive field types as written in the text
(an unqualified ``Pose`` inside geometry_msgs means ``geometry_msgs/Pose``), visited in sorted
order. Readers such as ``rosbags`` recompute the type hash from this text, so it must match.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path
import re
import sys

DELIMITER = '=' * 80

PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                        'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'})

# A field type at the start of a line, optionally with an array suffix, then whitespace.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')


class DefinitionError(LookupError):
    """A message definition could not be found in any share folder."""


def share_dirs() -> list[Path]:
    """Folders searched for ``<pkg>/msg/<Type>.msg``: the ament prefixes, then this prefix."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [Path(p) / 'share' for p in prefixes]


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], parts[1]
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    raise DefinitionError(f'message type {type_name!r} is not pkg/msg/Type')


@functools.lru_cache(maxsize=None)
def _file(type_name: str, suffix: str) -> Path:
    package, name = _split(type_name)
    for share in share_dirs():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    raise DefinitionError(f'no {name}{suffix} for {type_name} under '
                          + ', '.join(str(s) for s in share_dirs()))


def dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a ``.msg`` text, qualified, sorted, without repeats."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


def full_text(type_name: str) -> str:
    """The concatenated definition of ``type_name`` (``pkg/msg/Type``) as rosbag2 writes it."""
    seen: set[str] = set()

    def expand(name: str) -> str:
        text = _file(name, '.msg').read_text()
        out = text
        for dep in dependencies(text, _split(name)[0]):
            if dep not in seen:
                seen.add(dep)
                out += f'\n{DELIMITER}\nMSG: {dep}\n' + expand(dep)
        return out

    return expand(type_name)


def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash of ``type_name`` from its installed ``.json``."""
    data = json.loads(_file(type_name, '.json').read_text())
    package, name = _split(type_name)
    wanted = f'{package}/msg/{name}'
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == wanted:
            return entry['hash_string']
    raise DefinitionError(f'no type hash for {wanted} in {_file(type_name, ".json")}')
