"""One follow-the-lead module step of a 12-module snake: time, instructions and exactness (issue #23).

Run from the repository root::

    python benchmarks/bench_follow_step.py               # 300 seeded paths per lead
    python benchmarks/bench_follow_step.py --quick       # 40 paths
    python benchmarks/bench_follow_step.py --callgrind   # and instructions per step (valgrind)

A 12-module snake (24 links, ``snakeik.Robot.from_modules(12)``) enters along seeded wavy paths (smooth,
side-to-side waves of up to 35 mm) with leads of 1, 2 and 3 modules (2, 4 and 6 links).  Each module step is
one call of the compiled step (``snakeik._core.FollowLead.step``, ``cpp/src/follow.cpp``: the stage advance,
the shift of every follower's angles, the lead's new base frame, the via-point where the path leaves the
lead's reach, the lead's exact IK).  Timed per call from Python as wall time (``perf_counter_ns``, with the
host's preemptions) and the thread's CPU time (``thread_time_ns``).  Beside it, the same step by its parts in
Python and numpy as ``snakeik.motion.follow`` did it before the compiled step (``shift_modules``,
``snakeik.fk_frames`` of the robot with its stage moved, the numpy via-point rule of
``tests/oracle_follow.py``, the lead's bound ``Solver``), on the same states.

Exactness: the lead's tip error at every step, and for every transition whose modules leaving the stage are
straight, the largest distance between a module boundary and the boundary ``lead_modules`` ahead one step
earlier (``docs/follow_the_lead.md``: zero in exact arithmetic).  Writes ``benchmarks/results/follow_step``
``.json`` and ``.md`` (``_quick`` with ``--quick``).  Shared 2-core machine: timings are noisy; compare
the two sides inside one run.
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
from snakeik.motion.curves import arc_length, catmull_rom
from snakeik.motion.follow import module_length, shift_modules
from snakeik.motion.follow.lead import follow_core, lead_gap
from snakeik.motion.follow.plan import LEAD_CHORD_FRACTION

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from _core_common import callgrind_total, machine
from oracle_follow import chord_gap, first_crossing, gap_in_frame, surface_gap

OUT = Path(__file__).resolve().parent / "results"
MODULES = 12
LEADS = (1, 2, 3)


def wavy_path(seed: int, length_mm: float = 1900.0, amplitude_mm: float = 35.0) -> np.ndarray:
    """A smooth path from the origin (on the stage axis) along +X with seeded waves, mm."""
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, length_mm, 12)
    side = rng.uniform(-amplitude_mm, amplitude_mm, (12, 2)) * np.minimum(x / 200.0, 1.0)[:, None]
    return catmull_rom(np.c_[x, side], 30, start_tangent=[1.0, 0.0, 0.0])


def setup(lead_modules: int, path: np.ndarray):
    robot = snakeik.Robot.from_modules(MODULES)
    L = module_length(robot)
    lead = robot.sub_chain(robot.n - 2 * lead_modules, robot.n)
    gap = lead_gap(lead, lead_modules, LEAD_CHORD_FRACTION * lead_modules * L)
    ik = snakeik.ik.Solver(lead, "exact")
    core = follow_core(
        robot, path, arc_length(path), lead_modules=lead_modules, module_length_mm=L, gap=gap, ik=ik
    )
    numpy_gap = surface_gap(gap.a1, gap.a2) if lead_modules == 1 else chord_gap(gap.radius_mm)
    return robot, L, lead, ik, core, numpy_gap


def numpy_step(robot, L, k, ik, gap, path, cum, s, q, u):
    """The step by its parts in Python/numpy (snakeik.motion.follow before the compiled step)."""
    lb = robot.n - 2 * k
    q_new = shift_modules(q, k)
    s_new = s + k * L
    T = snakeik.fk_frames(robot.with_insertion(s_new), q_new)[lb]
    hit = first_crossing(path, cum, u, gap_in_frame(gap, T))
    if hit is None:
        return None
    res = ik((hit[0] - T[:3, 3]) @ T[:3, :3], reference=q[lb:])
    q_new[lb:] = res.q
    return s_new, q_new, hit[1]


def run_lead(k: int, paths: int) -> dict[str, Any]:
    wall, cpu, wall_np = [], [], []
    tip_err, frame_dev = 0.0, 0.0
    steps = exact = 0
    for seed in range(paths):
        path = wavy_path(seed)
        cum = arc_length(path)
        robot, L, _lead, ik, core, gap = setup(k, path)
        pts0 = snakeik.Robot.from_modules(MODULES)
        s, q, u = -MODULES * L, np.zeros(robot.n), 0.0
        core.step(s, q, u)  # warm
        gc.disable()
        try:
            while True:
                c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
                found, s_new, q_new, _point, arc, err, _status = core.step(s, q, u)
                w1, c1 = time.perf_counter_ns(), time.thread_time_ns()
                if not found:
                    break
                w2 = time.perf_counter_ns()
                numpy_step(robot, L, k, ik, gap, path, cum, s, q, u)
                w3 = time.perf_counter_ns()
                wall.append(w1 - w0)
                cpu.append(c1 - c0)
                wall_np.append(w3 - w2)
                steps += 1
                tip_err = max(tip_err, err)
                if np.all(q[: 2 * k] == 0.0):  # straight modules fed by the stage: an exact transition
                    exact += 1
                    now = snakeik.fk_joints(pts0.with_insertion(s_new), q_new)[::2]
                    before = snakeik.fk_joints(pts0.with_insertion(s), q)[::2]
                    frame_dev = max(frame_dev, float(np.abs(now[:-k] - before[k:]).max()))
                s, q, u = s_new, q_new, arc
        finally:
            gc.enable()
    us = lambda v, p: float(np.percentile(np.asarray(v) / 1e3, p))  # noqa: E731
    return {
        "lead_modules": k,
        "lead_links": 2 * k,
        "paths": paths,
        "steps": steps,
        "exact_transitions": exact,
        "core_wall_us": {"median": us(wall, 50), "p99": us(wall, 99), "max": us(wall, 100)},
        "core_cpu_us": {"median": us(cpu, 50), "p99": us(cpu, 99), "max": us(cpu, 100)},
        "numpy_wall_us": {"median": us(wall_np, 50), "p99": us(wall_np, 99), "max": us(wall_np, 100)},
        "tip_error_max_mm": tip_err,
        "boundary_deviation_max_mm": frame_dev,
    }


def cg_child(k: int, count: int) -> None:
    """Under callgrind: the cores of 40 seeded paths built, then ``count`` module steps along them in turn."""
    cores = [setup(k, wavy_path(seed)) for seed in range(40)]
    done = 0
    while done < count:
        for robot, L, _, _, core, _ in cores:
            s, q, u = -MODULES * L, np.zeros(robot.n), 0.0
            while done < count:
                found, s, q, _, u, _, _ = core.step(s, q, u)
                if not found:
                    break
                done += 1


def callgrind(k: int) -> float:
    """Instructions per module step from Python: (I(N2) - I(N1)) / (N2 - N1) of child runs."""
    counts = (40, 440)
    totals = [callgrind_total(Path(__file__).resolve(), "--cg-child", str(k), str(c)) for c in counts]
    return (totals[1] - totals[0]) / (counts[1] - counts[0])


def write(rows: list[dict[str, Any]], cg: dict[int, float], quick: bool, cmd: str) -> None:
    info = machine()
    OUT.mkdir(exist_ok=True)
    stem = "follow_step_quick" if quick else "follow_step"
    (OUT / f"{stem}.json").write_text(json.dumps({"machine": info, "rows": rows, "callgrind": cg}, indent=2))
    lines = [
        "# One follow-the-lead module step, 12-module snake (benchmarks/bench_follow_step.py)",
        "",
        f"Command: `{cmd}`  ",
        f"Machine: {info['platform']}, {info['processor']}, {info['cpus']} CPUs, Python {info['python']}, "
        f"numpy {info['numpy']}; load average at start {info['load_average_at_start']}.  Shared machine: "
        "timings are noisy, compare inside one run.",
        "",
        "core = `snakeik._core.FollowLead.step` called from Python (wall and thread CPU time per call); "
        "numpy = the same step by its parts in Python/numpy (the implementation before the compiled step), "
        "same states.",
        "",
        "| lead | steps (paths) | core wall median / p99 / max (us) | core CPU median / p99 / max (us) | "
        "numpy wall median / p99 (us) | speed-up (median) | instructions / step | tip error max (mm) | "
        "exact transitions | boundary deviation max (mm) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        w, c, p = r["core_wall_us"], r["core_cpu_us"], r["numpy_wall_us"]
        ins = cg.get(r["lead_modules"])
        lines.append(
            f"| {r['lead_modules']} module(s), {r['lead_links']} links | {r['steps']} ({r['paths']}) | "
            f"{w['median']:.2f} / {w['p99']:.2f} / {w['max']:.1f} | {c['median']:.2f} / {c['p99']:.2f} / "
            f"{c['max']:.1f} | {p['median']:.0f} / {p['p99']:.0f} | {p['median'] / w['median']:.0f}x | "
            f"{'-' if ins is None else f'{ins:,.0f}'} | {r['tip_error_max_mm']:.2g} | "
            f"{r['exact_transitions']} | {r['boundary_deviation_max_mm']:.2g} |"
        )
    worst = max(r["core_wall_us"]["p99"] for r in rows)
    dev = max(max(r["tip_error_max_mm"], r["boundary_deviation_max_mm"]) for r in rows)
    lines += [
        "",
        "Goal of issue #23: one follow-the-lead step of a 12-module snake <= 50 us p99, with the module "
        f"points on the lead's path within 1e-6 mm.  Measured: wall p99 {worst:.2f} us (largest over the "
        f"leads), tip error and boundary deviation at most {dev:.2g} mm: "
        f"{'met' if worst <= 50 and dev <= 1e-6 else 'not met'}.",
        "",
    ]
    (OUT / f"{stem}.md").write_text("\n".join(lines))
    print("\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="40 paths per lead")
    ap.add_argument("--callgrind", action="store_true", help="also count instructions per step (valgrind)")
    ap.add_argument("--cg-child", nargs=2, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.cg_child:
        cg_child(*args.cg_child)
        return 0
    paths = 40 if args.quick else 300
    rows = [run_lead(k, paths) for k in LEADS]
    cg = {k: callgrind(k) for k in LEADS} if args.callgrind else {}
    write(rows, cg, args.quick, "python benchmarks/bench_follow_step.py " + " ".join(argv or sys.argv[1:]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
