"""FABRIK (Aristidou & Lasenby 2011, the paper's ref. 28) with hinge joints.

Plain FABRIK moves joint *positions* with ball joints; this robot has one
revolute (hinge) axis per joint, consecutive axes orthogonal, so a position
chain from plain FABRIK is in general not reachable by any joint angles.  This
variant keeps FABRIK's two reaching passes, treats every link as a rigid body
that shares its hinge axis with its neighbour (a hinge axis is fixed in both
bodies: in frame ``i`` the axis ``z_{i-1}`` is ``sin(alpha_i) y_i + cos(alpha_i) z_i``),
and lets a link move only about its hinge:

1. **Forward reaching** (tip to base).  The tip link is put on the target and
   turned by the smallest rotation that points it back at the current position
   of its proximal joint (plain FABRIK), carrying its hinge axis along.  Every
   further link keeps the hinge axis it shares with the link already placed and
   only turns about it, to the angle whose proximal joint lies nearest that
   joint's current position.  Result: desired joint positions ``p'_1 .. p'_n = t``
   and desired hinge axes ``z'_1 .. z'_{n-1}``.
2. **Backward reaching** (base to tip, in joint space).  The base frame is fixed.
   Joint ``i + 1`` turns link ``i + 1`` about ``z_i``; its angle maximises

       a_{i+1} (p'_{i+1} - c) . x_{i+1}(theta)  +  L_{i+2}^2  z_{i+1}(theta) . z'_{i+1}

   (``c = o_i + d_{i+1} z_i``, ``L_{i+2}`` the next link's length), i.e. it places
   the link's far joint AND its hinge axis as close as possible to the forward
   pass's: both terms are affine in ``(cos theta, sin theta)``, so the optimum is
   one ``atan2``.  The axis term is dropped for the last joint (the tip's
   orientation is free) and when ``match_axes=False`` (position-only projection,
   ``theta = atan2(w . y_i, w . x_i)``).  Frame ``i + 1`` then follows from Eq. 14.

Every iterate is a joint vector, and the reported tip is its forward kinematics
(``error_mm = |fk(q) - t|`` exactly).  Matching the axes matters: position-only
projection stalls wherever ``|o_{n-1} - t| = L_n`` but the target lies off the last
hinge's plane (every desired position is then already met); on the paper's
workspace it puts only 56 % of targets within 1 mm (docs/baselines.md).

The paper's remaining settings (500 iterations, start at q = 0) are the defaults.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.iterative.driver import (
    Chain,
    Frames,
    check_flag,
    check_options,
    cross,
    dot,
    iterate,
    next_frame,
    normalize,
)
from snakeik.ik.iterative.profile import PAPER_MAX_ITERATIONS
from snakeik.ik.result import IKResult
from snakeik.model.robot import Robot
from snakeik.model.tolerances import ITERATIVE_STALL_TOL_MM, ITERATIVE_TOL_MM, LENGTH_EPS_MM

__all__ = ["fabrik_hinge_step", "solve_fabrik"]


def _rotate_min(
    v: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Apply to ``v`` the smallest rotation taking unit ``a`` to unit ``b`` (all (3, m)).

    Rodrigues with ``k = a x b`` (``|k| = sin``): ``R v = v c + k x v + k (k.v)(1-c)/s^2``.
    Where ``a`` and ``b`` are (anti)parallel the rotation is left out.
    """
    k = cross(a, b)
    c = dot(a, b)
    s2 = dot(k, k)
    ok = s2 > LENGTH_EPS_MM**2
    f = np.where(ok, (1.0 - c) / np.where(ok, s2, 1.0), 0.0)
    return np.where(ok, v * c + cross(k, v) + k * (dot(k, v) * f), v)


@dataclass(frozen=True)
class _Reach:
    """What the forward reaching pass asks of the backward one (component-major, (3, m) each).

    ``desired[i]`` is the desired position of joint frame ``i`` (mm; keys 1 .. n,
    ``desired[n]`` the target) and ``axes[i]`` the desired hinge axis ``z'_i``
    (keys 1 .. n - 1; none for a one-link chain).
    """

    desired: dict[int, NDArray[np.float64]]
    axes: dict[int, NDArray[np.float64]]


def _forward_reaching(chain: Chain, frames: Frames, t: NDArray[np.float64]) -> _Reach:
    """Hinge-constrained forward reaching: desired joint positions p'_1 .. p'_n = t.

    The tip link (body n) is moved as in plain FABRIK, its hinge axis ``z_{n-1}``
    carried along by the smallest rotation.  Every other body i keeps its hinge
    axis ``z_i`` (shared with body i + 1, already placed) and only turns about it,
    to the angle whose proximal joint lies nearest that joint's current position;
    its own proximal axis is then ``z_{i-1} = sin(alpha_i) y_i + cos(alpha_i) z_i``.
    """
    n = chain.n
    desired = {n: t}
    axes: dict[int, NDArray[np.float64]] = {}
    if n == 1:
        return _Reach(desired, axes)
    # body n: rotate rigidly so that its proximal end points at the old o_{n-1}.
    r_old = frames.o[n - 1] - frames.o[n]
    u_old, length = normalize(r_old)
    u_new, dist = normalize(frames.o[n - 1] - t)
    u_new = np.where(dist > LENGTH_EPS_MM, u_new, u_old)  # joint on the target: keep direction
    desired[n - 1] = t + length * u_new  # plain FABRIK
    hz = _rotate_min(frames.z[n - 1], u_old, u_new)
    axes[n - 1] = hz
    for i in range(n - 1, 1, -1):  # body i spans o_{i-1} .. o_i
        a, d = chain.a[i - 1], chain.d[i - 1]
        ca, sa = chain.ca[i - 1], chain.sa[i - 1]
        # r = o_{i-1} - o_i = -(a x_i + d sa y_i) - d ca z_i with z_i = hz.
        w = frames.o[i - 1] - desired[i]
        w_p = w - dot(w, hz) * hz
        fallback = frames.x[i] - dot(frames.x[i], hz) * hz
        ok = dot(w_p, w_p) > LENGTH_EPS_MM**2
        w_u, _ = normalize(np.where(ok, w_p, -fallback))
        rho = float(np.hypot(a, d * sa))
        cb, sb = (a / rho, d * sa / rho) if rho > LENGTH_EPS_MM else (1.0, 0.0)
        # a x + d sa (hz x x) = rho Rot(hz, beta) x must equal -rho w_u.
        x = -(w_u * cb - cross(hz, w_u) * sb)
        y = cross(hz, x)
        z_prev = sa * y + ca * hz
        desired[i - 1] = desired[i] - a * x - d * z_prev
        hz = axes[i - 1] = z_prev
    return _Reach(desired, axes)


def fabrik_hinge_step(
    chain: Chain, frames: Frames, q: NDArray[np.float64], t: NDArray[np.float64], match_axes: bool = True
) -> tuple[NDArray[np.float64], Frames]:
    """One forward + backward hinge-constrained FABRIK pass for m targets.

    Parameters
    ----------
    chain : Chain
    frames : Frames
        Frames of ``q``, arrays (n + 1, 3, m).
    q : ndarray, shape (n, m)
        Joint angles, rad.
    t : ndarray, shape (3, m)
        Targets, mm.
    match_axes : bool
        Also match the forward pass's hinge axes in the backward pass (default).

    Returns
    -------
    q_new : ndarray, shape (n, m)
    frames_new : Frames
        Frames of ``q_new`` (built by the backward pass).
    """
    n = chain.n
    reach = _forward_reaching(chain, frames, t)
    # backward reaching from the fixed base: solve each hinge angle in turn.
    q = q.copy()
    P, X, Y, Z = (np.empty_like(frames.o) for _ in range(4))
    P[0], X[0], Y[0], Z[0] = frames.o[0], frames.x[0], frames.y[0], frames.z[0]
    for i in range(n):
        o, x, y, z = P[i], X[i], Y[i], Z[i]
        c = o + chain.d[i] * z if chain.d[i] else o
        w = reach.desired[i + 1] - c
        # maximise a (w . x_{i+1}) + mu^2 (z_{i+1} . z'_{i+1}), both affine in (cos, sin)
        wx, wy = chain.a[i] * dot(w, x), chain.a[i] * dot(w, y)
        zt = reach.axes.get(i + 1) if match_axes and i < n - 1 else None
        if zt is not None:
            mu2 = chain.a[i + 1] ** 2 + chain.d[i + 1] ** 2
            wx = wx - mu2 * chain.sa[i] * dot(y, zt)
            wy = wy + mu2 * chain.sa[i] * dot(x, zt)
        ok = np.hypot(wx, wy) > LENGTH_EPS_MM
        th = np.where(ok, np.arctan2(wy, wx), q[i] + chain.offset[i])
        q[i] = th - chain.offset[i]
        P[i + 1], X[i + 1], Y[i + 1], Z[i + 1] = next_frame(chain, i, o, x, y, z, th)
    return q, Frames(P, X, Y, Z)


def solve_fabrik(
    robot: Robot,
    targets: NDArray[np.float64],
    *,
    max_iterations: int = PAPER_MAX_ITERATIONS,
    tol_mm: float = ITERATIVE_TOL_MM,
    q0: ArrayLike | None = None,
    stall_iterations: int | None = None,
    stall_tol_mm: float = ITERATIVE_STALL_TOL_MM,
    clamp_limits: bool = False,
    match_axes: bool = True,
) -> IKResult:
    """FABRIK IK with hinge-constrained reaching passes (see the module docstring).

    Parameters
    ----------
    robot : Robot
    targets : ndarray, shape (N, 3)
        Tip targets in mm (robot base frame).
    max_iterations : int
        Forward + backward passes allowed per target (paper: 500).
    tol_mm : float
        Convergence tolerance on the tip error, mm.
    q0 : None, float or array_like, shape (..., n)
        Start configuration(s), rad (paper: all zeros, the default).
    stall_iterations : int or None
        Stop as ``STALLED`` after this many passes without the best error improving
        by ``stall_tol_mm`` (default: off, as in the paper).
    stall_tol_mm : float
        See ``stall_iterations``, mm.
    clamp_limits : bool
        Clip each pass's angles to ``robot.limits`` (default: wrap into [-pi, pi)).
        With ``clamp_limits=False`` a final ``q`` outside ``robot.limits`` (after
        moving angles by whole turns into their ranges where possible) is never a
        success: ``Status.OUTSIDE_LIMITS``, ``success=False``.
    match_axes : bool
        Backward pass matches the forward pass's hinge axes as well as its joint
        positions (default); ``False`` projects positions only (stalls on this
        robot; kept for comparison).

    Returns
    -------
    IKResult
        ``q`` true joint angles; ``tip = fk(robot, q)``; ``extras["time_s"]``:
        amortized wall time per target, s.

    References
    ----------
    A. Aristidou and J. Lasenby, "FABRIK: A fast, iterative solver for the Inverse
    Kinematics problem", Graphical Models 73(5), 2011, Sec. 3 (Algorithm 1); the
    paper's Comparison section and Table 5.
    """
    opts = check_options(
        robot,
        targets.shape[0],
        q0=q0,
        max_iterations=max_iterations,
        tol_mm=tol_mm,
        stall_iterations=stall_iterations,
        stall_tol_mm=stall_tol_mm,
        clamp_limits=clamp_limits,
    )
    match_axes = check_flag(match_axes, "match_axes")

    def step(
        chain: Chain, frames: Frames, q: NDArray[np.float64], t: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], Frames]:
        return fabrik_hinge_step(chain, frames, q, t, match_axes=match_axes)

    return iterate(robot, targets, step, opts, method="fabrik")
