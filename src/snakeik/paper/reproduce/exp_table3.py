"""Table 3 / Fig. 8: the paper's 15 arbitrary targets, its printed answers next to ours.

Rows 1-5 are the two-link module (``paper-2link``), rows 6-15 the four-link
module (``paper-4link``).  For each row we show the paper's joint angles, tip
and error; the tip our forward kinematics gives for the paper's printed angles
(a check of the robot model and of the printed digits); and the answers of our
faithful paper method and of the exact solver.  Table 2 (virtual points) and
the per-row notes come from :mod:`snakeik.paper.experiments.paper_tables`.
"""

from __future__ import annotations

import numpy as np

from snakeik.model.kinematics import fk
from snakeik.model.presets import preset
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.reproduce.context import Report, Settings
from snakeik.paper.reproduce.sweep import run_batch
from snakeik.paper.reproduce.tables import Table

NAME = "table3"
TITLE = "Tables 2–3 / Fig. 8: 15 arbitrary targets"
METHODS = ("paper", "exact")


def _solve_rows(method, robots, targets, links, reference=None):
    """Per-row (q, tip, error_mm) of ``method``.

    ``reference`` (list of (n,) arrays): per-row reference configuration, passed as the
    exact solver's ``reference`` option (redundancy resolved towards it).
    """
    out = [None] * len(targets)
    for n, robot in robots.items():
        rows = np.flatnonzero(links == n)
        options = {} if reference is None else {"reference": np.array([reference[i] for i in rows])}
        run = run_batch(robot, targets[rows], method, show_progress=False, options=options)
        for k, i in enumerate(rows):
            out[i] = (run.q[k], run.tip[k], float(run.error_mm[k]))
    return out


def run(settings: Settings) -> Report:
    from snakeik.paper.experiments.paper_tables import table2_comparison, table3_comparison

    t3 = paper_data.table3()
    robots = {2: preset("paper-2link"), 4: preset("paper-4link")}
    links = t3["module_links"]
    targets = t3["target"]
    paper_q = [t3["theta"][i, :n] for i, n in enumerate(links)]
    paper_fk = np.array([fk(robots[n], q) for n, q in zip(links, paper_q)])
    paper_fk_err = np.linalg.norm(paper_fk - targets, axis=1)
    ours = {m: _solve_rows(m, robots, targets, links) for m in METHODS}
    # the exact solver again, its redundancy resolved towards the paper's printed angles
    ours["exact-ref"] = _solve_rows("exact", robots, targets, links, reference=paper_q)

    d = np.array(
        [
            np.max(np.abs(np.angle(np.exp(1j * (ours["exact-ref"][i][0] - paper_q[i])))))
            for i in range(len(targets))
        ]
    )
    worst = int(np.argmax(d))
    closeness = (
        f" Largest joint-angle difference from the paper's printed angles: {d.max():.3f} rad "
        f"(row {int(t3['id'][worst])}); median over rows {np.median(d):.3f} rad."
    )

    row_notes = {r["id"]: r.get("note", "") for r in table3_comparison()}
    angles = Table(
        name="table3_angles",
        title="Table 3 — joint angles (rad): paper vs ours",
        columns=(
            "id",
            "links",
            "target (mm)",
            "θ paper",
            "θ ours: paper method",
            "θ ours: exact",
            "θ ours: exact nearest θ paper",
            "note",
        ),
        rows=[
            (
                int(t3["id"][i]),
                int(links[i]),
                targets[i],
                paper_q[i],
                ours["paper"][i][0],
                ours["exact"][i][0],
                ours["exact-ref"][i][0],
                row_notes.get(int(t3["id"][i]), ""),
            )
            for i in range(len(targets))
        ],
        digits={
            "θ paper": ".3f",
            "θ ours: paper method": ".3f",
            "θ ours: exact": ".3f",
            "θ ours: exact nearest θ paper": ".3f",
            "target (mm)": ".3f",
        },
        notes=(
            "The four-link module is redundant: the exact solver picks one configuration of a "
            "one-parameter self-motion family. `θ ours: exact` uses its default (closest to the zero "
            "pose); `θ ours: exact nearest θ paper` resolves the redundancy towards the paper's printed "
            'angles (`criterion="closest", reference=θ paper`).' + closeness,
            "`note`: which of the paper's constructions reproduces each row, and why some do not "
            "(`snakeik.paper.experiments.paper_tables.table3_comparison`).",
        ),
    )
    tips = Table(
        name="table3_tips",
        title="Table 3 — tips and errors (mm): paper vs ours",
        columns=(
            "id",
            "links",
            "tip paper",
            "e paper",
            "e of FK(θ paper)",
            "tip ours: paper method",
            "e ours: paper method",
            "tip ours: exact",
            "e ours: exact",
            "e ours: exact nearest θ paper",
        ),
        rows=[
            (
                int(t3["id"][i]),
                int(links[i]),
                t3["actual"][i],
                float(t3["err_mm"][i]),
                float(paper_fk_err[i]),
                ours["paper"][i][1],
                ours["paper"][i][2],
                ours["exact"][i][1],
                ours["exact"][i][2],
                ours["exact-ref"][i][2],
            )
            for i in range(len(targets))
        ],
        digits={
            "tip paper": ".3f",
            "tip ours: paper method": ".3f",
            "tip ours: exact": ".3f",
            "e paper": 3,
            "e of FK(θ paper)": 3,
            "e ours: paper method": 3,
            "e ours: exact": 3,
            "e ours: exact nearest θ paper": 3,
        },
        notes=(
            "`e of FK(θ paper)` is the distance from the target to the tip our forward kinematics "
            "gives for the paper's printed (rounded) angles: a check of the robot model and of "
            "the printed digits, independent of any solver.",
        ),
    )
    tables = (_table2(table2_comparison()), angles, tips)
    figures = ()
    if settings.figures:
        from snakeik.paper.reproduce.figures import fig8_postures

        panels = []
        for i in range(len(targets)):
            robot = robots[int(links[i])]
            configs = [
                (paper_q[i], "0.55", "paper θ"),
                (ours["paper"][i][0], "C0", "ours: paper method"),
                (ours["exact-ref"][i][0], "C2", "ours: exact nearest θ paper"),
            ]
            panels.append(
                {
                    "title": f"row {int(t3['id'][i])} ({int(links[i])}-link)",
                    "robot": robot,
                    "configs": configs,
                    "target": targets[i],
                }
            )
        figures = (fig8_postures(panels, settings.out / "fig8_postures.png"),)

    summary = []
    for m, label in (("paper", "paper method"), ("exact", "exact solver")):
        e = np.array([r[2] for r in ours[m]])
        summary.append(
            f"- {label}: max error rows 1–5 {e[links == 2].max():.3g} mm, "
            f"rows 6–15 {e[links == 4].max():.3g} mm "
            f"(paper: {t3['err_mm'][links == 2].max():.3g} / {t3['err_mm'][links == 4].max():.3g} mm)"
        )
    return Report(tables=tables, figures=figures, summary=tuple(summary))


def _table2(rows) -> Table:
    """Table 2 (virtual points) from ``paper_tables.table2_comparison()``."""
    cols = (
        "id",
        "links",
        "VP_C1 paper",
        "VP_C1 ours",
        "VP_M paper",
        "VP_M ours",
        "VP_C2 paper",
        "VP_C2 ours",
        "max diff (mm)",
        "reproduced",
        "note",
    )
    out = []
    for r in rows:
        out.append(
            (
                r["id"],
                r["module_links"],
                r["paper_vp_c1"],
                r["ours_vp_c1"],
                r.get("paper_vp_m"),
                r.get("ours_vp_m"),
                r.get("paper_vp_c2"),
                r.get("ours_vp_c2"),
                r["max_diff_mm"],
                r["reproduced"],
                r.get("note", ""),
            )
        )
    vp = {c: ".3f" for c in cols[2:8]}
    return Table(
        name="table2_virtual_points",
        title="Table 2 — virtual points (mm): paper vs ours (paper method)",
        columns=cols,
        rows=out,
        digits=vp | {"max diff (mm)": 3},
        notes=(
            "Two-link rows have one virtual point (VP_1, shown under VP_C1). `reproduced`: every "
            "coordinate within the print's rounding tolerance of "
            "`snakeik.paper.experiments.paper_tables`; `note` explains the rows that do not.",
        ),
    )
