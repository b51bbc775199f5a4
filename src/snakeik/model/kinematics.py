"""Forward kinematics and the position Jacobian, vectorized over leading axes.

Standard DH (the paper's Eq. 14): ``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.
Joints ``q`` have shape ``(..., n)``; results broadcast over the leading axes.
All lengths in mm, angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.robot import Robot
from snakeik.model.validate import as_joints

__all__ = ["fk", "fk_frames", "fk_joints", "jacobian", "link_transforms"]


def _check_robot(robot: object) -> Robot:
    if not isinstance(robot, Robot):
        raise TypeError(
            f"robot must be a snakeik.Robot (e.g. snakeik.preset('paper-4link')), got {type(robot).__name__}"
        )
    return robot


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
    robot = _check_robot(robot)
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


@dataclass(frozen=True)
class _Chain:
    """Points and rotations of every frame of a chain walk."""

    points: NDArray[np.float64]  # (..., n + 1, 3), mm
    rotations: NDArray[np.float64]  # (..., n + 1, 3, 3)


def _walk(robot: Robot, q: ArrayLike, rots: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """Walk the chain once; rotation columns are kept as (..., 3) arrays.

    Composing ``R @ Rz(th) Rx(alpha)`` column by column costs a few vector
    operations per link, much cheaper than stacks of 4x4 matmuls.  Returns the
    points ``(..., n + 1, 3)``; fills ``rots (..., n + 1, 3, 3)`` when given.
    """
    qa = as_joints(q, robot.n, "q")
    th = qa + robot.theta_offset
    ct, st = np.cos(th)[..., None], np.sin(th)[..., None]
    lead = qa.shape[:-1]
    B = robot.base_pose
    c0 = np.broadcast_to(B[:3, 0], (*lead, 3))
    c1 = np.broadcast_to(B[:3, 1], (*lead, 3))
    c2 = np.broadcast_to(B[:3, 2], (*lead, 3))
    p = np.broadcast_to(B[:3, 3], (*lead, 3))
    points = np.empty((*lead, robot.n + 1, 3))
    points[..., 0, :] = p
    if rots is not None:
        rots[..., 0, :, :] = B[:3, :3]
    for i in range(robot.n):
        ca, sa = float(np.cos(robot.alpha[i])), float(np.sin(robot.alpha[i]))
        c, s = ct[..., i, :], st[..., i, :]
        x = c * c0 + s * c1  # Rz(th) moves x and y
        y = c * c1 - s * c0
        p = p + robot.a[i] * x + robot.d[i] * c2
        c0, c1, c2 = x, ca * y + sa * c2, ca * c2 - sa * y  # then Rx(alpha)
        points[..., i + 1, :] = p
        if rots is not None:
            rots[..., i + 1, :, 0] = c0
            rots[..., i + 1, :, 1] = c1
            rots[..., i + 1, :, 2] = c2
    return points


def _chain_points(robot: Robot, q: ArrayLike) -> NDArray[np.float64]:
    robot = _check_robot(robot)
    return _walk(robot, q, None)


def _chain_frames(robot: Robot, q: ArrayLike) -> _Chain:
    robot = _check_robot(robot)
    qa = as_joints(q, robot.n, "q")
    rots = np.empty((*qa.shape[:-1], robot.n + 1, 3, 3))
    return _Chain(points=_walk(robot, qa, rots), rotations=rots)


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
    chain = _chain_frames(robot, q)
    out = np.zeros((*chain.points.shape[:-1], 4, 4))
    out[..., :3, :3] = chain.rotations
    out[..., :3, 3] = chain.points
    out[..., 3, 3] = 1.0
    return out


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
    return _chain_points(robot, q)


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
    if (isinstance(q, np.ndarray) and q.ndim == 1) or isinstance(q, (list, tuple)):
        qa = as_joints(q, _check_robot(robot).n, "q")
        if qa.ndim == 1:
            return np.array(_tip_scalar(robot, qa.tolist()))
    return _chain_points(robot, q)[..., -1, :].copy()


def _tip_scalar(robot: Robot, q: list[float]) -> tuple[float, ...]:
    """Tip of one configuration with plain floats (same recursion as :func:`_chain`).

    numpy's per-call overhead dominates a single 4-link chain; this path is
    ~10x faster there and is tested equal to the vectorized one.
    """
    if robot._base_is_identity:
        x0, x1, x2, y0, y1, y2, z0, z1, z2 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        p0 = p1 = p2 = 0.0
    else:
        B = robot.base_pose.tolist()
        x0, x1, x2 = B[0][0], B[1][0], B[2][0]
        y0, y1, y2 = B[0][1], B[1][1], B[2][1]
        z0, z1, z2 = B[0][2], B[1][2], B[2][2]
        p0, p1, p2 = B[0][3], B[1][3], B[2][3]
    # frame columns x, y, z and origin p as plain floats, component by component
    for (ai, di, ca, sa, off), qi in zip(robot._scalar_rows, q, strict=True):
        c, s = math.cos(qi + off), math.sin(qi + off)
        u0, u1, u2 = c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2  # Rz(th) moves x and y
        v0, v1, v2 = c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2
        p0, p1, p2 = p0 + ai * u0 + di * z0, p1 + ai * u1 + di * z1, p2 + ai * u2 + di * z2
        x0, x1, x2 = u0, u1, u2
        y0, y1, y2, z0, z1, z2 = (  # then Rx(alpha)
            ca * v0 + sa * z0,
            ca * v1 + sa * z1,
            ca * v2 + sa * z2,
            ca * z0 - sa * v0,
            ca * z1 - sa * v1,
            ca * z2 - sa * v2,
        )
    return (p0, p1, p2)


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
    chain = _chain_frames(robot, q)
    points = chain.points
    z = chain.rotations[..., :-1, :, 2]  # (..., n, 3) joint axes
    o = points[..., :-1, :]  # (..., n, 3) joint origins
    tip = points[..., -1:, :]  # (..., 1, 3)
    cols = np.cross(z, tip - o)  # (..., n, 3)
    return np.swapaxes(cols, -1, -2)
