"""Benchmark of the digital twin: one settle, the full Fig. 10 experiment, gravity torques in batch.

Run from the repository root::

    python benchmarks/bench_twin.py            # the full Fig. 10 experiment: 200 trials x 4 postures
    python benchmarks/bench_twin.py --quick    # 20 trials

Prints a table and writes ``benchmarks/results/twin.json`` and ``twin.md`` (``twin_quick.*``
with ``--quick``).  Wall-clock and CPU (process) time are both reported: on a shared machine
the wall time depends on the load, the CPU time much less.  Headless: the experiment needs no
GPU and no display (the figure is not drawn here).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

import snakeik
from snakeik.dynamics import gravity_torques, inverse_dynamics
from snakeik.paper.experiments.fig10 import fig10_experiment
from snakeik.sim.twin import Twin

OUT = Path(__file__).resolve().parent / "results"


def machine() -> dict:
    import mujoco

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "cpus": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "load_average_at_start": [round(v, 2) for v in os.getloadavg()],
    }


def timed(fn, repeat: int = 1) -> tuple[float, float, object]:
    best_wall, best_cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        best_wall = min(best_wall, time.perf_counter() - w)
        best_cpu = min(best_cpu, time.process_time() - c)
    return best_wall, best_cpu, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 trials instead of 200")
    args = ap.parse_args(argv)
    trials = 20 if args.quick else 200
    robot = snakeik.preset("paper-4link")
    rows = []
    w, c, twin = timed(lambda: Twin(robot))
    rows.append(("build the twin (MJCF export + MjSpec edits + compile)", w, c, ""))
    q = np.array([0.3, -0.5, 0.8, 0.2])
    w, c, res = timed(
        lambda: twin.settle(q, q_start=q + 0.005, backlash_phase=[0.3, -0.5, 0.1, 0.9], duration_s=0.8), 5
    )
    rows.append(
        ("one settle, 0.8 s simulated (800 control steps)", w, c, f"end speed {res.speed_rad_s:.1e} rad/s")
    )
    w, c, exp = timed(lambda: fig10_experiment(trials=trials, seed=0, show_progress=False))
    b = exp.budget
    rows.append((f"Fig. 10 experiment, {trials} trials x 4 postures", w, c, f"{4 * trials} settles"))
    qs = np.random.default_rng(0).uniform(-3, 3, (194_481, 4))
    w, c, _ = timed(lambda: gravity_torques(robot, qs), 3)
    rows.append(
        ("gravity_torques, 194,481 configurations (numpy)", w, c, f"{w / qs.shape[0] * 1e9:.0f} ns each")
    )
    w, c, _ = timed(lambda: inverse_dynamics(robot, qs, qs, qs), 3)
    rows.append(("inverse_dynamics, 194,481 states (numpy)", w, c, f"{w / qs.shape[0] * 1e9:.0f} ns each"))
    report = {
        "machine": machine(),
        "trials": trials,
        "rows": [{"what": r[0], "wall_s": r[1], "cpu_s": r[2], "note": r[3]} for r in rows],
        "fig10_offset_mean_mm": [float(np.linalg.norm(b.offset[i], axis=-1).mean()) for i in range(4)],
    }
    lines = [
        f"# Digital twin benchmark ({'quick' if args.quick else 'full'})",
        "",
        f"Machine: {report['machine']}",
        "",
        "| what | wall (s) | CPU (s) | note |",
        "|---|---|---|---|",
        *[f"| {r[0]} | {r[1]:.3f} | {r[2]:.3f} | {r[3]} |" for r in rows],
        "",
    ]
    text = "\n".join(lines)
    print(text)
    OUT.mkdir(exist_ok=True)
    stem = "twin_quick" if args.quick else "twin"
    (OUT / f"{stem}.json").write_text(json.dumps(report, indent=2) + "\n")
    (OUT / f"{stem}.md").write_text(text)
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
