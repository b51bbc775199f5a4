"""A queue that keeps only the latest request of each kind (rapid drags drop stale targets).

The browser can send a target per mouse move, faster than IK and the scene update
run (each callback runs in a thread of viser's pool).  :class:`LatestQueue` keeps
one pending value per kind (``"target"``,
``"theta1"``, ``"method"``, ...): a new value replaces the pending one and moves to
the back, so a consumer that falls behind applies only the newest target, in the
order the kinds last changed.  Thread-safe; standard library only.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict

__all__ = ["LatestQueue", "Request"]


class Request:
    """One pending value and when it was queued (``time.perf_counter()``, s)."""

    __slots__ = ("kind", "queued_at", "value")

    def __init__(self, kind: str, value: object, queued_at: float) -> None:
        self.kind = kind
        self.value = value
        self.queued_at = queued_at


class LatestQueue:
    """Latest value per kind; :meth:`take` hands over everything pending, oldest kind first."""

    def __init__(self) -> None:
        self._pending: OrderedDict[str, Request] = OrderedDict()
        self._cond = threading.Condition()
        self._closed = False
        #: values replaced before they were taken
        self.dropped = 0
        #: values put
        self.received = 0

    def put(self, kind: str, value: object) -> None:
        """Queue ``value`` for ``kind``, replacing (dropping) a pending one."""
        with self._cond:
            if self._closed:
                return
            old = self._pending.pop(kind, None)
            if old is not None:
                self.dropped += 1
            self.received += 1
            self._pending[kind] = Request(kind, value, time.perf_counter())
            self._cond.notify()

    def take(self, timeout: float | None = None) -> list[Request]:
        """Wait up to ``timeout`` s for pending requests and return them all ([] on timeout or close)."""
        with self._cond:
            if not self._pending and not self._closed:
                self._cond.wait(timeout)
            out = list(self._pending.values())
            self._pending.clear()
            return out

    def take_nowait(self) -> list[Request]:
        """Everything pending now, oldest kind first (may be [])."""
        with self._cond:
            out = list(self._pending.values())
            self._pending.clear()
            return out

    @property
    def pending(self) -> bool:
        """Whether a request waits."""
        return bool(self._pending)

    def close(self) -> None:
        """Wake a waiting consumer and refuse further requests."""
        with self._cond:
            self._closed = True
            self._pending.clear()
            self._cond.notify_all()

    @property
    def closed(self) -> bool:
        return self._closed
