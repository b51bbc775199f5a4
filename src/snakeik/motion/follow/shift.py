"""The modules of a follow-the-lead snake: their length, the shift of angles between them, interpolation.

A snake of ``N`` identical modules moves by *module steps*: the stage advances one module
length ``L`` (:func:`module_length`) and every module takes the angles the module ahead had
(:func:`shift_modules`; "the IK solution of the nth module can be assumed by the (n+1)th module
in the subsequent iteration", paper, Introduction).  Between module steps the joints may be
interpolated (:func:`interpolate_states`).  Lengths in mm, angles in rad.

References
----------
Omisore et al. (2017), Introduction; standard DH, Eq. 14.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.angles import wrap_angle
from snakeik.model.kinematics import fk_frames
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import LENGTH_EPS_MM
from snakeik.model.validate import as_joints, check_int

__all__ = ["interpolate_states", "module_length", "shift_modules"]


def module_length(robot: Robot) -> float:
    """Length (mm) of one module when straight, after checking the chain suits follow-the-lead.

    The chain must consist of identical modules of ``links_per_module`` links whose
    zero-angle transform is a pure translation ``Tx(L)`` along X, so a straight snake
    lies along the stage axis.  For the paper's module ``L = 11 + 53.12 = 64.12`` mm.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    float
        ``L``, mm.

    Raises
    ------
    ValueError
        If the modules differ or are not straight along X at zero angles.
    """
    robot = check_robot(robot)
    lpm = robot.links_per_module
    if robot.n % lpm:
        raise ValueError(f"robot has {robot.n} links, not a whole number of {lpm}-link modules")
    cols = np.stack(
        [robot.a, robot.alpha, robot.d, robot.theta_offset, robot.limits[:, 0], robot.limits[:, 1]]
    ).reshape(6, -1, lpm)
    if not np.all(cols == cols[:, :1]):
        raise ValueError(
            "follow-the-lead needs identical modules (same DH columns and limits in every module)"
        )
    T = fk_frames(robot.sub_chain(0, lpm), np.zeros(lpm))[-1]
    if not (
        np.allclose(T[:3, :3], np.eye(3), atol=1e-9)
        and np.allclose(T[1:3, 3], 0.0, atol=1e-9)
        and T[0, 3] > LENGTH_EPS_MM
    ):
        raise ValueError(
            "follow-the-lead needs modules that are straight along +X at zero joint angles "
            f"(module transform at q = 0 must be Tx(L)); got translation {T[:3, 3].round(6).tolist()}"
        )
    return float(T[0, 3])


def shift_modules(q: ArrayLike, shift: int, links_per_module: int = 2) -> NDArray[np.float64]:
    """Shift joint angles ``shift`` modules towards the base (follow-the-lead).

    Module ``k`` takes the angles of module ``k + shift``; the last ``shift``
    modules (the lead) keep their old angles, as the starting guess for the
    lead's next IK.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Joint angles, rad; ``n`` a multiple of ``links_per_module``.
    shift : int
        Modules to shift by (>= 0, at most the module count).
    links_per_module : int

    Returns
    -------
    q_shifted : ndarray, shape (..., n)

    Examples
    --------
    >>> shift_modules([1, 2, 3, 4, 5, 6], 1).tolist()
    [3.0, 4.0, 5.0, 6.0, 5.0, 6.0]
    """
    q = np.asarray(q, dtype=float)
    lpm = check_int(links_per_module, "links_per_module", minimum=1)
    if q.ndim == 0 or q.shape[-1] % lpm:
        raise ValueError(f"q must have shape (..., n) with n a multiple of {lpm}, got shape {q.shape}")
    q = as_joints(q, q.shape[-1], "q")
    k = check_int(shift, "shift", minimum=0)
    if k * lpm > q.shape[-1]:
        raise ValueError(f"shift must be <= the module count {q.shape[-1] // lpm}, got {shift}")
    out = np.array(q, copy=True)
    c = k * lpm
    if c:
        out[..., :-c] = q[..., c:]
    return out


def interpolate_states(q_a: ArrayLike, q_b: ArrayLike, fraction: ArrayLike) -> NDArray[np.float64]:
    """Joint-space interpolation ``q_a + f * wrap(q_b - q_a)`` (shortest way round).

    Parameters
    ----------
    q_a, q_b : array_like, shape (n,)
        Joint angles at two module steps, rad.
    fraction : array_like, shape (m,)
        Fractions in [0, 1].

    Returns
    -------
    q : ndarray, shape (m, n)
    """
    qa, qb = np.asarray(q_a, float), np.asarray(q_b, float)
    f = np.asarray(fraction, float).reshape(-1, 1)
    return np.asarray(qa + f * wrap_angle(qb - qa), dtype=np.float64)
