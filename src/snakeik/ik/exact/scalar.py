"""The single-target shape of the exact solver, criterion "closest" on full-turn joint ranges.

numpy costs about a microsecond per call, far more than the arithmetic of one
target, so one target goes through this path: the branch geometry of
:mod:`snakeik.ik.exact.branch` -- the templates the batch path calls with numpy --
on Python floats, with the candidates and the ranking of the batch path
(:func:`snakeik.ik.exact.solver.solve_exact`).
``tests/test_exact_single_vs_batch.py`` checks that both agree on more than
100,000 targets.  :func:`solve_one` returns ``None`` for a target it cannot place
(unreachable), and the caller then runs the batch path.

What is written here is the candidate search only: which theta1 values are tried
and how the branches there are ranked.  The functions that evaluate branches call
the templates (``roots(MATH, ...)``, ``root_branches(MATH, ...)``, ``gn_step(MATH,
...)``) and are decorated with :func:`~snakeik.ik.exact.branch.inline_templates`,
which compiles each with the templates' float bodies written in (a Python call per
template use would cost more than its arithmetic; see the measurements in
:mod:`snakeik.ik.exact.branch`).  Results are plain tuples (documented by a
type alias) rather than dataclasses: building a frozen dataclass costs about a
microsecond on the 2-core machine, more than a branch's arithmetic, and
:func:`_branches4` runs at least once per target.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from snakeik.ik.exact import branch as br
from snakeik.ik.exact.branch import (
    MATH,
    frame1,
    gn_step,
    inlinable,
    inline_templates,
    root_branches,
    root_terms,
    roots,
    theta2,
    theta3,
    tip2,
    tip4,
    violation,
    violation_at_c,
)
from snakeik.ik.exact.model import ExactModel
from snakeik.model.angles import TWO_PI, wrap_angle

#: Largest theta1 step (rad) of the "closest" refinement (eq. 9).
REFINE_MAX_RAD = 0.5
#: |dq/dtheta1|^2 above which the one step is not trusted (the branch turns fast: u ~ 0 or a fold) ...
GAIN_MAX = 1000.0
#: ... unless the choice is already this near to the reference (squared joint distance, rad^2).
REFINE_MIN_SQ = 1e-12
#: theta1 offsets (rad) tried on both sides of the choice when one step is not trusted (next to an
#: end point the branches move like a square root of the offset), then up to FOLD_STEPS
#: Gauss-Newton steps; the batch path uses the same tuple, so both rank the same candidates.
_OFFS = [0.2 * 4.0**-k for k in range(12)]
FOLD_OFFSETS = tuple([-v for v in _OFFS] + _OFFS[::-1])
FOLD_STEPS = 3
#: Added to the cost of a candidate that is within tol_mm but not exact (ranked after every exact one).
NOT_EXACT = 1e24

#: Joint angles, rad (a list: built once per candidate that wins).
Joints = list[float]
#: :func:`_branches4`: ``(q, cost, j, cost_exact, near_cost, step, gain)`` -- the best
#: configuration (None when no branch is within tol_mm), its cost (squared joint distance
#: to the reference, +NOT_EXACT when not exact, inf: none), the index and cost of the best
#: exact branch (cost inf: none), the nearest cost of a branch that is not exact here (it
#: ends just past this theta1), and the Gauss-Newton step (eq. 9, clamped) of branch j
#: with its ``|q'|^2`` (0.0, 0.0 when not asked for).
Best = tuple[Joints | None, float, int, float, float, float, float]
#: :func:`_branch_one`: ``(cost, q, viol, step)``.
One = tuple[float, Joints, float, float]
#: :func:`solve_one`: ``(q, tip, error_mm)``: joint angles (rad, wrapped into [-pi, pi)),
#: tip (mm) and its distance to the target (mm).
Solution = tuple[Joints, tuple[float, float, float], float]

# Angles are wrapped by _wrap, the float formula of snakeik.model.angles.wrap_angle, written into
# its callers by inline_templates (a call of wrap_angle per angle would cost more than the arithmetic).
# The joint differences of a Gauss-Newton step are wrapped as batch.gn_step wraps them (the same
# bits, so that both paths take the same step); joint distances wrap with floor here and rint in the
# batch path (search._sq_dist; round() costs three floors), the same up to the last bit.
_INV = 1.0 / TWO_PI
_PI = math.pi
_floor = math.floor


@inlinable
def _wrap(a: float) -> float:
    """``a`` wrapped into [-pi, pi), rad (:func:`snakeik.model.angles.wrap_angle` for a float)."""
    return a - TWO_PI * _floor((a + _PI) * _INV)


def _clamp(step: float) -> float:
    return -REFINE_MAX_RAD if step < -REFINE_MAX_RAD else (REFINE_MAX_RAD if step > REFINE_MAX_RAD else step)


@inlinable
def _joints(m: ExactModel, t1: float, t2: float, t3: float, t4: float) -> Joints:
    """Joint angles (rad, wrapped into [-pi, pi)) of DH angles (wrap_angle inlined, see above)."""
    off = m.offset
    q1 = _wrap(t1 - off[0])
    q2 = _wrap(t2 - off[1])
    q3 = _wrap(t3 - off[2])
    q4 = _wrap(t4 - off[3])
    return [q1, q2, q3, q4]


@inline_templates
def _branches4(
    m: ExactModel,
    x: float,
    y: float,
    z: float,
    t1: float,
    shift: Sequence[float],
    exact_mm: float,
    tol_mm: float,
    want_step: bool = False,
) -> Best:
    """The four branches at ``t1`` (DH), ranked as the batch path ranks them (see :data:`Best`).

    ``shift`` is the reference in DH angles (reference + offsets).  The cost of a
    branch is its squared wrapped joint distance to the reference, ``+NOT_EXACT`` when
    its violation measure is above ``exact_mm``; branches above ``tol_mm`` are out.
    """
    qx, qy, qz, K, at_q, u1, u2, miss = roots(MATH, m, x, y, z, t1)
    s1, s2, s3, s4r = shift
    d1 = _wrap(t1 - s1)
    d1s = d1 * d1
    best = None
    best_cost = math.inf
    j_exact, cost_exact, near_cost = 0, math.inf, math.inf
    keep = (0.0, 0.0, 0.0, 0.0)
    j = -1
    for u in (u1, u2):  # branches 0, 1 (u1; sin theta4 >= 0, <= 0) and 2, 3 (u2)
        viol, c4, s4, uc3, t3, t2p, t4p, t2m, t4m = root_branches(MATH, m, K, qz, at_q, u, miss, s3)
        d3 = _wrap(t3 - s3)
        for sj, t2, t4 in ((s4, t2p, t4p), (-s4, t2m, t4m)):
            j += 1
            d2 = _wrap(t2 - s2)
            d4 = _wrap(t4 - s4r)
            cost = d1s + d2 * d2 + d3 * d3 + d4 * d4
            if viol > exact_mm:  # not exact here: the branch ends just past t1 (as the batch path)
                if cost < near_cost:
                    near_cost = cost
                if viol > tol_mm:
                    continue
                cost += NOT_EXACT
            elif cost < cost_exact:
                j_exact, cost_exact = j, cost
                keep = (u, c4, sj, uc3)
            if cost < best_cost:
                best_cost, best = cost, (t2, t3, t4)
    q = None
    if best is not None:
        t2, t3, t4 = best
        q = _joints(m, t1, t2, t3, t4)
    if not want_step or q is None or cost_exact == math.inf:
        return q, best_cost, j_exact, cost_exact, near_cost, 0.0, 0.0
    u, c4, sj, uc3 = keep
    # q is branch j_exact (the best exact branch is the best branch): its joint angles minus the
    # reference, wrapped as batch.gn_step wraps them
    o1, o2, o3, o4 = m.offset
    e1 = _wrap(q[0] - (s1 - o1))
    e2 = _wrap(q[1] - (s2 - o2))
    e3 = _wrap(q[2] - (s3 - o3))
    e4 = _wrap(q[3] - (s4r - o4))
    step, gain = gn_step(MATH, m, qx, qy, qz, K, u, c4, sj, uc3, e1, e2, e3, e4)
    return q, best_cost, j_exact, cost_exact, near_cost, _clamp(step), gain


@inline_templates
def _branch_one(
    m: ExactModel,
    x: float,
    y: float,
    z: float,
    t1: float,
    j: int,
    shift: Sequence[float],
    exact_mm: float = math.inf,
    want_step: bool = False,
) -> One:
    """Branch ``j`` at ``t1`` only (root ``j // 2``, sign of sin theta4 ``(-1)**j``; as
    :func:`snakeik.ik.exact.batch.branch4_one`): ``(cost, q, viol, step)``, with
    ``want_step`` the clamped Gauss-Newton step (0.0 when the branch is not exact there)."""
    qx, qy, qz, K, at_q, u1, u2, miss = roots(MATH, m, x, y, z, t1)
    u = u1 if j < 2 else u2
    c4, s4, uc3, wx = root_terms(MATH, m, K, u)
    t3 = theta3(MATH, m, qz, u, uc3, shift[2])
    viol = violation(MATH, m, u, miss)
    if j % 2:
        s4 = -s4
    t2 = theta2(MATH, m, at_q, s4, wx)
    t4 = math.atan2(s4, c4)
    d1 = _wrap(t1 - shift[0])
    d2 = _wrap(t2 - shift[1])
    d3 = _wrap(t3 - shift[2])
    d4 = _wrap(t4 - shift[3])
    q = _joints(m, t1, t2, t3, t4)
    step = 0.0
    if want_step and viol <= exact_mm:
        o1, o2, o3, o4 = m.offset  # joint angles minus the reference, as batch.gn_step wraps them
        e1 = _wrap(q[0] - (shift[0] - o1))
        e2 = _wrap(q[1] - (shift[1] - o2))
        e3 = _wrap(q[2] - (shift[2] - o3))
        e4 = _wrap(q[3] - (shift[3] - o4))
        step, _ = gn_step(MATH, m, qx, qy, qz, K, u, c4, s4, uc3, e1, e2, e3, e4)
        step = _clamp(step)
    return d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4, q, viol, step


# ----------------------------------------------------------------------------- feasible theta1 set
def _quad_roots(a: float, b: float, c: float) -> tuple[float, ...]:
    """Real roots of a c^2 + b c + c0 (as :func:`snakeik.ik.exact.batch.quad_roots_in`)."""
    scale = max(abs(a), abs(b), abs(c))
    if scale == 0.0:
        return ()
    a, b, c = a / scale, b / scale, c / scale
    if abs(a) > 1e-13:
        disc = b * b - 4.0 * a * c
        if disc < -1e-12:
            return ()
        qq = -0.5 * (b + math.copysign(math.sqrt(disc) if disc > 0.0 else 0.0, b))
        r1 = qq / a
        return (r1, c / qq) if qq != 0.0 else (r1, r1)
    if abs(b) > 1e-13:
        return (-c / b,)
    return ()


def _c_points(m: ExactModel, r: float, K0: float) -> list[float]:
    """The distinct c = cos(theta1 - phi) values of the feasible set: the breakpoints (eq. 7) and
    segment midpoints of the batch path's ``_feasible_points``, repeats dropped (a repeated c has
    the measure of its first copy), all in [-1, 1]."""
    bp = [-1.0, 1.0]
    for qa, qb, qc in br.c_quadratics(m, r, K0):
        found = _quad_roots(qa, qb, qc)
        bp.extend(v if abs(v) <= 1.0 else -1.0 for v in found)
        bp.extend((-1.0, -1.0)[len(found) :])
    bp.sort()
    return list(dict.fromkeys(bp + [0.5 * (bp[k] + bp[k + 1]) for k in range(7)]))


@inline_templates
def _nearest_theta1(
    m: ExactModel, x: float, y: float, z: float, t1_ref: float, exact_mm: float, tol_mm: float
) -> float | None:
    """theta1 of the feasible set nearest to ``t1_ref`` (the batch path's ``nearest_only``), or None.

    Candidates are tested in order of their distance to the reference (a stable sort,
    ties in index order), so the first exact one is the batch path's argmin.
    """
    r = math.hypot(x, y)
    K0 = br.k0(m, x * x + y * y + z * z)
    cs = _c_points(m, r, K0)
    phi = math.atan2(y, x)
    psi_ref = wrap_angle(t1_ref - phi)
    apsi = abs(psi_ref)
    gaps = [abs(math.acos(c) - apsi) for c in cs]
    chosen = None
    for k in sorted(range(len(cs)), key=gaps.__getitem__):
        v = violation_at_c(MATH, m, cs[k], r, K0)
        if v <= exact_mm:
            chosen = k
            break
        if v <= tol_mm and chosen is None:
            chosen = k
    if chosen is None:
        return None
    best = math.acos(cs[chosen])
    return phi - best if psi_ref < 0 else phi + best


# ----------------------------------------------------------------------------- the steps of solve_one
def _project(
    m: ExactModel,
    x: float,
    y: float,
    z: float,
    t1: float,
    shift: Sequence[float],
    exact_mm: float,
    tol_mm: float,
    best: Joints | None,
    cost: float,
) -> Joints | None:
    """Best of ``best`` (at ``cost``) and the branches at the feasible theta1 nearest to ``t1``."""
    t1n = _nearest_theta1(m, x, y, z, t1, exact_mm, tol_mm)
    if t1n is not None:
        hit = _branches4(m, x, y, z, t1n, shift, exact_mm, tol_mm)
        if hit[1] < cost:
            return hit[0]
    return best


@dataclass(frozen=True)
class _Choice:
    """A configuration and its cost (squared joint distance to the reference, rad^2)."""

    q: Joints
    cost: float


def _end_points(
    m: ExactModel,
    x: float,
    y: float,
    z: float,
    shift: Sequence[float],
    exact_mm: float,
    tol_mm: float,
    best: Joints,
    cost: float,
) -> _Choice:
    """Best of ``best`` and the branches at every end point of the feasible set, theta1 =
    phi +- acos(c) for each c of :func:`_c_points` (as the batch path's end-point candidates
    for a branch that ends just past theta1 of the reference)."""
    phi = math.atan2(y, x)
    psi = [math.acos(c) for c in _c_points(m, math.hypot(x, y), br.k0(m, x * x + y * y + z * z))]
    for t1e in [phi + v for v in psi] + [phi - v for v in psi]:
        q, c = _branches4(m, x, y, z, t1e, shift, exact_mm, tol_mm)[:2]
        if c < cost and q is not None:
            best, cost = q, c
    return _Choice(best, cost)


def _fold_refine(
    m: ExactModel,
    x: float,
    y: float,
    z: float,
    shift: Sequence[float],
    exact_mm: float,
    tol_mm: float,
    best: Joints,
    cost: float,
) -> Joints:
    """The branches at FOLD_OFFSETS from theta1 of ``best``, then FOLD_STEPS Gauss-Newton steps
    along the best one (as the batch path's ``_fold_refine``: same candidates, same order).

    ``cost`` is below NOT_EXACT, so only an exact branch can beat it.
    """
    t1c = best[0] + m.offset[0]
    t_best, j_best, moved = t1c, 0, False
    for dt in FOLD_OFFSETS:
        q, c, j = _branches4(m, x, y, z, t1c + dt, shift, exact_mm, tol_mm)[:3]
        if c < cost and q is not None:
            best, cost, j_best = q, c, j
            t_best, moved = t1c + dt, True
    if not moved:
        return best
    for _ in range(FOLD_STEPS):
        step = _branch_one(m, x, y, z, t_best, j_best, shift, exact_mm, want_step=True)[3]
        cost2, q2, viol2, _ = _branch_one(m, x, y, z, t_best + step, j_best, shift)
        if viol2 > tol_mm:
            break
        if viol2 > exact_mm:
            cost2 += NOT_EXACT
        if not cost2 < cost:
            break  # the next step would be the same one
        best, cost, t_best = q2, cost2, t_best + step
    return best


@inline_templates
def _finish(m: ExactModel, x: float, y: float, z: float, q: Joints | None, tol_mm: float) -> Solution | None:
    """``(q, tip, error_mm)`` of the 4-link ``q`` by the forward chain, or None when ``q`` is None
    or misses ``tol_mm``."""
    if q is None:
        return None
    off = m.offset
    cos, sin = math.cos, math.sin
    t1, t2, t3, t4 = q[0] + off[0], q[1] + off[1], q[2] + off[2], q[3] + off[3]
    px, py, pz = tip4(m, cos(t1), sin(t1), cos(t2), sin(t2), cos(t3), sin(t3), cos(t4), sin(t4))
    err = math.sqrt((px - x) ** 2 + (py - y) ** 2 + (pz - z) ** 2)
    if err > tol_mm:
        return None  # the batch path rechecks with true tip errors
    return q, (px, py, pz), err


def solve_one(
    m: ExactModel,
    x: float,
    y: float,
    z: float,
    ref: Sequence[float],
    exact_mm: float,
    tol_mm: float,
    tracking: bool = True,
) -> Solution | None:
    """Best configuration for criterion "closest" (full-turn joint ranges).

    Parameters
    ----------
    m : ExactModel
        A model with full-turn joint ranges.
    x, y, z : float
        Target, mm, base frame.
    ref : sequence of float, length n
        Reference configuration, rad.
    exact_mm, tol_mm : float
        Tip errors (mm) for a candidate to count as exact / as reached.
    tracking : bool
        A reference was given: look for the nearest member (:func:`nearest_member`); False
        (the default zero reference) keeps the local answer.

    Returns
    -------
    Solution or None
        ``(q, tip, error_mm)`` (see :data:`Solution`); for a target that no theta1 reaches
        (eq. 7), the nearest boundary configuration (:func:`nearest4`, ``error_mm > tol_mm``);
        ``None`` when the target needs the batch path (a branch that ends just past theta1
        of the reference is nearer than the choice and no exact candidate is found, or the
        choice misses ``tol_mm`` by the forward chain).
    """
    if m.n == 2:
        return _solve2(m, x, y, z, ref, exact_mm, tol_mm)
    off = m.offset
    shift = (ref[0] + off[0], ref[1] + off[1], ref[2] + off[2], ref[3] + off[3])
    t1 = shift[0]
    # beyond reach: the target is farther than tol_mm + a2 + a3 + a4 from the circle of O1 (radius
    # a1 about the base axis), so no theta1 reaches it (eq. 7 would find none): eq. 8' directly
    far = m.a[1] + m.a[2] + m.a[3] + tol_mm
    r1 = math.hypot(x, y) - m.a[0]
    if r1 * r1 + z * z > far * far:
        return nearest4(m, x, y, z, t1)
    best, cost, j, cost_exact, near_cost, step, gain = _branches4(
        m, x, y, z, t1, shift, exact_mm, tol_mm, True
    )
    # flagged: the local answer is not to be trusted as the nearest member (no exact branch at
    # theta1_ref, the step lands past the end of its branch, a fold next to the reference, a fast turn)
    flagged = True
    if cost_exact == math.inf:  # no exact branch at theta1_ref: projection onto the feasible set
        t1n = _nearest_theta1(m, x, y, z, t1, exact_mm, tol_mm)
        if t1n is None and best is None:
            # no theta1 reaches the target (eq. 7 is exact): the nearest point in closed form (eq. 8'),
            # as the batch path's nearest reachable point
            return nearest4(m, x, y, z, t1)
        if t1n is not None:
            hit = _branches4(m, x, y, z, t1n, shift, exact_mm, tol_mm)
            if hit[1] < cost:
                best, cost = hit[0], hit[1]
        return _finish(
            m,
            x,
            y,
            z,
            (_nearest(m, x, y, z, ref, shift, best, cost, flagged, exact_mm, tol_mm) if tracking else best),
            tol_mm,
        )
    flagged = False
    # one Gauss-Newton step along theta1 for the best exact branch (eq. 9)
    if step != 0.0:
        cost2, q2, viol2, _ = _branch_one(m, x, y, z, t1 + step, j, shift)
        if viol2 <= tol_mm:
            if viol2 > exact_mm:
                cost2 += NOT_EXACT
            if cost2 < cost:
                best, cost = q2, cost2
        else:
            flagged = True  # the branch ends within one step: a fold next to the reference
    if best is None:
        return None  # cannot happen (an exact branch exists); for the type checker
    if near_cost < cost:
        # a branch that is not exact here is nearer: it ends just past theta1_ref, so every exact
        # end point, then the local search (as the batch path's near-end case)
        if cost >= NOT_EXACT:
            return None
        end = _end_points(m, x, y, z, shift, exact_mm, tol_mm, best, cost)
        best, cost = end.q, end.cost
        best = _fold_refine(m, x, y, z, shift, exact_mm, tol_mm, best, cost)
        flagged = True
    elif gain > GAIN_MAX and REFINE_MIN_SQ < cost < NOT_EXACT:
        # the branch turns fast (u ~ 0, a fold): refine as the batch path's _fold_refine
        best = _fold_refine(m, x, y, z, shift, exact_mm, tol_mm, best, cost)
        flagged = True
    return _finish(
        m,
        x,
        y,
        z,
        (_nearest(m, x, y, z, ref, shift, best, cost, flagged, exact_mm, tol_mm) if tracking else best),
        tol_mm,
    )


def joint_sq_distance(q: Sequence[float], ref: Sequence[float]) -> float:
    """Squared wrapped joint distance ``sum wrap(q_i - ref_i)^2``, rad^2 (the metric of "closest")."""
    total = 0.0
    for a, b in zip(q, ref, strict=True):
        d = _wrap(a - b)
        total += d * d
    return total


def near_singular(m: ExactModel, t4: float) -> bool:
    """Whether DH theta4 (rad) is within ``NEAREST_RADIUS`` of where the local step is not trusted.

    The folds of the family (theta4 = 0 or pi, s4 = 0: two branches meet and theta1 turns
    back), the tip on joint 3's axis (u = 0, theta4 = +-acos(-a3/a4): theta3 turns fast),
    and every theta4 when a2 < a3 (the roots of eq. 4 can also meet, D = 0 in eq. 7).
    """
    if m.L < 0.0:
        return True
    w0 = abs(_wrap(t4))
    if w0 < NEAREST_RADIUS or math.pi - w0 < NEAREST_RADIUS:
        return True
    c = -m.a[2] / m.a[3]
    return -1.0 <= c <= 1.0 and abs(w0 - math.acos(c)) < NEAREST_RADIUS


def needs_nearest(m: ExactModel, cost: float, flagged: bool, gap_mm: float) -> int:
    """What the nearest-member step does with a choice at squared distance ``cost`` (rad^2).

    A member nearer than the choice and within ``NEAREST_RADIUS`` has joint distance
    ``D < min(sqrt(cost), NEAREST_RADIUS)`` and so its tip -- the target -- within
    ``m.lipschitz_mm * D`` of the reference's tip: when the target is farther
    (``gap_mm = |target - fk(reference)|``) there is none and the choice is kept.
    Otherwise the window is searched when the choice is outside the radius (a member
    inside may exist) or the local answer is flagged (see :func:`solve_one`: no exact
    branch at theta1_ref, a fold within the step, a fast turn, or the reference or the
    choice :func:`near_singular`); an unflagged choice inside the radius (a smooth
    branch, the common tracking step) is polished: Gauss-Newton steps (eq. 9) along its
    branch to the local minimum.  The batch path decides with this function.

    Returns
    -------
    int
        0: keep the choice; 1: polish it; 2: search the window (then polish).
    """
    if not NEAREST_SKIP * NEAREST_SKIP < cost < NOT_EXACT:
        return 0
    if gap_mm >= m.lipschitz_mm * min(math.sqrt(cost), NEAREST_RADIUS):
        return 0
    return 2 if flagged or cost > NEAREST_RADIUS * NEAREST_RADIUS else 1


@inline_templates
def tip_gap(m: ExactModel, x: float, y: float, z: float, shift: Sequence[float]) -> float:
    """``|target - fk(reference)|``, mm (``shift``: the reference in DH angles)."""
    cos, sin = math.cos, math.sin
    t1, t2, t3, t4 = shift
    px, py, pz = tip4(m, cos(t1), sin(t1), cos(t2), sin(t2), cos(t3), sin(t3), cos(t4), sin(t4))
    return math.sqrt((px - x) ** 2 + (py - y) ** 2 + (pz - z) ** 2)


#: The last reference (DH) whose tip :func:`_nearest` computed, and that tip (one entry: the default
#: zero reference of one-off calls repeats; a tracking loop's reference changes every call).
_LAST_TIP: list[tuple[object, Sequence[float], tuple[float, float, float]]] = [(None, (), (0.0, 0.0, 0.0))]


@inline_templates
def _nearest(
    m: ExactModel,
    x: float,
    y: float,
    z: float,
    ref: Sequence[float],
    shift: Sequence[float],
    best: Joints | None,
    cost: float,
    flagged: bool,
    exact_mm: float,
    tol_mm: float,
) -> Joints | None:
    """``best`` improved by :func:`nearest_member` where :func:`needs_nearest` says so (the same
    tests, cheapest first: the distance, the Lipschitz bound, then the flags)."""
    if best is None or cost >= NOT_EXACT:
        return best
    d1 = _wrap(best[0] - ref[0])
    d2 = _wrap(best[1] - ref[1])
    d3 = _wrap(best[2] - ref[2])
    d4 = _wrap(best[3] - ref[3])
    cost = d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4
    if not NEAREST_SKIP * NEAREST_SKIP < cost < NOT_EXACT:
        return best
    last_m, last_shift, tip = _LAST_TIP[0]
    if last_m is not m or last_shift != shift:
        t1, t2, t3, t4 = shift
        cos, sin = math.cos, math.sin
        tip = tip4(m, cos(t1), sin(t1), cos(t2), sin(t2), cos(t3), sin(t3), cos(t4), sin(t4))
        _LAST_TIP[0] = (m, tuple(shift), tip)
    gap = math.sqrt((tip[0] - x) ** 2 + (tip[1] - y) ** 2 + (tip[2] - z) ** 2)
    if gap >= m.lipschitz_mm * min(math.sqrt(cost), NEAREST_RADIUS):
        return best
    flagged = flagged or near_singular(m, shift[3]) or near_singular(m, best[3] + m.offset[3])
    how = needs_nearest(m, cost, flagged, gap)
    if not how:
        return best
    return nearest_member(m, x, y, z, shift, best, cost, exact_mm, tol_mm, how == 2)[0]


@inline_templates
def _solve2(
    m: ExactModel, x: float, y: float, z: float, ref: Sequence[float], exact_mm: float, tol_mm: float
) -> Solution | None:
    """The 2-link module: theta1 = phi, phi + pi or the reference's, theta2 aimed at the target."""
    off = m.offset
    phi = math.atan2(y, x)
    best = None
    best_cost = math.inf
    near = None  # nearest surface point when none is within tol_mm (as batch nearest2 ranks them)
    near_cost = math.inf
    cos, sin = math.cos, math.sin
    for t1 in (phi, phi + math.pi, ref[0] + off[0]):
        qx, qy, _ = frame1(MATH, m, t1, x, y, z)
        q1 = _wrap(t1 - off[0])
        q2 = _wrap(math.atan2(qy, qx) - off[1])
        c1, c2 = q1 + off[0], q2 + off[1]
        px, py, pz = tip2(m, cos(c1), sin(c1), cos(c2), sin(c2))
        err = math.sqrt((px - x) ** 2 + (py - y) ** 2 + (pz - z) ** 2)
        if err > tol_mm:
            if best is None:  # only needed while nothing is reached
                d1 = _wrap(q1 - ref[0])
                d2 = _wrap(q2 - ref[1])
                cost = err + 1e-9 * math.sqrt(d1 * d1 + d2 * d2)
                if cost < near_cost:
                    near_cost, near = cost, ([q1, q2], (px, py, pz), err)
            continue
        d1 = _wrap(q1 - ref[0])
        d2 = _wrap(q2 - ref[1])
        cost = math.sqrt(d1 * d1 + d2 * d2)
        if err > exact_mm:
            cost += 1e12
        if cost < best_cost:
            best_cost, best = cost, ([q1, q2], (px, py, pz), err)
    if best is None and near is not None and near[2] > 2.0 * tol_mm:
        return near  # unreachable (the closed-form nearest point, eq. 8 for two links)
    return best


def nearest4(m: ExactModel, x: float, y: float, z: float, t1_ref: float) -> Solution:
    """The nearest boundary configuration of an unreachable 4-link target, on floats.

    :func:`snakeik.ik.exact.batch.nearest4_closed` for one target (the same candidates in
    the same order, so both shapes return the same configuration): the extremes of
    ``g_b(w)`` over ``w = r c - a1 in [-r - a1, r - a1]`` for each meridian circle ``b``
    and torus ``|u|``, theta1 = phi +- acos(c) nearer ``t1_ref`` (DH, rad), then
    theta2, theta3 aimed at the target on that torus and theta4 = 0 or pi.

    Returns
    -------
    Solution
        ``(q, tip, error_mm)``: joint angles (rad, wrapped), tip (mm), its distance (mm).
    """
    a1, a2 = m.a[0], m.a[1]
    r = math.hypot(x, y)
    A = x * x + y * y + z * z - a1 * a1 + a2 * a2
    wlo, whi = -r - a1, r - a1
    az = abs(z)
    k = a1 / a2  # the stationary points w / sqrt(w^2 + z^2) = -b a1 / a2, b = +1 then -1
    ws = [wlo, whi, 0.0 if wlo < 0.0 < whi else (wlo if wlo >= 0.0 else whi)]
    if k < 1.0:
        w = k / math.sqrt(1.0 - k * k) * az
        ws.append(min(max(-w, wlo), whi))
        ws.append(min(max(w, wlo), whi))
    else:
        ws.append(wlo)
        ws.append(wlo)
    best, best_w, best_k = math.inf, 0.0, 0
    u_max, u_min = abs(m.umax), abs(m.umin)
    sq = math.sqrt
    for w in ws:
        h = A - 2.0 * a1 * w
        g = 2.0 * a2 * sq(w * w + az * az)
        sp = h - g
        sm = h + g
        sp = sq(sp) if sp > 0.0 else 0.0
        sm = sq(sm) if sm > 0.0 else 0.0
        # candidates in the order of batch.nearest4_closed's k = 2 * (u is umin) + (b is -1)
        for d, kk in ((abs(sp - u_max), 0), (abs(sm - u_max), 1), (abs(sp - u_min), 2), (abs(sm - u_min), 3)):
            if d < best or (d == best and kk < best_k):
                best, best_w, best_k = d, w, kk
    if r > 0.0:
        phi = math.atan2(y, x)
        c = (best_w + a1) / r
        psi = math.acos(-1.0 if c < -1.0 else (1.0 if c > 1.0 else c))
        plus, minus = phi + psi, phi - psi
        t1 = plus if abs(_wrap(plus - t1_ref)) <= abs(_wrap(minus - t1_ref)) else minus
    else:
        t1 = t1_ref
    cos, sin = math.cos, math.sin
    c1, s1 = cos(t1), sin(t1)
    e1, e2 = m.eps[0], m.eps[1]
    qx, qy, qz = x * c1 + y * s1 - a1, e1 * z, -e1 * (y * c1 - x * s1)
    bb = 1.0 if best_k % 2 == 0 else -1.0
    ue = m.umax if best_k < 2 else m.umin
    t2 = math.atan2(bb * qy, bb * qx)
    su = 1.0 if ue >= 0 else -1.0
    t3 = math.atan2(e2 * su * qz, su * (bb * math.hypot(qx, qy) - a2))
    t4 = 0.0 if best_k < 2 else math.pi
    o1, o2, o3, o4 = m.offset
    q = [_wrap(t1 - o1), _wrap(t2 - o2), _wrap(t3 - o3), _wrap(t4 - o4)]
    t1, t2, t3, t4 = q[0] + o1, q[1] + o2, q[2] + o3, q[3] + o4
    px, py, pz = br.tip4(m, cos(t1), sin(t1), cos(t2), sin(t2), cos(t3), sin(t3), cos(t4), sin(t4))
    err = math.sqrt((px - x) ** 2 + (py - y) ** 2 + (pz - z) ** 2)
    return q, (px, py, pz), err


# ----------------------------------------------------------------------------- the nearest member
#: "closest" finds the nearest member of the self-motion family among those within this joint
#: distance (rad) of the reference: the tracking regime, where the reference is the previous solution.
NEAREST_RADIUS = 0.125
#: A choice this near to the reference (rad) is not searched further (the gap is at most this).
NEAREST_SKIP = 1e-4
#: theta1 samples on each side of the reference in the window (spacing R / _WINDOW_SAMPLES).
_WINDOW_SAMPLES = 8
#: Two neighbouring samples of a branch farther apart than this (rad) are bisected ...
_CHORD_RAD = 0.002
#: ... down to this theta1 spacing (rad), at most _MAX_EVALS theta1 values per target.
_MIN_SPACING_RAD = 1e-9
_MAX_EVALS = 400
#: Gauss-Newton steps (eq. 9) along the best branch at the end.
_POLISH_STEPS = 8
#: ... each halved up to this many times where it overshoots.
_POLISH_HALVINGS = 6

#: :func:`_members`: per branch j = 0..3, ``(viol, t2, t3, t4)`` (DH, rad; viol mm).
Members = list[tuple[float, float, float, float]]


@inline_templates
def _members(m: ExactModel, x: float, y: float, z: float, t1: float, t3_ref: float) -> Members:
    """The four branches at ``t1`` (DH): the larger root u first (so that labels do not swap where
    K = 0), each with both signs of sin(theta4); the last entry says whether that order is
    :func:`_branch_one`'s ``j`` with roots swapped (1.0) or not (0.0)."""
    _qx, _qy, qz, K, at_q, u1, u2, miss = roots(MATH, m, x, y, z, t1)
    out = []
    swapped = u2 > u1
    for u in (u2, u1) if swapped else (u1, u2):
        viol, _c4, _s4, _uc3, t3, t2p, t4p, t2m, t4m = root_branches(MATH, m, K, qz, at_q, u, miss, t3_ref)
        out.append((viol, t2p, t3, t4p))
        out.append((viol, t2m, t3, t4m))
    out.append((1.0 if swapped else 0.0, 0.0, 0.0, 0.0))
    return out


def _theta1_pieces(
    m: ExactModel, x: float, y: float, z: float, lo: float, hi: float, tol_mm: float
) -> list[tuple[float, float]]:
    """The feasible theta1 (DH) inside ``[lo, hi]``: closed intervals from eq. 7 (exact end points)."""
    r = math.hypot(x, y)
    K0 = br.k0(m, x * x + y * y + z * z)
    if r <= 0.0:
        ok = violation_at_c(MATH, m, 1.0, r, K0) <= tol_mm
        return [(lo, hi)] if ok else []
    bp = [-1.0, 1.0]
    for qa, qb, qc in br.c_quadratics(m, r, K0):
        bp.extend(v for v in _quad_roots(qa, qb, qc) if -1.0 < v < 1.0)
    bp = sorted(set(bp))
    cint: list[tuple[float, float]] = []
    start = None
    for k, c in enumerate(bp):
        pt_ok = violation_at_c(MATH, m, c, r, K0) <= tol_mm
        seg_ok = k + 1 < len(bp) and violation_at_c(MATH, m, 0.5 * (c + bp[k + 1]), r, K0) <= tol_mm
        if pt_ok and start is None:
            start = c
        if pt_ok and seg_ok:
            continue
        if start is not None:
            cint.append((start, c))
            start = None
    phi = math.atan2(y, x)
    # every breakpoint is a piece boundary (a branch may end there inside the feasible set)
    cuts = list(itertools.pairwise(bp))
    cint = [(max(a, ca), min(b, cb)) for ca, cb in cint for a, b in cuts if max(a, ca) <= min(b, cb)]
    out = []
    for ca, cb in cint:
        pa, pb = math.acos(min(cb, 1.0)), math.acos(max(ca, -1.0))
        for a, b in ((pa, pb), (-pb, -pa)):
            mid = phi + 0.5 * (a + b)
            k0 = round((0.5 * (lo + hi) - mid) / TWO_PI)
            for k in (k0 - 1, k0, k0 + 1):
                s = phi + k * TWO_PI
                A, B = max(lo, s + a), min(hi, s + b)
                if A <= B:
                    out.append((A, B))
    return sorted(out)


def nearest_member(
    m: ExactModel,
    x: float,
    y: float,
    z: float,
    shift: Sequence[float],
    best: Joints,
    cost: float,
    exact_mm: float,
    tol_mm: float,
    window: bool = True,
) -> tuple[Joints, float]:
    """The member of the self-motion family nearest to the reference, from the choice ``best``.

    Any member nearer than ``best`` (squared joint distance ``cost``, rad^2) has
    ``|theta1 - theta1_ref| < sqrt(cost)``, so the search is confined to the window
    ``theta1_ref +- R``, ``R = min(2^ceil(log2 sqrt(cost)), NEAREST_RADIUS)`` (a power of
    two: the same window for a choice that differs in its last bits).  Inside it: the
    exact feasible pieces (eq. 7, their end points are the folds), ``_WINDOW_SAMPLES``
    samples per side anchored at theta1_ref, all four branches at each; neighbouring
    samples of a branch more than ``_CHORD_RAD`` apart that might hold a nearer member are
    bisected (the fast turn of theta3 next to u = 0, the square-root turn next to a fold),
    then ``_POLISH_STEPS`` Gauss-Newton steps (eq. 9) along the best branch.  Exact
    members (violation <= ``exact_mm``) rank before merely reached ones, as elsewhere.

    With ``window=False`` only the polish runs, from the choice.

    Returns
    -------
    (q, cost) : joint angles (rad, wrapped) and squared joint distance (rad^2) of the best.
    """
    if not (NEAREST_SKIP * NEAREST_SKIP < cost < NOT_EXACT):
        return best, cost
    d0 = math.sqrt(cost)
    R = min(2.0 ** math.ceil(math.log2(d0)), NEAREST_RADIUS)
    t1r = shift[0]
    s1, s2, s3, s4 = shift
    pieces = _theta1_pieces(m, x, y, z, t1r - R, t1r + R, tol_mm) if window else []
    h = R / _WINDOW_SAMPLES
    evals = 0
    best_t1, best_j = math.nan, -1

    def dists(t1: float, mem: Members) -> list[float]:
        d1 = _wrap(t1 - s1)
        base = d1 * d1
        out = []
        for viol, t2, t3, t4 in mem[:4]:
            if viol > tol_mm:
                out.append(math.inf)
                continue
            d2, d3, d4 = _wrap(t2 - s2), _wrap(t3 - s3), _wrap(t4 - s4)
            c = base + d2 * d2 + d3 * d3 + d4 * d4
            out.append(c + NOT_EXACT if viol > exact_mm else c)
        return out

    heap: list[tuple[float, int, tuple[float, Members, list[float]], tuple[float, Members, list[float]]]] = []
    tick = 0

    def take(sample: tuple[float, Members, list[float]]) -> None:
        nonlocal cost, best, best_t1, best_j
        t, mem, dd = sample
        for j in range(4):
            if dd[j] < cost:
                cost, best_t1 = dd[j], t
                best_j = j ^ 2 if mem[4][0] else j  # as _branch_one labels it
                _viol, t2, t3, t4 = mem[j]
                best = _joints(m, t, t2, t3, t4)

    def bound(sa: tuple[float, Members, list[float]], sb: tuple[float, Members, list[float]]) -> float:
        """A lower bound of the distance between two samples, -1 when they need no bisection."""
        (ta, ma, da), (tb, mb, db) = sa, sb
        if tb - ta <= _MIN_SPACING_RAD:
            return -1.0
        lb = math.inf
        for j in range(4):
            if da[j] == math.inf or db[j] == math.inf:
                continue
            va, vb = ma[j], mb[j]
            e1 = ta - tb
            e2, e3, e4 = _wrap(va[1] - vb[1]), _wrap(va[2] - vb[2]), _wrap(va[3] - vb[3])
            chord = math.sqrt(e1 * e1 + e2 * e2 + e3 * e3 + e4 * e4)
            if chord > _CHORD_RAD:
                lb = min(lb, math.sqrt(min(da[j], db[j])) - 0.75 * chord)
        return -1.0 if lb == math.inf else max(lb, 0.0)

    for A, B in pieces:
        ks = range(math.ceil((A - t1r) / h), math.floor((B - t1r) / h) + 1)
        ts = sorted({A, B, *[t1r + k * h for k in ks if A < t1r + k * h < B]})
        samples = []
        for t in ts:
            mem = _members(m, x, y, z, t, s3)
            sample = (t, mem, dists(t, mem))
            take(sample)
            samples.append(sample)
        evals += len(ts)
        for k in range(len(samples) - 1):
            lb = bound(samples[k], samples[k + 1])
            if 0.0 <= lb < R:
                tick += 1
                heapq.heappush(heap, (lb, tick, samples[k], samples[k + 1]))
    # bisect the pairs that might hold a nearer member, most promising first
    while heap and evals < _MAX_EVALS:
        lb, _, sa, sb = heapq.heappop(heap)
        if lb >= R or lb * lb >= cost:
            break  # no member nearer than the best and within the radius between any two samples left
        tm = 0.5 * (sa[0] + sb[0])
        mm = _members(m, x, y, z, tm, s3)
        mid = (tm, mm, dists(tm, mm))
        take(mid)
        evals += 1
        for pa, pb in ((sa, mid), (mid, sb)):
            lb2 = bound(pa, pb)
            if 0.0 <= lb2 < R and lb2 * lb2 < cost:
                tick += 1
                heapq.heappush(heap, (lb2, tick, pa, pb))
    if best_j < 0:  # no sample beats the choice: polish the choice itself, on its own branch
        best_t1 = best[0] + m.offset[0]
        mem = _members(m, x, y, z, best_t1, s3)
        for j in range(4):
            viol, t2, t3, t4 = mem[j]
            if viol <= exact_mm and joint_sq_distance(_joints(m, best_t1, t2, t3, t4), best) <= 1e-18:
                best_j = j ^ 2 if mem[4][0] else j  # as _branch_one labels it
                break
        if best_j < 0:
            return best, cost
    t_best = best_t1
    step = _branch_one(m, x, y, z, t_best, best_j, shift, exact_mm, want_step=True)[3]
    for _ in range(_POLISH_STEPS):
        if not abs(step) > 1e-12:
            break  # converged (or no step at a fold)
        moved, gained = False, 0.0
        for _half in range(_POLISH_HALVINGS):  # a step past a fold or too long: halve it
            cost2, q2, viol2, step2 = _branch_one(m, x, y, z, t_best + step, best_j, shift, exact_mm, True)
            if viol2 <= exact_mm and cost2 < cost:
                gained = cost - cost2
                best, cost, t_best, moved = q2, cost2, t_best + step, True
                step = step2  # the next step, from where this one landed
                break
            step *= 0.5
        if not moved or gained <= 1e-15 * cost:
            break
    return best, cost
    t_best = best_t1
    for _ in range(_POLISH_STEPS):
        step = _branch_one(m, x, y, z, t_best, best_j, shift, exact_mm, want_step=True)[3]
        moved = False
        for _half in range(_POLISH_HALVINGS):  # a step past a fold or too long: halve it
            if step == 0.0:
                break
            cost2, q2, viol2, _ = _branch_one(m, x, y, z, t_best + step, best_j, shift)
            if viol2 <= exact_mm and cost2 < cost:
                best, cost, t_best, moved = q2, cost2, t_best + step, True
                break
            step *= 0.5
        if not moved:
            break
    return best, cost
