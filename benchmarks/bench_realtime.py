"""Real-time benchmark of the 1 kHz teleoperation loop: C++ and Python, the other core idle and busy.

Run from the repository root::

    python benchmarks/bench_realtime.py            # 60 s per run, 8 runs (about 9 minutes)
    python benchmarks/bench_realtime.py --quick    # 5 s per run

Each run is one process that paces a read -> update -> write loop at 1 kHz against absolute deadlines:
the C++ loop (``cpp/bench/teleop_rt.cpp``, ``snakeik::Teleop``, built here with
``-DSNAKEIK_BUILD_BENCH=ON`` into ``build/bench``; ``steady_clock`` + ``sleep_until``) or the Python loop
(``snakeik.motion.Teleop.step``; ``time.sleep`` to the deadline).  Streams: ``smooth`` (a 20 mm circle at
20 mm/s around a reachable tip) and ``mixed`` (``bench_teleop.make_stream``: smooth motion, re-clutching
jumps, excursions beyond reach).  The other core is idle, or ``busy`` (a process spinning on it).  The loop
is pinned to CPU 0 and the spinner to CPU 1 where ``os.sched_setaffinity`` allows, and the loop asks for
``SCHED_FIFO`` priority 50 (the report says whether it got it).  Per tick: the update's CPU time
(``CLOCK_THREAD_CPUTIME_ID`` / ``time.thread_time_ns``) and wall time, and whether the tick ended after
its 1 ms deadline (a miss).  The paper's 4-link module, default limits (0.838 rad/s, 40 rad/s^2).
Writes ``benchmarks/results/realtime.json`` and ``realtime.md`` (``realtime_quick.*`` with ``--quick``).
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
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = Path(__file__).resolve().parent / "results"
RATE = 1000.0
PERIOD_NS = 1_000_000


def _pin_and_prioritise(cpu: int) -> str:
    """Pin this process to ``cpu`` and ask for SCHED_FIFO 50; returns what was granted."""
    got = []
    try:
        os.sched_setaffinity(0, {cpu})
        got.append(f"pinned to CPU {cpu}")
    except (AttributeError, OSError) as exc:
        got.append(f"not pinned ({exc.__class__.__name__})")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
        got.append("SCHED_FIFO 50")
    except (AttributeError, OSError) as exc:
        got.append(f"SCHED_FIFO refused ({exc.__class__.__name__})")
    return ", ".join(got)


def streams(seconds: float, seed: int) -> dict[str, np.ndarray]:
    """The two target streams (N, 3) mm at RATE Hz."""
    import snakeik

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_teleop import make_stream

    robot = snakeik.preset("paper-4link")
    n = int(seconds * RATE)
    t = np.arange(n) / RATE
    centre = np.asarray(snakeik.fk(robot, np.array([0.3, -0.4, 0.5, 0.6])))
    smooth = centre + 20.0 * np.stack([np.cos(t) - 1.0, np.sin(t), 0.0 * t], axis=1)
    return {
        "smooth": np.ascontiguousarray(smooth),
        "mixed": np.ascontiguousarray(make_stream(robot, seconds, seed)),
    }


def python_worker(stream_file: str, out_file: str) -> int:
    """The Python loop (run in its own process): per tick CPU ns, wall ns, lateness ns."""
    granted = _pin_and_prioritise(0)
    import snakeik
    from snakeik.motion.teleop import Teleop

    targets = np.fromfile(stream_file, dtype=np.float64).reshape(-1, 3)
    rows = [np.ascontiguousarray(r) for r in targets]
    tele = Teleop(snakeik.preset("paper-4link"), rate=RATE)
    out = np.empty((len(rows), 3))
    pc, tt = time.perf_counter_ns, time.thread_time_ns
    deadline = pc() + PERIOD_NS
    for k, p in enumerate(rows):
        w0, c0 = pc(), tt()
        tele.step(p)
        c1, w1 = tt(), pc()
        out[k] = (c1 - c0, w1 - w0, w1 - deadline)
        rest = deadline - pc()
        if rest > 0:
            time.sleep(rest / 1e9)
        deadline += PERIOD_NS
    out.tofile(out_file)
    print(granted)
    return 0


def build_cpp() -> Path:
    """Build cpp/bench/teleop_rt (Release) into build/bench; returns the program."""
    folder = ROOT / "build" / "bench"
    subprocess.run(
        [
            "cmake",
            "-S",
            str(ROOT / "cpp"),
            "-B",
            str(folder),
            "-DCMAKE_BUILD_TYPE=Release",
            "-DSNAKEIK_BUILD_BENCH=ON",
            "-DSNAKEIK_BUILD_TESTS=OFF",
            "-DSNAKEIK_BUILD_EXAMPLES=OFF",
            "-DSNAKEIK_INSTALL=OFF",
        ],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    subprocess.run(
        ["cmake", "--build", str(folder), "--target", "teleop_rt", "-j2"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return folder / "teleop_rt"


def run_one(side: str, stream: np.ndarray, busy: bool, program: Path, tmp: Path) -> dict[str, Any]:
    stream_file, out_file = tmp / "stream.f64", tmp / "out.f64"
    stream.astype(np.float64).tofile(stream_file)
    spinner = None
    if busy:
        spinner = subprocess.Popen(
            [
                sys.executable,
                "-c",
                "import os\ntry: os.sched_setaffinity(0, {1})\nexcept OSError: pass\nwhile True: pass",
            ]
        )
        time.sleep(0.3)
    try:
        if side == "cpp":
            code = (
                "import os, sys\n"
                f"sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})\n"
                "from bench_realtime import _pin_and_prioritise\n"
                "print(_pin_and_prioritise(0), flush=True)\n"
                f"os.execv({str(program)!r}, "
                f"[{str(program)!r}, {str(stream_file)!r}, '4', {str(out_file)!r}])\n"
            )
            done = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
        else:
            done = subprocess.run(
                [sys.executable, __file__, "--worker", str(stream_file), str(out_file)],
                check=True,
                capture_output=True,
                text=True,
            )
    finally:
        if spinner is not None:
            spinner.kill()
            spinner.wait()
    per_tick = np.fromfile(out_file, dtype=np.float64).reshape(-1, 3)
    cpu, wall, late = per_tick[:, 0] / 1e3, per_tick[:, 1] / 1e3, per_tick[:, 2] / 1e3  # us

    def stats(v: np.ndarray) -> dict[str, float]:
        return {
            "median": float(np.median(v)),
            "p99": float(np.percentile(v, 99)),
            "p999": float(np.percentile(v, 99.9)),
            "max": float(v.max()),
        }

    return {
        "ticks": len(cpu),
        "granted": done.stdout.strip().splitlines()[-1] if done.stdout.strip() else "",
        "cpu_us": stats(cpu),
        "wall_us": stats(wall),
        "cpu_over_1ms": int(np.count_nonzero(cpu > 1000.0)),
        "wall_over_1ms": int(np.count_nonzero(wall > 1000.0)),
        "deadline_misses": int(np.count_nonzero(late > 0.0)),
        "lateness_us_max": float(late.max()),
    }


def markdown(rep: dict[str, Any]) -> str:
    m = rep["machine"]
    lines = [
        "# Real-time benchmark of the teleoperation loop (`python benchmarks/bench_realtime.py`)",
        "",
        f"Machine: {m['note']}; {m['platform']}, {m['cpus']} CPUs, Python {m['python']}; load average "
        f"at start {m['load_average_at_start']}.  {rep['seconds']:g} s per run at 1 kHz.",
        "",
        "| loop | stream | other core | ticks | update CPU median / p99 / p99.9 / max (us) | "
        "update wall median / p99 / p99.9 / max (us) | CPU > 1 ms | deadline misses | worst lateness (us) "
        "| scheduling |",
        "|---|---|---|---:|---|---|---:|---:|---:|---|",
    ]
    for r in rep["runs"]:
        c, w = r["cpu_us"], r["wall_us"]
        lines.append(
            f"| {r['side']} | {r['stream']} | {'busy' if r['busy'] else 'idle'} | {r['ticks']} | "
            f"{c['median']:.1f} / {c['p99']:.1f} / {c['p999']:.1f} / {c['max']:.0f} | "
            f"{w['median']:.1f} / {w['p99']:.1f} / {w['p999']:.1f} / {w['max']:.0f} | {r['cpu_over_1ms']} | "
            f"{r['deadline_misses']} | {r['lateness_us_max']:.0f} | {r['granted']} |"
        )
    lines += [
        "",
        "A deadline miss is a tick whose update ended after its absolute 1 ms deadline (the loop woke late, "
        "or the update overran).  Wall time includes the host's preemptions; CPU time is the update's own "
        "cost.  `busy`: a process spinning on the other core.  For hard real time on Linux, run the loop "
        "under SCHED_FIFO (`chrt -f 80`, or `sched_setscheduler` as here) on an isolated core (`isolcpus=`, "
        "`taskset`), with memory locked (`mlockall`): the compiled tick allocates nothing per step.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="5 s per run instead of 60 s")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return python_worker(*args.worker)
    seconds = 5.0 if args.quick else 60.0
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    rep: dict[str, Any] = {
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_at_start": [round(v, 2) for v in load],
            "note": "2-core shared host, noisy (other jobs may run)",
        },
        "seconds": seconds,
        "runs": [],
    }
    program = build_cpp()
    data = streams(seconds, args.seed)
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        for side in ("cpp", "python"):
            for name, stream in data.items():
                for busy in (False, True):
                    r = run_one(side, stream, busy, program, tmp)
                    r.update(side=side, stream=name, busy=busy)
                    print(
                        f"{side:6s} {name:6s} {'busy' if busy else 'idle'}: "
                        f"CPU p99 {r['cpu_us']['p99']:.1f} us, misses {r['deadline_misses']}, {r['granted']}",
                        flush=True,
                    )
                    rep["runs"].append(r)
    stem = "realtime_quick" if args.quick else "realtime"
    OUT.mkdir(exist_ok=True)
    (OUT / f"{stem}.json").write_text(json.dumps(rep, indent=2) + "\n")
    md = markdown(rep)
    (OUT / f"{stem}.md").write_text(md)
    print(md)
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
