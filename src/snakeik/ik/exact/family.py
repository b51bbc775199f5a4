"""The self-motion family of one target: exact feasible theta1 intervals and sampled branches.

Public through :mod:`snakeik.ik.exact.solver` (``self_motion``, ``feasible_theta1_intervals``,
``SelfMotion``).  Equation numbers refer to ``docs/exact_solver.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from snakeik.ik.exact import batch as xb
from snakeik.ik.exact.model import ExactModel, exact_model
from snakeik.ik.redundancy import limit_violation
from snakeik.model.kinematics import _check_robot
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_TOL_MM
from snakeik.model.validate import as_points, check_int, check_positive

__all__ = ["SelfMotion", "feasible_theta1_intervals", "self_motion"]

_LIMIT_SLACK_RAD = xb.LIMIT_SLACK_RAD


def _to_joint(m: ExactModel, theta):
    return xb.to_joint(m, theta)


def _robot_and_point(robot, target):
    robot = _check_robot(robot)
    p = as_points(target, "target")
    if p.shape != (3,):
        raise ValueError(f"target must be one point of shape (3,) (x, y, z in mm), got shape {p.shape}")
    if not robot._base_is_identity:
        T = robot.base_pose
        p = (p - T[:3, 3]) @ T[:3, :3]
        robot = robot.at_origin()
    return robot, exact_model(robot), p


def _c_intervals(m: ExactModel, p, tol_mm: float):
    """Feasible set in c = cos(theta1 - phi) as a list of closed intervals (eq. 7)."""
    x, y, z = (np.array([v]) for v in p)
    r = np.hypot(x, y)
    P2 = x * x + y * y + z * z
    bp = np.unique(xb.c_breakpoints(m, r, P2)[0])
    mids = 0.5 * (bp[1:] + bp[:-1])
    thr = tol_mm
    pt_ok = xb.violation_at_c(m, bp, r, P2) <= thr
    seg_ok = xb.violation_at_c(m, mids, r, P2) <= thr
    out = []
    cur = None
    for k in range(bp.size):
        # the closed set alternates point k, open segment (k, k+1), point k+1, ...
        if pt_ok[k]:
            cur = [bp[k], bp[k]] if cur is None else [cur[0], bp[k]]
        elif cur is not None:
            out.append(tuple(cur))
            cur = None
        if k < mids.size:
            if seg_ok[k]:
                cur = [bp[k], bp[k + 1]] if cur is None else [cur[0], bp[k + 1]]
            elif cur is not None:
                out.append(tuple(cur))
                cur = None
    if cur is not None:
        out.append(tuple(cur))
    return out


def feasible_theta1_intervals(robot: Robot, target, *, tol_mm: float = EXACT_TOL_MM) -> np.ndarray:
    """The exact set of joint-1 angles for which a 4-link module reaches ``target``.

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
    """
    robot, m, p = _robot_and_point(robot, target)
    tol = check_positive(tol_mm, "tol_mm")
    phi = math.atan2(p[1], p[0])
    off = m.offset[0]
    if m.n == 2:
        if math.hypot(p[0], p[1]) <= tol:
            th, d = xb.branches2(m, np.array([0.0]), p[0], p[1], p[2])
            return np.array([[-math.pi, math.pi]]) if d[0, 0] <= tol else np.empty((0, 2))
        pts = []
        for t in (phi, phi + math.pi):
            th, d = xb.branches2(m, np.array(t), p[0], p[1], p[2])
            if d[0] <= tol:
                v = float(xb.wrap(t - off))
                pts.append((v, v))
        return np.array(sorted(pts)).reshape(-1, 2)
    psi_iv = []
    for ca, cb in _c_intervals(m, p, tol):
        lo, hi = math.acos(min(cb, 1.0)), math.acos(max(ca, -1.0))
        psi_iv.append((lo, hi))
        psi_iv.append((-hi, -lo))
    return _merge_on_circle([(phi - off + a, phi - off + b) for a, b in psi_iv])


def _merge_on_circle(intervals):
    """Wrap intervals into [-pi, pi] (splitting at pi) and merge the overlapping ones."""
    pieces = []
    two = 2 * math.pi
    for a, b in intervals:
        if b - a >= two:
            pieces.append((-math.pi, math.pi))
            continue
        a0 = (a + math.pi) % two - math.pi
        b0 = a0 + (b - a)
        if b0 > math.pi:
            pieces.append((a0, math.pi))
            pieces.append((-math.pi, b0 - two))
        else:
            pieces.append((a0, b0))
    pieces.sort()
    merged = []
    for a, b in pieces:
        if merged and a <= merged[-1][1] + 1e-15:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return np.array(merged, dtype=float).reshape(-1, 2)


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
        Sampled joint-1 values inside the intervals (end points included), rad.
    q : ndarray, shape (s, b, n)
        Configuration of every branch ``b`` at each sample, rad: 4 for 4 links (two
        roots of eq. 4 times the sign of sin theta4), 1 for 2 links (theta2 follows
        from theta1; the samples are the one or two isolated theta1 values, or the
        whole circle for a target on the base axis).
    valid : ndarray of bool, shape (s, b)
        Branch exists (reaches the target within ``tol_mm``) at that sample.
    error_mm : ndarray, shape (s, b)
        Tip error of each sampled configuration, mm.
    reachable : bool
        At least one valid configuration.
    """

    target: np.ndarray
    intervals: np.ndarray
    theta1: np.ndarray
    q: np.ndarray
    valid: np.ndarray
    error_mm: np.ndarray
    reachable: bool


def self_motion(robot: Robot, target, *, samples: int = 181, tol_mm: float = EXACT_TOL_MM) -> SelfMotion:
    """All solution branches of one target, sampled along joint 1, plus the exact feasible intervals.

    Parameters
    ----------
    robot : Robot
        A supported 2- or 4-link module.
    target : array_like, shape (3,)
        Tip target in mm, world frame.
    samples : int
        Number of joint-1 samples spread over the feasible intervals (in
        proportion to their lengths, each interval's end points included).
    tol_mm : float
        Tip error (mm) below which a sampled configuration is valid.

    Returns
    -------
    SelfMotion
    """
    samples = check_int(samples, "samples", minimum=1)
    world_robot = _check_robot(robot)
    intervals = feasible_theta1_intervals(world_robot, target, tol_mm=tol_mm)
    robot, m, p = _robot_and_point(world_robot, target)
    lengths = intervals[:, 1] - intervals[:, 0] if intervals.size else np.empty(0)
    t = []
    total = float(lengths.sum()) if lengths.size else 0.0
    for (a, b), ln in zip(intervals, lengths):
        k = 2 if total <= 0 else max(2, int(round(samples * ln / total)))
        t.append(np.linspace(a, b, k) if b > a else np.array([a]))
    t1 = np.unique(np.concatenate(t)) if t else np.empty(0)
    t1_dh = t1 + m.offset[0]
    if m.n == 4:
        th, _ = xb.branches4(m, t1_dh, p[0], p[1], p[2])
    else:
        th, _ = xb.branches2(m, t1_dh, p[0], p[1], p[2])
    q = _to_joint(m, th).reshape(t1.size, 4 if m.n == 4 else 1, m.n)
    tip = xb.fk_theta(m, q + np.asarray(m.offset))
    err = np.linalg.norm(tip - p, axis=-1)
    valid = err <= tol_mm
    if not m.full_turn and q.size:
        valid &= limit_violation(q, m.limits) <= _LIMIT_SLACK_RAD
    return SelfMotion(
        target=np.array(target, dtype=float),
        intervals=intervals,
        theta1=t1,
        q=q,
        valid=valid,
        error_mm=err,
        reachable=bool(valid.any()),
    )
