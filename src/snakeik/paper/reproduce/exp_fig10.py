"""Fig. 10: the prototype experiment on the MuJoCo digital twin, with an error budget.

The paper shows photographs of four postures (default + Table 2 rows 13-15) with annotated
"error offsets" and prints no numbers; this experiment runs them on
:mod:`snakeik.sim` (gravity, backlash, encoder quantisation, tracker noise, registration) with
the paper's IK and reports the offsets and what they are made of.  ``--quick`` runs 20 Monte
Carlo trials per posture, the full run 200.
"""

from __future__ import annotations

from pathlib import Path

from snakeik.paper.reproduce.context import Report, Settings

NAME = "fig10"
TITLE = "Fig. 10: prototype experiment on the digital twin (error budget)"

#: Monte Carlo trials per posture in a quick / full run (full: as ``snakeik experiment fig10``).
QUICK_TRIALS = 20
FULL_TRIALS = 200  # == snakeik.paper.experiments.fig10.DEFAULT_TRIALS (not imported: that pulls in the twin)


def run(settings: Settings) -> Report:
    from snakeik.paper.experiments.fig10 import budget_table, fig10_experiment, fig10_figure, points_table

    trials = QUICK_TRIALS if settings.quick else FULL_TRIALS
    res = fig10_experiment(
        method="paper", trials=trials, seed=settings.seed, show_progress=settings.show_progress
    )
    figures: tuple[Path, ...] = ()
    note = ""
    if settings.figures:
        path, note = fig10_figure(res, settings.out / "fig10_twin.png")
        figures = (path,)
    b = res.budget
    summary = [
        f"- {trials} trials per posture in {res.seconds:.1f} s; paper: offsets annotated in photographs, "
        "no numbers printed.",
    ]
    for i, label in enumerate(res.labels):
        s = b.stats(i)
        summary.append(
            f"- {label}: offset vs model {s['offset'].mean:.3f} mm mean (p95 {s['offset'].p95:.3f}); "
            f"IK {s['ik'].mean:.3f}, mechanism {s['mechanism'].mean:.3f}, tracker {s['tracker'].mean:.3f}, "
            f"registration {s['registration'].mean:.3f} mm"
        )
    if note:
        summary.append(f"- figure: {note}")
    return Report(tables=(points_table(res), budget_table(res)), figures=figures, summary=tuple(summary))
