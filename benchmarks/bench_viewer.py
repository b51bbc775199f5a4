"""Benchmark of the viewer's interactive loop: time from a target change to the robot update sent.

Run from the repository root::

    python benchmarks/bench_viewer.py            # 1,000 target changes per case
    python benchmarks/bench_viewer.py --quick    # 200
    python benchmarks/bench_viewer.py --browser  # with Chromium connected, so updates go out on a websocket

Each case starts a real viser server (:class:`snakeik.viewer.app.ViewerApp`, 127.0.0.1, a
free port) and sends target changes the way the page's callbacks do
(``app.submit("target", xyz)``, after validation), one at a time: the figure is the time
from the change being queued to the worker having solved it, checked collisions and sent
the scene update (the ``with server.atomic()`` block of ``ViewerApp._push`` done), as
recorded by the worker.  Targets are the tips of random configurations near the current
one (a drag).  Cases:

* ``fig9_exact``: the paper's 4-link module in the ``paper_fig9`` scene, method exact;
* ``follow12_playing``: the 12-joint snake of a ``lumen_demo`` follow-the-lead plan while
  the plan plays (30 playback frames per second go through the same worker), exact on the
  whole chain;
* ``follow12_playing_lead``: the same with "lead module only" (exact on the last module,
  the body keeping its angles: the self-motion view of a snake).

Prints a table and writes ``benchmarks/results/viewer.json`` and ``viewer.md``
(``viewer_quick.*`` with ``--quick``).  Wall-clock on whatever machine runs it; on a shared
machine the figures are noisy.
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
from pathlib import Path
from typing import Any

import numpy as np

import snakeik
from snakeik.viewer.app import ViewerApp
from snakeik.viewer.results import load_input
from snakeik.viewer.session import ViewerSession

OUT = Path(__file__).resolve().parent / "results"
GOAL_MEDIAN_MS = 5.0


def machine() -> dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "load_average_at_start": [round(v, 2) for v in load],
    }


def _follow_plan_file(tmp: Path) -> Path:
    out = tmp / "lumen_follow.json"
    res = subprocess.run(
        [sys.executable, "-m", "snakeik", "follow", "lumen_demo", "--step", "8", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    out.write_text(res.stdout)
    return out


def _drag_targets(session: ViewerSession, count: int, rng: np.random.Generator) -> np.ndarray:
    """Tips of a random walk in joint space from the current configuration (a drag), mm."""
    q = session.q.copy()
    start = session._start()
    steps = rng.normal(scale=0.02, size=(count, session.robot.n))
    steps[:, :start] = 0.0
    walk = q + np.cumsum(steps, axis=0)
    return snakeik.fk(session.robot_now(), walk)


def run_case(name: str, count: int, browser: bool, tmp: Path, rng: np.random.Generator) -> dict[str, Any]:
    if name == "fig9_exact":
        session = ViewerSession.from_input(load_input("paper_fig9"))
    else:
        session = ViewerSession.from_input(load_input(_follow_plan_file(tmp)))
        if name.endswith("_lead"):
            session.set_lead_only(True)
    app = ViewerApp(session, port=0, save_dir=tmp)
    pw = page = None
    try:
        if browser:
            from playwright.sync_api import sync_playwright

            pw = sync_playwright().start()
            b = pw.chromium.launch(
                executable_path="/usr/bin/chromium",
                args=[
                    "--no-sandbox",
                    "--use-gl=angle",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                ],
            )
            page = b.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.get_by_label("x", exact=True).wait_for(timeout=60000)
        playing = name.startswith("follow12")
        if playing:
            app.speed = 1.0
            app.play()
        targets = _drag_targets(session, count, rng)
        for t in targets[:20]:  # warm-up
            app.submit("target", list(t), source="gizmo")
            app.wait_idle(30.0)
        lat: list[float] = []
        errors: list[float] = []
        frames_before = app.updates
        t_start = time.perf_counter()
        for t in targets:
            if playing and not app.playing:
                app.play()  # keep the plan playing for the whole measurement
            app.last_latency_s.pop("target", None)
            app.submit("target", list(t), source="gizmo")
            app.wait_idle(30.0)
            lat.append(app.last_latency_s["target"])
            errors.append(session.view.error_mm if session.target is not None else math.nan)
        wall = time.perf_counter() - t_start
        updates = app.updates - frames_before
    finally:
        if page is not None:
            page.close()
        if pw is not None:
            pw.stop()
        app.close()
    ms = np.array(lat) * 1e3
    return {
        "case": name,
        "robot": session.robot.name,
        "joints": session.robot.n,
        "method": session.method,
        "lead_only": session.lead_only,
        "changes": count,
        "browser_connected": browser,
        "median_ms": float(np.median(ms)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
        "mean_ms": float(ms.mean()),
        "max_error_mm": float(np.nanmax(errors)),
        "scene_updates_sent": int(updates),
        "wall_s": wall,
    }


def report_md(rep: dict[str, Any]) -> str:
    m = rep["machine"]
    lines = [
        "# Viewer interactive loop: target change -> robot update sent",
        "",
        f"`python benchmarks/bench_viewer.py{' --quick' if rep['quick'] else ''}"
        f"{' --browser' if rep['browser'] else ''}`; {m['cpus']} CPUs, load average at start "
        f"{m['load_average_at_start']}, Python {m['python']}, numpy {m['numpy']}. Goal: median <= "
        f"{GOAL_MEDIAN_MS} ms (dragging above 60 Hz). Wall-clock, noisy on a shared machine.",
        "",
        "| case | robot | method | lead only | changes | median ms | p99 ms | max ms | max error mm "
        "| updates sent |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in rep["cases"]:
        lines.append(
            f"| {c['case']} | {c['robot']} ({c['joints']} joints) | {c['method']} | {c['lead_only']} | "
            f"{c['changes']} | {c['median_ms']:.2f} | {c['p99_ms']:.2f} | {c['max_ms']:.1f} | "
            f"{c['max_error_mm']:.1e} | {c['scene_updates_sent']} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="200 changes per case instead of 1,000")
    ap.add_argument("--browser", action="store_true", help="keep a headless Chromium connected to the page")
    ap.add_argument("--cases", nargs="*", default=["fig9_exact", "follow12_playing", "follow12_playing_lead"])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    import tempfile

    count = 200 if args.quick else 1000
    rng = np.random.default_rng(args.seed)
    rep: dict[str, Any] = {"machine": machine(), "quick": args.quick, "browser": args.browser, "cases": []}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases:
            c = run_case(name, count, args.browser, Path(tmp), rng)
            rep["cases"].append(c)
            print(
                f"{name:24s} {c['robot']:>14s} median {c['median_ms']:6.2f} ms  p99 {c['p99_ms']:6.2f} ms  "
                f"max {c['max_ms']:6.1f} ms  max error {c['max_error_mm']:.1e} mm",
                flush=True,
            )
    OUT.mkdir(exist_ok=True)
    stem = "viewer_quick" if args.quick else "viewer"
    if args.browser:
        stem += "_browser"
    (OUT / f"{stem}.json").write_text(json.dumps(rep, indent=2) + "\n")
    (OUT / f"{stem}.md").write_text(report_md(rep))
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
