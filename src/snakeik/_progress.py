"""Progress bars via tqdm when installed (``snakeik[progress]``), silent otherwise."""

from __future__ import annotations

import sys


def progress(iterable=None, *, total=None, desc: str = "", disable: bool | None = None):
    """Wrap ``iterable`` in a tqdm bar (to stderr); a plain pass-through without tqdm."""
    if disable is None:
        disable = not sys.stderr.isatty()
    try:
        from tqdm.auto import tqdm
    except ModuleNotFoundError:
        return iterable if iterable is not None else _Null()
    return tqdm(iterable, total=total, desc=desc, disable=disable, leave=False)


class _Null:
    def update(self, n=1):
        pass

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
