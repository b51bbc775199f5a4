"""The single-target shape of :func:`snakeik.ik.exact.long.solve_long` (plain ``math``).

numpy costs about a microsecond per call, more than the arithmetic of one link, so
one target with criterion ``"closest"`` on full-turn joints and nominal twists, inside the
workspace, runs the batch path's steps on Python floats: the two starts (the Newton step
from the reference, the reference's outer joints), the tail's reachability screens and
exact test, the segment towards the planar anchor, the tail's three candidate stages of
:func:`snakeik.ik.exact.long_tail.tail_select` on the 4-link branch templates
(:mod:`snakeik.ik.exact.branch`, called with ``MATH``), and the projected Gauss-Newton
steps of :func:`snakeik.ik.exact.long._refine` -- the same candidates in the same order
with the same ranking.  Anything else (other options, targets outside the workspace) runs
the batch path on the one target, so both shapes give the same answer
(``tests/test_exact_long.py`` checks batch == loop).
"""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike

from snakeik.ik.exact import long as lg
from snakeik.ik.exact.branch import MATH, c_quadratics, k0, root_branches, roots, tip4, violation_at_c
from snakeik.ik.exact.long_model import LongModel, long_model
from snakeik.ik.exact.long_tail import FAR_CANDIDATES, NEAR_OFFSETS_RAD, tail_select
from snakeik.ik.exact.model import exact_model
from snakeik.ik.result import (
    SCALAR_FALSE,
    SCALAR_ONE,
    SCALAR_REACHED,
    SCALAR_TRUE,
    SCALAR_UNREACHABLE,
    IKResult,
    squeeze_one,
)
from snakeik.model.angles import TWO_PI, wrap_angle
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_CANDIDATE_MM, EXACT_TOL_MM, LENGTH_EPS_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_points
from snakeik.safety.obstacles import Spheres

__all__ = ["solve_long_single"]

Vec = tuple[float, float, float]


def _walk(m: LongModel, theta: list[float], upto: int) -> tuple[list[Vec], list[Vec], Vec, Vec, Vec]:
    """Joint origins o_0..o_upto, axes z_0..z_{upto-1}, and the axes (x, y, z) of frame ``upto``."""
    X: Vec = (1.0, 0.0, 0.0)
    Y: Vec = (0.0, 1.0, 0.0)
    Z: Vec = (0.0, 0.0, 1.0)
    o: Vec = (0.0, 0.0, 0.0)
    pts = [o]
    axes = []
    a, al = m.a_list, m.alpha_list
    for i in range(upto):
        axes.append(Z)
        c, s = math.cos(theta[i]), math.sin(theta[i])
        ca, sa = al[i]
        x = (c * X[0] + s * Y[0], c * X[1] + s * Y[1], c * X[2] + s * Y[2])
        yp = (c * Y[0] - s * X[0], c * Y[1] - s * X[1], c * Y[2] - s * X[2])
        y = (ca * yp[0] + sa * Z[0], ca * yp[1] + sa * Z[1], ca * yp[2] + sa * Z[2])
        Z = (ca * Z[0] - sa * yp[0], ca * Z[1] - sa * yp[1], ca * Z[2] - sa * yp[2])
        X, Y = x, y
        ai = a[i]
        o = (o[0] + ai * x[0], o[1] + ai * x[1], o[2] + ai * x[2])
        pts.append(o)
    return pts, axes, X, Y, Z


def _local(m: LongModel, theta_outer: list[float], p: Vec) -> Vec:
    pts, _, X, Y, Z = _walk(m, theta_outer, m.k)
    o = pts[-1]
    d = (p[0] - o[0], p[1] - o[1], p[2] - o[2])
    return (
        X[0] * d[0] + X[1] * d[1] + X[2] * d[2],
        Y[0] * d[0] + Y[1] * d[1] + Y[2] * d[2],
        Z[0] * d[0] + Z[1] * d[1] + Z[2] * d[2],
    )


def _near(
    m: LongModel, w: Vec, ref: list[float], use_fk: bool, thetas: list[float]
) -> tuple[list[float], float, float]:
    """``long_tail._select``'s ranking in plain math over the tail theta1 (DH) ``thetas``.

    The same candidates in the same order (branches 2 root + sign at each theta1), the
    same key and the same first-minimum choice as ``long_tail._rank``.  Returns the chosen
    joint angles, its tip error and the smallest violation.
    """
    tm = exact_model(m.tail)
    off = tm.offset
    x, y, z = w
    t3ref = ref[2] + off[2]
    best_key, best = math.inf, (0.0, 0.0, 0.0, 0.0)
    vmin = math.inf
    for t1 in thetas:
        _, _, qz, K, at_q, u1, u2, miss = roots(MATH, tm, x, y, z, t1)
        for u in (u1, u2):
            viol, _, _, _, t3, t2p, t4p, t2m, t4m = root_branches(MATH, tm, K, qz, at_q, u, miss, t3ref)
            if viol != viol:  # NaN
                viol = math.inf
            for t2, t4 in ((t2p, t4p), (t2m, t4m)):
                th = (t1, t2, t3, t4)
                cost = 0.0
                for j in range(4):
                    d = th[j] - off[j] - ref[j]
                    d -= TWO_PI * round(d / TWO_PI)
                    cost += d * d
                v = viol
                if use_fk:
                    v = _tip_err(tm, th, w)
                vmin = min(vmin, v)
                key = cost if v <= EXACT_CANDIDATE_MM else 1e6 + v
                if key < best_key:
                    best_key, best = key, th
    err = _tip_err(tm, best, w)
    if not (math.isfinite(err) and math.isfinite(best_key)):
        err = math.inf
    return [wrap_angle(best[j] - off[j]) for j in range(4)], err, vmin


def _tip_err(tm: object, th: tuple[float, float, float, float], w: Vec) -> float:
    c = [math.cos(v) for v in th]
    s_ = [math.sin(v) for v in th]
    px, py, pz = tip4(tm, c[0], s_[0], c[1], s_[1], c[2], s_[2], c[3], s_[3])  # type: ignore[arg-type]
    e = math.sqrt((px - w[0]) ** 2 + (py - w[1]) ** 2 + (pz - w[2]) ** 2)
    return e if e == e else math.inf


def _select(m: LongModel, w: Vec, ref: list[float], thetas: list[float]) -> tuple[list[float], float]:
    """``long_tail._select`` for one target: rank by violation, re-rank by tip errors if needed."""
    q, err, vmin = _near(m, w, ref, False, thetas)
    if not err <= EXACT_CANDIDATE_MM and vmin <= EXACT_CANDIDATE_MM:
        q, err, _ = _near(m, w, ref, True, thetas)
    return q, err


def _quad_roots(a: float, b: float, c: float) -> tuple[float, float]:
    """:func:`snakeik.ik.exact.batch.quad_roots_in` for floats (the same operations)."""
    scale = max(abs(a), abs(b), abs(c))
    if not scale > 0:
        scale = 1.0
    a, b, c = a / scale, b / scale, c / scale
    disc = b * b - 4.0 * a * c
    quad = abs(a) > 1e-13
    lin = not quad and abs(b) > 1e-13
    if lin:
        rl = -c / b
        return rl, rl
    if not (quad and disc >= -1e-12):
        return math.nan, math.nan
    sq = math.sqrt(max(disc, 0.0))
    qq = -0.5 * (b + math.copysign(sq, b))
    try:
        r1 = qq / a
    except OverflowError:
        r1 = math.inf
    r2 = r1
    if qq != 0:
        try:
            r2 = c / qq
        except OverflowError:
            r2 = math.inf
    return r1, r2


def _feasible_points(m: LongModel, w: Vec) -> tuple[list[float], list[bool]]:
    """The 15 end points and midpoints ``c`` of the tail's feasible set (eq. 7) and which are feasible.

    ``batch.c_breakpoints`` and ``batch.violation_at_c`` for one target, in plain math.
    """
    tm = exact_model(m.tail)
    x, y, z = w
    r = math.hypot(x, y)
    K0 = k0(tm, x * x + y * y + z * z)
    found: list[float] = []
    for qa, qb, qc in c_quadratics(tm, r, K0):
        found.extend(_quad_roots(qa, qb, qc))
    bp = sorted([-1.0, 1.0] + [v if (math.isfinite(v) and abs(v) <= 1.0) else -1.0 for v in found])
    cs = bp + [0.5 * (bp[i + 1] + bp[i]) for i in range(len(bp) - 1)]
    feas = []
    for c in cs:
        v = violation_at_c(MATH, tm, c, r, K0)
        feas.append(v == v and v <= EXACT_CANDIDATE_MM)
    return cs, feas


def _far(m: LongModel, w: Vec, ref: list[float]) -> tuple[list[float], float]:
    """:func:`snakeik.ik.exact.long_tail.tail_far` for one target in plain math (``samples = 0``)."""
    tm = exact_model(m.tail)
    x, y = w[0], w[1]
    cs, feas = _feasible_points(m, w)
    phi = math.atan2(y, x)
    ac = [math.acos(min(1.0, max(-1.0, c))) for c in cs]
    pts = [phi + v for v in ac] + [phi - v for v in ac]
    t1f = ref[0] + tm.offset[0]
    gap = [abs(wrap_angle(pt - t1f)) if feas[i % len(cs)] else math.inf for i, pt in enumerate(pts)]
    order = sorted(range(len(pts)), key=gap.__getitem__)[:FAR_CANDIDATES]
    near = [t1f + v for v in (0.0, *NEAR_OFFSETS_RAD)]
    q, err = _select(m, w, ref, near + [pts[i] for i in order])
    if not err <= EXACT_CANDIDATE_MM:  # rounding at a tangent end point: every feasible-set point
        q, err = _select(m, w, ref, near[:1] + pts)
    return q, err


def _tail(m: LongModel, w: Vec, ref: list[float], samples: int) -> list[float] | None:
    """:func:`snakeik.ik.exact.long_tail.tail_select` on one target in plain math, or None unless exact.

    The same three stages, candidates and ranking (exact: tip error <= 1e-9 mm); ``samples``
    other than 0 runs the numpy function on one row.
    """
    if samples:
        qa, erra = tail_select(exact_model(m.tail), np.array([w]), np.array([ref]), samples)
        return [float(v) for v in qa[0]] if float(erra[0]) <= EXACT_CANDIDATE_MM else None
    t1r = ref[0] + exact_model(m.tail).offset[0]
    for thetas in ([t1r], [t1r + v for v in NEAR_OFFSETS_RAD]):  # the first two stages
        q, err = _select(m, w, ref, thetas)
        if err <= EXACT_CANDIDATE_MM:
            return q
    q, err = _far(m, w, ref)
    return q if err <= EXACT_CANDIDATE_MM else None


def _screen(m: LongModel, w: Vec) -> int:
    """:func:`snakeik.ik.exact.long._tail_feasible` for one target: 1 reachable, -1 not."""
    a = m.tail_list
    lo, hi = abs(a[1] + a[2] - a[3]), a[1] + a[2] + a[3]
    r = math.hypot(w[0], w[1])
    slack = 1e-9 * max(m.scale, 1.0)
    dn = math.hypot(r - a[0], w[2])
    if (lo + slack <= dn <= hi - slack) or (lo + slack <= math.hypot(r + a[0], w[2]) <= hi - slack):
        return 1
    if dn > hi + slack:
        return -1
    return 1 if any(_feasible_points(m, w)[1]) else -1  # the full test of long_tail.tail_reachable (eq. 7)


def _solve3(M: list[list[float]], b: list[float]) -> list[float] | None:
    """Cramer's rule for a 3x3 system (None if singular)."""
    (a, bb, c), (d, e, f), (g, h, i) = M
    det = a * (e * i - f * h) - bb * (d * i - f * g) + c * (d * h - e * g)
    if not abs(det) > 1e-300:
        return None
    x0 = b[0] * (e * i - f * h) - bb * (b[1] * i - f * b[2]) + c * (b[1] * h - e * b[2])
    x1 = a * (b[1] * i - f * b[2]) - b[0] * (d * i - f * g) + c * (d * b[2] - b[1] * g)
    x2 = a * (e * b[2] - b[1] * h) - bb * (d * b[2] - b[1] * g) + b[0] * (d * h - e * g)
    return [x0 / det, x1 / det, x2 / det]


def _anchor(m: LongModel, p: Vec, t1: float) -> list[float]:
    """:func:`snakeik.ik.exact.long_chain.anchor_theta` for one target (DH angles), same operations."""
    c1, s1 = math.cos(t1), math.sin(t1)
    X = p[0] * c1 + p[1] * s1 - m.a1
    Y = m.e1 * p[2]
    d = math.hypot(X, Y)
    g1, g2, g3 = m.glen
    dc = min(d, g1 + g2 + g3)
    lo = max(abs(g1 - g2), abs(dc - g3))
    hi = min(g1 + g2, dc + g3)
    w = 0.5 * (lo + hi) if lo <= hi else hi
    ang_t = math.atan2(Y, X) if d > LENGTH_EPS_MM else 0.0
    den = 2.0 * w * dc
    cb = (w * w + dc * dc - g3 * g3) / den if den > LENGTH_EPS_MM**2 else 1.0
    ang_w = ang_t + math.acos(min(1.0, max(-1.0, cb)))
    den = 2.0 * g1 * w
    cg = (g1 * g1 + w * w - g2 * g2) / den if den > LENGTH_EPS_MM**2 else 1.0
    ang_1 = ang_w - math.acos(min(1.0, max(-1.0, cg)))
    wx, wy = w * math.cos(ang_w), w * math.sin(ang_w)
    ang_2 = math.atan2(wy - g1 * math.sin(ang_1), wx - g1 * math.cos(ang_1))
    ang_3 = math.atan2(dc * math.sin(ang_t) - wy, dc * math.cos(ang_t) - wx)
    if g2 <= LENGTH_EPS_MM:
        ang_2 = ang_1
    if g3 <= LENGTH_EPS_MM:
        ang_3 = ang_2
    groups = (ang_1, ang_2, ang_3)
    theta = [0.0] * m.n
    theta[0] = t1
    prev = 0.0
    for j, g in enumerate(m.group_list):
        psi = groups[g]
        theta[2 * j + 1] = m.sense_list[j] * (psi - prev)
        prev = psi
    return theta


def _jacobian(m: LongModel, q: list[float]) -> tuple[Vec, list[Vec]]:
    """Tip and Jacobian columns ``z_i x (tip - o_i)`` at joint angles ``q`` (plain math)."""
    off = m.off_list
    pts, axes, _, _, _ = _walk(m, [q[i] + off[i] for i in range(m.n)], m.n)
    tip = pts[-1]
    J = []
    for i in range(m.n):
        z, o = axes[i], pts[i]
        rx, ry, rz = tip[0] - o[0], tip[1] - o[1], tip[2] - o[2]
        J.append((z[1] * rz - z[2] * ry, z[2] * rx - z[0] * rz, z[0] * ry - z[1] * rx))
    return tip, J


def _gram(J: list[Vec]) -> list[list[float]]:
    """``J J^T + (1e-12 trace + 1e-300) I`` (3 x 3), the damping of lg._refine."""
    xx = xy = xz = yy = yz = zz = 0.0
    for a, b, c in J:
        xx += a * a
        xy += a * b
        xz += a * c
        yy += b * b
        yz += b * c
        zz += c * c
    lam = 1e-12 * (xx + yy + zz) + 1e-300
    return [[xx + lam, xy, xz], [xy, yy + lam, yz], [xz, yz, zz + lam]]


def _dist2(m: LongModel, q: list[float], ref: list[float]) -> float:
    return sum(wrap_angle(q[i] - ref[i]) ** 2 for i in range(m.n))


def _start(m: LongModel, p: Vec, ref: list[float]) -> list[float] | None:
    """The batch path's first stage (lg._solve_rows) for one target, or None where it cannot decide."""
    off = m.off_list
    k = m.k
    q_out = [wrap_angle(v) for v in ref[:k]]
    tref = ref[k:]
    best: list[float] | None = None
    # the first start (lg._pull): PULL_STEPS minimum-norm Newton steps from the reference
    n = m.n
    qp: list[float] | None = list(ref)
    for _ in range(lg.PULL_STEPS):
        assert qp is not None
        tip, J = _jacobian(m, qp)
        e = [p[0] - tip[0], p[1] - tip[1], p[2] - tip[2]]
        y = _solve3(_gram(J), e)
        if y is None:
            return None  # a singular 3 x 3 system: the batch path decides
        dq = [J[c][0] * y[0] + J[c][1] * y[1] + J[c][2] * y[2] for c in range(n)]
        if not all(math.isfinite(v) for v in dq):
            return None
        f = min(1.0, lg.MAX_STEP_RAD / max(max(abs(v) for v in dq), 1e-300))
        qp = [qp[i] + f * dq[i] for i in range(n)]
    if qp is not None:
        out = [wrap_angle(v) for v in qp[:k]]
        w = _local(m, [out[i] + off[i] for i in range(k)], p)
        if _screen(m, w) == 1:
            hit = _tail(m, w, qp[k:], 0)
            if hit is not None:
                best = out + hit
    if best is None:  # the second start: the reference's own outer joints
        w = _local(m, [q_out[i] + off[i] for i in range(k)], p)
        if _screen(m, w) == 1:
            hit = _tail(m, w, tref, 0)
            if hit is not None:
                best = q_out + hit
    if best is not None:
        return best
    # the segment towards the planar anchor
    r = math.hypot(p[0], p[1])
    t1 = math.atan2(p[1], p[0]) if r > 1e-9 * max(m.scale, 1.0) else ref[0] + off[0]
    anc = [wrap_angle(v - off[i]) for i, v in enumerate(_anchor(m, p, t1))]
    delta = [wrap_angle(anc[i] - q_out[i]) for i in range(k)]
    T = lg.SEGMENT_POINTS
    for j in range(1, T):
        out = [wrap_angle(q_out[i] + (j / T) * delta[i]) for i in range(k)]
        w = _local(m, [out[i] + off[i] for i in range(k)], p)
        scr = _screen(m, w)
        if scr == 0:
            return None
        if scr == 1:
            hit = _tail(m, w, tref, 0)
            if hit is None:
                return None
            return out + hit
    return anc


def _fast(m: LongModel, p: Vec, ref: list[float], steps: int) -> list[float] | None:
    """The batch algorithm for one target when every tail test is decided by the screen, else None."""
    off = m.off_list
    k, n = m.k, m.n
    q = _start(m, p, ref)
    if q is None:
        return None
    d = [wrap_angle(q[i] - ref[i]) for i in range(n)]
    cost = sum(v * v for v in d)
    scale = 1.0
    for _ in range(steps):
        if scale <= 1e-3:
            break
        _, J = _jacobian(m, q)
        M = _gram(J)
        y = _solve3(M, [sum(J[c][i] * d[c] for c in range(n)) for i in range(3)])
        if y is None:
            return None
        dq = [-(d[c] - (J[c][0] * y[0] + J[c][1] * y[1] + J[c][2] * y[2])) for c in range(n)]
        big = max(abs(v) for v in dq)
        if not big > lg.CONVERGED_RAD:
            break
        f = scale * min(1.0, lg.MAX_STEP_RAD / max(big, 1e-300))
        new_out = [wrap_angle(q[i] + f * dq[i]) for i in range(k)]
        w = _local(m, [new_out[i] + off[i] for i in range(k)], p)
        scr = _screen(m, w)
        if scr == 0:
            return None  # the batch path's full test decides
        won = False
        if scr == 1:
            hit = _tail(m, w, [q[i] + f * dq[i] for i in range(k, n)], 0)
            if hit is not None:
                qn = new_out + hit
                dn = [wrap_angle(qn[i] - ref[i]) for i in range(n)]
                cn = sum(v * v for v in dn)
                if cn < cost:
                    q, d, cost, won = qn, dn, cn, True
        if not won:
            scale *= 0.5
    return [wrap_angle(v) for v in q]


def solve_long_single(
    robot: Robot,
    target: ArrayLike,
    *,
    criterion: str = "closest",
    reference: ArrayLike | None = None,
    steps: int | None = None,
    samples: int | None = None,
    obstacles: Spheres | tuple[ArrayLike, ArrayLike] | None = None,
    link_radius: float = LINK_RADIUS_MM,
    tol_mm: float = EXACT_TOL_MM,
) -> IKResult:
    """:func:`snakeik.ik.exact.long.solve_long` for one target, returning 0-d arrays.

    Parameters
    ----------
    robot : Robot
        As for :func:`~snakeik.ik.exact.long.solve_long`.
    target : array_like, shape (3,)
        Tip target, mm, robot base frame.
    criterion, reference, steps, samples, obstacles, link_radius, tol_mm
        As for :func:`~snakeik.ik.exact.long.solve_long` (``reference`` shape (n,)).

    Returns
    -------
    IKResult
        ``q`` (n,), ``tip`` (3,), 0-d ``error_mm``, ``success``, ``status``,
        ``iterations``; the same answer as ``solve_long(robot, target[None])``.
    """
    m = long_model(robot)
    if (
        type(criterion) is str
        and criterion == "closest"
        and samples is None
        and obstacles is None
        and m.full_turn
        and not m.typed
        and (steps is None or (type(steps) is int and 0 <= steps <= 1000))
        and (tol_mm is EXACT_TOL_MM or (type(tol_mm) is float and 1e-9 <= tol_mm < math.inf))
        and m.scale < 1e5  # the tolerance floor (32 ulps of the scale) stays below 1e-9 mm
        and (
            link_radius is LINK_RADIUS_MM
            or (type(link_radius) in (float, int) and 0 <= link_radius < math.inf)
        )
    ):
        try:  # anything unusual goes to the batch path, which names the bad argument
            x, y, z = (float(v) for v in np.asarray(target, dtype=float).reshape(3))
            ra = np.zeros(m.n) if reference is None else np.asarray(reference, dtype=float)
        except (TypeError, ValueError):
            x = y = z = math.nan
            ra = np.zeros(0)
        ref = ra.tolist() if ra.shape == (m.n,) and np.isfinite(ra).all() else None
        gap = math.hypot(math.hypot(x, y) - m.a1, z) - m.reach1  # distance to the workspace, mm
        inside = gap <= tol_mm  # else: the batch path's anchor
        if ref is not None and math.isfinite(x + y + z) and inside:
            ref = [wrap_angle(float(v)) for v in ref]
            tol = float(EXACT_TOL_MM if tol_mm is EXACT_TOL_MM else tol_mm)
            q = _fast(m, (x, y, z), ref, lg.DEFAULT_STEPS["closest"] if steps is None else steps)
            if q is not None:
                off = m.off_list
                pts, _, _, _, _ = _walk(m, [q[i] + off[i] for i in range(m.n)], m.n)
                tip = pts[-1]
                err = math.sqrt((tip[0] - x) ** 2 + (tip[1] - y) ** 2 + (tip[2] - z) ** 2)
                ok = err <= tol
                return IKResult.trusted(
                    np.array(q),
                    np.array(tip),
                    np.array(err),
                    SCALAR_TRUE if ok else SCALAR_FALSE,
                    SCALAR_REACHED if ok else SCALAR_UNREACHABLE,
                    SCALAR_ONE,
                    "exact",
                    tol,
                    MappingProxyType(
                        {
                            "nearest_point": np.array(tip),
                            "workspace_gap_mm": np.array(gap),
                            "polished": np.array(False),
                        }
                    ),
                )
    pt = as_points(target, "target")
    if pt.shape != (3,):
        raise ValueError(f"target must have shape (3,) (x, y, z in mm), got shape {pt.shape}")
    return squeeze_one(
        lg.solve_long(
            robot,
            pt.reshape(1, 3),
            criterion=criterion,
            reference=reference,
            steps=steps,
            samples=samples,
            obstacles=obstacles,
            link_radius=link_radius,
            tol_mm=tol_mm,
        )
    )
