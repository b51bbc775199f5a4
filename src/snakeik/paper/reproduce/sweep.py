"""Run any registered IK method over many targets: batch accuracy and per-call timing.

This is the generic loop of the reproduction: it goes through
:func:`snakeik.solve` only, so a newly registered method is measured the same
way as the paper's.  Two measurements, kept apart because they answer different
questions:

* :func:`run_batch` solves all targets in vectorized chunks and records, per
  target, the tip error, iterations and status (deterministic), plus the wall
  time of the whole batch (a throughput, not a per-target latency);
* :func:`time_single_calls` solves a seeded subsample one target per call and
  records each call's wall time -- the paper's "response time ... for a single
  point-to-point movement" (its Table 5 time bins, Fig. 13).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from snakeik._progress import progress
from snakeik.ik.registry import resolve_method, solve

__all__ = [
    "BatchRun",
    "SingleCalls",
    "bin_counts",
    "convergence_curve",
    "run_batch",
    "time_single_calls",
    "workspace_run",
    "workspace_targets",
]


@dataclass(frozen=True)
class BatchRun:
    """Per-target outcome of one method over a target set.

    Attributes
    ----------
    method : str
    error_mm : ndarray, shape (N,)
        Tip error, mm.
    iterations : ndarray of int, shape (N,)
    status : ndarray of int8, shape (N,)
        :class:`snakeik.Status` codes.
    q : ndarray, shape (N, n)
        Joint angles, rad.
    tip : ndarray, shape (N, 3)
        Reached tips, mm.
    wall_s : float
        Wall time of the whole batch, s (timing; varies between runs).
    options : dict
        Options passed to the method.
    tolerance_mm : float
        The method's own success tolerance, mm.
    """

    method: str
    error_mm: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    q: np.ndarray
    tip: np.ndarray
    wall_s: float
    options: dict
    tolerance_mm: float = float("nan")

    @property
    def n(self) -> int:
        return int(self.error_mm.size)

    def reached(self, threshold_mm: float) -> int:
        """Number of targets with error <= ``threshold_mm``."""
        return int(np.count_nonzero(self.error_mm <= threshold_mm))


def run_batch(
    robot,
    targets,
    method: str,
    *,
    chunk: int = 20_000,
    desc: str | None = None,
    show_progress: bool | None = None,
    options: dict | None = None,
) -> BatchRun:
    """Solve ``targets (N, 3)`` (mm) with ``method`` in chunks of ``chunk`` targets."""
    method = resolve_method(method)
    options = dict(options or {})
    targets = np.asarray(targets, dtype=float).reshape(-1, 3)
    parts = []
    starts = range(0, len(targets), chunk)
    t0 = time.perf_counter()
    for s in progress(
        starts,
        total=len(starts),
        desc=desc or method,
        disable=None if show_progress is None else not show_progress,
    ):
        parts.append(solve(robot, targets[s : s + chunk], method=method, **options))
    wall = time.perf_counter() - t0
    if not parts:
        empty = np.zeros(0)
        return BatchRun(
            method,
            empty,
            empty.astype(int),
            empty.astype(np.int8),
            np.zeros((0, robot.n)),
            np.zeros((0, 3)),
            wall,
            options,
        )
    tol = float(parts[0].tolerance_mm)
    return BatchRun(
        method=method,
        error_mm=np.concatenate([p.error_mm for p in parts]),
        iterations=np.concatenate([np.asarray(p.iterations) for p in parts]).astype(int),
        status=np.concatenate([p.status for p in parts]).astype(np.int8),
        q=np.concatenate([p.q for p in parts]),
        tip=np.concatenate([p.tip for p in parts]),
        wall_s=wall,
        options=options,
        tolerance_mm=tol,
    )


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
    seconds: np.ndarray
    error_mm: np.ndarray


def time_single_calls(
    robot,
    targets,
    method: str,
    *,
    desc: str | None = None,
    show_progress: bool | None = None,
    options: dict | None = None,
) -> SingleCalls:
    """Time one public-API call per target of ``targets (K, 3)`` (mm), after one warm-up call."""
    method = resolve_method(method)
    options = dict(options or {})
    targets = np.asarray(targets, dtype=float).reshape(-1, 3)
    secs = np.empty(len(targets))
    errs = np.empty(len(targets))
    if len(targets):
        solve(robot, targets[0], method=method, **options)  # warm-up: imports, caches
    clock = time.perf_counter
    bar = progress(
        range(len(targets)),
        total=len(targets),
        desc=desc or f"{method} (single calls)",
        disable=None if show_progress is None else not show_progress,
    )
    for i in bar:
        t0 = clock()
        res = solve(robot, targets[i], method=method, **options)
        secs[i] = clock() - t0
        errs[i] = float(res.error_mm)
    return SingleCalls(method, secs, errs)


def bin_counts(values, edges) -> list[int]:
    """Counts in the right-closed bins ``(-inf, e0], (e0, e1], ..., (e_last, inf)``.

    The paper's bins are right-closed: ``e <= 1``, ``1 < e <= 3``, ``e > 3`` (Table 5).
    """
    v = np.asarray(values, dtype=float).ravel()
    idx = np.searchsorted(np.asarray(edges, dtype=float), v, side="left")
    return np.bincount(idx, minlength=len(edges) + 1).astype(int).tolist()


def convergence_curve(seconds, error_mm, threshold_mm: float, grid_s) -> np.ndarray:
    """Percent of calls that both reached ``threshold_mm`` and finished within each time of ``grid_s``.

    The paper's Fig. 13 ("percentage convergence of IK methods with respect to time").
    """
    secs = np.asarray(seconds, dtype=float)
    ok = np.asarray(error_mm, dtype=float) <= threshold_mm
    if secs.size == 0:
        return np.zeros(len(grid_s))
    done = np.sort(secs[ok])
    return 100.0 * np.searchsorted(done, np.asarray(grid_s, dtype=float), side="right") / secs.size


def workspace_run(settings, n_links: int, method: str, *, options: dict | None = None) -> BatchRun:
    """``method`` over this run's share of the paper's ``n_links`` workspace (cached per run)."""
    from snakeik.model.presets import preset

    key = ("workspace", n_links, resolve_method(method), tuple(sorted((options or {}).items())))
    if key not in settings.cache:
        _, targets = workspace_targets(settings, n_links)
        settings.cache[key] = run_batch(
            preset(f"paper-{n_links}link"),
            targets,
            method,
            desc=f"{method} on {n_links}-link workspace",
            show_progress=settings.show_progress,
            options=options,
        )
    return settings.cache[key]


def workspace_targets(settings, n_links: int) -> tuple[np.ndarray, np.ndarray]:
    """``(q, targets)`` of this run's share of the paper's ``n_links`` workspace (cached per run)."""
    from snakeik.model.presets import preset
    from snakeik.paper.workspace import paper_workspace

    key = ("targets", n_links)
    if key not in settings.cache:
        q, targets = paper_workspace(preset(f"paper-{n_links}link"))
        idx = settings.workspace_indices()
        settings.cache[key] = (q[idx], targets[idx])
    return settings.cache[key]
