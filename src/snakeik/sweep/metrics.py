"""Metrics of one design over a task region; each function is usable on its own.

All lengths in mm, angles in rad, torques in N·m.  A design may sit on an insertion stage:
the functions that solve IK take one robot or a sequence of the *same* module at several
stage positions (``stages``), and a target counts as reached when any of them reaches it
(the stage is part of the design: a longer travel reaches more).

* :func:`solve_reach` / :func:`reachable_fraction` -- the exact solver at 1e-6 mm;
* :func:`clearance_fraction` -- reached with at least ``clearance_mm`` between every link
  capsule and every organ, searching the self-motion for the most clearance;
* :func:`theta1_measure` / :func:`dexterity_fraction` -- how much self-motion a target leaves
  (the measure of its exact feasible joint-1 set inside joint 1's limits);
* :func:`manipulability` -- Yoshikawa's measure of the position Jacobian;
* :func:`max_static_torque` -- the largest static gravity torque per joint
  (:func:`snakeik.dynamics.gravity_torques`, the torque model of the digital twin).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_TOL_MM
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

__all__ = [
    "STANDARD_GRAVITY_MM_S2",
    "Reach",
    "clearance_fraction",
    "dexterity_fraction",
    "manipulability",
    "max_static_torque",
    "reachable_fraction",
    "solve_reach",
    "theta1_measure",
    "torque_model_missing",
]

#: Gravity along -z of the world frame, mm/s^2 (9.80665 m/s^2).
STANDARD_GRAVITY_MM_S2 = (0.0, 0.0, -9806.65)

Array = NDArray[np.float64]


def _stages(robot: Robot | Sequence[Robot]) -> tuple[Robot, ...]:
    stages = (robot,) if isinstance(robot, Robot) else tuple(robot)
    if not stages or not all(isinstance(r, Robot) for r in stages):
        raise TypeError("robot must be a snakeik.Robot or a non-empty sequence of them (stage positions)")
    if len({r.n for r in stages}) != 1:
        raise ValueError("the stage robots must all have the same number of links")
    return stages


def _targets(targets: ArrayLike) -> Array:
    from snakeik.model.validate import as_points

    return as_points(targets, "targets").reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class Reach:
    """The exact solver's outcome over a task region, across the stage positions.

    Attributes
    ----------
    reached : ndarray of bool, shape (N,)
        Reached within ``tol_mm`` (inside the joint limits) at some stage position.
    stage : ndarray of int, shape (N,)
        Index of the first stage position that reaches the target; -1 where none does.
    q : ndarray, shape (N, n)
        Joint angles at that stage (at the last stage where unreached), rad.
    error_mm : ndarray, shape (N,)
        Smallest tip error over the stages, mm.
    solve_s : float
        Wall time of the solver calls, s (timing; varies between runs).
    """

    reached: NDArray[np.bool_]
    stage: NDArray[np.intp]
    q: Array
    error_mm: Array
    solve_s: float

    @property
    def fraction(self) -> float:
        """Reached targets over all targets (NaN for none)."""
        return float(np.mean(self.reached)) if self.reached.size else float("nan")


def solve_reach(robot: Robot | Sequence[Robot], targets: ArrayLike, *, tol_mm: float = EXACT_TOL_MM) -> Reach:
    """Solve every target with the exact solver at each stage position.

    Parameters
    ----------
    robot : Robot or sequence of Robot
        The module, or the module at several insertion-stage positions (same links).
    targets : array_like, shape (N, 3)
        Task region, mm, world frame.
    tol_mm : float
        Tip error at or below which a target is reached, mm (default 1e-6).

    Returns
    -------
    Reach

    Raises
    ------
    ValueError
        When the exact solver does not support the robot (its reason), or for bad targets.
    """
    from snakeik.ik.registry import solve

    stages = _stages(robot)
    pts = _targets(targets)
    n = stages[0].n
    reached = np.zeros(len(pts), dtype=bool)
    stage = np.full(len(pts), -1, dtype=np.intp)
    q = np.zeros((len(pts), n))
    err = np.full(len(pts), np.inf)
    t0 = time.perf_counter()
    for k, rob in enumerate(stages):
        todo = np.flatnonzero(~reached)
        if todo.size == 0:
            break
        res = solve(rob, pts[todo], method="exact", tol_mm=tol_mm)
        ok = np.asarray(res.success, dtype=bool)
        q[todo] = res.q  # overwritten by later stages until reached
        err[todo] = np.minimum(err[todo], res.error_mm)
        stage[todo[ok]] = k
        reached[todo[ok]] = True
    return Reach(reached=reached, stage=stage, q=q, error_mm=err, solve_s=time.perf_counter() - t0)


def reachable_fraction(
    robot: Robot | Sequence[Robot], targets: ArrayLike, *, tol_mm: float = EXACT_TOL_MM
) -> float:
    """Fraction of the task region the module reaches (exact solver, ``tol_mm``).

    Parameters
    ----------
    robot : Robot or sequence of Robot
        The module (or the module at several stage positions).
    targets : array_like, shape (N, 3)
        Task region, mm.
    tol_mm : float
        Reach tolerance, mm.

    Returns
    -------
    float
        In [0, 1]; NaN for no targets.

    Examples
    --------
    >>> import snakeik
    >>> from snakeik.sweep.metrics import reachable_fraction
    >>> reachable_fraction(snakeik.preset("paper-4link"), [[60.0, 0.0, 20.0], [500.0, 0.0, 0.0]])
    0.5
    """
    return solve_reach(robot, targets, tol_mm=tol_mm).fraction


def clearance_fraction(
    robot: Robot | Sequence[Robot],
    targets: ArrayLike,
    obstacles: ObstaclesLike,
    *,
    clearance_mm: float,
    link_radius: float,
    samples: int = 16,
    tol_mm: float = EXACT_TOL_MM,
) -> float:
    """Fraction of the task region reached with at least ``clearance_mm`` from every obstacle.

    Each target is solved with the exact solver's ``criterion="clearance"``: the member of its
    self-motion (``samples`` joint-1 values per turn, plus the exact interval ends) whose
    smallest link-capsule-to-sphere distance is largest.  Sampling makes this a lower bound
    of the true fraction (a narrow clear window between samples can be missed).

    Parameters
    ----------
    robot : Robot or sequence of Robot
        The module (or the module at several stage positions; any stage may give the clearance).
    targets : array_like, shape (N, 3)
        Task region, mm.
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Organs, mm, world frame.
    clearance_mm : float
        Required surface-to-surface clearance c, mm (>= 0).
    link_radius : float
        Capsule radius of every link, mm.
    samples : int
        Joint-1 samples of the self-motion per full turn.
    tol_mm : float
        Reach tolerance, mm.

    Returns
    -------
    float
        In [0, 1]; NaN for no targets.  Without obstacles it equals :func:`reachable_fraction`.
    """
    from snakeik.ik.registry import solve
    from snakeik.model.validate import check_positive

    c = check_positive(clearance_mm, "clearance_mm", allow_zero=True)
    stages = _stages(robot)
    pts = _targets(targets)
    spheres = Obstacles.coerce(obstacles, "obstacles")
    if len(spheres) == 0:
        return reachable_fraction(stages, pts, tol_mm=tol_mm)
    ok = np.zeros(len(pts), dtype=bool)
    for rob in stages:
        todo = np.flatnonzero(~ok)
        if todo.size == 0:
            break
        res = solve(
            rob,
            pts[todo],
            method="exact",
            criterion="clearance",
            obstacles=spheres,
            link_radius=link_radius,
            samples=samples,
            tol_mm=tol_mm,
        )
        clear = np.asarray(res.extras["min_clearance_mm"], dtype=float)
        ok[todo] = np.asarray(res.success, dtype=bool) & (clear >= c)
    return float(np.mean(ok)) if ok.size else float("nan")


def theta1_measure(robot: Robot, target: ArrayLike, *, tol_mm: float = EXACT_TOL_MM) -> float:
    """How much self-motion a target leaves: the length of its feasible joint-1 set, rad.

    The exact feasible intervals of :func:`snakeik.ik.exact.feasible_theta1_intervals`,
    intersected with joint 1's limits.  The other joints' limits are not applied (the
    intervals are exact for full-turn joints 2..n; with narrower limits this is an upper bound).

    Parameters
    ----------
    robot : Robot
        A module the exact solver's family code supports (2 or 4 links).
    target : array_like, shape (3,)
        One target, mm.
    tol_mm : float
        Feasibility tolerance at the interval end points, mm.

    Returns
    -------
    float
        In [0, 2 pi] rad; 0 for an unreachable target and for a 2-link module (no redundancy).
    """
    from snakeik.ik.exact.family import feasible_theta1_intervals

    iv = feasible_theta1_intervals(robot, target, tol_mm=tol_mm)
    lo, hi = float(robot.limits[0, 0]), float(robot.limits[0, 1])
    return float(np.sum(np.clip(np.minimum(iv[:, 1], hi) - np.maximum(iv[:, 0], lo), 0.0, None)))


def dexterity_fraction(
    robot: Robot | Sequence[Robot],
    targets: ArrayLike,
    *,
    min_interval_rad: float,
    tol_mm: float = EXACT_TOL_MM,
    reach: Reach | None = None,
) -> float:
    """Fraction of the task region reached with at least ``min_interval_rad`` of self-motion.

    A target counts when it is reached and :func:`theta1_measure` at the first stage position
    that reaches it is at least ``min_interval_rad``.

    Parameters
    ----------
    robot : Robot or sequence of Robot
        The module (or the module at several stage positions).
    targets : array_like, shape (N, 3)
        Task region, mm.
    min_interval_rad : float
        Required length X of the feasible joint-1 set, rad (> 0).
    tol_mm : float
        Reach tolerance, mm.
    reach : Reach, optional
        :func:`solve_reach` of the same robot and targets, to reuse.

    Returns
    -------
    float
        In [0, 1]; NaN for no targets.
    """
    from snakeik.model.validate import check_positive

    x = check_positive(min_interval_rad, "min_interval_rad")
    stages = _stages(robot)
    pts = _targets(targets)
    r = solve_reach(stages, pts, tol_mm=tol_mm) if reach is None else reach
    count = 0
    for i in np.flatnonzero(r.reached):
        if theta1_measure(stages[int(r.stage[i])], pts[i], tol_mm=tol_mm) >= x:
            count += 1
    return count / len(pts) if len(pts) else float("nan")


def manipulability(robot: Robot, q: ArrayLike) -> Array:
    """Yoshikawa's manipulability of the position Jacobian at ``q``.

    ``sqrt(det(J J^T))`` (mm^3) for a module of 3 or more links, ``sqrt(det(J^T J))``
    (mm^n) for fewer, where ``J`` is :func:`snakeik.jacobian` (3 x n, mm/rad).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles, rad.

    Returns
    -------
    ndarray, shape (...)
        >= 0; 0 at a singular configuration.
    """
    from snakeik.model.kinematics import jacobian

    J = jacobian(robot, q)
    JT = np.swapaxes(J, -1, -2)
    gram = J @ JT if robot.n >= 3 else JT @ J
    out: Array = np.sqrt(np.clip(np.linalg.det(gram), 0.0, None))
    return out


def _gravity_torques() -> Callable[..., Any]:
    try:
        from snakeik.dynamics import gravity_torques
    except ImportError as exc:
        raise ModuleNotFoundError(
            "the max-static-torque metric needs snakeik.dynamics.gravity_torques (the torque model), "
            f"which this installation lacks ({exc}); remove 'torque' from [metrics] or update snakeik"
        ) from exc
    fn: Callable[..., Any] = gravity_torques
    return fn


def torque_model_missing() -> str | None:
    """Why :func:`max_static_torque` cannot run here (no ``snakeik.dynamics``), or None when it can."""
    try:
        _gravity_torques()
    except ModuleNotFoundError as exc:
        return str(exc)
    return None


def max_static_torque(
    robot: Robot,
    q: ArrayLike,
    *,
    mass: object = None,
    gravity_mm_s2: ArrayLike = STANDARD_GRAVITY_MM_S2,
) -> Array:
    """Largest static gravity torque each joint must hold over the configurations ``q``.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Configurations, rad (e.g. the exact solutions of the reached targets).
    mass : snakeik.model.mass.MassModel, optional
        Link masses (default: the torque model's documented default).
    gravity_mm_s2 : array_like, shape (3,)
        Gravity in the world frame, mm/s^2.

    Returns
    -------
    ndarray, shape (n,)
        ``max |tau_j|`` over the configurations, N·m; zeros for no configuration.

    Raises
    ------
    ModuleNotFoundError
        Without :mod:`snakeik.dynamics` (the message says so).
    """
    gravity_torques = _gravity_torques()
    qq = np.asarray(q, dtype=float).reshape(-1, robot.n)
    if qq.shape[0] == 0:
        return np.zeros(robot.n)
    tau = np.asarray(gravity_torques(robot, qq, mass=mass, gravity_mm_s2=tuple(np.ravel(gravity_mm_s2))))
    out: Array = np.abs(tau).reshape(-1, robot.n).max(axis=0)
    return out
