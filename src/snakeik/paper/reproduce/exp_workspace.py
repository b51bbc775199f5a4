"""Table 4 / Fig. 11: reach over the paper's complete workspaces, at 1 mm and 3 mm.

Workspaces (``snakeik.paper.workspace``): two-link, each joint on 441 values over
[-pi, pi) (441^2 = 194,481 targets); four-link, each joint in {-3.0, ..., 3.0}
(21^4 = 194,481).  Targets are the FK of the grid, so all are reachable by
construction: whatever a method misses is the method's shortfall.  Each method's
workspace is solved once per run (:meth:`Settings.workspace`); the paper method's
breakdowns come from :func:`snakeik.paper.experiments.paper_tables.reach_breakdown`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from snakeik.model.tolerances import PAPER_THRESHOLDS_MM
from snakeik.paper import printed_tables
from snakeik.paper.reproduce.context import WORKSPACE_SIZE, Report, Settings
from snakeik.paper.reproduce.tables import Table
from snakeik.paper.workspace import WorkspaceRun

NAME = "workspace"
TITLE = "Table 4 / Fig. 11: complete-workspace reachability"
METHODS = (("paper", "paper method"), ("exact", "exact"))
INTERVAL = {2: "0.01425", 4: "0.3"}
LINKS = (2, 4)


@dataclass(frozen=True)
class _Runs:
    """The workspace runs of this experiment, by (method, links), and their size."""

    runs: dict[tuple[str, int], WorkspaceRun]
    n_eval: int

    def reached(self, method: str, n_links: int, threshold_mm: float) -> int:
        return self.runs[(method, n_links)].batch.reached(threshold_mm)

    def percent(self, method: str, n_links: int, threshold_mm: float) -> float:
        return 100.0 * self.reached(method, n_links, threshold_mm) / self.n_eval


def _reach_table(runs: _Runs, settings: Settings) -> Table:
    """Table 4: the paper's counts next to each method's."""
    printed = printed_tables.table4_reach()
    rows = []
    for n in LINKS:
        for thr in PAPER_THRESHOLDS_MM:
            p = printed.get((n, thr))  # None: the paper printed no 2-link row at 3 mm
            row: list[Any] = [
                f"{n}-link",
                INTERVAL[n],
                thr,
                p.reached if p else None,
                p.percent if p else None,
                runs.n_eval,
            ]
            for m, _ in METHODS:
                row += [runs.reached(m, n, thr), runs.percent(m, n, thr)]
            rows.append(row)
    columns = ["module", "interval (rad)", "threshold (mm)", "reached: paper", "% paper", "targets: ours"]
    for _, label in METHODS:
        columns += [f"reached: {label}", f"% {label}"]
    digits: dict[str, int | str] = {c: ".2f" for c in columns if c.startswith("%")}
    scope = (
        f"all {WORKSPACE_SIZE:,} targets"
        if runs.n_eval == WORKSPACE_SIZE
        else f"a seeded subsample of {runs.n_eval:,} of the {WORKSPACE_SIZE:,} targets (seed {settings.seed})"
    )
    return Table(
        name="table4_workspace",
        title="Table 4 — complete-workspace reachability: paper vs ours",
        columns=tuple(columns),
        rows=tuple(tuple(r) for r in rows),
        digits=digits | {"threshold (mm)": "g"},
        notes=(
            f"Ours over {scope}. The paper printed no 2-link row at 3 mm.",
            "The paper method here is our faithful implementation of the printed equations "
            "(see docs/); the exact solver is snakeik's default.",
        ),
    )


def _timing_table(runs: _Runs) -> Table:
    """Table 4's batch wall times (ours)."""
    rows = []
    for m, label in METHODS:
        for n in LINKS:
            b = runs.runs[(m, n)].batch
            rows.append((f"{n}-link", label, b.n, b.wall_s, 1e6 * b.wall_s / max(b.n, 1)))
    return Table(
        name="table4_timing",
        title="Table 4 — batch wall time (ours)",
        columns=("module", "method", "targets", "batch wall (s)", "µs per target (batch)"),
        rows=tuple(rows),
        digits={"batch wall (s)": 3, "µs per target (batch)": 3},
        timing=frozenset({"batch wall (s)", "µs per target (batch)"}),
        notes=(
            "Vectorized batches through `snakeik.solve` on this machine; per-target figures are "
            "the batch wall time divided by the number of targets.",
        ),
    )


def _elevation_table(n_links: int, breakdown: dict[str, Any]) -> Table:
    """The paper method's reach by target elevation |z| (ours)."""
    return Table(
        name=f"table4_paper_method_by_elevation_{n_links}link",
        title=f"Table 4 — paper method, {n_links}-link: reach by target elevation |z| (ours)",
        columns=("|z| from (mm)", "|z| to (mm)", "targets", "% ≤ 1 mm", "% ≤ 3 mm"),
        rows=tuple(
            (b["lo_mm"], b["hi_mm"], b["n"], b.get("percent_1mm"), b.get("percent_3mm"))
            for b in breakdown["by_z"]
            if b["n"]
        ),
        digits={"|z| from (mm)": "g", "|z| to (mm)": "g", "% ≤ 1 mm": ".2f", "% ≤ 3 mm": ".2f"},
        notes=(
            "From `snakeik.paper.experiments.paper_tables.reach_breakdown`; the paper attributes its "
            'misses to "the mid-horizontal boundaries" of the workspace.',
        ),
    )


def _figures(runs: _Runs, settings: Settings) -> tuple[Path, ...]:
    """Fig. 11: reached / unreached targets at 1 mm, one figure per method."""
    if not settings.figures:
        return ()
    from snakeik.paper.reproduce.figures import fig11_scatter

    figures = []
    for m, label in METHODS:
        panels = [
            {
                "title": f"{n}-link, {label}: within 1 mm",
                "targets": runs.runs[(m, n)].targets,
                "reached": runs.runs[(m, n)].batch.error_mm <= 1.0,
            }
            for n in LINKS
        ]
        title = f"Fig. 11 — Table 4 workspace targets reached within 1 mm, {label}"
        path = settings.out / f"fig11_reach_{m}.png"
        figures.append(fig11_scatter(panels, path, seed=settings.seed, title=title))
    return tuple(figures)


def _summary(runs: _Runs) -> tuple[str, ...]:
    printed = printed_tables.table4_reach()
    lines = []
    for m, label in METHODS:
        parts = []
        for n in LINKS:
            for thr in PAPER_THRESHOLDS_MM:
                p = printed.get((n, thr))
                ours = f"{runs.percent(m, n, thr):.2f}%"
                parts.append(f"{n}-link ≤{thr:g} mm {ours}" + (f" (paper {p.percent:.2f}%)" if p else ""))
        lines.append(f"- {label}: " + "; ".join(parts))
    return tuple(lines)


def run(settings: Settings) -> Report:
    from snakeik.paper.experiments.paper_tables import reach_breakdown

    runs = _Runs(
        runs={(m, n): settings.workspace(n, m) for m, _ in METHODS for n in LINKS},
        n_eval=len(settings.workspace_indices()),
    )
    elevation = [
        _elevation_table(n, reach_breakdown(runs.runs[("paper", n)], PAPER_THRESHOLDS_MM)) for n in LINKS
    ]
    tables = (_reach_table(runs, settings), _timing_table(runs), *elevation)
    return Report(tables=tables, figures=_figures(runs, settings), summary=_summary(runs))
