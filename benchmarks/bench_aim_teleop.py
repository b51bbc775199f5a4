"""Teleoperation that keeps the tool aimed (``snakeik.motion.AimTeleop``): time per tick (issue #25).

Run from the repository root::

    python benchmarks/bench_aim_teleop.py            # 20 s of stream per module at 1 kHz
    python benchmarks/bench_aim_teleop.py --quick    # 4 s

The stream: a tip target circling 5 mm around a reachable pose at 0.6 rad/s while the tool keeps
pointing at a lesion 30 mm along the pose's tool axis (the stream of ``tests/test_aim_teleop.py``), on the
paper's 4-link module and the 8-link ``snake-4module``, the stage as a joint.  Each tick is one
``AimTeleop.step``: wall time (``perf_counter_ns``, with the host's preemptions) and the thread's CPU time
(``thread_time_ns``); ticks over 1 ms counted; the command's tip and tool-axis errors after 2 s by FK.
Writes ``benchmarks/results/aim_teleop.json`` and ``.md`` (``_quick`` with ``--quick``).  2-core shared
machine: timings noisy.
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import snakeik
from snakeik.motion import AimTeleop

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _core_common import machine

OUT = Path(__file__).resolve().parent / "results"
RATE = 1000.0


def run(name: str, seconds: float) -> dict[str, Any]:
    robot = snakeik.preset(name).with_insertion(0.0)
    q0 = np.array([0.3, -0.4, 0.5, 0.6]) if robot.n == 4 else np.full(robot.n, 0.2)
    F = snakeik.fk_frames(robot, q0)[-1]
    tip, axis = F[:3, 3], F[:3, 0]
    lesion = tip + 30.0 * axis
    tele = AimTeleop(robot, rate=RATE, q0=q0, lesion=lesion)
    t = np.arange(int(seconds * RATE)) / RATE
    targets = tip + 5.0 * np.stack([np.cos(0.6 * t) - 1.0, np.sin(0.6 * t), 0.0 * t], axis=1)
    rows = [np.ascontiguousarray(p) for p in targets]
    wall = np.empty(len(rows), dtype=np.int64)
    cpu = np.empty(len(rows), dtype=np.int64)
    err_mm, err_rad = [], []
    gc.disable()
    try:
        for k, p in enumerate(rows):
            c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
            q = tele.step(p)
            w1, c1 = time.perf_counter_ns(), time.thread_time_ns()
            wall[k], cpu[k] = w1 - w0, c1 - c0
            if k >= 2 * RATE and k % 50 == 0:
                G = snakeik.fk_frames(robot.with_insertion(tele.insertion), q)[-1]
                d = (lesion - p) / np.linalg.norm(lesion - p)
                err_mm.append(float(np.linalg.norm(G[:3, 3] - p)))
                err_rad.append(float(np.arctan2(np.linalg.norm(np.cross(G[:3, 0], d)), G[:3, 0] @ d)))
    finally:
        gc.enable()

    def pct(v: np.ndarray) -> dict[str, float]:
        us = v / 1e3
        return {k: float(np.percentile(us, q)) for k, q in (("median", 50), ("p99", 99), ("p99.9", 99.9))} | {
            "max": float(us.max())
        }

    return {
        "robot": name,
        "links": robot.n,
        "ticks": len(rows),
        "wall_us": pct(wall),
        "cpu_us": pct(cpu),
        "over_1ms": int((wall > 1_000_000).sum()),
        "tip_error_mm_max": max(err_mm, default=float("nan")),
        "axis_error_rad_max": max(err_rad, default=float("nan")),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4 s of stream instead of 20 s")
    args = ap.parse_args(argv)
    seconds = 4.0 if args.quick else 20.0
    run("paper-4link", 1.0)  # warm-up (imports, caches)
    rows = [run(name, seconds) for name in ("paper-4link", "snake-4module")]
    info = machine()
    stem = "aim_teleop_quick" if args.quick else "aim_teleop"
    OUT.mkdir(exist_ok=True)
    (OUT / f"{stem}.json").write_text(json.dumps({"machine": info, "rows": rows}, indent=2) + "\n")
    lines = [
        "# AimTeleop: one tick of teleoperation that keeps the tool aimed",
        "",
        f"Command: `python benchmarks/bench_aim_teleop.py{' --quick' if args.quick else ''}`.  Machine: "
        f"{info['platform']}, {info['processor']}, {info['cpus']} CPUs; load average at start "
        f"{info['load_average_at_start']}.  Shared machine: timings are noisy.",
        "",
        "| module | ticks | wall median / p99 / p99.9 / max (us) | CPU median / p99 / p99.9 / max (us) | "
        "ticks over 1 ms | tip error max (mm) | axis error max (rad) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        w, c = r["wall_us"], r["cpu_us"]
        lines.append(
            f"| {r['robot']} ({r['links']} links + stage) | {r['ticks']} | "
            f"{w['median']:.0f} / {w['p99']:.0f} / {w['p99.9']:.0f} / {w['max']:.0f} | "
            f"{c['median']:.0f} / {c['p99']:.0f} / {c['p99.9']:.0f} / {c['max']:.0f} | {r['over_1ms']} | "
            f"{r['tip_error_mm_max']:.2g} | {r['axis_error_rad_max']:.2g} |"
        )
    lines += [
        "",
        "Errors: the command's own pose by FK after 2 s of settling, every 50th tick (the stream asks for "
        "less than the joint and stage limits allow).",
        "",
    ]
    (OUT / f"{stem}.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
