"""YAML read without surprises: a bounded size, no aliases and a bounded depth.

No params file, stored prior or bag metadata needs an alias, and a few hundred bytes of
nested aliases (a "billion laughs" file) expand to gigabytes in any YAML loader that follows
them; a file of brackets nested a million deep exhausts the parser's recursion. Every YAML
that auv_domp reads from a user or a bag goes through :func:`load`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

MAX_CHARS = 4 << 20
"""Largest YAML text read, characters (4 Mi; the parameter files here are a few kB)."""


class UnsafeYaml(yaml.YAMLError):
    """The text was refused before it was parsed in full; the message says why."""


class _Loader(yaml.SafeLoader):
    """SafeLoader that refuses an alias instead of following it."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise UnsafeYaml(f'YAML aliases are not accepted (*{event.anchor} on line '
                             f'{event.start_mark.line + 1}): write the values out')
        return super().compose_node(parent, index)


def load(text: str, max_chars: int = MAX_CHARS) -> Any:
    """The document of ``text``, as ``yaml.safe_load`` gives it.

    Raises
    ------
    UnsafeYaml
        for a text longer than ``max_chars``, an alias, or nesting too deep to parse.
    yaml.YAMLError
        for text that is not YAML.
    """
    if len(text) > max_chars:
        raise UnsafeYaml(f'more than {max_chars} characters ({len(text)})')
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader
    except RecursionError:
        raise UnsafeYaml('nested too deep to read') from None


def read(path: str | Path, max_chars: int = MAX_CHARS) -> str:
    """The text of the file ``path``, at most ``max_chars`` characters: a longer file (or a
    device that never ends) raises UnsafeYaml without being read in full.

    Raises
    ------
    UnsafeYaml
        when the file holds more; OSError and UnicodeDecodeError as ``open`` and ``read``.
    """
    with open(path, encoding='utf-8') as stream:
        text = stream.read(max_chars + 1)
    if len(text) > max_chars:
        raise UnsafeYaml(f'more than {max_chars} characters')
    return text
