"""``snakeik path``: follow a scene's via-points with collision detection and avoidance."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from snakeik.cli._common import add_lesion_argument, check_output_file, fmt_vec, number_arg
from snakeik.cli._timing import (
    add_timing_arguments,
    emit,
    limits_from,
    timing_options,
    wants_timing,
)
from snakeik.ik.result import Status

if TYPE_CHECKING:
    from snakeik.model.robot import Robot
    from snakeik.motion.path import PathResult
    from snakeik.motion.timing import TimedTrajectory
    from snakeik.safety.scene import Scene


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "path",
        help="follow a scene's via-points (obstacles as spheres) with collision checks and avoidance",
        description="Solve every via-point of a scene file (TOML/JSON, or a built-in scene name such as "
        "paper_fig9), check each via-point and each joint-space transition against the obstacles, "
        "and print per via-point joint angles, tip error, minimum clearance and collisions. "
        "Exit status 0 when the path is collision-free and every via-point reached, 1 otherwise.",
    )
    p.add_argument("scene", metavar="SCENE_FILE", help="scene .toml/.json file, or a built-in scene name")
    p.add_argument("--method", choices=("exact", "paper"), default="exact", help="IK method (default exact)")
    p.add_argument(
        "--avoid",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="search collision-free alternative solutions (default on)",
    )
    p.add_argument(
        "--detector",
        choices=("capsule", "paper"),
        default="capsule",
        help="collision test: exact capsules (default) or the paper's Eq. 16",
    )
    p.add_argument(
        "--link-radius",
        type=number_arg,
        default=None,
        metavar="MM",
        help="capsule radius of every link, mm (default: the scene's)",
    )
    p.add_argument(
        "--margin", type=number_arg, default=0.0, metavar="MM", help="required clearance, mm (default 0)"
    )
    p.add_argument(
        "--on-unreachable",
        choices=("continue", "stop"),
        default="continue",
        help="at a via-point not reached: go on from the nearest configuration, or stop (default continue)",
    )
    p.add_argument("--plot", metavar="OUT.png", help="save a 3-D figure of postures, path and obstacles")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_lesion_argument(
        p,
        "keep the tool pointing at this point, mm: each via-point's pose is position + direction "
        "(the stage solved as a joint), continuous from the previous one; exit 1 if a via-point is not "
        "aimed, collides or jumps",
    )
    p.add_argument(
        "--aim-criterion",
        choices=("closest", "clearance"),
        default="closest",
        help="with --lesion: each pose closest to the previous one (default) or farthest from the organs",
    )
    add_timing_arguments(p)
    p.set_defaults(run=run)
    return p


def _pairs(flags: NDArray[np.bool_], names: tuple[str, ...]) -> str:
    pairs = [f"link{int(link) + 1}/{names[int(k)]}" for link, k in zip(*np.nonzero(flags), strict=True)]
    return ", ".join(pairs) if pairs else "-"


@dataclass(frozen=True)
class _PathRun:
    """What one ``snakeik path`` computed: the scene, its robot and the path result."""

    scene: Scene
    robot: Robot
    result: PathResult


def run(args: argparse.Namespace) -> int:
    check_output_file(args.output, "--output")  # refused before the path is computed
    check_output_file(args.plot, "--plot")
    if args.lesion is not None:
        return _run_aimed(args)
    r = _follow(args)
    traj = _timed(args, r) if wants_timing(args) else None
    if args.plot:
        _save_plot(args, r)
    emit(
        args,
        traj,
        lambda: {**r.result.as_dict(), "scene": r.scene.name, "robot": r.robot.name},
        lambda: _print_text(args, r),
        "trajectory: {output} ({rows} rows)",
    )
    ok = r.result.collision_free and not r.result.unreachable
    if traj is not None:
        ok = ok and (len(r.scene.obstacles) == 0 or traj.collision_free)
    return 0 if ok else 1


def _run_aimed(args: argparse.Namespace) -> int:
    """``--lesion``: the via-points with the tool pointing at the lesion (``snakeik.motion.aim_path``)."""
    from snakeik.motion.aim_path import aim_path
    from snakeik.safety.scene import load_scene

    if args.method != "exact":
        raise ValueError("--lesion aims with the exact solver: --method paper does not apply")
    if args.plot:
        raise ValueError("--plot draws position-only paths: not with --lesion")
    scene = load_scene(args.scene)
    robot = scene.make_robot()
    targets = np.asarray(scene.path.via_points(), dtype=float)
    lesion = np.asarray(args.lesion, dtype=float)
    rho = args.link_radius if args.link_radius is not None else scene.link_radius
    clearance = args.aim_criterion == "clearance"
    if clearance and not len(scene.obstacles):
        raise ValueError("--aim-criterion clearance needs a scene with obstacles")
    path = aim_path(
        robot,
        targets,
        lesion=lesion,
        criterion=args.aim_criterion,
        obstacles=scene.obstacles if clearance else None,
        link_radius=rho,
    )
    clear = np.full(len(targets), np.inf)
    if len(scene.obstacles):
        from snakeik.safety.collision import check_collisions

        for k in range(len(targets)):
            rep = check_collisions(
                robot.with_insertion(float(path.insertion[k])), path.q[k], scene.obstacles, link_radius=rho
            )
            clear[k] = float(rep.min_clearance_mm)
    traj = None
    if wants_timing(args):
        from snakeik.motion.timing import time_parametrize

        traj = time_parametrize(
            robot,
            path.q,
            limits=limits_from(args, robot.n),
            obstacles=scene.obstacles,
            link_radius=rho,
            insertion=path.insertion,
            **timing_options(args),  # type: ignore[arg-type]
        )

    def as_dict() -> dict[str, Any]:
        return {
            "scene": scene.name,
            "robot": robot.name,
            "lesion_mm": lesion.tolist(),
            "criterion": args.aim_criterion,
            "via_points": [
                {
                    "target_mm": targets[k].tolist(),
                    "direction": path.directions[k].tolist(),
                    "q_rad": path.q[k].tolist(),
                    "insertion_mm": float(path.insertion[k]),
                    "error_mm": float(path.error_mm[k]),
                    "error_rad": float(path.error_rad[k]),
                    "success": bool(path.success[k]),
                    "min_clearance_mm": float(clear[k]),
                }
                for k in range(len(targets))
            ],
            "step_rad": path.step_rad.tolist(),
            "jumps": [int(k) for k in path.jumps],
        }

    def print_text() -> None:
        print(
            f"scene {scene.name}, robot {robot.name}: {len(targets)} via-points aimed at the lesion "
            f"{fmt_vec(lesion, 2)} mm (stage solved, criterion {args.aim_criterion})"
        )
        print(
            f"{'P':>4} {'target (mm)':>26}  {'q (rad)':>40} {'stage mm':>9} {'err mm':>8} {'err rad':>8} "
            f"{'clear mm':>9}"
        )
        for k in range(len(targets)):
            print(
                f"{'P' + str(k + 1):>4} {fmt_vec(targets[k], 2):>26}  {fmt_vec(path.q[k], 4):>40} "
                f"{path.insertion[k]:9.3f} {path.error_mm[k]:8.2g} {path.error_rad[k]:8.2g} {clear[k]:9.2f}"
                + ("" if path.success[k] else "  UNREACHABLE")
                + ("  COLLISION" if clear[k] < 0.0 else "")
            )
        jumps = ", ".join(f"P{k + 1}-P{k + 2}" for k in path.jumps) or "none"
        print(
            f"aimed: {int(path.success.sum())}/{len(targets)} via-points; colliding via-points: "
            f"{int((clear < 0.0).sum())}; joint jumps: {jumps}"
        )

    emit(args, traj, as_dict, print_text, "trajectory: {output} ({rows} rows)")
    ok = bool(path.success.all()) and path.jumps.size == 0 and bool(np.all(clear >= 0.0))
    if traj is not None:
        ok = ok and (len(scene.obstacles) == 0 or traj.collision_free)
    return 0 if ok else 1


def _timed(args: argparse.Namespace, r: _PathRun) -> TimedTrajectory:
    """Time-parametrise the via-point configurations (joint-space straight lines between them)."""
    from snakeik.motion.timing import time_parametrize

    return time_parametrize(
        r.robot,
        r.result.q,
        limits=limits_from(args, r.robot.n),
        obstacles=r.scene.obstacles,
        link_radius=r.result.link_radius,
        **timing_options(args),  # type: ignore[arg-type]
    )


def _follow(args: argparse.Namespace) -> _PathRun:
    """Load the scene and follow its via-points (library calls)."""
    from snakeik.motion.path import follow_scene
    from snakeik.safety.scene import load_scene

    scene = load_scene(args.scene)
    robot = scene.make_robot()
    opts: dict[str, float] = {}
    if args.link_radius is not None:
        opts["link_radius"] = args.link_radius
    res = follow_scene(
        scene,
        method=args.method,
        avoid=args.avoid,
        detector=args.detector,
        margin_mm=args.margin,
        on_unreachable=args.on_unreachable,
        **opts,
    )
    return _PathRun(scene, robot, res)


def _save_plot(args: argparse.Namespace, r: _PathRun) -> None:
    """Write the ``--plot`` figure."""
    from snakeik.plotting import plot_path_result

    plot_path_result(
        r.robot,
        r.result,
        args.plot,
        obstacles=r.scene.obstacles,
        path_points=r.scene.path.dense(),
        title=f"{r.scene.name}: {args.method}, {'avoid' if args.avoid else 'plain'}",
    )


def _print_text(args: argparse.Namespace, r: _PathRun) -> None:
    """The text report: header, via-point table, transitions, unreachable/stopped notes, summary."""
    res = r.result
    print(
        f"scene {r.scene.name} ({len(r.scene.obstacles)} obstacles), robot {r.robot.name}, "
        f"method {args.method}, "
        f"{'avoidance on' if args.avoid else 'no avoidance'}, detector {res.detector}, "
        f"link radius {res.link_radius:g} mm, tolerance {res.tolerance_mm:g} mm"
    )
    _print_via_points(res)
    _print_transitions(res)
    if res.unreachable:
        print(
            f"unreachable via-points (not within {res.tolerance_mm:g} mm): "
            + ", ".join(f"P{i + 1}" for i in res.unreachable)
        )
    if res.stopped_at is not None:
        print(
            f"stopped at P{res.stopped_at + 1} (--on-unreachable stop); "
            f"{len(res.targets) - len(res.q)} via-points not attempted"
        )
    print(res.summary())


def _print_via_points(res: PathResult) -> None:
    """One row per via-point reached or attempted: target, q, error, clearance, status, collisions."""
    print(
        f"{'P':>4} {'target (mm)':>26}  {'q (rad)':>34} {'err mm':>8} {'clear mm':>9}  "
        f"{'status':<11} {'option':<16} collisions"
    )
    for i in range(len(res.q)):
        print(
            f"{'P' + str(i + 1):>4} {fmt_vec(res.targets[i], 2):>26}  {fmt_vec(res.q[i], 4):>34} "
            f"{res.error_mm[i]:8.3g} {res.min_clearance_mm[i]:9.2f}  "
            f"{Status(int(res.status[i])).name:<11} "
            f"{res.option[i]:<16} {_pairs(res.collisions[i], res.obstacle_names)}"
        )


def _print_transitions(res: PathResult) -> None:
    """One line per joint-space transition between consecutive via-points."""
    print("transitions (joint-space straight lines):")
    for i in range(len(res.max_joint_step)):
        print(
            f"  P{i + 1}-P{i + 2}: max joint step {res.max_joint_step[i]:.3f} rad, "
            f"{int(res.transition_steps[i]) + 1} samples, min clearance "
            f"{res.transition_min_clearance_mm[i]:.2f} mm, "
            f"collisions {_pairs(res.transition_collisions[i], res.obstacle_names)}"
        )
