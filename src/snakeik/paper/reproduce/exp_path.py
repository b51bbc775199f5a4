"""Fig. 9: the paper's path with obstacles, plain IK versus IK with collision avoidance.

Runs :func:`snakeik.motion.path.paper_fig9_experiment` (the safety part of snakeik) on
its built-in ``paper_fig9`` scene and lays the outcome next to what the paper
reports: plain IK collides (link 4 on P1-P2, link 2 on P2-P3) and avoidance
clears every via-point and transition.  The paper gives no organ coordinates;
the scene's organs are snakeik's choice (see the scene's description and docs).
"""

from __future__ import annotations

import numpy as np

from snakeik.paper.reproduce.context import Report, Settings
from snakeik.paper.reproduce.tables import Table

NAME = "path"
TITLE = "Fig. 9: path with obstacles (collision avoidance)"

#: run key of ``paper_fig9_experiment`` -> (label, what the paper reports for it)
RUNS = {
    "paper_plain": ("paper method, plain IK", "collides: link 4 on P1–P2, link 2 on P2–P3"),
    "paper_avoid": ("paper method, with avoidance", "no collision"),
    "exact_plain": ("exact, plain IK", "—"),
    "exact_avoid": ("exact, with avoidance", "—"),
}


def _pairs_text(result) -> str:
    pairs = result.collision_pairs()
    if not pairs:
        return "none"
    return "; ".join(f"{where}: " + ", ".join(f"link {l} × {o}" for l, o in v) for where, v in pairs.items())


def _brief(result) -> str:
    links = sorted({l for v in result.collision_pairs().values() for l, _ in v})
    return (
        f"collides at {result.n_via_collisions} via-points and {result.n_transition_collisions} "
        f"transitions (links {', '.join(map(str, links))})"
    )


def run(settings: Settings) -> Report:
    from snakeik.motion.path import paper_fig9_experiment
    from snakeik.safety.scene import builtin_scene

    scene = builtin_scene("paper_fig9")
    out = paper_fig9_experiment(scene=scene)
    runs = {k: out["runs"][k]["result"] for k in RUNS}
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
                float(min(r.min_clearance.min(), r.transition_min_clearance.min(initial=np.inf))),
                float(r.max_joint_step.max(initial=0.0)),
            )
        )
    any_run = next(iter(runs.values()))
    summary_table = Table(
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
        rows=rows,
        digits={"min clearance (mm)": ".2f", "max joint step (rad)": ".3f"},
        notes=(
            f"Scene `{scene.name}`: {scene.description}" if scene.description else f"Scene `{scene.name}`.",
            f"Collision test: `{any_run.detector}` (links as capsules of radius {any_run.link_radius:g} mm "
            "against the organ spheres); transitions are checked by sampling the joint-space "
            "interpolation between consecutive via-points. The paper gives no organ positions, so "
            "these organs are snakeik's choice, placed to recreate the paper's situation.",
        ),
    )
    via_rows = []
    targets = any_run.targets
    for i, t in enumerate(targets):
        row = [f"P{i + 1}", t]
        for r in runs.values():
            # blank where a run stopped before this via-point (``on_unreachable="stop"``)
            row += [None, None] if i >= len(r.q) else [float(r.error_mm[i]), float(r.min_clearance[i])]
        via_rows.append(row)
    cols = ["via-point", "target (mm)"]
    for key, (label, _) in RUNS.items():
        cols += [f"e {label} (mm)", f"clearance {label} (mm)"]
    via_table = Table(
        name="fig9_via_points",
        title="Fig. 9 — per via-point tip error and clearance (ours)",
        columns=cols,
        rows=via_rows,
        digits={c: (3 if c.startswith("e ") else ".2f") for c in cols[2:]} | {"target (mm)": ".3f"},
    )
    figures = ()
    if settings.figures:
        from snakeik.paper.reproduce.figures import fig9_path

        panels = [
            {"title": RUNS[k][0], "q": runs[k].q, "collides": runs[k].collisions.any(axis=(-2, -1))}
            for k in ("paper_plain", "paper_avoid", "exact_avoid")
        ]
        figures = (
            fig9_path(
                scene.make_robot(),
                np.asarray(out["path"]),
                targets,
                scene.organs,
                panels,
                settings.out / "fig9_path.png",
            ),
        )
    summary = [
        f"- {RUNS[k][0]}: {'collision-free' if r.collision_free else _brief(r)}"
        + (f" (paper: {RUNS[k][1]})" if RUNS[k][1] != "—" else "")
        for k, r in runs.items()
    ]
    return Report(tables=(summary_table, via_table), figures=figures, summary=tuple(summary))
