"""``snakeik fk``: forward kinematics of one configuration."""

from __future__ import annotations

import argparse
from typing import Any

from snakeik.cli._common import add_robot_argument, dump_json, fmt_vec, load_robot, number_arg
from snakeik.model.kinematics import fk_joints


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    """Register ``snakeik fk``."""
    p = sub.add_parser("fk", help="forward kinematics: tip and joint positions (mm) of joint angles (rad)")
    add_robot_argument(p)
    p.add_argument("q", nargs="+", type=number_arg, help="joint angles q1 ... qn in rad")
    p.add_argument("--json", action="store_true", help='print {"tip": [x, y, z], "joints": [[x, y, z], ...]}')
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Print the joint points and the tip of ``args.q``."""
    robot = load_robot(args.robot)
    if len(args.q) != robot.n:
        raise ValueError(f"q: robot {robot.name!r} has {robot.n} joints, got {len(args.q)} angles")
    pts = fk_joints(robot, args.q)
    if args.json:
        print(dump_json({"robot": robot.name, "q": list(args.q), "tip": pts[-1], "joints": pts}))
        return 0
    print(f"robot {robot.name}, q = {fmt_vec(args.q)} rad")
    for i, p in enumerate(pts):
        label = "base" if i == 0 else ("tip " if i == robot.n else f"O{i}  ")
        print(f"  {label}  {fmt_vec(p)} mm")
    return 0
