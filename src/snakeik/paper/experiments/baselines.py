"""Table 5 / Figs. 12-13 figures for one IK method over the paper's workspace.

:func:`run_workspace` solves the paper's complete four-link (or two-link)
workspace, or a seeded subsample of it, with one method through
:func:`snakeik.solve`, and returns the paper's Table 5 columns as plain numbers:

* error bins ``e <= 1``, ``1 < e <= 3``, ``e > 3`` mm and success at 1 and 3 mm;
* mean +- sd iterations (population sd);
* time per target, three ways, because one batched call does not time targets
  one by one:

  - ``batch``: wall time of the one vectorized call divided by the targets;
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

import numpy as np

from snakeik.ik.registry import resolve_method, solve
from snakeik.ik.result import Status
from snakeik.model.presets import preset
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.workspace import QUICK_SEED, paper_workspace, subsample_indices

__all__ = ["ERROR_EDGES_MM", "PAPER_ROW", "TIME_EDGES_S", "run_workspace"]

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


def _bins(values: np.ndarray, edges, labels) -> dict:
    lo, hi = edges
    return {
        labels[0]: int(np.count_nonzero(values <= lo)),
        labels[1]: int(np.count_nonzero((values > lo) & (values <= hi))),
        labels[2]: int(np.count_nonzero(values > hi)),
    }


def _error_bins(err):
    return _bins(err, ERROR_EDGES_MM, ("le_1mm", "1_to_3mm", "gt_3mm"))


def _time_bins(t):
    return _bins(t, TIME_EDGES_S, ("le_0.1s", "0.1_to_1s", "gt_1s"))


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _paper_row(method: str, n_links: int):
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


def _single_timing(robot, targets, method, options, sample_idx):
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
    return np.array(seconds), np.array(iters)


def run_workspace(
    method: str,
    n_links: int = 4,
    subsample: int | None = None,
    seed: int = QUICK_SEED,
    *,
    timing_sample: int = 50,
    **options,
) -> dict:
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
        ``fraction_converged_by_single_time`` (the single-call fit); ``paper`` (the paper's Table 5 row for this method, or None).

    Examples
    --------
    >>> from snakeik.paper.experiments.baselines import run_workspace
    >>> out = run_workspace("dls", subsample=200, timing_sample=0)
    >>> out["n_targets"], sum(out["error_bins"].values())
    (200, 200)
    """
    name = resolve_method(method)
    if n_links not in (2, 4):
        raise ValueError(f"n_links must be 2 or 4 (the paper's workspaces), got {n_links!r}")
    robot = preset(f"paper-{n_links}link")
    _, targets = paper_workspace(robot)
    if subsample is not None:
        if isinstance(subsample, bool) or not isinstance(subsample, (int, np.integer)) or subsample < 1:
            raise ValueError(f"subsample must be a positive integer or None, got {subsample!r}")
        targets = targets[subsample_indices(len(targets), int(subsample), seed)]
    if (
        isinstance(timing_sample, bool)
        or not isinstance(timing_sample, (int, np.integer))
        or timing_sample < 0
    ):
        raise ValueError(f"timing_sample must be an integer >= 0, got {timing_sample!r}")
    N = len(targets)

    t0 = time.perf_counter()
    res = solve(robot, targets, method=name, **options)
    wall = time.perf_counter() - t0

    err, it = res.error_mm, res.iterations
    conv = res.status == Status.CONVERGED
    amort = np.asarray(res.extras["time_s"]) if "time_s" in res.extras else np.full(N, wall / N)

    # Fig. 13 style curves.
    max_it = int(it.max()) if N else 0
    ks = np.unique(np.concatenate([[0], np.round(np.geomspace(1, max_it + 1, 60)) - 1, [max_it]]).astype(int))
    frac_k = [float(np.count_nonzero(conv & (it <= k)) / N) for k in ks]

    def by_time(t):
        grid = np.geomspace(max(float(t.min()), 1e-9) / 2, max(float(t.max()), 1e-9), 60)
        return grid.tolist(), [float(np.count_nonzero(conv & (t <= g)) / N) for g in grid]

    finished = np.asarray(res.extras["finished_s"]) if "finished_s" in res.extras else np.full(N, wall)
    agrid, frac_a = by_time(amort)
    bgrid, frac_b = by_time(finished)

    single = None
    sgrid, frac_s = [], []
    if timing_sample:
        idx = subsample_indices(N, int(timing_sample), seed + 1)
        sec, sit = _single_timing(robot, targets, name, options, idx)
        if np.ptp(sit) > 0:
            slope, icpt = np.polyfit(sit, sec, 1)
        else:
            icpt, slope = 0.0, float(sec.mean() / max(int(sit[0]), 1))
        est = icpt + slope * it
        single = {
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
        sgrid, frac_s = by_time(est)

    status_counts = {s.name: int(np.count_nonzero(res.status == s)) for s in Status if s.name != "CONVERGED"}
    return {
        "method": name,
        "n_links": n_links,
        "n_targets": N,
        "subsample": subsample,
        "seed": seed,
        "options": {k: _jsonable(v) for k, v in options.items()},
        "tolerance_mm": float(res.tolerance_mm),
        "error_bins": _error_bins(err),
        "success_1mm": float(np.count_nonzero(err <= 1.0) / N),
        "success_3mm": float(np.count_nonzero(err <= 3.0) / N),
        "converged": float(np.count_nonzero(conv) / N),
        "status_counts": status_counts,
        "iterations_mean": float(it.mean()),
        "iterations_sd": float(it.std()),
        "iterations_max": max_it,
        "error_mm": {"max": float(err.max()), "median": float(np.median(err)), "mean": float(err.mean())},
        "batch_wall_s": wall,
        "time_per_target_s": wall / N,
        "amortized": {
            "mean_s": float(amort.mean()),
            "max_s": float(amort.max()),
            "time_bins": _time_bins(amort),
        },
        "single": single,
        "curve": {
            "iterations": ks.tolist(),
            "fraction_converged": frac_k,
            "batch_elapsed_s": bgrid,
            "fraction_converged_by_batch_time": frac_b,
            "amortized_s": agrid,
            "fraction_converged_by_amortized_time": frac_a,
            "single_time_s": sgrid,
            "fraction_converged_by_single_time": frac_s,
        },
        "paper": _paper_row(name, n_links),
    }
