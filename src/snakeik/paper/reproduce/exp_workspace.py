"""Table 4 / Fig. 11: reach over the paper's complete workspaces, at 1 mm and 3 mm.

Workspaces (``snakeik.paper.workspace``): two-link, each joint on 441 values over
[-pi, pi) (441^2 = 194,481 targets); four-link, each joint in {-3.0, ..., 3.0}
(21^4 = 194,481).  Targets are the FK of the grid, so all are reachable by
construction: whatever a method misses is the method's shortfall.  The paper
method's counts and breakdowns come from
:func:`snakeik.paper.experiments.paper_tables.workspace_reach`.
"""

from __future__ import annotations

from snakeik.model.tolerances import PAPER_THRESHOLDS_MM
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.reproduce.context import WORKSPACE_SIZE, Report, Settings
from snakeik.paper.reproduce.sweep import workspace_run, workspace_targets
from snakeik.paper.reproduce.tables import Table

NAME = "workspace"
TITLE = "Table 4 / Fig. 11: complete-workspace reachability"
METHODS = (("paper", "paper method"), ("exact", "exact"))
INTERVAL = {2: "0.01425", 4: "0.3"}


def _paper_rows():
    """(links, threshold) -> (reached, percent) from Table 4."""
    out = {}
    for r in paper_data.table4():
        n = 2 if r["configuration"].startswith("two") else 4
        out[(n, float(r["error_threshold_mm"]))] = (
            int(r["points_reached"]),
            float(r["reachability_percent"]),
        )
    return out


def run(settings: Settings) -> Report:
    from snakeik.paper.experiments.paper_tables import workspace_reach

    paper = _paper_rows()
    n_eval = len(settings.workspace_indices())
    runs, reached = {}, {}
    for m, _ in METHODS:
        for n in (2, 4):
            runs[(m, n)] = workspace_run(settings, n, m)  # per-target errors, for Fig. 11
            reached[(m, n)] = {thr: runs[(m, n)].reached(thr) for thr in PAPER_THRESHOLDS_MM}
    reach = {}
    # the paper method's own reach analysis (counts, and breakdowns by elevation and distance)
    for n in (2, 4):
        reach[n] = workspace_reach(
            n, PAPER_THRESHOLDS_MM, None if n_eval == WORKSPACE_SIZE else n_eval, seed=settings.seed
        )
        reached[("paper", n)] = {r["threshold_mm"]: r["reached"] for r in reach[n]["reach"]}
    rows = []
    for n in (2, 4):
        for thr in PAPER_THRESHOLDS_MM:
            p = paper.get((n, thr))  # None: the paper printed no 2-link row at 3 mm
            row = [f"{n}-link", INTERVAL[n], thr, p[0] if p else None, p[1] if p else None, n_eval]
            for m, _ in METHODS:
                k = reached[(m, n)][thr]
                row += [k, 100.0 * k / n_eval]
            rows.append(row)
    columns = ["module", "interval (rad)", "threshold (mm)", "reached: paper", "% paper", "targets: ours"]
    for _, label in METHODS:
        columns += [f"reached: {label}", f"% {label}"]
    timing_rows = [
        (
            f"{n}-link",
            label,
            runs[(m, n)].n,
            runs[(m, n)].wall_s,
            1e6 * runs[(m, n)].wall_s / max(runs[(m, n)].n, 1),
        )
        for m, label in METHODS
        for n in (2, 4)
    ]
    digits = {c: ".2f" for c in columns if c.startswith("%")} | {"threshold (mm)": "g"}
    scope = (
        f"all {WORKSPACE_SIZE:,} targets"
        if n_eval == WORKSPACE_SIZE
        else f"a seeded subsample of {n_eval:,} of the {WORKSPACE_SIZE:,} targets (seed {settings.seed})"
    )
    table = Table(
        name="table4_workspace",
        title="Table 4 — complete-workspace reachability: paper vs ours",
        columns=columns,
        rows=rows,
        digits=digits,
        notes=(
            f"Ours over {scope}. The paper printed no 2-link row at 3 mm.",
            "The paper method here is our faithful implementation of the printed equations "
            "(see docs/); the exact solver is snakeik's default.",
        ),
    )
    timing = Table(
        name="table4_timing",
        title="Table 4 — batch wall time (ours)",
        columns=("module", "method", "targets", "batch wall (s)", "µs per target (batch)"),
        rows=timing_rows,
        digits={"batch wall (s)": 3, "µs per target (batch)": 3},
        timing={"batch wall (s)", "µs per target (batch)"},
        notes=(
            "Vectorized batches through `snakeik.solve` on this machine; per-target figures are "
            "the batch wall time divided by the number of targets.",
        ),
    )
    tables = [table, timing]
    for n, r in reach.items():
        tables.append(
            Table(
                name=f"table4_paper_method_by_elevation_{n}link",
                title=f"Table 4 — paper method, {n}-link: reach by target elevation |z| (ours)",
                columns=("|z| from (mm)", "|z| to (mm)", "targets", "% ≤ 1 mm", "% ≤ 3 mm"),
                rows=[
                    (b["lo_mm"], b["hi_mm"], b["n"], b.get("percent_1mm"), b.get("percent_3mm"))
                    for b in r["by_z"]
                    if b["n"]
                ],
                digits={"|z| from (mm)": "g", "|z| to (mm)": "g", "% ≤ 1 mm": ".2f", "% ≤ 3 mm": ".2f"},
                notes=(
                    "From `snakeik.paper.experiments.paper_tables.workspace_reach`; the paper attributes its "
                    'misses to "the mid-horizontal boundaries" of the workspace.',
                ),
            )
        )
    figures = []
    if settings.figures:
        from snakeik.paper.reproduce.figures import fig11_scatter

        for m, label in METHODS:
            panels = [
                {
                    "title": f"{n}-link, {label}: within 1 mm",
                    "targets": workspace_targets(settings, n)[1],
                    "reached": runs[(m, n)].error_mm <= 1.0,
                }
                for n in (2, 4)
            ]
            figures.append(fig11_scatter(panels, settings.out / f"fig11_reach_{m}.png", seed=settings.seed))
    summary = []
    for m, label in METHODS:
        parts = []
        for n in (2, 4):
            for thr in PAPER_THRESHOLDS_MM:
                p = paper.get((n, thr))
                ours = f"{100.0 * reached[(m, n)][thr] / n_eval:.2f}%"
                parts.append(f"{n}-link ≤{thr:g} mm {ours}" + (f" (paper {p[1]:.2f}%)" if p else ""))
        summary.append(f"- {label}: " + "; ".join(parts))
    return Report(tables=tuple(tables), figures=tuple(figures), summary=tuple(summary))
