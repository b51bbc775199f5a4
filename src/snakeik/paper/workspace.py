"""The paper's complete-workspace grids (Table 4), and one method solved over them.

* two-link: each joint on 441 values over [-pi, pi) (step 2*pi/441 ~ 0.01425 rad),
  441^2 = 194,481 configurations;
* four-link: each joint in {-3.0, -2.7, ..., 3.0} (21 values, step 0.3 rad),
  21^4 = 194,481 configurations.

Targets are the FK of the grid, so every target is reachable by construction.

This module is the one place where a method is solved over a Table 4 workspace
(:func:`solve_workspace`) and where reach at a threshold is counted (:func:`reach`):
Table 4, Table 5, Figs. 11-13, ``snakeik reproduce`` and the benchmarks all start
from a :class:`WorkspaceRun`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik._progress import progress
from snakeik.ik.registry import resolve_method, solve
from snakeik.ik.result import IKResult
from snakeik.model.angles import TWO_PI
from snakeik.model.kinematics import fk
from snakeik.model.presets import preset
from snakeik.model.robot import Robot
from snakeik.model.tolerances import PAPER_THRESHOLDS_MM

__all__ = [
    "QUICK_SEED",
    "WORKSPACE_SIZE",
    "BatchRun",
    "Reach",
    "WorkspaceRun",
    "paper_grid_values",
    "paper_robot",
    "paper_workspace",
    "paper_workspace_joints",
    "reach",
    "run_batch",
    "solve_workspace",
    "subsample_indices",
    "workspace_indices",
]

#: Seed of the fixed subsample used by quick runs and CI.
QUICK_SEED = 20170101
#: Points in each of the paper's complete workspaces (441^2 = 21^4).
WORKSPACE_SIZE = 194_481
#: Targets per :func:`snakeik.solve` call of :func:`run_batch` (one progress-bar step).
CHUNK = 20_000


def paper_grid_values(n_links: int) -> NDArray[np.float64]:
    """Per-joint grid values of Table 4 for a 2- or 4-link module, rad."""
    if n_links == 2:
        return -math.pi + TWO_PI * np.arange(441) / 441
    if n_links == 4:
        return np.round(np.arange(-10, 11) * 0.3, 10)
    raise ValueError(f"the paper defines workspaces for 2 or 4 links, got n_links={n_links}")


def paper_robot(n_links: int) -> Robot:
    """The paper's ``paper-2link`` or ``paper-4link`` module."""
    if n_links not in (2, 4):
        raise ValueError(f"n_links must be 2 or 4 (the paper's modules), got {n_links!r}")
    return preset(f"paper-{n_links}link")


def paper_workspace_joints(n_links: int) -> NDArray[np.float64]:
    """All grid configurations, shape (194481, n_links), rad (last joint fastest)."""
    g = paper_grid_values(n_links)
    mesh = np.meshgrid(*([g] * n_links), indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=-1)


def paper_workspace(robot: Robot) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(q, targets)`` of the paper's workspace for a 2- or 4-link robot.

    Returns
    -------
    q : ndarray, shape (194481, n)
    targets : ndarray, shape (194481, 3)
        ``fk(robot, q)`` in mm.
    """
    q = paper_workspace_joints(robot.n)
    return q, fk(robot, q)


def subsample_indices(total: int, k: int, seed: int = QUICK_SEED) -> NDArray[np.intp]:
    """Sorted indices of a seeded random subsample of ``k`` out of ``total``."""
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(total, size=min(k, total), replace=False))


# --------------------------------------------------------------------------- reach
@dataclass(frozen=True)
class Reach:
    """Targets within one error threshold (a Table 4 cell).

    Attributes
    ----------
    threshold_mm : float
        A target counts as reached when ``error_mm <= threshold_mm``.
    reached : int
    evaluated : int
        Targets evaluated.
    """

    threshold_mm: float
    reached: int
    evaluated: int

    @property
    def fraction(self) -> float:
        """``reached / evaluated`` (NaN for no targets)."""
        return self.reached / self.evaluated if self.evaluated else float("nan")

    @property
    def percent(self) -> float:
        """``100 * reached / evaluated``."""
        return 100.0 * self.fraction


def reach(error_mm: ArrayLike, thresholds: Iterable[float] = PAPER_THRESHOLDS_MM) -> tuple[Reach, ...]:
    """Reach at each threshold (mm) of the tip errors ``error_mm`` (shape (N,), mm)."""
    err = np.asarray(error_mm, dtype=float).ravel()
    return tuple(Reach(float(t), int(np.count_nonzero(err <= float(t))), int(err.size)) for t in thresholds)


# --------------------------------------------------------------------------- batches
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
    extras : dict of str to ndarray
        The method's per-target extras, leading shape (N,).  ``finished_s`` (the
        iterative methods) is the batch's elapsed wall time when the target stopped.
    """

    method: str
    error_mm: NDArray[np.float64]
    iterations: NDArray[np.int_]
    status: NDArray[np.int8]
    q: NDArray[np.float64]
    tip: NDArray[np.float64]
    wall_s: float
    options: Mapping[str, Any]
    tolerance_mm: float = float("nan")
    extras: Mapping[str, NDArray[Any]] = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Number of targets."""
        return int(self.error_mm.size)

    def reached(self, threshold_mm: float) -> int:
        """Number of targets with error <= ``threshold_mm``."""
        return reach(self.error_mm, (threshold_mm,))[0].reached


@dataclass(frozen=True)
class _Chunks:
    """The results of :func:`run_batch`'s calls and when each started (s after the first)."""

    parts: list[IKResult]
    starts: list[float]
    wall_s: float


def _concatenate(method: str, chunks: _Chunks, n_joints: int, options: dict[str, Any]) -> BatchRun:
    """One :class:`BatchRun` from the chunks' results."""
    parts, wall = chunks.parts, chunks.wall_s
    if not parts:
        empty = np.zeros(0)
        return BatchRun(
            method=method,
            error_mm=empty,
            iterations=empty.astype(int),
            status=empty.astype(np.int8),
            q=np.zeros((0, n_joints)),
            tip=np.zeros((0, 3)),
            wall_s=wall,
            options=options,
        )
    extras = {}
    for key in parts[0].extras:
        arrays = [np.asarray(p.extras[key]) for p in parts]
        if key == "finished_s":  # elapsed since the first chunk started, not since its own chunk
            arrays = [a + s for a, s in zip(arrays, chunks.starts, strict=True)]
        extras[key] = np.concatenate(arrays)
    return BatchRun(
        method=method,
        error_mm=np.concatenate([p.error_mm for p in parts]),
        iterations=np.concatenate([np.asarray(p.iterations) for p in parts]).astype(int),
        status=np.concatenate([p.status for p in parts]).astype(np.int8),
        q=np.concatenate([p.q for p in parts]),
        tip=np.concatenate([p.tip for p in parts]),
        wall_s=wall,
        options=options,
        tolerance_mm=float(parts[0].tolerance_mm),
        extras=extras,
    )


def run_batch(
    robot: Robot,
    targets: ArrayLike,
    method: str,
    *,
    chunk: int = CHUNK,
    desc: str | None = None,
    show_progress: bool | None = None,
    options: Mapping[str, Any] | None = None,
) -> BatchRun:
    """Solve ``targets (N, 3)`` (mm) with ``method`` through :func:`snakeik.solve`, ``chunk`` at a time.

    Targets are independent in every registered method, so the chunking changes
    no result, only the progress bar and the timings.
    """
    method = resolve_method(method)
    opts = dict(options or {})
    pts = np.asarray(targets, dtype=float).reshape(-1, 3)
    parts: list[IKResult] = []
    starts: list[float] = []
    steps = range(0, len(pts), chunk)
    t0 = time.perf_counter()
    for s in progress(
        steps,
        total=len(steps),
        desc=desc or method,
        disable=None if show_progress is None else not show_progress,
    ):
        starts.append(time.perf_counter() - t0)
        parts.append(solve(robot, pts[s : s + chunk], method=method, **opts))
    chunks = _Chunks(parts, starts, time.perf_counter() - t0)
    return _concatenate(method, chunks, robot.n, opts)


# --------------------------------------------------------------------------- workspaces
@dataclass(frozen=True)
class WorkspaceRun:
    """One method solved over (a seeded share of) a Table 4 workspace.

    Attributes
    ----------
    n_links : int
        2 or 4 (the ``paper-2link`` / ``paper-4link`` module).
    indices : ndarray of int, shape (N,)
        Which of the 194,481 grid points were solved (sorted).
    grid_q : ndarray, shape (N, n_links)
        Their grid configurations, rad.
    targets : ndarray, shape (N, 3)
        ``fk(robot, grid_q)``, mm.
    batch : BatchRun
        The per-target outcome.
    seed : int
        Seed of the subsample (unused when the grid is complete); timings of the run
        draw their own samples from ``seed + 1``.
    """

    n_links: int
    indices: NDArray[np.intp]
    grid_q: NDArray[np.float64]
    targets: NDArray[np.float64]
    batch: BatchRun
    seed: int = QUICK_SEED

    @property
    def method(self) -> str:
        """Canonical method name."""
        return self.batch.method

    @property
    def n(self) -> int:
        """Targets solved."""
        return self.batch.n

    @property
    def complete(self) -> bool:
        """Whether every point of the 194,481-point grid was solved."""
        return self.n == WORKSPACE_SIZE

    def reach(self, thresholds: Iterable[float] = PAPER_THRESHOLDS_MM) -> tuple[Reach, ...]:
        """Reach at each threshold, mm (Table 4's columns)."""
        return reach(self.batch.error_mm, thresholds)


def workspace_indices(subsample: int | None = None, seed: int = QUICK_SEED) -> NDArray[np.intp]:
    """Indices of a seeded subsample of ``subsample`` grid points; ``None`` (or >= 194,481): all."""
    if subsample is None:
        return np.arange(WORKSPACE_SIZE)
    if isinstance(subsample, bool) or not isinstance(subsample, (int, np.integer)) or subsample < 1:
        raise ValueError(f"subsample must be a positive integer or None, got {subsample!r}")
    if subsample >= WORKSPACE_SIZE:
        return np.arange(WORKSPACE_SIZE)
    return subsample_indices(WORKSPACE_SIZE, int(subsample), seed)


def solve_workspace(
    method: str,
    n_links: int = 4,
    subsample: int | None = None,
    seed: int = QUICK_SEED,
    *,
    options: Mapping[str, Any] | None = None,
    show_progress: bool | None = False,
) -> WorkspaceRun:
    """Solve the paper's ``n_links`` workspace (or a seeded subsample) with ``method``.

    Parameters
    ----------
    method : str
        Any :func:`snakeik.methods` name.
    n_links : {2, 4}
        Two-link (441^2 grid, step 2 pi / 441) or four-link (21^4 grid, step 0.3 rad) module.
    subsample : int, optional
        Solve a seeded random subsample of this many grid points (default: all 194,481).
    seed : int
        Seed of the subsample.
    options : mapping, optional
        Options of the method (e.g. ``{"vp_m": "eq5-7"}``).
    show_progress : bool or None
        Progress bar (``None``: on a terminal only).

    Returns
    -------
    WorkspaceRun

    Examples
    --------
    >>> from snakeik.paper.workspace import solve_workspace
    >>> run = solve_workspace("exact", 4, subsample=100)
    >>> [(r.threshold_mm, r.reached) for r in run.reach()]
    [(1.0, 100), (3.0, 100)]
    """
    robot = paper_robot(n_links)
    idx = workspace_indices(subsample, seed)
    q_all, targets_all = paper_workspace(robot)  # FK of the whole grid, then the share
    grid_q, targets = q_all[idx], targets_all[idx]
    batch = run_batch(
        robot,
        targets,
        method,
        desc=f"{method} on {n_links}-link workspace",
        show_progress=show_progress,
        options=options,
    )
    return WorkspaceRun(
        n_links=n_links,
        indices=idx,
        grid_q=grid_q,
        targets=targets,
        batch=batch,
        seed=seed,
    )
