"""Sweep throughput: designs per second serially, on 1 and on 2 local Dask workers, in one run.

1. Throughput.  One sweep of ``--designs`` lead-module designs (4-link modules: connecting
   x proper link lengths x tube radii; 500 by default) over a seeded ``--targets``-point task
   region around the Fig. 9 organs, with every metric on (exact reach, clearance from the
   organs, dexterity, manipulability, static torque).  It runs serially in this process, then
   on a ``LocalCluster`` of 1 and of 2 worker processes (127.0.0.1, one thread each), each into
   a fresh result directory; the cluster is started before the clock starts (its start-up is
   reported apart).  Tasks are sized by :func:`snakeik.sweep.execute.run_sweep` (about 1 s).
   The three result sets are checked equal (timing columns aside).
2. Per-task overhead.  ``--tiny`` designs of one target each with only the reach metric and
   one design per task, on 1 worker: (wall - serial wall) / tasks is what Dask adds per task
   (submission, scheduling, transfer of arguments and rows, the client-side write).

Writes ``benchmarks/results/sweep.json`` and ``sweep.md``.

Usage::

    .venv/bin/python benchmarks/bench_sweep.py                       # 500 designs x 60 targets
    .venv/bin/python benchmarks/bench_sweep.py --designs 120 --targets 40 --tiny 50   # quick
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

import snakeik
from snakeik.sweep.evaluate import TIMING_COLUMNS
from snakeik.sweep.execute import LOCAL_WORKER_CONFIG, run_sweep
from snakeik.sweep.spec import parse_spec
from snakeik.sweep.store import results_as_rows

OUT = Path(__file__).resolve().parent / "results"


def throughput_spec(designs: int, targets: int) -> dict:
    radii = [2.0, 3.0, 4.0, 5.0, 6.0]
    side = max(2, math.ceil(math.sqrt(designs / len(radii))))
    return {
        "name": "bench",
        "seed": 1,
        "scenes": ["paper_fig9"],
        "design": {
            "connecting_mm": {"start": 5.0, "stop": 20.0, "num": side},
            "proper_mm": {"start": 40.0, "stop": 66.0, "num": side},
            "link_radius_mm": radii,
            "sample": designs,
        },
        "targets": {
            "type": "sphere",
            "center": [30.0, 25.0, 45.0],
            "radius": 35.0,
            "shape": [9, 9, 9],
            "subsample": targets,
        },
        "metrics": {"clearance_mm": 2.0, "clearance_samples": 4, "dexterity_rad": 0.5, "torque": True},
    }


def tiny_spec(designs: int) -> dict:
    return {
        "name": "tiny",
        "design": {"proper_mm": {"start": 40.0, "stop": 66.0, "num": designs}},
        "targets": {"type": "points", "points": [[60.0, 10.0, 20.0]]},
        "metrics": {"manipulability": False},
        "execution": {"designs_per_task": 1, "flush_seconds": 1.0},
    }


def _values(path: Path) -> list[dict]:
    rows = []
    for r in results_as_rows(path):
        rows.append({k: repr(v) for k, v in r.items() if k not in TIMING_COLUMNS})
    return rows


def run_modes(spec_dict: dict, tmp: Path, modes: list[int], repeat: int = 1) -> dict:
    """Each mode ``repeat`` times, interleaved (rounds of serial, 1, 2 workers); the fastest run is kept."""
    spec = parse_spec(spec_dict, source=spec_dict["name"])
    out: dict = {"designs": len(spec.designs()), "targets": len(spec.targets.targets()), "modes": {}}
    reference: list[dict] | None = None
    for _ in range(repeat):
        for workers in modes:
            entry, values = run_mode(spec_dict, tmp, workers)
            if reference is None:
                reference = values
            entry["same_rows_as_serial"] = values == reference
            best = out["modes"].get(str(workers))
            walls = [*(best["walls_s"] if best else []), entry["wall_s"]]
            if best is None or entry["wall_s"] < best["wall_s"]:
                best = entry
            best["walls_s"] = walls
            best["same_rows_as_serial"] = best["same_rows_as_serial"] and entry["same_rows_as_serial"]
            out["modes"][str(workers)] = best
            print(f"  {spec_dict['name']}: workers={workers}: {entry}")
    return out


def run_mode(spec_dict: dict, tmp: Path, workers: int) -> tuple[dict, list[dict]]:
    """One sweep into a fresh directory: serially (0) or on a fresh LocalCluster of ``workers``."""
    import dask
    from dask.distributed import Client, LocalCluster

    dest = tmp / f"{spec_dict['name']}-{workers}"
    shutil.rmtree(dest, ignore_errors=True)
    entry: dict = {"load_average_before": os.getloadavg()[0]}
    if workers == 0:
        t = time.perf_counter()
        run = run_sweep(parse_spec(spec_dict), dest, workers=0)
        entry["wall_s"] = time.perf_counter() - t
    else:
        t = time.perf_counter()
        with dask.config.set(LOCAL_WORKER_CONFIG):  # the workers run_sweep's own LocalCluster starts
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                host="127.0.0.1",
                dashboard_address=None,
                scheduler_port=0,
            )
        client = Client(cluster)
        client.wait_for_workers(workers)
        entry["cluster_start_s"] = time.perf_counter() - t
        try:
            t = time.perf_counter()
            run = run_sweep(parse_spec(spec_dict), dest, client=client)
            entry["wall_s"] = time.perf_counter() - t
        finally:
            client.close()
            cluster.close()
    entry.update(
        designs_per_s=run.evaluated / entry["wall_s"],
        tasks=run.tasks,
        designs_per_task=run.designs_per_task,
        evaluated=run.evaluated,
        duplicates=run.duplicates,
    )
    # time spent inside the tasks' metric code (summed over rows; shared parts counted per row,
    # the same way in every mode): more than serially means the workers got less CPU
    entry["task_compute_s"] = sum(r["eval_s"] for r in results_as_rows(dest))
    entry["load_average_after"] = os.getloadavg()[0]
    return entry, _values(dest)


def write_md(res: dict) -> str:
    t, tiny = res["throughput"], res["overhead"]
    s = t["modes"]
    lines = [
        "# Sweep throughput (benchmarks/bench_sweep.py)",
        "",
        f"Machine: {res['machine']}. **{res['note']}**",
        "",
        f"{t['designs']} designs (4-link lead modules) x {t['targets']} targets, every metric on "
        "(exact reach, clearance >= 2 mm from the Fig. 9 organs with 4 theta1 samples, dexterity, "
        "manipulability, static torque). Cluster start-up is not in the wall time (reported apart). "
        "Task compute s: time inside the metric code summed over rows; above the serial figure, the "
        "workers got less CPU than the serial run (other processes on the 2 cores).",
        "",
        f"Each mode run {res['repeat']} time(s), interleaved; the fastest shown, all walls last.",
        "",
        "| run | wall s | designs/s | vs serial | tasks | designs/task | cluster start s | task compute s "
        "| load avg before/after | same rows | walls s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    base = s["0"]["wall_s"]
    for k, name in (("0", "serial (this process)"), ("1", "1 local worker"), ("2", "2 local workers")):
        if k not in s:
            continue
        e = s[k]
        lines.append(
            f"| {name} | {e['wall_s']:.1f} | {e['designs_per_s']:.2f} | {base / e['wall_s']:.2f}x "
            f"| {e['tasks']} | {e['designs_per_task']} | {e.get('cluster_start_s', 0):.1f} "
            f"| {e['task_compute_s']:.1f} | {e['load_average_before']:.1f} / {e['load_average_after']:.1f} "
            f"| {e['same_rows_as_serial']} | {', '.join(f'{w:.1f}' for w in e['walls_s'])} |"
        )
    o = tiny["modes"]
    per_task = (o["1"]["wall_s"] - o["0"]["wall_s"]) / max(o["1"]["tasks"] - 1, 1)
    lines += [
        "",
        f"Per-task overhead: {tiny['designs']} one-target designs, one design per task, 1 worker: "
        f"{o['1']['wall_s']:.2f} s vs {o['0']['wall_s']:.2f} s serially, "
        f"**{1e3 * per_task:.1f} ms per task** added by Dask and the client-side writer.",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--designs", type=int, default=500)
    ap.add_argument("--targets", type=int, default=60)
    ap.add_argument("--tiny", type=int, default=200, help="one-target designs of the overhead run")
    ap.add_argument(
        "--repeat", type=int, default=1, help="rounds of (serial, 1, 2 workers); the fastest kept"
    )
    args = ap.parse_args()
    OUT.mkdir(exist_ok=True)
    res: dict = {
        "machine": f"{platform.node()} {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, snakeik {snakeik.__version__}",
        "note": "2-core shared host, noisy (7 helpers were running concurrently)",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "load_average": os.getloadavg(),
        "repeat": args.repeat,
    }
    with tempfile.TemporaryDirectory() as tmp:
        print("throughput:")
        spec = throughput_spec(args.designs, args.targets)
        res["throughput"] = run_modes(spec, Path(tmp), [0, 1, 2], args.repeat)
        print("per-task overhead:")
        res["overhead"] = run_modes(tiny_spec(args.tiny), Path(tmp), [0, 1], args.repeat)
    res["load_average_after"] = os.getloadavg()
    (OUT / "sweep.json").write_text(json.dumps(res, indent=2) + "\n")
    md = write_md(res)
    (OUT / "sweep.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
