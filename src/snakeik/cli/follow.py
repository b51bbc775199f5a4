"""``snakeik follow``: follow-the-lead motion of a whole snake through a scene's lumen."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from snakeik.cli._common import check_output_file, fmt_vec, number_arg
from snakeik.cli._timing import (
    add_timing_arguments,
    emit,
    limits_from,
    timing_options,
    wants_timing,
)

if TYPE_CHECKING:
    from snakeik.model.robot import Robot
    from snakeik.motion.follow import FollowMetrics, FollowPlan, FollowScene
    from snakeik.motion.timing import TimedTrajectory


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "follow", help="follow-the-lead: advance a whole N-module snake along a scene's path (mm)"
    )
    p.add_argument(
        "scene",
        metavar="SCENE_FILE",
        help='scene .toml/.json with [[obstacles]], [path] (type = "points") and optional [lumen], '
        "or a built-in name such as lumen_demo",
    )
    p.add_argument(
        "--modules", type=int, default=None, help="number of modules N (2N links; default: the scene's robot)"
    )
    p.add_argument(
        "--step",
        type=number_arg,
        default=None,
        metavar="MM",
        help="stage advance per state in mm (default one module length, 64.12 mm)",
    )
    p.add_argument(
        "--interpolation",
        default="replay",
        choices=("replay", "track", "joint"),
        help="motion between module steps (default replay; see docs/follow_the_lead.md)",
    )
    p.add_argument("--lead-modules", type=int, default=1, help="modules in the lead (default 1)")
    p.add_argument("--method", default="exact", choices=("exact",), help="lead IK (the exact solver)")
    p.add_argument(
        "--criterion",
        default="closest",
        choices=("closest", "limits", "clearance"),
        help="exact solver's redundancy criterion (lead of >= 2 modules)",
    )
    p.add_argument("--plot", metavar="OUT.png", help="save a 3-D plot of the body at every module step")
    p.add_argument("--animate", metavar="OUT.gif", help="save an animation of the motion (Pillow)")
    p.add_argument("--json", action="store_true", help="print the metrics and per-state data as JSON")
    add_timing_arguments(p)
    p.set_defaults(run=run)
    return p


@dataclass(frozen=True)
class _FollowRun:
    """What one ``snakeik follow`` computed: the scene, the robot, its plan and the plan's metrics."""

    follow_scene: FollowScene
    robot: Robot
    plan: FollowPlan
    metrics: FollowMetrics
    #: Scene name shown in titles and text: the scene's own name, else the argument.
    label: str


def run(args: argparse.Namespace) -> int:
    for flag, path in (("--plot", args.plot), ("--animate", args.animate), ("--output", args.output)):
        check_output_file(path, flag)  # refused before the plan is computed and a figure half-built
    result = _follow(args)
    traj = _timed(args, result) if wants_timing(args) else None
    _save_figures(args, result)
    emit(
        args,
        traj,
        lambda: _as_json(args, result),
        lambda: _print_text(args, result),
        "  trajectory: {output} ({rows} rows; insertion columns at the end)",
    )
    return 0


def _timed(args: argparse.Namespace, r: _FollowRun) -> TimedTrajectory:
    """Time-parametrise the plan's states (joints and the insertion stage, straight lines between states)."""
    from snakeik.motion.timing import time_parametrize

    return time_parametrize(
        r.robot,
        r.plan.q,
        insertion=r.plan.insertion,
        limits=limits_from(args, r.robot.n),
        obstacles=r.follow_scene.obstacles,
        link_radius=r.follow_scene.link_radius,
        **timing_options(args),  # type: ignore[arg-type]
    )


def _robot(args: argparse.Namespace, fs: FollowScene) -> Robot:
    """The scene's robot, or the ``--modules`` preset."""
    from snakeik.model.presets import preset

    if args.modules is None:
        return fs.scene.make_robot()
    if args.modules < 1:
        raise ValueError(f"--modules must be >= 1, got {args.modules}")
    return preset(f"snake-{args.modules}module")


def _follow(args: argparse.Namespace) -> _FollowRun:
    """Load the scene, plan the motion and measure it (all library calls)."""
    from snakeik.motion.follow import follow_metrics, load_follow_scene, plan_follow

    fs = load_follow_scene(args.scene)
    robot = _robot(args, fs)
    plan = plan_follow(
        robot,
        fs.centerline,
        lead_modules=args.lead_modules,
        step_mm=args.step,
        interpolation=args.interpolation,
        method=args.method,
        criterion=args.criterion,
        obstacles=fs.obstacles,
        link_radius=fs.link_radius,
    )
    met = follow_metrics(
        plan, obstacles=fs.obstacles, link_radius=fs.link_radius, lumen_radius=fs.lumen_radius
    )
    return _FollowRun(fs, robot, plan, met, label=fs.scene.name or args.scene)


def _save_figures(args: argparse.Namespace, r: _FollowRun) -> None:
    """Write ``--plot`` and ``--animate`` files."""
    if args.plot:
        from snakeik.plotting import plot_follow

        plot_follow(
            r.plan,
            args.plot,
            obstacles=r.follow_scene.obstacles,
            title=f"follow-the-lead: {r.robot.name} in {r.label}",
        )
    if args.animate:
        from snakeik.plotting import animate_follow

        animate_follow(
            r.plan,
            args.animate,
            obstacles=r.follow_scene.obstacles,
            title=f"{r.robot.name} in {r.label}",
        )


def _as_json(args: argparse.Namespace, r: _FollowRun) -> dict[str, Any]:
    """The ``--json`` document: run description, metrics and per-state arrays."""
    plan, met = r.plan, r.metrics
    return {
        "scene": r.follow_scene.scene.name,
        "robot": r.robot.name,
        "modules": plan.n_modules,
        "module_length_mm": plan.module_length_mm,
        "lead_modules": plan.lead_modules,
        "interpolation": plan.interpolation,
        "method": plan.method,
        "stop_reason": plan.stop_reason,
        "metrics": met.as_dict(),
        "states": {
            "step": plan.step,
            "fraction": plan.fraction,
            "is_key": plan.is_key,
            "insertion_mm": plan.insertion,
            "q": plan.q,
            "tip": plan.tip,
            "tip_error_mm": met.tip_error_mm,
            "deviation_mm": met.deviation_mm,
            "deviation_mean_mm": met.deviation_mean_mm,
            "min_clearance_mm": met.min_clearance_mm,
            "ik_status": plan.status,
        },
        "pose_repeat_error_mm": met.pose_repeat_error_mm,
        "collisions": [vars(c) for c in met.collisions],
        "plot": args.plot,
        "animation": args.animate,
    }


def _print_text(args: argparse.Namespace, r: _FollowRun) -> None:
    """The text report: header, one row per module step, the metrics' summary, files written."""
    plan, met, robot = r.plan, r.metrics, r.robot
    print(
        f"follow-the-lead: {robot.name} ({plan.n_modules} modules, {robot.n} joints, "
        f"module {plan.module_length_mm:.2f} mm, length {plan.robot_length_mm:.2f} mm) in scene {r.label}"
    )
    print(
        f"  lead = last {plan.lead_modules} module(s); stage step "
        f"{plan.module_length_mm * plan.lead_modules:.2f} mm per module step, "
        f"{plan.n_states - 1} states after the start; interpolation {plan.interpolation}; "
        f"lead IK {plan.method}; stopped at {plan.stop_reason}"
    )
    print(f"  {'step':>4}  {'stage (mm)':>10}  {'tip':>28}  {'tip err':>9}  {'dev max':>8}  {'min clr':>8}")
    for i in range(plan.n_states):
        if not plan.is_key[i]:
            continue
        print(
            f"  {plan.step[i]:>4}  {plan.insertion[i]:>10.2f}  {fmt_vec(plan.tip[i], 2):>28}  "
            f"{met.tip_error_mm[i]:>9.2e}  {met.deviation_mm[i]:>8.3f}  {met.min_clearance_mm[i]:>8.2f}"
        )
    for line in met.summary().splitlines():
        print(f"  {line}")
    for path, what in ((args.plot, "plot"), (args.animate, "animation")):
        if path:
            print(f"  {what}: {path}")
