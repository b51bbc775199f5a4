"""Planning benchmark: snakeik's batched planner against OMPL RRTConnect on seeded random queries.

Run from the repository root::

    python benchmarks/bench_plan.py            # 200 queries: 100 random 4-link scenes + 100 Fig. 9 scenes
    python benchmarks/bench_plan.py --quick    # 20 + 20

Queries (:mod:`snakeik.motion.queries`, seed ``--seed``):

* ``4-link``: 2-4 organs (radius 4-10 mm) on and around the links of paper-4link; in half of
  them one organ sits on a link of the posture half-way between start and goal (the straight
  joint-space motion is then usually blocked); start and goal configurations in
  [-2, 2] rad with >= 1 mm clearance;
* ``fig9``: the Fig. 9 scene's organs A, B, C (``src/snakeik/data/scenes/paper_fig9.toml``)
  plus 0-2 jittered extra organs; start = the exact solver's clearance-criterion posture at one
  path point, goal = a *tip* near another path point (resolved by the self-motion posture of most
  clearance, the same for both planners).

Both planners run on every query in the same process, with the same time budget
(``--timeout``), the same validity checker (capsule clearance >= 0.25 mm = the blend
tolerance, link radius 3 mm), the same shortcutting and the same time parametrisation
(toppra, default actuator limits).  Planning time is the search alone (goal resolution
is reported apart).  Writes ``benchmarks/results/plan.json`` and ``plan.md``.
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

import snakeik
from snakeik.motion.planning import PLANNERS, plan
from snakeik.motion.queries import Query, fig9_query, random_query
from snakeik.safety.scene import load_scene

OUT = Path(__file__).resolve().parent / "results"


def machine() -> dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    import ompl  # type: ignore[import-untyped]
    import toppra  # type: ignore[import-untyped]

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "ompl": getattr(ompl, "__version__", "2.x (PyPI)"),
        "toppra": getattr(toppra, "__version__", "0.6"),
        "cpus": os.cpu_count(),
        "load_average_at_start": [round(v, 2) for v in load],
        "note": "2-core shared host, noisy (other jobs may run: compare planners of one run)",
    }


def queries(n_each: int, seed: int) -> list[Query]:
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(seed)
    out = [random_query(robot, rng) for _ in range(n_each)]
    scene = load_scene("paper_fig9")
    pts = scene.path.dense()
    out += [fig9_query(robot, scene.obstacles, pts, rng) for _ in range(n_each)]
    return out


def run_one(q: Query, planner: str, timeout: float, seed: int) -> dict[str, Any]:
    t0 = time.perf_counter()
    res = plan(
        q.robot,
        q.start,
        q.goal,
        q.obstacles,
        link_radius=q.link_radius,
        planner=planner,
        timeout_s=timeout,
        seed=seed,
    )
    wall = time.perf_counter() - t0
    traj = res.trajectory
    return {
        "success": res.success,
        "message": res.message,
        "planning_ms": res.planning_time_s * 1e3,
        "resolve_ms": res.resolve_time_s * 1e3,
        "shortcut_ms": res.shortcut_time_s * 1e3,
        "wall_ms": wall * 1e3,
        "path_min_clearance_mm": res.min_clearance_mm if res.success else None,
        "traj_min_clearance_mm": traj.min_clearance_mm if traj is not None else None,
        "path_length_rad": res.path_length_rad if res.success else None,
        "raw_waypoints": len(res.raw_path),
        "duration_s": traj.duration if traj is not None else None,
        "max_path_deviation_mm": traj.max_path_deviation_mm if traj is not None else None,
    }


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in rows if r["success"]]
    t = np.array([r["planning_ms"] for r in rows])

    def med(key: str) -> float | None:
        v = [r[key] for r in ok if r[key] is not None]
        return float(np.median(v)) if v else None

    def low(key: str) -> float | None:
        v = [r[key] for r in ok if r[key] is not None]
        return float(np.min(v)) if v else None

    return {
        "queries": len(rows),
        "success_rate": len(ok) / len(rows) if rows else math.nan,
        "planning_ms_median": float(np.median(t)),
        "planning_ms_p95": float(np.percentile(t, 95)),
        "planning_ms_median_solved": float(np.median([r["planning_ms"] for r in ok])) if ok else None,
        "min_clearance_mm_min": low("traj_min_clearance_mm"),
        "min_clearance_mm_median": med("traj_min_clearance_mm"),
        "path_length_rad_median": med("path_length_rad"),
        "duration_s_median": med("duration_s"),
        "max_path_deviation_mm": max((r["max_path_deviation_mm"] or 0.0) for r in ok) if ok else None,
        "resolve_ms_median": float(np.median([r["resolve_ms"] for r in rows])),
        # plan() end to end: resolve, search, certify, shortcut, time-parametrise (wall, solved queries)
        "end_to_end_ms_median": float(np.median([r["wall_ms"] for r in ok])) if ok else None,
        "end_to_end_ms_p95": float(np.percentile([r["wall_ms"] for r in ok], 95)) if ok else None,
        "stages": {
            m: sum(1 for r in rows if r["message"] == m) for m in sorted({r["message"] for r in rows})
        },
    }


def markdown(rep: dict[str, Any]) -> str:
    m = rep["machine"]
    lines = [
        "# Planning benchmark (`python benchmarks/bench_plan.py`)",
        "",
        f"Machine: {m['note']}; {m['platform']}, Python {m['python']}, load average at start "
        f"{m['load_average_at_start']}.  {rep['n_queries']} queries (seed {rep['seed']}), time budget "
        f"{rep['timeout_s']} s per query and planner.",
        "",
        "| scenes | planner | success | planning ms median / p95 | "
        "plan + shortcut + timing ms median / p95 | min clearance mm (min / median) | "
        "joint path length rad (median) | trajectory s (median) | max tip deviation mm |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def f(v: float | None, d: int = 3) -> str:
        return "-" if v is None else f"{v:.{d}f}"

    for fam, per in rep["summary"].items():
        for planner, s in per.items():
            lines.append(
                f"| {fam} | {planner} | {s['success_rate'] * 100:.1f} % | {s['planning_ms_median']:.2f} / "
                f"{s['planning_ms_p95']:.1f} | "
                f"{f(s['end_to_end_ms_median'], 2)} / {f(s['end_to_end_ms_p95'], 1)} | "
                f"{f(s['min_clearance_mm_min'])} / "
                f"{f(s['min_clearance_mm_median'], 2)} | "
                f"{f(s['path_length_rad_median'], 2)} | {f(s['duration_s_median'], 2)} | "
                f"{f(s['max_path_deviation_mm'])} |"
            )
    lines += [
        "",
        "End to end = one `snakeik.motion.planning.plan` call with its defaults: tip/configuration ends "
        "resolved, the search, certification, shortcutting and time parametrisation (TOPP-RA in the compiled "
        "core, 1 kHz samples, every sample checked), wall time of the solved queries.",
    ]
    for fam, per in rep["summary"].items():
        a, b = per["snakeik"]["end_to_end_ms_median"], per["ompl-rrtconnect"]["end_to_end_ms_median"]
        if a and b:
            lines.append(
                f"- {fam}: snakeik {a:.2f} ms median, OMPL RRTConnect {b:.1f} ms: {b / a:.0f}x "
                "(issue #23's goals: <= 5 ms median, >= 30x OMPL)"
            )
    lines += ["", "Stages that found the snakeik paths: "]
    for fam, per in rep["summary"].items():
        lines.append(f"- {fam}: {per['snakeik']['stages']}")
    sub = rep.get("snakeik_4link_by_subset")
    if sub:
        lines += [
            "",
            "snakeik planning time on the 4-link scenes by subset: "
            + "; ".join(
                f"{k}: median {v['median']:.2f} ms, p95 {v['p95']:.1f} ms ({v['n']} queries)"
                for k, v in sub.items()
            ),
        ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 + 20 queries instead of 100 + 100")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--timeout", type=float, default=1.0, help="search budget per query and planner, s")
    args = ap.parse_args(argv)
    n_each = 20 if args.quick else 100
    qs = queries(n_each, args.seed)
    rows: dict[str, dict[str, list[dict[str, Any]]]] = {
        "4-link": {p: [] for p in PLANNERS},
        "fig9": {p: [] for p in PLANNERS},
    }
    labels = []
    t_start = time.perf_counter()
    plan(qs[0].robot, qs[0].start, qs[0].goal, qs[0].obstacles, timed=False)  # warm-up (imports)
    for i, q in enumerate(qs):
        fam = "fig9" if q.label == "fig9" else "4-link"
        labels.append(q.label)
        for planner in PLANNERS:
            rows[fam][planner].append(run_one(q, planner, args.timeout, seed=i))
        if (i + 1) % 20 == 0:
            print(f"{i + 1}/{len(qs)} queries ({time.perf_counter() - t_start:.0f} s)", flush=True)
    summary = {fam: {p: summarise(r) for p, r in per.items()} for fam, per in rows.items()}
    sn = rows["4-link"]["snakeik"]
    sub: dict[str, Any] = {}
    for name in ("random", "random-blocked"):
        t = [r["planning_ms"] for r, lab in zip(sn, labels[:n_each], strict=True) if lab == name]
        if t:
            sub[name] = {"n": len(t), "median": float(np.median(t)), "p95": float(np.percentile(t, 95))}
    rep = {
        "machine": machine(),
        "seed": args.seed,
        "n_queries": len(qs),
        "timeout_s": args.timeout,
        "summary": summary,
        "snakeik_4link_by_subset": sub,
        "rows": rows,
    }
    stem = "plan_quick" if args.quick else "plan"
    OUT.mkdir(exist_ok=True)
    (OUT / f"{stem}.json").write_text(json.dumps(rep, indent=2) + "\n")
    md = markdown(rep)
    (OUT / f"{stem}.md").write_text(md)
    print(md)
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
