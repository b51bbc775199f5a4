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

import numpy as np

from snakeik._progress import progress
from snakeik.model.presets import preset
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.reproduce.context import WORKSPACE_SIZE, Report, Settings
from snakeik.paper.reproduce.sweep import bin_counts, convergence_curve, time_single_calls, workspace_targets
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


def _paper_rows() -> dict:
    out = {}
    for r in paper_data.table5():
        out[r["method"]] = {
            "bins": [int(r["e_le_1mm"]), int(r["e_1_to_3mm"]), int(r["e_gt_3mm"])],
            "time_bins": [int(r["t_le_0.1s"]), int(r["t_0.1_to_1s"]), int(r["t_gt_1s"])],
            "iter": (float(r["mean_iterations"]), float(r["iterations_sd"])),
        }
    return out


def _bin_remark(single) -> str:
    """What the 0.1 s bin says about our timings (computed, not assumed)."""
    slow = [m for m, s in single.items() if s.seconds.max() > PAPER_TIME_EDGES_S[0]]
    if not slow:
        return (
            "On this machine every timed call of every method finished within 0.1 s, so these "
            "bins cannot tell our methods apart — see the finer bins."
        )
    return f"Methods with calls over 0.1 s here: {', '.join(slow)}; the finer bins give the detail."


def _pct(counts, total):
    return [100.0 * c / total for c in counts] if total else [np.nan] * len(counts)


def run(settings: Settings) -> Report:
    from snakeik.paper.experiments.baselines import run_workspace

    paper = _paper_rows()
    robot = preset("paper-4link")
    _, targets = workspace_targets(settings, 4)
    timing_idx = settings.timing_indices(len(targets))
    batch, single = {}, {}
    subsample = None if len(targets) == WORKSPACE_SIZE else len(targets)
    for m, label, _ in progress(
        METHODS,
        total=len(METHODS),
        desc="Table 5 methods",
        disable=None if settings.show_progress is None else not settings.show_progress,
    ):
        # accuracy, iterations, batch and amortized times: the baselines' experiment function
        batch[m] = run_workspace(m, n_links=4, subsample=subsample, seed=settings.seed, timing_sample=0)
        # per-call latency on the seeded timing subsample (the paper's "single point-to-point movement")
        single[m] = time_single_calls(
            robot,
            targets[timing_idx],
            m,
            desc=f"{m}: single-call timing",
            show_progress=settings.show_progress,
        )

    acc_rows, paper_time_rows, fine_rows = [], [], []
    for m, label, key in METHODS:
        p = paper.get(key)  # None: the paper had no such method (our exact solver)
        b = batch[m]
        pb = p["bins"] if p else [None] * 3
        ob = [b["error_bins"][k] for k in ("le_1mm", "1_to_3mm", "gt_3mm")]
        p_pct = 100.0 * pb[0] / WORKSPACE_SIZE if p else None
        o_pct = 100.0 * ob[0] / b["n_targets"]
        p_it = f"{p['iter'][0]:g} ± {p['iter'][1]:g}" if p else None
        o_it = f"{b['iterations_mean']:.2f} ± {b['iterations_sd']:.1f}"
        acc_rows.append(
            (label, pb[0], ob[0], pb[1], ob[1], pb[2], ob[2], p_pct, o_pct, p_it, o_it, b["tolerance_mm"])
        )
        s = single[m]
        pt = _pct(p["time_bins"], WORKSPACE_SIZE) if p else [None] * 3
        ot = _pct(bin_counts(s.seconds, PAPER_TIME_EDGES_S), s.seconds.size)
        paper_time_rows.append((label, pt[0], ot[0], pt[1], ot[1], pt[2], ot[2]))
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

    n_eval = len(targets)
    scope = (
        f"all {WORKSPACE_SIZE:,} targets"
        if n_eval == WORKSPACE_SIZE
        else f"a seeded subsample of {n_eval:,} of the {WORKSPACE_SIZE:,} targets (seed {settings.seed}); "
        f"the paper's counts are over all {WORKSPACE_SIZE:,}, so compare the percentages"
    )
    accuracy = Table(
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
    time_paper = Table(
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
    time_fine = Table(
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

    figures = []
    if settings.figures:
        from snakeik.paper.reproduce.figures import fig12_accuracy, fig13_convergence

        labels = [label for _, label, _ in METHODS]
        p_pct = [
            100.0 * paper[k]["bins"][0] / WORKSPACE_SIZE if k in paper else np.nan for _, _, k in METHODS
        ]
        o_pct = [100.0 * batch[m]["success_1mm"] for m, _, _ in METHODS]
        figures.append(fig12_accuracy(labels, p_pct, o_pct, settings.out / "fig12_accuracy.png"))
        lo = min(float(x.seconds.min()) for x in single.values())
        hi = max(float(x.seconds.max()) for x in single.values())
        grid = np.geomspace(max(lo / 2, 1e-7), max(hi * 2, 2.0), 400)
        panels = [
            {
                "title": f"single calls, {len(timing_idx):,} seeded targets per method (measured)",
                "xlabel": "wall time of one snakeik.solve call (s)",
                "ylabel": "solved within 1 mm (%)",
                "curves": {
                    label: (grid, convergence_curve(single[m].seconds, single[m].error_mm, 1.0, grid))
                    for m, label, _ in METHODS
                },
            },
            {
                "title": f"batched, amortized per target, {len(targets):,} targets",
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
        figures.append(fig13_convergence(panels, settings.out / "fig13_convergence.png"))

    summary = []
    for m, label, key in METHODS:
        b, s = batch[m], single[m]
        p = paper.get(key)
        paper_txt = f" (paper {100.0 * p['bins'][0] / WORKSPACE_SIZE:.2f}%)" if p else ""
        summary.append(
            f"- {label}: {100.0 * b['success_1mm']:.2f}% within 1 mm{paper_txt}, "
            f"{b['iterations_mean']:.2f} iterations, median single call "
            f"{1e6 * np.median(s.seconds):.0f} µs"
        )
    return Report(tables=(accuracy, time_paper, time_fine), figures=tuple(figures), summary=tuple(summary))
