"""The ``snakeik`` command line.

Each subcommand lives in its own module of this package with two functions:
``add_parser(subparsers)`` (which calls ``parser.set_defaults(run=run)``) and
``run(args) -> int``.  Add a subcommand by writing the module and naming it in
``COMMANDS``.  The commands stay thin: parse, call the library, print.

Exit codes: 0 success, 2 bad input or a file that cannot be read or written (argparse's
code; one line goes to stderr, naming the file; output files are written atomically, so a
failed write leaves an existing file as it was),
141 (128 + SIGPIPE, what a shell reports for a program killed by a closed pipe)
when the reader of stdout goes away early, e.g. ``snakeik robots | head -1``; that
case prints nothing to stderr; 130 (128 + SIGINT) after Ctrl-C, with one line on stderr
(``snakeik ik: interrupted; ...``) and no traceback: files already finished stay, and no
half-written one is left (every writer is atomic).  A subcommand may add to that line with
``parser.set_defaults(interrupt_note=callable(args) -> str | None)``, e.g. where its
finished results are.

Progress goes to stderr (:mod:`snakeik._progress`, mode ``"auto"``): a bar on a terminal,
else a line every 5 s (``$SNAKEIK_PROGRESS_INTERVAL``); ``--no-progress`` silences it.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import signal
import sys
from collections.abc import Sequence

from snakeik import __version__, _progress

#: Subcommand modules, in the order ``snakeik --help`` lists them.
COMMANDS = (
    "robots",
    "fk",
    "ik",
    "aim",
    "path",
    "follow",
    "plan",
    "teleop",
    "reproduce",
    "experiment",
    "torques",
    "export",
    "import_urdf",
    "view",
    "sweep",
    "sweep_report",
)

#: Exit code when stdout's reader closes the pipe (128 + SIGPIPE).
EXIT_BROKEN_PIPE = 141

#: Exit code after Ctrl-C (128 + SIGINT, what a shell reports for a program stopped by it).
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    """The ``snakeik`` parser with every subcommand of :data:`COMMANDS`.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="snakeik",
        description="Kinematics of modular snake-like surgical robots (mm, rad).",
    )
    parser.add_argument("--version", action="version", version=f"snakeik {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def _silence_stdout() -> None:
    # Python's recipe for SIGPIPE (docs of the signal module): point stdout at devnull
    # so the interpreter's final flush cannot raise a second BrokenPipeError.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``snakeik`` and ``python -m snakeik``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0, 2 for bad input, :data:`EXIT_BROKEN_PIPE` for a closed stdout,
        :data:`EXIT_INTERRUPTED` after Ctrl-C.
    """
    args: argparse.Namespace | None = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return _run(args, parser)
    except KeyboardInterrupt:
        if argv is None and _main_thread():
            # the program is ending: a second Ctrl-C must not print a traceback from the shutdown
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        _progress.close_all()  # a bar left on the terminal would run into the message
        print(_interrupted_message(args), file=sys.stderr)
        return EXIT_INTERRUPTED


def _main_thread() -> bool:
    """Whether this is the main thread (the only one that may set signal handlers)."""
    import threading

    return threading.current_thread() is threading.main_thread()


def _interrupted_message(args: argparse.Namespace | None) -> str:
    """``snakeik CMD: interrupted`` plus the subcommand's ``interrupt_note`` (where its results are)."""
    if args is None:
        return "snakeik: interrupted"
    text = f"snakeik {args.command}: interrupted"
    note_of = getattr(args, "interrupt_note", None)
    try:
        note = note_of(args) if callable(note_of) else None
    except Exception:  # a note is a courtesy: never a traceback instead of the one line
        note = None
    return f"{text}; {note}" if note else text


def _progress_mode(args: argparse.Namespace) -> _progress.Mode:
    """``"off"`` for ``--no-progress`` (also ``sweep``'s ``--progress/--no-progress``), else ``"auto"``."""
    if getattr(args, "no_progress", False) or getattr(args, "progress", None) is False:
        return "off"
    return "auto"


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the parsed subcommand; errors become one line on stderr and exit code 2."""
    try:
        _progress.interval_s()  # a bad $SNAKEIK_PROGRESS_INTERVAL is refused before any work
        with _progress.mode(_progress_mode(args)):
            code = int(args.run(args) or 0)
        sys.stdout.flush()  # a closed pipe shows up here when the output fit the buffer
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:  # disk full, file-size limit, a directory where a file goes, a missing folder...
        if exc.errno is None and isinstance(exc, FileNotFoundError):  # our own "file not found: ..." text
            print(f"snakeik {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        else:
            print(f"snakeik {args.command}: error: {_os_message(exc, args, parser)}", file=sys.stderr)
        return 2
    except (ValueError, TypeError, NotImplementedError, ModuleNotFoundError) as exc:
        print(f"snakeik {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"snakeik {args.command}: error: out of memory (use a smaller input)", file=sys.stderr)
        return 2
    except RecursionError:
        print(f"snakeik {args.command}: error: input nested too deeply", file=sys.stderr)
        return 2
    return code


def _one_line(exc: BaseException) -> str:
    """``exc``'s message on one line (multi-line messages joined with "; ")."""
    text = str(exc) or type(exc).__name__
    return "; ".join(part.strip() for part in text.splitlines() if part.strip())


def _os_message(
    exc: OSError, args: argparse.Namespace | None = None, parser: argparse.ArgumentParser | None = None
) -> str:
    """``--output 'x/o.csv': No space left on device`` style: argument, file and reason, one line.

    A file in a folder that does not exist is reported as such (not as the raw ``[Errno 2]``
    text); the argument is named when one of ``args`` holds the file or a folder above it.
    """
    reason = exc.strerror or _one_line(exc)
    if exc.filename is None:
        return _one_line(exc) if exc.strerror is None else reason
    name = os.fsdecode(exc.filename)
    names = repr(name)
    if exc.filename2 is not None:
        names += f" -> {os.fsdecode(exc.filename2)!r}"
    folder = os.path.dirname(name)
    if exc.filename2 is None and folder and not os.path.isdir(folder):
        if exc.errno == errno.ENOENT and not os.path.exists(folder):
            reason = f"folder {folder!r} does not exist"
        elif exc.errno == errno.ENOTDIR:
            reason = f"{folder!r} is not a folder"
    flag = _argument_of(name, args, parser)
    return f"{flag} {names}: {reason}" if flag else f"{names}: {reason}"


def _argument_of(name: str, args: argparse.Namespace | None, parser: argparse.ArgumentParser | None) -> str:
    """The option (``--output``) or positional (``SCENE_FILE``) whose value is ``name`` or a folder of it."""
    if args is None or parser is None:
        return ""
    sub = _subparser(parser, getattr(args, "command", None))
    if sub is None:
        return ""
    target = os.path.normpath(name)
    for action in sub._actions:
        value = getattr(args, action.dest, None)
        if not isinstance(value, str) or not value or action.dest == "command":
            continue
        given = os.path.normpath(value)
        if target == given or target.startswith(given.rstrip(os.sep) + os.sep):
            longs = [o for o in action.option_strings if o.startswith("--")] or action.option_strings
            return longs[0] if longs else str(action.metavar or action.dest)
    return ""


def _subparser(parser: argparse.ArgumentParser, command: str | None) -> argparse.ArgumentParser | None:
    """The subcommand's own parser (to name its arguments)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            found: argparse.ArgumentParser = action.choices[command]
            return found
    return None
