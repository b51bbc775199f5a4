"""Vectorized closed-form pieces of the exact solver (the batch shape of the algorithm).

Notation follows ``docs/exact_solver.md``: for a fixed theta1 the target seen from
the tip O1 of link 1, in frame 1, is ``q = (rho1 - a1, e1 z, -e1 sigma1)`` with
``rho1 = x cos t1 + y sin t1`` and ``sigma1 = -x sin t1 + y cos t1``.  With
``u = a3 + a4 cos t4`` and ``K = |q|^2 - a2^2 - a4^2 + a3^2``,

    f(u) = L u^2 + 4 a3 K u - (K^2 + 4 a2^2 q_z^2) = 0,   L = 4 (a2^2 - a3^2)

(eq. (4) there) gives u; theta3 and theta2 follow from atan2.  Everything here
broadcasts over leading axes; lengths mm, angles rad.
"""

from __future__ import annotations

import math

import numpy as np

from snakeik.ik.exact.model import ExactModel
from snakeik.ik.redundancy import fit_into_limits

TWO_PI = 2.0 * math.pi
#: Branch signs of sin(theta4) for the four 4-link branches (two roots u x two signs).
_S4 = np.array([1.0, -1.0, 1.0, -1.0])


#: Slack (rad) when testing joint limits, for angles computed at a limit.
LIMIT_SLACK_RAD = 1e-12
#: |u| (mm) below which theta3 is free (tip on joint 3's axis, u = 0): any theta3 moves the tip
#: by at most 2 |u|, far below EXACT_CANDIDATE_MM, so theta3 of the reference is used.
U_FREE_MM = 1e-10


def to_joint(m: ExactModel, theta):
    """Joint angles from DH angles: offsets removed, wrapped into [-pi, pi), shifted into the limits."""
    if m.full_turn:
        return wrap(theta - np.asarray(m.offset))
    return fit_into_limits(theta - np.asarray(m.offset), m.limits)


def wrap(angle):
    """Angles wrapped into [-pi, pi)."""
    a = np.asarray(angle, dtype=float)
    return a - TWO_PI * np.floor((a + math.pi) * (1.0 / TWO_PI))


def frame1(m: ExactModel, t1, x, y, z):
    """Target relative to O1 in frame 1 for joint-1 angle ``t1`` (rad): (qx, qy, qz)."""
    c1, s1 = np.cos(t1), np.sin(t1)
    rho = x * c1 + y * s1
    sig = y * c1 - x * s1
    e1 = m.eps[0]
    return rho - m.a[0], e1 * z, -e1 * sig


def u_roots(m: ExactModel, K, h):
    """The two roots of f(u) (eq. 4), numerically stable, and how far from real they are.

    Returns ``(u1, u2, miss)``.  For complex roots both are the real part and
    ``miss`` (mm) is the resulting gap ``| |(u c3, u s3)| - |u| |`` in the plane of
    links 3-4, i.e. about the tip error of using the real part (eq. 5); 0 otherwise.
    """
    a2, a3 = m.a[1], m.a[2]
    B = 4.0 * a3 * K
    C0 = -(K * K + 4.0 * a2 * a2 * h * h)
    disc = B * B - 4.0 * m.L * C0
    sq = np.sqrt(np.maximum(disc, 0.0))
    qq = -0.5 * (B + np.copysign(sq, B))
    u1 = qq / m.L
    with np.errstate(divide="ignore", invalid="ignore"):
        u2 = np.where(qq != 0.0, C0 / np.where(qq != 0.0, qq, 1.0), u1)
        # f(u_re) = -disc / (4 L) = 4 a2^2 (u^2 - |(u c3, u s3)|^2)
        miss = np.where(disc < 0.0, -disc / (32.0 * abs(m.L) * a2 * a2 * np.maximum(np.abs(u1), 1e-300)), 0.0)
    u2 = np.where(disc > 0.0, u2, u1)
    return u1, u2, miss


def branches4(m: ExactModel, t1, x, y, z, t3_ref=None):
    """The four closed-form 4-link branches at joint-1 angle ``t1``.

    Parameters
    ----------
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.
    t3_ref : ndarray, broadcastable to (...), optional
        DH theta3 to use where theta3 is free (``|u| <= U_FREE_MM``); default: atan2's value.

    Returns
    -------
    theta : ndarray, shape (..., 4, 4)
        DH angles (branch, joint), not wrapped.
    viol : ndarray, shape (..., 4)
        How far (mm) the branch is from feasible: u outside [umin, umax] plus the
        miss of complex roots; ~0 for an exact solution.
    """
    a1, a2, a3, a4 = m.a
    e2, e3 = m.eps[1], m.eps[2]
    qx, qy, qz = frame1(m, t1, x, y, z)
    K = qx * qx + qy * qy + qz * qz - a2 * a2 - a4 * a4 + a3 * a3
    u1, u2, miss = u_roots(m, K, qz)
    u = np.stack([u1, u1, u2, u2], axis=-1)
    viol = np.maximum(np.maximum(m.umin - u, u - m.umax), 0.0) + miss[..., None]
    c4 = np.clip((u - a3) / a4, -1.0, 1.0)
    s4 = _S4 * np.sqrt(1.0 - c4 * c4)
    uc3 = (K[..., None] - 2.0 * a3 * u) / (2.0 * a2)  # u cos(theta3)
    us3 = e2 * qz[..., None]  # u sin(theta3)
    su = np.where(u < 0.0, -1.0, 1.0)
    t3 = np.arctan2(su * us3, su * uc3)
    if t3_ref is not None:
        t3 = np.where(np.abs(u) <= U_FREE_MM, np.asarray(t3_ref)[..., None], t3)
    t4 = np.arctan2(s4, c4)
    wx = a2 + uc3
    wy = -e2 * e3 * a4 * s4
    t2 = np.arctan2(qy, qx)[..., None] - np.arctan2(wy, wx)
    theta = np.stack([np.broadcast_to(np.asarray(t1)[..., None], t2.shape), t2, t3, t4], axis=-1)
    return theta, viol


def branches4_sorted(m: ExactModel, t1, x, y, z, t3_ref=None):
    """:func:`branches4` with the two roots ordered by u (branches 0, 1: the larger u).

    The labels of :func:`branches4` swap where ``K = 0`` (the stable root formula
    changes sign); ordered by u they are continuous along theta1 except where the
    roots meet, which is what tracking a branch across samples needs.
    """
    th, viol = branches4(m, t1, x, y, z, t3_ref)
    swap = np.cos(th[..., 0, 3]) < np.cos(th[..., 2, 3])
    perm = np.where(swap[..., None], np.array([2, 3, 0, 1]), np.array([0, 1, 2, 3]))
    th = np.take_along_axis(th, perm[..., None], axis=-2)
    viol = np.take_along_axis(viol, perm, axis=-1)
    return th, viol


def _branch_state(m: ExactModel, t1, x, y, z, j, *, by_size: bool = False):
    """Frame-1 target and the branch-``j`` quantities every single-branch routine needs.

    Root ``j // 2`` of the quadratic (eq. 3) -- with ``by_size`` ordered by u (the larger
    first, as :func:`branches4_sorted` labels them) -- and sign of sin theta4 ``(-1)**j``.

    Returns
    -------
    qx, qy, qz, K, u, miss, c4, s4, uc3 : ndarray, shape (N,)
    """
    a2, a3, a4 = m.a[1], m.a[2], m.a[3]
    qx, qy, qz = frame1(m, t1, x, y, z)
    K = qx * qx + qy * qy + qz * qz - a2 * a2 - a4 * a4 + a3 * a3
    u1, u2, miss = u_roots(m, K, qz)
    if by_size:
        u = np.where(j < 2, np.maximum(u1, u2), np.minimum(u1, u2))
    else:
        u = np.where(j < 2, u1, u2)
    c4 = np.clip((u - a3) / a4, -1.0, 1.0)
    s4 = np.where(j % 2 == 0, 1.0, -1.0) * np.sqrt(1.0 - c4 * c4)
    uc3 = (K - 2.0 * a3 * u) / (2.0 * a2)
    return qx, qy, qz, K, u, miss, c4, s4, uc3


def theta2_sorted(m: ExactModel, t1, x, y, z, b):
    """theta2 (DH) of branch ``b`` of :func:`branches4_sorted` only (b < 2: the larger root u), rad."""
    a2, a4 = m.a[1], m.a[3]
    e2, e3 = m.eps[1], m.eps[2]
    qx, qy, qz, K, u, _, c4, s4, uc3 = _branch_state(m, t1, x, y, z, b, by_size=True)
    return np.arctan2(qy, qx) - np.arctan2(-e2 * e3 * a4 * s4, a2 + uc3)


def branch4_one(m: ExactModel, t1, x, y, z, j, *, viol: bool = False, t3_ref=None):
    """Branch ``j`` (N,) of :func:`branches4` only (root ``j // 2``, sign of sin theta4 ``(-1)**j``).

    Returns theta (N, 4), and with ``viol=True`` also the violation measure (N,) mm.
    """
    a2, a4 = m.a[1], m.a[3]
    e2, e3 = m.eps[1], m.eps[2]
    qx, qy, qz, K, u, miss, c4, s4, uc3 = _branch_state(m, t1, x, y, z, j)
    su = np.where(u < 0.0, -1.0, 1.0)
    t3 = np.arctan2(su * e2 * qz, su * uc3)
    if t3_ref is not None:
        t3 = np.where(np.abs(u) <= U_FREE_MM, t3_ref, t3)
    t2 = np.arctan2(qy, qx) - np.arctan2(-e2 * e3 * a4 * s4, a2 + uc3)
    theta = np.stack([np.broadcast_to(t1, t2.shape), t2, t3, np.arctan2(s4, c4)], axis=-1)
    if not viol:
        return theta
    return theta, np.maximum(np.maximum(m.umin - u, u - m.umax), 0.0) + miss


def gn_step(m: ExactModel, t1, x, y, z, j, shift, *, with_gain: bool = False):
    """Gauss-Newton step in theta1 (rad, (N,)) that brings branch ``j`` closer to ``shift`` (eq. 9).

    ``shift`` (N, 4) is the reference in DH angles (reference + offsets).  With
    ``d = wrap(theta - shift)`` and ``theta' = d theta / d theta1`` along the branch
    (implicit differentiation of eqs. 2-5), the step is ``-(d . theta') / |theta'|^2``.
    0 where the derivative is undefined (a fold, s4 = 0).  With ``with_gain`` also
    ``|theta'|^2`` (N,), inf there: how fast the branch moves per rad of theta1.
    """
    a1, a2, a3, a4 = m.a
    e1, e2, e3 = m.eps
    qx, qy, qz, K, u, _, c4, s4, uc3 = _branch_state(m, t1, x, y, z, j)
    us3 = e2 * qz
    su = np.where(u < 0.0, -1.0, 1.0)
    t3 = np.arctan2(su * us3, su * uc3)
    wx = a2 + uc3
    wy = -e2 * e3 * a4 * s4
    t2 = np.arctan2(qy, qx) - np.arctan2(wy, wx)
    theta = np.stack([np.broadcast_to(t1, t2.shape), t2, t3, np.arctan2(s4, c4)], axis=-1)
    dqx = -e1 * qz
    dqz = e1 * (qx + a1)
    dK = 2.0 * e1 * a1 * qz
    fu = 2.0 * m.L * u + 4.0 * a3 * K
    bad = (fu == 0.0) | (s4 == 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        du = -((4.0 * a3 * u - 2.0 * K) * dK - 8.0 * a2 * a2 * qz * dqz) / fu
        dt4 = -du / (a4 * s4)
        duc3 = (dK - 2.0 * a3 * du) / (2.0 * a2)
        n3 = uc3 * uc3 + qz * qz
        dt3 = np.where(n3 > 0.0, (uc3 * e2 * dqz - us3 * duc3) / n3, 0.0)
        nq = qx * qx + qy * qy
        dA = np.where(nq > 0.0, -qy * dqx / nq, 0.0)
        nw = wx * wx + wy * wy
        dB = np.where(nw > 0.0, (wx * (-e2 * e3 * a4 * c4 * dt4) - wy * duc3) / nw, 0.0)
        dt2 = dA - dB
        d = wrap(wrap(theta - np.asarray(m.offset)) - (shift - np.asarray(m.offset)))
        H = 1.0 + dt2 * dt2 + dt3 * dt3 + dt4 * dt4
        step = -(d[..., 0] + d[..., 1] * dt2 + d[..., 2] * dt3 + d[..., 3] * dt4) / H
    bad = bad | ~np.isfinite(step)
    step = np.where(bad, 0.0, step)
    if with_gain:
        return step, np.where(bad, np.inf, H)
    return step


def branches2(m: ExactModel, t1, x, y, z):
    """The 2-link solution at joint-1 angle ``t1``: theta (..., 1, 2) and its tip distance (..., 1) mm."""
    qx, qy, qz = frame1(m, t1, x, y, z)
    t2 = np.arctan2(qy, qx)
    dist = np.sqrt(qz * qz + (np.hypot(qx, qy) - m.a[1]) ** 2)
    theta = np.stack([np.broadcast_to(np.asarray(t1, float), t2.shape), t2], axis=-1)
    return theta[..., None, :], dist[..., None]


def fk_theta(m: ExactModel, theta):
    """Closed-form tip position (mm) from DH angles ``theta (..., n)``."""
    a = m.a
    c = np.cos(theta)
    s = np.sin(theta)
    e1 = m.eps[0]
    if m.n == 2:
        qx, qy, qz = a[1] * c[..., 1], a[1] * s[..., 1], 0.0 * c[..., 1]
    else:
        e2, e3 = m.eps[1], m.eps[2]
        u = a[2] + a[3] * c[..., 3]
        wx = a[1] + u * c[..., 2]
        wy = -e2 * e3 * a[3] * s[..., 3]
        wz = e2 * u * s[..., 2]
        qx = c[..., 1] * wx - s[..., 1] * wy
        qy = s[..., 1] * wx + c[..., 1] * wy
        qz = wz
    px = a[0] + qx
    py = -e1 * qz
    pz = e1 * qy
    return np.stack([c[..., 0] * px - s[..., 0] * py, s[..., 0] * px + c[..., 0] * py, pz], axis=-1)


# ----------------------------------------------------------------------------- feasible theta1 set
def _quad_roots_in(a, b, c):
    """Real roots of a c^2 + b c + c0 (broadcast), NaN where absent; degree drops handled."""
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), np.abs(c))
    scale = np.where(scale > 0, scale, 1.0)
    a, b, c = a / scale, b / scale, c / scale
    disc = b * b - 4.0 * a * c
    quad = np.abs(a) > 1e-13
    lin = ~quad & (np.abs(b) > 1e-13)
    # a double root shows up with a tiny negative discriminant: keep it
    ok = quad & (disc >= -1e-12)
    sq = np.sqrt(np.maximum(disc, 0.0))
    qq = -0.5 * (b + np.copysign(sq, b))
    with np.errstate(
        divide="ignore", invalid="ignore", over="ignore"
    ):  # overflow: a root far outside [-1, 1]
        r1 = np.where(ok, qq / np.where(quad, a, 1.0), np.nan)
        r2 = np.where(ok & (qq != 0), c / np.where(qq != 0, qq, 1.0), r1)
        rl = np.where(lin, -c / np.where(lin, b, 1.0), np.nan)
    r1 = np.where(lin, rl, r1)
    r2 = np.where(lin, rl, r2)
    return r1, r2


def c_breakpoints(m: ExactModel, r, P2):
    """Sorted candidate end points of the feasible set in c = cos(theta1 - phi).

    The feasibility of theta1 depends on c only (eq. 6); it changes where a root
    u crosses umin or umax (g_min(c) = 0, g_max(c) = 0) or where the two roots of
    f meet (D(c) = 0).  Each is a quadratic in c.

    Returns
    -------
    c : ndarray, shape (N, 8)
        Breakpoints in [-1, 1], sorted, -1 and 1 included (absent roots repeat -1).
    """
    a1, a2, a3, a4 = m.a
    L = m.L
    K0 = P2 + a1 * a1 - a2 * a2 - a4 * a4 + a3 * a3
    k1 = -2.0 * a1 * r
    r2 = r * r
    roots = []
    for ue in (m.umin, m.umax):
        qa = -k1 * k1 + 4.0 * a2 * a2 * r2
        qb = 4.0 * a3 * ue * k1 - 2.0 * K0 * k1
        qc = L * ue * ue + 4.0 * a3 * ue * K0 - K0 * K0 - 4.0 * a2 * a2 * r2
        roots.extend(_quad_roots_in(qa, qb, qc))
    # D(c) / (16 a2^2) = K^2 + L r^2 (1 - c^2): roots of f meet
    roots.extend(_quad_roots_in(k1 * k1 - L * r2, 2.0 * K0 * k1, K0 * K0 + L * r2))
    ones = np.ones_like(r)
    cols = [-ones, ones] + [np.where(np.isfinite(v) & (np.abs(v) <= 1.0), v, -1.0) for v in roots]
    return np.sort(np.stack(cols, axis=-1), axis=-1)


def violation_at_c(m: ExactModel, c, r, P2):
    """Smallest violation (mm in u) over the roots of f at c = cos(theta1 - phi); 0 = feasible."""
    a1, a2, a3, a4 = m.a
    K = P2 + a1 * a1 - a2 * a2 - a4 * a4 + a3 * a3 - 2.0 * a1 * r * c
    h = r * np.sqrt(np.maximum(1.0 - c * c, 0.0))
    u1, u2, miss = u_roots(m, K, h)
    v1 = np.maximum(np.maximum(m.umin - u1, u1 - m.umax), 0.0)
    v2 = np.maximum(np.maximum(m.umin - u2, u2 - m.umax), 0.0)
    return np.minimum(v1, v2) + miss


# ----------------------------------------------------------------------------- nearest reachable point
def _torus_distance(m: ExactModel, t1, x, y, z):
    """Distance (mm) from the target to the nearest of the four boundary tori at ``t1`` and which one.

    At fixed theta1 the reached set is bounded by the tori u = umax (theta4 = 0)
    and u = umin (theta4 = pi); each is a 2-link surface (links a2 and u about
    joint 2's axis), whose two meridian circles b = +-1 are at distance
    ``| hypot(b R - a2, q_z) - |u| |`` with ``R = hypot(q_x, q_y)`` (eq. 8).
    Returns ``(distance, k)`` with k = 2 * (u is umin) + (b is -1).
    """
    qx, qy, qz = frame1(m, t1, x, y, z)
    R = np.hypot(qx, qy)
    a2 = m.a[1]
    d_plus = np.hypot(R - a2, qz)  # b = +1
    d_minus = np.hypot(R + a2, qz)  # b = -1
    cands = np.stack(
        [
            np.abs(d_plus - abs(m.umax)),
            np.abs(d_minus - abs(m.umax)),
            np.abs(d_plus - abs(m.umin)),
            np.abs(d_minus - abs(m.umin)),
        ],
        axis=-1,
    )
    k = np.argmin(cands, axis=-1)
    return np.take_along_axis(cands, k[..., None], axis=-1)[..., 0], k


def _torus_configuration(m: ExactModel, t1, x, y, z, k):
    """DH angles (N, 4) of the nearest point of boundary torus ``k`` at ``t1`` (see :func:`_torus_distance`)."""
    qx, qy, qz = frame1(m, t1, x, y, z)
    a2, e2 = m.a[1], m.eps[1]
    b = np.where(k % 2 == 0, 1.0, -1.0)
    ue = np.where(k < 2, m.umax, m.umin)
    t2 = np.arctan2(b * qy, b * qx)
    R = np.hypot(qx, qy)
    su = np.where(ue >= 0, 1.0, -1.0)
    t3 = np.arctan2(e2 * su * qz, su * (b * R - a2))
    t4 = np.where(k < 2, 0.0, math.pi)
    return np.stack([t1, t2, t3, t4], axis=-1)


def nearest4(m: ExactModel, x, y, z, samples: int = 32, levels: int = 4, zoom_samples: int = 16):
    """Nearest boundary configuration for unreachable 4-link targets, (N,) inputs (eq. 8).

    The minimum over theta1 of :func:`_torus_distance` is taken on a ``samples``-point
    grid (theta1 = phi included), then on ``levels - 1`` grids of ``zoom_samples``
    points spanning one spacing either side of the best point so far (a fixed
    amount of work, no convergence test).

    Returns theta (N, 4) and the distance (N,) mm.
    """
    phi = np.arctan2(y, x)
    rows = np.arange(x.size)
    step = TWO_PI / samples
    t1 = phi[:, None] + step * np.arange(samples)
    best_t1 = best_d = best_k = None
    for level in range(levels):
        if level:
            t1 = best_t1[:, None] + step * np.linspace(-1.0, 1.0, zoom_samples)
            step = 2.0 * step / (zoom_samples - 1)
        d, k = _torus_distance(m, t1, x[:, None], y[:, None], z[:, None])
        j = np.argmin(d, axis=1)
        dj, tj, kj = d[rows, j], t1[rows, j], k[rows, j]
        if best_d is None:
            best_d, best_t1, best_k = dj, tj, kj
        else:
            better = dj < best_d
            best_d = np.where(better, dj, best_d)
            best_t1 = np.where(better, tj, best_t1)
            best_k = np.where(better, kj, best_k)
    return _torus_configuration(m, best_t1, x, y, z, best_k), best_d


def nearest2(m: ExactModel, x, y, z, t1_ref):
    """Closed-form nearest surface points of the 2-link module: candidates (N, 3, 2) and distances (N, 3)."""
    phi = np.arctan2(y, x)
    t1 = np.stack([phi, phi + math.pi, t1_ref], axis=-1)
    th, d = branches2(m, t1, x[:, None], y[:, None], z[:, None])
    return th[..., 0, :], d[..., 0]
