"""Re-exports that a subpackage loads on first use, so that importing one light module of it
(a stability check, a health rule) does not load the estimator, the solvers or CasADi."""

from __future__ import annotations

import importlib
from typing import Any, Callable


Exports = tuple[Callable[[str], Any], Callable[[], list[str]]]


def lazy_exports(package: str, names: dict[str, str]) -> Exports:
    """``__getattr__`` and ``__dir__`` for ``package`` that give ``names[name]``'s ``name``.

    ``names`` maps each public name to the module of ``package`` that defines it.
    """
    def __getattr__(name: str) -> Any:
        module = names.get(name)
        if module is None:
            raise AttributeError(f'module {package!r} has no attribute {name!r}')
        return getattr(importlib.import_module(f'{package}.{module}'), name)

    def __dir__() -> list[str]:
        return sorted(names)

    return __getattr__, __dir__
