"""Run any registered IK method over many targets: batch accuracy and per-call timing.

This is the generic loop of the reproduction: it goes through
:func:`snakeik.solve` only, so a newly registered method is measured the same
way as the paper's.  Two measurements, kept apart because they answer different
questions:

* :func:`snakeik.paper.workspace.run_batch` solves all targets in vectorized chunks
  and records, per target, the tip error, iterations and status (deterministic),
  plus the wall time of the whole batch (a throughput, not a per-target latency);
  :meth:`Settings.workspace <snakeik.paper.reproduce.context.Settings.workspace>`
  runs it once per (method, workspace) and run;
* :func:`time_single_calls` solves a seeded subsample one target per call and
  records each call's wall time -- the paper's "response time ... for a single
  point-to-point movement" (its Table 5 time bins, Fig. 13).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik._progress import progress
from snakeik.ik.registry import resolve_method, solve
from snakeik.model.robot import Robot

__all__ = ["SingleCalls", "bin_counts", "convergence_curve", "time_single_calls"]


@dataclass(frozen=True)
class SingleCalls:
    """One :func:`snakeik.solve` call per target.

    Attributes
    ----------
    method : str
    seconds : ndarray, shape (K,)
        Wall time of each call, s (timing; varies between runs).
    error_mm : ndarray, shape (K,)
        Tip error of each call, mm (deterministic).
    """

    method: str
    seconds: NDArray[np.float64]
    error_mm: NDArray[np.float64]


def time_single_calls(
    robot: Robot,
    targets: ArrayLike,
    method: str,
    *,
    desc: str | None = None,
    show_progress: bool | None = None,
    options: Mapping[str, Any] | None = None,
) -> SingleCalls:
    """Time one public-API call per target of ``targets (K, 3)`` (mm), after one warm-up call."""
    method = resolve_method(method)
    opts = dict(options or {})
    pts = np.asarray(targets, dtype=float).reshape(-1, 3)
    secs = np.empty(len(pts))
    errs = np.empty(len(pts))
    if len(pts):
        solve(robot, pts[0], method=method, **opts)  # warm-up: imports, caches
    clock = time.perf_counter
    bar = progress(
        range(len(pts)),
        total=len(pts),
        desc=desc or f"{method} (single calls)",
        disable=None if show_progress is None else not show_progress,
    )
    for i in bar:
        t0 = clock()
        res = solve(robot, pts[i], method=method, **opts)
        secs[i] = clock() - t0
        errs[i] = float(res.error_mm)
    return SingleCalls(method, secs, errs)


def bin_counts(values: ArrayLike, edges: ArrayLike) -> list[int]:
    """Counts in the right-closed bins ``(-inf, e0], (e0, e1], ..., (e_last, inf)``.

    The paper's bins are right-closed: ``e <= 1``, ``1 < e <= 3``, ``e > 3`` (Table 5).
    """
    v = np.asarray(values, dtype=float).ravel()
    idx = np.searchsorted(np.asarray(edges, dtype=float), v, side="left")
    n_edges = np.asarray(edges).size
    return [int(c) for c in np.bincount(idx, minlength=n_edges + 1)]


def convergence_curve(
    seconds: ArrayLike, error_mm: ArrayLike, threshold_mm: float, grid_s: ArrayLike
) -> NDArray[np.float64]:
    """Percent of calls that both reached ``threshold_mm`` and finished within each time of ``grid_s``.

    The paper's Fig. 13 ("percentage convergence of IK methods with respect to time").
    """
    secs = np.asarray(seconds, dtype=float)
    ok = np.asarray(error_mm, dtype=float) <= threshold_mm
    grid = np.asarray(grid_s, dtype=float)
    if secs.size == 0:
        return np.zeros(grid.size)
    done = np.sort(secs[ok])
    return 100.0 * np.searchsorted(done, grid, side="right") / secs.size
