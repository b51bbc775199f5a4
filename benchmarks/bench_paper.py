"""Benchmark the paper's virtual-point method (``method="paper"``): batch and single-target time.

For the two-link and four-link modules, on the paper's Table 4 workspaces:

* ``batch``: one vectorized :func:`snakeik.solve` call on all 194,481 targets (best
  of ``--repeat`` runs), reported as total seconds and microseconds per target;
* ``single``: ``--singles`` targets solved by separate one-target
  :func:`snakeik.solve` calls (what the paper timed: one point-to-point movement,
  max 0.009 s in Matlab), with median, 95th percentile and max per call.

Writes ``benchmarks/results/paper.json`` and ``benchmarks/results/paper.md``.

Usage::

    .venv/bin/python benchmarks/bench_paper.py                 # full workspaces
    .venv/bin/python benchmarks/bench_paper.py --subsample 20000 --singles 200

Timings are wall-clock on whatever machine runs it (ours: 2 shared cores, noisy).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import snakeik
from snakeik.paper.workspace import QUICK_SEED, paper_workspace, reach, subsample_indices

OUT = Path(__file__).parent / "results"


def bench(robot_name: str, subsample: int | None, repeat: int, singles: int) -> dict:
    robot = snakeik.preset(robot_name)
    _, targets = paper_workspace(robot)
    if subsample:
        targets = targets[subsample_indices(len(targets), subsample, QUICK_SEED)]
    snakeik.solve(robot, targets[:10], method="paper")  # warm-up (imports, caches)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = snakeik.solve(robot, targets, method="paper")
        times.append(time.perf_counter() - t0)
    best = min(times)
    pick = targets[subsample_indices(len(targets), singles, QUICK_SEED + 1)]
    single = []
    for t in pick:
        t0 = time.perf_counter()
        snakeik.solve(robot, t, method="paper")
        single.append(time.perf_counter() - t0)
    single = np.array(single)
    return {
        "robot": robot_name,
        "n_targets": len(targets),
        "batch": {
            "repeat": repeat,
            "seconds_best": best,
            "seconds_all": times,
            "us_per_target": 1e6 * best / len(targets),
        },
        "single": {
            "calls": len(single),
            "median_us": 1e6 * float(np.median(single)),
            "p95_us": 1e6 * float(np.percentile(single, 95)),
            "max_us": 1e6 * float(single.max()),
        },
        # Table 4's counting, from the one place that defines it
        **{f"reach_percent_{r.threshold_mm:g}mm": r.percent for r in reach(res.error_mm, (1.0, 3.0))},
    }


def markdown(results: list[dict], meta: dict) -> str:
    lines = [
        "# Paper method (virtual points): timing",
        "",
        f"Machine: {meta['machine']} ({meta['cpus']} CPUs, shared and noisy; 1-min load average "
        f"{meta['load_average_1min']} at the end of the run); Python {meta['python']}, "
        f"numpy {meta['numpy']}.  Command: `{meta['command']}`.",
        "",
        "| module | targets | batch total (s) | batch us/target | single call median (us) "
        "| p95 (us) | max (us) | reach 1 mm | reach 3 mm |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        b, s = r["batch"], r["single"]
        lines.append(
            f"| {r['robot']} | {r['n_targets']} | {b['seconds_best']:.3f} | {b['us_per_target']:.2f} | "
            f"{s['median_us']:.0f} | {s['p95_us']:.0f} | {s['max_us']:.0f} | "
            f"{r['reach_percent_1mm']:.2f}% | {r['reach_percent_3mm']:.2f}% |"
        )
    lines += [
        "",
        "The paper (Matlab R2014a, Core i3-3420) reports a maximum of 0.009 s = 9000 us per target "
        "for single calls.  Batch = one vectorized call, best of the repeats; single = separate "
        "one-target `snakeik.solve` calls (dispatcher and validation included).",
        "",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subsample", type=int, help="seeded subsample of the workspace (default: all 194,481)")
    ap.add_argument("--repeat", type=int, default=3, help="batch repeats; the best is reported (default 3)")
    ap.add_argument("--singles", type=int, default=500, help="one-target calls timed (default 500)")
    ap.add_argument("--out", type=Path, default=OUT, help="output folder (default benchmarks/results)")
    args = ap.parse_args(argv)
    results = [
        bench(name, args.subsample, args.repeat, args.singles) for name in ("paper-2link", "paper-4link")
    ]
    meta = {
        "machine": platform.machine() + " " + platform.processor(),
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "command": "python benchmarks/bench_paper.py"
        + (
            ""
            if argv is None and len(sys.argv) == 1
            else " " + " ".join(argv if argv is not None else sys.argv[1:])
        ),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "paper.json").write_text(json.dumps({"meta": meta, "results": results}, indent=2) + "\n")
    md = markdown(results, meta)
    (args.out / "paper.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
