"""Lazy attribute access to subpackages and re-exported names, so ``import snakeik`` stays cheap."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from typing import Any


def lazy_submodules(
    package: str, names: Iterable[str], exports: Mapping[str, str] | None = None
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package`` that import ``names`` on first access.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : iterable of str
        Submodule names reachable as attributes without an explicit import.
    exports : mapping of str to str, optional
        Names re-exported from submodules (name -> submodule path below ``package``, dotted),
        imported on first access and then kept in the package's namespace.

    Returns
    -------
    getattr, dir : callable
        Assign them to the package's ``__getattr__`` and ``__dir__``.
    """
    lazy = frozenset(names)
    reexports = dict(exports or {})
    module = importlib.import_module(package)

    def __getattr__(name: str) -> Any:
        if name in reexports:
            value = getattr(importlib.import_module(f"{package}.{reexports[name]}"), name)
            setattr(module, name, value)
            return value
        if name in lazy:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(vars(module)) | lazy | set(reexports))

    return __getattr__, __dir__
