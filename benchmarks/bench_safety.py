"""Safety figures: how conservative the paper's Eq. 16 is, and the Fig. 9 path experiment.

1. Detector comparison.  Random configurations of ``paper-4link`` (uniform over the
   joint limits, seeded) and the postures of the Fig. 9 runs, tested against the
   ``paper_fig9`` scene's obstacles with the exact capsule test and with Eq. 16 (both
   readings of its circle center).  With the capsule test as truth: the
   false-positive rate (Eq. 16 flags a pair the exact test finds clear) and the
   false-negative rate (Eq. 16 misses a real contact), per link-obstacle pair and per
   configuration.
2. Fig. 9.  :func:`snakeik.paper.fig9.fig9_experiment` with each detector: per run,
   colliding via-points and transitions, minimum clearance, largest joint step,
   via-points not reached.

Writes ``benchmarks/results/safety.json``, ``safety.md`` and the figures
``fig9_paper.png`` / ``fig9_exact.png`` (plain vs avoided, like the paper's Fig. 9a/9b).

Usage::

    .venv/bin/python benchmarks/bench_safety.py                 # 20,000 random configurations
    .venv/bin/python benchmarks/bench_safety.py --configs 2000 --no-plot
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

import snakeik
from snakeik.motion.path import follow_scene
from snakeik.paper.detectors import detector_confusion
from snakeik.paper.fig9 import fig9_experiment
from snakeik.paper.workspace import QUICK_SEED
from snakeik.safety.scene import builtin_scene

OUT = Path(__file__).resolve().parent / "results"


def detector_table(robot, obstacles, q, radii=(0.0, 3.0, 5.0)) -> list[dict]:
    rows = []
    for center in ("joint", "midpoint"):
        for rho in radii:
            c = detector_confusion(robot, q, obstacles, link_radius=rho, center=center)
            rows.append(c)
    return rows


def _fmt_rows(rows, key):
    out = [
        "| Eq. 16 center | link radius (mm) | exact flags | Eq. 16 flags | false-positive rate "
        "| false-negative rate |",
        "|---|---|---|---|---|---|",
    ]
    for c in rows:
        d = c[key]
        out.append(
            f"| {c['center']} | {c['link_radius_mm']:g} | {100 * d['exact_flag_rate']:.2f}% | "
            f"{100 * d['paper_flag_rate']:.2f}% | {100 * d['false_positive_rate']:.2f}% "
            f"({d['fp']:,}/{d['fp'] + d['tn']:,}) | {100 * d['false_negative_rate']:.2f}% "
            f"({d['fn']:,}/{d['fn'] + d['tp']:,}) |"
        )
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=20_000, help="random configurations (default 20,000)")
    ap.add_argument("--no-plot", action="store_true", help="skip the figures")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    scene = builtin_scene("paper_fig9")
    robot = scene.make_robot()
    rng = np.random.default_rng(QUICK_SEED)
    lim = robot.limits
    q_rand = rng.uniform(lim[:, 0], lim[:, 1], size=(args.configs, robot.n))

    t0 = time.perf_counter()
    fig9 = {det: fig9_experiment(detector=det, scene=scene) for det in ("capsule", "paper")}
    t_fig9 = time.perf_counter() - t0
    q_fig9 = np.vstack([run["result"].q for run in fig9["capsule"]["runs"].values()])

    t0 = time.perf_counter()
    det_random = detector_table(robot, scene.obstacles, q_rand)
    det_fig9 = detector_table(robot, scene.obstacles, q_fig9)
    t_det = time.perf_counter() - t0

    runs = {
        det: {k: {kk: vv for kk, vv in v.items() if kk != "result"} for k, v in out["runs"].items()}
        for det, out in fig9.items()
    }
    # the exact method with a 5 mm safety margin (closest collision-free continuation)
    runs["capsule"]["exact_avoid_margin5"] = follow_scene(
        scene, method="exact", avoid=True, margin_mm=5.0
    ).as_dict()
    meta = {
        "command": "python benchmarks/bench_safety.py"
        + (f" --configs {args.configs}" if args.configs != 20_000 else ""),
        "machine": f"{platform.machine()} {platform.system()}, 2 shared cores (noisy)",
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "snakeik": snakeik.__version__,
        "seed": QUICK_SEED,
        "configs": args.configs,
        "fig9_seconds": t_fig9,
        "detector_seconds": t_det,
    }
    data = {
        "meta": meta,
        "detectors_random": det_random,
        "detectors_fig9_postures": det_fig9,
        "fig9": runs,
        "scene": scene.to_dict(),
    }
    (OUT / "safety.json").write_text(json.dumps(data, indent=2, default=float))

    md = [
        "# Safety: Eq. 16 vs the exact capsule test, and the Fig. 9 path experiment",
        "",
        f"Command: `{meta['command']}`  ",
        f"Machine: {meta['machine']}; numpy {meta['numpy']}, snakeik {meta['snakeik']}.  ",
        f"Scene: `paper_fig9` ({len(scene.obstacles)} obstacles), robot `{robot.name}`.",
        "",
        f"## Eq. 16 against the capsule test: {args.configs:,} random configurations (seed {QUICK_SEED})",
        "",
        "Per link-obstacle pair:",
        "",
    ]
    md += _fmt_rows(det_random, "pairs")
    md += ["", "Per configuration (any pair flagged):", ""]
    md += _fmt_rows(det_random, "configurations")
    md += [
        "",
        f"## The same on the {len(q_fig9)} via-point postures of the four Fig. 9 runs (capsule detector)",
        "",
        "Per link-obstacle pair:",
        "",
    ]
    md += _fmt_rows(det_fig9, "pairs")
    md += [
        "",
        "## Fig. 9 runs",
        "",
        "| detector | run | colliding via-points | colliding transitions | min clearance (mm) | "
        "max joint step (rad) | via-points not within tolerance | options used |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for det, rr in runs.items():
        for k, d in rr.items():
            opts = sorted(set(d["option"]))
            md.append(
                f"| {det} | {k} | {d['n_via_collisions']} | {d['n_transition_collisions']} | "
                f"{min(d['min_clearance_mm']):.2f} | {max(d['max_joint_step_rad']):.3f} | "
                f"{len(d['unreachable'])} of {len(d['q'])} | "
                f"{', '.join(opts[:4])}{' ...' if len(opts) > 4 else ''} |"
            )
    md += ["", "Colliding pairs (capsule detector), `P<i>` = via-point, `P<i>-P<j>` = transition:", ""]
    for k, d in runs["capsule"].items():
        md.append(
            f"- {k}: "
            + (
                "none"
                if not d["collisions"]
                else "; ".join(
                    f"{w}: " + ", ".join(f"link {link}/{o}" for link, o in v)
                    for w, v in d["collisions"].items()
                )
            )
        )
    md += ["", f"Fig. 9 runs took {t_fig9:.1f} s, the detector tables {t_det:.1f} s (noisy, shared machine)."]
    (OUT / "safety.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))

    if not args.no_plot:
        from snakeik.plotting import plot_path_pair

        out = fig9["capsule"]
        for m in ("paper", "exact"):
            plot_path_pair(
                robot,
                out["runs"][f"{m}_plain"]["result"],
                out["runs"][f"{m}_avoid"]["result"],
                OUT / f"fig9_{m}.png",
                obstacles=scene.obstacles,
                path_points=scene.path.dense(),
                titles=(f"{m} method, ordinary IK", f"{m} method, with collision avoidance"),
            )
        print(f"figures: {OUT / 'fig9_paper.png'}, {OUT / 'fig9_exact.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
