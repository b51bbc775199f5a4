"""Vectorized chain geometry of the long-module solver: frames, Jacobian, the planar anchor.

Standard DH with ``d = 0`` (the paper's Eq. 14): ``T_i = Rz(theta_i) Tx(a_i) Rx(alpha_i)``.
Everything broadcasts over a leading axis ``(N, ...)``; lengths mm, angles rad (DH angles
``theta = q + theta_offset`` unless a name says ``q``).  Derivation: ``docs/long_modules.md``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.exact.long_model import LongModel
from snakeik.model.tolerances import LENGTH_EPS_MM

__all__ = ["anchor_theta", "chain", "jacobian_from_chain", "outer_frame", "workspace_gap"]

Array = NDArray[np.float64]


def _step(
    X: Array, Y: Array, Z: Array, o: Array, theta: Array, a: float, alpha: float
) -> tuple[Array, Array, Array, Array]:
    """One link: the new frame's axes (x, y, z) and origin from the previous ones (columns (N, 3))."""
    c = np.cos(theta)[:, None]
    s = np.sin(theta)[:, None]
    ca, sa = math.cos(alpha), math.sin(alpha)
    x = c * X + s * Y
    yp = c * Y - s * X
    y = ca * yp + sa * Z
    z = ca * Z - sa * yp
    return x, y, z, o + a * x


def outer_frame(m: LongModel, theta_outer: Array, alpha: Array | None = None) -> tuple[Array, Array]:
    """Frame ``k = n - 4`` reached by the outer DH angles ``(N, k)``: rotation (N, 3, 3) and origin (N, 3)."""
    N = theta_outer.shape[0]
    al = m.alpha if alpha is None else alpha
    X = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (N, 3))
    Y = np.broadcast_to(np.array([0.0, 1.0, 0.0]), (N, 3))
    Z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (N, 3))
    o = np.zeros((N, 3))
    for i in range(theta_outer.shape[1]):
        X, Y, Z, o = _step(X, Y, Z, o, theta_outer[:, i], float(m.a[i]), float(al[i]))
    return np.stack([X, Y, Z], axis=-1), o


def chain(m: LongModel, theta: Array, alpha: Array | None = None) -> tuple[Array, Array]:
    """Joint origins ``(N, n + 1, 3)`` and joint axes ``z_0 .. z_{n-1}`` ``(N, n, 3)`` (mm, unit)."""
    N = theta.shape[0]
    al = m.alpha if alpha is None else alpha
    X = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (N, 3))
    Y = np.broadcast_to(np.array([0.0, 1.0, 0.0]), (N, 3))
    Z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (N, 3))
    o = np.zeros((N, 3))
    pts = np.empty((N, m.n + 1, 3))
    axes = np.empty((N, m.n, 3))
    pts[:, 0] = o
    for i in range(m.n):
        axes[:, i] = Z
        X, Y, Z, o = _step(X, Y, Z, o, theta[:, i], float(m.a[i]), float(al[i]))
        pts[:, i + 1] = o
    return pts, axes


def jacobian_from_chain(pts: Array, axes: Array) -> Array:
    """Position Jacobian ``(N, 3, n)``: column i is ``z_{i} x (tip - o_{i})`` (mm/rad)."""
    tip = pts[:, -1:, :]
    return np.swapaxes(np.cross(axes, tip - pts[:, :-1, :]), -1, -2)


def workspace_gap(m: LongModel, p: Array) -> Array:
    """Signed distance (mm) of targets ``(N, 3)`` to the workspace: ``hypot(r - a1, z) - sum(a[1:])``.

    Positive outside: for full-turn joints this *is* the distance from the target to the
    workspace (the set of points within ``sum(a[1:])`` of joint 2's circle; ``docs/long_modules.md``).
    """
    r = np.hypot(p[:, 0], p[:, 1])
    return np.hypot(r - m.a1, p[:, 2]) - m.reach1


def anchor_theta(m: LongModel, p: Array, theta1: Array) -> Array:
    """DH angles ``(N, n)`` of the planar anchor at ``theta1`` (N,) (``docs/long_modules.md``).

    Odd joints beyond the first are straight (DH angle 0), so the chain lies in the plane
    normal to ``z_1``; its ``n/2`` segments, grouped into three straight groups, close a
    triangle on the target's in-plane coordinates.  With ``theta1 = atan2(y, x)`` the anchor
    reaches every target within ``sum(a[1:])`` of ``O_1`` exactly, and is the straight pose
    aimed at the target for one beyond (its tip is then the nearest workspace point).
    """
    N = p.shape[0]
    c1, s1 = np.cos(theta1), np.sin(theta1)
    rho = p[:, 0] * c1 + p[:, 1] * s1
    X = rho - m.a1  # eq. 2 of docs/exact_solver.md: the target in frame 1
    Y = m.e1 * p[:, 2]
    d = np.hypot(X, Y)
    g1, g2, g3 = m.glen
    dc = np.minimum(d, g1 + g2 + g3)
    lo = np.maximum(abs(g1 - g2), np.abs(dc - g3))
    hi = np.minimum(g1 + g2, dc + g3)
    w = np.where(lo <= hi, 0.5 * (lo + hi), hi)  # |G1 + G2|: mid of its feasible range
    ang_t = np.where(d > LENGTH_EPS_MM, np.arctan2(Y, X), 0.0)
    den = 2.0 * w * dc
    cb = np.where(den > LENGTH_EPS_MM**2, (w * w + dc * dc - g3 * g3) / np.where(den > 0, den, 1.0), 1.0)
    ang_w = ang_t + np.arccos(np.clip(cb, -1.0, 1.0))
    den = 2.0 * g1 * w
    cg = np.where(den > LENGTH_EPS_MM**2, (g1 * g1 + w * w - g2 * g2) / np.where(den > 0, den, 1.0), 1.0)
    ang_1 = ang_w - np.arccos(np.clip(cg, -1.0, 1.0))
    wx, wy = w * np.cos(ang_w), w * np.sin(ang_w)
    ang_2 = np.arctan2(wy - g1 * np.sin(ang_1), wx - g1 * np.cos(ang_1))
    ang_3 = np.arctan2(dc * np.sin(ang_t) - wy, dc * np.cos(ang_t) - wx)
    if g2 <= LENGTH_EPS_MM:
        ang_2 = ang_1
    if g3 <= LENGTH_EPS_MM:
        ang_3 = ang_2
    groups = np.stack([ang_1, ang_2, ang_3], axis=-1)  # (N, 3) direction of each group in frame 1
    psi = groups[:, m.group]  # (N, n/2) direction of each segment
    theta = np.zeros((N, m.n))
    theta[:, 0] = theta1
    prev = np.concatenate([np.zeros((N, 1)), psi[:, :-1]], axis=1)
    theta[:, 1::2] = m.sense * (psi - prev)  # joint 2m turns segment m about sense_m z_1
    return theta
