"""Table 5 / Figs. 12-13 figures for one IK method over the paper's workspace.

:func:`run_workspace` solves the paper's complete four-link (or two-link)
workspace, or a seeded subsample of it, with one method through
:func:`snakeik.paper.workspace.solve_workspace`, and returns the paper's Table 5
columns as plain numbers (:func:`workspace_figures` computes them from a run
already solved, as ``snakeik reproduce`` does):

* error bins ``e <= 1``, ``1 < e <= 3``, ``e > 3`` mm and success at 1 and 3 mm;
* mean +- sd iterations (population sd);
* time per target, three ways, because one batched call does not time targets
  one by one:

  - ``batch``: wall time of the vectorized batch divided by the targets;
  - ``amortized``: per target, the wall time of every iteration it took part in
    divided by the number of targets in that iteration (``extras["time_s"]`` of
    the iterative baselines; other methods get ``batch``);
  - ``single``: ``timing_sample`` targets solved by separate single-target calls
    and timed one by one (what the paper timed: one point-to-point movement), a
    least-squares fit ``t = t0 + t_iter * iterations`` to them, and that fit applied
    to every target's iteration count (``single.estimated_time_bins``);

* convergence curves (Fig. 13): the fraction of targets converged (status
  ``CONVERGED``/``REACHED``) after ``k`` iterations and by elapsed time.

No files are read or written; the result is JSON-serialisable.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.registry import resolve_method, solve
from snakeik.ik.result import Status
from snakeik.model.robot import Robot
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.workspace import QUICK_SEED, WorkspaceRun, paper_robot, solve_workspace, subsample_indices

__all__ = ["ERROR_EDGES_MM", "PAPER_ROW", "TIME_EDGES_S", "run_workspace", "workspace_figures"]

#: Our method name -> the paper's Table 5 row key (``paper_data.table5()``).
PAPER_ROW = {
    "paper": "proposed_geometric",
    "svd-dls": "jacobian_svd_dls",
    "dls": "jacobian_dls",
    "jacobian-transpose": "jacobian_transpose",
    "ccd": "ccd",
    "fabrik": "fabrik",
}
#: Table 5 error-bin edges, mm.
ERROR_EDGES_MM = (1.0, 3.0)
#: Table 5 time-bin edges, s.
TIME_EDGES_S = (0.1, 1.0)


def _bins(
    values: NDArray[np.float64], edges: tuple[float, float], labels: tuple[str, str, str]
) -> dict[str, int]:
    lo, hi = edges
    return {
        labels[0]: int(np.count_nonzero(values <= lo)),
        labels[1]: int(np.count_nonzero((values > lo) & (values <= hi))),
        labels[2]: int(np.count_nonzero(values > hi)),
    }


def _error_bins(err: NDArray[np.float64]) -> dict[str, int]:
    return _bins(err, ERROR_EDGES_MM, ("le_1mm", "1_to_3mm", "gt_3mm"))


def _time_bins(t: NDArray[np.float64]) -> dict[str, int]:
    return _bins(t, TIME_EDGES_S, ("le_0.1s", "0.1_to_1s", "gt_1s"))


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _paper_row(method: str, n_links: int) -> dict[str, float] | None:
    key = PAPER_ROW.get(method)
    if key is None or n_links != 4:
        return None
    for row in paper_data.table5():
        if row["method"] == key:
            return {
                "e_le_1mm": int(row["e_le_1mm"]),
                "e_1_to_3mm": int(row["e_1_to_3mm"]),
                "e_gt_3mm": int(row["e_gt_3mm"]),
                "t_le_0.1s": int(row["t_le_0.1s"]),
                "t_0.1_to_1s": int(row["t_0.1_to_1s"]),
                "t_gt_1s": int(row["t_gt_1s"]),
                "mean_iterations": float(row["mean_iterations"]),
                "iterations_sd": float(row["iterations_sd"]),
            }
    return None


@dataclass(frozen=True)
class _SingleCalls:
    """Wall time (s) and iterations of separate one-target calls."""

    seconds: NDArray[np.float64]
    iterations: NDArray[np.int_]


def _single_timing(
    robot: Robot,
    targets: NDArray[np.float64],
    method: str,
    options: Mapping[str, Any],
    sample_idx: NDArray[np.intp],
) -> _SingleCalls:
    """Wall time of separate one-target calls (s) and their iteration counts."""
    opts = dict(options)
    per_target_q0 = "q0" in opts and np.ndim(opts["q0"]) == 2 and np.shape(opts["q0"])[0] == len(targets)
    seconds, iters = [], []
    for j in sample_idx:
        if per_target_q0:
            opts["q0"] = np.asarray(options["q0"])[j]
        t0 = time.perf_counter()
        res = solve(robot, targets[j], method=method, **opts)
        seconds.append(time.perf_counter() - t0)
        iters.append(int(res.iterations))
    return _SingleCalls(np.array(seconds), np.array(iters, dtype=int))


@dataclass(frozen=True)
class _TimeCurve:
    """Fraction of targets converged by each time of ``grid_s``."""

    grid_s: list[float]
    fraction: list[float]


def _by_time(t: NDArray[np.float64], converged: NDArray[np.bool_]) -> _TimeCurve:
    n = converged.size
    grid = np.geomspace(max(float(t.min()), 1e-9) / 2, max(float(t.max()), 1e-9), 60)
    return _TimeCurve(grid.tolist(), [float(np.count_nonzero(converged & (t <= g)) / n) for g in grid])


@dataclass(frozen=True)
class _SingleFit:
    """Single-call timings, the fit ``t = t0 + t_iter * iterations`` and its curve."""

    summary: dict[str, Any] | None
    curve: _TimeCurve


def _single_fit(run: WorkspaceRun, converged: NDArray[np.bool_], timing_sample: int, seed: int) -> _SingleFit:
    """Time ``timing_sample`` one-target calls and apply the fit to every target's iterations."""
    if not timing_sample:
        return _SingleFit(None, _TimeCurve([], []))
    b = run.batch
    idx = subsample_indices(run.n, int(timing_sample), seed + 1)
    calls = _single_timing(paper_robot(run.n_links), run.targets, b.method, b.options, idx)
    sec, sit = calls.seconds, calls.iterations
    if np.ptp(sit) > 0:
        slope, icpt = np.polyfit(sit, sec, 1)
    else:
        icpt, slope = 0.0, float(sec.mean() / max(int(sit[0]), 1))
    est = icpt + slope * b.iterations
    summary = {
        "n": len(sec),
        "mean_s": float(sec.mean()),
        "median_s": float(np.median(sec)),
        "max_s": float(sec.max()),
        "fit_t0_s": float(icpt),
        "fit_per_iteration_s": float(slope),
        "time_bins": _time_bins(sec),
        "estimated_mean_s": float(est.mean()),
        "estimated_time_bins": _time_bins(est),
    }
    return _SingleFit(summary, _by_time(est, converged))


def _iteration_curve(iterations: NDArray[np.int_], converged: NDArray[np.bool_]) -> dict[str, list[Any]]:
    """Fig. 13 by iterations: fraction converged after ``k`` iterations, k on a log grid."""
    n = iterations.size
    max_it = int(iterations.max()) if n else 0
    ks = np.unique(np.concatenate([[0], np.round(np.geomspace(1, max_it + 1, 60)) - 1, [max_it]]).astype(int))
    return {
        "iterations": ks.tolist(),
        "fraction_converged": [float(np.count_nonzero(converged & (iterations <= k)) / n) for k in ks],
    }


def workspace_figures(run: WorkspaceRun, *, timing_sample: int = 50) -> dict[str, Any]:
    """The Table 5 figures of one method's solved workspace (see :func:`run_workspace`).

    Parameters
    ----------
    run : WorkspaceRun
        From :func:`snakeik.paper.workspace.solve_workspace`.
    timing_sample : int
        Targets (drawn from the solved ones, seed ``run.seed + 1``) also solved and timed one
        call at a time; 0 skips single-call timing.
    """
    if (
        isinstance(timing_sample, bool)
        or not isinstance(timing_sample, (int, np.integer))
        or timing_sample < 0
    ):
        raise ValueError(f"timing_sample must be an integer >= 0, got {timing_sample!r}")
    b = run.batch
    N, wall = b.n, b.wall_s
    err, it = b.error_mm, b.iterations
    conv = b.status == Status.CONVERGED
    seed = run.seed
    amort = np.asarray(b.extras["time_s"]) if "time_s" in b.extras else np.full(N, wall / N)
    finished = np.asarray(b.extras["finished_s"]) if "finished_s" in b.extras else np.full(N, wall)
    by_amortized, by_batch = _by_time(amort, conv), _by_time(finished, conv)
    single = _single_fit(run, conv, timing_sample, seed)
    fits = _iteration_curve(it, conv)
    successes = run.reach(ERROR_EDGES_MM)
    return {
        "method": b.method,
        "n_links": run.n_links,
        "n_targets": N,
        "subsample": None if run.complete else N,
        "seed": seed,
        "options": {k: _jsonable(v) for k, v in b.options.items()},
        "tolerance_mm": float(b.tolerance_mm),
        "error_bins": _error_bins(err),
        "success_1mm": successes[0].fraction,
        "success_3mm": successes[1].fraction,
        "converged": float(np.count_nonzero(conv) / N),
        "status_counts": {
            s.name: int(np.count_nonzero(b.status == s)) for s in Status if s.name != "CONVERGED"
        },
        "iterations_mean": float(it.mean()),
        "iterations_sd": float(it.std()),
        "iterations_max": int(it.max()) if N else 0,
        "error_mm": {"max": float(err.max()), "median": float(np.median(err)), "mean": float(err.mean())},
        "batch_wall_s": wall,
        "time_per_target_s": wall / N,
        "amortized": {
            "mean_s": float(amort.mean()),
            "max_s": float(amort.max()),
            "time_bins": _time_bins(amort),
        },
        "single": single.summary,
        "curve": {
            **fits,
            "batch_elapsed_s": by_batch.grid_s,
            "fraction_converged_by_batch_time": by_batch.fraction,
            "amortized_s": by_amortized.grid_s,
            "fraction_converged_by_amortized_time": by_amortized.fraction,
            "single_time_s": single.curve.grid_s,
            "fraction_converged_by_single_time": single.curve.fraction,
        },
        "paper": _paper_row(b.method, run.n_links),
    }


def run_workspace(
    method: str,
    n_links: int = 4,
    subsample: int | None = None,
    seed: int = QUICK_SEED,
    *,
    timing_sample: int = 50,
    **options: Any,
) -> dict[str, Any]:
    """Solve the paper's workspace with ``method`` and return the Table 5 figures.

    Parameters
    ----------
    method : str
        Any :func:`snakeik.methods` name (e.g. ``"dls"``, ``"fabrik"``).
    n_links : int
        2 or 4: the ``paper-2link`` / ``paper-4link`` robot and its Table 4 grid
        (194,481 targets either way).
    subsample : int or None
        Solve a seeded random subsample of this many targets; ``None`` = all.
    seed : int
        Seed of the subsample (and, plus one, of the single-call timing sample).
    timing_sample : int
        Targets (drawn from the solved ones) also solved and timed one call at a
        time; 0 skips single-call timing.
    **options
        Passed to the method (e.g. ``max_iterations=500``, ``tol_mm=1e-3``).

    Returns
    -------
    dict
        ``method, n_links, n_targets, subsample, seed, options, tolerance_mm``;
        ``error_bins`` (counts ``le_1mm``, ``1_to_3mm``, ``gt_3mm``);
        ``success_1mm``, ``success_3mm`` (fractions), ``converged`` (fraction with
        status CONVERGED), ``status_counts``; ``iterations_mean``, ``iterations_sd``,
        ``iterations_max``; ``error_mm`` (max, median, mean); ``batch_wall_s``,
        ``time_per_target_s`` (batch wall / N); ``amortized`` (mean, max and
        ``time_bins`` of the amortized per-target times); ``single`` (or None):
        ``n``, ``mean_s``, ``median_s``, ``max_s``, ``fit_t0_s``, ``fit_per_iteration_s``,
        ``time_bins`` (of the timed calls), ``estimated_mean_s`` and
        ``estimated_time_bins`` (the fit applied to all N targets); ``curve``:
        ``iterations`` / ``fraction_converged``, ``batch_elapsed_s`` /
        ``fraction_converged_by_batch_time`` (elapsed wall time of the batched call
        when each target stopped), ``amortized_s`` /
        ``fraction_converged_by_amortized_time`` and ``single_time_s`` /
        ``fraction_converged_by_single_time`` (the single-call fit); ``paper`` (the paper's
        Table 5 row for this method, or None).

    Examples
    --------
    >>> from snakeik.paper.experiments.baselines import run_workspace
    >>> out = run_workspace("dls", subsample=200, timing_sample=0)
    >>> out["n_targets"], sum(out["error_bins"].values())
    (200, 200)
    """
    name = resolve_method(method)
    if (
        isinstance(timing_sample, bool)
        or not isinstance(timing_sample, (int, np.integer))
        or timing_sample < 0
    ):
        raise ValueError(f"timing_sample must be an integer >= 0, got {timing_sample!r}")
    run = solve_workspace(name, n_links, subsample, seed, options=options)
    out = workspace_figures(run, timing_sample=timing_sample)
    return out | {"subsample": subsample, "seed": seed}
