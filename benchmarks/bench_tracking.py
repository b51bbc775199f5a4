"""Benchmark of continuity along paths: greedy "closest" tracking and snakeik.solve_path (issue #16).

Run from the repository root::

    python benchmarks/bench_tracking.py                       # 20 paths x 1,000 steps, 4 links (+ 8 links)
    python benchmarks/bench_tracking.py --quick               # 4 paths x 300 steps
    python benchmarks/bench_tracking.py --compare-src ../snakeik-base/src   # also the older code's greedy

Paths are smooth random joint paths (three sinusoids per joint, per-step change <= ~0.02 rad);
the targets are their forward kinematics, so every path admits a continuous solution (the path
itself).  For each planner it reports, over all steps: the per-step joint jump
``|wrap(q_t - q_{t-1})|`` (median, p99, max), the steps that jump more than 10x the path's own
change and more than 0.2 rad, and -- for greedy tracking -- the gap between the chosen member's
distance to the reference (the previous solution) and a brute-force nearest member (the branches
at the theta1 spacing of ``self_motion(samples=20001)`` over one turn, inside the window
``|theta1 - theta1_ref| <= d`` where any nearer member must lie, plus the exact interval ends there).
Goal: gap <= 1e-3 rad at >= 99.9 % of steps, and with solve_path 0 jumps > 0.2 rad.

Prints a table and writes ``benchmarks/results/tracking.json`` and ``tracking.md``
(``tracking_quick.*`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import snakeik
from snakeik.model.angles import TWO_PI, wrap_angle

OUT = Path(__file__).resolve().parent / "results"
JUMP_RAD = 0.2
GAP_RAD = 1e-3
BRUTE_SAMPLES = 20001


def machine() -> dict:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "load_average_at_start": [round(v, 2) for v in load],
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def smooth_path(rng: np.random.Generator, steps: int, n: int) -> np.ndarray:
    """A smooth random joint path (steps, n), rad: three sinusoids per joint from a random start."""
    t = np.linspace(0.0, 1.0, steps)[:, None]
    q0 = rng.uniform(-math.pi, math.pi, n)
    A, f, ph = rng.uniform(-0.8, 0.8, (3, n)), rng.uniform(0.3, 1.2, (3, n)), rng.uniform(0, TWO_PI, (3, n))
    scale = steps / 1000.0  # the same speed per step for any length
    return q0 + sum(A[k] * np.sin(TWO_PI * f[k] * t * scale + ph[k]) - A[k] * np.sin(ph[k]) for k in range(3))


def greedy(robot, targets: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Target by target, criterion "closest", reference = the previous solution (the first: q0)."""
    out = np.empty((len(targets), robot.n))
    prev = q0
    for t, p in enumerate(targets):
        prev = np.asarray(snakeik.solve(robot, p, reference=prev).q, dtype=float)
        out[t] = prev
    return out


def brute_nearest(robot, p: np.ndarray, ref: np.ndarray, d: float) -> float:
    """Distance from ``ref`` to the nearest sampled member within ``|theta1 - theta1_ref| <= d``."""
    from snakeik.ik.exact import batch as xb
    from snakeik.ik.exact.family import feasible_theta1_intervals
    from snakeik.ik.exact.model import exact_model

    m = exact_model(robot)
    h = TWO_PI / BRUTE_SAMPLES
    k = np.arange(-math.ceil(d / h), math.ceil(d / h) + 1)
    t1 = ref[0] + k * h
    iv = feasible_theta1_intervals(robot, p)
    ends = iv.ravel()
    ends = ends[np.abs(wrap_angle(ends - ref[0])) <= d]
    t1 = np.concatenate([t1, ends]) + m.offset[0]
    th, viol = xb.branches4(m, t1, p[0], p[1], p[2], ref[2] + m.offset[2])
    q = xb.to_joint(m, th)  # (K, 4, 4)
    ok = viol <= 1e-6
    if not ok.any():
        return math.inf
    return float(np.linalg.norm(wrap_angle(q[ok] - ref), axis=-1).min())


def metrics(name: str, q: np.ndarray, truth: np.ndarray, robot, targets, gaps: bool) -> dict:
    own = np.linalg.norm(wrap_angle(np.diff(truth, axis=0)), axis=-1)
    step = np.linalg.norm(wrap_angle(np.diff(q, axis=0)), axis=-1)
    err = np.linalg.norm(snakeik.fk(robot, q) - targets, axis=-1)
    out = {
        "planner": name,
        "steps": int(step.size),
        "max_tip_error_mm": float(err.max()),
        "step_median_rad": float(np.median(step)),
        "step_p99_rad": float(np.percentile(step, 99)),
        "step_max_rad": float(step.max()),
        "own_step_max_rad": float(own.max()),
        "jumps_over_10x_own": int(np.count_nonzero(step > 10.0 * np.maximum(own, 1e-12))),
        "jumps_over_10x_own_and_1e-3": int(np.count_nonzero((step > 10.0 * own) & (step > 1e-3))),
        "jumps_over_0.2": int(np.count_nonzero(step > JUMP_RAD)),
    }
    if gaps:
        g = np.empty(step.size)
        for t in range(1, len(q)):
            d = float(step[t - 1])
            g[t - 1] = d - brute_nearest(robot, targets[t], q[t - 1], d + 1e-9) if d > GAP_RAD else 0.0
        out["gap_le_1e-3_fraction"] = float(np.mean(g <= GAP_RAD))
        out["gap_max_rad"] = float(g.max())
        out["gap_over_1e-3"] = int(np.count_nonzero(g > GAP_RAD))
    return out


def old_greedy(src: Path, robot_name: str, targets: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Greedy tracking with the snakeik package in ``src`` (a subprocess with PYTHONPATH set)."""
    code = (
        "import sys, numpy as np, snakeik\n"
        "d = np.load(sys.argv[1]); R = snakeik.preset(sys.argv[2]); prev = d['q0']; out = []\n"
        "for p in d['targets']:\n"
        "    prev = np.asarray(snakeik.solve(R, p, reference=prev).q, dtype=float); out.append(prev)\n"
        "np.save(sys.argv[3], np.array(out))\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        inp, outp = Path(tmp) / "in.npz", Path(tmp) / "out.npy"
        np.savez(inp, targets=targets, q0=q0)
        env = dict(os.environ, PYTHONPATH=str(src))
        subprocess.run([sys.executable, "-c", code, str(inp), robot_name, str(outp)], check=True, env=env)
        return np.load(outp)


def summarise(rows: list[dict]) -> dict:
    keys = [k for k in rows[0] if k != "planner"]
    out: dict = {"planner": rows[0]["planner"], "paths": len(rows)}
    for k in keys:
        vals = [r[k] for r in rows]
        if k.endswith("_fraction"):
            out[k] = float(np.average(vals, weights=[r["steps"] for r in rows]))
        elif k.startswith(("jumps", "gap_over", "steps")):
            out[k] = int(sum(vals))
            out[k + "_paths"] = int(sum(v > 0 for v in vals)) if k != "steps" else len(rows)
        elif k.endswith("median_rad"):
            out[k] = float(np.median(vals))
        else:
            out[k] = float(max(vals))
    return out


def run(args: argparse.Namespace) -> dict:
    from snakeik.ik.exact.model import supports_reason

    report: dict = {"machine": machine(), "paths": args.paths, "steps": args.steps, "robots": {}}
    robots = [] if args.only_8 else ["paper-4link"]
    r8 = snakeik.Robot(a=[11.0, 53.12] * 4, alpha=[-math.pi / 2, math.pi / 2] * 4, name="lead-8link")
    if args.paths_8 == 0:
        report["note_8link"] = "skipped (--paths-8 0)"
    elif supports_reason(r8) is None:
        robots.append("lead-8link")
    else:
        report["note_8link"] = supports_reason(r8)
    for name in robots:
        robot = r8 if name == "lead-8link" else snakeik.preset(name)
        rng = np.random.default_rng(2016)
        per: dict[str, list[dict]] = {"greedy": [], "solve_path": []}
        if args.compare_src and name != "lead-8link":
            per["greedy_old"] = []
        t_greedy = t_path = 0.0
        paths = args.paths if name != "lead-8link" or args.paths_8 is None else args.paths_8
        for k in range(paths):
            truth = smooth_path(rng, args.steps, robot.n)
            targets = snakeik.fk(robot, truth)
            t0 = time.perf_counter()
            qg = greedy(robot, targets, truth[0])
            t_greedy += time.perf_counter() - t0
            gaps = robot.n == 4
            per["greedy"].append(metrics("greedy", qg, truth, robot, targets, gaps))
            t0 = time.perf_counter()
            sol = snakeik.solve_path(robot, targets, reference=truth[0])
            t_path += time.perf_counter() - t0
            per["solve_path"].append(metrics("solve_path", sol.q, truth, robot, targets, False))
            per["solve_path"][-1]["reported_jumps"] = len(sol.jumps)
            if "greedy_old" in per:
                qo = old_greedy(args.compare_src, name, targets, truth[0])
                per["greedy_old"].append(metrics("greedy_old", qo, truth, robot, targets, gaps))
            print(
                f"{name} path {k + 1}/{paths}: greedy max step {per['greedy'][-1]['step_max_rad']:.3f}, "
                f"solve_path max step {per['solve_path'][-1]['step_max_rad']:.3f}",
                flush=True,
            )
        report["robots"][name] = {
            "summary": {key: summarise(rows) for key, rows in per.items()},
            "seconds": {"greedy_total": t_greedy, "solve_path_total": t_path},
            "per_path": per,
        }
    return report


def markdown(report: dict, command: str) -> str:
    lines = [
        "# Tracking benchmark (issue #16)",
        "",
        f"`{command}` -- {report['paths']} smooth random joint paths x {report['steps']} steps per robot;",
        f"machine: {report['machine']['platform']}, {report['machine']['cpus']} cpus, load at start "
        f"{report['machine']['load_average_at_start']} "
        "(2-core shared host, noisy: other helpers were running).",
        "",
        "| robot | planner | max step rad | p99 step rad | steps > 10x own | steps > 0.2 rad (paths) "
        "| gap <= 1e-3 | max gap rad | max tip err mm | seconds |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, data in report["robots"].items():
        for key, s in data["summary"].items():
            secs = data["seconds"].get(f"{key}_total", math.nan)
            gap = f"{100 * s['gap_le_1e-3_fraction']:.2f} %" if "gap_le_1e-3_fraction" in s else "-"
            mg = f"{s['gap_max_rad']:.2e}" if "gap_max_rad" in s else "-"
            lines.append(
                f"| {name} | {key} | {s['step_max_rad']:.3f} | {s['step_p99_rad']:.4f} "
                f"| {s['jumps_over_10x_own_and_1e-3']} | {s['jumps_over_0.2']} ({s['jumps_over_0.2_paths']}) "
                f"| {gap} | {mg} | {s['max_tip_error_mm']:.1e} | {secs:.1f} |"
            )
    if "note_8link" in report:
        lines += ["", f"8 links not run: {report['note_8link']}"]
    lines += [
        "",
        "steps > 10x own: steps larger than 10x the path's own change there (and > 1e-3 rad).",
        "gap: chosen member's distance to the previous solution minus the brute-force nearest member's.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=20)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument(
        "--paths-8", type=int, default=None, help="paths for the 8-link module (default --paths; 0: skip)"
    )
    ap.add_argument("--quick", action="store_true", help="4 paths x 300 steps")
    ap.add_argument("--only-8", action="store_true", help="only the 8-link module (tracking_8link.*)")
    ap.add_argument(
        "--compare-src", type=Path, help="also the greedy tracking of the snakeik in this src folder"
    )
    args = ap.parse_args(argv)
    if args.quick:
        args.paths, args.steps = 4, 300
    report = run(args)
    OUT.mkdir(parents=True, exist_ok=True)
    stem = "tracking_quick" if args.quick else "tracking"
    if args.only_8:
        stem += "_8link"
    command = "python benchmarks/bench_tracking.py " + " ".join(argv if argv is not None else sys.argv[1:])
    from snakeik.model.files import atomic_write

    atomic_write(OUT / f"{stem}.json", json.dumps(report, indent=1, default=float))
    md = markdown(report, command.strip())
    atomic_write(OUT / f"{stem}.md", md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
