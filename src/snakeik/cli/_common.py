"""Helpers shared by subcommands: robot selection, number formatting, JSON."""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from snakeik.model.presets import preset
from snakeik.model.robot import Robot


def add_robot_argument(parser: argparse.ArgumentParser, default: str = "paper-4link") -> None:
    """Add ``--robot`` (a preset name or a robot file) to ``parser``."""
    parser.add_argument(
        "--robot",
        default=default,
        help=f"preset name (see `snakeik robots`) or a robot .json/.toml file (default {default})",
    )


def load_robot(spec: str) -> Robot:
    """A preset name, or a path to a robot file."""
    if spec.endswith((".json", ".toml")) or Path(spec).is_file():
        return Robot.load(spec)
    return preset(spec)


def check_output_file(path: str | None, flag: str) -> None:
    """Refuse, before any work, an output file that cannot be written: a directory, or in a missing folder.

    Parameters
    ----------
    path : str or None
        The file the command will write (``None``: nothing to check).
    flag : str
        The argument, for the message (``--output``).

    Raises
    ------
    ValueError
        One line naming ``flag`` and ``path``.
    """
    if not path:
        return
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{flag} {path!r} is a directory, not a file")
    folder = p.parent
    if not folder.exists():
        raise ValueError(f"{flag} {path!r}: folder {str(folder)!r} does not exist")
    if not folder.is_dir():
        raise ValueError(f"{flag} {path!r}: {str(folder)!r} is not a folder")


def fmt_vec(v: ArrayLike, digits: int = 4) -> str:
    """``(x, y, z)`` with ``digits`` decimals."""
    return "(" + ", ".join(f"{x:.{digits}f}" for x in np.asarray(v, dtype=float).ravel()) + ")"


def _to_json(o: object) -> object:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def dump_json(obj: object) -> str:
    """``obj`` as indented, strictly valid JSON; numpy arrays and scalars become lists and numbers.

    Raises
    ------
    ValueError
        If ``obj`` holds a NaN or an infinity (JSON has no such numbers; never printed).
    """
    try:
        return json.dumps(obj, indent=2, default=_to_json, allow_nan=False)
    except ValueError:
        raise ValueError(
            "the result holds a non-finite number (NaN/inf), which JSON cannot represent"
        ) from None


#: A plain decimal numeral: optional sign, digits with an optional fraction, optional exponent.
#: No underscores (Python's ``float("1_000")`` accepts them), no hex, no surrounding text.
_NUMERAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d+")


def parse_number(text: str, what: str) -> float:
    """A finite number from ``text``, strictly: a plain decimal numeral (surrounding blanks allowed).

    Parameters
    ----------
    text : str
        The numeral.
    what : str
        The argument or cell, for the message.

    Raises
    ------
    ValueError
        Naming ``what``, for anything else: ``1_000``, ``0x10``, ``true``, ``nan``, ``inf``, ``1e999``.
    """
    s = text.strip()
    if not _NUMERAL.fullmatch(s):
        raise ValueError(f"{what} must be a plain decimal number, got {text!r}")
    value = float(s)
    if not math.isfinite(value):
        raise ValueError(f"{what} must be a finite number, got {text!r}")
    return value


def number_arg(text: str) -> float:
    """``argparse`` type for a finite number given as a plain decimal numeral."""
    try:
        return parse_number(text, "value")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_lesion_argument(parser: argparse.ArgumentParser, help: str, *, required: bool = False) -> None:
    """``--lesion X Y Z``: a point to aim the tool at, mm (``aim``, ``path``, ``teleop``)."""
    parser.add_argument(
        "--lesion",
        nargs=3,
        type=number_arg,
        required=required,
        default=None,
        metavar=("X", "Y", "Z"),
        help=help,
    )
