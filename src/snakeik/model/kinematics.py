"""Forward kinematics and the position Jacobian, vectorized over leading axes.

Standard DH (the paper's Eq. 14): ``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.
Joints ``q`` have shape ``(..., n)``; results broadcast over the leading axes.
All lengths in mm, angles in rad.
"""

from __future__ import annotations

import math

import numpy as np

from snakeik.model.robot import Robot
from snakeik.model.validate import as_joints

__all__ = ["fk", "fk_frames", "fk_joints", "jacobian", "link_transforms"]


def _check_robot(robot) -> Robot:
    if not isinstance(robot, Robot):
        raise TypeError(
            f"robot must be a snakeik.Robot (e.g. snakeik.preset('paper-4link')), got {type(robot).__name__}"
        )
    return robot


def link_transforms(robot: Robot, q) -> np.ndarray:
    """Per-link DH transforms ``(i-1)T_i`` (Eq. 14).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles in rad.

    Returns
    -------
    T : ndarray, shape (..., n, 4, 4)
    """
    robot = _check_robot(robot)
    q = as_joints(q, robot.n, "q")
    th = q + robot.theta_offset
    ct, st = np.cos(th), np.sin(th)
    ca, sa = np.cos(robot.alpha), np.sin(robot.alpha)
    T = np.zeros(q.shape + (4, 4))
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


def _chain(robot: Robot, q, *, frames: bool):
    """Walk the chain once; rotation columns are kept as (..., 3) arrays.

    Composing ``R @ Rz(th) Rx(alpha)`` column by column costs a few vector
    operations per link, much cheaper than stacks of 4x4 matmuls.

    Returns
    -------
    points : ndarray, shape (..., n + 1, 3)
    rots : ndarray, shape (..., n + 1, 3, 3) or None
    """
    robot = _check_robot(robot)
    q = as_joints(q, robot.n, "q")
    th = q + robot.theta_offset
    ct, st = np.cos(th)[..., None], np.sin(th)[..., None]
    lead = q.shape[:-1]
    B = robot.base_pose
    c0 = np.broadcast_to(B[:3, 0], lead + (3,))
    c1 = np.broadcast_to(B[:3, 1], lead + (3,))
    c2 = np.broadcast_to(B[:3, 2], lead + (3,))
    p = np.broadcast_to(B[:3, 3], lead + (3,))
    points = np.empty(lead + (robot.n + 1, 3))
    points[..., 0, :] = p
    rots = None
    if frames:
        rots = np.empty(lead + (robot.n + 1, 3, 3))
        rots[..., 0, :, :] = B[:3, :3]
    for i in range(robot.n):
        ca, sa = float(np.cos(robot.alpha[i])), float(np.sin(robot.alpha[i]))
        c, s = ct[..., i, :], st[..., i, :]
        x = c * c0 + s * c1  # Rz(th) moves x and y
        y = c * c1 - s * c0
        p = p + robot.a[i] * x + robot.d[i] * c2
        c0, c1, c2 = x, ca * y + sa * c2, ca * c2 - sa * y  # then Rx(alpha)
        points[..., i + 1, :] = p
        if frames:
            rots[..., i + 1, :, 0] = c0
            rots[..., i + 1, :, 1] = c1
            rots[..., i + 1, :, 2] = c2
    return points, rots


def fk_frames(robot: Robot, q) -> np.ndarray:
    """World frames of every joint and the tip.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles in rad.

    Returns
    -------
    frames : ndarray, shape (..., n + 1, 4, 4)
        ``frames[..., 0]`` is the base pose (stage included), ``frames[..., i]`` the
        frame at the tip of link ``i``; ``frames[..., n]`` is the tip.
    """
    points, rots = _chain(robot, q, frames=True)
    out = np.zeros(points.shape[:-1] + (4, 4))
    out[..., :3, :3] = rots
    out[..., :3, 3] = points
    out[..., 3, 3] = 1.0
    return out


def fk_joints(robot: Robot, q) -> np.ndarray:
    """World positions of the base, every joint and the tip, mm.

    Returns
    -------
    points : ndarray, shape (..., n + 1, 3)
        ``points[..., 0]`` is the base point BP, ``points[..., -1]`` the tip.
    """
    return _chain(robot, q, frames=False)[0]


def fk(robot: Robot, q) -> np.ndarray:
    """Tip position in mm.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles in rad.

    Returns
    -------
    tip : ndarray, shape (..., 3)

    Examples
    --------
    >>> import snakeik
    >>> snakeik.fk(snakeik.preset("paper-2link"), [0.0, 0.0]).round(3).tolist()
    [64.12, 0.0, 0.0]
    """
    if (isinstance(q, np.ndarray) and q.ndim == 1) or isinstance(q, (list, tuple)):
        qa = as_joints(q, _check_robot(robot).n, "q")
        if qa.ndim == 1:
            return np.array(_tip_scalar(robot, qa.tolist()))
    return _chain(robot, q, frames=False)[0][..., -1, :].copy()


def _tip_scalar(robot: Robot, q: list) -> tuple:
    """Tip of one configuration with plain floats (same recursion as :func:`_chain`).

    numpy's per-call overhead dominates a single 4-link chain; this path is
    ~10x faster there and is tested equal to the vectorized one.
    """
    if robot._base_is_identity:
        c0, c1, c2, p = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]
    else:
        B = robot.base_pose
        c0, c1, c2, p = B[:3, 0].tolist(), B[:3, 1].tolist(), B[:3, 2].tolist(), B[:3, 3].tolist()
    for (ai, di, ca, sa, off), qi in zip(robot._scalar_rows, q):
        c, s = math.cos(qi + off), math.sin(qi + off)
        x = [c * u + s * v for u, v in zip(c0, c1)]
        y = [c * v - s * u for u, v in zip(c0, c1)]
        p = [pk + ai * xk + di * zk for pk, xk, zk in zip(p, x, c2)]
        c0, c1, c2 = (
            x,
            [ca * yk + sa * zk for yk, zk in zip(y, c2)],
            [ca * zk - sa * yk for yk, zk in zip(y, c2)],
        )
    return tuple(p)


def jacobian(robot: Robot, q) -> np.ndarray:
    """Analytic position Jacobian of the tip, ``d tip / d q`` (mm/rad).

    Column ``i`` is ``z_{i-1} x (p_tip - o_{i-1})``, with ``z_{i-1}`` the rotation
    axis of joint ``i`` and ``o_{i-1}`` its origin, both in the world frame.

    Returns
    -------
    J : ndarray, shape (..., 3, n)
    """
    points, rots = _chain(robot, q, frames=True)
    z = rots[..., :-1, :, 2]  # (..., n, 3) joint axes
    o = points[..., :-1, :]  # (..., n, 3) joint origins
    tip = points[..., -1:, :]  # (..., 1, 3)
    cols = np.cross(z, tip - o)  # (..., n, 3)
    return np.swapaxes(cols, -1, -2)
