"""Benchmark of aiming (position + tool axis, the insertion stage as the fifth joint) beside the peers.

Run from the repository root::

    python benchmarks/bench_aim.py            # 2,000 pose targets (peers on 300 of them)
    python benchmarks/bench_aim.py --quick    # 300 targets (peers on 60)

Targets: tip position and tool axis (x axis of the tip frame) of random configurations of
``paper-4link`` and ``snake-4module`` (8 links; joints in [-pi, pi], stage in [-60, 60] mm), seeded.
Every answer is checked by
``snakeik.fk_frames`` of the pose it returns: success = tip within 1e-6 mm and axis within 1e-6 rad.

* snakeik: ``snakeik.ik.aim.solve_aim`` (``cpp/src/aim.cpp``), one call per target (the single-call
  latency) and one batch call (throughput, 1 and 2 threads);
* roboticstoolbox ``ETS.ik_LM`` on the URDF of ``Robot.to_urdf`` (insertion prismatic + the revolute joints),
  given the *full* pose of the target (the tool roll too, which a pointing target leaves free: an easier
  problem), mask all ones, tol 5e-13 on 0.5 |e|^2;
* pybullet ``calculateInverseKinematics`` with the target position and orientation (quaternion) on the same
  URDF, 100 iterations.

Then the approach map of a lesion in the Fig. 9 scene (``snakeik.ik.approach.approach_map``: lesion
(40, 30, 40) mm, standoff 20 mm, 10,000 directions, organs of ``paper_fig9``, link radius 3 mm) timed with 1
and 2 threads, its figure saved to ``docs/img/approach_map.png``.

Writes ``benchmarks/results/aim.json`` and ``aim.md``.  Timings on a 2-core shared machine are noisy:
compare the rows of one run.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from _core_common import machine

import snakeik
from snakeik.ik.aim import solve_aim

OUT = Path(__file__).resolve().parent / "results"
TOL_MM, TOL_RAD = 1e-6, 1e-6


def targets(robot: snakeik.Robot, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(2026)
    q = rng.uniform(-math.pi, math.pi, (n, robot.n))
    s = rng.uniform(-60.0, 60.0, n)
    frames = np.array(
        [np.asarray(snakeik.fk_frames(robot.with_insertion(si), qi))[-1] for qi, si in zip(q, s, strict=True)]
    )
    return frames[:, :3, 3].copy(), frames[:, :3, 0].copy(), frames[:, :3, :3].copy()


def check(robot: snakeik.Robot, q: np.ndarray, s: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Success per target by snakeik's own FK of the returned pose."""
    ok = np.zeros(len(p), dtype=bool)
    for i in range(len(p)):
        f = np.asarray(snakeik.fk_frames(robot.with_insertion(float(s[i])), q[i]))[-1]
        e = float(np.linalg.norm(f[:3, 3] - p[i]))
        a = float(np.arctan2(np.linalg.norm(np.cross(f[:3, 0], u[i])), f[:3, 0] @ u[i]))
        ok[i] = e <= TOL_MM and a <= TOL_RAD
    return ok


def time_single(fn, items) -> list[float]:
    out = []
    for it in items:
        t = time.perf_counter()
        fn(it)
        out.append(time.perf_counter() - t)
    return out


def stats(dts: list[float]) -> dict[str, float]:
    a = np.array(dts) * 1e6
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99))}


def bench_snakeik(robot, p, u) -> dict[str, Any]:
    solve_aim(robot, p[:10], u[:10])  # warm
    n = len(p)
    res = solve_aim(robot, p, u)
    ok = check(robot, res.q, res.insertion, p, u)
    single = time_single(lambda i: solve_aim(robot, p[i], u[i]), range(n))
    out: dict[str, Any] = {"success": float(ok.mean()), "single": stats(single)}
    for threads in (1, 2):
        t = time.perf_counter()
        solve_aim(robot, p, u, threads=threads)
        dt = time.perf_counter() - t
        out[f"batch_{threads}t_per_s"] = n / dt
    out["solutions_mean"] = float(np.mean(res.solutions))
    return out


def bench_rtb(robot, urdf: Path, p, u, R) -> dict[str, Any]:
    import roboticstoolbox as rtb

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = rtb.Robot.URDF(str(urdf))
    ets = model.ets(end="tip")
    if ets.n != robot.n + 1:
        raise RuntimeError(f"rtb found {ets.n} joints, expected {robot.n + 1} (insertion + {robot.n})")
    qs, ss, dts = [], [], []
    for i in range(len(p)):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R[i], p[i] * 1e-3
        t = time.perf_counter()
        sol = ets.ik_LM(T, ilimit=30, slimit=100, tol=5e-13, joint_limits=False)
        dts.append(time.perf_counter() - t)
        x = np.asarray(sol[0], dtype=float)
        ss.append(x[0] * 1e3)
        qs.append(x[1:])
    ok = check(robot, np.array(qs), np.array(ss), p, u)
    return {"success": float(ok.mean()), "single": stats(dts), "batch_1t_per_s": len(p) / sum(dts)}


def bench_pybullet(robot, urdf: Path, p, u, R) -> dict[str, Any]:
    import pybullet as pb
    from scipy.spatial.transform import Rotation

    cid = pb.connect(pb.DIRECT)
    body = pb.loadURDF(str(urdf), useFixedBase=True, physicsClientId=cid)
    names = [
        pb.getJointInfo(body, j, physicsClientId=cid)[1].decode()
        for j in range(pb.getNumJoints(body, physicsClientId=cid))
    ]
    tip = names.index("tip_joint")
    movable = [names.index("insertion")] + [names.index(f"joint{i + 1}") for i in range(robot.n)]
    qs, ss, dts = [], [], []
    for i in range(len(p)):
        for j in movable:
            pb.resetJointState(body, j, 0.0, physicsClientId=cid)
        quat = Rotation.from_matrix(R[i]).as_quat()  # x, y, z, w as pybullet
        t = time.perf_counter()
        x = pb.calculateInverseKinematics(
            body,
            tip,
            list(map(float, p[i] * 1e-3)),
            targetOrientation=list(map(float, quat)),
            jointDamping=[1e-6] * (robot.n + 1),
            maxNumIterations=100,
            residualThreshold=1e-9,
            physicsClientId=cid,
        )
        dts.append(time.perf_counter() - t)
        ss.append(x[0] * 1e3)
        qs.append(np.asarray(x[1 : robot.n + 1], dtype=float))
    pb.disconnect(cid)
    ok = check(robot, np.array(qs), np.array(ss), p, u)
    return {"success": float(ok.mean()), "single": stats(dts), "batch_1t_per_s": len(p) / sum(dts)}


def bench_map(quick: bool) -> dict[str, Any]:
    from snakeik.ik.approach import approach_map
    from snakeik.safety.scene import load_scene

    robot = snakeik.preset("paper-4link")
    organs = load_scene("paper_fig9").obstacles
    count = 2000 if quick else 10_000
    out: dict[str, Any] = {"directions": count}
    for threads in (1, 2):
        amap = approach_map(
            robot, [40.0, 30.0, 40.0], 20.0, organs, count=count, link_radius=3.0, threads=threads
        )
        out[f"ms_{threads}t"] = amap.seconds * 1e3
    out["reached"], out["feasible"] = int(amap.reached.sum()), int(amap.feasible.sum())
    if not quick:
        from snakeik.plotting import plot_approach_map

        plot_approach_map(amap, Path(__file__).resolve().parent.parent / "docs" / "img" / "approach_map.png")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    n, n_peer = (300, 60) if args.quick else (2000, 300)
    tables: dict[str, dict[str, Any]] = {}
    for name in ("paper-4link", "snake-4module"):
        robot = snakeik.preset(name)
        p, u, R = targets(robot, n)
        rows: dict[str, Any] = {"snakeik": bench_snakeik(robot, p, u)}
        with tempfile.TemporaryDirectory() as tmp:
            urdf = Path(tmp) / f"{name}.urdf"
            urdf.write_text(robot.with_insertion(0.0).to_urdf())
            for peer, fn in (("rtb ik_LM (full pose)", bench_rtb), ("pybullet (pose)", bench_pybullet)):
                try:
                    rows[peer] = fn(robot, urdf, p[:n_peer], u[:n_peer], R[:n_peer])
                except ImportError as exc:
                    rows[peer] = {"skipped": f"not installed: {exc}"}
        tables[name] = rows
    amap = bench_map(quick=args.quick)
    report = {
        "machine": machine(),
        "targets": n,
        "peer_targets": n_peer,
        "rows": tables,
        "approach_map": amap,
    }
    OUT.mkdir(exist_ok=True)
    stem = "aim_quick" if args.quick else "aim"
    (OUT / f"{stem}.json").write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        f"# Aiming: position + tool axis, the insertion stage solved, {n} pose targets (peers on {n_peer})",
        "",
        "`python benchmarks/bench_aim.py" + (" --quick" if args.quick else "") + "`; 2-core shared machine, "
        "noisy.  Success: tip within 1e-6 mm and tool axis within 1e-6 rad by snakeik's FK of the answer.",
    ]
    for name, rows in tables.items():
        lines += [
            "",
            f"## {name} ({snakeik.preset(name).n} links + the stage)",
            "",
            "| solver | success | single median us | single p99 us | batch 1 thread /s | batch 2 threads /s "
            "|",
            "|---|---|---|---|---|---|",
        ]
        for solver, r in rows.items():
            if "skipped" in r:
                lines.append(f"| {solver} | {r['skipped']} | | | | |")
                continue
            b2 = f"{r['batch_2t_per_s']:,.0f}" if "batch_2t_per_s" in r else "-"
            lines.append(
                f"| {solver} | {100 * r['success']:.1f} % | {r['single']['median_us']:.1f} | "
                f"{r['single']['p99_us']:.1f} | {r['batch_1t_per_s']:,.0f} | {b2} |"
            )
    mean4 = tables["paper-4link"]["snakeik"]["solutions_mean"]
    lines += [
        "",
        f"On paper-4link snakeik found {mean4:.2f} exact solutions per target on average.",
        "",
        f"Approach map (Fig. 9 scene, lesion (40, 30, 40) mm, standoff 20 mm, {amap['directions']} "
        f"directions): {amap['reached']} reached, {amap['feasible']} clear of the organs; "
        f"{amap['ms_1t']:.0f} ms with 1 thread, {amap['ms_2t']:.0f} ms with 2 (goal: 10,000 in 100 ms).",
    ]
    (OUT / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
