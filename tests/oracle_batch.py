"""The numpy batch pieces that only the numpy candidate search used (``tests/oracle_search.py``, the
oracle of the compiled search ``cpp/src/exact_search.cpp``): the u-ordered branches, one branch per row,
its Gauss-Newton step (eq. 9) and the nearest reachable points (eq. 8).  Moved from
``snakeik.ik.exact.batch`` in 0.3 when the search moved into the compiled core; the formulas are those
of :mod:`snakeik.ik.exact.branch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.exact import branch as br
from snakeik.ik.exact.batch import Array, branches2, branches4, fk_theta, frame1, to_joint  # noqa: F401
from snakeik.ik.exact.branch import NUMPY, Val
from snakeik.ik.exact.model import ExactModel
from snakeik.model.angles import TWO_PI, wrap_angle


def branches4_sorted(
    m: ExactModel, t1: Val, x: Val, y: Val, z: Val, t3_ref: Val | None = None
) -> tuple[Array, Array]:
    """:func:`branches4` with the two roots ordered by u (branches 0, 1: the larger u).

    The labels of :func:`branches4` swap where ``K = 0`` (the stable root formula
    changes sign); ordered by u they are continuous along theta1 except where the
    roots meet, which is what tracking a branch across samples needs.

    Parameters
    ----------
    m : ExactModel
        The chain.
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.
    t3_ref : ndarray, broadcastable to (...), optional
        As for :func:`branches4`.

    Returns
    -------
    theta : ndarray, shape (..., 4, 4)
        DH angles (branch, joint), rad.
    viol : ndarray, shape (..., 4)
        Violation measures, mm.
    """
    th, viol = branches4(m, t1, x, y, z, t3_ref)
    swap = np.cos(th[..., 0, 3]) < np.cos(th[..., 2, 3])
    perm = np.where(swap[..., None], np.array([2, 3, 0, 1]), np.array([0, 1, 2, 3]))
    th = np.take_along_axis(th, perm[..., None], axis=-2)
    viol = np.take_along_axis(viol, perm, axis=-1)
    return th, viol


@dataclass(frozen=True)
class BranchState:
    """One branch per row at one theta1 (:func:`branch_state`); lengths mm, angles rad (DH)."""

    qx: Array  # frame-1 target (eq. 2)
    qy: Array
    qz: Array
    K: Array  # |q|^2 - a2^2 - a4^2 + a3^2, mm^2
    u: Array  # the branch's root of f (eq. 4)
    viol: Array  # violation measure, mm
    c4: Array  # cos(theta4)
    s4: Array  # sin(theta4), signed
    uc3: Array  # u cos(theta3)
    theta: Array  # (..., 4) DH angles


def branch_state(
    m: ExactModel,
    t1: Val,
    x: Val,
    y: Val,
    z: Val,
    j: Val,
    *,
    by_size: bool = False,
    t3_ref: Val | None = None,
) -> BranchState:
    """Branch ``j`` of :func:`branches4` per row, with the terms its derivative needs.

    Parameters
    ----------
    m : ExactModel
        The chain.
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.
    j : ndarray of int, broadcastable to (...)
        Branch: root ``j // 2`` (with ``by_size`` ordered by u, the larger first, as
        :func:`branches4_sorted` labels them), sign of sin(theta4) ``(-1)**j``.
    by_size : bool
        Label the roots by size instead of by the stable formula.
    t3_ref : ndarray, broadcastable to (...), optional
        DH theta3 where theta3 is free (as for :func:`branches4`).

    Returns
    -------
    BranchState
        Arrays of shape (...), ``theta`` (..., 4).
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        qx, qy, qz, K, at_q, u1, u2, miss = br.roots(NUMPY, m, x, y, z, t1)
    u = _branch_root(j, u1, u2, by_size)
    c4, s4, uc3, wx = br.root_terms(NUMPY, m, K, u)
    plus = np.asarray(j) % 2 == 0
    s4 = np.where(plus, s4, -s4)
    t2 = np.asarray(br.theta2(NUMPY, m, at_q, s4, wx))
    t3 = br.theta3(NUMPY, m, qz, u, uc3, t3_ref)
    theta = np.stack([np.broadcast_to(t1, t2.shape), t2, t3, np.arctan2(s4, c4)], axis=-1)
    return BranchState(qx, qy, qz, K, u, br.violation(NUMPY, m, u, miss), c4, s4, uc3, theta)


def _branch_root(j: Val, u1: Array, u2: Array, by_size: bool) -> Array:
    """Root ``j // 2`` per row; with ``by_size`` the larger first (as branches4_sorted labels them)."""
    big: Array = np.maximum(u1, u2) if by_size else u1
    small: Array = np.minimum(u1, u2) if by_size else u2
    return np.where(np.asarray(j) < 2, big, small)


def theta2_sorted(m: ExactModel, t1: Val, x: Val, y: Val, z: Val, b: Val) -> Array:
    """The DH theta2 of branch ``b`` of :func:`branches4_sorted` only.

    Parameters
    ----------
    m : ExactModel
        The chain.
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.
    b : ndarray of int, broadcastable to (...)
        Branch (b < 2: the larger root u).

    Returns
    -------
    ndarray, shape (...)
        The angle theta2, rad.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        _, _, _, K, at_q, u1, u2, _ = br.roots(NUMPY, m, x, y, z, t1)
    _, s4, _, wx = br.root_terms(NUMPY, m, K, _branch_root(b, u1, u2, True))
    return np.asarray(br.theta2(NUMPY, m, at_q, np.where(np.asarray(b) % 2 == 0, s4, -s4), wx))


def branch4_one(
    m: ExactModel, t1: Val, x: Val, y: Val, z: Val, j: Val, *, t3_ref: Val | None = None
) -> tuple[Array, Array]:
    """Branch ``j`` of :func:`branches4` only.

    Parameters
    ----------
    m : ExactModel
        The chain.
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.
    j : ndarray of int, shape (...)
        Branch index, as for :func:`branches4`.
    t3_ref : ndarray, broadcastable to (...), optional
        As for :func:`branches4`.

    Returns
    -------
    theta : ndarray, shape (..., 4)
        DH angles, rad.
    viol : ndarray, shape (...)
        Violation measure, mm.
    """
    st = branch_state(m, t1, x, y, z, j, t3_ref=t3_ref)
    return st.theta, st.viol


def gn_step(m: ExactModel, t1: Val, x: Val, y: Val, z: Val, j: Val, shift: Array) -> tuple[Array, Array]:
    """Gauss-Newton step in theta1 that brings branch ``j`` closer to ``shift`` (eq. 9).

    See :func:`snakeik.ik.exact.branch.gn_step`.  Not clamped.

    Parameters
    ----------
    m : ExactModel
        The chain.
    t1 : ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : ndarray, broadcastable to (...)
        Target in the base frame, mm.
    j : ndarray of int, shape (...)
        Branch index, as for :func:`branches4`.
    shift : ndarray, shape (..., 4)
        The reference in DH angles (reference + offsets), rad.

    Returns
    -------
    step : ndarray, shape (...)
        The step, rad; 0 where the derivative is undefined (a fold, s4 = 0).
    gain : ndarray, shape (...)
        ``|theta'|^2``, inf there: how fast the branch moves per rad of theta1.
    """
    st = branch_state(m, t1, x, y, z, j)
    off = np.asarray(m.offset)
    d = wrap_angle(wrap_angle(st.theta - off) - (shift - off))  # joint angles minus the reference
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return br.gn_step(
            NUMPY,
            m,
            st.qx,
            st.qy,
            st.qz,
            st.K,
            st.u,
            st.c4,
            st.s4,
            st.uc3,
            d[..., 0],
            d[..., 1],
            d[..., 2],
            d[..., 3],
        )


def _torus_distance(m: ExactModel, t1: Val, x: Val, y: Val, z: Val) -> tuple[Array, NDArray[np.intp]]:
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


def _torus_configuration(
    m: ExactModel, t1: Array, x: Array, y: Array, z: Array, k: NDArray[np.intp]
) -> Array:
    """DH angles (N, 4) of the nearest point of boundary torus ``k`` at ``t1`` (:func:`_torus_distance`)."""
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


def nearest4(
    m: ExactModel, x: Array, y: Array, z: Array, samples: int = 32, levels: int = 4, zoom_samples: int = 16
) -> tuple[Array, Array]:
    """Nearest boundary configuration for unreachable 4-link targets (eq. 8).

    The minimum over theta1 of :func:`_torus_distance` is taken on a ``samples``-point
    grid (theta1 = phi included), then on ``levels - 1`` grids of ``zoom_samples``
    points spanning one spacing either side of the best point so far (a fixed
    amount of work, no convergence test).

    Parameters
    ----------
    m : ExactModel
        The chain.
    x, y, z : ndarray, shape (N,)
        Targets, mm, base frame.
    samples, levels, zoom_samples : int
        The grids, as above.

    Returns
    -------
    theta : ndarray, shape (N, 4)
        DH angles, rad.
    dist : ndarray, shape (N,)
        Distance of the target to that configuration's tip, mm.
    """
    phi = np.arctan2(y, x)
    rows = np.arange(x.size)
    step = TWO_PI / samples
    t1 = phi[:, None] + step * np.arange(samples)
    d, k = _torus_distance(m, t1, x[:, None], y[:, None], z[:, None])
    j = np.argmin(d, axis=1)
    best_d, best_t1, best_k = d[rows, j], t1[rows, j], k[rows, j]
    for _ in range(levels - 1):
        t1 = best_t1[:, None] + step * np.linspace(-1.0, 1.0, zoom_samples)
        step = 2.0 * step / (zoom_samples - 1)
        d, k = _torus_distance(m, t1, x[:, None], y[:, None], z[:, None])
        j = np.argmin(d, axis=1)
        dj, tj, kj = d[rows, j], t1[rows, j], k[rows, j]
        better = dj < best_d
        best_d = np.where(better, dj, best_d)
        best_t1 = np.where(better, tj, best_t1)
        best_k = np.where(better, kj, best_k)
    return _torus_configuration(m, best_t1, x, y, z, best_k), best_d


def nearest2(m: ExactModel, x: Array, y: Array, z: Array, t1_ref: Array) -> tuple[Array, Array]:
    """Closed-form nearest surface points of the 2-link module.

    Parameters
    ----------
    m : ExactModel
        The chain.
    x, y, z : ndarray, shape (N,)
        Targets, mm, base frame.
    t1_ref : ndarray, shape (N,)
        DH theta1 of the reference, rad (the third candidate).

    Returns
    -------
    theta : ndarray, shape (N, 3, 2)
        DH angles of the candidates (theta1 = phi, phi + pi, the reference's), rad.
    dist : ndarray, shape (N, 3)
        Their distances to the target, mm.
    """
    phi = np.arctan2(y, x)
    t1 = np.stack([phi, phi + math.pi, t1_ref], axis=-1)
    th, d = branches2(m, t1, x[:, None], y[:, None], z[:, None])
    return th[..., 0, :], d[..., 0]


def nearest4_closed(m: ExactModel, x: Array, y: Array, z: Array, t1_ref: Array) -> tuple[Array, Array]:
    """Nearest boundary configuration of unreachable 4-link targets in closed form (eq. 8').

    At fixed theta1 the boundary tori of eq. 8 are 2-link surfaces about joint 2's axis;
    with ``c = cos(theta1 - phi)`` and ``w = r c - a1`` (``q_x = w``, ``q_y = e1 z``,
    ``q_z^2 = r^2 (1 - c^2)`` by eq. 2), the squared distance of the target to the
    meridian circle ``b`` of a torus is

        g_b(w) = |p|^2 - a1^2 + a2^2 - 2 a1 w - 2 b a2 sqrt(w^2 + z^2),   w in [-r - a1, r - a1],

    so the target misses the torus of radius ``|u|`` (u = umax, theta4 = 0; u = umin,
    theta4 = pi) by ``|sqrt(g_b(w)) - |u||``.  For an unreachable target ``|u|`` lies
    outside the range of ``sqrt(g_b)`` over the interval, so the minimum over theta1 is at
    an extreme of ``g_b``: an end of the interval, the kink ``w = 0`` (z = 0), or the
    stationary point ``w / sqrt(w^2 + z^2) = -b a1 / a2`` (when ``a1 < a2``).  Five
    candidates per circle, no grid: the minimum over theta1 of eq. 8, exactly.  Of the two
    theta1 = phi +- acos(c) the one nearer ``t1_ref`` is taken.

    Parameters
    ----------
    m : ExactModel
        A 4-link chain.
    x, y, z : ndarray, shape (N,)
        Targets, mm, base frame (unreachable ones: for a reachable target the result is a
        boundary point, not necessarily the target).
    t1_ref : ndarray, shape (N,)
        DH theta1 of the reference, rad (the free theta1 on the base axis, and the side).

    Returns
    -------
    theta : ndarray, shape (N, 4)
        DH angles, rad.
    dist : ndarray, shape (N,)
        The torus distance of that configuration, mm (its tip's distance to the target).
    """
    a1, a2 = m.a[0], m.a[1]
    r = np.hypot(x, y)
    A = x * x + y * y + z * z - a1 * a1 + a2 * a2
    wlo, whi = (-r - a1)[:, None], (r - a1)[:, None]
    az = np.abs(z)[:, None]
    cols = [wlo, whi, np.zeros_like(wlo)]
    for b in (1.0, -1.0):
        k = -b * a1 / a2
        cols.append(np.full_like(wlo, k / math.sqrt(1.0 - k * k)) * az if abs(k) < 1.0 else wlo)
    W = np.clip(np.concatenate(cols, axis=1), wlo, whi)  # (N, 5)
    root = np.sqrt(W * W + az * az)
    best = np.full(x.shape, np.inf)
    best_w = np.zeros(x.shape)
    best_k = np.zeros(x.shape, dtype=np.intp)
    rows = np.arange(x.size)
    for kb, b in enumerate((1.0, -1.0)):
        s = np.sqrt(np.maximum(A[:, None] - 2.0 * a1 * W - 2.0 * b * a2 * root, 0.0))
        for ku, u in enumerate((abs(m.umax), abs(m.umin))):
            d = np.abs(s - u)
            j = np.argmin(d, axis=1)
            dj = d[rows, j]
            better = dj < best
            best = np.where(better, dj, best)
            best_w = np.where(better, W[rows, j], best_w)
            best_k = np.where(better, 2 * ku + kb, best_k)
    phi = np.arctan2(y, x)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.clip((best_w + a1) / r, -1.0, 1.0)
    psi = np.arccos(np.where(r > 0.0, c, 1.0))
    plus, minus = phi + psi, phi - psi
    near_plus = np.abs(wrap_angle(plus - t1_ref)) <= np.abs(wrap_angle(minus - t1_ref))
    t1 = np.where(r > 0.0, np.where(near_plus, plus, minus), t1_ref)
    return _torus_configuration(m, t1, x, y, z, best_k), best
