"""The ``snakeik`` command line.

Each subcommand lives in its own module of this package with two functions:
``add_parser(subparsers)`` (which calls ``parser.set_defaults(run=run)``) and
``run(args) -> int``.  Add a subcommand by writing the module and naming it in
``COMMANDS``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from snakeik import __version__

#: Subcommand modules, in the order ``snakeik --help`` lists them.
COMMANDS = ("robots", "fk", "ik", "path", "follow", "reproduce")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="snakeik",
        description="Kinematics of modular snake-like surgical robots (mm, rad).",
    )
    parser.add_argument("--version", action="version", version=f"snakeik {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{name}":
                continue  # subcommand not built yet
            raise
        module.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of ``snakeik`` and ``python -m snakeik``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except (ValueError, TypeError, FileNotFoundError, NotImplementedError, ModuleNotFoundError) as exc:
        print(f"snakeik {args.command}: error: {exc}", file=sys.stderr)
        return 2
