"""Benchmark of the exact solver: complete paper workspaces in batch, hard cases, single-target latency.

Run from the repository root::

    python benchmarks/bench_exact.py            # full: all 194,481 targets of each workspace
    python benchmarks/bench_exact.py --quick    # 20,000-target subsamples, fewer timed calls
    python benchmarks/bench_exact.py --compare-src /path/to/old/src   # and the same on older code

Prints a table and writes ``benchmarks/results/exact.json`` and ``exact.md``
(``exact_quick.*`` with ``--quick``).  Timings are wall-clock on whatever machine
runs it; on a shared machine they are noisy, so the batch figure is the best of
``--repeat`` runs and latency percentiles come from many single calls.

``--compare-src PATH`` runs the same measurements on the package found at PATH (a
``src`` folder holding an older ``snakeik``: either layout, ``snakeik.paper.workspace``
or the older ``snakeik.workspace``) and on this checkout, each in its own worker
subprocess (``PYTHONPATH`` set to the one ``src``).  The two alternate case by case
(the order swapped every round, ``--rounds`` rounds), so that a change of the load
of a shared machine hits both alike; each figure is the best over the rounds, and
the report gives the ratios new / old of the same run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
import zlib
from pathlib import Path
from typing import Any

import numpy as np

import snakeik

try:
    from snakeik.paper.workspace import paper_workspace, subsample_indices
except ImportError:  # the layout before snakeik.paper (--compare-src on older code)
    from snakeik.workspace import paper_workspace, subsample_indices  # type: ignore[no-redef]

OUT = Path(__file__).resolve().parent / "results"
SRC = Path(__file__).resolve().parents[1] / "src"
TOL_MM = 1e-6

Report = dict[str, Any]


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
    snakeik.solve(robot, targets[:64], method="exact", **options)  # warm up (lazy imports, caches)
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


ROBOTS = ("paper-2link", "paper-4link")
HARD = ("random", "edge_of_reach", "near_singular")
LIMIT_CRITERIA = ("closest", "limits")


def case_names() -> list[str]:
    """Every measurement, in the order of the report: ``kind/...`` names run by :func:`run_case`."""
    names = []
    for robot in ROBOTS:
        names += [f"batch/{robot}"] + [f"hard/{robot}/{h}" for h in HARD] + [f"latency/{robot}"]
    names += ["latency_random/paper-4link", "latency_unreachable/paper-4link"]
    return names + [f"limits/{c}" for c in LIMIT_CRITERIA] + ["unreachable"]


#: The issue's unreachable single targets (#16 item 5), mm.
UNREACHABLE_TARGETS = [[300.0, 0.0, 0.0], [128.3, 0.0, 0.0], [0.0, 0.0, 140.0]]


def random_targets(robot, n: int) -> np.ndarray:
    """FK of ``n`` uniform random configurations (seeded): the single-call figure on random targets."""
    rng = np.random.default_rng(zlib.crc32(f"{robot.name}/latency_random".encode()))
    return snakeik.fk(robot, rng.uniform(-math.pi, math.pi, (n, robot.n)))


def unreachable_targets(robot, n: int) -> np.ndarray:
    """The issue's three unreachable targets, then random directions 1-2 reaches out (seeded)."""
    rng = np.random.default_rng(zlib.crc32(f"{robot.name}/latency_unreachable".encode()))
    far = rng.normal(size=(max(n - 3, 0), 3))
    far *= rng.uniform(robot.reach + 0.05, 2 * robot.reach, (len(far), 1)) / np.linalg.norm(
        far, axis=1, keepdims=True
    )
    return np.concatenate([np.array(UNREACHABLE_TARGETS), far])


def hard_configurations(robot, case: str, n: int) -> np.ndarray:
    """Joint configurations of a hard case: uniform random; edge of reach (straight snake, theta1
    free); a hair off singular.  Seeded by the case's name, so every run has the same ones."""
    rng = np.random.default_rng(zlib.crc32(f"{robot.name}/{case}".encode()))
    if case == "random":
        return rng.uniform(-math.pi, math.pi, (n, robot.n))
    if case == "edge_of_reach":
        edge = np.zeros((n // 10, robot.n))
        edge[:, 0] = rng.uniform(-math.pi, math.pi, n // 10)
        return edge
    special = rng.choice([0.0, math.pi / 2, -math.pi / 2, math.pi], (n // 10, robot.n))
    return special + rng.normal(0, 1e-9, special.shape)


def run_case(name: str, quick: bool, repeat: int, calls: int) -> dict:
    """One measurement of :func:`case_names` on the ``snakeik`` that is imported."""
    kind, _, rest = name.partition("/")
    if kind == "batch":
        robot = snakeik.preset(rest)
        _, targets = paper_workspace(robot)
        if quick:
            targets = targets[subsample_indices(len(targets), 20_000)]
        return batch_run(robot, targets, repeat)
    if kind == "hard":
        robot_name, _, case = rest.partition("/")
        robot = snakeik.preset(robot_name)
        q = hard_configurations(robot, case, 20_000 if quick else 100_000)
        return batch_run(robot, snakeik.fk(robot, q), 1)
    if kind == "latency":
        robot = snakeik.preset(rest)
        _, wt = paper_workspace(robot)
        return latency(robot, wt[subsample_indices(len(wt), calls, seed=7)])
    if kind == "latency_random":
        robot = snakeik.preset(rest)
        return latency(robot, random_targets(robot, calls))
    if kind == "latency_unreachable":
        robot = snakeik.preset(rest)
        out = latency(robot, unreachable_targets(robot, max(calls // 4, 3)))
        for k, t in enumerate(UNREACHABLE_TARGETS):  # each issue target alone, 200 calls
            ts = []
            for _ in range(200):
                t0 = time.perf_counter()
                snakeik.solve(robot, np.array(t))
                ts.append(time.perf_counter() - t0)
            out[f"target_{k}_median_us"] = float(np.median(ts) * 1e6)
        return out
    base = snakeik.preset("paper-4link")
    rng = np.random.default_rng(2017)
    if kind == "limits":
        # binding joint limits (+-1 rad on every joint): FK of configurations inside them
        limited = snakeik.Robot(
            a=base.a, alpha=base.alpha, limits=np.tile([-1.0, 1.0], (4, 1)), name="paper-4link+-1"
        )
        ql = rng.uniform(-1.0, 1.0, (2000, 4))
        return batch_run(limited, snakeik.fk(limited, ql), repeat, criterion=rest)
    # unreachable targets: flagged, finite, with a distance
    far = rng.normal(size=(2000, 3))
    far *= rng.uniform(base.reach + 1, 2 * base.reach, (2000, 1)) / np.linalg.norm(far, axis=1, keepdims=True)
    res = snakeik.solve(base, far)
    return {
        "targets": 2000,
        "flagged_unreachable": int(np.count_nonzero(res.status == 1)),
        "finite": bool(np.isfinite(res.q).all() and np.isfinite(res.error_mm).all()),
        "min_error_mm": float(res.error_mm.min()),
    }


def assemble(results: dict[str, dict], quick: bool, snakeik_src: str) -> Report:
    """The report of the results of every case (by :func:`case_names`)."""
    report: Report = {
        "machine": machine(),
        "snakeik": snakeik_src,
        "quick": quick,
        "tolerance_mm": TOL_MM,
        "batch": {},
        "hard_cases": {},
        "latency": {},
        "rows": [],
    }
    for name in case_names():
        r = results[name]
        kind, _, rest = name.partition("/")
        if kind == "batch":
            report["batch"][rest] = r
            report["rows"].append([f"{rest} workspace (batch)", r])
        elif kind == "hard":
            report["hard_cases"][rest] = r
            report["rows"].append([rest.replace("/", " "), r])
        elif kind == "latency":
            report["latency"][rest] = r
        elif kind == "latency_random":
            report["latency"][f"{rest} random FK targets"] = r
        elif kind == "latency_unreachable":
            report["latency"][f"{rest} unreachable targets"] = r
        elif kind == "limits":
            report["hard_cases"][f"paper-4link limits +-1/{rest}"] = r
            report["rows"].append([f"paper-4link limits +-1 ({rest})", r])
        else:
            report["unreachable"] = r
    return report


def measure(quick: bool, repeat: int, calls: int) -> Report:
    """Every measurement of this benchmark on the ``snakeik`` that is imported."""
    results = {name: run_case(name, quick, repeat, calls) for name in case_names()}
    return assemble(results, quick, _snakeik_src())


def _snakeik_src() -> str:
    return str(Path(snakeik.__file__).resolve().parents[1])


# ----------------------------------------------------------------------------- --compare-src
def worker(quick: bool, repeat: int, calls: int) -> None:
    """Serve :func:`run_case`: a case name per line on stdin, its result as a JSON line on stdout."""
    print(json.dumps({"snakeik": _snakeik_src()}), flush=True)
    for line in sys.stdin:
        print(json.dumps(run_case(line.strip(), quick, repeat, calls)), flush=True)


class Worker:
    """A subprocess running :func:`worker` with ``snakeik`` imported from ``src``."""

    def __init__(self, src: Path, args: argparse.Namespace) -> None:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--repeat", str(args.repeat)]
        cmd += ["--calls", str(args.calls)] + (["--quick"] if args.quick else [])
        env = dict(os.environ, PYTHONPATH=str(src))
        self.proc = subprocess.Popen(
            cmd, env=env, cwd="/", stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        self.src = self._read()["snakeik"]

    def _read(self) -> dict:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"benchmark worker for {self.proc.args} exited ({self.proc.wait()})")
        return json.loads(line)

    def run(self, case: str) -> dict:
        assert self.proc.stdin is not None
        self.proc.stdin.write(case + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait()


def _best(a: dict | None, b: dict) -> dict:
    """The faster of two results of one case (timing fields only differ)."""
    if a is None:
        return b
    if "seconds" in b:
        return a if a["seconds"] <= b["seconds"] else b
    if "best_of_passes" in b:
        return a if a["best_of_passes"]["median_us"] <= b["best_of_passes"]["median_us"] else b
    return a


def compare_run(args: argparse.Namespace) -> Report:
    """Each case on this checkout and on ``--compare-src``, alternating case by case (the order
    swapped every round), ``--rounds`` times; the best result of each side per case."""
    new, old = Worker(SRC, args), Worker(args.compare_src.resolve(), args)
    best: dict[str, dict[str, dict | None]] = {"new": {}, "old": {}}
    try:
        for k in range(args.rounds):
            for case in case_names():
                for side, w in (("new", new), ("old", old)) if k % 2 == 0 else (("old", old), ("new", new)):
                    best[side][case] = _best(best[side].get(case), w.run(case))
    finally:
        new.close()
        old.close()
    report = assemble({c: r for c, r in best["new"].items() if r is not None}, args.quick, new.src)
    previous = assemble({c: r for c, r in best["old"].items() if r is not None}, args.quick, old.src)
    report["compare"] = compare(report, previous, args.rounds)
    report["old"] = previous
    return report


def _row(report: Report, label: str) -> dict:
    return next(r for lab, r in report["rows"] if lab == label)


def compare(new: Report, old: Report, rounds: int) -> dict:
    """Ratios new / old of every time (below 1: the new code is faster)."""
    ratios = {label: r["seconds"] / _row(old, label)["seconds"] for label, r in new["rows"]}
    for name, lat in new["latency"].items():
        o = old["latency"][name]
        ratios[f"{name} single median"] = lat["median_us"] / o["median_us"]
        ratios[f"{name} single best-of-passes median"] = (
            lat["best_of_passes"]["median_us"] / o["best_of_passes"]["median_us"]
        )
    return {"old_src": old["snakeik"], "new_src": new["snakeik"], "rounds": rounds, "ratios": ratios}


# ----------------------------------------------------------------------------- output
def print_report(report: Report) -> None:
    print(f"exact solver benchmark ({'quick' if report['quick'] else 'full'}); machine: {report['machine']}")
    print(f"{'case':<34} {'targets':>8} {'seconds':>8} {'targets/s':>10} {'reached':>9} {'max err mm':>11}")
    for label, r in report["rows"]:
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
    if "compare" in report:
        c = report["compare"]
        print(f"ratios new / old (best of {c['rounds']} alternating rounds; old = {c['old_src']}):")
        for label, v in c["ratios"].items():
            print(f"  {label:<50} {v:6.3f}")


def markdown(report: Report, command: str) -> str:
    m = report["machine"]
    md = [
        f"# Exact solver benchmark ({'quick' if report['quick'] else 'full'})",
        "",
        f"Command: `{command}`  ",
        f"Machine: {m['platform']}, {m['cpus']} CPUs, Python {m['python']}, numpy {m['numpy']}, load "
        f"average at start {m['load_average_at_start']} (shared machine: timings are noisy).",
        "",
        "| case | targets | seconds | targets/s | reached <= 1e-6 mm | max error (mm) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for label, r in report["rows"]:
        md.append(
            f"| {label} | {r['targets']} | {r['seconds']:.3f} | {r['targets_per_s']:.0f} | "
            f"{r['reached_1e-6mm']} ({r['reached_fraction'] * 100:.3f}%) | {r['max_error_mm']:.2e} |"
        )
    md += [
        "",
        "Single target via `snakeik.solve` (workspace targets, default options; every call, and each "
        "target's fastest of the passes):",
        "",
        "| robot | calls | median (us) | p90 (us) | p99 (us) | best-of-passes median (us) "
        "| best-of-passes p99 (us) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, lat in report["latency"].items():
        b = lat["best_of_passes"]
        md.append(
            f"| {name} | {lat['calls']} | {lat['median_us']:.1f} | {lat['p90_us']:.1f} | "
            f"{lat['p99_us']:.1f} | {b['median_us']:.1f} | {b['p99_us']:.1f} |"
        )
    for name, lat in report["latency"].items():
        if "target_0_median_us" in lat:
            each = ", ".join(
                f"{t} {lat[f'target_{k}_median_us']:.1f} us" for k, t in enumerate(UNREACHABLE_TARGETS)
            )
            md += ["", f"{name}, each issue target alone (200 calls, median): {each}."]
    u = report["unreachable"]
    md += [
        "",
        f"Unreachable 4-link targets (|p| > reach): {u['flagged_unreachable']}/{u['targets']} flagged "
        f"`Status.UNREACHABLE`, all finite: {u['finite']}.",
        "",
    ]
    if "compare" in report:
        c = report["compare"]
        md += [
            f"Against the code at `{c['old_src']}`, measured in the same run: each side in its own "
            f"worker subprocess, the two alternating case by case, {c['rounds']} rounds, best of the "
            "rounds; ratio new / old (below 1: faster now).  The hard cases are single batch calls "
            "of 10,000-100,000 targets (tens of ms): their ratios vary by about +-10 % between runs "
            "on a shared machine.",
            "",
            "| figure | new / old |",
            "|---|---:|",
        ]
        md += [f"| {label} | {v:.3f} |" for label, v in c["ratios"].items()]
        md.append("")
    return "\n".join(md)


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
    ap.add_argument("--compare-src", type=Path, help="also measure the snakeik package in this src folder")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds with --compare-src (default 3)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # see worker()
    args = ap.parse_args(argv)
    args.calls = args.calls or (500 if args.quick else 2000)
    if args.worker:
        worker(args.quick, args.repeat, args.calls)
        return 0
    command = "python benchmarks/bench_exact.py" + (" --quick" if args.quick else "")
    if args.compare_src is None:
        report = measure(args.quick, args.repeat, args.calls)
    else:
        command += f" --compare-src {args.compare_src}"
        report = compare_run(args)
    print_report(report)
    OUT.mkdir(parents=True, exist_ok=True)
    stem = "exact_quick" if args.quick else "exact"
    (OUT / f"{stem}.json").write_text(json.dumps(report, indent=2) + "\n")
    (OUT / f"{stem}.md").write_text(markdown(report, command))
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
