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
case prints nothing to stderr.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from snakeik import __version__

#: Subcommand modules, in the order ``snakeik --help`` lists them.
COMMANDS = (
    "robots",
    "fk",
    "ik",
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
        The exit code: 0, 2 for bad input, :data:`EXIT_BROKEN_PIPE` for a closed stdout.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = int(args.run(args) or 0)
        sys.stdout.flush()  # a closed pipe shows up here when the output fit the buffer
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except (ValueError, TypeError, FileNotFoundError, NotImplementedError, ModuleNotFoundError) as exc:
        print(f"snakeik {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # disk full, file-size limit, a directory where a file goes, ...
        print(f"snakeik {args.command}: error: {_os_message(exc)}", file=sys.stderr)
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


def _os_message(exc: OSError) -> str:
    """``cannot write '/x': No space left on device`` style: the file and the reason, one line."""
    reason = exc.strerror or _one_line(exc)
    if exc.filename is None:
        return _one_line(exc) if exc.strerror is None else reason
    names = repr(os.fsdecode(exc.filename))
    if exc.filename2 is not None:
        names += f" -> {os.fsdecode(exc.filename2)!r}"
    return f"{names}: {reason}"
