"""Joint limits in the numpy exact search (the oracle of ``cpp/src/exact_search.cpp``;
``snakeik.ik.exact.limits`` until 0.3): where a branch meets a limit, and the nearest point inside them.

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
candidates for a robot with binding limits (:func:`limited_theta1`): every piece
of the feasible set inside the limits has its end points and an interior point
among them.

For targets with no solution inside the limits, :func:`nearest_in_limits` looks
for the nearest reachable point inside the box: a grid over the joint box plus
the given starts, then ``LM_STEPS`` projected Levenberg-Marquardt steps from the
best few (fixed work; the result is the nearest point *found*, an upper bound on
the true distance).

All arrays of targets are in the base frame (robot at its origin), mm; theta1
values are DH angles (offset included), rad, unless a docstring says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import oracle_batch as xo
from numpy.typing import NDArray

from snakeik.ik.exact import batch as xb
from snakeik.ik.exact import branch as br
from snakeik.ik.exact.model import FULL_TURN_SLACK_RAD, ExactModel
from snakeik.ik.redundancy import fit_into_limits
from snakeik.model.angles import TWO_PI, wrap_angle
from snakeik.model.kinematics import jacobian
from snakeik.model.robot import Robot

__all__ = ["NearestInLimits", "crossing_theta1", "limited_theta1", "nearest_in_limits", "theta2_crossings"]

Array = NDArray[np.float64]

#: Bisection steps for a theta2-limit crossing (bracket ~0.1 rad -> ~1e-10 rad).
THETA2_BISECTIONS = 30
#: Crossings kept per branch and theta2 limit.
THETA2_CROSSINGS = 4
#: Grid values per bounded joint for the nearest point inside the limits (4 and 2 links).
GRID_4, GRID_2 = 6, 17
#: Starts refined by projected Levenberg-Marquardt, and its number of steps.
LM_STARTS = 6
LM_STEPS = 30
#: Targets per chunk of :func:`nearest_in_limits` (bounds the (targets x grid) distance table).
_NEAREST_CHUNK = 256
#: Slack (as a cosine) for a root c of eq. 7 or a ratio of the theta3 equation just outside [-1, 1].
_COS_SLACK = 1e-12
#: |theta2 - limit| below which a sign change along theta1 is a crossing (a wrap of theta2 is not), rad.
_THETA2_NEAR_RAD = 0.5 * math.pi
#: Levenberg-Marquardt damping: start, factor after an accepted / rejected step, bounds.
_LM_DAMPING_START, _LM_ACCEPT, _LM_REJECT = 1e-3, 0.3, 10.0
_LM_DAMPING_MIN, _LM_DAMPING_MAX = 1e-12, 1e8
#: Added to the diagonal of the damped normal matrix (keeps it invertible).
_LM_DIAG_FLOOR = 1e-9


def _dh_limits(m: ExactModel, k: int) -> tuple[float, ...]:
    """DH values of joint k's two limits (offset added), or () when its range is a full turn or more."""
    lo, hi = m.limits[k]
    if hi - lo >= TWO_PI - FULL_TURN_SLACK_RAD:
        return ()
    return (lo + m.offset[k], hi + m.offset[k])


# ----------------------------------------------------------------------------- closed-form crossings
@dataclass(frozen=True)
class _Polar:
    """Targets ``(N,)`` in the polar terms of eqs. 6-7."""

    #: hypot(x, y), mm
    r: Array
    #: atan2(y, x), rad
    phi: Array
    #: K0 = |p|^2 + a1^2 - a2^2 - a4^2 + a3^2, mm^2
    K0: Array


def _polar(m: ExactModel, x: Array, y: Array, z: Array) -> _Polar:
    return _Polar(r=np.hypot(x, y), phi=np.arctan2(y, x), K0=br.k0(m, x * x + y * y + z * z))


def _theta4_limit_theta1(m: ExactModel, pol: _Polar) -> list[Array]:
    """theta1 columns (N,) where theta4 of some branch is at a limit: f(u; c) = 0 with u fixed (eq. 7)."""
    a3, a4 = m.a[2], m.a[3]
    cols = []
    for t4 in _dh_limits(m, 3):
        for c in xb.quad_roots_in(*br.c_quadratic_at(m, pol.r, pol.K0, a3 + a4 * math.cos(t4))):
            c = np.where(np.abs(c) <= 1.0 + _COS_SLACK, np.clip(c, -1.0, 1.0), np.nan)
            psi = np.arccos(c)
            cols += [pol.phi + psi, pol.phi - psi]
    return cols


def _theta3_limit_theta1(m: ExactModel, pol: _Polar) -> list[Array]:
    """theta1 columns (N,) where theta3 of some branch is at a limit (linear in cos psi, sin psi)."""
    a1, a2, a3 = m.a[0], m.a[1], m.a[2]
    e1, e2 = m.eps[0], m.eps[1]
    cols = []
    for t3 in _dh_limits(m, 2):
        s3, c3 = math.sin(t3), math.cos(t3)
        al = -2.0 * a1 * pol.r * s3
        be = -2.0 * e1 * e2 * pol.r * (a3 + a2 * c3)
        ga = -pol.K0 * s3
        R = np.hypot(al, be)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = ga / R
        ok = np.abs(ratio) <= 1.0 + _COS_SLACK
        w = np.arccos(np.clip(np.where(ok, ratio, np.nan), -1.0, 1.0))
        d = np.arctan2(be, al)
        cols += [pol.phi + d + w, pol.phi + d - w]
    return cols


def crossing_theta1(m: ExactModel, x: Array, y: Array, z: Array) -> Array:
    """Closed-form theta1 at which joint 1, 3 or 4 of some branch is at a limit.

    Parameters
    ----------
    m : ExactModel
        A 4-link model.
    x, y, z : ndarray, shape (N,)
        Targets, mm, base frame.

    Returns
    -------
    theta1 : ndarray, shape (N, C)
        DH angles, rad; NaN where a crossing does not exist.  ``C`` depends only on
        which joints have binding limits (0 when none has).
    """
    pol = _polar(m, x, y, z)
    cols = [np.full_like(x, t) for t in _dh_limits(m, 0)]
    cols += _theta4_limit_theta1(m, pol)
    cols += _theta3_limit_theta1(m, pol)
    if not cols:
        return np.empty((*x.shape, 0))
    return np.stack(cols, axis=-1)


# ----------------------------------------------------------------------------- theta2 crossings
@dataclass(frozen=True)
class _Theta2Brackets:
    """Up to ``THETA2_CROSSINGS`` brackets per branch of a sign change of ``theta2 - limit``, (N, C, 4)."""

    #: ends of each bracket, DH theta1, rad
    lo: Array
    hi: Array
    #: the ``lo`` end is inside the limit
    lo_inside: NDArray[np.bool_]
    #: the bracket exists
    found: NDArray[np.bool_]
    #: the u-ordered branch of each bracket (0..3)
    branch: NDArray[np.intp]


def _theta2_brackets(
    m: ExactModel,
    t1: Array,
    xyz: tuple[Array, Array, Array],
    t3_ref: Array,
    limit: float,
    side: float,
    tol_mm: float,
) -> _Theta2Brackets:
    """Brackets along the sorted, closed circle of candidates ``t1 (N, S + 1)`` for one theta2 limit.

    ``side`` is +1 for the lower limit (inside where ``theta2 - limit >= 0``), -1 for the upper one.
    """
    x, y, z = xyz
    th, viol = xo.branches4_sorted(m, t1, x[:, None], y[:, None], z[:, None], t3_ref[:, None])
    gap = wrap_angle(th[..., 1] - limit)
    ok = viol <= tol_mm
    near = np.abs(gap) < _THETA2_NEAR_RAD
    inside = side * gap >= 0.0
    bracket = (
        ok[:, :-1] & ok[:, 1:] & near[:, :-1] & near[:, 1:] & (inside[:, :-1] != inside[:, 1:])
    )  # (N, S, 4)
    # up to THETA2_CROSSINGS brackets per branch, all branches bisected together
    order = np.argsort(~bracket, axis=1, kind="stable")[:, :THETA2_CROSSINGS, :]  # (N, C, 4)
    rows = np.arange(t1.shape[0])[:, None, None]
    branch = np.broadcast_to(np.arange(4), order.shape)
    return _Theta2Brackets(
        lo=t1[rows, order],
        hi=t1[rows, order + 1],
        lo_inside=inside[rows, order, branch],
        found=np.take_along_axis(bracket, order, axis=1),
        branch=branch,
    )


def _bisect_theta2(
    m: ExactModel, b: _Theta2Brackets, xyz: tuple[Array, Array, Array], limit: float, side: float
) -> Array:
    """``THETA2_BISECTIONS`` bisection steps per bracket: the end inside the limit, NaN = none, (N, C, 4)."""
    x, y, z = (v[:, None, None] for v in xyz)
    lo, hi = b.lo, b.hi
    for _ in range(THETA2_BISECTIONS):
        mid = 0.5 * (lo + hi)
        gap = wrap_angle(xo.theta2_sorted(m, mid, x, y, z, b.branch) - limit)
        same = (side * gap >= 0.0) == b.lo_inside
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    return np.where(b.found, np.where(b.lo_inside, lo, hi), np.nan)


def theta2_crossings(
    m: ExactModel, t1: Array, x: Array, y: Array, z: Array, t3_ref: Array, tol_mm: float
) -> Array:
    """Theta1 next to where theta2 of a branch is at a limit.

    A bracket is a consecutive pair of the sorted candidates at which the same
    u-ordered branch exists (violation <= ``tol_mm``) and ``theta2 - limit`` changes
    sign (both within pi/2 of the limit, so a wrap of theta2 is no crossing).  Each
    bracket gets ``THETA2_BISECTIONS`` bisection steps; the end inside the limit is
    returned.

    Parameters
    ----------
    m : ExactModel
        A 4-link model.
    t1 : ndarray, shape (N, S)
        Candidate theta1 values (DH, rad), one turn per row.
    x, y, z : ndarray, shape (N,)
        Targets, mm, base frame.
    t3_ref : ndarray, shape (N,)
        The theta3 (DH, rad) used where theta3 is free (u = 0).
    tol_mm : float
        Largest violation of eq. 4 (mm) at which a branch exists.

    Returns
    -------
    theta1 : ndarray, shape (N, C)
        DH angles, rad; NaN where there is no crossing.  ``C = 0`` when theta2 has no
        binding limit.
    """
    limits = _dh_limits(m, 1)
    N = x.size
    if not limits or N == 0:
        return np.empty((N, 0))
    t1 = np.sort(t1, axis=1)
    t1 = np.concatenate([t1, t1[:, :1] + TWO_PI], axis=1)  # close the circle
    xyz = (x, y, z)
    out = []
    for side, limit in zip((1.0, -1.0), limits, strict=True):
        brackets = _theta2_brackets(m, t1, xyz, t3_ref, limit, side, tol_mm)
        out.append(_bisect_theta2(m, brackets, xyz, limit, side).reshape(N, -1))
    return np.concatenate(out, axis=1)


def limited_theta1(
    m: ExactModel, x: Array, y: Array, z: Array, base: Array, t3_ref: Array, tol_mm: float
) -> Array:
    """Theta1 candidates for binding limits: ``base``, the limit crossings and the midpoints between them.

    Parameters
    ----------
    m : ExactModel
        A 4-link model with binding limits.
    x, y, z : ndarray, shape (N,)
        Targets, mm, base frame.
    base : ndarray, shape (N, B)
        Candidates without the limits (DH theta1, rad); NaN entries of the crossings
        are replaced by the first column.
    t3_ref : ndarray, shape (N,)
        The theta3 (DH, rad) used where theta3 is free (u = 0).
    tol_mm : float
        Largest violation of eq. 4 (mm) at which a branch exists.

    Returns
    -------
    theta1 : ndarray, shape (N, K)
        DH angles, rad, over one turn starting at ``base[:, 0]``: the sorted
        candidates, then the midpoint after each of them.
    """
    t = np.concatenate([base, crossing_theta1(m, x, y, z)], axis=1)
    t = np.where(np.isfinite(t), t, base[:, :1])
    phi0 = base[:, :1]
    t = phi0 + np.mod(t - phi0, TWO_PI)  # one turn starting at base[:, 0]
    c2 = theta2_crossings(m, t, x, y, z, t3_ref, tol_mm)
    t = np.concatenate([t, np.where(np.isfinite(c2), phi0 + np.mod(c2 - phi0, TWO_PI), phi0)], axis=1)
    t = np.sort(t, axis=1)
    nxt = np.concatenate([t[:, 1:], t[:, :1] + TWO_PI], axis=1)
    return np.concatenate([t, 0.5 * (t + nxt)], axis=1)


# ------------------------------------------------------------------------- nearest point inside the limits
@dataclass(frozen=True)
class NearestInLimits:
    """The nearest reachable point found inside the joint limits, per target."""

    #: shape (N, n), joint angles inside the limits, rad
    q: Array
    #: shape (N,), tip distance of ``q`` to the target, mm
    error_mm: Array


def _bounded(m: ExactModel) -> NDArray[np.bool_]:
    """Joints (n,) whose range is narrower than a full turn."""
    lim = m.limits
    return np.asarray((lim[:, 1] - lim[:, 0]) < TWO_PI - FULL_TURN_SLACK_RAD)


def _grid(m: ExactModel) -> Array:
    """Joint-space grid (G, n), rad, over the box (bounded joints: end points included; others: one turn)."""
    g = GRID_4 if m.n == 4 else GRID_2
    axes = []
    for (lo, hi), bounded in zip(m.limits, _bounded(m), strict=True):
        if bounded:
            axes.append(np.linspace(lo, hi, g))
        else:
            axes.append(-math.pi + TWO_PI * np.arange(g) / g)
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, m.n)


def nearest_in_limits(m: ExactModel, robot: Robot, targets: Array, starts: Array) -> NearestInLimits:
    """Nearest reachable point found inside the joint limits.

    Parameters
    ----------
    m : ExactModel
        The model of ``robot``.
    robot : Robot
        The robot at its origin (its Jacobian steers the refinement).
    targets : ndarray, shape (N, 3)
        Targets, mm, base frame (robot at its origin).
    starts : ndarray, shape (N, S, n)
        Extra start configurations (joint angles, rad; clipped into the limits here).

    Returns
    -------
    NearestInLimits
        ``q (N, n)`` inside the limits, rad, and its tip distance ``error_mm (N,)``.
    """
    N, n = targets.shape[0], m.n
    bounded = _bounded(m)
    box_lo = np.where(bounded, m.limits[:, 0], -np.inf)
    box_hi = np.where(bounded, m.limits[:, 1], np.inf)
    grid = _grid(m)
    grid_tip = xb.fk_theta(m, grid + np.asarray(m.offset))  # (G, 3)
    q_out = np.empty((N, n))
    d_out = np.empty(N)
    for start in range(0, N, _NEAREST_CHUNK):
        sl = slice(start, min(N, start + _NEAREST_CHUNK))
        p = targets[sl]
        k = p.shape[0]
        dist = np.linalg.norm(grid_tip[None] - p[:, None], axis=-1)  # (k, G)
        best = np.argsort(dist, axis=1)[:, :LM_STARTS]
        q0 = np.concatenate([grid[best], np.clip(starts[sl], box_lo, box_hi)], axis=1)  # (k, S', n)
        S = q0.shape[1]
        fit = _projected_lm(m, robot, q0.reshape(-1, n), np.repeat(p, S, axis=0), box_lo, box_hi)
        err = fit.error_mm.reshape(k, S)
        j = np.argmin(err, axis=1)
        q_out[sl] = fit.q.reshape(k, S, n)[np.arange(k), j]
        d_out[sl] = err[np.arange(k), j]
    return NearestInLimits(q=fit_into_limits(q_out, m.limits), error_mm=d_out)


@dataclass(frozen=True)
class _LMFit:
    #: shape (M, n), rad
    q: Array
    #: shape (M,), mm
    error_mm: Array


def _projected_lm(m: ExactModel, robot: Robot, q: Array, p: Array, lo: Array, hi: Array) -> _LMFit:
    """``LM_STEPS`` projected Levenberg-Marquardt steps on |fk(q) - p|^2 in the box [lo, hi], q (M, n)."""
    off = np.asarray(m.offset)
    eye = np.eye(q.shape[1])
    r = xb.fk_theta(m, q + off) - p
    f = np.einsum("mi,mi->m", r, r)
    lam = np.full(q.shape[0], _LM_DAMPING_START)
    for _ in range(LM_STEPS):
        J = jacobian(robot, q)  # (M, 3, n)
        g = np.einsum("mki,mk->mi", J, r)
        active = ((q <= lo) & (g > 0.0)) | ((q >= hi) & (g < 0.0))  # pushing against the box: frozen
        Jf = J * ~active[:, None, :]
        A = np.einsum("mki,mkj->mij", Jf, Jf)
        diag = np.einsum("mii->mi", A)
        A = A + (lam[:, None] * (diag + _LM_DIAG_FLOOR) + active)[:, :, None] * eye
        step = -np.linalg.solve(A, (g * ~active)[..., None])[..., 0]
        qn = np.clip(q + step, lo, hi)
        rn = xb.fk_theta(m, qn + off) - p
        fn = np.einsum("mi,mi->m", rn, rn)
        accept = fn < f
        q = np.where(accept[:, None], qn, q)
        r = np.where(accept[:, None], rn, r)
        f = np.where(accept, fn, f)
        lam = np.where(
            accept,
            np.maximum(lam * _LM_ACCEPT, _LM_DAMPING_MIN),
            np.minimum(lam * _LM_REJECT, _LM_DAMPING_MAX),
        )
    return _LMFit(q=q, error_mm=np.sqrt(f))
