"""``snakeik export``: a robot as URDF or MJCF (SI units), to stdout or a file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from snakeik.cli._common import check_output_file, load_robot, number_arg

#: Output suffix -> format, when ``--format`` is not given.
_SUFFIX_FORMAT = {".urdf": "urdf", ".xml": "mjcf", ".mjcf": "mjcf"}


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    """Register ``snakeik export``."""
    p = sub.add_parser("export", help="write a robot as URDF or MJCF (metres, kg; see docs/interop.md)")
    p.add_argument(
        "robot", metavar="ROBOT", help="preset name (see `snakeik robots`) or a robot .json/.toml file"
    )
    p.add_argument(
        "--format",
        choices=("urdf", "mjcf"),
        help="file format (default from --output's suffix: .urdf -> urdf, .xml/.mjcf -> mjcf; else urdf)",
    )
    p.add_argument("--output", "-o", metavar="FILE", help="write here (atomically) instead of stdout")
    p.add_argument("--insertion", type=number_arg, metavar="MM", help="stage position of the robot, mm")
    p.add_argument(
        "--actuator",
        metavar="SPEC",
        help="joint limits/gains: 'prototype' (ActuatorModel.default()) or an actuator .toml/.json file; "
        "default: the generic servo of docs/interop.md",
    )
    p.add_argument(
        "--mass", metavar="FILE", help="mass model .toml/.json (MassModel fields; default MassModel())"
    )
    p.add_argument("--no-gravity", action="store_true", help="MJCF: gravity off")
    p.set_defaults(run=run)
    return p


def _actuator(spec: str | None) -> object | None:
    if spec is None:
        return None
    from snakeik.model.actuator import ActuatorModel

    if spec == "prototype":
        return ActuatorModel.default()
    return ActuatorModel.load(spec)


def run(args: argparse.Namespace) -> int:
    """Write the URDF/MJCF text."""
    from snakeik.model.files import read_mapping
    from snakeik.model.mass import MassModel

    fmt = args.format
    if fmt is None:
        fmt = _SUFFIX_FORMAT.get(Path(args.output).suffix.lower(), "urdf") if args.output else "urdf"
    if args.no_gravity and fmt != "mjcf":
        raise ValueError("--no-gravity applies to --format mjcf only")
    check_output_file(args.output, "--output")
    robot = load_robot(args.robot)
    if args.insertion is not None:
        robot = robot.with_insertion(args.insertion)
    mass = None
    if args.mass is not None:
        data = read_mapping(args.mass, "mass model")
        table = data["mass"] if set(data) == {"mass"} and isinstance(data["mass"], dict) else data
        mass = MassModel.from_dict(table)
    actuator = _actuator(args.actuator)
    if fmt == "urdf":
        text = robot.to_urdf(mass=mass, actuator=actuator)
    else:
        text = robot.to_mjcf(mass=mass, actuator=actuator, gravity=not args.no_gravity)
    if args.output:
        from snakeik.model.files import atomic_write

        atomic_write(args.output, text)
        print(
            f"wrote {args.output} ({fmt.upper()}, {robot.n} revolute joints + insertion, SI units)",
            file=sys.stderr,
        )
    else:
        sys.stdout.write(text)
    return 0
