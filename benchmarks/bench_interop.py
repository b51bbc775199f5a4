"""URDF/MJCF interop figures (issue #12): outside loaders vs snakeik FK, import accuracy, timings.

For each robot of the issue (paper-2link, paper-4link, the 4- and 6-module snakes with an
insertion, a random custom DH robot with d != 0, offsets, limits and a rotated, shifted base)
and each loader (yourdfpy, pinocchio, MuJoCo ``mj_kinematics`` at site ``tip``): the largest
difference of the tip and of every joint origin from ``snakeik.fk_frames`` / ``fk_joints`` (mm)
over random configurations and stage positions.  Then random non-DH URDFs (non-zero rpy on
every joint, random axes, a stage) imported with ``from_urdf`` against yourdfpy, the MJCF
hold test (gravity off, position actuators) and export/import timings.

    python benchmarks/bench_interop.py            # 10,000 configurations per robot and loader
    python benchmarks/bench_interop.py --quick    # 1,000

Writes ``benchmarks/results/interop.json`` and ``interop.md``.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import platform
import sys
import time
import zlib
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import yourdfpy

import snakeik
from snakeik import Robot
from snakeik.model import from_urdf
from snakeik.model.actuator import ActuatorModel

OUT = Path(__file__).resolve().parent / "results"


def custom_robot(seed: int = 12) -> Robot:
    rng = np.random.default_rng(seed)
    n = 5
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    base = np.eye(4)
    base[:3, :3], base[:3, 3] = q, rng.uniform(-40, 40, 3)
    lo = rng.uniform(-3.0, -0.5, n)
    return Robot(
        a=rng.uniform(5, 60, n),
        alpha=rng.uniform(-math.pi, math.pi, n),
        d=rng.uniform(-20, 20, n),
        theta_offset=rng.uniform(-math.pi, math.pi, n),
        limits=np.column_stack([lo, lo + rng.uniform(1.0, 3.0, n)]),
        base=base,
        insertion=15.0,
        insertion_limits=[-10.0, 120.0],
        name="custom-dh",
    )


def robots() -> dict[str, tuple[Robot, tuple[float, float]]]:
    return {
        "paper-2link": (snakeik.preset("paper-2link"), (-50.0, 50.0)),
        "paper-4link": (snakeik.preset("paper-4link"), (-50.0, 50.0)),
        "snake-4module": (snakeik.preset("snake-4module").with_insertion(40.0), (0.0, 300.0)),
        "snake-6module": (snakeik.preset("snake-6module").with_insertion(80.0), (0.0, 300.0)),
        "custom-dh": (custom_robot(), (-10.0, 120.0)),
    }


def reference(robot: Robot, q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = np.empty((len(s), robot.n + 1, 3))
    tips = np.empty((len(s), 4, 4))
    for k in range(len(s)):
        r = robot.with_insertion(float(s[k]))
        pts[k] = snakeik.fk_joints(r, q[k])
        tips[k] = snakeik.fk_frames(r, q[k])[-1]
    return pts, tips


def run_yourdfpy(robot: Robot, q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = yourdfpy.URDF.load(io.StringIO(robot.to_urdf()), build_scene_graph=True, load_meshes=False)
    pts = np.empty((len(s), robot.n + 1, 3))
    tips = np.empty((len(s), 4, 4))
    for k in range(len(s)):
        u.update_cfg(np.r_[s[k] / 1000.0, q[k]])
        tips[k] = u.get_transform("tip", "world")
        for i in range(robot.n):
            pts[k, i] = u.get_transform(f"link{i + 1}", "world")[:3, 3]
        pts[k, -1] = tips[k][:3, 3]
    return pts, tips


def run_pinocchio(robot: Robot, q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    model = pin.buildModelFromXML(robot.to_urdf())
    data = model.createData()
    ids = [model.getJointId(f"joint{i + 1}") for i in range(robot.n)]
    tip = model.getFrameId("tip")
    pts = np.empty((len(s), robot.n + 1, 3))
    tips = np.empty((len(s), 4, 4))
    for k in range(len(s)):
        pin.framesForwardKinematics(model, data, np.r_[s[k] / 1000.0, q[k]])
        tips[k] = data.oMf[tip].homogeneous
        for i, jid in enumerate(ids):
            pts[k, i] = data.oMi[jid].translation
        pts[k, -1] = tips[k][:3, 3]
    return pts, tips


def run_mujoco(robot: Robot, q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link{i + 1}") for i in range(robot.n)]
    pts = np.empty((len(s), robot.n + 1, 3))
    tips = np.zeros((len(s), 4, 4))
    for k in range(len(s)):
        d.qpos[0], d.qpos[1:] = s[k] / 1000.0, q[k]
        mujoco.mj_kinematics(m, d)
        tips[k, :3, 3], tips[k, :3, :3], tips[k, 3, 3] = (
            d.site_xpos[site],
            d.site_xmat[site].reshape(3, 3),
            1.0,
        )
        pts[k, :-1], pts[k, -1] = d.xpos[bodies], d.site_xpos[site]
    return pts, tips


LOADERS = {"yourdfpy": run_yourdfpy, "pinocchio": run_pinocchio, "mujoco": run_mujoco}


def random_non_dh_urdf(rng: np.random.Generator, n: int) -> str:
    """A chain with a stage, random origins (non-zero rpy everywhere), random axes, fixed joints."""

    def vec(v: np.ndarray) -> str:
        return " ".join(repr(float(x)) for x in v)

    parts = ['<robot name="random">', '<link name="root"/><link name="stage_link"/>']
    parts.append(
        '<joint name="stage" type="prismatic"><parent link="root"/><child link="stage_link"/>'
        f'<origin xyz="{vec(rng.uniform(-0.05, 0.05, 3))}" rpy="{vec(rng.uniform(-1, 1, 3))}"/>'
        '<axis xyz="0 1 0"/><limit lower="-0.05" upper="0.1" effort="1" velocity="1"/></joint>'
    )
    parent = "stage_link"
    for i in range(n):
        xyz, rpy, axis = rng.uniform(-0.05, 0.05, 3), rng.uniform(-1.5, 1.5, 3), rng.normal(size=3)
        if i == 0:  # joint 1 must turn about an axis perpendicular to the stage's (y)
            rpy = np.array([0.0, rng.uniform(-1.5, 1.5), 0.0])
            axis[1] = 0.0
        parts.append(
            f'<link name="l{i}"/><joint name="j{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="l{i}"/><origin xyz="{vec(xyz)}" rpy="{vec(rpy)}"/><axis xyz="{vec(axis)}"/>'
            '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        )
        parent = f"l{i}"
        if i % 2:
            parts.append(
                f'<link name="f{i}"/><joint name="fj{i}" type="fixed"><parent link="{parent}"/>'
                f'<child link="f{i}"/><origin xyz="{vec(rng.uniform(-0.02, 0.02, 3))}" '
                f'rpy="{vec(rng.uniform(-1, 1, 3))}"/></joint>'
            )
            parent = f"f{i}"
    parts.append(
        f'<link name="tool"/><joint name="tj" type="fixed"><parent link="{parent}"/><child link="tool"/>'
        f'<origin xyz="{vec(rng.uniform(-0.03, 0.03, 3))}" rpy="{vec(rng.uniform(-1, 1, 3))}"/>'
        "</joint></robot>"
    )
    return "".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1,000 configurations instead of 10,000")
    args = parser.parse_args(argv)
    count = 1_000 if args.quick else 10_000
    data: dict = {
        "machine": f"{platform.machine()} {platform.system()}, 2 shared cores (noisy: 7 helpers running)",
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "pinocchio": pin.__version__,
        "configurations": count,
        "loaders": {},
    }
    for name, (robot, travel) in robots().items():
        rng = np.random.default_rng(zlib.crc32(name.encode()))
        q = rng.uniform(robot.limits[:, 0], robot.limits[:, 1], (count, robot.n))
        s = rng.uniform(*travel, count)
        want_pts, want_tips = reference(robot, q, s)
        for loader, run in LOADERS.items():
            t = time.perf_counter()
            pts, tips = run(robot, q, s)
            dt = time.perf_counter() - t
            row = {
                "tip_mm": float(np.abs(tips[:, :3, 3] * 1000 - want_tips[:, :3, 3]).max()),
                "joints_mm": float(np.abs(pts * 1000 - want_pts).max()),
                "tip_rotation": float(np.abs(tips[:, :3, :3] - want_tips[:, :3, :3]).max()),
                "seconds": dt,
            }
            data["loaders"][f"{loader}/{name}"] = row
            print(f"{loader:9s} {name:14s} tip {row['tip_mm']:.2e} mm  joints {row['joints_mm']:.2e} mm  "
                  f"rot {row['tip_rotation']:.1e}  {dt:.1f} s")  # fmt: skip
    # random non-DH URDFs through from_urdf vs yourdfpy
    rng = np.random.default_rng(2026)
    worst, n_cfg = 0.0, 0
    for trial in range(5):
        text = random_non_dh_urdf(rng, 4 + trial)
        robot = from_urdf(text, tip_link="tool")
        u = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)
        for _ in range(count // 5):
            q = rng.uniform(-3, 3, robot.n)
            s = rng.uniform(-50, 100)
            u.update_cfg(np.r_[s / 1000, q])
            want = u.get_transform("tool", "root")[:3, 3] * 1000
            worst = max(worst, float(np.abs(snakeik.fk(robot.with_insertion(s), q) - want).max()))
            n_cfg += 1
    data["non_dh_import"] = {"urdfs": 5, "configurations": n_cfg, "tip_mm": worst}
    print(f"non-DH import vs yourdfpy: {n_cfg} configurations over 5 random URDFs, tip {worst:.2e} mm")
    # hold: gravity off, position actuators, 3 s
    hold = {}
    for name in ("paper-4link", "snake-6module", "custom-dh"):
        robot = robots()[name][0]
        for label, act in (("default drives", None), ("ActuatorModel.default()", ActuatorModel.default())):
            m = mujoco.MjModel.from_xml_string(robot.to_mjcf(gravity=False, actuator=act))
            d = mujoco.MjData(m)
            lim = robot.limits
            q = np.random.default_rng(3).uniform(
                lim[:, 0] + 0.1 * np.ptp(lim, 1), lim[:, 1] - 0.1 * np.ptp(lim, 1)
            )
            d.ctrl[0], d.ctrl[1:] = robot.insertion / 1000, q
            for _ in range(round(3.0 / m.opt.timestep)):
                mujoco.mj_step(m, d)
            site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
            err = float(np.linalg.norm(d.site_xpos[site] * 1000 - snakeik.fk(robot, q)))
            hold[f"{name} / {label}"] = {"tip_mm": err, "timestep_s": float(m.opt.timestep)}
            print(f"hold {name:14s} {label:24s} dt {m.opt.timestep:g} s: tip {err:.2e} mm after 3 s")
    data["hold"] = hold
    # timings
    robot = snakeik.preset("snake-6module")
    t = time.perf_counter()
    for _ in range(20):
        text = robot.to_urdf()
    t_urdf = (time.perf_counter() - t) / 20
    t = time.perf_counter()
    for _ in range(20):
        robot.to_mjcf()
    t_mjcf = (time.perf_counter() - t) / 20
    t = time.perf_counter()
    for _ in range(20):
        from_urdf(text)
    t_imp = (time.perf_counter() - t) / 20
    data["timings_ms"] = {"to_urdf": t_urdf * 1e3, "to_mjcf": t_mjcf * 1e3, "from_urdf": t_imp * 1e3}
    print(
        f"snake-6module: to_urdf {t_urdf * 1e3:.2f} ms, to_mjcf {t_mjcf * 1e3:.2f} ms, "
        f"from_urdf {t_imp * 1e3:.2f} ms"
    )
    OUT.mkdir(exist_ok=True)
    (OUT / "interop.json").write_text(json.dumps(data, indent=2) + "\n")
    md = [
        "# Interop: outside loaders vs snakeik FK",
        "",
        f"`python benchmarks/bench_interop.py{' --quick' if args.quick else ''}`; {count:,} random "
        "configurations "
        f"(joint angles in the limits and stage positions) per robot and loader. Machine: {data['machine']}; "
        f"MuJoCo {data['mujoco']}, pinocchio {data['pinocchio']}.",
        "",
        "| loader | robot | tip (mm) | joint origins (mm) | tip rotation | time (s) |",
        "|---|---|---|---|---|---|",
    ]
    for key, row in data["loaders"].items():
        loader, name = key.split("/")
        md.append(
            f"| {loader} | {name} | {row['tip_mm']:.1e} | {row['joints_mm']:.1e} | {row['tip_rotation']:.0e} "
            f"| {row['seconds']:.1f} |"
        )
    md += [
        "",
        f"Random non-DH URDFs (5 chains of 4-8 revolute joints + stage) imported by `from_urdf` vs yourdfpy: "
        f"{n_cfg:,} configurations, tip within {worst:.1e} mm.",
        "",
        "MJCF hold (gravity off, position actuators commanded to q, 3 s simulated):",
        "",
    ]
    md += [
        f"- {k}: time step {v['timestep_s']:g} s, tip {v['tip_mm']:.1e} mm from fk(q)"
        for k, v in hold.items()
    ]
    md += [
        "",
        f"snake-6module: `to_urdf` {t_urdf * 1e3:.2f} ms, `to_mjcf` {t_mjcf * 1e3:.2f} ms, `from_urdf` "
        f"{t_imp * 1e3:.2f} ms (noisy, shared machine).",
    ]
    (OUT / "interop.md").write_text("\n".join(md) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
