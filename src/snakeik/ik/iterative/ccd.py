"""Cyclic coordinate descent (CCD), the paper's ref. 27 (Wang & Chen 1991).

One iteration is one sweep over the joints from the tip to the base.  At joint
``i`` (axis ``z_i`` through ``o_i``) the tip vector ``u = p - o_i`` and the target
vector ``v = t - o_i`` are projected onto the plane normal to ``z_i``; turning the
joint by the signed angle between the projections,

    dtheta_i = atan2(z_i . (u_p x v_p), u_p . v_p),

is the rotation about that axis that brings the tip closest to the target (the
exact minimiser of ``|p(theta_i) - t|`` over one hinge angle).  The tip then moves
by Rodrigues' rotation about ``z_i``; the frames of the joints nearer the base do
not change, so one forward-kinematics pass per sweep suffices.  A joint whose
projected ``u`` or ``v`` is shorter than ``LENGTH_EPS_MM`` (tip or target on its
axis) is left as it is.

There is no gain or damping; the paper's remaining settings (500 iterations,
start at q = 0) are the defaults.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.iterative.driver import Chain, Frames, check_options, cross, dot, iterate
from snakeik.ik.iterative.profile import PAPER_MAX_ITERATIONS
from snakeik.ik.result import IKResult
from snakeik.model.robot import Robot
from snakeik.model.tolerances import ITERATIVE_STALL_TOL_MM, ITERATIVE_TOL_MM, LENGTH_EPS_MM

__all__ = ["ccd_sweep", "solve_ccd"]


def ccd_sweep(
    chain: Chain, frames: Frames, q: NDArray[np.float64], t: NDArray[np.float64]
) -> NDArray[np.float64]:
    """One CCD sweep, tip joint first, for m targets (component-major, as in :class:`Frames`).

    Parameters
    ----------
    chain : Chain
    frames : Frames
        Frames of ``q``, arrays (n + 1, 3, m).
    q : ndarray, shape (n, m)
        Joint angles, rad.
    t : ndarray, shape (3, m)
        Targets, mm.

    Returns
    -------
    q_new : ndarray, shape (n, m)
    """
    q = q.copy()
    tip = frames.tip.copy()
    for i in range(chain.n - 1, -1, -1):
        z, o = frames.z[i], frames.o[i]
        u = tip - o
        v = t - o
        u_p = u - dot(u, z) * z
        v_p = v - dot(v, z) * z
        sin_part = dot(z, cross(u_p, v_p))
        cos_part = dot(u_p, v_p)
        ok = (dot(u_p, u_p) > LENGTH_EPS_MM**2) & (dot(v_p, v_p) > LENGTH_EPS_MM**2)
        dth = np.where(ok, np.arctan2(sin_part, cos_part), 0.0)
        q[i] += dth
        # Rodrigues: rotate u about z by dth.
        c, s = np.cos(dth), np.sin(dth)
        tip = o + u * c + cross(z, u) * s + z * (dot(z, u) * (1.0 - c))
    return q


def solve_ccd(
    robot: Robot,
    targets: NDArray[np.float64],
    *,
    max_iterations: int = PAPER_MAX_ITERATIONS,
    tol_mm: float = ITERATIVE_TOL_MM,
    q0: ArrayLike | None = None,
    stall_iterations: int | None = None,
    stall_tol_mm: float = ITERATIVE_STALL_TOL_MM,
    clamp_limits: bool = False,
) -> IKResult:
    """Cyclic-coordinate-descent IK (Wang & Chen 1991; the paper's ref. 27).

    Parameters
    ----------
    robot : Robot
    targets : ndarray, shape (N, 3)
        Tip targets in mm (robot base frame).
    max_iterations : int
        Sweeps allowed per target (paper: 500); one iteration visits every joint once.
    tol_mm : float
        Convergence tolerance on the tip error, mm.
    q0 : None, float or array_like, shape (..., n)
        Start configuration(s), rad (paper: all zeros, the default).
    stall_iterations : int or None
        Stop as ``STALLED`` after this many sweeps without the best error improving
        by ``stall_tol_mm`` (default: off, as in the paper).
    stall_tol_mm : float
        See ``stall_iterations``, mm.
    clamp_limits : bool
        Clip each sweep's result to ``robot.limits`` (default: wrap into [-pi, pi)).
        With ``clamp_limits=False`` a final ``q`` outside ``robot.limits`` (after
        moving angles by whole turns into their ranges where possible) is never a
        success: ``Status.OUTSIDE_LIMITS``, ``success=False``.

    Returns
    -------
    IKResult
        ``extras["time_s"]``: amortized wall time per target, s.

    References
    ----------
    L.-C. T. Wang and C. C. Chen, "A combined optimization method for solving the
    inverse kinematics problems of mechanical manipulators", IEEE T-RA 7(4), 1991;
    the paper's Comparison section and Table 5.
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
    return iterate(robot, targets, ccd_sweep, opts, method="ccd")
