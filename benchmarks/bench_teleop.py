"""Benchmark of streaming IK for teleoperation: 60 s of a recorded-style target stream at 1 kHz.

Run from the repository root::

    python benchmarks/bench_teleop.py            # 60 s of stream (60,000 ticks), with and without organs
    python benchmarks/bench_teleop.py --quick    # 10 s

The stream (seeded) is what a hand on a haptic device produces: smooth random motion
(sums of sines, 0.1-1.5 Hz, ~25 mm) around a reachable tip, sudden jumps (a re-clutch:
a new 10-40 mm offset every 2-6 s) and excursions outside the workspace (the target
pulled 2-3x away from the base for 0.5-2 s).  Each tick is one ``Teleop.step``; latency
is measured per step both as wall time (``perf_counter_ns``: includes the host's
preemptions -- on a shared machine these dominate the tail) and as the thread's CPU time
(``thread_time_ns``: the cost of the step itself).  Limit violations are counted on the
finite differences of the commands (|dq|/dt > v_max or |d2q|/dt^2 > a_max, relative
slack 1e-9 for rounding).  Writes ``benchmarks/results/teleop.json`` and ``teleop.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from _core_common import callgrind_total

import snakeik
from snakeik.motion.teleop import Teleop, TeleopStatus

OUT = Path(__file__).resolve().parent / "results"
RATE = 1000.0


def machine() -> dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "load_average_at_start": [round(v, 2) for v in load],
        "note": "2-core shared host, noisy (other jobs may run: compare cases of one run)",
    }


def make_stream(
    robot: snakeik.Robot, seconds: float, seed: int = 0, centre: np.ndarray | None = None
) -> np.ndarray:
    """Targets (N, 3) mm at RATE Hz: smooth motion + jumps + excursions outside the workspace."""
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE)
    t = np.arange(n) / RATE
    if centre is None:
        centre = np.array([40.8, -30.5, -35.6])  # a tip whose 40 mm neighbourhood is reachable
    p = np.tile(centre, (n, 1))
    for _ in range(4):
        f = rng.uniform(0.1, 1.5, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        amp = rng.uniform(3.0, 12.0, 3)
        p += amp * np.sin(2 * np.pi * f * t[:, None] + ph)
    k, offset = 0, np.zeros(3)
    while True:  # jumps (re-clutching): a new constant offset every 2-6 s
        k2 = k + int(rng.uniform(2.0, 6.0) * RATE)
        p[k:k2] += offset
        if k2 >= n:
            break
        k = k2
        offset = rng.normal(0.0, 1.0, 3) / math.sqrt(3) * rng.uniform(10.0, 40.0)
    k = 0
    while True:  # excursions outside the workspace, one every 5-12 s
        k += int(rng.uniform(5.0, 12.0) * RATE)
        if k >= n:
            break
        d = int(rng.uniform(0.5, 2.0) * RATE)
        p[k : k + d] = p[k : k + d] * rng.uniform(2.0, 3.0)
    return p


def tracking(robot: snakeik.Robot, seconds: float, speed_mm_s: float = 20.0) -> dict[str, Any]:
    """How far the command's tip trails a smooth reachable stream: a circle of radius 20 mm at
    ``speed_mm_s`` around a reachable tip, after 2 s of settling (the command starts at rest there)."""
    centre = np.asarray(snakeik.fk(robot, np.array([0.3, -0.4, 0.5, 0.6])))
    n = int(seconds * RATE)
    w = speed_mm_s / 20.0  # rad/s on a 20 mm circle
    t = np.arange(n) / RATE
    targets = centre + 20.0 * np.stack([np.cos(w * t) - 1.0, np.sin(w * t), 0.0 * t], axis=1)
    q0 = snakeik.solve(robot, targets[0], reference=np.array([0.3, -0.4, 0.5, 0.6])).q
    tele = Teleop(robot, rate=RATE, q0=q0)
    err = np.empty(n)
    for i, p in enumerate(targets):
        tele.step(np.ascontiguousarray(p))
        err[i] = tele.tip_error_mm
    settled = err[int(2 * RATE) :]
    return {
        "speed_mm_s": speed_mm_s,
        "ticks": n,
        "tip_error_mm_median": float(np.median(settled)),
        "tip_error_mm_max": float(settled.max()),
    }


def run(robot: snakeik.Robot, targets: np.ndarray, python_tick: bool = False, **kw: Any) -> dict[str, Any]:
    tele = Teleop(robot, rate=RATE, **kw)
    compiled = tele._tick is not None
    if python_tick:
        tele._tick = None  # the tick in Python (what serves robots the compiled tick does not)
    n = len(targets)
    q = np.empty((n + 1, robot.n))
    q[0] = tele.q
    wall = np.empty(n, dtype=np.int64)
    cpu = np.empty(n, dtype=np.int64)
    status = np.empty(n, dtype=np.int8)
    pc, tt = time.perf_counter_ns, time.thread_time_ns
    step = tele.step
    rows = [np.ascontiguousarray(r) for r in targets]
    for i in range(n):
        w0, c0 = pc(), tt()
        qi = step(rows[i])
        c1, w1 = tt(), pc()
        wall[i], cpu[i] = w1 - w0, c1 - c0
        q[i + 1] = qi
        status[i] = tele.status
    dt = 1.0 / RATE
    v = np.diff(q, axis=0) / dt
    a = np.diff(q, 2, axis=0) / dt**2
    vmax, amax = tele.limits.velocity, tele.limits.acceleration
    v_viol = int(np.count_nonzero(np.abs(v) > vmax * (1 + 1e-9)))
    a_viol = int(np.count_nonzero(np.abs(a) > amax * (1 + 1e-9)))
    tip = snakeik.fk(robot, q)
    unreach = status == TeleopStatus.UNREACHABLE
    out: dict[str, Any] = {
        "tick": "compiled" if compiled and not python_tick else "python",
        "joint_limits_rad": [float(np.min(robot.limits)), float(np.max(robot.limits))],
        "ticks": n,
        "seconds": n / RATE,
        "limits": tele.limits.as_dict(),
        "latency_wall_us": {
            "median": float(np.median(wall)) / 1e3,
            "p99": float(np.percentile(wall, 99)) / 1e3,
            "p999": float(np.percentile(wall, 99.9)) / 1e3,
            "max": float(wall.max()) / 1e3,
        },
        "latency_cpu_us": {
            "median": float(np.median(cpu)) / 1e3,
            "p99": float(np.percentile(cpu, 99)) / 1e3,
            "p999": float(np.percentile(cpu, 99.9)) / 1e3,
            "max": float(cpu.max()) / 1e3,
        },
        "velocity_violations": v_viol,
        "acceleration_violations": a_viol,
        "max_velocity_ratio": float((np.abs(v) / vmax).max()),
        "max_acceleration_ratio": float((np.abs(a) / amax).max()),
        "max_joint_jump_per_tick_rad": float(np.abs(np.diff(q, axis=0)).max()),
        "max_tip_jump_per_tick_mm": float(np.linalg.norm(np.diff(tip, axis=0), axis=1).max()),
        "max_target_jump_per_tick_mm": float(np.linalg.norm(np.diff(targets, axis=0), axis=1).max()),
        "time_unreachable_s": float(unreach.sum() / RATE),
        "fraction_unreachable": float(unreach.mean()),
        "status_counts": {s.name: int((status == s).sum()) for s in TeleopStatus},
        "latency_cpu_us_by_status": {
            s.name: float(np.median(cpu[status == s])) / 1e3 for s in TeleopStatus if (status == s).any()
        },
    }
    if "obstacles" in kw:
        from snakeik.safety.collision import check_collisions

        clr = check_collisions(
            robot, q, kw["obstacles"], link_radius=kw.get("link_radius", 3.0)
        ).min_clearance_mm
        out["min_clearance_mm"] = float(clr.min())
    return out


def markdown(rep: dict[str, Any]) -> str:
    lines = [
        "# Teleoperation benchmark (`python benchmarks/bench_teleop.py`)",
        "",
        f"Machine: {rep['machine']['note']}; {rep['machine']['platform']}, "
        f"Python {rep['machine']['python']}, "
        f"load average at start {rep['machine']['load_average_at_start']}.",
        "",
        "| case | tick | ticks | wall median / p99 / p99.9 (us) | CPU median / p99 / p99.9 (us) | "
        "violations v / a | "
        "max joint jump / tick (rad) | max tip jump / tick (mm) | unreachable (s) | min clearance (mm) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rep["cases"].items():
        w, c = r["latency_wall_us"], r["latency_cpu_us"]
        lines.append(
            f"| {name} | {r['tick']} | {r['ticks']} | {w['median']:.1f} / {w['p99']:.1f} / {w['p999']:.0f} | "
            f"{c['median']:.1f} / {c['p99']:.1f} / {c['p999']:.0f} | {r['velocity_violations']} / "
            f"{r['acceleration_violations']} | {r['max_joint_jump_per_tick_rad']:.2e} | "
            f"{r['max_tip_jump_per_tick_mm']:.3f} | {r['time_unreachable_s']:.2f} | "
            f"{r.get('min_clearance_mm', float('nan')):.2f} |"
        )
    tr = rep.get("tracking")
    if tr:
        lines += [
            "",
            f"Tracking a smooth reachable stream (a 20 mm circle at {tr['speed_mm_s']:.0f} mm/s, after 2 s): "
            f"the command's tip trails the target by {tr['tip_error_mm_median']:.2e} mm median, "
            f"{tr['tip_error_mm_max']:.2e} mm max (goal: within 0.01 mm).",
        ]
    lines += [
        "",
        "Tick: `compiled` is `snakeik._core.Teleop` (cpp/src/teleop.cpp: IK, clamp and guard in one call "
        "from `Teleop.step`); `python` is the same step in Python (what serves robots the compiled tick "
        "does not take), on the same stream, for the ratio in one run.",
        "",
        "Goals (issue #23): CPU p99 <= 20 us per tick for 4 links, <= 60 us for 8 links, with narrow limits "
        "and unreachable targets too; 0 limit violations.  Wall time includes the host's preemptions; CPU "
        "time is the step's own cost.",
    ]
    return "\n".join(lines) + "\n"


#: The streams counted by ``--callgrind`` (instructions per tick from Python, noise-free).
CG_CASES = (
    "4 links, smooth",
    "4 links, mixed",
    "limits +-0.3 rad, mixed",
    "limits +-2.0 rad, mixed",
    "8 links, mixed",
    "8 links, limits +-0.3 rad, mixed",
    "8 links, limits +-2.0 rad, mixed",
)


def limited_snake(half: float) -> snakeik.Robot:
    """The 8-link snake (``snake-4module``) with every joint limited to +-half rad."""
    return snakeik.Robot.from_modules(4, limits=np.tile([-half, half], (8, 1)), name=f"snake-4module+-{half}")


def cg_stream(case: str, seconds: float = 4.0) -> tuple[snakeik.Robot, np.ndarray]:
    """The robot and target stream of one ``--callgrind`` case (seeded as in the timed cases)."""
    robot = snakeik.preset("paper-4link")
    if case == "4 links, smooth":  # the tracking circle: 20 mm radius at 20 mm/s, always reachable
        centre = np.asarray(snakeik.fk(robot, np.array([0.3, -0.4, 0.5, 0.6])))
        t = np.arange(int(seconds * RATE)) / RATE
        return robot, centre + 20.0 * np.stack([np.cos(t) - 1.0, np.sin(t), 0.0 * t], axis=1)
    if case.startswith("8 links, limits"):
        half = float(case.split("+-")[1].split()[0])
        snake = limited_snake(half)
        centre = np.asarray(snakeik.fk(snake, np.full(snake.n, 0.5 * half)))
        return snake, make_stream(snake, seconds, 0, centre=centre)
    if case.startswith("limits"):
        half = float(case.split("+-")[1].split()[0])
        lim = snakeik.Robot(
            a=robot.a, alpha=robot.alpha, limits=np.tile([-half, half], (4, 1)), name=f"paper-4link+-{half}"
        )
        centre = np.asarray(snakeik.fk(lim, 0.5 * half * np.array([1.0, -1.0, 1.0, 1.0])))
        return lim, make_stream(lim, seconds, 0, centre=centre)
    if case.startswith("8 links"):
        snake = snakeik.preset("snake-4module")
        return snake, make_stream(
            snake, seconds, 0, centre=np.asarray(snakeik.fk(snake, np.full(snake.n, 0.3)))
        )
    return robot, make_stream(robot, seconds, 0)


def cg_child(case: str, count: int) -> None:
    """Under callgrind: a Teleop on the case's stream, ``count`` ticks."""
    robot, stream = cg_stream(case)
    q0 = None
    if case == "4 links, smooth":
        q0 = snakeik.solve(robot, stream[0], reference=np.array([0.3, -0.4, 0.5, 0.6])).q
    tele = Teleop(robot, rate=RATE, q0=q0)
    rows = [np.ascontiguousarray(r) for r in stream[:count]]
    for r in rows:
        tele.step(r)


def callgrind() -> dict[str, float]:
    """Instructions per tick from Python: (I(2500 ticks) - I(500 ticks)) / 2000, one child run each."""

    out: dict[str, float] = {}
    for i, case in enumerate(CG_CASES):
        script = Path(__file__).resolve()
        totals = [callgrind_total(script, "--cg-child", str(i), str(count)) for count in (500, 2500)]
        out[case] = (totals[1] - totals[0]) / 2000.0
        print(f"{case}: {out[case]:,.0f} instructions per tick", flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10 s of stream instead of 60 s")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--callgrind",
        action="store_true",
        help="only count instructions per tick (valgrind; teleop_callgrind.md)",
    )
    ap.add_argument("--cg-child", nargs=2, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.cg_child:
        cg_child(CG_CASES[args.cg_child[0]], args.cg_child[1])
        return 0
    if args.callgrind:
        counts = callgrind()
        lines = [
            "# Teleoperation tick: instructions per tick from Python",
            "",
            "Command: `python benchmarks/bench_teleop.py --callgrind`.  "
            "valgrind --tool=callgrind, (I(2500 ticks) - I(500 ticks)) / 2000 of one `Teleop.step` per tick "
            "on the case's stream (4 s at 1 kHz, seeded as in `teleop.md`); noise-free and repeatable.",
            "",
            "| stream | instructions per tick |",
            "|---|---:|",
            *(f"| {k} | {v:,.0f} |" for k, v in counts.items()),
            "",
            "Goal of issue #23: <= 15,000 instructions per tick from Python on the 4-link smooth stream.",
            "",
        ]
        OUT.mkdir(exist_ok=True)
        (OUT / "teleop_callgrind.json").write_text(json.dumps(counts, indent=2) + "\n")
        (OUT / "teleop_callgrind.md").write_text("\n".join(lines))
        print("\n".join(lines))
        return 0
    robot = snakeik.preset("paper-4link")
    seconds = 10.0 if args.quick else 60.0
    targets = make_stream(robot, seconds, args.seed)
    organs = ([[15.0, 55.0, 40.0], [60.0, -50.0, -30.0]], [8.0, 10.0])
    rep: dict[str, Any] = {"machine": machine(), "rate_hz": RATE, "seed": args.seed, "cases": {}}
    run(robot, targets[:2000])  # warm-up (imports, caches)
    rep["cases"]["no obstacles"] = run(robot, targets)
    rep["cases"]["two organs, guard on"] = run(robot, targets, obstacles=organs, link_radius=3.0)
    rep["cases"]["no obstacles, reference=command"] = run(robot, targets, reference="command")
    rep["cases"]["no obstacles, Python tick"] = run(robot, targets, python_tick=True)
    rep["tracking"] = tracking(robot, seconds)
    # narrow joint limits (the stream around a tip inside them: excursions and jumps leave them)
    for half in (0.3, 2.0):
        lim = snakeik.Robot(
            a=robot.a, alpha=robot.alpha, limits=np.tile([-half, half], (4, 1)), name=f"paper-4link+-{half}"
        )
        centre = np.asarray(snakeik.fk(lim, 0.5 * half * np.array([1.0, -1.0, 1.0, 1.0])))
        stream = make_stream(lim, seconds, args.seed, centre=centre)
        run(lim, stream[:500])  # warm-up
        rep["cases"][f"limits +-{half} rad"] = run(lim, stream)
        rep["cases"][f"limits +-{half} rad, Python tick"] = run(lim, stream, python_tick=True)
    # 8 links (the 2n-link solver)
    snake = snakeik.preset("snake-4module")
    centre = np.asarray(snakeik.fk(snake, np.full(snake.n, 0.3)))
    stream = make_stream(snake, seconds, args.seed, centre=centre)
    run(snake, stream[:500])  # warm-up
    rep["cases"]["8 links"] = run(snake, stream)
    rep["cases"]["8 links, Python tick"] = run(snake, stream, python_tick=True)
    for half in (0.3, 2.0):  # 8 links with narrow limits (the compiled 2n-link solver's limits search)
        snake = limited_snake(half)
        centre = np.asarray(snakeik.fk(snake, np.full(snake.n, 0.5 * half)))
        stream = make_stream(snake, seconds, args.seed, centre=centre)
        run(snake, stream[:500])  # warm-up
        rep["cases"][f"8 links, limits +-{half} rad"] = run(snake, stream)
    stem = "teleop_quick" if args.quick else "teleop"
    OUT.mkdir(exist_ok=True)
    (OUT / f"{stem}.json").write_text(json.dumps(rep, indent=2) + "\n")
    md = markdown(rep)
    (OUT / f"{stem}.md").write_text(md)
    print(md)
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
