"""The single-target shape of the exact solver: the same closed form as
:mod:`._exact_batch` (stage 1, theta1 of the reference) in plain ``math``.

numpy costs about a microsecond per call, far more than the arithmetic of one
target, so one target goes through this path; ``tests/test_exact_scalar.py``
checks that it agrees with the batch path.  It returns ``None`` for a target it
cannot place (unreachable), and the caller then runs the batch path.
"""

from __future__ import annotations

import math

from snakeik.ik.exact.batch import U_FREE_MM
from snakeik.ik.exact.model import ExactModel

_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / _TWO_PI
_PI = math.pi
#: Largest theta1 step (rad) of the "closest" refinement (as in exact.py).
REFINE_MAX_RAD = 0.5
#: |dq/dtheta1|^2 above which the one step is not trusted (exact._GAIN_MAX) ...
GAIN_MAX = 1000.0
#: ... unless the choice is already this near to the reference (squared joint distance, rad^2).
REFINE_MIN_SQ = 1e-12
#: theta1 offsets (rad) and Gauss-Newton steps of the refinement (exact._FOLD_OFFSETS, _FOLD_STEPS).
_OFFS = [0.2 * 4.0**-k for k in range(12)]
FOLD_OFFSETS = tuple([-v for v in _OFFS] + _OFFS[::-1])
FOLD_STEPS = 3


def _wrap(a: float) -> float:
    return a - _TWO_PI * math.floor((a + _PI) * _INV_TWO_PI)


def _tip4(m: ExactModel, t1, t2, t3, t4):
    a1, a2, a3, a4 = m.a
    e1, e2, e3 = m.eps
    c3, s3, c4, s4 = math.cos(t3), math.sin(t3), math.cos(t4), math.sin(t4)
    u = a3 + a4 * c4
    wx = a2 + u * c3
    wy = -e2 * e3 * a4 * s4
    wz = e2 * u * s3
    c2, s2 = math.cos(t2), math.sin(t2)
    px = a1 + c2 * wx - s2 * wy
    py = -e1 * wz
    pz = e1 * (s2 * wx + c2 * wy)
    c1, s1 = math.cos(t1), math.sin(t1)
    return c1 * px - s1 * py, s1 * px + c1 * py, pz


def _tip2(m: ExactModel, t1, t2):
    a1, a2 = m.a
    e1 = m.eps[0]
    px = a1 + a2 * math.cos(t2)
    pz = e1 * a2 * math.sin(t2)
    c1, s1 = math.cos(t1), math.sin(t1)
    return c1 * px, s1 * px, pz


def _quad_roots(a, b, c):
    """Real roots of a c^2 + b c + c0 (as :func:`._exact_batch._quad_roots_in`)."""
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


def _c_points(m: ExactModel, x, y, z):
    """The 15 c = cos(theta1 - phi) values of the feasible set (as ``exact._feasible_points``):
    the sorted breakpoints (eq. 7) and the segment midpoints; with r, r^2 and K0."""
    a1, a2, a3, a4 = m.a
    L = m.L
    r = math.hypot(x, y)
    K0 = x * x + y * y + z * z + a1 * a1 - a2 * a2 - a4 * a4 + a3 * a3
    k1 = -2.0 * a1 * r
    r2 = r * r
    a22 = 4.0 * a2 * a2
    bp = [-1.0, 1.0]
    for ue in (m.umin, m.umax):
        roots = _quad_roots(
            -k1 * k1 + a22 * r2,
            4.0 * a3 * ue * k1 - 2.0 * K0 * k1,
            L * ue * ue + 4.0 * a3 * ue * K0 - K0 * K0 - a22 * r2,
        )
        for v in roots:
            bp.append(v if abs(v) <= 1.0 else -1.0)
        if len(roots) < 2:
            bp.extend((-1.0, -1.0)[len(roots) :])
    roots = _quad_roots(k1 * k1 - L * r2, 2.0 * K0 * k1, K0 * K0 + L * r2)
    for v in roots:
        bp.append(v if abs(v) <= 1.0 else -1.0)
    if len(roots) < 2:
        bp.extend((-1.0, -1.0)[len(roots) :])
    bp.sort()
    cs = bp + [0.5 * (bp[k] + bp[k + 1]) for k in range(7)]
    return cs, r, r2, K0


def _nearest_theta1(m: ExactModel, x, y, z, t1_ref, exact_mm, tol_mm):
    """theta1 of the feasible set nearest to ``t1_ref`` (the batch path's ``nearest_only``), or None.

    Candidates are tested in order of their distance to the reference, so the
    first exact one is the batch path's argmin.
    """
    a1, a2, a3, a4 = m.a
    L = m.L
    a22 = 4.0 * a2 * a2
    cs, r, r2, K0 = _c_points(m, x, y, z)
    phi = math.atan2(y, x)
    psi_ref = _wrap(t1_ref - phi)
    apsi = abs(psi_ref)
    # every c is in [-1, 1] already (end points +-1, roots kept only when |c| <= 1, midpoints);
    # a repeated c (padding, midpoints of repeats) is dropped: its measure is that of its first
    # copy, which comes first in the order; a stable sort by gap keeps ties in index order, as
    # sorting (gap, k) pairs did
    cs = list(dict.fromkeys(cs))
    acos = math.acos
    gaps = [abs(acos(c) - apsi) for c in cs]
    # the violation measure of _exact_batch.violation_at_c at each c, inlined
    ka = 2.0 * a1 * r
    a3x4 = 4.0 * a3
    L4 = 4.0 * L
    Lm = 32.0 * abs(L) * a2 * a2
    umin, umax = m.umin, m.umax
    sqrt, copysign = math.sqrt, math.copysign
    fallback = None
    for k in sorted(range(len(cs)), key=gaps.__getitem__):
        c = cs[k]
        K = K0 - ka * c
        h = 1.0 - c * c
        h2 = r2 * (h if h > 0.0 else 0.0)
        B = a3x4 * K
        C0 = -(K * K + a22 * h2)
        disc = B * B - L4 * C0
        sq = sqrt(disc) if disc > 0.0 else 0.0
        qq = -0.5 * (B + copysign(sq, B))
        u1 = qq / L
        u2 = C0 / qq if (qq != 0.0 and disc > 0.0) else u1
        v1 = max(umin - u1, u1 - umax, 0.0)
        v2 = max(umin - u2, u2 - umax, 0.0)
        miss = -disc / (Lm * max(abs(u1), 1e-300)) if disc < 0.0 else 0.0
        v = (v1 if v1 <= v2 else v2) + miss
        if v <= exact_mm:
            fallback = k
            break
        if v <= tol_mm and fallback is None:
            fallback = k
    if fallback is None:
        return None
    best = math.acos(min(max(cs[fallback], -1.0), 1.0))
    return phi - best if psi_ref < 0 else phi + best


def _roots4(m: ExactModel, x, y, z, t1):
    """Target in frame 1 at ``t1`` and the two roots u of the quadratic (eqs. 2-3), as floats.

    Returns ``(qx, qy, qz, K, u1, u2, miss)``: ``u2 = u1`` where the roots do not split,
    and ``miss`` (mm) measures how far a negative discriminant is from a real root.
    One copy of this prelude serves every scalar branch routine.
    """
    a1, a2, a3, a4 = m.a
    e1 = m.eps[0]
    c1, s1 = math.cos(t1), math.sin(t1)
    qx = x * c1 + y * s1 - a1
    qy = e1 * z
    qz = -e1 * (y * c1 - x * s1)
    K = qx * qx + qy * qy + qz * qz - a2 * a2 - a4 * a4 + a3 * a3
    B = 4.0 * a3 * K
    C0 = -(K * K + 4.0 * a2 * a2 * qz * qz)
    L = m.L
    disc = B * B - 4.0 * L * C0
    sq = math.sqrt(disc) if disc > 0.0 else 0.0
    qq = -0.5 * (B + math.copysign(sq, B))
    u1 = qq / L
    u2 = C0 / qq if (qq != 0.0 and disc > 0.0) else u1
    miss = -disc / (32.0 * abs(L) * a2 * a2 * max(abs(u1), 1e-300)) if disc < 0.0 else 0.0
    return qx, qy, qz, K, u1, u2, miss


def _gn_step(m: ExactModel, qx, qy, qz, K, u, c4, s4, uc3, d1, d2, d3, d4):
    """Gauss-Newton step along theta1 for one branch (eq. 9, as ``_exact_batch.gn_step``).

    ``d1..d4`` are the wrapped joint differences to the reference.  Returns
    ``(step, H)``: the step clamped to ``REFINE_MAX_RAD`` and ``|q'|^2``, or
    ``(0.0, inf)`` where the derivative is undefined (a fold, ``s4 = 0``).
    """
    a1, a2, a3, a4 = m.a
    e1, e2, e3 = m.eps
    dqx = -e1 * qz
    dqz = e1 * (qx + a1)
    dK = 2.0 * e1 * a1 * qz
    fu = 2.0 * m.L * u + 4.0 * a3 * K
    if fu == 0.0 or s4 == 0.0:
        return 0.0, math.inf
    du = -((4.0 * a3 * u - 2.0 * K) * dK - 8.0 * a2 * a2 * qz * dqz) / fu
    dt4 = -du / (a4 * s4)
    duc3 = (dK - 2.0 * a3 * du) / (2.0 * a2)
    n3 = uc3 * uc3 + qz * qz
    dt3 = (uc3 * e2 * dqz - e2 * qz * duc3) / n3 if n3 > 0.0 else 0.0
    nq = qx * qx + qy * qy
    dA = -qy * dqx / nq if nq > 0.0 else 0.0
    wx = a2 + uc3
    wy = -e2 * e3 * a4 * s4
    nw = wx * wx + wy * wy
    dB = (wx * (-e2 * e3 * a4 * c4 * dt4) - wy * duc3) / nw if nw > 0.0 else 0.0
    dt2 = dA - dB
    H = 1.0 + dt2 * dt2 + dt3 * dt3 + dt4 * dt4
    step = -(d1 + d2 * dt2 + d3 * dt3 + d4 * dt4) / H
    if not math.isfinite(step):
        return 0.0, math.inf
    return min(max(step, -REFINE_MAX_RAD), REFINE_MAX_RAD), H


def _branches4(m: ExactModel, x, y, z, t1, ref, exact_mm, tol_mm, want_step=False, j_force=-1):
    """Best of the four branches at ``t1`` (as the batch path: ranked by the violation measure).

    Returns ``(q, cost, j_exact, d2_exact, step)``: the best configuration (list, rad,
    or None), its cost (squared joint distance, +1e24 when not exact, inf when none
    is within ``tol_mm``), index and squared distance of the best exact branch (or of
    branch ``j_force``), and (with ``want_step``) the Gauss-Newton step in theta1 for
    that branch (eq. 9), the nearest cost of a branch that does not exist at ``t1``
    (u clamped) and ``|q'|^2`` of the step.
    """
    a1, a2, a3, a4 = m.a
    e1, e2, e3 = m.eps
    off = m.offset
    qx, qy, qz, K, u1, u2, miss = _roots4(m, x, y, z, t1)
    at_q = math.atan2(qy, qx)
    floor = math.floor
    atan2 = math.atan2
    q1 = t1 - off[0]
    q1 -= _TWO_PI * floor((q1 + _PI) * _INV_TWO_PI)
    d1 = q1 - ref[0]
    d1 -= _TWO_PI * floor((d1 + _PI) * _INV_TWO_PI)
    d1 *= d1
    us3 = e2 * qz
    umin, umax = m.umin, m.umax
    o2, o3, o4 = off[1], off[2], off[3]
    r2, r3, r4 = ref[1], ref[2], ref[3]
    best = None
    best_cost = math.inf
    j_exact, d2_exact = 0, math.inf
    near_cost = math.inf  # nearest branch that does not exist here (u clamped into its range)
    k4 = -e2 * e3 * a4
    j = -1
    for u in (u1, u2):  # branches 0, 1 (u1, s4 >= 0, s4 <= 0) and 2, 3 (u2): shared u, c4, theta3
        viol = max(umin - u, u - umax, 0.0) + miss
        c4 = (u - a3) / a4
        if c4 > 1.0:
            c4 = 1.0
        elif c4 < -1.0:
            c4 = -1.0
        s4p = math.sqrt(1.0 - c4 * c4)
        uc3 = (K - 2.0 * a3 * u) / (2.0 * a2)
        if -U_FREE_MM <= u <= U_FREE_MM:
            q3 = r3  # theta3 free (tip on joint 3's axis): the reference's
        elif u < 0.0:
            q3 = atan2(-us3, -uc3) - o3
        else:
            q3 = atan2(us3, uc3) - o3
        # wrap into [-pi, pi) (inlined: a function call per angle costs more than the maths)
        q3 -= _TWO_PI * floor((q3 + _PI) * _INV_TWO_PI)
        d3 = q3 - r3
        d3 -= _TWO_PI * floor((d3 + _PI) * _INV_TWO_PI)
        wx = a2 + uc3
        for s4 in (s4p, -s4p):
            j += 1
            q2 = at_q - atan2(k4 * s4, wx) - o2
            q4 = atan2(s4, c4) - o4
            q2 -= _TWO_PI * floor((q2 + _PI) * _INV_TWO_PI)
            q4 -= _TWO_PI * floor((q4 + _PI) * _INV_TWO_PI)
            d2 = q2 - r2
            d2 -= _TWO_PI * floor((d2 + _PI) * _INV_TWO_PI)
            d4 = q4 - r4
            d4 -= _TWO_PI * floor((d4 + _PI) * _INV_TWO_PI)
            cost = d1 + d2 * d2 + d3 * d3 + d4 * d4
            if viol > tol_mm:
                if cost < near_cost:
                    near_cost = cost
                continue
            if viol > exact_mm:
                cost += 1e24
            elif cost < d2_exact and (j_force < 0 or j == j_force):
                j_exact, d2_exact = j, cost
                keep = (u, c4, s4, uc3, d2, d3, d4)
            if cost < best_cost:
                best_cost = cost
                best = [q1, q2, q3, q4]
    if not want_step or d2_exact == math.inf:
        return best, best_cost, j_exact, d2_exact, 0.0, near_cost, 0.0
    # Gauss-Newton step along theta1 for the best exact branch (eq. 9, as _exact_batch.gn_step)
    u, c4, s4, uc3, d2, d3, d4 = keep
    d1r = q1 - ref[0]
    d1r -= _TWO_PI * floor((d1r + _PI) * _INV_TWO_PI)
    step, H = _gn_step(m, qx, qy, qz, K, u, c4, s4, uc3, d1r, d2, d3, d4)
    return best, best_cost, j_exact, d2_exact, step, near_cost, H


def _best_exact4(m: ExactModel, x, y, z, t1, ref, exact_mm, bound):
    """The exact branch at ``t1`` with the smallest cost below ``bound`` (the choice of
    :func:`_branches4` when that is exact and beats ``bound``): ``(q, cost, j)``, or None.

    Same arithmetic as :func:`_branches4`, but a branch is dropped as soon as a partial
    sum of its cost reaches ``bound`` (the cost only grows), and no list is built for a
    branch that loses; used by the fold refinement, where only an exact branch that beats
    the current choice matters.
    """
    floor = math.floor
    off = m.offset
    q1 = t1 - off[0]
    q1 -= _TWO_PI * floor((q1 + _PI) * _INV_TWO_PI)
    d1 = q1 - ref[0]
    d1 -= _TWO_PI * floor((d1 + _PI) * _INV_TWO_PI)
    d1 *= d1
    if not d1 < bound:
        return None
    a1, a2, a3, a4 = m.a
    e1, e2, e3 = m.eps
    qx, qy, qz, K, u1, u2, miss = _roots4(m, x, y, z, t1)
    if miss > exact_mm:
        return None
    umin, umax = m.umin, m.umax
    at_q = None
    atan2 = math.atan2
    us3 = e2 * qz
    o2, o3, o4 = off[1], off[2], off[3]
    r2, r3, r4 = ref[1], ref[2], ref[3]
    k4 = -e2 * e3 * a4
    found = None
    j = -1
    for u in (u1, u2):  # branches 0, 1 (u1) and 2, 3 (u2), as in _branches4
        viol = max(umin - u, u - umax, 0.0) + miss
        if viol > exact_mm:
            j += 2
            continue
        if at_q is None:
            at_q = atan2(qy, qx)
        c4 = (u - a3) / a4
        if c4 > 1.0:
            c4 = 1.0
        elif c4 < -1.0:
            c4 = -1.0
        s4p = math.sqrt(1.0 - c4 * c4)
        uc3 = (K - 2.0 * a3 * u) / (2.0 * a2)
        wx = a2 + uc3
        d3 = None
        for s4 in (s4p, -s4p):
            j += 1
            q2 = at_q - atan2(k4 * s4, wx) - o2
            q2 -= _TWO_PI * floor((q2 + _PI) * _INV_TWO_PI)
            d2 = q2 - r2
            d2 -= _TWO_PI * floor((d2 + _PI) * _INV_TWO_PI)
            cost = d1 + d2 * d2
            if not cost < bound:
                continue
            if d3 is None:
                if -U_FREE_MM <= u <= U_FREE_MM:
                    q3 = r3
                elif u < 0.0:
                    q3 = atan2(-us3, -uc3) - o3
                else:
                    q3 = atan2(us3, uc3) - o3
                q3 -= _TWO_PI * floor((q3 + _PI) * _INV_TWO_PI)
                d3 = q3 - r3
                d3 -= _TWO_PI * floor((d3 + _PI) * _INV_TWO_PI)
            cost = cost + d3 * d3
            if not cost < bound:
                continue
            q4 = atan2(s4, c4) - o4
            q4 -= _TWO_PI * floor((q4 + _PI) * _INV_TWO_PI)
            d4 = q4 - r4
            d4 -= _TWO_PI * floor((d4 + _PI) * _INV_TWO_PI)
            cost = cost + d4 * d4
            if cost < bound:
                bound = cost
                found = ([q1, q2, q3, q4], cost, j)
    return found


def _step_one(m: ExactModel, x, y, z, t1, j, ref, exact_mm):
    """The Gauss-Newton step of branch ``j`` at ``t1``: ``_branches4(..., want_step=True,
    j_force=j)[4]`` (same arithmetic) without the other three branches; 0.0 when branch
    ``j`` is not exact there or the step is not defined."""
    a1, a2, a3, a4 = m.a
    e1, e2, e3 = m.eps
    off = m.offset
    floor = math.floor
    atan2 = math.atan2
    qx, qy, qz, K, u1, u2, miss = _roots4(m, x, y, z, t1)
    u = u1 if j < 2 else u2
    if max(m.umin - u, u - m.umax, 0.0) + miss > exact_mm:
        return 0.0
    q1 = t1 - off[0]
    q1 -= _TWO_PI * floor((q1 + _PI) * _INV_TWO_PI)
    c4 = (u - a3) / a4
    if c4 > 1.0:
        c4 = 1.0
    elif c4 < -1.0:
        c4 = -1.0
    s4 = math.sqrt(1.0 - c4 * c4)
    if j % 2:
        s4 = -s4
    uc3 = (K - 2.0 * a3 * u) / (2.0 * a2)
    us3 = e2 * qz
    if -U_FREE_MM <= u <= U_FREE_MM:
        q3 = ref[2]
    elif u < 0.0:
        q3 = atan2(-us3, -uc3) - off[2]
    else:
        q3 = atan2(us3, uc3) - off[2]
    q3 -= _TWO_PI * floor((q3 + _PI) * _INV_TWO_PI)
    d3 = q3 - ref[2]
    d3 -= _TWO_PI * floor((d3 + _PI) * _INV_TWO_PI)
    wx = a2 + uc3
    wy = -e2 * e3 * a4 * s4
    q2 = atan2(qy, qx) - atan2(wy, wx) - off[1]
    q4 = atan2(s4, c4) - off[3]
    q2 -= _TWO_PI * floor((q2 + _PI) * _INV_TWO_PI)
    q4 -= _TWO_PI * floor((q4 + _PI) * _INV_TWO_PI)
    d2 = q2 - ref[1]
    d2 -= _TWO_PI * floor((d2 + _PI) * _INV_TWO_PI)
    d4 = q4 - ref[3]
    d4 -= _TWO_PI * floor((d4 + _PI) * _INV_TWO_PI)
    d1r = q1 - ref[0]
    d1r -= _TWO_PI * floor((d1r + _PI) * _INV_TWO_PI)
    return _gn_step(m, qx, qy, qz, K, u, c4, s4, uc3, d1r, d2, d3, d4)[0]


def _branch_one(m: ExactModel, x, y, z, t1, j, ref):
    """Branch ``j`` at ``t1`` (as ``_exact_batch.branch4_one``): (squared joint distance to ``ref``,
    joint angles, violation measure mm)."""
    a1, a2, a3, a4 = m.a
    e1, e2, e3 = m.eps
    off = m.offset
    floor = math.floor
    qx, qy, qz, K, u1, u2, miss = _roots4(m, x, y, z, t1)
    u = u1 if j < 2 else u2
    viol = miss
    if u > m.umax:
        viol += u - m.umax
    elif u < m.umin:
        viol += m.umin - u
    c4 = (u - a3) / a4
    if c4 > 1.0:
        c4 = 1.0
    elif c4 < -1.0:
        c4 = -1.0
    s4 = math.sqrt(1.0 - c4 * c4)
    if j % 2:
        s4 = -s4
    uc3 = (K - 2.0 * a3 * u) / (2.0 * a2)
    us3 = e2 * qz
    if -U_FREE_MM <= u <= U_FREE_MM:
        t3 = ref[2] + off[2]  # theta3 free: the reference's
    else:
        t3 = math.atan2(-us3, -uc3) if u < 0.0 else math.atan2(us3, uc3)
    t2 = math.atan2(qy, qx) - math.atan2(-e2 * e3 * a4 * s4, a2 + uc3)
    t4 = math.atan2(s4, c4)
    q1 = t1 - off[0]
    q1 -= _TWO_PI * floor((q1 + _PI) * _INV_TWO_PI)
    q2 = t2 - off[1]
    q2 -= _TWO_PI * floor((q2 + _PI) * _INV_TWO_PI)
    q3 = t3 - off[2]
    q3 -= _TWO_PI * floor((q3 + _PI) * _INV_TWO_PI)
    q4 = t4 - off[3]
    q4 -= _TWO_PI * floor((q4 + _PI) * _INV_TWO_PI)
    d1 = q1 - ref[0]
    d1 -= _TWO_PI * floor((d1 + _PI) * _INV_TWO_PI)
    d2 = q2 - ref[1]
    d2 -= _TWO_PI * floor((d2 + _PI) * _INV_TWO_PI)
    d3 = q3 - ref[2]
    d3 -= _TWO_PI * floor((d3 + _PI) * _INV_TWO_PI)
    d4 = q4 - ref[3]
    d4 -= _TWO_PI * floor((d4 + _PI) * _INV_TWO_PI)
    return d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4, [q1, q2, q3, q4], viol


def _project(m: ExactModel, x, y, z, t1, ref, exact_mm, tol_mm, best, cost):
    """Best of ``best`` and the branches at the feasible theta1 nearest to ``t1``."""
    t1n = _nearest_theta1(m, x, y, z, t1, exact_mm, tol_mm)
    if t1n is not None:
        best3, cost3, _, _, _, _, _ = _branches4(m, x, y, z, t1n, ref, exact_mm, tol_mm)
        if cost3 < cost:
            return best3
    return best


def _end_points(m: ExactModel, x, y, z, ref, exact_mm, tol_mm, best, cost):
    """Best of ``best`` and the branches at every end point of the feasible set, theta1 =
    phi +- acos(c) for each c of :func:`_c_points` (as the batch path's end-point candidates
    for a branch that ends just past theta1 of the reference): ``(q, cost)``."""
    cs = _c_points(m, x, y, z)[0]
    phi = math.atan2(y, x)
    psi = [math.acos(c) for c in dict.fromkeys(cs)]  # a repeated c gives the same candidates
    for t1e in [phi + v for v in psi] + [phi - v for v in psi]:
        bq, bc, _, _, _, _, _ = _branches4(m, x, y, z, t1e, ref, exact_mm, tol_mm)
        if bc < cost:
            best, cost = bq, bc
    return best, cost


def _fold_refine(m: ExactModel, x, y, z, ref, exact_mm, tol_mm, best, cost):
    """As ``exact._fold_refine`` for one target: the branches at FOLD_OFFSETS from theta1 of
    ``best``, then FOLD_STEPS Gauss-Newton steps along the best one (same candidates, same order;
    the offsets through :func:`_best_exact4`, the steps through :func:`_step_one`)."""
    t1c = best[0] + m.offset[0]
    t_best, j_best, moved = t1c, 0, False
    for dt in FOLD_OFFSETS:
        hit = _best_exact4(m, x, y, z, t1c + dt, ref, exact_mm, cost)
        if hit is not None:  # (cost < 1e24 here, so only an exact branch can beat it)
            best, cost, j_best = hit
            t_best, moved = t1c + dt, True
    if not moved:
        return best
    for _ in range(FOLD_STEPS):
        step = _step_one(m, x, y, z, t_best, j_best, ref, exact_mm)
        cost2, q2, viol2 = _branch_one(m, x, y, z, t_best + step, j_best, ref)
        if viol2 > tol_mm:
            break
        if viol2 > exact_mm:
            cost2 += 1e24
        if not cost2 < cost:
            break  # the next step would be the same one
        best, cost, t_best = q2, cost2, t_best + step
    return best


def _finish(m: ExactModel, x, y, z, q, tol_mm):
    """``(q, tip, err)`` by the forward chain, or None when ``q`` is None or misses ``tol_mm``."""
    if q is None:
        return None
    off = m.offset
    tip = _tip4(m, q[0] + off[0], q[1] + off[1], q[2] + off[2], q[3] + off[3])
    err = math.sqrt((tip[0] - x) ** 2 + (tip[1] - y) ** 2 + (tip[2] - z) ** 2)
    if err > tol_mm:
        return None  # the batch path rechecks with true tip errors
    return q, tip, err


def solve_one(m: ExactModel, x: float, y: float, z: float, ref, exact_mm: float, tol_mm: float):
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
    (q, tip, err) or None
        Joint angles (list, rad, wrapped into [-pi, pi)), tip (tuple, mm) and tip
        error (mm); ``None`` when the target needs the batch path (unreachable, or a
        branch that ends just past theta1 of the reference is nearer than the choice).
    """
    if m.n == 4:
        t1 = ref[0] + m.offset[0]
        best, cost, j, D0, delta, near, gain = _branches4(m, x, y, z, t1, ref, exact_mm, tol_mm, True)
        if math.inf == D0:  # no exact branch at theta1_ref: projection onto the feasible set
            return _finish(m, x, y, z, _project(m, x, y, z, t1, ref, exact_mm, tol_mm, best, cost), tol_mm)
        # one Gauss-Newton step along theta1 for the best exact branch j (as exact._stage1_closest)
        if delta != 0.0:
            cost2, best2, viol2 = _branch_one(m, x, y, z, t1 + delta, j, ref)
            if viol2 <= tol_mm:
                if viol2 > exact_mm:
                    cost2 += 1e24
                if cost2 < cost:
                    best, cost = best2, cost2
        if near < cost:
            # a branch ends just past theta1_ref and is nearer: every exact end point, then the
            # local search (as the batch path's near_end case); not exact here: the batch path
            if cost >= 1e24:
                return None
            best, cost = _end_points(m, x, y, z, ref, exact_mm, tol_mm, best, cost)
            return _finish(m, x, y, z, _fold_refine(m, x, y, z, ref, exact_mm, tol_mm, best, cost), tol_mm)
        if gain > GAIN_MAX and cost > REFINE_MIN_SQ and cost < 1e24:
            # the branch turns fast (u ~ 0, a fold): refine as exact._fold_refine
            best = _fold_refine(m, x, y, z, ref, exact_mm, tol_mm, best, cost)
        if cost >= 1e24:
            best = _project(m, x, y, z, t1, ref, exact_mm, tol_mm, best, cost)
        return _finish(m, x, y, z, best, tol_mm)
    return _solve2(m, x, y, z, ref, exact_mm, tol_mm)


def _solve2(m: ExactModel, x, y, z, ref, exact_mm, tol_mm):
    a1, a2 = m.a
    e1 = m.eps[0]
    off = m.offset
    phi = math.atan2(y, x)
    best = None
    best_cost = math.inf
    for t1 in (phi, phi + _PI, ref[0] + off[0]):
        c1, s1 = math.cos(t1), math.sin(t1)
        t2 = math.atan2(e1 * z, x * c1 + y * s1 - a1)
        q1, q2 = _wrap(t1 - off[0]), _wrap(t2 - off[1])
        tip = _tip2(m, q1 + off[0], q2 + off[1])
        err = math.sqrt((tip[0] - x) ** 2 + (tip[1] - y) ** 2 + (tip[2] - z) ** 2)
        if err > tol_mm:
            continue
        d1, d2 = _wrap(q1 - ref[0]), _wrap(q2 - ref[1])
        cost = math.sqrt(d1 * d1 + d2 * d2)
        if err > exact_mm:
            cost += 1e12
        if cost < best_cost:
            best_cost = cost
            best = ([q1, q2], tip, err)
    return best
