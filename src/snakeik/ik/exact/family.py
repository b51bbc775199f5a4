"""The self-motion family of one target: exact feasible theta1 intervals and sampled branches.

Public as ``snakeik.ik.exact.self_motion``, ``snakeik.ik.exact.feasible_theta1_intervals``
and ``snakeik.ik.exact.SelfMotion`` (also re-exported by :mod:`snakeik.ik.exact.solver`).
Equation numbers refer to ``docs/exact_solver.md``.

:func:`feasible_theta1_intervals` runs in named steps: the target in the base frame
(:func:`_base_target`), the feasible set in ``c = cos(theta1 - phi)`` (eq. 7,
:func:`_c_intervals`), its two mirror images in theta1 and their union on the circle
(:func:`_merge_on_circle`).  :func:`self_motion` adds the theta1 samples
(:func:`_theta1_samples`) and every branch at each of them (:func:`_branches_at`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.exact import batch as xb
from snakeik.ik.exact.model import ExactModel, check_tol, exact_model
from snakeik.ik.redundancy import limit_violation
from snakeik.model.angles import TWO_PI, wrap_angle
from snakeik.model.bounds import MAX_THETA1_SAMPLES
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import EXACT_TOL_MM
from snakeik.model.validate import as_points, check_int, check_positive

__all__ = ["SelfMotion", "feasible_theta1_intervals", "self_motion"]

#: Branches per theta1: two roots u of eq. 4 times the sign of sin(theta4) (4 links); one (2 links).
_BRANCHES = {2: 1, 4: 4}
#: Intervals closer than this (rad) are merged into one on the circle.
_MERGE_GAP_RAD = 1e-15


@dataclass(frozen=True)
class _BaseTarget:
    """One target in the robot's base frame, with the robot's exact-solver constants."""

    model: ExactModel
    #: shape (3,), mm, base frame (base pose and insertion removed)
    point: NDArray[np.float64]


def _base_target(robot: object, target: ArrayLike) -> _BaseTarget:
    """Check ``robot`` (a supported module) and ``target`` (one point, mm), and move it to the base frame."""
    rob = check_robot(robot)
    p = as_points(target, "target")
    if p.shape != (3,):
        raise ValueError(f"target must be one point of shape (3,) (x, y, z in mm), got shape {p.shape}")
    if not rob._base_is_identity:
        T = rob.base_pose
        p = (p - T[:3, 3]) @ T[:3, :3]
        rob = rob.at_origin()
    return _BaseTarget(model=exact_model(rob), point=p)


# ----------------------------------------------------------------------------- feasible theta1 set
def _c_intervals(m: ExactModel, p: NDArray[np.float64], tol_mm: float) -> list[tuple[float, float]]:
    """Feasible set in ``c = cos(theta1 - phi)`` as sorted closed intervals ``(lo, hi)`` (eq. 7).

    Feasibility changes only at the breakpoints of eq. 7, so it is decided at each
    breakpoint and at one point inside each open segment between two of them; runs
    of feasible pieces (point, segment, point, ...) become one interval.
    """
    x, y, z = (np.array([v]) for v in p)
    r = np.hypot(x, y)
    P2 = x * x + y * y + z * z
    bp = np.unique(xb.c_breakpoints(m, r, P2)[0])
    mids = 0.5 * (bp[1:] + bp[:-1])
    point_ok = xb.violation_at_c(m, bp, r, P2) <= tol_mm
    segment_ok = xb.violation_at_c(m, mids, r, P2) <= tol_mm
    pieces: list[tuple[float, float, bool]] = []  # the closed set alternates point k, segment (k, k+1), ...
    for k in range(bp.size):
        pieces.append((float(bp[k]), float(bp[k]), bool(point_ok[k])))
        if k < mids.size:
            pieces.append((float(bp[k]), float(bp[k + 1]), bool(segment_ok[k])))
    out: list[tuple[float, float]] = []
    start: float | None = None
    end = 0.0
    for lo, hi, ok in pieces:
        if ok:
            start, end = (lo if start is None else start), hi
        elif start is not None:
            out.append((start, end))
            start = None
    if start is not None:
        out.append((start, end))
    return out


def _four_link_intervals(m: ExactModel, p: NDArray[np.float64], tol_mm: float) -> NDArray[np.float64]:
    """Feasible theta1 (joint angle, rad) of a 4-link module: each c-interval gives psi = +-acos(c)."""
    phi = math.atan2(p[1], p[0])
    shift = phi - m.offset[0]
    psi: list[tuple[float, float]] = []
    for ca, cb in _c_intervals(m, p, tol_mm):
        lo, hi = math.acos(min(cb, 1.0)), math.acos(max(ca, -1.0))
        psi.append((lo, hi))
        psi.append((-hi, -lo))
    return _merge_on_circle([(shift + a, shift + b) for a, b in psi])


def _two_link_intervals(m: ExactModel, p: NDArray[np.float64], tol_mm: float) -> NDArray[np.float64]:
    """Feasible theta1 (joint angle, rad) of a 2-link module, as degenerate intervals ``[v, v]``.

    Off the base axis theta1 is phi or phi + pi; on it (``hypot(x, y) <= tol_mm``)
    either every theta1 or none reaches.
    """
    if math.hypot(p[0], p[1]) <= tol_mm:
        _, dist = xb.branches2(m, np.array([0.0]), p[0], p[1], p[2])
        return np.array([[-math.pi, math.pi]]) if dist[0, 0] <= tol_mm else np.empty((0, 2))
    phi = math.atan2(p[1], p[0])
    points = []
    for t in (phi, phi + math.pi):
        _, dist = xb.branches2(m, np.array(t), p[0], p[1], p[2])
        if dist[0] <= tol_mm:
            v = wrap_angle(float(t - m.offset[0]))
            points.append((v, v))
    return np.array(sorted(points)).reshape(-1, 2)


def _merge_on_circle(intervals: Sequence[tuple[float, float]]) -> NDArray[np.float64]:
    """Wrap intervals ``(lo, hi)`` (rad) into [-pi, pi] (splitting at pi) and merge the overlapping ones."""
    pieces = []
    for a, b in intervals:
        if b - a >= TWO_PI:
            pieces.append((-math.pi, math.pi))
            continue
        a0 = wrap_angle(float(a))
        b0 = a0 + (b - a)
        if b0 > math.pi:
            pieces.append((a0, math.pi))
            pieces.append((-math.pi, b0 - TWO_PI))
        else:
            pieces.append((a0, b0))
    pieces.sort()
    merged: list[tuple[float, float]] = []
    for a, b in pieces:
        if merged and a <= merged[-1][1] + _MERGE_GAP_RAD:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return np.array(merged, dtype=float).reshape(-1, 2)


def _feasible_intervals(target: _BaseTarget, tol_mm: float) -> NDArray[np.float64]:
    """Feasible theta1 intervals (k, 2), rad, of a checked target in the base frame."""
    if target.model.n == 2:
        return _two_link_intervals(target.model, target.point, tol_mm)
    return _four_link_intervals(target.model, target.point, tol_mm)


def feasible_theta1_intervals(
    robot: Robot, target: ArrayLike, *, tol_mm: float = EXACT_TOL_MM
) -> NDArray[np.float64]:
    """The exact set of joint-1 angles for which a lead module reaches ``target``.

    Parameters
    ----------
    robot : Robot
        A supported 4-link module (2-link: the one or two isolated theta1 values,
        or the whole circle for a target on the base axis, as degenerate intervals).
    target : array_like, shape (3,)
        Tip target in mm, world frame.
    tol_mm : float
        Tolerance used to decide feasibility at the end points, mm.

    Returns
    -------
    intervals : ndarray, shape (k, 2)
        Disjoint closed intervals ``[lo, hi]`` of joint 1 (rad, offset removed) with
        ``-pi <= lo <= hi <= pi`` (an interval through pi is split in two), sorted;
        ``(0, 2)`` when the target is unreachable.  Joint limits are not applied.

    Raises
    ------
    ValueError
        For a robot the exact solver does not support, a target that is not one
        finite point, or a ``tol_mm`` that is not positive.

    References
    ----------
    Eqs. 6-7 of ``docs/exact_solver.md``: feasibility depends on ``cos(theta1 - phi)`` only.
    """
    base = _base_target(robot, target)
    tol = check_positive(tol_mm, "tol_mm")
    return _feasible_intervals(base, tol)


# ----------------------------------------------------------------------------- sampled family
@dataclass(frozen=True, eq=False)
class SelfMotion:
    """The whole solution family of one target.

    Attributes
    ----------
    target : ndarray, shape (3,)
        The target, mm (world frame).
    intervals : ndarray, shape (k, 2)
        Exact feasible joint-1 intervals, rad (:func:`feasible_theta1_intervals`).
    theta1 : ndarray, shape (s,)
        Sampled joint-1 values inside the intervals (end points included), rad, sorted.
    q : ndarray, shape (s, b, n)
        Configuration of every branch ``b`` at each sample, rad: 4 for 4 links (two
        roots of eq. 4 times the sign of sin theta4), 1 for 2 links (theta2 follows
        from theta1; the samples are the one or two isolated theta1 values, or the
        whole circle for a target on the base axis).
    valid : ndarray of bool, shape (s, b)
        Branch exists (reaches the target within ``tol_mm``, inside the joint limits)
        at that sample.
    error_mm : ndarray, shape (s, b)
        Tip error of each sampled configuration, mm.
    reachable : bool
        At least one valid configuration.
    """

    target: NDArray[np.float64]
    intervals: NDArray[np.float64]
    theta1: NDArray[np.float64]
    q: NDArray[np.float64]
    valid: NDArray[np.bool_]
    error_mm: NDArray[np.float64]
    reachable: bool

    def summary(self) -> str:
        """One-line text summary: the intervals, the samples and how many configurations are valid."""
        x, y, z = (float(v) for v in self.target)
        head = f"self-motion of ({x:.4g}, {y:.4g}, {z:.4g}) mm"
        if not self.reachable:
            return f"{head}: unreachable (no valid configuration)"
        span = float(np.sum(self.intervals[:, 1] - self.intervals[:, 0]))
        err = self.error_mm[self.valid]
        return (
            f"{head}: {len(self.intervals)} theta1 interval(s), {span:.4g} rad in all; "
            f"{self.theta1.size} samples, {int(np.count_nonzero(self.valid))}/{self.valid.size} "
            f"configurations valid, error mm max {err.max():.3g}"
        )


def _theta1_samples(intervals: NDArray[np.float64], samples: int) -> NDArray[np.float64]:
    """About ``samples`` theta1 values (rad) over ``intervals (k, 2)``, in proportion to their lengths.

    Every interval gets at least its two end points (one for a degenerate interval);
    the result is sorted and without repeats.
    """
    if intervals.size == 0:
        return np.empty(0)
    lengths = intervals[:, 1] - intervals[:, 0]
    total = float(lengths.sum())
    pieces = []
    for (a, b), length in zip(intervals, lengths, strict=True):
        k = 2 if total <= 0 else max(2, round(samples * float(length) / total))
        pieces.append(np.linspace(a, b, k) if b > a else np.array([a]))
    return np.unique(np.concatenate(pieces))


@dataclass(frozen=True)
class _Branches:
    """Every branch at each theta1 sample."""

    #: shape (s, b, n), joint angles, rad
    q: NDArray[np.float64]
    #: shape (s, b), tip error, mm
    error_mm: NDArray[np.float64]


def _branches_at(m: ExactModel, p: NDArray[np.float64], theta1: NDArray[np.float64]) -> _Branches:
    """The closed-form branches (eq. 5; 2 links: theta2 = atan2) at joint angles ``theta1 (s,)``, rad."""
    t1_dh = theta1 + m.offset[0]
    if m.n == 4:
        th, _ = xb.branches4(m, t1_dh, p[0], p[1], p[2])
    else:
        th, _ = xb.branches2(m, t1_dh, p[0], p[1], p[2])
    q = xb.to_joint(m, th).reshape(theta1.size, _BRANCHES[m.n], m.n)
    tip = xb.fk_theta(m, q + np.asarray(m.offset))
    return _Branches(q=q, error_mm=np.linalg.norm(tip - p, axis=-1))


def self_motion(
    robot: Robot, target: ArrayLike, *, samples: int = 181, tol_mm: float = EXACT_TOL_MM
) -> SelfMotion:
    """All solution branches of one target, sampled along joint 1, plus the exact feasible intervals.

    Parameters
    ----------
    robot : Robot
        A supported 2- or 4-link module.
    target : array_like, shape (3,)
        Tip target in mm, world frame.
    samples : int
        Number of theta1 samples spread over the feasible intervals (in
        proportion to their lengths, each interval's end points included, so the
        family can hold a few more).
    tol_mm : float
        Tip error (mm) below which a sampled configuration is valid.

    Returns
    -------
    SelfMotion
        Empty (``reachable`` False, no samples) when the target is unreachable.

    Raises
    ------
    ValueError
        For a robot the exact solver does not support, a target that is not one
        finite point, ``samples`` outside [1, ``MAX_THETA1_SAMPLES``] or a ``tol_mm`` that is
        not finite or below the robot's float64 floor (``ExactModel.tol_floor_mm``).

    References
    ----------
    Eqs. 4-7 of ``docs/exact_solver.md``.
    """
    samples = check_int(samples, "samples", minimum=1, maximum=MAX_THETA1_SAMPLES)
    base = _base_target(robot, target)
    tol = check_tol(base.model, tol_mm)
    m, p = base.model, base.point
    intervals = _feasible_intervals(base, tol)
    theta1 = _theta1_samples(intervals, samples)
    branches = _branches_at(m, p, theta1)
    valid = branches.error_mm <= tol
    if not m.full_turn and branches.q.size:
        valid &= limit_violation(branches.q, m.limits) <= xb.LIMIT_SLACK_RAD
    return SelfMotion(
        target=np.array(target, dtype=float),
        intervals=intervals,
        theta1=theta1,
        q=branches.q,
        valid=valid,
        error_mm=branches.error_mm,
        reachable=bool(valid.any()),
    )
