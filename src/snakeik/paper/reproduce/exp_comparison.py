"""Table 5 / Figs. 12-13: every method over the four-link workspace.

Accuracy and iterations come from one vectorized batch per method over the
run's share of the 21^4 workspace (deterministic).  Times come from single
:func:`snakeik.solve` calls on a seeded subsample of those targets -- the
paper's "total execution time ... for a single point-to-point movement" -- and
are reported twice: in the paper's bins (0.1 s, 1 s; Matlab R2014a on a 2013
Core i3 desktop) and in finer bins (µs / ms) that separate our methods.
Accuracy, iterations, batch and amortized times come from
:func:`snakeik.paper.experiments.baselines.run_workspace`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from snakeik._progress import progress
from snakeik.model.presets import preset
from snakeik.paper import printed_tables
from snakeik.paper.reproduce.context import WORKSPACE_SIZE, Report, Settings
from snakeik.paper.reproduce.sweep import SingleCalls, bin_counts, convergence_curve, time_single_calls
from snakeik.paper.reproduce.tables import Table

NAME = "comparison"
TITLE = "Table 5 / Figs. 12–13: all methods on the four-link workspace"

#: (our method name, label, the paper's Table 5 row key or None)
METHODS = (
    ("paper", "paper method (geometric)", "proposed_geometric"),
    ("exact", "exact (snakeik)", None),
    ("svd-dls", "Jacobian SVD-DLS", "jacobian_svd_dls"),
    ("dls", "Jacobian DLS", "jacobian_dls"),
    ("jacobian-transpose", "Jacobian transpose", "jacobian_transpose"),
    ("ccd", "CCD", "ccd"),
    ("fabrik", "FABRIK", "fabrik"),
)
ERROR_EDGES_MM = (1.0, 3.0)
PAPER_TIME_EDGES_S = (0.1, 1.0)
#: Finer bins (s): 10 µs, 100 µs, 1 ms, 10 ms, 100 ms.
FINE_TIME_EDGES_S = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1)
FINE_TIME_LABELS = ("≤10 µs", "10–100 µs", "0.1–1 ms", "1–10 ms", "10–100 ms", ">100 ms")


@dataclass(frozen=True)
class _PaperRow:
    """One method's row of the paper's Table 5."""

    bins: tuple[int, int, int]
    time_bins: tuple[int, int, int]
    iterations: tuple[float, float]  # mean, sd

    @property
    def percent_1mm(self) -> float:
        return 100.0 * self.bins[0] / WORKSPACE_SIZE


def _paper_rows() -> dict[str, _PaperRow]:
    return {
        r["method"]: _PaperRow(
            bins=(int(r["e_le_1mm"]), int(r["e_1_to_3mm"]), int(r["e_gt_3mm"])),
            time_bins=(int(r["t_le_0.1s"]), int(r["t_0.1_to_1s"]), int(r["t_gt_1s"])),
            iterations=(float(r["mean_iterations"]), float(r["iterations_sd"])),
        )
        for r in printed_tables.table5()
    }


def _bin_remark(single: dict[str, SingleCalls]) -> str:
    """What the 0.1 s bin says about our timings (computed, not assumed)."""
    slow = [m for m, s in single.items() if s.seconds.max() > PAPER_TIME_EDGES_S[0]]
    if not slow:
        return (
            "On this machine every timed call of every method finished within 0.1 s, so these "
            "bins cannot tell our methods apart — see the finer bins."
        )
    return f"Methods with calls over 0.1 s here: {', '.join(slow)}; the finer bins give the detail."


def _pct(counts: list[int] | tuple[int, ...], total: int) -> list[float]:
    return [100.0 * c / total for c in counts] if total else [np.nan] * len(counts)


@dataclass(frozen=True)
class _Measured:
    """Per method: the Table 5 figures of its workspace run and its single-call timings."""

    batch: dict[str, dict[str, Any]]
    single: dict[str, SingleCalls]
    n_targets: int
    n_timed: int


def _measure(settings: Settings) -> _Measured:
    """Each method's (cached) workspace run, and single calls on the seeded timing subsample."""
    from snakeik.paper.experiments.baselines import workspace_figures

    robot = preset("paper-4link")
    targets = settings.workspace(4, "paper").targets
    timing_idx = settings.timing_indices(len(targets))
    batch, single = {}, {}
    for m, _, _ in progress(
        METHODS,
        total=len(METHODS),
        desc="Table 5 methods",
        disable=None if settings.show_progress is None else not settings.show_progress,
    ):
        # accuracy, iterations, batch and amortized times: the run shared with Table 4
        batch[m] = workspace_figures(settings.workspace(4, m), timing_sample=0)
        # per-call latency on the seeded timing subsample (the paper's "single point-to-point movement")
        single[m] = time_single_calls(
            robot,
            targets[timing_idx],
            m,
            desc=f"{m}: single-call timing",
            show_progress=settings.show_progress,
        )
    return _Measured(batch, single, len(targets), len(timing_idx))


def _scope(n_eval: int, settings: Settings) -> str:
    if n_eval == WORKSPACE_SIZE:
        return f"all {WORKSPACE_SIZE:,} targets"
    return (
        f"a seeded subsample of {n_eval:,} of the {WORKSPACE_SIZE:,} targets (seed {settings.seed}); "
        f"the paper's counts are over all {WORKSPACE_SIZE:,}, so compare the percentages"
    )


def _accuracy_table(measured: _Measured, settings: Settings) -> Table:
    """Table 5's error bins and iterations, paper vs ours."""
    paper = _paper_rows()
    acc_rows = []
    for m, label, key in METHODS:
        p = paper.get(key) if key else None  # None: the paper had no such method (our exact solver)
        b = measured.batch[m]
        pb: tuple[int | None, ...] = p.bins if p else (None, None, None)
        ob = [b["error_bins"][k] for k in ("le_1mm", "1_to_3mm", "gt_3mm")]
        p_it = f"{p.iterations[0]:g} ± {p.iterations[1]:g}" if p else None
        o_it = f"{b['iterations_mean']:.2f} ± {b['iterations_sd']:.1f}"
        p_pct = p.percent_1mm if p else None
        o_pct = 100.0 * ob[0] / b["n_targets"]
        acc_rows.append(
            (label, pb[0], ob[0], pb[1], ob[1], pb[2], ob[2], p_pct, o_pct, p_it, o_it, b["tolerance_mm"])
        )
    scope = _scope(measured.n_targets, settings)
    return Table(
        name="table5_accuracy",
        title="Table 5 — error bins and iterations, four-link workspace: paper vs ours",
        columns=(
            "method",
            "e ≤ 1 mm: paper",
            "e ≤ 1 mm: ours",
            "1 < e ≤ 3: paper",
            "1 < e ≤ 3: ours",
            "e > 3 mm: paper",
            "e > 3 mm: ours",
            "% ≤ 1 mm: paper",
            "% ≤ 1 mm: ours",
            "iterations: paper",
            "iterations: ours",
            "our tolerance (mm)",
        ),
        rows=acc_rows,
        digits={"% ≤ 1 mm: paper": ".2f", "% ≤ 1 mm: ours": ".2f", "our tolerance (mm)": 3},
        notes=(
            f"Ours over {scope}. Iterations are mean ± sd (population sd). Baselines use the paper's "
            "profile (gain 1, damping 1, at most 500 iterations, start at the zero pose) as their "
            "defaults; each stops at its own tolerance, shown in the last column.",
        ),
    )


def _time_paper_table(measured: _Measured) -> Table:
    """Table 5's time bins (the paper's 0.1 s / 1 s), paper vs ours."""
    paper = _paper_rows()
    paper_time_rows = []
    for m, label, key in METHODS:
        p = paper.get(key) if key else None
        s = measured.single[m]
        pt: list[float | None] = list(_pct(p.time_bins, WORKSPACE_SIZE)) if p else [None, None, None]
        ot = _pct(bin_counts(s.seconds, PAPER_TIME_EDGES_S), s.seconds.size)
        paper_time_rows.append((label, pt[0], ot[0], pt[1], ot[1], pt[2], ot[2]))
    single, timing_idx = measured.single, range(measured.n_timed)
    return Table(
        name="table5_time_paper_bins",
        title="Table 5 — time per target in the paper's bins (% of targets)",
        columns=(
            "method",
            "t ≤ 0.1 s: paper",
            "t ≤ 0.1 s: ours",
            "0.1 < t ≤ 1 s: paper",
            "0.1 < t ≤ 1 s: ours",
            "t > 1 s: paper",
            "t > 1 s: ours",
        ),
        rows=paper_time_rows,
        digits={
            c: ".2f"
            for c in (
                "t ≤ 0.1 s: paper",
                "t ≤ 0.1 s: ours",
                "0.1 < t ≤ 1 s: paper",
                "0.1 < t ≤ 1 s: ours",
                "t > 1 s: paper",
                "t > 1 s: ours",
            )
        },
        timing={"t ≤ 0.1 s: ours", "0.1 < t ≤ 1 s: ours", "t > 1 s: ours"},
        notes=(
            "The paper's bins were set for Matlab R2014a on a 2013 Core i3-3420 desktop. "
            + _bin_remark(single)
            + " Ours: single `snakeik.solve` calls on "
            f"{len(timing_idx):,} seeded targets per method (the paper's percentages are of "
            f"all {WORKSPACE_SIZE:,}).",
        ),
    )


def _time_fine_table(measured: _Measured) -> Table:
    """Single-call times in finer bins (ours), with the batch and amortized times per target."""
    fine_rows = []
    for m, label, _ in METHODS:
        s, b = measured.single[m], measured.batch[m]
        fine = _pct(bin_counts(s.seconds, FINE_TIME_EDGES_S), s.seconds.size)
        fine_rows.append(
            (
                label,
                s.seconds.size,
                1e6 * np.median(s.seconds),
                1e6 * np.percentile(s.seconds, 99),
                1e6 * s.seconds.max(),
                *fine,
                1e6 * b["time_per_target_s"],
                1e6 * b["amortized"]["mean_s"],
            )
        )
    return Table(
        name="table5_time_fine_bins",
        title="Table 5 — time per target in finer bins (ours, % of timed calls)",
        columns=(
            "method",
            "timed calls",
            "median (µs)",
            "p99 (µs)",
            "max (µs)",
            *FINE_TIME_LABELS,
            "batch µs/target",
            "amortized µs/target",
        ),
        rows=fine_rows,
        digits={
            c: 3 for c in ("median (µs)", "p99 (µs)", "max (µs)", "batch µs/target", "amortized µs/target")
        }
        | {c: ".1f" for c in FINE_TIME_LABELS},
        timing={
            "median (µs)",
            "p99 (µs)",
            "max (µs)",
            "batch µs/target",
            "amortized µs/target",
            *FINE_TIME_LABELS,
        },
        notes=(
            "Single-call wall times through the public API (Python, numpy) on this 2-core shared "
            "machine: noisy. `batch µs/target` is the vectorized batch wall time over the workspace "
            "share divided by its size (a throughput); `amortized µs/target` charges each target "
            "its share of every batched iteration it took part in "
            "(`snakeik.paper.experiments.baselines.run_workspace`).",
        ),
    )


def _figures(measured: _Measured, settings: Settings) -> tuple[Path, ...]:
    """Fig. 12 (accuracy bars) and Fig. 13 (convergence by time)."""
    if not settings.figures:
        return ()
    from snakeik.paper.reproduce.figures import fig12_accuracy, fig13_convergence

    paper = _paper_rows()
    batch, single = measured.batch, measured.single
    labels = [label for _, label, _ in METHODS]
    p_pct = [paper[k].percent_1mm if k in paper else np.nan for _, _, k in METHODS]
    o_pct = [100.0 * batch[m]["success_1mm"] for m, _, _ in METHODS]
    accuracy = fig12_accuracy(labels, p_pct, o_pct, settings.out / "fig12_accuracy.png")
    lo = min(float(x.seconds.min()) for x in single.values())
    hi = max(float(x.seconds.max()) for x in single.values())
    grid = np.geomspace(max(lo / 2, 1e-7), max(hi * 2, 2.0), 400)
    panels = [
        {
            "title": f"single calls, {measured.n_timed:,} seeded targets per method (measured)",
            "xlabel": "wall time of one snakeik.solve call (s)",
            "ylabel": "solved within 1 mm (%)",
            "curves": {
                label: (grid, convergence_curve(single[m].seconds, single[m].error_mm, 1.0, grid))
                for m, label, _ in METHODS
            },
        },
        {
            "title": f"batched, amortized per target, {measured.n_targets:,} targets",
            "xlabel": "amortized time per target (s)",
            "ylabel": "converged, own tolerance (%)",
            "curves": {
                label: (
                    batch[m]["curve"]["amortized_s"],
                    100.0 * np.asarray(batch[m]["curve"]["fraction_converged_by_amortized_time"]),
                )
                for m, label, _ in METHODS
            },
        },
    ]
    return (accuracy, fig13_convergence(panels, settings.out / "fig13_convergence.png"))


def _summary(measured: _Measured) -> tuple[str, ...]:
    paper = _paper_rows()
    lines = []
    for m, label, key in METHODS:
        b, s = measured.batch[m], measured.single[m]
        p = paper.get(key) if key else None
        paper_txt = f" (paper {p.percent_1mm:.2f}%)" if p else ""
        lines.append(
            f"- {label}: {100.0 * b['success_1mm']:.2f}% within 1 mm{paper_txt}, "
            f"{b['iterations_mean']:.2f} iterations, median single call "
            f"{1e6 * np.median(s.seconds):.0f} µs"
        )
    return tuple(lines)


def run(settings: Settings) -> Report:
    measured = _measure(settings)
    tables = (_accuracy_table(measured, settings), _time_paper_table(measured), _time_fine_table(measured))
    return Report(tables=tables, figures=_figures(measured, settings), summary=_summary(measured))
