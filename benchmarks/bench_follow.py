"""Follow-the-lead figures: how closely the whole snake's body follows the tip.

1. The demo (:func:`snakeik.paper.follow_demo.demo_experiment`): a 12-joint snake (6 paper
   modules) enters the ``lumen_demo`` scene's curved lumen along X, at module-length
   steps and at finer steps with each interpolation scheme.
2. Step-size sweep: stage step L/1, L/2, L/4, L/8, L/16 for each interpolation
   ("replay", "track", "joint"): tip error and body deviation from the tip's trace
   (max and mean, mm and % of the robot length), lumen wall clearance.
3. Beyond the snake's length: the same lumen with 4 modules (6 module steps > 4):
   the body leaves the path once bent modules reach the stage.
4. A redundant 2-module lead (4 links, advance 2 L per step) with the exact solver's
   "closest" and "clearance" criteria.

Writes ``benchmarks/results/follow.json``, ``follow.md`` and ``follow_demo.png``
(plus ``follow_demo.gif`` with ``--gif``).  Deterministic (no timings).

Usage::

    .venv/bin/python benchmarks/bench_follow.py
    .venv/bin/python benchmarks/bench_follow.py --gif
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

import snakeik
from snakeik.motion.follow import follow_metrics, load_follow_scene, module_length, plan_follow
from snakeik.paper.follow_demo import demo_experiment

OUT = Path(__file__).resolve().parent / "results"
KEYS = (
    "module_steps",
    "n_states",
    "tip_error_max_mm",
    "deviation_max_mm",
    "deviation_max_pct",
    "deviation_mean_mm",
    "deviation_mean_pct",
    "joint_deviation_max_mm",
    "exact_steps",
    "wall_clearance_min_mm",
    "min_clearance_mm",
    "collisions",
)


def _row(name, s):
    return {"run": name, **{k: s.get(k) for k in KEYS}}


def _md(rows) -> str:
    head = "| run | " + " | ".join(KEYS) + " |"
    sep = "|" + "---|" * (len(KEYS) + 1)
    lines = [head, sep]
    for r in rows:
        cells = []
        for k in KEYS:
            v = r[k]
            cells.append(f"{v:.3g}" if isinstance(v, float) else str(v))
        lines.append(f"| {r['run']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gif", action="store_true", help="also write follow_demo.gif")
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)

    fs = load_follow_scene("lumen_demo")
    obstacles, rho, lumen = fs.obstacles, fs.link_radius, fs.lumen_radius
    robot = fs.scene.make_robot()
    L = module_length(robot)
    sections = {}

    def numbers(plan):
        return follow_metrics(plan, obstacles=obstacles, link_radius=rho, lumen_radius=lumen).as_dict()

    demo = demo_experiment(quick=False)
    sections["demo"] = [
        _row(r["name"] + f" (step {r['step_mm']:.2f} mm)", r["numbers"]) for r in demo["runs"]
    ]

    sweep = []
    for interp in ("replay", "track", "joint"):
        for div in (1, 2, 4, 8, 16):
            plan = plan_follow(
                robot,
                fs.centerline,
                step_mm=L / div,
                interpolation=interp,
                obstacles=obstacles,
                link_radius=rho,
            )
            sweep.append(_row(f"{interp}, step L/{div} = {L / div:.2f} mm", numbers(plan)))
    sections["step sweep (6 modules)"] = sweep

    beyond = []
    for n_mod in (6, 5, 4):
        plan = plan_follow(
            snakeik.preset(f"snake-{n_mod}module"),
            fs.centerline,
            step_mm=L / 4,
            obstacles=obstacles,
            link_radius=rho,
        )
        beyond.append(_row(f"{n_mod} modules ({n_mod * L:.1f} mm), replay, step L/4", numbers(plan)))
    sections["beyond the snake's length"] = beyond

    lead2 = []
    for crit in ("closest", "clearance"):
        plan = plan_follow(
            robot,
            fs.centerline,
            lead_modules=2,
            criterion=crit,
            step_mm=L / 2,
            obstacles=obstacles,
            link_radius=rho,
        )
        lead2.append(_row(f"2-module lead, criterion {crit}, replay, step L/2", numbers(plan)))
    sections["redundant 2-module lead"] = lead2

    meta = {
        "machine": f"{platform.machine()}, {platform.system()} (2 shared cores)",
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "snakeik": snakeik.__version__,
        "lead_ik": demo["method"],
        "scene": "lumen_demo",
        "module_length_mm": L,
    }
    (OUT / "follow.json").write_text(json.dumps({"meta": meta, "sections": sections}, indent=2) + "\n")
    md = [
        "# Follow-the-lead (benchmarks/bench_follow.py)",
        "",
        f"Scene `lumen_demo`, lead IK `{demo['method']}`, module length {L:.2f} mm; "
        "deviation = distance of the module boundaries P_0..P_{N-1} from the tip's trace; "
        "joint deviation includes the connecting joints.  Deterministic.",
        "",
    ]
    for name, rows in sections.items():
        md += [f"## {name}", "", _md(rows), ""]
    (OUT / "follow.md").write_text("\n".join(md))
    print("\n".join(md))

    if not args.no_plot:
        from snakeik.plotting import animate_follow, plot_follow

        plan = demo["runs"][0]["plan"]
        plot_follow(
            plan,
            OUT / "follow_demo.png",
            obstacles=obstacles,
            title="follow-the-lead: 12-joint snake in lumen_demo (module steps)",
        )
        if args.gif:
            animate_follow(demo["runs"][1]["plan"], OUT / "follow_demo.gif", obstacles=obstacles)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
