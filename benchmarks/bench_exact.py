"""Benchmark of the exact solver: complete paper workspaces in batch, hard cases, single-target latency.

Run from the repository root::

    python benchmarks/bench_exact.py            # full: all 194,481 targets of each workspace
    python benchmarks/bench_exact.py --quick    # 20,000-target subsamples, fewer timed calls

Prints a table and writes ``benchmarks/results/exact.json`` and ``exact.md``
(``exact_quick.*`` with ``--quick``).  Timings are wall-clock on whatever machine
runs it; on a shared machine they are noisy, so the batch figure is the best of
``--repeat`` runs and latency percentiles come from many single calls.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import snakeik
from snakeik.paper.workspace import paper_workspace, subsample_indices

OUT = Path(__file__).resolve().parent / "results"
TOL_MM = 1e-6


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


def batch_run(robot, targets, repeat: int, **options) -> dict:
    best = math.inf
    res = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = snakeik.solve(robot, targets, method="exact", **options)
        best = min(best, time.perf_counter() - t0)
    err = np.linalg.norm(snakeik.fk(robot, res.q) - targets, axis=-1)  # independent check
    return {
        "targets": len(targets),
        "seconds": best,
        "targets_per_s": len(targets) / best,
        "reached_1e-6mm": int(np.count_nonzero(err <= TOL_MM)),
        "reached_fraction": float(np.mean(err <= TOL_MM)),
        "max_error_mm": float(err.max()),
        "median_error_mm": float(np.median(err)),
        "all_success_flags": bool(res.success.all()),
    }


def latency(robot, targets, passes: int = 5, **options) -> dict:
    """Single calls through ``snakeik.solve``: ``passes`` interleaved passes over the targets.

    ``median_us``/``p99_us`` are over every call; ``best_of_passes`` takes each target's
    fastest call first, which removes most of the noise of a shared machine.
    """
    for t in targets[:50]:
        snakeik.solve(robot, t, **options)  # warm up
    ts = np.empty((passes, len(targets)))
    ok = 0
    for k in range(passes):
        for i, t in enumerate(targets):
            t0 = time.perf_counter()
            res = snakeik.solve(robot, t, **options)
            ts[k, i] = time.perf_counter() - t0
            if k == 0:
                ok += bool(res.error_mm <= TOL_MM)
    us = ts * 1e6
    best = us.min(axis=0)
    return {
        "calls": int(us.size),
        "targets": len(targets),
        "passes": passes,
        "median_us": float(np.median(us)),
        "p90_us": float(np.percentile(us, 90)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "best_of_passes": {
            "median_us": float(np.median(best)),
            "p90_us": float(np.percentile(best, 90)),
            "p99_us": float(np.percentile(best, 99)),
        },
        "reached": int(ok),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="20,000-target subsamples and 500 timed single calls"
    )
    ap.add_argument(
        "--repeat", type=int, default=3, help="batch runs per case; the best time is kept (default 3)"
    )
    ap.add_argument(
        "--calls",
        type=int,
        help="targets timed one call at a time, 5 passes each (default 2000, 500 with --quick)",
    )
    args = ap.parse_args(argv)
    calls = args.calls or (500 if args.quick else 2000)
    rng = np.random.default_rng(2017)
    report = {
        "machine": machine(),
        "quick": args.quick,
        "tolerance_mm": TOL_MM,
        "batch": {},
        "hard_cases": {},
        "latency": {},
    }
    rows = []
    for name in ("paper-2link", "paper-4link"):
        robot = snakeik.preset(name)
        _, targets = paper_workspace(robot)
        if args.quick:
            targets = targets[subsample_indices(len(targets), 20_000)]
        r = batch_run(robot, targets, args.repeat)
        report["batch"][name] = r
        rows.append((f"{name} workspace (batch)", r))
        # hard cases: uniform random joints; edge of reach (straight snake, theta1 free); a hair off singular
        n = 20_000 if args.quick else 100_000
        q = rng.uniform(-math.pi, math.pi, (n, robot.n))
        cases = {"random": q}
        edge = np.zeros((n // 10, robot.n))
        edge[:, 0] = rng.uniform(-math.pi, math.pi, n // 10)
        cases["edge_of_reach"] = edge
        special = rng.choice([0.0, math.pi / 2, -math.pi / 2, math.pi], (n // 10, robot.n))
        cases["near_singular"] = special + rng.normal(0, 1e-9, special.shape)
        for case, qc in cases.items():
            r = batch_run(robot, snakeik.fk(robot, qc), 1)
            report["hard_cases"][f"{name}/{case}"] = r
            rows.append((f"{name} {case}", r))
        # single-target latency on workspace targets
        _, wt = paper_workspace(robot)
        lat = latency(robot, wt[subsample_indices(len(wt), calls, seed=7)])
        report["latency"][name] = lat
    # binding joint limits (+-1 rad on every joint): FK of configurations inside them, both criteria
    base = snakeik.preset("paper-4link")
    limited = snakeik.Robot(
        a=base.a, alpha=base.alpha, limits=np.tile([-1.0, 1.0], (4, 1)), name="paper-4link+-1"
    )
    ql = rng.uniform(-1.0, 1.0, (2000, 4))
    for crit in ("closest", "limits"):
        r = batch_run(limited, snakeik.fk(limited, ql), args.repeat, criterion=crit)
        report["hard_cases"][f"paper-4link limits +-1/{crit}"] = r
        rows.append((f"paper-4link limits +-1 ({crit})", r))
    # unreachable targets: flagged, finite, with a distance
    robot = snakeik.preset("paper-4link")
    far = rng.normal(size=(2000, 3))
    far = (
        far
        / np.linalg.norm(far, axis=1, keepdims=True)
        * rng.uniform(robot.reach + 1, 2 * robot.reach, (2000, 1))
    )
    res = snakeik.solve(robot, far)
    report["unreachable"] = {
        "targets": 2000,
        "flagged_unreachable": int(np.count_nonzero(res.status == 1)),
        "finite": bool(np.isfinite(res.q).all() and np.isfinite(res.error_mm).all()),
        "min_error_mm": float(res.error_mm.min()),
    }

    print(f"exact solver benchmark ({'quick' if args.quick else 'full'}); machine: {report['machine']}")
    print(f"{'case':<34} {'targets':>8} {'seconds':>8} {'targets/s':>10} {'reached':>9} {'max err mm':>11}")
    for label, r in rows:
        print(
            f"{label:<34} {r['targets']:>8} {r['seconds']:>8.3f} {r['targets_per_s']:>10.0f} "
            f"{r['reached_fraction'] * 100:>8.3f}% {r['max_error_mm']:>11.2e}"
        )
    for name, lat in report["latency"].items():
        b = lat["best_of_passes"]
        print(
            f"single target via snakeik.solve, {name}: median {lat['median_us']:.1f} us, "
            f"p90 {lat['p90_us']:.1f} us, p99 {lat['p99_us']:.1f} us ({lat['calls']} calls); best of "
            f"{lat['passes']} per target: median {b['median_us']:.1f}, p99 {b['p99_us']:.1f} us; "
            f"{lat['reached']}/{lat['targets']} reached"
        )
    u = report["unreachable"]
    print(
        f"unreachable 4-link targets: {u['flagged_unreachable']}/{u['targets']} flagged, finite={u['finite']}"
    )

    OUT.mkdir(parents=True, exist_ok=True)
    stem = "exact_quick" if args.quick else "exact"
    (OUT / f"{stem}.json").write_text(json.dumps(report, indent=2) + "\n")
    md = [
        f"# Exact solver benchmark ({'quick' if args.quick else 'full'})",
        "",
        f"Command: `python benchmarks/bench_exact.py{' --quick' if args.quick else ''}`  ",
        f"Machine: {report['machine']['platform']}, {report['machine']['cpus']} CPUs, Python "
        f"{report['machine']['python']}, numpy {report['machine']['numpy']}, load average at start "
        f"{report['machine']['load_average_at_start']} (shared machine: timings are noisy).",
        "",
        "| case | targets | seconds | targets/s | reached <= 1e-6 mm | max error (mm) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for label, r in rows:
        md.append(
            f"| {label} | {r['targets']} | {r['seconds']:.3f} | {r['targets_per_s']:.0f} | "
            f"{r['reached_1e-6mm']} ({r['reached_fraction'] * 100:.3f}%) | {r['max_error_mm']:.2e} |"
        )
    md += [
        "",
        "Single target via `snakeik.solve` (workspace targets, default options; every call, and each "
        "target's fastest of the passes):",
        "",
        "| robot | calls | median (us) | p90 (us) | p99 (us) | best-of-passes median (us) | best-of-passes p99 (us) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, lat in report["latency"].items():
        b = lat["best_of_passes"]
        md.append(
            f"| {name} | {lat['calls']} | {lat['median_us']:.1f} | {lat['p90_us']:.1f} | {lat['p99_us']:.1f} | "
            f"{b['median_us']:.1f} | {b['p99_us']:.1f} |"
        )
    md += [
        "",
        f"Unreachable 4-link targets (|p| > reach): {u['flagged_unreachable']}/{u['targets']} flagged "
        f"`Status.UNREACHABLE`, all finite: {u['finite']}.",
        "",
    ]
    (OUT / f"{stem}.md").write_text("\n".join(md))
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
