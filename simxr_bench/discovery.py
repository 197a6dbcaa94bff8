"""How the registries find what registers itself (every subpackage's ``spec`` module) and
what a ``"module:attribute"`` name points at.

:func:`import_specs` imports ``<package>.<name>.spec`` for every subpackage ``name`` of
``package`` that has one (:mod:`pkgutil`), so a registry lists no module by hand and no
module imports its registry's members (no import cycle). A leaf: it imports nothing of
the project."""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
from typing import Any


def import_specs(package: str, module: str = "spec") -> list[str]:
    """Import the ``module`` of every subpackage of ``package`` that has one; their names."""
    found = []
    for info in pkgutil.iter_modules(importlib.import_module(package).__path__):
        name = f"{package}.{info.name}.{module}"
        if info.ispkg and importlib.util.find_spec(name) is not None:
            importlib.import_module(name)
            found.append(name)
    return found


def resolve(target: Any) -> Any:
    """The object a ``"module:attribute"`` name points at (anything else is returned as it is)."""
    if not isinstance(target, str):
        return target
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(module), attribute)
