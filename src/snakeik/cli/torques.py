"""``snakeik torques``: static joint torques over a joint grid and, optionally, along a scene's path."""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from snakeik.cli._common import load_robot


def _per_joint(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"--per-joint must be >= 1, got {value}")
    return value


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "torques",
        help="joint torques under gravity (workspace map) and along a scene's path, with motor needs",
        description="Static gravity torque of every joint over a grid of joint values (max |tau| per "
        "joint), and with --path the exact IK along the scene's via-points timed as quintic moves at the "
        "drive's limits, with inverse-dynamics torque, motor torque and current. Mass model and drive: "
        "snakeik.model.mass.MassModel and snakeik.model.actuator.ActuatorModel defaults (assumptions; "
        "see docs/digital_twin.md). Writes CSV files and plots into --out.",
    )
    p.add_argument("robot", metavar="ROBOT", help="preset name or robot .json/.toml file")
    p.add_argument("--path", metavar="SCENE", help="scene file or built-in scene name (e.g. paper_fig9)")
    p.add_argument(
        "--per-joint",
        type=_per_joint,
        default=None,
        help="grid values per joint (default: 21 up to 4 joints, fewer beyond; <= 200,000 configurations)",
    )
    p.add_argument("--actuator", metavar="FILE", help="actuator .toml/.json (fields of ActuatorModel)")
    p.add_argument("--no-plot", action="store_true", help="CSV only")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(run=run)
    return p


def _default_per_joint(n: int) -> int:
    return max(2, min(21, int(200_000 ** (1.0 / n))))


def _write_csv(path: Path, header: list[str], rows: np.ndarray) -> None:
    from snakeik.model.files import atomic_write

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([repr(float(x)) for x in row])
    atomic_write(path, buf.getvalue())


def run(args: argparse.Namespace) -> int:
    from snakeik.dynamics import (
        gravity_torques,
        inverse_dynamics,
        joint_grid,
        joint_loads,
        quintic_trajectory,
    )
    from snakeik.dynamics import torque_map as make_map
    from snakeik.model.actuator import ActuatorModel

    robot = load_robot(args.robot)
    act = ActuatorModel.load(args.actuator) if args.actuator else ActuatorModel.default()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    k = args.per_joint or _default_per_joint(robot.n)
    tmap = make_map(robot, joint_grid(robot, k))
    n = robot.n
    print(f"robot {robot.name}: {n} joints; grid {k}^{n} = {tmap.count:,} configurations, gravity -Z")
    print("joint  max|tau| (N·m)  rms (N·m)  motor torque (mN·m)  current (mA)  of rating")
    loads = joint_loads(tmap.max_abs_nm, act)
    for j in range(n):
        print(
            f"{j + 1:5d}  {tmap.max_abs_nm[j]:14.6f}  {tmap.rms_nm[j]:9.6f}  "
            f"{loads.motor_torque_nm[j] * 1e3:19.5f}  {loads.motor_current_a[j] * 1e3:12.4f}  "
            f"{loads.utilisation[j]:9.5f}"
        )
    _write_csv(
        out / "torque_map.csv",
        [
            "joint",
            "max_abs_nm",
            "rms_nm",
            "motor_torque_nm",
            "motor_current_a",
            *[f"q_at_max{i + 1}" for i in range(n)],
        ],
        np.column_stack(
            [
                np.arange(1, n + 1),
                tmap.max_abs_nm,
                tmap.rms_nm,
                loads.motor_torque_nm,
                loads.motor_current_a,
                tmap.q_at_max,
            ]
        ),
    )
    files = [out / "torque_map.csv"]
    profile = None
    if args.path:
        from snakeik.motion.path import follow_path
        from snakeik.safety.scene import load_scene

        scene = load_scene(args.path)
        # the path of ROBOT (not of the scene's own robot, which the grid above does not describe)
        srobot = robot
        res = follow_path(
            robot,
            scene.via_points(),
            scene.obstacles,
            method="exact",
            avoid=True,
            link_radius=scene.link_radius,
        )
        q_via = np.vstack([np.zeros(srobot.n), np.asarray(res.q)])
        traj = quintic_trajectory(
            q_via,
            velocity_limit_rad_s=act.velocity_limit_rad_s,
            acceleration_limit_rad_s2=0.5 * act.acceleration_limit_rad_s2,
        )
        static = gravity_torques(srobot, traj.q)
        dynamic = inverse_dynamics(srobot, traj.q, traj.qd, traj.qdd)
        pl = joint_loads(dynamic, act, qdd=traj.qdd)
        m = srobot.n
        _write_csv(
            out / "path_torques.csv",
            [
                "t_s",
                *[f"q{i + 1}" for i in range(m)],
                *[f"static{i + 1}_nm" for i in range(m)],
                *[f"dynamic{i + 1}_nm" for i in range(m)],
                *[f"motor{i + 1}_nm" for i in range(m)],
                *[f"current{i + 1}_a" for i in range(m)],
            ],
            np.column_stack([traj.t, traj.q, static, dynamic, pl.motor_torque_nm, pl.motor_current_a]),
        )
        files.append(out / "path_torques.csv")
        print(
            f"path {scene.name}: {len(res.q)} via-points"
            + (f" ({len(res.unreachable)} unreachable: nearest postures used)" if res.unreachable else "")
            + f", {traj.t[-1]:.2f} s of quintic moves; max |static| "
            + ", ".join(f"{x:.5f}" for x in np.abs(static).max(axis=0))
            + " N·m; max |dynamic| "
            + ", ".join(f"{x:.5f}" for x in np.abs(dynamic).max(axis=0))
            + f" N·m; peak motor current {np.abs(pl.motor_current_a).max() * 1e3:.2f} mA"
        )
        profile = (traj, static, dynamic, pl)
    if not args.no_plot:
        files.append(_plot(out / "torques.png", robot.name, tmap, act, profile))
    for f in files:
        print(f"wrote {f}")
    return 0


def _plot(path: Path, name: str, tmap: Any, act: Any, profile: Any) -> Path:
    from snakeik.model.files import atomic_path
    from snakeik.plotting import _plt

    plt = _plt()
    ncols = 2 if profile is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(6 * ncols, 4), squeeze=False)
    ax = axes[0, 0]
    j = np.arange(1, tmap.max_abs_nm.size + 1)
    ax.bar(j - 0.2, tmap.max_abs_nm * 1e3, width=0.4, label="max |tau|")
    ax.bar(j + 0.2, tmap.rms_nm * 1e3, width=0.4, label="RMS")
    ax.set_xticks(j)
    ax.set_xlabel("joint")
    ax.set_ylabel("static gravity torque (mN·m)")
    ax.set_title(f"{name}: {tmap.count:,} configurations (rating {act.effort_limit_nm:g} N·m)")
    ax.legend()
    if profile is not None:
        traj, static, dynamic, _ = profile
        ax = axes[0, 1]
        for i in range(static.shape[1]):
            (line,) = ax.plot(traj.t, dynamic[:, i] * 1e3, label=f"joint {i + 1}")
            ax.plot(traj.t, static[:, i] * 1e3, "--", color=line.get_color(), lw=0.8)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("joint torque (mN·m); dashed: static")
        ax.set_title("along the path (quintic moves)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path
