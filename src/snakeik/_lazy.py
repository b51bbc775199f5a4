"""Lazy attribute access to subpackages, so ``import snakeik`` stays cheap."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable
from types import ModuleType


def lazy_submodules(
    package: str, names: Iterable[str]
) -> tuple[Callable[[str], ModuleType], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package`` that import ``names`` on first access.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : iterable of str
        Submodule names reachable as attributes without an explicit import.

    Returns
    -------
    getattr, dir : callable
        Assign them to the package's ``__getattr__`` and ``__dir__``.
    """
    lazy = frozenset(names)
    module = importlib.import_module(package)

    def __getattr__(name: str) -> ModuleType:
        if name in lazy:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(vars(module)) | lazy)

    return __getattr__, __dir__
