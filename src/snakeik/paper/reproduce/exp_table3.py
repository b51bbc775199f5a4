"""Table 3 / Fig. 8: the paper's 15 arbitrary targets, its printed answers next to ours.

Rows 1-5 are the two-link module (``paper-2link``), rows 6-15 the four-link
module (``paper-4link``).  For each row we show the paper's joint angles, tip
and error; the tip our forward kinematics gives for the paper's printed angles
(a check of the robot model and of the printed digits); and the answers of our
faithful paper method and of the exact solver.  Table 2 (virtual points) and
the per-row notes come from :mod:`snakeik.paper.experiments.paper_tables`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.model.angles import wrap_angle
from snakeik.model.kinematics import fk
from snakeik.model.presets import preset
from snakeik.model.robot import Robot
from snakeik.paper import printed_tables
from snakeik.paper.reproduce.context import Report, Settings
from snakeik.paper.reproduce.tables import Table
from snakeik.paper.workspace import run_batch

NAME = "table3"
TITLE = "Tables 2–3 / Fig. 8: 15 arbitrary targets"
METHODS = ("paper", "exact")


@dataclass(frozen=True)
class _RowAnswer:
    """One method's answer to one Table 3 row."""

    q: NDArray[np.float64]
    tip: NDArray[np.float64]
    error_mm: float


def _solve_rows(
    method: str,
    robots: dict[int, Robot],
    targets: NDArray[np.float64],
    links: NDArray[np.float64],
    reference: list[NDArray[np.float64]] | None = None,
) -> list[_RowAnswer]:
    """Per-row answer of ``method``.

    ``reference`` (list of (n,) arrays): per-row reference configuration, passed as the
    exact solver's ``reference`` option (redundancy resolved towards it).
    """
    out: list[_RowAnswer | None] = [None] * len(targets)
    for n, robot in robots.items():
        rows = np.flatnonzero(links == n)
        options = {} if reference is None else {"reference": np.array([reference[i] for i in rows])}
        run = run_batch(robot, targets[rows], method, show_progress=False, options=options)
        for k, i in enumerate(rows):
            out[i] = _RowAnswer(run.q[k], run.tip[k], float(run.error_mm[k]))
    return [a for a in out if a is not None]


@dataclass(frozen=True)
class _Table3:
    """Table 3 as printed, and every answer of ours."""

    ids: NDArray[np.int_]
    links: NDArray[np.int_]
    targets: NDArray[np.float64]
    paper_q: list[NDArray[np.float64]]
    paper_tip: NDArray[np.float64]
    paper_err_mm: NDArray[np.float64]
    paper_fk_err_mm: NDArray[np.float64]
    robots: dict[int, Robot]
    ours: dict[str, list[_RowAnswer]]


def _solve() -> _Table3:
    t3 = printed_tables.table3()
    robots = {2: preset("paper-2link"), 4: preset("paper-4link")}
    links = t3["module_links"].astype(int)
    targets = t3["target"]
    paper_q = [t3["theta"][i, :n] for i, n in enumerate(links)]
    paper_fk = np.array([fk(robots[int(n)], q) for n, q in zip(links, paper_q, strict=True)])
    ours = {m: _solve_rows(m, robots, targets, links) for m in METHODS}
    # the exact solver again, its redundancy resolved towards the paper's printed angles
    ours["exact-ref"] = _solve_rows("exact", robots, targets, links, reference=paper_q)
    return _Table3(
        ids=t3["id"].astype(int),
        links=links,
        targets=targets,
        paper_q=paper_q,
        paper_tip=t3["actual"],
        paper_err_mm=t3["err_mm"],
        paper_fk_err_mm=np.linalg.norm(paper_fk - targets, axis=1),
        robots=robots,
        ours=ours,
    )


def _closeness(t: _Table3) -> str:
    """How close the exact solver nearest the printed angles gets to them (rad)."""
    d = np.array(
        [np.max(np.abs(wrap_angle(a.q - q))) for a, q in zip(t.ours["exact-ref"], t.paper_q, strict=True)]
    )
    worst = int(np.argmax(d))
    return (
        f" Largest joint-angle difference from the paper's printed angles: {d.max():.3f} rad "
        f"(row {int(t.ids[worst])}); median over rows {np.median(d):.3f} rad."
    )


def _angles_table(t: _Table3) -> Table:
    """Table 3's joint angles, paper vs ours."""
    from snakeik.paper.experiments.paper_tables import table3_comparison

    row_notes = {r["id"]: r.get("note", "") for r in table3_comparison()}
    ours, targets, links, paper_q = t.ours, t.targets, t.links, t.paper_q
    closeness = _closeness(t)
    return Table(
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
                int(t.ids[i]),
                int(links[i]),
                targets[i],
                paper_q[i],
                ours["paper"][i].q,
                ours["exact"][i].q,
                ours["exact-ref"][i].q,
                row_notes.get(int(t.ids[i]), ""),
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


def _tips_table(t: _Table3) -> Table:
    """Table 3's tips and errors, paper vs ours."""
    ours, targets, links = t.ours, t.targets, t.links
    return Table(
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
                int(t.ids[i]),
                int(links[i]),
                t.paper_tip[i],
                float(t.paper_err_mm[i]),
                float(t.paper_fk_err_mm[i]),
                ours["paper"][i].tip,
                ours["paper"][i].error_mm,
                ours["exact"][i].tip,
                ours["exact"][i].error_mm,
                ours["exact-ref"][i].error_mm,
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


def _figures(t: _Table3, settings: Settings) -> tuple[Path, ...]:
    """Fig. 8: the postures of every row."""
    if not settings.figures:
        return ()
    from snakeik.paper.reproduce.figures import fig8_postures

    panels = []
    for i in range(len(t.targets)):
        configs = [
            (t.paper_q[i], "0.55", "paper θ"),
            (t.ours["paper"][i].q, "C0", "ours: paper method"),
            (t.ours["exact-ref"][i].q, "C2", "ours: exact nearest θ paper"),
        ]
        panels.append(
            {
                "title": f"Table 3 row {int(t.ids[i])} ({int(t.links[i])}-link module)",
                "robot": t.robots[int(t.links[i])],
                "configs": configs,
                "target": t.targets[i],
            }
        )
    return (fig8_postures(panels, settings.out / "fig8_postures.png"),)


def _summary(t: _Table3) -> tuple[str, ...]:
    lines = []
    for m, label in (("paper", "paper method"), ("exact", "exact solver")):
        e = np.array([a.error_mm for a in t.ours[m]])
        lines.append(
            f"- {label}: max error rows 1–5 {e[t.links == 2].max():.3g} mm, "
            f"rows 6–15 {e[t.links == 4].max():.3g} mm "
            f"(paper: {t.paper_err_mm[t.links == 2].max():.3g} / {t.paper_err_mm[t.links == 4].max():.3g} mm)"
        )
    return tuple(lines)


def run(settings: Settings) -> Report:
    from snakeik.paper.experiments.paper_tables import table2_comparison

    t = _solve()
    tables = (_table2(table2_comparison()), _angles_table(t), _tips_table(t))
    return Report(tables=tables, figures=_figures(t, settings), summary=_summary(t))


def _table2(rows: list[dict[str, Any]]) -> Table:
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
