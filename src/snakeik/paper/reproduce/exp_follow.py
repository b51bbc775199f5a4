"""Follow-the-lead: a whole snake advancing on its insertion stage (the paper's future work).

Runs :func:`snakeik.motion.follow.demo_experiment` (a 3-module snake entering the curved
``lumen_demo`` lumen) and reports its metrics.  The paper has no numbers for
this, only the idea -- "the IK solution of the nth module can be assumed by the
(n+1)th module in the subsequent iteration" -- so the "paper" column states the
claim each metric tests.
"""

from __future__ import annotations

from snakeik.paper.reproduce.context import Report, Settings
from snakeik.paper.reproduce.tables import Table

NAME = "follow"
TITLE = "Follow-the-lead motion of a whole snake"

#: (summary key, row label, what the paper says or implies)
METRICS = (
    ("step_mm", "insertion step (mm)", "one module length per step"),
    ("samples", "samples", None),
    ("tip_error_max_mm", "tip distance to path, max (mm)", "the lead's IK puts the tip on the path"),
    (
        "pose_repeat_error_max_mm",
        "follower vs predecessor's pose, max (mm)",
        "each module assumes its predecessor's IK solution",
    ),
    (
        "deviation_max_at_steps_mm",
        "body off the traced path at module steps, max (mm)",
        "the body follows the lead (implied)",
    ),
    ("deviation_max_between_steps_mm", "body off the traced path between steps, max (mm)", None),
    ("deviation_max_pct", "body off the traced path, max (% of length)", None),
    ("deviation_mean_pct", "body off the traced path, mean (% of length)", None),
    ("min_clearance_mm", "organ clearance, min (mm)", None),
    ("wall_clearance_min_mm", "lumen wall clearance, min (mm)", None),
    ("collisions", "collision events", None),
)


def run(settings: Settings) -> Report:
    from snakeik.motion.follow import demo_experiment

    out = demo_experiment(settings.quick)
    runs = out["runs"]
    rows = []
    for key, label, claim in METRICS:
        # a metric a run does not have (no lumen wall: no wall clearance) is a blank cell
        cells = [r["step_mm"] if key == "step_mm" else r["summary"].get(key) for r in runs]
        rows.append((label, claim or "—", *cells))
    rows.insert(1, ("interpolation between steps", "—", *[r["interpolation"] for r in runs]))
    columns = ("metric", "paper", *[f"ours: {r['name']}" for r in runs])
    table = Table(
        name="follow_the_lead",
        title="Follow-the-lead — metrics (ours; the paper gives only the idea)",
        columns=columns,
        rows=rows,
        digits={c: 4 for c in columns[2:]},
        notes=(
            f"Scene `lumen_demo`, robot `{out.get('robot', '')}`, lead IK method `{out.get('method', '')}`. "
            + (
                "Quick run: finer steps at a quarter module length."
                if settings.quick
                else "Full run: finer steps at 1/16 module length."
            ),
            "Definitions of each metric: `snakeik.motion.follow.FollowMetrics` and docs/follow_the_lead.md.",
        ),
    )
    figures = ()
    if settings.figures:
        from snakeik.paper.reproduce.figures import fig_follow

        fs = out["scene"]
        panels = [
            {
                "title": f"{r['name']}: step {r['step_mm']:.3g} mm, {r['interpolation']} interpolation",
                "plan": r["plan"],
                "keys_only": i == 0,
            }
            for i, r in enumerate(runs[:2])
        ]
        figures = (fig_follow(panels, fs.centreline, fs.organs, settings.out / "fig_follow.png"),)
    s0 = runs[0]["summary"]
    summary = [
        f"- {r['name']}: body off the traced path max {r['summary']['deviation_max_mm']:.3g} mm "
        f"({r['summary']['deviation_max_pct']:.2f}% of length), {r['summary']['collisions']} collisions"
        for r in runs
    ]
    summary.insert(
        0,
        f"- module steps: followers repeat their predecessor's pose within "
        f"{s0['pose_repeat_error_max_mm']:.2g} mm",
    )
    return Report(tables=(table,), figures=figures, summary=tuple(summary))
