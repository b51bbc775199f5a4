"""Progress on stderr: a tqdm bar on a terminal, a line every few seconds in a log or CI.

One mechanism for every long loop of the library and the command line.  :func:`progress`
decides what to show from its ``disable`` argument and from the process-wide *mode*:

* ``"terminal"`` (the library's default): a tqdm bar when stderr is a terminal, nothing otherwise;
* ``"auto"`` (what the ``snakeik`` command sets): a bar on a terminal, otherwise one line every
  :func:`interval_s` seconds, such as ``ik exact: 30,000/100,000 (30%) in 12 s, ETA 28 s``;
* ``"off"`` (``snakeik ... --no-progress``): nothing.

A loop that ends before the first interval prints nothing; one that printed lines prints a
last line when it finishes.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import sys
import time
from collections.abc import Iterable, Iterator
from typing import Any, Literal, TypeVar

_T = TypeVar("_T")

#: Seconds between two progress lines when stderr is not a terminal.
DEFAULT_INTERVAL_S = 5.0

#: Environment variable overriding :data:`DEFAULT_INTERVAL_S` (seconds, a positive number).
INTERVAL_ENV = "SNAKEIK_PROGRESS_INTERVAL"

Mode = Literal["terminal", "auto", "off"]
_MODES = ("terminal", "auto", "off")
_mode: Mode = "terminal"

#: A plain decimal numeral (no ``1_0``, ``0x10``, ``inf``).
_NUMERAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def interval_s() -> float:
    """Seconds between two progress lines: ``$SNAKEIK_PROGRESS_INTERVAL``, else :data:`DEFAULT_INTERVAL_S`.

    Raises
    ------
    ValueError
        Naming the variable, when it is set to anything but a positive finite number.
    """
    text = os.environ.get(INTERVAL_ENV, "").strip()
    if not text:
        return DEFAULT_INTERVAL_S
    try:
        value = float(text) if _NUMERAL.fullmatch(text) else math.nan
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{INTERVAL_ENV} must be a positive number of seconds, got {text!r}")
    return value


def get_mode() -> Mode:
    """The process-wide mode (see the module docstring)."""
    return _mode


def set_mode(mode: Mode) -> Mode:
    """Set the process-wide mode; returns the previous one.

    Parameters
    ----------
    mode : {"terminal", "auto", "off"}

    Raises
    ------
    ValueError
        For another value.
    """
    global _mode
    if mode not in _MODES:
        raise ValueError(f"progress mode must be one of {', '.join(_MODES)}, got {mode!r}")
    old, _mode = _mode, mode
    return old


@contextlib.contextmanager
def mode(value: Mode) -> Iterator[None]:
    """Use ``value`` as the process-wide mode inside the ``with`` block (restored after)."""
    old = set_mode(value)
    try:
        yield
    finally:
        set_mode(old)


def progress(
    iterable: Iterable[_T] | None = None,
    *,
    total: int | None = None,
    desc: str = "",
    disable: bool | None = None,
) -> Any:
    """Wrap ``iterable`` in a progress display on stderr.

    Parameters
    ----------
    iterable : iterable, optional
        What to iterate over; without it the display is updated by hand (``bar.update(k)``).
    total : int, optional
        Expected number of items (default ``len(iterable)`` where it has one).
    desc : str
        Label in front of the bar or line.
    disable : bool, optional
        ``True``: show nothing.  ``False``: always show (a bar on a terminal, lines otherwise).
        ``None`` (default): as the process-wide mode says (:func:`set_mode`).

    Returns
    -------
    tqdm, iterable or a line logger
        Iterate over it, or call ``update(n)`` and ``close()``.  When nothing is shown, ``iterable``
        itself (or an object whose ``update`` and ``close`` do nothing).
    """
    tty = _stderr_is_terminal()
    if disable is None:
        disable = _mode == "off" or (_mode == "terminal" and not tty)
    if disable:
        return iterable if iterable is not None else _Null()
    if total is None and iterable is not None and hasattr(iterable, "__len__"):
        total = len(iterable)  # type: ignore[arg-type]
    if tty:
        try:
            from tqdm.auto import tqdm
        except ModuleNotFoundError:
            pass
        else:
            return tqdm(iterable, total=total, desc=desc, leave=False)
    return _Lines(iterable, total=total, desc=desc, every_s=interval_s())


def close_all() -> None:
    """Close every open tqdm bar, so that the next line on the terminal starts on a line of its own.

    For the command line after Ctrl-C: an interrupted loop leaves its bar drawn (tqdm closes it
    only when the bar is garbage-collected), and the one-line message would follow it.
    """
    std = sys.modules.get("tqdm.std")  # nothing to do when tqdm was never imported
    if std is None:
        return
    bars = list(getattr(std.tqdm, "_instances", ()))
    for bar in bars:
        with contextlib.suppress(Exception):  # a bar that cannot close must not hide the message
            bar.close()
    if bars and _stderr_is_terminal():
        # a bar interrupted inside tqdm's own code may not clear itself: blank the line as tqdm does
        import shutil

        width = max(1, shutil.get_terminal_size().columns - 1)
        with contextlib.suppress(OSError, ValueError):
            sys.stderr.write("\r" + " " * width + "\r")
            sys.stderr.flush()


def _stderr_is_terminal() -> bool:
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):  # no stderr, or a closed one
        return False


def format_seconds(s: float) -> str:
    """``4.1 s``, ``12 s``, ``3 min 05 s``, ``2 h 04 min``."""
    if s < 10:
        return f"{s:.1f} s"
    if s < 60:
        return f"{s:.0f} s"
    m, sec = divmod(round(s), 60)
    if m < 60:
        return f"{m} min {sec:02d} s"
    h, m = divmod(m, 60)
    return f"{h} h {m:02d} min"


class _Lines:
    """Progress as plain lines on stderr, at most one per ``every_s`` seconds (logs, CI)."""

    def __init__(self, iterable: Iterable[Any] | None, *, total: int | None, desc: str, every_s: float):
        self.iterable = iterable
        self.total = total
        self.desc = desc
        self.every_s = every_s
        self.n = 0
        self.start = time.monotonic()
        self.last = self.start
        self.printed = False
        self.closed = False

    def __iter__(self) -> Iterator[Any]:
        if self.iterable is None:
            raise TypeError("this progress display has no iterable: call update(n) instead")
        for item in self.iterable:
            yield item
            self.update(1)
        self.close()

    def update(self, n: int = 1) -> None:
        """Count ``n`` more items done; print a line when ``every_s`` has passed since the last one."""
        self.n += n
        if self.closed:
            return
        now = time.monotonic()
        due = now - self.last >= self.every_s
        if self.total and self.n >= self.total:
            self.printed = self.printed or due
            self.close()  # the last line now (where one is due), not a second one at close()
        elif due:
            self.last = now
            self._print(now)

    def close(self) -> None:
        """The last line (only when lines were printed before); idempotent."""
        if self.closed:
            return
        self.closed = True
        if self.printed:
            self._print(time.monotonic(), final=True)

    def line(self, now: float, *, final: bool = False) -> str:
        """The text of one progress line at time ``now`` (:func:`time.monotonic`)."""
        elapsed = now - self.start
        label = f"{self.desc}: " if self.desc else ""
        if not self.total:
            return f"{label}{self.n:,} done in {format_seconds(elapsed)}"
        pct = 100.0 * self.n / self.total
        text = f"{label}{self.n:,}/{self.total:,} ({pct:.0f}%) in {format_seconds(elapsed)}"
        if final:
            return text + (", done" if self.n >= self.total else "")
        if self.n <= 0:
            return text + ", ETA unknown"
        eta = elapsed / self.n * max(0, self.total - self.n)
        return text + f", ETA {format_seconds(eta)}"

    def _print(self, now: float, *, final: bool = False) -> None:
        self.printed = True
        with contextlib.suppress(OSError, ValueError):  # stderr closed or gone: not worth failing for
            print(self.line(now, final=final), file=sys.stderr, flush=True)

    def __enter__(self) -> _Lines:
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        self.close()
        return False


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
