"""Joint limits in the exact solver: where a branch meets a limit, and the nearest point inside the limits.

With joint ranges narrower than a full turn, the set of theta1 values at which a
branch (eq. 5 of ``docs/exact_solver.md``) reaches the target *inside* the limits
is bounded by the kinematic end points (eq. 7) and by the theta1 values where one
of the branch's angles equals a limit (eq. 10 there):

* theta1 = a joint-1 limit (trivially);
* theta4 = a limit fixes ``u = a3 + a4 cos(theta4)``; then f(u; c) = 0 (eq. 4 with
  eq. 6) is a quadratic in ``c = cos(theta1 - phi)`` -- the one of eq. 7 with u in
  place of umin/umax;
* theta3 = a limit ``t3``: ``(u c3, u s3) = ((K - 2 a3 u) / (2 a2), e2 q_z)`` gives
  ``K sin t3 = 2 e2 q_z (a3 + a2 cos t3)``, linear in ``(cos psi, sin psi)``,
  ``psi = theta1 - phi``:  ``-2 a1 r s3 cos psi - 2 e1 e2 r (a3 + a2 c3) sin psi = -K0 s3``;
* theta2 = a limit: no closed form here; sign changes of ``theta2 - limit`` along
  the sorted theta1 candidates of each branch (roots ordered by u) are refined by
  ``THETA2_BISECTIONS`` bisection steps (a fixed amount of work), keeping the end
  of the bracket that is inside the limit.

Those values, and the midpoints between consecutive ones, are the theta1
candidates for a robot with binding limits: every piece of the feasible set
inside the limits has its end points and an interior point among them.

For targets with no solution inside the limits, :func:`nearest_in_limits` looks
for the nearest reachable point inside the box: a grid over the joint box plus
the given starts, then ``LM_STEPS`` projected Levenberg-Marquardt steps from the
best few (fixed work; the result is the nearest point *found*, an upper bound on
the true distance).
"""

from __future__ import annotations

import math

import numpy as np

from snakeik.ik.exact import batch as xb
from snakeik.ik.exact.model import ExactModel
from snakeik.model.kinematics import jacobian
from snakeik.model.robot import Robot

TWO_PI = 2.0 * math.pi
#: Bisection steps for a theta2-limit crossing (bracket ~0.1 rad -> ~1e-10 rad).
THETA2_BISECTIONS = 30
#: Crossings kept per branch and theta2 limit.
THETA2_CROSSINGS = 4
#: Grid values per bounded joint for the nearest point inside the limits (4 and 2 links).
GRID_4, GRID_2 = 6, 17
#: Starts refined by projected Levenberg-Marquardt, and its number of steps.
LM_STARTS = 6
LM_STEPS = 30


def _dh_limits(m: ExactModel, k: int):
    """DH values of joint k's two limits (offset added), or () when its range is a full turn or more."""
    lo, hi = m.limits[k]
    if hi - lo >= TWO_PI - 1e-12:
        return ()
    return (lo + m.offset[k], hi + m.offset[k])


def crossing_theta1(m: ExactModel, x, y, z):
    """Closed-form theta1 (DH) at which joint 1, 3 or 4 of some branch is at a limit, (N, C); NaN = none."""
    a1, a2, a3, a4 = m.a
    e1, e2 = m.eps[0], m.eps[1]
    r = np.hypot(x, y)
    phi = np.arctan2(y, x)
    P2 = x * x + y * y + z * z
    K0 = P2 + a1 * a1 - a2 * a2 - a4 * a4 + a3 * a3
    k1 = -2.0 * a1 * r
    cols = [np.full_like(x, t) for t in _dh_limits(m, 0)]
    for t4 in _dh_limits(m, 3):
        ue = a3 + a4 * math.cos(t4)
        qa = -k1 * k1 + 4.0 * a2 * a2 * r * r
        qb = 4.0 * a3 * ue * k1 - 2.0 * K0 * k1
        qc = m.L * ue * ue + 4.0 * a3 * ue * K0 - K0 * K0 - 4.0 * a2 * a2 * r * r
        for c in xb._quad_roots_in(qa, qb, qc):
            c = np.where(np.abs(c) <= 1.0 + 1e-12, np.clip(c, -1.0, 1.0), np.nan)
            psi = np.arccos(c)
            cols += [phi + psi, phi - psi]
    for t3 in _dh_limits(m, 2):
        s3, c3 = math.sin(t3), math.cos(t3)
        al = -2.0 * a1 * r * s3
        be = -2.0 * e1 * e2 * r * (a3 + a2 * c3)
        ga = -K0 * s3
        R = np.hypot(al, be)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = ga / R
        ok = np.abs(ratio) <= 1.0 + 1e-12
        w = np.arccos(np.clip(np.where(ok, ratio, np.nan), -1.0, 1.0))
        d = np.arctan2(be, al)
        cols += [phi + d + w, phi + d - w]
    if not cols:
        return np.empty(x.shape + (0,))
    return np.stack(cols, axis=-1)


def _theta2_gap(m: ExactModel, t1, x, y, z, t2l, t3_ref):
    """``wrap(theta2 - t2l)`` of the four u-ordered branches at ``t1 (N, S)``, and their violation."""
    th, viol = xb.branches4_sorted(m, t1, x[:, None], y[:, None], z[:, None], t3_ref[:, None])
    return xb.wrap(th[..., 1] - t2l), viol


def theta2_crossings(m: ExactModel, t1, x, y, z, t3_ref, tol_mm: float):
    """theta1 (DH, (N, C)) next to where theta2 of a branch is at a limit; NaN = none.

    ``t1 (N, S)`` are sorted candidate theta1 values; a bracket is a consecutive
    pair at which the same u-ordered branch exists (violation <= ``tol_mm``) and
    ``theta2 - limit`` changes sign (both within pi/2 of the limit, so a wrap of
    theta2 is no crossing).  Each bracket gets ``THETA2_BISECTIONS`` bisection
    steps; the end inside the limit is returned.
    """
    lims = _dh_limits(m, 1)
    N = x.size
    if not lims or N == 0:
        return np.empty((N, 0))
    t1 = np.sort(t1, axis=1)
    t1 = np.concatenate([t1, t1[:, :1] + TWO_PI], axis=1)  # close the circle
    rows = np.arange(N)[:, None]
    out = []
    for side, t2l in zip((1.0, -1.0), lims):  # lower limit: inside where gap >= 0; upper: gap <= 0
        g, viol = _theta2_gap(m, t1, x, y, z, t2l, t3_ref)
        ok = viol <= tol_mm
        small = np.abs(g) < 0.5 * math.pi
        inside = side * g >= 0.0
        br = (
            ok[:, :-1] & ok[:, 1:] & small[:, :-1] & small[:, 1:] & (inside[:, :-1] != inside[:, 1:])
        )  # (N, S, 4)
        # up to THETA2_CROSSINGS brackets per branch, all branches bisected together: (N, 4 C)
        order = np.argsort(~br, axis=1, kind="stable")[:, :THETA2_CROSSINGS, :]  # (N, C, 4)
        have = np.take_along_axis(br, order, axis=1)
        bcol = np.broadcast_to(np.arange(4), order.shape)
        lo_t = t1[rows[..., None], order]
        hi_t = t1[rows[..., None], order + 1]
        lo_in = inside[rows[..., None], order, bcol]
        for _ in range(THETA2_BISECTIONS):
            mid = 0.5 * (lo_t + hi_t)
            gm = xb.wrap(
                xb.theta2_sorted(m, mid, x[:, None, None], y[:, None, None], z[:, None, None], bcol) - t2l
            )
            same = (side * gm >= 0.0) == lo_in
            lo_t = np.where(same, mid, lo_t)
            hi_t = np.where(same, hi_t, mid)
        out.append(np.where(have, np.where(lo_in, lo_t, hi_t), np.nan).reshape(N, -1))
    return np.concatenate(out, axis=1)


def limited_theta1(m: ExactModel, x, y, z, base, t3_ref, tol_mm: float):
    """theta1 candidates (N, K) for binding limits: ``base`` (N, B), the limit crossings and midpoints.

    NaN entries of the crossings are replaced by the first base column.
    """
    cr = crossing_theta1(m, x, y, z)
    t = np.concatenate([base, cr], axis=1)
    t = np.where(np.isfinite(t), t, base[:, :1])
    phi0 = base[:, :1]
    t = phi0 + np.mod(t - phi0, TWO_PI)  # one turn starting at base[:, 0]
    c2 = theta2_crossings(m, t, x, y, z, t3_ref, tol_mm)
    t = np.concatenate([t, np.where(np.isfinite(c2), phi0 + np.mod(c2 - phi0, TWO_PI), phi0)], axis=1)
    t = np.sort(t, axis=1)
    nxt = np.concatenate([t[:, 1:], t[:, :1] + TWO_PI], axis=1)
    return np.concatenate([t, 0.5 * (t + nxt)], axis=1)


# ----------------------------------------------------------------------------- nearest point inside the limits
def _bounded(m: ExactModel):
    lim = m.limits
    return (lim[:, 1] - lim[:, 0]) < TWO_PI - 1e-12


def _grid(m: ExactModel):
    """Joint-space grid (G, n) over the box (bounded joints: end points included; others: a full turn)."""
    g = GRID_4 if m.n == 4 else GRID_2
    axes = []
    for (lo, hi), b in zip(m.limits, _bounded(m)):
        if b:
            axes.append(np.linspace(lo, hi, g))
        else:
            axes.append(-math.pi + TWO_PI * np.arange(g) / g)
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, m.n)


def nearest_in_limits(m: ExactModel, robot: Robot, targets, starts):
    """Nearest reachable point found inside the joint limits.

    Parameters
    ----------
    targets : ndarray, shape (N, 3)
        Targets, mm, base frame (robot at its origin).
    starts : ndarray, shape (N, S, n)
        Extra start configurations (joint angles; clipped into the limits here).

    Returns
    -------
    q : ndarray, shape (N, n)
        Joint angles inside the limits.
    dist : ndarray, shape (N,)
        Tip distance of ``q`` to the target, mm.
    """
    N, n = targets.shape[0], m.n
    lo, hi = m.limits[:, 0], m.limits[:, 1]
    bnd = _bounded(m)
    clo = np.where(bnd, lo, -np.inf)
    chi = np.where(bnd, hi, np.inf)
    off = np.asarray(m.offset)
    grid = _grid(m)
    q_out = np.empty((N, n))
    d_out = np.empty(N)
    for start in range(0, N, 256):
        sl = slice(start, min(N, start + 256))
        p = targets[sl]
        k = p.shape[0]
        tip = xb.fk_theta(m, grid + off)  # (G, 3)
        dg = np.linalg.norm(tip[None] - p[:, None], axis=-1)  # (k, G)
        best = np.argsort(dg, axis=1)[:, :LM_STARTS]
        q0 = np.concatenate([grid[best], np.clip(starts[sl], clo, chi)], axis=1)  # (k, S', n)
        S = q0.shape[1]
        q = q0.reshape(-1, n)
        pp = np.repeat(p, S, axis=0)
        q, d = _projected_lm(m, robot, q, pp, clo, chi)
        d = d.reshape(k, S)
        j = np.argmin(d, axis=1)
        q_out[sl] = q.reshape(k, S, n)[np.arange(k), j]
        d_out[sl] = d[np.arange(k), j]
    from snakeik.ik.redundancy import fit_into_limits

    return fit_into_limits(q_out, m.limits), d_out


def _projected_lm(m: ExactModel, robot: Robot, q, p, lo, hi):
    """``LM_STEPS`` projected Levenberg-Marquardt steps on |fk(q) - p|^2 in the box [lo, hi] (M, n)."""
    off = np.asarray(m.offset)
    n = q.shape[1]
    eye = np.eye(n)
    r = xb.fk_theta(m, q + off) - p
    f = np.einsum("mi,mi->m", r, r)
    lam = np.full(q.shape[0], 1e-3)
    for _ in range(LM_STEPS):
        J = jacobian(robot, q)  # (M, 3, n)
        g = np.einsum("mki,mk->mi", J, r)
        active = ((q <= lo) & (g > 0.0)) | ((q >= hi) & (g < 0.0))
        Jf = J * ~active[:, None, :]
        A = np.einsum("mki,mkj->mij", Jf, Jf)
        diag = np.einsum("mii->mi", A)
        A = A + (lam[:, None] * (diag + 1e-9) + active)[:, :, None] * eye
        step = -np.linalg.solve(A, (g * ~active)[..., None])[..., 0]
        qn = np.clip(q + step, lo, hi)
        rn = xb.fk_theta(m, qn + off) - p
        fn = np.einsum("mi,mi->m", rn, rn)
        acc = fn < f
        q = np.where(acc[:, None], qn, q)
        r = np.where(acc[:, None], rn, r)
        f = np.where(acc, fn, f)
        lam = np.where(acc, np.maximum(lam * 0.3, 1e-12), np.minimum(lam * 10.0, 1e8))
    return q, np.sqrt(f)
