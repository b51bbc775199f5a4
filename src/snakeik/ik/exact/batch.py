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

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.exact import branch as br
from snakeik.ik.exact.branch import NUMPY, Val
from snakeik.ik.exact.model import ExactModel
from snakeik.ik.redundancy import fit_into_limits
from snakeik.model.angles import wrap_angle

#: Slack (rad) when testing joint limits, for angles computed at a limit.
LIMIT_SLACK_RAD = 1e-12

Array = NDArray[np.float64]


def to_joint(m: ExactModel, theta: Val) -> Array:
    """Joint angles from DH angles: offsets removed, wrapped into [-pi, pi), shifted into the limits.

    Parameters
    ----------
    m : ExactModel
        The chain.
    theta : ndarray, shape (..., n)
        DH angles, rad.

    Returns
    -------
    ndarray, shape (..., n)
        Joint angles, rad.
    """
    if m.full_turn:
        return wrap_angle(theta - np.asarray(m.offset))
    return fit_into_limits(theta - np.asarray(m.offset), m.limits)


def frame1(m: ExactModel, t1: Val, x: Val, y: Val, z: Val) -> tuple[Array, Array, Array]:
    """Target relative to O1 in frame 1 (eq. 2; :func:`snakeik.ik.exact.branch.frame1`).

    Parameters
    ----------
    m : ExactModel
        The chain.
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.

    Returns
    -------
    qx, qy, qz : ndarray, shape (...)
        The target seen from O1 in frame 1, mm.
    """
    return br.frame1(NUMPY, m, t1, x, y, z)


def branches4(
    m: ExactModel, t1: Val, x: Val, y: Val, z: Val, t3_ref: Val | None = None
) -> tuple[Array, Array]:
    """The four closed-form 4-link branches at joint-1 angle ``t1`` (eqs. 2-5, :mod:`.branch`).

    Parameters
    ----------
    m : ExactModel
        The chain.
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.
    t3_ref : ndarray, broadcastable to (...), optional
        DH theta3 to use where theta3 is free (``|u| <= U_FREE_MM``); default: atan2's value.

    Returns
    -------
    theta : ndarray, shape (..., 4, 4)
        DH angles (branch, joint), not wrapped.  Branches 0, 1: root u1 with
        sin(theta4) >= 0, <= 0; branches 2, 3: root u2.
    viol : ndarray, shape (..., 4)
        How far (mm) the branch is from feasible: u outside [umin, umax] plus the
        miss of complex roots; ~0 for an exact solution.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        _, _, qz, K, at_q, u1, u2, miss = br.roots(NUMPY, m, x, y, z, t1)
        u = np.stack(np.broadcast_arrays(u1, u2), axis=-1)  # (..., 2): one column per root
    viol, _, _, _, t3, t2p, t4p, t2m, t4m = br.root_branches(
        NUMPY,
        m,
        K[..., None],
        qz[..., None],
        at_q[..., None],
        u,
        miss[..., None],
        None if t3_ref is None else np.asarray(t3_ref)[..., None],
    )
    shape = (*u.shape[:-1], 4)  # branch = 2 * root + (sin theta4 < 0)
    t2 = np.stack([t2p, t2m], axis=-1).reshape(shape)
    t4 = np.stack([t4p, t4m], axis=-1).reshape(shape)
    t3 = np.repeat(np.broadcast_to(t3, u.shape), 2, axis=-1)
    viol = np.repeat(np.broadcast_to(viol, u.shape), 2, axis=-1)
    theta = np.stack([np.broadcast_to(np.asarray(t1)[..., None], shape), t2, t3, t4], axis=-1)
    return theta, viol


def branches2(m: ExactModel, t1: Val, x: Val, y: Val, z: Val) -> tuple[Array, Array]:
    """The 2-link solution at joint-1 angle ``t1``.

    Parameters
    ----------
    m : ExactModel
        The chain.
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.

    Returns
    -------
    theta : ndarray, shape (..., 1, 2)
        DH angles, rad.
    dist : ndarray, shape (..., 1)
        Distance of the target to the reached point, mm.
    """
    qx, qy, qz = br.frame1(NUMPY, m, t1, x, y, z)
    t2 = np.arctan2(qy, qx)
    dist = np.sqrt(qz * qz + (np.hypot(qx, qy) - m.a[1]) ** 2)
    theta = np.stack([np.broadcast_to(np.asarray(t1, float), t2.shape), t2], axis=-1)
    return theta[..., None, :], dist[..., None]


def fk_theta(m: ExactModel, theta: Val) -> Array:
    """Closed-form tip position from DH angles.

    Parameters
    ----------
    m : ExactModel
        The chain.
    theta : ndarray, shape (..., n)
        DH angles, rad.

    Returns
    -------
    ndarray, shape (..., 3)
        Tip, mm, base frame.
    """
    c = np.cos(theta)
    s = np.sin(theta)
    if m.n == 2:
        tip = br.tip2(m, c[..., 0], s[..., 0], c[..., 1], s[..., 1])
    else:
        tip = br.tip4(
            m, c[..., 0], s[..., 0], c[..., 1], s[..., 1], c[..., 2], s[..., 2], c[..., 3], s[..., 3]
        )
    return np.stack(tip, axis=-1)


# ----------------------------------------------------------------------------- feasible theta1 set
def quad_roots_in(a: Val, b: Val, c: Val) -> tuple[Array, Array]:
    """Real roots of ``a c^2 + b c + c0`` (broadcast); degree drops handled.

    Parameters
    ----------
    a, b, c : ndarray, shape (...)
        Coefficients.

    Returns
    -------
    r1, r2 : ndarray, shape (...)
        The roots, NaN where absent (``r2 = r1`` for a double or a linear root).
    """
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


def c_breakpoints(m: ExactModel, r: Array, P2: Array) -> Array:
    """Sorted candidate end points of the feasible set in c = cos(theta1 - phi) (eq. 7).

    The roots of the three quadratics of :func:`snakeik.ik.exact.branch.c_quadratics`.

    Parameters
    ----------
    m : ExactModel
        The chain.
    r : ndarray, shape (N,)
        ``hypot(x, y)`` of the targets, mm.
    P2 : ndarray, shape (N,)
        ``|p|^2`` of the targets, mm^2.

    Returns
    -------
    c : ndarray, shape (N, 8)
        Breakpoints in [-1, 1], sorted, -1 and 1 included (absent roots repeat -1).
    """
    roots: list[Array] = []
    for qa, qb, qc in br.c_quadratics(m, r, br.k0(m, P2)):
        roots.extend(quad_roots_in(qa, qb, qc))
    ones = np.ones_like(r)
    cols = [-ones, ones] + [np.where(np.isfinite(v) & (np.abs(v) <= 1.0), v, -1.0) for v in roots]
    return np.sort(np.stack(cols, axis=-1), axis=-1)


def violation_at_c(m: ExactModel, c: Val, r: Val, P2: Val) -> Array:
    """Smallest violation over the roots of f at c = cos(theta1 - phi) (eq. 7).

    Parameters
    ----------
    m : ExactModel
        The chain.
    c : ndarray, shape (...)
        ``cos(theta1 - phi)``.
    r, P2 : ndarray, broadcastable to (...)
        As for :func:`c_breakpoints`.

    Returns
    -------
    ndarray, shape (...)
        The violation measure, mm in u; 0 = feasible.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return br.violation_at_c(NUMPY, m, c, r, br.k0(m, P2))


# ----------------------------------------------------------------------------- nearest reachable point
