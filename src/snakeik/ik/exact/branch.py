"""The 4-link branch geometry, written once for batches (arrays) and one target (floats).

For a fixed theta1 the target seen from the tip O1 of link 1, in frame 1, is
``q = (rho1 - a1, e1 z, -e1 sigma1)`` (eq. 2 of ``docs/exact_solver.md``); with
``u = a3 + a4 cos(theta4)`` and ``K = |q|^2 - a2^2 - a4^2 + a3^2``

    f(u) = L u^2 + 4 a3 K u - (K^2 + 4 a2^2 q_z^2) = 0,   L = 4 (a2^2 - a3^2)     (eq. 4)

gives up to two roots u; each gives theta3 by atan2 and two signs of sin(theta4),
and theta2 follows by atan2 (eq. 5): up to four branches per theta1.  The
derivative of a branch along theta1 (implicit differentiation of eqs. 2-5) gives
the Gauss-Newton step of eq. 9.

The formulas for numpy arrays
----------------------------
Each formula below takes as its first argument ``ops``, the few array operations it
needs (``ops.where(c, a, b)``, ``ops.sqrt``, ...; :data:`NUMPY`), with every other
argument an ndarray broadcasting over leading axes: :func:`roots` (eqs. 2, 4),
:func:`root_terms`, :func:`theta3` and :func:`theta2` (eqs. 3, 5; both signs of a root:
:func:`root_branches`), :func:`gn_step` (eq. 9), :func:`violation_at_c` (eq. 7).  The
self-motion family (:mod:`snakeik.ik.exact.family`, through :mod:`snakeik.ik.exact.batch`) and the
tests' numpy oracles call them.  The solver runs the same formulas compiled, one target at a time
(``cpp/src/exact_branch.cpp``, bound in :mod:`snakeik._core`).

A Python ``if`` appears only on arguments that are never arrays (such as
``t3_ref is None``).  Small results are plain tuples.  Lengths mm, angles rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from snakeik.ik.exact.model import ExactModel

#: An ndarray (or a float where a formula takes a constant).
Val = Any

#: |u| (mm) below which theta3 is free (tip on joint 3's axis, u = 0): any theta3 moves the tip
#: by at most 2 |u|, far below EXACT_CANDIDATE_MM, so theta3 of the reference is used.
U_FREE_MM = 1e-10


@dataclass(frozen=True)
class Ops:
    """The few array operations the formulas use (:data:`NUMPY`); each field's comment gives its
    meaning for one value."""

    cos: Callable[[Val], Val]  # math.cos
    sin: Callable[[Val], Val]  # math.sin
    atan2: Callable[[Val, Val], Val]  # math.atan2
    sqrt: Callable[[Val], Val]  # math.sqrt
    copysign: Callable[[Val, Val], Val]  # math.copysign
    #: elementwise larger of two values (``max(a, b)``)
    maximum: Callable[[Val, Val], Val]
    #: ``where(cond, a, b)``: a where cond holds, else b (``a if cond else b``)
    where: Callable[[Val, Val, Val], Val]
    #: the value with zeros replaced by 1: a safe divisor, the result is masked by ``where``
    nonzero: Callable[[Val], Val]
    #: -1 where the value is negative, else 1
    sign: Callable[[Val], Val]
    #: clipped into [-1, 1]
    clip1: Callable[[Val], Val]
    #: True where the value is not finite (``not math.isfinite(v)``)
    bad: Callable[[Val], Val]


def _nonzero_a(v: Val) -> Val:
    return np.where(v != 0.0, v, 1.0)


def _sign_a(v: Val) -> Val:
    return np.where(v < 0.0, -1.0, 1.0)


def _clip1_a(v: Val) -> Val:
    return np.clip(v, -1.0, 1.0)


def _bad_a(v: Val) -> Val:
    return ~np.isfinite(v)


#: numpy arrays broadcasting over leading axes (batches).
NUMPY = Ops(
    cos=np.cos,
    sin=np.sin,
    atan2=np.arctan2,
    sqrt=np.sqrt,
    copysign=np.copysign,
    maximum=np.maximum,
    where=np.where,
    nonzero=_nonzero_a,
    sign=_sign_a,
    clip1=_clip1_a,
    bad=_bad_a,
)


# ----------------------------------------------------------------------------- templates (eqs. 2-5, 9)
def frame1(ops: Ops, m: ExactModel, t1: Val, x: Val, y: Val, z: Val) -> tuple[Val, Val, Val]:
    """Target relative to O1 in frame 1 for the DH angle ``t1`` (eq. 2).

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    t1 : float or ndarray, shape (...)
        DH angle theta1 (offset included), rad.
    x, y, z : float or ndarray, broadcastable to (...)
        Target in the base frame, mm.

    Returns
    -------
    qx, qy, qz : float or ndarray, shape (...)
        The target seen from O1 in frame 1, mm.
    """
    c1 = ops.cos(t1)
    s1 = ops.sin(t1)
    e1 = m.eps[0]
    return x * c1 + y * s1 - m.a[0], e1 * z, -e1 * (y * c1 - x * s1)


def u_roots(ops: Ops, m: ExactModel, K: Val, h: Val) -> tuple[Val, Val, Val]:
    """The two roots of f(u) (eq. 4), numerically stable, and how far from real they are.

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    K : float or ndarray, shape (...)
        ``|q|^2 - a2^2 - a4^2 + a3^2``, mm^2.
    h : float or ndarray, shape (...)
        ``q_z``, mm.

    Returns
    -------
    u1, u2 : float or ndarray, shape (...)
        The roots, mm; ``u2 = u1`` where they do not split.  For complex roots both
        are the real part.
    miss : float or ndarray, shape (...)
        For complex roots the gap ``| |(u c3, u s3)| - |u| |`` (mm) in the plane of links
        3-4, about the tip error of using the real part (eq. 5); 0 otherwise.
    """
    a2 = m.a[1]
    L = m.L
    B = 4.0 * m.a[2] * K
    C0 = -(K * K + 4.0 * a2 * a2 * h * h)
    disc = B * B - 4.0 * L * C0
    qq = -0.5 * (B + ops.copysign(ops.sqrt(ops.maximum(disc, 0.0)), B))
    u1 = qq / L
    u2 = ops.where((qq != 0.0) & (disc > 0.0), C0 / ops.nonzero(qq), u1)
    # f(u_re) = -disc / (4 L) = 4 a2^2 (u^2 - |(u c3, u s3)|^2)
    miss = ops.where(disc < 0.0, -disc / (32.0 * abs(L) * a2 * a2 * ops.maximum(abs(u1), 1e-300)), 0.0)
    return u1, u2, miss


def roots(
    ops: Ops, m: ExactModel, x: Val, y: Val, z: Val, t1: Val
) -> tuple[Val, Val, Val, Val, Val, Val, Val, Val]:
    """Everything the four branches at ``t1`` share (eqs. 2, 4).

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    x, y, z : float or ndarray, broadcastable to (...)
        Target in the base frame, mm.
    t1 : float or ndarray, shape (...)
        DH angle theta1, rad.

    Returns
    -------
    qx, qy, qz : float or ndarray, shape (...)
        Frame-1 target (:func:`frame1`), mm.
    K : float or ndarray, shape (...)
        ``|q|^2 - a2^2 - a4^2 + a3^2``, mm^2.
    at_q : float or ndarray, shape (...)
        ``atan2(q_y, q_x)``, rad.
    u1, u2, miss : float or ndarray, shape (...)
        As :func:`u_roots`, mm.
    """
    a2, a3, a4 = m.a[1], m.a[2], m.a[3]
    qx, qy, qz = frame1(ops, m, t1, x, y, z)
    K = qx * qx + qy * qy + qz * qz - a2 * a2 - a4 * a4 + a3 * a3
    u1, u2, miss = u_roots(ops, m, K, qz)
    return qx, qy, qz, K, ops.atan2(qy, qx), u1, u2, miss


def violation(ops: Ops, m: ExactModel, u: Val, miss: Val) -> Val:
    """How far (mm) a branch with root ``u`` is from feasible: u outside [umin, umax] plus ``miss``.

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    u, miss : float or ndarray, shape (...)
        The branch's root of f and the miss of complex roots (:func:`u_roots`), mm.

    Returns
    -------
    float or ndarray, shape (...)
        The violation measure, mm; 0 for an exact interior solution.
    """
    return ops.maximum(ops.maximum(m.umin - u, u - m.umax), 0.0) + miss


def root_terms(ops: Ops, m: ExactModel, K: Val, u: Val) -> tuple[Val, Val, Val, Val]:
    """What both branches of root ``u`` share (eqs. 3, 5).

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    K : float or ndarray, shape (...)
        As returned by :func:`roots`, mm^2.
    u : float or ndarray, shape (...)
        The root (:func:`roots`), mm.

    Returns
    -------
    c4, s4 : float or ndarray, shape (...)
        The cosine of theta4 and ``|sin(theta4)|``.
    uc3 : float or ndarray, shape (...)
        The product ``u cos(theta3)`` (eq. 3), mm.
    wx : float or ndarray, shape (...)
        The sum ``a2 + u cos(theta3)``, mm.
    """
    a2, a3 = m.a[1], m.a[2]
    c4 = ops.clip1((u - a3) / m.a[3])
    uc3 = (K - 2.0 * a3 * u) / (2.0 * a2)
    return c4, ops.sqrt(1.0 - c4 * c4), uc3, a2 + uc3


def theta3(ops: Ops, m: ExactModel, qz: Val, u: Val, uc3: Val, t3_ref: Val | None) -> Val:
    """DH theta3 of root ``u`` from ``u sin(theta3) = e2 q_z`` and ``u cos(theta3)`` (eq. 3).

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    qz, u, uc3 : float or ndarray, shape (...)
        From :func:`roots` and :func:`root_terms`, mm.
    t3_ref : float or ndarray or None
        DH theta3 (rad) used where theta3 is free (``|u| <= U_FREE_MM``); None: atan2's value.

    Returns
    -------
    float or ndarray, shape (...)
        The angle, rad.
    """
    su = ops.sign(u)
    t3 = ops.atan2(su * m.eps[1] * qz, su * uc3)
    if t3_ref is not None:
        t3 = ops.where(abs(u) <= U_FREE_MM, t3_ref, t3)
    return t3


def theta2(ops: Ops, m: ExactModel, at_q: Val, s4: Val, wx: Val) -> Val:
    """DH theta2 of the branch with signed ``sin(theta4) = s4`` (eq. 5).

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    at_q : float or ndarray, shape (...)
        ``atan2(q_y, q_x)`` (:func:`roots`), rad.
    s4 : float or ndarray, shape (...)
        The branch's signed sin(theta4).
    wx : float or ndarray, shape (...)
        ``a2 + u cos(theta3)`` (:func:`root_terms`), mm.

    Returns
    -------
    float or ndarray, shape (...)
        The angle, rad.
    """
    return at_q - ops.atan2(-m.eps[1] * m.eps[2] * m.a[3] * s4, wx)


def root_branches(
    ops: Ops, m: ExactModel, K: Val, qz: Val, at_q: Val, u: Val, miss: Val, t3_ref: Val | None
) -> tuple[Val, Val, Val, Val, Val, Val, Val, Val, Val]:
    """The two branches of root ``u`` (both signs of sin(theta4), eqs. 3, 5).

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    K, qz, at_q, u, miss : float or ndarray, shape (...)
        As returned by :func:`roots` (``u``: one of its roots).
    t3_ref : float or ndarray or None
        As for :func:`theta3`.

    Returns
    -------
    viol : float or ndarray, shape (...)
        The violation measure (:func:`violation`), mm.
    c4, s4, uc3 : float or ndarray, shape (...)
        As :func:`root_terms` (``s4 = |sin(theta4)|``).
    t3 : float or ndarray, shape (...)
        DH theta3 (:func:`theta3`), rad.
    t2p, t4p, t2m, t4m : float or ndarray, shape (...)
        DH theta2, theta4 (rad) for ``sin(theta4) = +s4`` (p) and ``-s4`` (m).
    """
    c4, s4, uc3, wx = root_terms(ops, m, K, u)
    t3 = theta3(ops, m, qz, u, uc3, t3_ref)
    viol = violation(ops, m, u, miss)
    t2p = theta2(ops, m, at_q, s4, wx)
    t2m = theta2(ops, m, at_q, -s4, wx)
    return viol, c4, s4, uc3, t3, t2p, ops.atan2(s4, c4), t2m, ops.atan2(-s4, c4)


def gn_step(
    ops: Ops,
    m: ExactModel,
    qx: Val,
    qy: Val,
    qz: Val,
    K: Val,
    u: Val,
    c4: Val,
    s4: Val,
    uc3: Val,
    d1: Val,
    d2: Val,
    d3: Val,
    d4: Val,
) -> tuple[Val, Val]:
    """Gauss-Newton step in theta1 (rad) that brings one branch closer to the reference (eq. 9).

    With ``theta' = d theta / d theta1`` along the branch (implicit differentiation of
    eqs. 2-5), the step is ``-(d . theta') / |theta'|^2``.  Not clamped.

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    qx, qy, qz, K : float or ndarray, shape (...)
        As returned by :func:`roots`.
    u, c4, s4, uc3 : float or ndarray, shape (...)
        The branch: its root, cos(theta4), signed sin(theta4) and ``u cos(theta3)``.
    d1, d2, d3, d4 : float or ndarray, shape (...)
        Wrapped joint differences to the reference, rad.

    Returns
    -------
    step : float or ndarray, shape (...)
        The step, rad; 0 where the derivative is undefined (a fold, ``s4 = 0``).
    H : float or ndarray, shape (...)
        ``|theta'|^2``; inf where the derivative is undefined.
    """
    a1, a2, a3, a4 = m.a[0], m.a[1], m.a[2], m.a[3]
    e1, e2, e3 = m.eps[0], m.eps[1], m.eps[2]
    dqx = -e1 * qz
    dqz = e1 * (qx + a1)
    dK = 2.0 * e1 * a1 * qz
    fu = 2.0 * m.L * u + 4.0 * a3 * K
    du = -((4.0 * a3 * u - 2.0 * K) * dK - 8.0 * a2 * a2 * qz * dqz) / ops.nonzero(fu)
    dt4 = -du / (a4 * ops.nonzero(s4))
    duc3 = (dK - 2.0 * a3 * du) / (2.0 * a2)
    n3 = uc3 * uc3 + qz * qz
    dt3 = ops.where(n3 > 0.0, (uc3 * e2 * dqz - e2 * qz * duc3) / ops.nonzero(n3), 0.0)
    nq = qx * qx + qy * qy
    dA = ops.where(nq > 0.0, -qy * dqx / ops.nonzero(nq), 0.0)
    wx = a2 + uc3
    wy = -e2 * e3 * a4 * s4
    nw = wx * wx + wy * wy
    dB = ops.where(nw > 0.0, (wx * (-e2 * e3 * a4 * c4 * dt4) - wy * duc3) / ops.nonzero(nw), 0.0)
    dt2 = dA - dB
    H = 1.0 + dt2 * dt2 + dt3 * dt3 + dt4 * dt4
    step = -(d1 + d2 * dt2 + d3 * dt3 + d4 * dt4) / H
    bad = (fu == 0.0) | (s4 == 0.0) | ops.bad(step)
    return ops.where(bad, 0.0, step), ops.where(bad, math.inf, H)


def tip4(
    m: ExactModel, c1: Val, s1: Val, c2: Val, s2: Val, c3: Val, s3: Val, c4: Val, s4: Val
) -> tuple[Val, Val, Val]:
    """Closed-form tip of the 4-link chain from cosines and sines of its DH angles.

    Parameters
    ----------
    m : ExactModel
        The chain.
    c1, s1, c2, s2, c3, s3, c4, s4 : float or ndarray, shape (...)
        The cosines and sines of theta1..theta4 (DH).

    Returns
    -------
    x, y, z : float or ndarray, shape (...)
        The tip, mm, base frame.
    """
    a1, a2, a3, a4 = m.a
    e1, e2, e3 = m.eps
    u = a3 + a4 * c4
    wx = a2 + u * c3
    wy = -e2 * e3 * a4 * s4
    px = a1 + (c2 * wx - s2 * wy)  # this order: the same last bits as the previous release's batch path
    py = -e1 * (e2 * u * s3)
    pz = e1 * (s2 * wx + c2 * wy)
    return c1 * px - s1 * py, s1 * px + c1 * py, pz


def tip2(m: ExactModel, c1: Val, s1: Val, c2: Val, s2: Val) -> tuple[Val, Val, Val]:
    """Closed-form tip of the 2-link chain from cosines and sines of its DH angles.

    Parameters
    ----------
    m : ExactModel
        The chain.
    c1, s1, c2, s2 : float or ndarray, shape (...)
        The cosines and sines of theta1, theta2 (DH).

    Returns
    -------
    x, y, z : float or ndarray, shape (...)
        The tip, mm, base frame.
    """
    a1, a2 = m.a[0], m.a[1]
    px = a1 + a2 * c2
    return c1 * px, s1 * px, m.eps[0] * a2 * s2


# ----------------------------------------------------------------------------- feasible theta1 set
def k0(m: ExactModel, P2: Val) -> Val:
    """K at ``c = 0`` (eq. 6): ``K0 = |p|^2 + a1^2 - a2^2 - a4^2 + a3^2``.

    Parameters
    ----------
    m : ExactModel
        The chain.
    P2 : float or ndarray, shape (...)
        ``|p|^2`` of the target, mm^2.

    Returns
    -------
    float or ndarray, shape (...)
        K0, mm^2.
    """
    a1, a2, a3, a4 = m.a
    return P2 + a1 * a1 - a2 * a2 - a4 * a4 + a3 * a3


def c_quadratic_at(m: ExactModel, r: Val, K0: Val, u: float) -> tuple[Val, Val, Val]:
    """Coefficients of ``g_u(c) = a c^2 + b c + c0 = 0``: a root of f equals ``u`` (eq. 7).

    Parameters
    ----------
    m : ExactModel
        The chain.
    r : float or ndarray, shape (...)
        ``hypot(x, y)`` of the target, mm.
    K0 : float or ndarray, shape (...)
        From :func:`k0`, mm^2.
    u : float
        The value of the root, mm.

    Returns
    -------
    a, b, c0 : float or ndarray, shape (...)
        The coefficients; ``c = cos(theta1 - phi)``.
    """
    a2, a3 = m.a[1], m.a[2]
    k1 = -2.0 * m.a[0] * r
    a22r2 = 4.0 * a2 * a2 * (r * r)  # in the order of the previous release (the same last bits)
    return (
        -k1 * k1 + a22r2,
        4.0 * a3 * u * k1 - 2.0 * K0 * k1,
        m.L * u * u + 4.0 * a3 * u * K0 - K0 * K0 - a22r2,
    )


def c_quadratics(
    m: ExactModel, r: Val, K0: Val
) -> tuple[tuple[Val, Val, Val], tuple[Val, Val, Val], tuple[Val, Val, Val]]:
    """The three quadratics in ``c = cos(theta1 - phi)`` whose roots bound the feasible set (eq. 7).

    The feasibility of theta1 depends on c only (eq. 6); it changes where a root u
    crosses umin or umax (:func:`c_quadratic_at`) or where the two roots of f meet
    (``D(c) = 0``).

    Parameters
    ----------
    m : ExactModel
        The chain.
    r, K0 : float or ndarray, shape (...)
        As for :func:`c_quadratic_at`.

    Returns
    -------
    tuple of three (a, b, c0)
        The coefficients for u = umin, u = umax and for ``D(c) / (16 a2^2)``.
    """
    k1 = -2.0 * m.a[0] * r
    Lr2 = m.L * (r * r)
    # D(c) / (16 a2^2) = K^2 + L r^2 (1 - c^2): roots of f meet
    return (
        c_quadratic_at(m, r, K0, m.umin),
        c_quadratic_at(m, r, K0, m.umax),
        (k1 * k1 - Lr2, 2.0 * K0 * k1, K0 * K0 + Lr2),
    )


def violation_at_c(ops: Ops, m: ExactModel, c: Val, r: Val, K0: Val) -> Val:
    """Smallest violation (mm in u) over the roots of f at ``c = cos(theta1 - phi)``.

    Parameters
    ----------
    ops : Ops
        :data:`NUMPY`.
    m : ExactModel
        The chain.
    c : float or ndarray, shape (...)
        ``cos(theta1 - phi)``, in [-1, 1].
    r, K0 : float or ndarray, shape (...)
        As for :func:`c_quadratic_at`.

    Returns
    -------
    float or ndarray, shape (...)
        The violation measure, mm; 0: feasible.
    """
    K = K0 - 2.0 * m.a[0] * r * c
    h = r * ops.sqrt(ops.maximum(1.0 - c * c, 0.0))
    u1, u2, miss = u_roots(ops, m, K, h)
    v1 = violation(ops, m, u1, 0.0)
    v2 = violation(ops, m, u2, 0.0)
    return ops.where(v1 <= v2, v1, v2) + miss
