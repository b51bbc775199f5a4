"""An independent all-solutions scan for aiming (position + tool axis, 4 links + the insertion stage).

Multi-start Levenberg-Marquardt in numpy on the 6 residuals (tip - target, reach * (axis - u)) over the five
unknowns (q1..q4, stage s), from many random seeds; converged poses are deduplicated.  It shares nothing with
the core's closed form (``cpp/src/aim.cpp``): its own DH chain, finite-difference Jacobians, no wrist point,
no branches.  Slow (about a second per target at 3,000 seeds); the tests use it on a few targets.
"""

from __future__ import annotations

import numpy as np

import snakeik


def dh_tip_frames(a, alpha, d, off, base, q, s):
    """Tip position (M, 3) and tool axis (M, 3) for joints q (M, n) and stage s (M,):
    base @ Tx(s) @ prod Rz(q_i + off_i) Tz(d_i) Tx(a_i) Rx(alpha_i)."""
    M, n = q.shape
    T = np.broadcast_to(base, (M, 4, 4)).copy()
    T[:, :3, 3] += s[:, None] * T[:, :3, 0]
    for i in range(n):
        th = q[:, i] + off[i]
        c, sn = np.cos(th), np.sin(th)
        ca, sa = np.cos(alpha[i]), np.sin(alpha[i])
        A = np.zeros((M, 4, 4))
        A[:, 0, 0] = c
        A[:, 0, 1] = -sn * ca
        A[:, 0, 2] = sn * sa
        A[:, 0, 3] = a[i] * c
        A[:, 1, 0] = sn
        A[:, 1, 1] = c * ca
        A[:, 1, 2] = -c * sa
        A[:, 1, 3] = a[i] * sn
        A[:, 2, 1] = sa
        A[:, 2, 2] = ca
        A[:, 2, 3] = d[i]
        A[:, 3, 3] = 1
        T = T @ A
    return T[:, :3, 3], T[:, :3, 0]


def robot_tip_frames(robot, q, s):
    """:func:`dh_tip_frames` of a snakeik Robot (its base, not its insertion: s is the stage)."""
    cols = (np.asarray(v, float) for v in (robot.a, robot.alpha, robot.d, robot.theta_offset))
    a, al, d, off = cols
    q = np.atleast_2d(np.asarray(q, float))
    s = np.atleast_1d(np.asarray(s, float))
    return dh_tip_frames(a, al, d, off, np.asarray(robot.base, float), q, s)


def _gap(v, w, n, reach):
    """Largest wrapped joint difference (rad) or stage difference / reach of two poses."""
    dq = (v[:n] - w[:n] + np.pi) % (2 * np.pi) - np.pi
    return max(float(np.max(np.abs(dq))), abs(v[n] - w[n]) / reach)


def scan(robot, p, u, seeds=3000, iters=60, rng=None, s_range=None):
    """Distinct exact poses (k, 5) = q1..q4 (rad, wrapped), s (mm) found from ``seeds`` random starts."""
    rng = np.random.default_rng(0) if rng is None else rng
    a, al, d, off = (np.asarray(v, float) for v in (robot.a, robot.alpha, robot.d, robot.theta_offset))
    base = np.asarray(robot.base, float)
    n = len(a)
    reach = float(np.abs(a).sum())
    if s_range is None:
        pb = np.linalg.solve(base, np.r_[p, 1])[:3]
        s_range = (pb[0] - reach, pb[0] + reach)
    x = np.c_[rng.uniform(-np.pi, np.pi, (seeds, n)), rng.uniform(*s_range, seeds)]
    lam = np.full(seeds, 1e-2)

    def res(x):
        tp, ax = dh_tip_frames(a, al, d, off, base, x[:, :n], x[:, n])
        return np.c_[tp - p, reach * (ax - u)]

    r = res(x)
    cost = (r * r).sum(1)
    h = 1e-7
    for _ in range(iters):
        J = np.empty((seeds, 6, n + 1))
        for j in range(n + 1):
            xp = x.copy()
            xp[:, j] += h
            J[:, :, j] = (res(xp) - r) / h
        JtJ = np.einsum("mij,mik->mjk", J, J)
        Jtr = np.einsum("mij,mi->mj", J, r)
        step = -np.linalg.solve(JtJ + lam[:, None, None] * np.eye(n + 1), Jtr[..., None])[..., 0]
        xn = x + step
        rn = res(xn)
        cn = (rn * rn).sum(1)
        better = cn < cost
        x[better], r[better], cost[better] = xn[better], rn[better], cn[better]
        lam = np.clip(np.where(better, lam * 0.3, lam * 10), 1e-12, 1e8)
    sol = x[cost < 1e-16]
    sol[:, :n] = (sol[:, :n] + np.pi) % (2 * np.pi) - np.pi
    uniq: list[np.ndarray] = []
    for v in sol:
        if not any(_gap(v, w, n, reach) < 1e-5 for w in uniq):
            uniq.append(v)
    return np.array(uniq).reshape(-1, n + 1)


def random_poses(robot, count, seed, half=np.pi, stage=(0.0, 0.0)):
    """``count`` seeded configurations (joints uniform in [-half, half], stage uniform in ``stage`` mm) and
    the tip (count, 3) and tool axis (count, 3) of each by this chain: (q, s, tip, axis)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-half, half, (count, robot.n))
    s = rng.uniform(*stage, count)
    tip, axis = robot_tip_frames(robot, q, s)
    return q, s, tip, axis


def check_verified(robot, res, tip, axis, tol_mm=1e-6, tol_rad=1e-6):
    """Every error an aim result reports is its pose's own by this chain; every success is within both
    tolerances.  Returns the errors (mm) and angles (rad), flat."""
    t, x = robot_tip_frames(robot, res.q.reshape(-1, robot.n), res.insertion.reshape(-1))
    u = np.asarray(axis, float).reshape(-1, 3)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    err = np.linalg.norm(t - np.asarray(tip, float).reshape(-1, 3), axis=-1)
    ang = np.arctan2(np.linalg.norm(np.cross(x, u), axis=-1), np.sum(x * u, axis=-1))
    np.testing.assert_allclose(res.error_mm.reshape(-1), err, atol=1e-9)
    np.testing.assert_allclose(res.error_rad.reshape(-1), ang, atol=1e-9)
    ok = res.success.reshape(-1)
    assert (err[ok] <= tol_mm).all() and (ang[ok] <= tol_rad).all()
    return err, ang


def preset_with(name, **changes):
    """A preset robot with some entries of its description changed (``Robot.to_dict`` / ``from_dict``)."""
    return snakeik.Robot.from_dict({**snakeik.preset(name).to_dict(), **changes})
