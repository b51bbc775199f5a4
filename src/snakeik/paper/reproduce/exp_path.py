"""Fig. 9: the paper's path with obstacles, plain IK versus IK with collision avoidance.

Runs :func:`snakeik.paper.fig9.fig9_experiment` (the safety part of snakeik) on
its built-in ``paper_fig9`` scene and lays the outcome next to what the paper
reports: plain IK collides (link 4 on P1-P2, link 2 on P2-P3) and avoidance
clears every via-point and transition.  The paper gives no organ coordinates;
the scene's obstacles are snakeik's choice (see the scene's description and docs).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from snakeik.motion.path import PathResult
from snakeik.paper.reproduce.context import Report, Settings
from snakeik.paper.reproduce.tables import Table
from snakeik.safety.scene import Scene

NAME = "path"
TITLE = "Fig. 9: path with obstacles (collision avoidance)"

#: run key of ``fig9_experiment`` -> (label, what the paper reports for it)
RUNS = {
    "paper_plain": ("paper method, plain IK", "collides: link 4 on P1–P2, link 2 on P2–P3"),
    "paper_avoid": ("paper method, with avoidance", "no collision"),
    "exact_plain": ("exact, plain IK", "—"),
    "exact_avoid": ("exact, with avoidance", "—"),
}


def _pairs_text(result: PathResult) -> str:
    pairs = result.collision_pairs()
    if not pairs:
        return "none"
    return "; ".join(
        f"{where}: " + ", ".join(f"link {link} × {name}" for link, name in v) for where, v in pairs.items()
    )


def _brief(result: PathResult) -> str:
    links = sorted({link for v in result.collision_pairs().values() for link, _ in v})
    return (
        f"collides at {result.n_via_collisions} via-points and {result.n_transition_collisions} "
        f"transitions (links {', '.join(map(str, links))})"
    )


def _summary_table(runs: dict[str, PathResult], scene: Scene) -> Table:
    """One row per run: the paper's outcome next to ours."""
    rows = []
    for key, (label, paper) in RUNS.items():
        r = runs[key]
        rows.append(
            (
                label,
                paper,
                _pairs_text(r),
                f"{len(r.q) - len(r.unreachable)}/{len(r.targets)}",
                r.n_via_collisions,
                r.n_transition_collisions,
                float(min(r.min_clearance_mm.min(), r.transition_min_clearance_mm.min(initial=np.inf))),
                float(r.max_joint_step.max(initial=0.0)),
            )
        )
    any_run = next(iter(runs.values()))
    return Table(
        name="fig9_path",
        title="Fig. 9 — path with obstacles: paper vs ours",
        columns=(
            "run",
            "paper",
            "ours: collisions (via-point or transition: link × organ)",
            "via-points reached",
            "colliding via-points",
            "colliding transitions",
            "min clearance (mm)",
            "max joint step (rad)",
        ),
        rows=tuple(rows),
        digits={"min clearance (mm)": ".2f", "max joint step (rad)": ".3f"},
        notes=(
            f"Scene `{scene.name}`: {scene.description}" if scene.description else f"Scene `{scene.name}`.",
            f"Collision test: `{any_run.detector}` (links as capsules of radius {any_run.link_radius:g} mm "
            "against the organ spheres); transitions are checked by sampling the joint-space "
            "interpolation between consecutive via-points. The paper gives no organ positions, so "
            "these organs are snakeik's choice, placed to recreate the paper's situation.",
        ),
    )


def _via_table(runs: dict[str, PathResult]) -> Table:
    """Per via-point tip error and clearance of every run."""
    via_rows = []
    targets = next(iter(runs.values())).targets
    for i, t in enumerate(targets):
        row: list[Any] = [f"P{i + 1}", t]
        for r in runs.values():
            # blank where a run stopped before this via-point (``on_unreachable="stop"``)
            row += [None, None] if i >= len(r.q) else [float(r.error_mm[i]), float(r.min_clearance_mm[i])]
        via_rows.append(tuple(row))
    cols = ["via-point", "target (mm)"]
    for _key, (label, _) in RUNS.items():
        cols += [f"e {label} (mm)", f"clearance {label} (mm)"]
    digits: dict[str, int | str] = {c: (3 if c.startswith("e ") else ".2f") for c in cols[2:]}
    return Table(
        name="fig9_via_points",
        title="Fig. 9 — per via-point tip error and clearance (ours)",
        columns=tuple(cols),
        rows=tuple(via_rows),
        digits=digits | {"target (mm)": ".3f"},
    )


def _figures(runs: dict[str, PathResult], scene: Scene, path: Any, settings: Settings) -> tuple[Path, ...]:
    if not settings.figures:
        return ()
    from snakeik.paper.reproduce.figures import fig9_path
    from snakeik.safety.obstacles import Spheres

    panels = [
        {
            "title": RUNS[k][0],
            "q": runs[k].q,
            "collides": runs[k].collisions.any(axis=(-2, -1)),
            "clearance": runs[k].min_clearance_mm,
        }
        for k in RUNS  # every run: plain and with avoidance, for both methods
    ]
    targets = next(iter(runs.values())).targets
    out = settings.out / "fig9_path.png"
    return (
        fig9_path(
            scene.make_robot(), np.asarray(path), targets, Spheres.coerce(scene.obstacles), panels, out
        ),
    )


def run(settings: Settings) -> Report:
    from snakeik.paper.fig9 import fig9_experiment
    from snakeik.safety.scene import builtin_scene

    scene = builtin_scene("paper_fig9")
    out = fig9_experiment(scene=scene)
    runs = {k: out["runs"][k]["result"] for k in RUNS}
    summary = [
        f"- {RUNS[k][0]}: {'collision-free' if r.collision_free else _brief(r)}"
        + (f" (paper: {RUNS[k][1]})" if RUNS[k][1] != "—" else "")
        for k, r in runs.items()
    ]
    return Report(
        tables=(_summary_table(runs, scene), _via_table(runs)),
        figures=_figures(runs, scene, out["path"], settings),
        summary=tuple(summary),
    )
