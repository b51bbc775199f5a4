"""Peer comparison: the exact solver next to roboticstoolbox-python, pybullet and klampt.

Position-only IK on the paper's 4-link workspace (Table 4 grid), all solvers on
the same targets, in one run so the ratios are meaningful on a shared machine.
The peers are optional (``pip install .[peers]``); a peer that is not installed
is skipped with a note.

    python benchmarks/bench_peers.py                 # 5,000 workspace targets per peer
    python benchmarks/bench_peers.py --targets 194481

Peers (each called one target at a time from Python, as a user would):

* roboticstoolbox-python: C++ ``ETS.ik_LM`` (Levenberg-Marquardt, random restarts),
  position mask, ``tol`` = 0.5 |e|^2 = 5e-7 mm^2 (|e| <= 1e-3 mm);
* pybullet: ``calculateInverseKinematics`` on a URDF of the DH chain in mm
  (damped least squares, 100 iterations, residual threshold 1e-6);
* klampt: ``ik.solve_global`` on the same URDF (100 random restarts, tol 1e-6).

Writes ``benchmarks/results/peers.json`` and ``peers.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import snakeik
from snakeik.paper.workspace import paper_workspace, subsample_indices

OUT = Path(__file__).resolve().parent / "results"
THRESHOLDS_MM = (1e-6, 1e-3, 1.0)


# ----------------------------------------------------------------------------- models
def urdf_text(robot) -> str:
    """URDF (lengths in mm) of a standard-DH chain: joint i turns about z of frame i-1."""
    inertial = (
        '<inertial><mass value="1"/><origin xyz="0 0 0"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>'
    )
    parts = ['<?xml version="1.0"?>', '<robot name="snake">', f'<link name="base">{inertial}</link>']
    prev, xyz, rpy = "base", "0 0 0", "0 0 0"
    for i in range(robot.n):
        parts.append(f'<link name="l{i + 1}">{inertial}</link>')
        parts.append(
            f'<joint name="j{i + 1}" type="revolute"><parent link="{prev}"/><child link="l{i + 1}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="0 0 1"/>'
            f'<limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>'
        )
        prev = f"l{i + 1}"
        xyz, rpy = f"{robot.a[i]:.12g} 0 {robot.d[i]:.12g}", f"{robot.alpha[i]:.12g} 0 0"
    parts.append(f'<link name="tip">{inertial}</link>')
    parts.append(
        f'<joint name="jtip" type="fixed"><parent link="{prev}"/><child link="tip"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/></joint>'
    )
    parts.append("</robot>")
    return "\n".join(parts)


def peer_rtb(robot):
    import roboticstoolbox as rtb
    from spatialmath import SE3

    dh = rtb.DHRobot(
        [
            rtb.RevoluteDH(a=float(robot.a[i]), alpha=float(robot.alpha[i]), d=float(robot.d[i]))
            for i in range(robot.n)
        ]
    )
    ets = dh.ets()
    mask = np.array([1.0, 1, 1, 0, 0, 0])

    def solve(p):
        sol = ets.ik_LM(SE3(*p).A, ilimit=30, slimit=100, tol=5e-7, mask=mask, joint_limits=False)
        return np.asarray(sol.q if hasattr(sol, "q") else sol[0], dtype=float)

    return "roboticstoolbox-python ETS.ik_LM", solve


def peer_pybullet(robot, tmp):
    import pybullet as pb

    path = Path(tmp) / "snake.urdf"
    path.write_text(urdf_text(robot))
    cid = pb.connect(pb.DIRECT)
    body = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=cid)
    tip = robot.n  # link index of "tip" (joints j1..jn are 0..n-1, the fixed tip joint is n)

    def solve(p):
        q = pb.calculateInverseKinematics(
            body, tip, list(map(float, p)), maxNumIterations=100, residualThreshold=1e-6, physicsClientId=cid
        )
        return np.asarray(q, dtype=float)

    return "pybullet calculateInverseKinematics", solve


def peer_klampt(robot, tmp):
    from klampt import WorldModel
    from klampt.model import ik

    path = Path(tmp) / "snake_k.urdf"
    path.write_text(urdf_text(robot))
    world = WorldModel()
    if not world.loadFile(str(path)):
        raise RuntimeError("klampt could not load the URDF")
    model = world.robot(0)
    link = model.link("tip")
    active = [model.link(f"l{i + 1}").getIndex() for i in range(robot.n)]

    def solve(p, _keep=world):  # the world must outlive the robot model it owns
        obj = ik.objective(link, local=[0, 0, 0], world=list(map(float, p)))
        ik.solve_global(obj, iters=100, tol=1e-6, activeDofs=active, numRestarts=100)
        cfg = model.getConfig()
        return np.asarray([cfg[i] for i in active], dtype=float)

    return "klampt ik.solve_global", solve


# ----------------------------------------------------------------------------- measurement
def measure(solve, robot, targets) -> dict:
    n = len(targets)
    q = np.empty((n, robot.n))
    ts = np.empty(n)
    for i, p in enumerate(targets):
        t0 = time.perf_counter()
        q[i] = solve(p)
        ts[i] = time.perf_counter() - t0
    err = np.linalg.norm(snakeik.fk(robot, q) - targets, axis=-1)
    us = ts * 1e6
    out = {
        "targets": n,
        "total_s": float(ts.sum()),
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "max_error_mm": float(err.max()),
        "per_194481_s": float(ts.mean() * 194481),
    }
    for thr in THRESHOLDS_MM:
        out[f"reached_{thr:g}mm"] = float(np.mean(err <= thr))
    return out


def measure_all(robot, targets, all_targets) -> dict:
    """The exact solver (per target and one batch over ``all_targets``) and every peer installed."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    report = {
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average_at_start": [round(v, 2) for v in load],
        },
        "targets": len(targets),
        "results": {},
        "skipped": {},
    }
    # exact: one call per target (as the peers) and the whole workspace in one batch call
    exact = measure(lambda p: snakeik.solve(robot, p).q, robot, targets)
    t0 = time.perf_counter()
    res = snakeik.solve(robot, all_targets)
    exact["batch_full_workspace_s"] = time.perf_counter() - t0
    exact["batch_reached_1e-6mm"] = float(np.mean(res.error_mm <= 1e-6))
    report["results"]["snakeik exact"] = exact
    with tempfile.TemporaryDirectory() as tmp:
        for make in (peer_rtb, lambda r: peer_pybullet(r, tmp), lambda r: peer_klampt(r, tmp)):
            try:
                label, solve = make(robot)
            except Exception as exc:  # not installed or failed to set up: skip with the reason
                key = getattr(make, "__name__", "peer")
                report["skipped"][key] = f"{type(exc).__name__}: {exc}"
                print(f"skipped: {exc}")
                continue
            report["results"][label] = measure(solve, robot, targets)
            print(f"measured {label}")
    return report


def markdown(report: dict, n_targets_arg: int) -> str:
    """The report as the text of ``peers.md``."""
    ex = report["results"]["snakeik exact"]
    lines = [
        f"# Peer comparison, paper-4link workspace ({report['targets']} targets per peer, "
        "one call per target)",
        "",
        f"Command: `python benchmarks/bench_peers.py --targets {n_targets_arg}`  ",
        f"Machine: {report['machine']['platform']}, {report['machine']['cpus']} CPUs, load average at start "
        f"{report['machine']['load_average_at_start']} "
        "(shared machine: timings are noisy; all rows from one run).",
        "",
        "| solver | reached <= 1e-6 mm | <= 1e-3 mm | <= 1 mm | median (us) | p99 (us) "
        "| 194,481 targets (s) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label, r in report["results"].items():
        full = r["per_194481_s"]
        note = (
            f"{full:.2f} (loop, extrapolated)"
            if label != "snakeik exact"
            else f"{ex['batch_full_workspace_s']:.2f} (one batch call); loop {full:.2f}"
        )
        lines.append(
            f"| {label} | {r['reached_1e-06mm'] * 100:.2f}% | {r['reached_0.001mm'] * 100:.2f}% | "
            f"{r['reached_1mm'] * 100:.2f}% | {r['median_us']:.1f} | {r['p99_us']:.1f} | {note} |"
        )
    lines.append("")
    for label, r in report["results"].items():
        if label != "snakeik exact":
            lines.append(
                f"- {label}: the exact batch call is {r['per_194481_s'] / ex['batch_full_workspace_s']:.1f}x "
                f"faster than it looped over the workspace; median single call {ex['median_us']:.1f} us "
                f"(exact) vs {r['median_us']:.1f} us (ratio {r['median_us'] / ex['median_us']:.2f})."
            )
    for key, why in report["skipped"].items():
        lines.append(f"- skipped {key}: {why}")
    lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--targets", type=int, default=5000, help="workspace targets per peer (default 5000; 194481 = all)"
    )
    args = ap.parse_args(argv)
    robot = snakeik.preset("paper-4link")
    _, all_targets = paper_workspace(robot)
    targets = all_targets[subsample_indices(len(all_targets), args.targets, seed=11)]
    report = measure_all(robot, targets, all_targets)
    text = markdown(report, args.targets)
    print(text)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "peers.json").write_text(json.dumps(report, indent=2) + "\n")
    (OUT / "peers.md").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
