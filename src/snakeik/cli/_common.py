"""Helpers shared by subcommands: robot selection, number formatting, JSON."""

from __future__ import annotations

import argparse
import json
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
    """``obj`` as indented JSON; numpy arrays and scalars become lists and numbers."""
    return json.dumps(obj, indent=2, default=_to_json)
