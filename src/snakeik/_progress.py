"""Progress bars via tqdm when installed (``snakeik[progress]``), silent otherwise."""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import Any, Literal, TypeVar

_T = TypeVar("_T")


def progress(
    iterable: Iterable[_T] | None = None,
    *,
    total: int | None = None,
    desc: str = "",
    disable: bool | None = None,
) -> Any:
    """Wrap ``iterable`` in a tqdm bar (to stderr); a plain pass-through without tqdm.

    Parameters
    ----------
    iterable : iterable, optional
        What to iterate over; without it the bar is updated by hand (``bar.update(k)``).
    total : int, optional
        Expected number of items.
    desc : str
        Label in front of the bar.
    disable : bool, optional
        Hide the bar; default: hidden unless stderr is a terminal.

    Returns
    -------
    tqdm, iterable or a null bar
        Iterate over it, or call ``update(n)`` and ``close()``; without tqdm, ``iterable``
        itself (or an object whose ``update`` and ``close`` do nothing).
    """
    if disable is None:
        disable = not sys.stderr.isatty()
    try:
        from tqdm.auto import tqdm
    except ModuleNotFoundError:
        return iterable if iterable is not None else _Null()
    return tqdm(iterable, total=total, desc=desc, disable=disable, leave=False)


class _Null:
    """A progress bar that shows nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> _Null:
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        return False
