"""Lead modules of 6, 8 and 12 links: every IK method that accepts them, in one run.

Run from the repository root::

    python benchmarks/bench_lead_modules.py            # 2,000 targets per module, 200 single calls
    python benchmarks/bench_lead_modules.py --quick    # 300 targets, 50 single calls
    python benchmarks/bench_lead_modules.py --targets 20000 --calls 500
    python benchmarks/bench_lead_modules.py --evidence   # accuracy / gaps / limits / tracking, 20,000 targets

Targets are FK of uniform random configurations (seeded; all reachable).  For each
module and each method that accepts the robot (``snakeik.methods()`` filtered by the
method's own ``supports`` check) it reports the share of targets reached within
1 mm / 0.01 mm / 1e-6 mm by one batch call, the batch time per target, and the median
and p99 of single calls ``snakeik.solve(robot, p, method=...)`` (one call per target,
after one warm-up call); for the exact solver on 6 or more links also the single calls of a
``snakeik.ik.Solver(robot, method="exact")`` bound once (robot and options checked once).
Methods run with their defaults (the iterative ones with the paper's profile: 500
iterations, q0 = 0, tolerance 1e-3 mm).

The published anchor: Omisore et al. (2018), DL-DLS on their 8-link lead module, 91.59 %
of targets within 0.01 mm at 9.2 ms per target (their Matlab implementation, their
machine): quoted beside the 8-link rows, not rerun.

Writes ``benchmarks/results/lead_modules.json`` and ``lead_modules.md``
(``lead_modules_quick.*`` with ``--quick``).  Timings are wall-clock on whatever machine
runs it; on a shared machine they are noisy.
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
from typing import Any

import numpy as np

import snakeik
from snakeik.ik.registry import method_info
from snakeik.ik.spec import load_path
from snakeik.model.files import atomic_write

OUT = Path(__file__).resolve().parent / "results"
MODULES = {6: "snake-3module", 8: "snake-4module", 12: "snake-6module"}
THRESHOLDS_MM = (3.0, 1.0, 0.01, 1e-6)
ANCHOR = {"method": "DL-DLS (Omisore et al. 2018)", "links": 8, "within_0.01mm": 91.59, "ms_per_target": 9.2}
#: Single calls per method: the iterative methods take milliseconds each.
SLOW_METHODS = ("jacobian-transpose", "dls", "svd-dls", "ccd", "fabrik")


def machine() -> dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "load_average_at_start": [round(v, 2) for v in load],
        "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def accepting_methods(robot: snakeik.Robot) -> list[str]:
    """The registered methods whose ``supports`` check accepts ``robot``."""
    names = []
    for name in snakeik.methods():
        spec = method_info(name)
        reason = None if spec.supports is None else load_path(spec.supports)(robot)
        if reason is None:
            names.append(name)
    return names


def run_method(robot: snakeik.Robot, method: str, targets: np.ndarray, calls: int) -> dict[str, Any]:
    snakeik.solve(robot, targets[:2], method=method)  # imports, first-call compilation
    t = time.perf_counter()
    res = snakeik.solve(robot, targets, method=method)
    batch_s = time.perf_counter() - t
    err = np.asarray(res.error_mm)
    row: dict[str, Any] = {
        "method": method,
        "targets": int(targets.shape[0]),
        "batch_us_per_target": batch_s / targets.shape[0] * 1e6,
        "max_error_mm": float(err.max()),
    }
    for thr in THRESHOLDS_MM:
        row[f"within_{thr:g}mm_pct"] = float((err <= thr).mean() * 100.0)
    n_calls = calls if method not in SLOW_METHODS else max(10, calls // 5)
    snakeik.solve(robot, targets[0], method=method)
    ts = []
    for x in targets[:n_calls]:
        t = time.perf_counter()
        snakeik.solve(robot, x, method=method)
        ts.append(time.perf_counter() - t)
    us = np.array(ts) * 1e6
    row.update(
        single_calls=n_calls,
        single_median_us=float(np.median(us)),
        single_p99_us=float(np.percentile(us, 99)),
    )
    if method == "exact" and robot.n >= 6:
        # one target through a solver bound once (no per-call robot and option checks)
        ik = snakeik.ik.Solver(robot, method=method)
        ik(targets[0])
        ts = []
        for x in targets[:n_calls]:
            t = time.perf_counter()
            ik(x)
            ts.append(time.perf_counter() - t)
        us = np.array(ts) * 1e6
        row.update(
            direct_single_median_us=float(np.median(us)), direct_single_p99_us=float(np.percentile(us, 99))
        )
    return row


def load_reference(n_targets: int, calls: int, seed: int) -> dict[str, Any]:
    """The 4-link exact solver in the same run: a yardstick for how loaded the machine was."""
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(seed)
    targets = snakeik.fk(robot, rng.uniform(-math.pi, math.pi, (n_targets, 4)))
    row = run_method(robot, "exact", targets, calls)
    row.update(links=4, robot="paper-4link")
    return row


def measure(n_targets: int, calls: int, seed: int, only: list[str] | None = None) -> dict[str, Any]:
    report: dict[str, Any] = {
        "machine": machine(),
        "targets": n_targets,
        "calls": calls,
        "anchor": ANCHOR,
        "rows": [],
    }
    for links, name in MODULES.items():
        robot = snakeik.preset(name)
        rng = np.random.default_rng(seed + links)
        targets = snakeik.fk(robot, rng.uniform(-math.pi, math.pi, (n_targets, robot.n)))
        for method in accepting_methods(robot):
            if only is not None and method not in only:
                continue
            row = run_method(robot, method, targets, calls)
            row.update(links=links, robot=name)
            report["rows"].append(row)
            print(
                f"{links:3d} links {method:20s} 1mm {row['within_1mm_pct']:6.2f}%  0.01mm "
                f"{row['within_0.01mm_pct']:6.2f}%  1e-6mm {row['within_1e-06mm_pct']:6.2f}%  "
                f"batch {row['batch_us_per_target']:9.1f} us/target  single median "
                f"{row['single_median_us']:9.1f} us  p99 {row['single_p99_us']:9.1f} us",
                flush=True,
            )
    report["load_reference"] = load_reference(n_targets, calls, seed)
    ref = report["load_reference"]
    print(
        f"  4 links exact (yardstick) batch {ref['batch_us_per_target']:.1f} us/target, "
        f"single median {ref['single_median_us']:.1f} us, p99 {ref['single_p99_us']:.1f} us",
        flush=True,
    )
    return report


def markdown(report: dict[str, Any], command: str) -> str:
    mach = report["machine"]
    lines = [
        "# Lead modules of 6, 8 and 12 links: all methods, one run",
        "",
        f"`{command}` -- {report['targets']} targets per module (FK of uniform random configurations,",
        "all reachable), one batch call per method; single calls `snakeik.solve(robot, p, method=...)`,",
        f"{report['calls']} per method ({max(10, report['calls'] // 5)} for the iterative ones).",
        f"Machine: {mach['platform']}, {mach['cpus']} CPUs, Python {mach['python']}, numpy {mach['numpy']},",
        f"load average at start {mach['load_average_at_start']}, {mach['date_utc']}.",
        "2-core shared host, noisy (other jobs were running concurrently): compare rows of one run only.",
        "",
        "| links | method | within 3 mm | within 1 mm | within 0.01 mm | within 1e-6 mm | batch us/target "
        "| single median us | single p99 us |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in report["rows"]:
        lines.append(
            f"| {r['links']} | {r['method']} | {r['within_3mm_pct']:.2f} % | {r['within_1mm_pct']:.2f} % "
            f"| {r['within_0.01mm_pct']:.2f} % | {r['within_1e-06mm_pct']:.2f} % "
            f"| {r['batch_us_per_target']:.1f} | {r['single_median_us']:.1f} | {r['single_p99_us']:.1f} |"
        )
    for r in report["rows"]:
        if "direct_single_median_us" in r:
            lines.append(
                f"| {r['links']} | exact via `snakeik.ik.Solver` | | | | | "
                f"| {r['direct_single_median_us']:.1f} | {r['direct_single_p99_us']:.1f} |"
            )
    a = report["anchor"]
    lines += [
        f"| {a['links']} | {a['method']}, published | | | {a['within_0.01mm']} % | "
        f"| | {a['ms_per_target'] * 1000:.0f} (per target) | |",
        "",
        "The last row is the published anchor (their Matlab code and machine), not a run of ours.",
        "",
        "Yardstick for the machine's load in this run: the 4-link exact solver (`paper-4link`, same "
        "kind of targets): batch "
        f"{report['load_reference']['batch_us_per_target']:.1f} us/target, single median "
        f"{report['load_reference']['single_median_us']:.1f} us, p99 "
        f"{report['load_reference']['single_p99_us']:.1f} us.",
        "",
    ]
    return "\n".join(lines)


def _hard_targets(robot: snakeik.Robot, n: int, seed: int) -> np.ndarray:
    """FK of random configurations, straight snakes, folded poses and points on the base axis (mm).

    The same mix as ``tests/test_exact_long.py`` (a quarter each of the last three).
    """
    from snakeik.ik.exact.long_model import long_model

    rng = np.random.default_rng(seed)
    k = n // 4
    q = rng.uniform(-math.pi, math.pi, (n - 3 * k, robot.n))
    straight = np.zeros((k, robot.n))
    straight[:, 0] = rng.uniform(-math.pi, math.pi, k)
    folded = rng.choice([-math.pi + 1e-9, math.pi - 1e-9, 0.0], size=(k, robot.n))
    folded += rng.normal(0.0, 1e-3, folded.shape) * (rng.random(folded.shape) < 0.5)
    p = snakeik.fk(robot, np.concatenate([q, straight, folded]))
    m = long_model(robot)
    axis = np.zeros((k, 3))
    axis[:, 2] = rng.uniform(-1.0, 1.0, k) * math.sqrt(m.reach1**2 - m.a1**2)
    return np.concatenate([p, axis])


def evidence(n_targets: int, seed: int) -> list[str]:
    """Accuracy, completeness, exact gaps, limits and tracking of ``solve_long`` (lines of Markdown)."""
    from snakeik.ik.exact.long import solve_long
    from snakeik.model.angles import wrap_angle

    out = ["# Exact IK of lead modules: evidence", "", f"`{' '.join(['python', *sys.argv])}`", ""]
    for links, name in (
        (6, "snake-3module"),
        (8, "snake-4module"),
        (10, "snake-5module"),
        (12, "snake-6module"),
    ):
        robot = snakeik.preset(name)
        p = _hard_targets(robot, n_targets, seed + links)
        res = solve_long(robot, p)
        err = np.linalg.norm(snakeik.fk(robot, res.q) - p, axis=-1)
        box = float(np.abs(p).max()) * 1.3
        u = np.random.default_rng(seed).uniform(-box, box, (n_targets, 3))
        ru = solve_long(robot, u)
        gap = ru.extras["workspace_gap_mm"]
        inside = gap <= 1e-6
        out.append(
            f"* {links} links: {int(res.success.sum())}/{p.shape[0]} FK / straight / folded / on-axis "
            f"targets within 1e-6 mm (worst {err.max():.2g} mm); uniform box: {int(inside.sum())} inside the "
            f"closed-form workspace, {int((ru.success & inside).sum())} reached, "
            f"{int((~ru.success & ~inside).sum())}/{int((~inside).sum())} outside flagged, "
            f"max |error - gap| {np.abs(ru.error_mm - gap)[~inside].max():.2g} mm"
        )
    for links, criteria in ((6, ("closest",)), (8, ("closest", "limits", "bending")), (12, ("closest",))):
        for half in (2.0, 1.0, 0.3):
            lim = np.tile([-half, half], (links, 1))
            robot = snakeik.Robot.from_modules(links // 2, limits=lim, name=f"limited-{links}")
            p = snakeik.fk(robot, np.random.default_rng(seed).uniform(-half, half, (2000, links)))
            for criterion in criteria:
                res = solve_long(robot, p, criterion=criterion)
                inside = bool(((res.q >= lim[:, 0] - 1e-12) & (res.q <= lim[:, 1] + 1e-12)).all())
                out.append(
                    f"* {links} links, limits +-{half:g} rad, 2,000 FK targets inside them (each has a "
                    f"solution inside the limits), {criterion}: {res.success.mean() * 100:.2f} % reached, "
                    f"q inside the limits: {inside}"
                )
    robot = snakeik.preset("snake-4module")
    ik = snakeik.ik.Solver(robot)  # one target per step, as a tracking loop calls it
    rng = np.random.default_rng(seed)
    jumps, big = [], 0
    for _ in range(6):
        ctrl = rng.uniform(-2.5, 2.5, (5, 8))
        s = np.linspace(0, 4, 600)
        path = np.stack([np.interp(s, np.arange(5), ctrl[:, j]) for j in range(8)], axis=-1)
        prev = path[0]
        for i, x in enumerate(snakeik.fk(robot, path)):
            r = ik(x, reference=prev)
            j = float(np.abs(wrap_angle(r.q - prev)).max())
            own = float(np.abs(path[i] - path[max(i - 1, 0)]).max())
            big += j > 10 * max(own, 1e-3)
            jumps.append(j)
            prev = r.q
    out.append(
        f"* tracking, 8 links, 6 smooth random joint paths x 600 steps, reference = previous answer: "
        f"{big} steps jump > 10x the path's own change; max jump {max(jumps):.3f} rad, "
        f"p99.9 {np.percentile(jumps, 99.9):.3f} rad"
    )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="300 targets, 50 single calls")
    ap.add_argument("--targets", type=int, default=None, help="targets per module (default 2000)")
    ap.add_argument("--calls", type=int, default=None, help="single calls per method (default 200)")
    ap.add_argument("--seed", type=int, default=2018)
    ap.add_argument("--methods", default=None, help="comma-separated subset of the methods (default all)")
    ap.add_argument(
        "--evidence",
        action="store_true",
        help="instead: accuracy, completeness, exact gaps, limits and tracking of the exact solver",
    )
    args = ap.parse_args(argv)
    if args.evidence:
        lines = evidence(args.targets or 20000, args.seed)
        print("\n".join(lines))
        OUT.mkdir(parents=True, exist_ok=True)
        atomic_write(OUT / "lead_modules_evidence.md", "\n".join(lines) + "\n")
        return 0
    n = args.targets or (300 if args.quick else 2000)
    calls = args.calls or (50 if args.quick else 200)
    only = None if args.methods is None else [m.strip() for m in args.methods.split(",") if m.strip()]
    report = measure(n, calls, args.seed, only)
    stem = "lead_modules_quick" if args.quick else "lead_modules"
    if only is not None:
        stem += "_" + "_".join(only)
    command = (
        "python benchmarks/bench_lead_modules.py" + " " + " ".join(argv if argv is not None else sys.argv[1:])
    )
    OUT.mkdir(parents=True, exist_ok=True)
    atomic_write(OUT / f"{stem}.json", json.dumps(report, indent=2) + "\n")
    atomic_write(OUT / f"{stem}.md", markdown(report, command.strip()))
    print(f"wrote {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
