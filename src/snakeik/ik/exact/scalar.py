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
    m: ExactModel, x: float, y: float, z: float, ref: Sequence[float], exact_mm: float, tol_mm: float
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

    Returns
    -------
    Solution or None
        ``(q, tip, error_mm)`` (see :data:`Solution`); ``None`` when the target needs
        the batch path (unreachable, or a branch that ends just past theta1 of the
        reference is nearer than the choice and no exact candidate is found).
    """
    if m.n == 2:
        return _solve2(m, x, y, z, ref, exact_mm, tol_mm)
    off = m.offset
    shift = (ref[0] + off[0], ref[1] + off[1], ref[2] + off[2], ref[3] + off[3])
    t1 = shift[0]
    best, cost, j, cost_exact, near_cost, step, gain = _branches4(
        m, x, y, z, t1, shift, exact_mm, tol_mm, True
    )
    if cost_exact == math.inf:  # no exact branch at theta1_ref: projection onto the feasible set
        return _finish(m, x, y, z, _project(m, x, y, z, t1, shift, exact_mm, tol_mm, best, cost), tol_mm)
    # one Gauss-Newton step along theta1 for the best exact branch (eq. 9)
    if step != 0.0:
        cost2, q2, viol2, _ = _branch_one(m, x, y, z, t1 + step, j, shift)
        if viol2 <= tol_mm:
            if viol2 > exact_mm:
                cost2 += NOT_EXACT
            if cost2 < cost:
                best, cost = q2, cost2
    if best is None:
        return None  # cannot happen (an exact branch exists); for the type checker
    if near_cost < cost:
        # a branch that is not exact here is nearer: it ends just past theta1_ref, so every exact
        # end point, then the local search (as the batch path's near-end case)
        if cost >= NOT_EXACT:
            return None
        end = _end_points(m, x, y, z, shift, exact_mm, tol_mm, best, cost)
        best, cost = end.q, end.cost
        return _finish(m, x, y, z, _fold_refine(m, x, y, z, shift, exact_mm, tol_mm, best, cost), tol_mm)
    if gain > GAIN_MAX and REFINE_MIN_SQ < cost < NOT_EXACT:
        # the branch turns fast (u ~ 0, a fold): refine as the batch path's _fold_refine
        best = _fold_refine(m, x, y, z, shift, exact_mm, tol_mm, best, cost)
    return _finish(m, x, y, z, best, tol_mm)


@inline_templates
def _solve2(
    m: ExactModel, x: float, y: float, z: float, ref: Sequence[float], exact_mm: float, tol_mm: float
) -> Solution | None:
    """The 2-link module: theta1 = phi, phi + pi or the reference's, theta2 aimed at the target."""
    off = m.offset
    phi = math.atan2(y, x)
    best = None
    best_cost = math.inf
    cos, sin = math.cos, math.sin
    for t1 in (phi, phi + math.pi, ref[0] + off[0]):
        qx, qy, _ = frame1(MATH, m, t1, x, y, z)
        q1 = _wrap(t1 - off[0])
        q2 = _wrap(math.atan2(qy, qx) - off[1])
        c1, c2 = q1 + off[0], q2 + off[1]
        px, py, pz = tip2(m, cos(c1), sin(c1), cos(c2), sin(c2))
        err = math.sqrt((px - x) ** 2 + (py - y) ** 2 + (pz - z) ** 2)
        if err > tol_mm:
            continue  # the batch path rechecks with true tip errors
        d1 = _wrap(q1 - ref[0])
        d2 = _wrap(q2 - ref[1])
        cost = math.sqrt(d1 * d1 + d2 * d2)
        if err > exact_mm:
            cost += 1e12
        if cost < best_cost:
            best_cost, best = cost, ([q1, q2], (px, py, pz), err)
    return best
