"""Issue #26 item 9: a malformed websocket frame is one line on the ``snakeik view`` terminal, no traceback.

Before, each such frame printed websockets' "connection handler failed" or asyncio's "Task
exception was never retrieved" with a 15-25 line traceback (the server survived).  The real
server runs in a subprocess on 127.0.0.1 so that its stderr is exactly what a terminal shows.
"""

from __future__ import annotations

import logging
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("viser")
pytest.importorskip("websockets")

from snakeik.viewer.frames import BadMessages

#: Frames viser cannot decode: each closes its connection (one line each, "closed ...").
_UNREADABLE = 6
#: Frames that decode but viser's GUI code cannot apply (one line each, "ignored ...").
_UNAPPLICABLE = 2

SCRIPT = (
    textwrap.dedent(
        """
    import gc, sys, time
    import msgspec, viser
    from websockets.sync.client import connect
    import snakeik
    import snakeik.viewer.frames as frames
    from snakeik.viewer.app import ViewerApp
    from snakeik.viewer.session import ViewerSession

    frames.QUIET_INTERVAL_S = 0.0  # every bad frame its line (the rate limit is tested in process)
    pack = msgspec.msgpack.encode
    app = ViewerApp(ViewerSession(snakeik.preset("paper-4link")), host="127.0.0.1", port=0)
    assert app.url.startswith("http://127.0.0.1:")
    url = app.url.replace("http", "ws")
    proto = [f"viser-v{viser.__version__}"]
    uuid = app.h_theta1._impl.uuid
    unreadable = [
        b"\\x00\\x01 not msgpack",
        "a text frame",
        pack({"type": "NoSuchMessage"}),
        pack({"type": "GuiUpdateMessage", "updates": 3}),
        pack({"type": "TransformControlsUpdateMessage", "name": "/target/gizmo",
              "wxyz": [1, 0, 0, 0], "position": ["a", "b", "c"]}),
        b"",
    ]
    assert len(unreadable) == __UNREADABLE__
    for frame in unreadable:  # each on a connection of its own: viser closes it
        ws = connect(url, subprotocols=proto, open_timeout=20)
        ws.recv(timeout=20)
        ws.send(frame)
        try:
            while True:
                ws.recv(timeout=10)
        except Exception:  # the server closed it
            pass
        ws.close()
    unapplicable = [
        pack({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": {"x": 1}}}),
        pack({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"no_such_property": 1}}),
    ]
    assert len(unapplicable) == __UNAPPLICABLE__
    ws = connect(url, subprotocols=proto, open_timeout=20)
    ws.recv(timeout=20)
    for frame in unapplicable:
        ws.send(frame)
    reports = frames.quiet_bad_messages(app.server)
    deadline = time.monotonic() + 30
    while reports.shown.get("apply", 0) < __UNAPPLICABLE__ and time.monotonic() < deadline:
        gc.collect()  # asyncio reports a failed task when it is collected
        time.sleep(0.1)
    ws.close()
    # the server goes on: a new client gets the page, and the target still moves
    ws = connect(url, subprotocols=proto, open_timeout=20)
    assert ws.recv(timeout=20)
    ws.close()
    app.submit("target", [60.0, 20.0, 10.0])
    assert app.wait_idle(30) and app.session.view.reached
    app.close()
    print("served", dict(reports.shown))
    """
    )
    .replace("__UNREADABLE__", str(_UNREADABLE))
    .replace("__UNAPPLICABLE__", str(_UNAPPLICABLE))
)


def test_malformed_frames_are_one_line_each_and_the_server_goes_on(tmp_path):
    res = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=240, cwd=tmp_path
    )
    err = res.stderr
    assert res.returncode == 0, err[-4000:]
    assert "Traceback" not in err and "never retrieved" not in err and "handler failed" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert all(ln.startswith("snakeik view: ") and ln.endswith("; the viewer goes on") for ln in lines), err
    closed = [ln for ln in lines if "closed a websocket connection" in ln]
    ignored = [ln for ln in lines if "ignored a websocket message" in ln]
    assert len(closed) == _UNREADABLE and len(ignored) == _UNAPPLICABLE, err
    # each line names what went wrong
    for name in ("DecodeError", "AssertionError", "KeyError", "ValueError"):
        assert any(name in ln for ln in closed), (name, err)
    assert any("TypeError" in ln for ln in ignored) and any("AssertionError" in ln for ln in ignored), err
    assert "served {'frame': 6, 'apply': 2}" in res.stdout, res.stdout


def _record(msg: str, exc: BaseException | None) -> logging.LogRecord:
    info = (type(exc), exc, None) if exc is not None else None
    return logging.LogRecord("websockets.server", logging.ERROR, __file__, 1, msg, (), info)


def test_handler_failed_record_becomes_one_warning_line():
    reports = BadMessages(interval_s=0.0)
    rec = _record("connection handler failed", ValueError("bad\n  frame " + "x" * 500))
    assert reports.filter(rec)
    assert rec.exc_info is None and rec.exc_text is None and rec.levelno == logging.WARNING
    text = rec.getMessage()
    assert "\n" not in text and text.startswith("snakeik view: closed a websocket connection")
    assert "(ValueError: bad frame xxx" in text and len(text) < 300  # the exception's text cut short
    # any other record is left alone
    other = _record("connection rejected (%d)", None)
    other.args = (400,)
    assert reports.filter(other) and other.getMessage() == "connection rejected (400)"
    tb = _record("something else", KeyError("k"))
    assert reports.filter(tb) and tb.exc_info is not None


def test_a_flood_is_rate_limited_and_counted():
    reports = BadMessages(interval_s=3600.0)
    recs = [_record("connection handler failed", KeyError("type")) for _ in range(4)]
    kept = [reports.filter(r) for r in recs]
    assert kept == [True, False, False, False]
    assert reports.shown == {"frame": 1}
    reports.interval_s = 0.0
    last = _record("connection handler failed", KeyError("type"))
    assert reports.filter(last) and "(and 3 more like it)" in last.getMessage()


def test_loop_handler_reports_only_viser_dispatch_failures(capsys):
    class Loop:
        def __init__(self):
            self.default = []

        def default_exception_handler(self, context):
            self.default.append(context)

    class Task:
        def __init__(self, coro):
            self._coro = coro

        def get_coro(self):
            return self._coro

    async def _handle_incoming_message():  # named as viser's dispatch coroutine
        pass

    async def other():
        pass

    reports = BadMessages(interval_s=0.0)
    loop = Loop()
    mine, theirs = _handle_incoming_message(), other()
    try:
        reports.loop_handler(loop, {"future": Task(mine), "exception": TypeError("not a float")})
        reports.loop_handler(loop, {"future": Task(theirs), "exception": TypeError("not a float")})
        reports.loop_handler(loop, {"message": "no exception"})
    finally:
        mine.close()
        theirs.close()
    err = capsys.readouterr().err
    assert err == (
        "snakeik view: ignored a websocket message the page cannot apply (TypeError: not a float); "
        "the viewer goes on\n"
    )
    assert len(loop.default) == 2  # the rest goes to asyncio's own handler
