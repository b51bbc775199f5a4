"""``snakeik teleop``: streaming IK demo -- tip targets in (CSV file or stdin), joint commands out."""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Iterator
from typing import IO, Any

from snakeik.cli._common import add_lesion_argument, add_robot_argument, load_robot, number_arg, parse_number


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "teleop",
        help="streaming IK: tip targets in (CSV or stdin), velocity/acceleration-limited joint commands out",
        description="Feed tip targets x,y,z (mm) one per line -- from --input FILE or stdin -- through "
        "snakeik.motion.Teleop: exact IK closest to the last command, then limited to the joint "
        "velocity/acceleration bounds. One command row per target: tick, t, q1..qn, status, error_mm "
        "(the commanded tip's distance from the target, mm: large while the limited command catches up), "
        "goal_error_mm (the IK goal's distance from the target: 0 when reachable; status UNREACHABLE: "
        "the target is out of reach and the command heads for the nearest reachable point).",
    )
    add_robot_argument(p)
    p.add_argument(
        "--input", default="-", metavar="TARGETS.csv", help="CSV with columns x,y,z (default stdin)"
    )
    p.add_argument(
        "--output", default=None, metavar="COMMANDS.csv", help="write commands here (default stdout)"
    )
    p.add_argument(
        "--rate", type=number_arg, default=1000.0, metavar="HZ", help="ticks per second (default 1000)"
    )
    p.add_argument(
        "--vmax", type=number_arg, nargs="+", default=None, metavar="X", help="rad/s, one or per joint"
    )
    p.add_argument(
        "--amax", type=number_arg, nargs="+", default=None, metavar="X", help="rad/s^2, one or per joint"
    )
    p.add_argument(
        "--q0", type=number_arg, nargs="+", default=None, metavar="Q", help="start posture (default zeros)"
    )
    p.add_argument("--scene", default=None, metavar="SCENE", help="enforce clearance to this scene's organs")
    add_lesion_argument(
        p,
        "keep the tool pointing at this point, mm (snakeik.motion.AimTeleop: the insertion stage moves "
        "too; adds the columns insertion, error_rad and goal_error_rad)",
    )
    p.set_defaults(run=run)
    return p


def _stdin_targets(stream: IO[str]) -> Iterator[tuple[float, float, float]]:
    for lineno, line in enumerate(stream, 1):
        cells = [c for c in next(csv.reader([line])) if c.strip()] if line.strip() else []
        if not cells:
            continue
        if lineno == 1 and [c.strip().lower() for c in cells] == ["x", "y", "z"]:
            continue
        if len(cells) != 3:
            raise ValueError(f"stdin line {lineno}: expected x,y,z (mm), got {line.strip()!r}")
        x, y, z = (parse_number(c, f"stdin line {lineno}") for c in cells)
        yield x, y, z


def _targets(args: argparse.Namespace) -> Iterator[tuple[float, float, float]]:
    if args.input == "-":
        return _stdin_targets(sys.stdin)
    from snakeik.cli.ik import read_targets

    return (tuple(row) for row in read_targets(args.input).tolist())


def _write(args: argparse.Namespace, emit: Any) -> None:
    """``emit(out, flush)`` into ``--output`` (atomically) or stdout (flushed per row from stdin)."""
    from snakeik.model.files import atomic_output

    if args.output:
        with atomic_output(args.output) as fh:
            emit(fh, False)
    else:
        emit(sys.stdout, args.input == "-")


def _run_aimed(args: argparse.Namespace, robot: Any, limits: Any) -> int:
    """``--lesion``: :class:`snakeik.motion.AimTeleop`; the commanded pose's errors by FK."""
    import numpy as np

    from snakeik.model.kinematics import fk_frames
    from snakeik.motion.aim_teleop import AimTeleop
    from snakeik.motion.teleop import TeleopStatus

    lesion = np.asarray(args.lesion, dtype=float)
    tele = AimTeleop(robot, rate=args.rate, limits=limits, q0=args.q0, lesion=lesion)
    header = [
        "tick", "t", *(f"q{i + 1}" for i in range(robot.n)), "insertion", "status",
        "error_mm", "error_rad", "goal_error_mm", "goal_error_rad",
    ]  # fmt: skip
    counts = {s: 0 for s in TeleopStatus}

    def emit(out: IO[str], flush: bool) -> None:
        w = csv.writer(out, lineterminator="\n")
        w.writerow(header)
        for target in _targets(args):
            p = np.array(target, dtype=float)
            q = tele.step(p)
            counts[tele.status] += 1
            F = fk_frames(robot.with_insertion(tele.insertion), q)[-1]
            d = lesion - p
            d /= np.linalg.norm(d)
            ang = float(np.arctan2(np.linalg.norm(np.cross(F[:3, 0], d)), float(F[:3, 0] @ d)))
            w.writerow(
                [
                    tele.ticks,
                    repr(tele.ticks / tele.rate),
                    *(repr(v) for v in q.tolist()),
                    repr(tele.insertion),
                    tele.status.name,
                    f"{np.linalg.norm(F[:3, 3] - p):.6g}",
                    f"{ang:.6g}",
                    f"{tele.error_mm:.6g}",
                    f"{tele.error_rad:.6g}",
                ]
            )
            if flush:
                out.flush()

    _write(args, emit)
    summary = ", ".join(f"{s.name} {c}" for s, c in counts.items())
    print(
        f"snakeik teleop: {tele.ticks} ticks at {tele.rate:g} Hz aiming at the lesion ({summary})",
        file=sys.stderr,
    )
    return 0


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from snakeik.motion.teleop import Teleop, TeleopStatus
    from snakeik.motion.timing import resolve_limits

    robot = load_robot(args.robot)
    obstacles, rho = None, None
    if args.scene:
        from snakeik.safety.scene import load_scene

        scene = load_scene(args.scene)
        obstacles, rho = scene.obstacles, scene.link_radius
    limits = resolve_limits(robot.n, None, vmax=args.vmax, amax=args.amax)
    if args.lesion is not None:
        if args.scene:
            raise ValueError("--scene (the clearance guard) is not available with --lesion")
        return _run_aimed(args, robot, limits)
    kw: dict[str, Any] = {} if rho is None else {"link_radius": rho}
    tele = Teleop(robot, rate=args.rate, limits=limits, q0=args.q0, obstacles=obstacles, **kw)
    targets = _targets(args)
    header = ["tick", "t"] + [f"q{i + 1}" for i in range(robot.n)] + ["status", "error_mm", "goal_error_mm"]
    counts = {s: 0 for s in TeleopStatus}

    def emit(out: IO[str], flush: bool) -> None:
        w = csv.writer(out, lineterminator="\n")
        w.writerow(header)
        for target in targets:
            q = tele.step(np.array(target, dtype=float))
            counts[tele.status] += 1
            k = tele.ticks
            w.writerow(
                [k, repr(k / tele.rate)]
                + [repr(v) for v in q.tolist()]
                + [tele.status.name, f"{tele.tip_error_mm:.6g}", f"{tele.goal_error_mm:.6g}"]
            )
            if flush:
                out.flush()

    _write(args, emit)
    summary = ", ".join(f"{s.name} {c}" for s, c in counts.items())
    print(f"snakeik teleop: {tele.ticks} ticks at {tele.rate:g} Hz ({summary})", file=sys.stderr)
    return 0
