"""Benchmark the five iterative baselines on the paper's four-link workspace (Table 5).

Runs :func:`snakeik.paper.experiments.baselines.run_workspace` for each method with the
paper's profile (gain 1, damping 1, at most 500 iterations, start at q = 0,
tolerance ``ITERATIVE_TOL_MM``) and writes

* ``benchmarks/results/baselines.json``: every figure ``run_workspace`` returns;
* ``benchmarks/results/baselines.md``: ours next to the paper's Table 5.

Usage::

    .venv/bin/python benchmarks/bench_baselines.py                    # all 194,481 targets
    .venv/bin/python benchmarks/bench_baselines.py --subsample 20000  # seeded subsample
    .venv/bin/python benchmarks/bench_baselines.py --methods dls ccd --timing-sample 20
    .venv/bin/python benchmarks/bench_baselines.py --sweep --subsample 3000   # gain/damping sweep

``--sweep`` instead runs the transpose gain and DLS damping over a few values (the
paper fixes both at 1 but does not state its length unit), and FABRIK with and
without hinge-axis matching, and writes
``baselines_sweep.json`` / ``.md``.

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
import snakeik.model.tolerances
from snakeik.paper.experiments.baselines import run_workspace
from snakeik.paper.workspace import QUICK_SEED

METHODS = ("svd-dls", "dls", "jacobian-transpose", "ccd", "fabrik")
LABELS = {
    "svd-dls": "Jacobian SVD-DLS",
    "dls": "Jacobian DLS",
    "jacobian-transpose": "Jacobian transpose",
    "ccd": "CCD",
    "fabrik": "FABRIK (hinge)",
}
TOTAL = 194_481


def _pct(count, total):
    return 100.0 * count / total


def markdown(results: dict, meta: dict) -> str:
    rows = results["methods"]
    n = next(iter(rows.values()))["n_targets"] if rows else 0
    scale = TOTAL / n if n else 1.0
    lines = [
        "# Iterative baselines on the four-link workspace (paper Table 5)",
        "",
        f"Command: `{meta['command']}`  ",
        f"Machine: {meta['machine']} ({meta['cpus']} CPUs, shared with other jobs: timings are noisy).  ",
        f"Targets: {n:,} of {TOTAL:,}"
        + ("" if n == TOTAL else f" (seeded subsample, seed {meta['seed']})")
        + f"; paper profile (gain 1, damping 1, max 500 iterations, q0 = 0), tolerance "
        f"{meta['tolerance_mm']:g} mm.  snakeik {meta['version']}, numpy {meta['numpy']}.",
        "",
        "## Accuracy and iterations (percent of targets; the paper's counts are over 194,481)",
        "",
        "| method | e ≤ 1 mm: paper | ours | 1 < e ≤ 3: paper | ours | e > 3 mm: paper | ours "
        "| ≤ 3 mm: paper | ours | iterations: paper | ours | converged (tol) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m, r in rows.items():
        p = r["paper"]
        b = r["error_bins"]
        lines.append(
            f"| {LABELS.get(m, m)} | {_pct(p['e_le_1mm'], TOTAL):.2f} | {_pct(b['le_1mm'], n):.2f} "
            f"| {_pct(p['e_1_to_3mm'], TOTAL):.2f} | {_pct(b['1_to_3mm'], n):.2f} "
            f"| {_pct(p['e_gt_3mm'], TOTAL):.2f} | {_pct(b['gt_3mm'], n):.2f} "
            f"| {_pct(p['e_le_1mm'] + p['e_1_to_3mm'], TOTAL):.2f} | {100 * r['success_3mm']:.2f} "
            f"| {p['mean_iterations']:g} ± {p['iterations_sd']:g} "
            f"| {r['iterations_mean']:.2f} ± {r['iterations_sd']:.1f} | {100 * r['converged']:.2f} % |"
        )
    lines += [
        "",
        "## Counts (ours scaled to 194,481 when a subsample was run)" if n != TOTAL else "## Counts",
        "",
        "| method | e ≤ 1: paper | ours | 1–3: paper | ours | > 3: paper | ours |",
        "|---|---|---|---|---|---|---|",
    ]
    for m, r in rows.items():
        p, b = r["paper"], r["error_bins"]
        lines.append(
            f"| {LABELS.get(m, m)} | {p['e_le_1mm']:,} | {round(b['le_1mm'] * scale):,} "
            f"| {p['e_1_to_3mm']:,} | {round(b['1_to_3mm'] * scale):,} "
            f"| {p['e_gt_3mm']:,} | {round(b['gt_3mm'] * scale):,} |"
        )
    lines += [
        "",
        "## Time",
        "",
        "Paper: Matlab, one target at a time (2013 desktop); bins of Table 5 in % of targets. Ours: "
        "`batch` = one vectorized call over all targets (wall / N); `single` = separate one-target "
        "`snakeik.solve` calls on a seeded sample, and the fit `t0 + t_iter * iterations` applied to every "
        "target for the bins.",
        "",
        "| method | whole run (s) | batch µs/target | single mean (ms) | single fit t0 (ms) "
        "| per iteration (µs) | t ≤ 0.1 s: paper | ours (fit) "
        "| 0.1–1 s: paper | ours | > 1 s: paper | ours |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m, r in rows.items():
        p, s = r["paper"], r["single"]
        if s is None:
            sb = {"le_0.1s": np.nan, "0.1_to_1s": np.nan, "gt_1s": np.nan}
            mean, t0, per = np.nan, np.nan, np.nan
        else:
            sb, mean, t0, per = s["estimated_time_bins"], s["mean_s"], s["fit_t0_s"], s["fit_per_iteration_s"]
        lines.append(
            f"| {LABELS.get(m, m)} | {r['batch_wall_s']:.1f} | {1e6 * r['time_per_target_s']:.1f} "
            f"| {1e3 * mean:.2f} | {1e3 * t0:.2f} | {1e6 * per:.1f} "
            f"| {_pct(p['t_le_0.1s'], TOTAL):.2f} | {_pct(sb['le_0.1s'], n):.2f} "
            f"| {_pct(p['t_0.1_to_1s'], TOTAL):.2f} | {_pct(sb['0.1_to_1s'], n):.2f} "
            f"| {_pct(p['t_gt_1s'], TOTAL):.2f} | {_pct(sb['gt_1s'], n):.2f} |"
        )
    lines += [
        "",
        "## Status counts (ours)",
        "",
        "| method | CONVERGED | MAX_ITERATIONS | STALLED |",
        "|---|---|---|---|",
    ]
    for m, r in rows.items():
        c = r["status_counts"]
        lines.append(
            f"| {LABELS.get(m, m)} | {c['REACHED']:,} | {c['MAX_ITERATIONS']:,} | {c['STALLED']:,} |"
        )
    return "\n".join(lines) + "\n"


SWEEP = (
    ("jacobian-transpose", "gain", (1.0, 1e-4, 1e-5, 1e-6, "buss")),
    ("dls", "damping", (1.0, 10.0, 100.0, 1000.0)),
    ("svd-dls", "damping", (1.0, 10.0)),
    ("fabrik", "match_axes", (True, False)),
)


def sweep(args, argv) -> int:
    rows = []
    for method, option, values in SWEEP:
        for v in values:
            r = run_workspace(method, 4, args.subsample, args.seed, timing_sample=0, **{option: v})
            b, n = r["error_bins"], r["n_targets"]
            rows.append(
                {
                    "method": method,
                    "option": option,
                    "value": v,
                    "n_targets": n,
                    **b,
                    "iterations_mean": r["iterations_mean"],
                    "iterations_sd": r["iterations_sd"],
                    "converged": r["converged"],
                    "batch_wall_s": r["batch_wall_s"],
                }
            )
            print(
                f"{method:>20} {option}={v!s:>6}: <=1 mm {_pct(b['le_1mm'], n):6.2f}%, 1-3 mm "
                f"{_pct(b['1_to_3mm'], n):5.2f}%, >3 mm {_pct(b['gt_3mm'], n):6.2f}%, iterations "
                f"{r['iterations_mean']:.2f} ± {r['iterations_sd']:.1f}",
                flush=True,
            )
    n = rows[0]["n_targets"]
    cmd = "python benchmarks/bench_baselines.py " + " ".join(argv if argv is not None else sys.argv[1:])
    md = [
        "# Option sweep of the baselines (four-link workspace)",
        "",
        f"Command: `{cmd}`; {n:,} targets"
        + ("" if n == TOTAL else f" (seeded subsample, seed {args.seed})")
        + "; otherwise the paper profile. Paper (Table 5, gain = damping = 1, unit not stated): "
        "transpose 4.17 / 5.33 / 90.71 %, 500 ± 0 iterations; DLS 98.92 / 0.59 / 0.49 %, 20.58 ± 67.8; "
        "SVD-DLS 99.50 / 0.11 / 0.39 %, 12.61 ± 23.7; FABRIK 9.66 / 11.58 / 78.76 %, 327.12 ± 217.5.",
        "",
        "| method | option | e ≤ 1 mm (%) | 1–3 mm (%) | > 3 mm (%) | iterations | converged (%) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        md.append(
            f"| {r['method']} | {r['option']} = {r['value']} | {_pct(r['le_1mm'], n):.2f} "
            f"| {_pct(r['1_to_3mm'], n):.2f} | {_pct(r['gt_3mm'], n):.2f} "
            f"| {r['iterations_mean']:.2f} ± {r['iterations_sd']:.1f} | {100 * r['converged']:.2f} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.name}_sweep.json").write_text(json.dumps({"command": cmd, "rows": rows}, indent=1))
    (args.out / f"{args.name}_sweep.md").write_text("\n".join(md) + "\n")
    print(f"wrote {args.out / (args.name + '_sweep.md')}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    ap.add_argument(
        "--subsample", type=int, default=None, help="seeded subsample size (default: all 194,481)"
    )
    ap.add_argument("--seed", type=int, default=QUICK_SEED)
    ap.add_argument("--timing-sample", type=int, default=50, help="targets timed one call at a time")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    ap.add_argument("--name", default="baselines", help="output file stem")
    ap.add_argument("--sweep", action="store_true", help="gain/damping sweep instead of the Table 5 run")
    args = ap.parse_args(argv)
    if args.sweep:
        return sweep(args, argv)

    results = {"methods": {}}
    t_all = time.perf_counter()
    for m in args.methods:
        t0 = time.perf_counter()
        r = run_workspace(m, 4, args.subsample, args.seed, timing_sample=args.timing_sample)
        r["run_s"] = time.perf_counter() - t0
        results["methods"][m] = r
        b = r["error_bins"]
        print(
            f"{m:>20}: {r['n_targets']} targets, <=1 mm {100 * r['success_1mm']:.2f}%, <=3 mm "
            f"{100 * r['success_3mm']:.2f}%, "
            f"iterations {r['iterations_mean']:.2f} ± {r['iterations_sd']:.1f}, "
            f"batch {r['batch_wall_s']:.1f} s, run {r['run_s']:.1f} s, bins {b}",
            flush=True,
        )
    meta = {
        "command": "python benchmarks/bench_baselines.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": f"{platform.machine()} {platform.processor() or platform.system()}",
        "cpus": os.cpu_count(),
        "seed": args.seed,
        "version": snakeik.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "tolerance_mm": snakeik.model.tolerances.ITERATIVE_TOL_MM,
        "total_s": time.perf_counter() - t_all,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    results["meta"] = meta
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.name}.json").write_text(json.dumps(results, indent=1))
    (args.out / f"{args.name}.md").write_text(markdown(results, meta))
    print(f"wrote {args.out / (args.name + '.json')} and .md ({meta['total_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
