"""Forward kinematics and the position Jacobian, vectorized over leading axes.

Standard DH (the paper's Eq. 14): ``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.
Joints ``q`` have shape ``(..., n)``; results broadcast over the leading axes.
All lengths in mm, angles in rad.  The arithmetic is the compiled core's (``cpp/src/kinematics.cpp``,
one configuration at a time, the batch a loop over it); this module validates and reshapes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.model.native import core_chain
from snakeik.model.robot import Robot, check_robot
from snakeik.model.validate import as_joints

__all__ = ["fk", "fk_frames", "fk_joints", "jacobian", "link_transforms"]


def link_transforms(robot: Robot, q: ArrayLike) -> NDArray[np.float64]:
    """Per-link DH transforms ``(i-1)T_i`` (Eq. 14).

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles in rad.

    Returns
    -------
    T : ndarray, shape (..., n, 4, 4)
        ``T[..., i, :, :]`` maps link ``i + 1``'s frame to link ``i``'s (mm).
    """
    robot = check_robot(robot)
    q = as_joints(q, robot.n, "q")
    th = q + robot.theta_offset
    ct, st = np.cos(th), np.sin(th)
    ca, sa = np.cos(robot.alpha), np.sin(robot.alpha)
    T = np.zeros((*q.shape, 4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * ca
    T[..., 0, 2] = st * sa
    T[..., 0, 3] = robot.a * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -ct * sa
    T[..., 1, 3] = robot.a * st
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = robot.d
    T[..., 3, 3] = 1.0
    return T


def _rows(robot: Robot, q: ArrayLike) -> tuple[tuple[int, ...], NDArray[np.float64]]:
    """Validated ``q (..., n)`` as the leading shape and contiguous rows ``(N, n)`` for the core."""
    qa = as_joints(q, check_robot(robot).n, "q")
    return qa.shape[:-1], np.ascontiguousarray(qa.reshape(-1, robot.n))


def fk_frames(robot: Robot, q: ArrayLike) -> NDArray[np.float64]:
    """World frames of every joint and the tip.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles in rad.

    Returns
    -------
    frames : ndarray, shape (..., n + 1, 4, 4)
        ``frames[..., 0]`` is the base pose (stage included), ``frames[..., i]`` the
        frame at the tip of link ``i``; ``frames[..., n]`` is the tip.
    """
    lead, rows = _rows(robot, q)
    return _core.fk_frames(core_chain(robot), rows).reshape(*lead, robot.n + 1, 4, 4)


def fk_joints(robot: Robot, q: ArrayLike) -> NDArray[np.float64]:
    """World positions of the base, every joint and the tip, mm.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles in rad.

    Returns
    -------
    points : ndarray, shape (..., n + 1, 3)
        ``points[..., 0]`` is the base point BP, ``points[..., -1]`` the tip.
    """
    lead, rows = _rows(robot, q)
    return _core.fk_points(core_chain(robot), rows).reshape(*lead, robot.n + 1, 3)


def fk(robot: Robot, q: ArrayLike) -> NDArray[np.float64]:
    """Tip position in mm.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles in rad.

    Returns
    -------
    tip : ndarray, shape (..., 3)
        Tip position, mm.

    Examples
    --------
    >>> import snakeik
    >>> snakeik.fk(snakeik.preset("paper-2link"), [0.0, 0.0]).round(3).tolist()
    [64.12, 0.0, 0.0]
    """
    lead, rows = _rows(robot, q)
    return _core.fk_tip(core_chain(robot), rows).reshape(*lead, 3)


def jacobian(robot: Robot, q: ArrayLike) -> NDArray[np.float64]:
    """Analytic position Jacobian of the tip, ``d tip / d q`` (mm/rad).

    Column ``i`` is ``z_{i-1} x (p_tip - o_{i-1})``, with ``z_{i-1}`` the rotation
    axis of joint ``i`` and ``o_{i-1}`` its origin, both in the world frame.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles in rad.

    Returns
    -------
    J : ndarray, shape (..., 3, n)
        mm/rad.
    """
    lead, rows = _rows(robot, q)
    return _core.jacobian(core_chain(robot), rows).reshape(*lead, 3, robot.n)
