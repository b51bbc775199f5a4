"""World <-> base frame maps for what :func:`snakeik.solve` hands to and gets from a method.

A method works in its robot's base frame; :func:`snakeik.solve` moves the targets,
every option a :class:`~snakeik.ik.spec.MethodSpec` marks with a ``frame``, and the
extras it lists in ``point_extras`` (see :data:`snakeik.ik.spec.FRAMES`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.result import safe_norm
from snakeik.model.robot import Robot
from snakeik.safety.obstacles import Obstacles, Spheres

__all__ = [
    "FAR_TARGET_FACTOR",
    "TO_BASE",
    "obstacles_to_base",
    "points_to_base",
    "points_to_world",
    "pull_in_far_targets",
]

#: A target farther than ``FAR_TARGET_FACTOR`` times the robot's size (the sum of
#: its ``|a|`` and ``|d|`` plus its base offset, at least 1 mm) is solved for the
#: point on the same ray at that distance instead (``paper`` and the iterative
#: methods): far beyond reach only the direction matters, and ``|t - p|^2`` of a
#: target near 1e308 mm would overflow.  The result's ``error_mm`` is still measured
#: to the real target (:func:`snakeik.ik.result.safe_norm`), so such a target is
#: never a success.  Targets inside the bound are passed on unchanged (the same array).
FAR_TARGET_FACTOR = 1e6


def pull_in_far_targets(robot: Robot, targets: NDArray[np.float64]) -> NDArray[np.float64]:
    """``targets`` (N, 3) mm with each one beyond :data:`FAR_TARGET_FACTOR` x the robot's size
    moved along its ray to that distance; ``targets`` itself where none is (the usual case)."""
    size = float(np.sum(np.abs(robot.a)) + np.sum(np.abs(robot.d)) + np.linalg.norm(robot.base_pose[:3, 3]))
    far = FAR_TARGET_FACTOR * max(size, 1.0)
    big = np.abs(targets).max(axis=-1) > far / 2.0  # cheap pre-filter, no squares of huge numbers
    if not big.any():
        return targets
    idx = np.flatnonzero(big)
    idx = idx[safe_norm(targets[idx]) > far]
    if not idx.size:
        return targets
    tb = targets[idx]
    unit = tb / np.abs(tb).max(axis=-1, keepdims=True)  # largest component +-1: no overflow
    out = targets.copy()
    out[idx] = far * (unit / np.linalg.norm(unit, axis=-1, keepdims=True))
    return out


def _rotate(p: NDArray[np.float64], rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """``p @ rot.T`` written out per component, so each row's result does not depend on the
    batch size (a matrix product may take another BLAS path for 1 row than for many, which
    differs in the last bit; a diverging iterative method amplifies that, issue #18)."""
    x, y, z = p[..., 0:1], p[..., 1:2], p[..., 2:3]
    return x * rot[:, 0] + y * rot[:, 1] + z * rot[:, 2]


def points_to_base(points: ArrayLike, base_pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """World-frame points in the base frame of ``base_pose``.

    Parameters
    ----------
    points : array_like, shape (..., 3)
        Points, mm, world frame.
    base_pose : ndarray, shape (4, 4)
        The robot's base pose (world <- base), mm.

    Returns
    -------
    ndarray, shape (..., 3)
        ``R^T (p - o)``, mm.
    """
    return _rotate(np.asarray(points, dtype=np.float64) - base_pose[:3, 3], base_pose[:3, :3].T)


def points_to_world(points: ArrayLike, base_pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """Base-frame points (..., 3) in the world frame, ``R p + o``, mm (inverse of :func:`points_to_base`)."""
    return _rotate(np.asarray(points, dtype=np.float64), base_pose[:3, :3]) + base_pose[:3, 3]


def obstacles_to_base(obstacles: object, base_pose: NDArray[np.float64]) -> Spheres | Obstacles:
    """World-frame obstacles (spheres, or spheres and meshes) in the base frame of ``base_pose``.

    Parameters
    ----------
    obstacles : Spheres, Obstacles, MeshObstacle, a scene, or (centers (m, 3), radii (m,))
        Obstacles, mm, world frame.
    base_pose : ndarray, shape (4, 4)
        The robot's base pose, mm.

    Returns
    -------
    Spheres or Obstacles
        The same spheres (radii and names kept) with centers in the base frame; with meshes, an
        :class:`~snakeik.safety.obstacles.Obstacles` holding the same meshes and, as its
        ``mesh_frame``, the base pose (points in the base frame are moved into the meshes' frame at
        query time: no mesh is rebuilt).
    """
    obs = Obstacles.coerce(obstacles, "obstacles")
    sp = obs.spheres
    spheres = Spheres(points_to_base(sp.centers, base_pose), sp.radii, sp.names)
    if not obs.meshes:
        return spheres
    # the meshes stay where they are; the points given to them will be in the base frame
    return Obstacles(spheres, obs.meshes, mesh_frame_from_base(obs, base_pose))


def mesh_frame_from_base(obstacles: Obstacles, base_pose: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The pose of a base frame (``base_pose`` in the obstacles' points' frame) in their meshes' frame.

    Parameters
    ----------
    obstacles : Obstacles
        With ``mesh_frame`` F (None: the identity).
    base_pose : ndarray, shape (4, 4)
        The base frame's pose, mm.

    Returns
    -------
    ndarray, shape (4, 4), or None
        ``F @ base_pose``; None when that is the identity.
    """
    pose = np.asarray(base_pose, dtype=np.float64)
    frame = pose if obstacles.mesh_frame is None else obstacles.mesh_frame @ pose
    return None if np.array_equal(frame, np.eye(4)) else frame


#: Frame kind of an option (``OptionSpec.frame``) -> its world-to-base map.
TO_BASE: Mapping[str, Callable[..., object]] = {"obstacles": obstacles_to_base, "points": points_to_base}
