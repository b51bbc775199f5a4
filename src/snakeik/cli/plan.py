"""``snakeik plan``: a collision-free, time-parametrised joint motion between two postures of a scene."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from snakeik.cli._common import dump_json, fmt_vec, number_arg
from snakeik.cli._timing import add_timing_arguments, json_nulls, limits_from, timing_options


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "plan",
        help="plan a collision-free timed motion among a scene's organs (start/goal postures or tips)",
        description="Plan a joint-space path between --start and --goal that keeps every link capsule "
        "clear of the scene's spherical organs, shortcut it and time-parametrise it. --start/--goal take "
        "n joint angles (rad, inside the robot's limits) or 3 tip coordinates (mm; the collision-free "
        "posture of the exact self-motion family nearest the other end in joint space is used, or with "
        "--tip-choice clearance the one with the most clearance). Exit status 0 when a path is found, 1 "
        "when not, 2 for bad input.",
    )
    p.add_argument("scene", metavar="SCENE_FILE", help="scene .toml/.json file, or a built-in scene name")
    p.add_argument(
        "--start",
        type=number_arg,
        nargs="+",
        default=None,
        metavar="V",
        help="start: n joint angles (rad) or a tip x y z (mm) (default: the home posture, all zeros)",
    )
    p.add_argument(
        "--goal",
        type=number_arg,
        nargs="+",
        required=True,
        metavar="V",
        help="goal: n joint angles or a tip x y z",
    )
    p.add_argument(
        "--planner",
        choices=("snakeik", "ompl-rrtconnect"),
        default="snakeik",
        help="search: snakeik's batched planner (default) or OMPL RRTConnect",
    )
    p.add_argument(
        "--timeout", type=number_arg, default=2.0, metavar="S", help="search budget, s (default 2)"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--clearance", type=number_arg, default=0.0, metavar="MM", help="clearance to keep, mm (default 0)"
    )
    p.add_argument(
        "--link-radius",
        type=number_arg,
        default=None,
        metavar="MM",
        help="capsule radius (default: the scene's)",
    )
    p.add_argument(
        "--tip-choice",
        choices=("nearest", "clearance"),
        default="nearest",
        help="which self-motion posture a tip --start/--goal becomes: the collision-free one nearest the "
        "other end in joint space (default), or the one with the most clearance",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_timing_arguments(p, always=True)
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from snakeik.motion.planning import plan
    from snakeik.safety.scene import load_scene

    scene = load_scene(args.scene)
    robot = scene.make_robot()
    start = np.zeros(robot.n) if args.start is None else np.array(args.start)
    rho = scene.link_radius if args.link_radius is None else args.link_radius
    opts = timing_options(args)
    res = plan(
        robot,
        start,
        np.array(args.goal),
        scene.obstacles,
        link_radius=rho,
        planner=args.planner,
        clearance_mm=args.clearance,
        timeout_s=args.timeout,
        seed=args.seed,
        tip_choice=args.tip_choice,
        limits=limits_from(args, robot.n),
        rate=opts["rate"],  # type: ignore[arg-type]
        method=opts["method"],  # type: ignore[arg-type]
        **({"tol_mm": opts["tol_mm"]} if "tol_mm" in opts else {}),  # type: ignore[arg-type]
    )
    if res.success and res.trajectory is not None and args.output:
        res.trajectory.to_csv(args.output)
    if args.json:
        d = res.as_dict()
        d.update(scene=scene.name, robot=robot.name, output=args.output)
        print(dump_json(json_nulls(d)))
    else:
        print(
            f"scene {scene.name} ({len(scene.obstacles)} organs), robot {robot.name}, link radius {rho:g} mm"
        )
        print(f"  start {fmt_vec(res.start)} rad, goal {fmt_vec(res.goal)} rad")
        print(f"  {res.summary()}")
        if res.trajectory is not None:
            print(f"  {res.trajectory.summary()}")
            if args.output:
                print(f"  trajectory: {args.output} ({len(res.trajectory.t)} rows)")
    return 0 if res.success else 1
