"""Jacobian baselines: transpose, damped least squares (DLS) and DLS via the SVD.

All three follow Buss, "Introduction to inverse kinematics with Jacobian
transpose, pseudoinverse and damped least squares methods" (2004/2009), the
paper's ref. 24.  With the tip error ``e = t - p(q)`` (mm) and the position
Jacobian ``J`` (3, n) (mm/rad), each iteration is ``q <- q + alpha * dq`` with

* transpose (Buss Sec. 4):   ``dq = J^T e``;
* DLS (Buss Sec. 6):         ``dq = J^T (J J^T + lambda^2 I)^-1 e``;
* SVD-DLS (Buss Sec. 7):     ``dq = sum_i sigma_i / (sigma_i^2 + lambda^2) v_i u_i^T e``
  with ``J = sum_i sigma_i u_i v_i^T``: each singular value is damped separately.

In exact arithmetic DLS and SVD-DLS give the same step (Buss Sec. 7); they differ
in how it is computed (a 3x3 solve versus a batched SVD) and so in rounding.

The paper's settings are the defaults: alpha = 1, lambda = 1 (mm), at most 500
iterations, start at q = 0.  With lengths in mm a unit transpose gain is far too
large (J^T e is of order 10^3 rad per mm of error), which is why the paper finds the
transpose method "very unstable"; ``gain="buss"`` picks Buss's step
``alpha = <e, J J^T e> / <J J^T e, J J^T e>`` instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.iterative.driver import Chain, Frames, check_options, cross, dot, iterate
from snakeik.ik.iterative.profile import PAPER_DAMPING_MM, PAPER_GAIN, PAPER_MAX_ITERATIONS
from snakeik.ik.result import IKResult
from snakeik.model.robot import Robot
from snakeik.model.tolerances import ITERATIVE_STALL_TOL_MM, ITERATIVE_TOL_MM, LENGTH_EPS_MM
from snakeik.model.validate import check_positive

__all__ = [
    "MAX_DAMPING_MM",
    "MAX_GAIN",
    "position_jacobian",
    "solve_dls",
    "solve_jacobian_transpose",
    "solve_svd_dls",
]

#: Largest accepted step gain alpha: beyond it ``alpha * J^T e`` can overflow float64.
MAX_GAIN = 1e100
#: Largest accepted damping lambda, mm: ``lambda^2`` must stay a finite float64.
MAX_DAMPING_MM = 1e100


def _check_gain(gain: float) -> float:
    """The gain alpha as a float in (0, MAX_GAIN]; ``ValueError`` naming ``gain`` otherwise."""
    alpha = check_positive(gain, "gain")
    if alpha > MAX_GAIN:
        raise ValueError(f"gain must be at most {MAX_GAIN:g} (the step would overflow), got {gain!r}")
    return alpha


def _check_damping(damping: float, *, allow_zero: bool) -> float:
    """lambda^2 for the damping lambda in mm, at most MAX_DAMPING_MM; ``ValueError`` naming ``damping``."""
    lam = check_positive(damping, "damping", allow_zero=allow_zero)
    if lam > MAX_DAMPING_MM:
        raise ValueError(f"damping must be at most {MAX_DAMPING_MM:g} mm, got {damping!r}")
    return lam * lam


def _svd_dls_dq(J: NDArray[np.float64], e: NDArray[np.float64], lam2: float) -> NDArray[np.float64]:
    """The damped step ``sum_i sigma_i/(sigma_i^2 + lambda^2) v_i u_i^T e`` (n, m) (Buss Sec. 7).

    ``J`` is (n, 3, m) as from :func:`position_jacobian`, ``e`` (3, m); singular values
    with ``sigma^2 + lambda^2 <= LENGTH_EPS_MM`` are dropped (the pseudoinverse for
    ``lambda = 0``).
    """
    Jm = np.transpose(J, (2, 1, 0))  # (m, 3, n)
    U, s, Vt = np.linalg.svd(Jm, full_matrices=False)  # (m,3,k), (m,k), (m,k,n)
    denom = s * s + lam2
    ok = denom > LENGTH_EPS_MM
    gain_i = np.where(ok, s / np.where(ok, denom, 1.0), 0.0)  # sigma_i / (sigma_i^2 + lambda^2)
    ue = np.einsum("mki,km->mi", U, e)  # u_i^T e
    return np.einsum("mi,min->nm", gain_i * ue, Vt)


def position_jacobian(frames: Frames) -> np.ndarray:
    """Tip Jacobian from joint frames: column ``i`` is ``z_i x (tip - o_i)``.

    Parameters
    ----------
    frames : Frames
        Component-major frames, arrays of shape (n + 1, 3, m).

    Returns
    -------
    J : ndarray, shape (n, 3, m)
        Column-major per target (``J[i, :, j]`` is column ``i`` of target ``j``'s
        Jacobian), mm/rad; the same numbers as :func:`snakeik.jacobian`.
    """
    return cross(frames.z[:-1], frames.tip[None] - frames.o[:-1])


def _jacobian_and_error(
    frames: Frames, t: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(J (n, 3, m), e = t - tip (3, m))``: what every Jacobian step starts from (mm/rad, mm)."""
    return position_jacobian(frames), t - frames.tip


def _gain_or_buss(gain: float | str) -> float | None:
    """The validated step gain alpha (> 0), or ``None`` for ``gain="buss"`` (Buss's per-step gain)."""
    if isinstance(gain, str):
        if gain != "buss":
            raise ValueError(f"gain must be a number > 0 or 'buss', got {gain!r}")
        return None
    return _check_gain(gain)


def solve_jacobian_transpose(
    robot: Robot,
    targets: NDArray[np.float64],
    *,
    gain: float | str = PAPER_GAIN,
    max_iterations: int = PAPER_MAX_ITERATIONS,
    tol_mm: float = ITERATIVE_TOL_MM,
    q0: ArrayLike | None = None,
    stall_iterations: int | None = None,
    stall_tol_mm: float = ITERATIVE_STALL_TOL_MM,
    clamp_limits: bool = False,
) -> IKResult:
    """Jacobian-transpose IK, ``q <- q + alpha J^T e`` (Buss Sec. 4).

    Parameters
    ----------
    robot : Robot
    targets : ndarray, shape (N, 3)
        Tip targets in mm (robot base frame).
    gain : float or "buss"
        Step gain alpha in rad/mm^2 (paper: 1; at most ``MAX_GAIN``), or ``"buss"`` for Buss's
        per-iteration optimal ``alpha = <e, J J^T e> / |J J^T e|^2``.
    max_iterations : int
        Steps allowed per target (paper: 500).
    tol_mm : float
        Convergence tolerance on the tip error, mm.
    q0 : None, float or array_like, shape (..., n)
        Start configuration(s), rad (paper: all zeros, the default).
    stall_iterations : int or None
        Stop as ``STALLED`` after this many iterations without the best error
        improving by ``stall_tol_mm`` (default: off, as in the paper).
    stall_tol_mm : float
        See ``stall_iterations``, mm.
    clamp_limits : bool
        Clip iterates to ``robot.limits`` (default: wrap into [-pi, pi) only).
        With ``clamp_limits=False`` a final ``q`` outside ``robot.limits`` (after
        moving angles by whole turns into their ranges where possible) is never a
        success: ``Status.OUTSIDE_LIMITS``, ``success=False``.

    Returns
    -------
    IKResult
        ``extras["time_s"]``: amortized wall time per target, s.

    References
    ----------
    Buss (2004), Sec. 4; the paper's Comparison section and Table 5.
    """
    alpha = _gain_or_buss(gain)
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

    def step(
        chain: Chain, frames: Frames, q: NDArray[np.float64], t: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        J, e = _jacobian_and_error(frames, t)
        dq = dot(J, e)  # J^T e, (n, m)
        if alpha is None:  # Buss's optimal gain
            w = np.einsum("ikm,im->km", J, dq)  # J J^T e
            ww = dot(w, w)
            a = dot(e, w) / np.where(ww > LENGTH_EPS_MM, ww, 1.0)
            return q + a * dq
        return q + alpha * dq

    return iterate(robot, targets, step, opts, method="jacobian-transpose")


def solve_dls(
    robot: Robot,
    targets: NDArray[np.float64],
    *,
    gain: float = PAPER_GAIN,
    damping: float = PAPER_DAMPING_MM,
    max_iterations: int = PAPER_MAX_ITERATIONS,
    tol_mm: float = ITERATIVE_TOL_MM,
    q0: ArrayLike | None = None,
    stall_iterations: int | None = None,
    stall_tol_mm: float = ITERATIVE_STALL_TOL_MM,
    clamp_limits: bool = False,
) -> IKResult:
    """Damped-least-squares IK, ``dq = J^T (J J^T + lambda^2 I)^-1 e`` (Buss Sec. 6).

    Parameters
    ----------
    robot : Robot
    targets : ndarray, shape (N, 3)
        Tip targets in mm (robot base frame).
    gain : float
        Step gain alpha (paper: 1), in (0, ``MAX_GAIN``].
    damping : float
        Damping lambda in mm (paper: 1), in (0, ``MAX_DAMPING_MM``] (``svd-dls``
        accepts 0, the pseudoinverse).  Where ``lambda^2`` is lost in rounding
        against a singular ``J J^T`` (a tiny damping at a singular pose) the step
        is computed through the SVD instead, the same step in exact arithmetic.
    max_iterations, tol_mm, q0, stall_iterations, stall_tol_mm, clamp_limits
        As in :func:`solve_jacobian_transpose`.

    Returns
    -------
    IKResult
        ``extras["time_s"]``: amortized wall time per target, s.

    References
    ----------
    Buss (2004), Sec. 6, Eq. (11); the paper's Comparison section and Table 5.
    """
    alpha = _check_gain(gain)
    lam2 = _check_damping(damping, allow_zero=False)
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
    eye = lam2 * np.eye(3)

    def step(
        chain: Chain, frames: Frames, q: NDArray[np.float64], t: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        J, e = _jacobian_and_error(frames, t)
        A = np.einsum("ikm,ilm->mkl", J, J) + eye  # J J^T + lambda^2 I, (m, 3, 3), SPD
        try:
            f = np.linalg.solve(A, e.T[..., None])[..., 0].T
        except np.linalg.LinAlgError:  # lambda^2 lost in rounding against a singular J J^T
            f = None
        if f is None or not np.isfinite(f).all():
            # The same step computed through the SVD (Buss Sec. 7), defined for every J.
            return q + alpha * _svd_dls_dq(J, e, lam2)
        return q + alpha * dot(J, f)  # J^T f

    return iterate(robot, targets, step, opts, method="dls")


def solve_svd_dls(
    robot: Robot,
    targets: NDArray[np.float64],
    *,
    gain: float = PAPER_GAIN,
    damping: float = PAPER_DAMPING_MM,
    max_iterations: int = PAPER_MAX_ITERATIONS,
    tol_mm: float = ITERATIVE_TOL_MM,
    q0: ArrayLike | None = None,
    stall_iterations: int | None = None,
    stall_tol_mm: float = ITERATIVE_STALL_TOL_MM,
    clamp_limits: bool = False,
) -> IKResult:
    """DLS through the SVD, ``dq = sum_i sigma_i/(sigma_i^2 + lambda^2) v_i u_i^T e`` (Buss Sec. 7).

    Parameters
    ----------
    robot : Robot
    targets : ndarray, shape (N, 3)
        Tip targets in mm (robot base frame).
    gain : float
        Step gain alpha (paper: 1), in (0, ``MAX_GAIN``].
    damping : float
        Damping lambda in mm (paper: 1), at most ``MAX_DAMPING_MM``; 0 gives the pseudoinverse, with
        singular values whose ``sigma^2 + lambda^2 <= LENGTH_EPS_MM`` dropped.
    max_iterations, tol_mm, q0, stall_iterations, stall_tol_mm, clamp_limits
        As in :func:`solve_jacobian_transpose`.

    Returns
    -------
    IKResult
        ``extras["time_s"]``: amortized wall time per target, s.

    References
    ----------
    Buss (2004), Sec. 7, Eq. (13); the paper's Comparison section and Table 5.
    """
    alpha = _check_gain(gain)
    lam2 = _check_damping(damping, allow_zero=True)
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

    def step(
        chain: Chain, frames: Frames, q: NDArray[np.float64], t: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        J, e = _jacobian_and_error(frames, t)
        return q + alpha * _svd_dls_dq(J, e, lam2)

    return iterate(robot, targets, step, opts, method="svd-dls")
