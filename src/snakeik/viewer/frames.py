"""Websocket messages the viewer cannot use: one line on stderr each, never a traceback.

A browser (or anything that speaks the websocket) can send a frame viser cannot decode (not
msgpack, a text frame, an unknown message type, a field of the wrong type) or one that decodes
but that viser's own GUI code cannot apply (a slider value that is a dict, an unknown GUI
property).  viser survives both, but the first reaches the ``websockets.server`` logger as
"connection handler failed" with the traceback, and the second asyncio's "Task exception was
never retrieved", again with the traceback: 15 to 25 lines on the ``snakeik view`` terminal per
frame (issue #26).  :func:`quiet_bad_messages` turns each into one line naming the exception, at
most one line per :data:`QUIET_INTERVAL_S` seconds of each kind (a client sending thousands
says how many were dropped on the next line).  Other log records and loop errors are left as
they are.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import sys
import threading
import time
from typing import Any

__all__ = ["QUIET_INTERVAL_S", "BadMessages", "quiet_bad_messages"]

#: Seconds between two lines of one kind; the ones in between are counted, not printed.
QUIET_INTERVAL_S = 1.0

#: Longest exception text shown (a hostile frame could carry megabytes of it).
_MAX_TEXT = 160

#: The log record websockets writes when a connection handler raises.
_HANDLER_FAILED = "connection handler failed"

#: viser's coroutine that dispatches one decoded client message to its handlers.
_DISPATCH = "_handle_incoming_message"


def _describe(exc: BaseException | None) -> str:
    if exc is None:
        return "unknown error"
    text = " ".join(str(exc).split())
    if len(text) > _MAX_TEXT:
        text = text[: _MAX_TEXT - 3] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class BadMessages:
    """Rate-limited one-line reports of unusable websocket messages (one instance per process).

    Parameters
    ----------
    interval_s : float, optional
        Seconds between two lines of one kind (default :data:`QUIET_INTERVAL_S`, read at each
        report).
    """

    def __init__(self, interval_s: float | None = None) -> None:
        self.interval_s = interval_s
        self._lock = threading.Lock()
        self._last: dict[str, float] = {}
        self._dropped: dict[str, int] = {}
        #: lines that were shown, per kind (for tests and diagnostics)
        self.shown: dict[str, int] = {}

    def line(self, kind: str, what: str, exc: BaseException | None) -> str | None:
        """The line to show for one bad message of ``kind``, or ``None`` when it is to be dropped."""
        interval = QUIET_INTERVAL_S if self.interval_s is None else self.interval_s
        now = time.monotonic()
        with self._lock:
            last = self._last.get(kind)
            if last is not None and now - last < interval:
                self._dropped[kind] = self._dropped.get(kind, 0) + 1
                return None
            self._last[kind] = now
            dropped = self._dropped.pop(kind, 0)
            self.shown[kind] = self.shown.get(kind, 0) + 1
        more = f" (and {dropped} more like it)" if dropped else ""
        return f"snakeik view: {what} ({_describe(exc)}){more}; the viewer goes on"

    # ------------------------------------------------------------------ websockets' log record
    def filter(self, record: logging.LogRecord) -> bool:
        """A :class:`logging.Filter` for ``websockets.server``: its handler tracebacks as one line."""
        if record.msg != _HANDLER_FAILED or not record.exc_info:
            return True
        exc = record.exc_info[1]
        text = self.line("frame", "closed a websocket connection that sent a message viser cannot read", exc)
        if text is None:
            return False
        record.msg, record.args = text, ()
        record.exc_info, record.exc_text, record.stack_info = None, None, None
        record.levelno, record.levelname = logging.WARNING, "WARNING"
        return True

    # ------------------------------------------------------------------ asyncio's loop errors
    def loop_handler(self, loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        """An asyncio exception handler: a failed dispatch of a client message as one line."""
        task = context.get("future") or context.get("task")
        get_coro = getattr(task, "get_coro", None)
        coro = get_coro() if callable(get_coro) else None
        name = str(getattr(coro, "__qualname__", ""))
        exc = context.get("exception")
        if exc is None or not name.endswith(_DISPATCH):
            loop.default_exception_handler(context)
            return
        text = self.line("apply", "ignored a websocket message the page cannot apply", exc)
        if text is not None:
            with contextlib.suppress(OSError, ValueError):  # stderr gone: nothing to report to
                print(text, file=sys.stderr, flush=True)


_REPORTS = BadMessages()


def quiet_bad_messages(server: Any) -> BadMessages:
    """Report unusable websocket messages to ``server`` (a ``viser.ViserServer``) as one line each.

    Installs :class:`BadMessages` once per process as a filter of the ``websockets.server``
    logger, and as the exception handler of the server's event loop when viser exposes it.

    Parameters
    ----------
    server : viser.ViserServer
        A started server.

    Returns
    -------
    BadMessages
        The process-wide reporter (its ``shown`` counts the lines printed).
    """
    logger = logging.getLogger("websockets.server")
    if _REPORTS not in logger.filters:
        logger.addFilter(_REPORTS)
    ws = getattr(server, "_websock_server", None)  # viser's internals: a best effort
    loop = getattr(ws, "_background_event_loop", None)
    if isinstance(loop, asyncio.AbstractEventLoop):
        loop.set_exception_handler(_REPORTS.loop_handler)
    return _REPORTS
