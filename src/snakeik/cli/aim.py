"""``snakeik aim``: the approach map of a lesion -- from which directions the tool can point at it."""

from __future__ import annotations

import argparse
from typing import Any

from snakeik.cli._common import (
    add_lesion_argument,
    check_output_file,
    dump_json,
    fmt_vec,
    load_robot,
    number_arg,
)


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "aim",
        help="approach map of a lesion: the tool directions reaching it from a standoff, clear of the organs",
        description="For N tool directions spread evenly over the sphere, solve position + direction\n"
        "with the insertion stage as a joint (docs/aiming.md) for the tip at\n"
        "LESION - STANDOFF * direction, the tool pointing at the lesion, and measure the clearance\n"
        "of every link to the scene's organs.  Prints the counts and the best direction (largest\n"
        "clearance, then joint margin).\n"
        "Exit status: 0 when some direction is feasible, 1 when none is, 2 on bad input,\n"
        "130 after Ctrl-C.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "scene", metavar="SCENE", help="scene .toml/.json with [[obstacles]], or a built-in name (paper_fig9)"
    )
    p.add_argument(
        "--robot",
        default="",
        help="preset name or robot .json/.toml file (default: the scene's robot); a 4-link lead module",
    )
    add_lesion_argument(p, "lesion point, mm", required=True)
    p.add_argument(
        "--standoff", type=number_arg, required=True, metavar="MM", help="tip-to-lesion distance, mm"
    )
    p.add_argument("--directions", type=int, default=10_000, help="number of directions (default 10000)")
    p.add_argument(
        "--margin",
        type=number_arg,
        default=0.0,
        metavar="MM",
        help="clearance a feasible direction needs (mm)",
    )
    p.add_argument(
        "--link-radius",
        type=number_arg,
        default=None,
        metavar="MM",
        help="capsule radius (default: the scene's)",
    )
    p.add_argument("--threads", type=int, default=0, help="threads of the solve (default 0: one per core)")
    p.add_argument("--plot", metavar="MAP.png", help="save the map (equal-area projection) to this image")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from snakeik.ik.approach import approach_map
    from snakeik.safety.scene import load_scene

    check_output_file(args.plot, "--plot")  # refused before the map is computed
    scene = load_scene(args.scene)
    robot = load_robot(args.robot) if args.robot else scene.make_robot()
    rho = scene.link_radius if args.link_radius is None else args.link_radius
    amap = approach_map(
        robot,
        args.lesion,
        args.standoff,
        scene.obstacles,
        count=args.directions,
        link_radius=rho,
        margin_mm=args.margin,
        threads=args.threads,
    )
    if args.plot:
        from snakeik.plotting import plot_approach_map

        plot_approach_map(amap, args.plot)
    best = amap.best
    if args.json:
        record: dict[str, Any] = {
            "scene": args.scene,
            "robot": robot.name,
            "lesion": list(args.lesion),
            "standoff_mm": args.standoff,
            "directions": int(amap.directions.shape[0]),
            "reached": int(amap.reached.sum()),
            "feasible": int(amap.feasible.sum()),
            "margin_mm": amap.margin_mm,
            "seconds": amap.seconds,
            "best": None
            if best < 0
            else {
                "direction": amap.directions[best],
                "clearance_mm": amap.clearance_mm[best],
                "joint_margin_rad": amap.joint_margin_rad[best],
                "q": amap.q[best],
                "insertion_mm": amap.insertion[best],
            },
        }
        if args.plot:
            record["plot"] = args.plot
        print(dump_json(record))
    else:
        print(
            f"robot {robot.name}, scene {args.scene}, lesion {fmt_vec(args.lesion)} mm, "
            f"standoff {args.standoff:g} mm"
        )
        print(f"  {amap.summary()}")
        if best >= 0:
            print(f"  q         = {fmt_vec(amap.q[best], 6)} rad")
            print(f"  insertion = {float(amap.insertion[best]):.6f} mm")
        if args.plot:
            print(f"  wrote {args.plot}")
    return 0 if best >= 0 else 1
