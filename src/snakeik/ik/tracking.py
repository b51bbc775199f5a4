"""Path-level IK: one continuous solution along a whole sequence of targets (:func:`solve_path`).

Tracking a path target by target with criterion ``"closest"`` (reference = the previous
solution) is greedy: it follows whichever part of the self-motion family is nearest now,
and where that part ends (a fold of the family) it must jump, although another part would
have carried the whole path without a jump.  :func:`solve_path` looks at the whole path
first:

1. **Families.**  For every target the self-motion family is sampled
   (:func:`snakeik.ik.exact.self_motion`, ``samples`` theta1 values spread over the exact
   feasible intervals, every branch): the nodes of step ``t``.
2. **Dynamic programming.**  The path through one node per step that minimises the sum
   of squared joint steps ``sum_t |wrap(q_t - q_{t-1})|^2`` (plus the squared distance of
   the first node to ``reference`` when one is given).  A continuous path of total
   length ``Lambda`` over ``T`` steps costs about ``Lambda^2 / T``; one jump of size ``J``
   costs ``J^2``, so the optimum jumps only where every selection must.
3. **Refinement.**  The sampled path is a staircase at the sample spacing; each step is
   solved exactly with ``criterion="closest"`` and ``reference`` = the previous refined
   solution, and kept when it stays within ``2 x`` the local sample spacing of the DP node
   (the same part of the family); otherwise the member nearest the DP node is taken.
4. **Jumps.**  Every step larger than ``max_step_rad`` is listed with its reason: the
   target (or the previous one) is unreachable, or the sampled family admits no smaller
   step there (``"unavoidable"``: the DP's own step is as large; a fold ends the branch).

Robots without a sampled family (2n-link modules with ``n >= 3``) are tracked greedily
(step 3 only, reference = previous solution), said in :attr:`PathSolution.planner`.
The metric is the one of ``"closest"``: the wrapped Euclidean joint distance, rad.
See ``docs/tracking.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.result import IKResult, Status
from snakeik.model.angles import wrap_angle
from snakeik.model.bounds import MAX_THETA1_SAMPLES
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import EXACT_TOL_MM
from snakeik.model.validate import as_joints, as_points, check_int, check_positive

if TYPE_CHECKING:
    from snakeik.ik.bound_solver import Solver

__all__ = ["PathSolution", "solve_path"]

Array = NDArray[np.float64]

#: Default theta1 samples of each target's family (4 branches each for 4 links).
DEFAULT_PATH_SAMPLES = 64
#: Default size (rad) above which a step is reported as a jump.
DEFAULT_MAX_STEP_RAD = 0.2
#: A refined step is kept when within this many local sample spacings of the DP node.
_SHEET_SPACINGS = 2.0
#: ... and at least this far (rad).
_SHEET_MIN_RAD = 0.01


@dataclass(frozen=True, eq=False)
class PathSolution:
    """One continuous solution along a path of targets (:func:`solve_path`).

    Attributes
    ----------
    result : IKResult
        The per-target solutions, leading shape (T,): ``q (T, n)`` rad, ``tip (T, 3)`` mm
        (world frame), ``error_mm``, ``success``, ``status``.
    step_rad : ndarray, shape (T,)
        Joint step into each target, ``|wrap(q_t - q_{t-1})|`` rad (step 0: from
        ``reference``, 0 without one).
    jumps : ndarray of int, shape (k,)
        Steps larger than ``max_step_rad``.
    reasons : tuple of str, length k
        Why each jump happens: ``"unreachable"`` (this or the previous target),
        ``"unavoidable"`` (no continuous selection of the sampled family: the DP's own
        step is as large -- a fold ends the part of the family the path is on), or
        ``"greedy"`` (greedy planner, no family to plan over).
    dp_step_rad : ndarray, shape (T,)
        The DP path's step on the sampled families (NaN for the greedy planner).
    planner : str
        ``"dp"`` (dynamic programming over the sampled families) or ``"greedy"``.
    max_step_rad : float
        The jump threshold used, rad.
    """

    result: IKResult
    step_rad: Array
    jumps: NDArray[np.int64]
    reasons: tuple[str, ...]
    dp_step_rad: Array
    planner: str
    max_step_rad: float

    @property
    def q(self) -> Array:
        """Joint angles (T, n), rad."""
        return self.result.q

    def summary(self) -> str:
        """One line: targets, reached, largest step and the jumps with their reasons."""
        T = self.step_rad.size
        reached = int(np.count_nonzero(self.result.success))
        big = float(self.step_rad[1:].max()) if T > 1 else 0.0
        why = ", ".join(f"step {i}: {r}" for i, r in zip(self.jumps.tolist(), self.reasons, strict=True))
        return (
            f"{T} targets, {reached} reached, largest step {big:.4g} rad ({self.planner}); "
            f"{len(self.reasons)} jump(s) > {self.max_step_rad:g} rad" + (f" ({why})" if why else "")
        )


def _family_nodes(robot: Robot, p: Array, samples: int, tol_mm: float) -> tuple[Array, Array]:
    """Valid members (k, n) of the sampled family of ``p`` and each one's local sample spacing (k,), rad."""
    from snakeik.ik.exact.family import self_motion

    fam = self_motion(robot, p, samples=samples, tol_mm=tol_mm)
    q, valid = fam.q, fam.valid  # (s, b, n), (s, b)
    if not valid.any():
        return np.empty((0, robot.n)), np.empty(0)
    gap = np.full(valid.shape, np.inf)
    if q.shape[0] > 1:
        d = np.linalg.norm(wrap_angle(q[1:] - q[:-1]), axis=-1)  # (s - 1, b)
        both = valid[1:] & valid[:-1]
        d = np.where(both, d, np.inf)
        gap[:-1] = np.minimum(gap[:-1], d)
        gap[1:] = np.minimum(gap[1:], d)
    gap = np.where(np.isfinite(gap), gap, 0.0)
    return q[valid], gap[valid]


#: Coarse-to-fine: after the DP over the sampled families, ``_LEVELS`` more DPs over the branches
#: at ``2 * _HALF + 1`` theta1 values around each step's choice, spacing divided by ``_HALF`` each time.
_LEVELS = 2
_HALF = 8


def _finer_nodes(
    robot: Robot, pts: Array, star: Array, spacing: Array, tol_mm: float
) -> tuple[list[Array], Array]:
    """Members near the chosen ones: every branch at theta1 = star_t[0] + k h_t, ``|k| <= _HALF``.

    ``h_t = spacing_t / _HALF`` (``spacing`` (T,) rad, joint-1 spacing of the previous level).
    Returns the valid members per step (with the choice itself first) and the new spacings.
    """
    from snakeik.ik.exact import batch as xb
    from snakeik.ik.exact.model import exact_model
    from snakeik.ik.frames import points_to_base
    from snakeik.ik.redundancy import limit_violation

    rob = robot if robot._base_is_identity else robot.at_origin()
    local = pts if robot._base_is_identity else points_to_base(pts, robot.base_pose)
    m = exact_model(rob)
    h = spacing / _HALF
    k = np.arange(-_HALF, _HALF + 1)
    t1 = (star[:, 0] + m.offset[0])[:, None] + h[:, None] * k  # (T, K) DH
    th, viol = xb.branches4(
        m, t1, local[:, 0:1], local[:, 1:2], local[:, 2:3], (star[:, 2] + m.offset[2])[:, None]
    )  # (T, K, 4, 4), (T, K, 4)
    q = xb.to_joint(m, th)
    ok = viol <= tol_mm
    if m.binding:
        ok &= limit_violation(q, m.limits) <= 1e-12
    nodes = []
    for t in range(pts.shape[0]):
        nodes.append(np.concatenate([star[t][None], q[t][ok[t]]], axis=0))
    return nodes, h


def _theta1_spacing(nodes: Array, j: int, q: Array) -> float:
    """Joint-1 distance (rad) from node ``j`` to the nearest other node's joint 1 (the sample spacing)."""
    d = np.abs(wrap_angle(nodes[:, 0] - q[0]))
    d = d[d > 1e-12]
    return float(d.min()) if d.size else 0.0


def _sq_dist(a: Array, b: Array) -> Array:
    """Squared wrapped joint distances between rows of ``a (i, n)`` and ``b (j, n)``: (i, j)."""
    d = wrap_angle(a[:, None, :] - b[None, :, :])
    return np.einsum("ijk,ijk->ij", d, d)


def _dp(nodes: list[Array], start: Array | None) -> tuple[list[int], Array]:
    """Node index per step minimising the summed squared steps, and the DP path's steps (T,), rad."""
    T = len(nodes)
    cost = np.zeros(len(nodes[0])) if start is None else _sq_dist(start[None], nodes[0])[0]
    back: list[NDArray[np.intp]] = []
    for t in range(1, T):
        D = _sq_dist(nodes[t - 1], nodes[t])  # (k_{t-1}, k_t)
        tot = cost[:, None] + D
        arg = np.argmin(tot, axis=0)
        back.append(arg)
        cost = tot[arg, np.arange(tot.shape[1])]
    path = [int(np.argmin(cost))]
    for t in range(T - 1, 0, -1):
        path.append(int(back[t - 1][path[-1]]))
    path.reverse()
    steps = np.zeros(T)
    for t in range(1, T):
        steps[t] = math.sqrt(float(_sq_dist(nodes[t - 1][path[t - 1]][None], nodes[t][path[t]][None])[0, 0]))
    if start is not None:
        steps[0] = math.sqrt(float(_sq_dist(start[None], nodes[0][path[0]][None])[0, 0]))
    return path, steps


def solve_path(
    robot: Robot,
    targets: ArrayLike,
    *,
    reference: ArrayLike | None = None,
    samples: int = DEFAULT_PATH_SAMPLES,
    max_step_rad: float = DEFAULT_MAX_STEP_RAD,
    tol_mm: float = EXACT_TOL_MM,
) -> PathSolution:
    """Exact IK along a path of targets, one continuous solution for the whole path.

    Parameters
    ----------
    robot : Robot
        A robot ``method="exact"`` solves; 2- and 4-link modules are planned over their
        sampled self-motion families, longer modules tracked greedily.
    targets : array_like, shape (T, 3)
        Tip targets in order, mm, world frame.
    reference : array_like, shape (n,), optional
        Configuration the path starts from, rad (the first step is measured from it).
        Default: none (the DP picks the best start).
    samples : int
        theta1 samples of each target's family (default 64; more: finer DP, slower, at
        most ``snakeik.model.bounds.MAX_THETA1_SAMPLES``).
    max_step_rad : float
        Steps larger than this are listed as jumps with their reason, rad.
    tol_mm : float
        Tip error at or below which a target is reached, mm.

    Returns
    -------
    PathSolution
        ``result`` (IKResult, leading shape (T,)), ``step_rad``, ``jumps``, ``reasons``,
        ``dp_step_rad``, ``planner``.

    Raises
    ------
    ValueError
        Bad ``targets``/``reference``/``samples``, or a robot ``method="exact"`` refuses.

    Examples
    --------
    >>> import numpy as np, snakeik
    >>> robot = snakeik.preset("paper-4link")
    >>> qs = np.linspace([0.1, 0.2, 0.3, 0.4], [0.4, -0.2, 0.6, 0.1], 50)
    >>> sol = snakeik.solve_path(robot, snakeik.fk(robot, qs), reference=qs[0])
    >>> bool(sol.result.success.all()), len(sol.jumps)
    (True, 0)
    """
    from snakeik.ik.registry import solve

    robot = check_robot(robot)
    pts = as_points(targets, "targets")
    if pts.ndim != 2:
        raise ValueError(f"targets must have shape (T, 3) (x, y, z in mm), got shape {pts.shape}")
    samples = check_int(samples, "samples", minimum=1, maximum=MAX_THETA1_SAMPLES)
    max_step = check_positive(max_step_rad, "max_step_rad")
    ref = None if reference is None else as_joints(reference, robot.n, "reference").reshape(robot.n)
    from snakeik.ik.exact.model import supports_reason

    reason = supports_reason(robot)
    if reason is not None:
        raise ValueError(reason)
    T = pts.shape[0]
    n = robot.n
    if T == 0:
        empty = solve(robot, np.empty((0, 3)), tol_mm=tol_mm)
        return PathSolution(empty, np.zeros(0), np.zeros(0, np.int64), (), np.zeros(0), "dp", max_step)
    from snakeik.ik.bound_solver import Solver

    ik = Solver(robot, "exact", tol_mm=tol_mm)  # robot and options checked once for the T solves below
    planned = n in (2, 4)
    # the base frame: the family is taken in the world frame by self_motion itself
    nodes: list[Array] = []
    spacing: list[Array] = []
    unreachable = np.zeros(T, dtype=bool)
    if planned:
        greedy = _greedy(ik, pts, ref)  # a node at every step: the DP keeps it where it is best
        for t in range(T):
            qn, gap = _family_nodes(robot, pts[t], samples, tol_mm)
            if not len(qn):  # unreachable: the solver's nearest configuration is the only node
                unreachable[t] = True
                qn = greedy[t][None]
                gap = np.zeros(1)
            else:
                qn = np.concatenate([greedy[t][None], qn])
                gap = np.concatenate([gap[:1] * 0.0 + float(np.median(gap)), gap])
            nodes.append(qn)
            spacing.append(gap)
        path, dp_steps = _dp(nodes, ref)
        star = np.stack([nodes[t][path[t]] for t in range(T)])
        rho = np.array([_SHEET_SPACINGS * float(spacing[t][path[t]]) for t in range(T)])
        if n == 4:
            # coarse to fine: the theta1 spacing of each chosen sample, then finer DPs around the choices
            h1 = np.array([_theta1_spacing(nodes[t], path[t], star[t]) for t in range(T)])
            h1 = np.where(unreachable, 0.0, h1)
            for _ in range(_LEVELS):
                fine, h1 = _finer_nodes(robot, pts, star, h1, tol_mm)
                path, dp_steps = _dp(fine, ref)
                star = np.stack([fine[t][path[t]] for t in range(T)])
                rho = rho / _HALF
        rho = np.maximum(rho, _SHEET_MIN_RAD)
    else:
        dp_steps = np.full(T, np.nan)
    qs = np.empty((T, n))
    prev = ref
    for t in range(T):
        guess = prev
        if planned and prev is not None and t > 0:
            guess = prev + wrap_angle(star[t] - star[t - 1])  # follow the DP path's motion from prev
        res = ik(pts[t], reference=guess) if guess is not None else None
        q = None if res is None else np.asarray(res.q, dtype=float)
        if planned:
            if q is None or float(np.linalg.norm(wrap_angle(q - star[t]))) > rho[t]:
                q = np.asarray(ik(pts[t], reference=star[t]).q, dtype=float)
        elif q is None:
            q = np.asarray(ik(pts[t]).q, dtype=float)
        qs[t] = q
        prev = q
    result = _stacked(robot, pts, qs, tol_mm)
    unreachable |= ~np.asarray(result.success)
    steps = np.zeros(T)
    steps[1:] = np.linalg.norm(wrap_angle(qs[1:] - qs[:-1]), axis=-1)
    if ref is not None:
        steps[0] = float(np.linalg.norm(wrap_angle(qs[0] - ref)))
    jumps = np.flatnonzero(steps > max_step).astype(np.int64)
    reasons = []
    for t in jumps.tolist():
        if unreachable[t] or (t > 0 and unreachable[t - 1]):
            reasons.append("unreachable")
        elif not planned:
            reasons.append("greedy")
        else:
            reasons.append("unavoidable" if dp_steps[t] > max_step else "refinement")
    return PathSolution(
        result, steps, jumps, tuple(reasons), dp_steps, "dp" if planned else "greedy", max_step
    )


def _greedy(ik: Solver, pts: Array, ref: Array | None) -> Array:
    """Target by target with the bound exact solver ``ik`` (criterion "closest"), reference = the previous
    solution (first: ``ref``, or none)."""
    out = np.empty((pts.shape[0], ik.robot.n))
    prev = ref
    for t in range(pts.shape[0]):
        prev = np.asarray(ik(pts[t], reference=prev).q, dtype=float)
        out[t] = prev
    return out


def _stacked(robot: Robot, pts: Array, qs: Array, tol_mm: float) -> IKResult:
    """An IKResult for the configurations ``qs (T, n)`` at targets ``pts (T, 3)`` (tips by FK)."""
    from snakeik.model.kinematics import fk

    tip = fk(robot, qs)
    err = np.linalg.norm(tip - pts, axis=-1)
    ok = err <= tol_mm
    status = np.where(ok, Status.REACHED, Status.UNREACHABLE).astype(np.int8)
    return IKResult(
        q=qs,
        tip=tip,
        error_mm=err,
        success=ok,
        status=status,
        iterations=np.ones(len(qs), dtype=np.int64),
        method="exact",
        tolerance_mm=tol_mm,
        extras={"nearest_point": tip.copy()},
    )
