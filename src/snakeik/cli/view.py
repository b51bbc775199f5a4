"""``snakeik view``: the interactive 3-D viewer in the browser (extra ``viewer``)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from snakeik.cli._common import check_output_file, load_robot


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "view",
        help="open the interactive 3-D viewer in the browser (drag the target, play results)",
        description="Serve an interactive 3-D view of a robot, a scene or a saved result "
        "(snakeik path --json, snakeik follow --json, a trajectory CSV with columns t,q1..qn) "
        "and print its URL. "
        "Binds 127.0.0.1 unless --host says otherwise; the viewer has no authentication. "
        "Stop it with Ctrl-C. Needs the extra: pip install 'snakeik[viewer]'.",
    )
    p.add_argument(
        "source",
        nargs="?",
        default=None,
        metavar="SCENE|ROBOT|RESULT_FILE",
        help="built-in scene or scene file, robot preset or robot file, or a result file "
        "(default paper_fig9)",
    )
    p.add_argument(
        "--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)"
    )
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 = any free port)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser, just print the URL")
    p.add_argument(
        "--robot", default=None, help="robot of a trajectory CSV (preset or file; default by joint count)"
    )
    p.add_argument("--scene", default=None, help="scene drawn with a trajectory CSV (organs, lumen)")
    p.add_argument("--save-dir", default=".", metavar="DIR", help="where screenshots and configurations go")
    p.add_argument(
        "--state-file",
        default=None,
        metavar="FILE.json",
        help="write the current state as JSON after every update (for scripts and tests)",
    )
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from snakeik.viewer.app import ViewerApp
    from snakeik.viewer.results import load_input
    from snakeik.viewer.session import ViewerSession

    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port must be in [0, 65535], got {args.port}")
    _check_paths(args)
    robot = None if args.robot is None else load_robot(args.robot)
    session = ViewerSession.from_input(load_input(args.source, robot=robot, scene=args.scene))
    try:
        app = ViewerApp(
            session, host=args.host, port=args.port, save_dir=args.save_dir, state_file=args.state_file
        )
    except OSError as exc:  # unknown host name, port in use, address not on this machine
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise ValueError(f"cannot serve on --host {args.host!r} --port {args.port}: {reason}") from None
    app._write_state()
    print(
        f"snakeik view: {app.url}  ({session.name}, robot {session.robot.name}; Ctrl-C to stop)", flush=True
    )
    if not args.no_browser:
        app.open_browser()
    done = threading.Event()

    def stop(signum: int, frame: object) -> None:
        done.set()

    signal.signal(signal.SIGTERM, stop)
    try:
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        app.close()
        print("snakeik view: stopped", file=sys.stderr)
    return 0


def _check_paths(args: argparse.Namespace) -> None:
    """Refuse, before the server starts, options the viewer would ignore or fail on later."""
    if (args.robot is not None or args.scene is not None) and (
        args.source is None or Path(args.source).suffix.lower() not in (".csv", ".json")
    ):
        given = "--robot" if args.robot is not None else "--scene"
        raise ValueError(
            f"{given} applies only to a trajectory CSV (or a twin run's .json), not to {args.source!r}"
        )
    save = Path(args.save_dir)
    if save.exists() and not save.is_dir():
        raise ValueError(f"--save-dir {args.save_dir!r} is not a directory")
    check_output_file(args.state_file, "--state-file")
