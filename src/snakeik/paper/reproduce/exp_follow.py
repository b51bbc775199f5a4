"""Follow-the-lead: a whole snake advancing on its insertion stage (the paper's future work).

Runs :func:`snakeik.paper.follow_demo.demo_experiment` (a 3-module snake entering the curved
``lumen_demo`` lumen) and reports its metrics.  The paper has no numbers for
this, only the idea -- "the IK solution of the nth module can be assumed by the
(n+1)th module in the subsequent iteration" -- so the "paper" column states the
claim each metric tests.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from snakeik.paper.reproduce.context import Report, Settings
from snakeik.paper.reproduce.tables import Table

NAME = "follow"
TITLE = "Follow-the-lead motion of a whole snake"

#: (summary key, row label, what the paper says or implies)
METRICS = (
    ("step_mm", "insertion step (mm)", "one module length per step"),
    ("n_states", "states (module steps and sub-steps)", None),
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


def _table(out: dict[str, Any], metrics: list[dict[str, Any]], settings: Settings) -> Table:
    """One row per metric, one column per run."""
    runs = out["runs"]
    rows: list[tuple[Any, ...]] = []
    for key, label, claim in METRICS:
        # a metric a run does not have (no lumen wall: no wall clearance) is a blank cell
        cells = [r["step_mm"] if key == "step_mm" else m.get(key) for r, m in zip(runs, metrics, strict=True)]
        rows.append((label, claim or "—", *cells))
    rows.insert(1, ("interpolation between steps", "—", *[r["interpolation"] for r in runs]))
    columns = ("metric", "paper", *[f"ours: {r['name']}" for r in runs])
    return Table(
        name="follow_the_lead",
        title="Follow-the-lead — metrics (ours; the paper gives only the idea)",
        columns=columns,
        rows=tuple(rows),
        digits=dict.fromkeys(columns[2:], 4),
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


def _figures(out: dict[str, Any], settings: Settings) -> tuple[Path, ...]:
    if not settings.figures:
        return ()
    from snakeik.paper.reproduce.figures import fig_follow

    fs = out["scene"]
    panels = [
        {
            "title": f"{r['name']}: step {r['step_mm']:.3g} mm, {r['interpolation']} interpolation",
            "plan": r["plan"],
            "keys_only": i == 0,
        }
        for i, r in enumerate(out["runs"][:2])
    ]
    return (fig_follow(panels, fs.centerline, fs.obstacles, settings.out / "fig_follow.png"),)


def run(settings: Settings) -> Report:
    from snakeik.paper.follow_demo import demo_experiment

    out = demo_experiment(settings.quick)
    runs = out["runs"]
    metrics = [r["metrics"].as_dict() for r in runs]
    summary = [
        f"- {r['name']}: body off the traced path max {m['deviation_max_mm']:.3g} mm "
        f"({m['deviation_max_pct']:.2f}% of length), {m['collisions']} collisions"
        for r, m in zip(runs, metrics, strict=True)
    ]
    summary.insert(
        0,
        f"- module steps: followers repeat their predecessor's pose within "
        f"{metrics[0]['pose_repeat_error_max_mm']:.2g} mm",
    )
    return Report(
        tables=(_table(out, metrics, settings),), figures=_figures(out, settings), summary=tuple(summary)
    )
