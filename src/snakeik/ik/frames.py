"""World <-> base frame maps for what :func:`snakeik.solve` hands to and gets from a method.

A method works in its robot's base frame; :func:`snakeik.solve` moves the targets,
every option a :class:`~snakeik.ik.spec.MethodSpec` marks with a ``frame``, and the
extras it lists in ``point_extras`` (see :data:`snakeik.ik.spec.FRAMES`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.safety.obstacles import Spheres

__all__ = ["TO_BASE", "obstacles_to_base", "points_to_base", "points_to_world"]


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
    return (np.asarray(points, dtype=np.float64) - base_pose[:3, 3]) @ base_pose[:3, :3]


def points_to_world(points: ArrayLike, base_pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """Base-frame points (..., 3) in the world frame, ``R p + o``, mm (inverse of :func:`points_to_base`)."""
    return np.asarray(points, dtype=np.float64) @ base_pose[:3, :3].T + base_pose[:3, 3]


def obstacles_to_base(obstacles: object, base_pose: NDArray[np.float64]) -> Spheres:
    """World-frame spheres (anything :meth:`Spheres.coerce` takes) in the base frame of ``base_pose``.

    Parameters
    ----------
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Spheres, mm, world frame.
    base_pose : ndarray, shape (4, 4)
        The robot's base pose, mm.

    Returns
    -------
    Spheres
        The same spheres (radii and names kept) with centers in the base frame.
    """
    sp = Spheres.coerce(obstacles, "obstacles")  # type: ignore[arg-type]  # coerce raises a clear TypeError
    return Spheres(points_to_base(sp.centers, base_pose), sp.radii, sp.names)


#: Frame kind of an option (``OptionSpec.frame``) -> its world-to-base map.
TO_BASE: Mapping[str, Callable[..., object]] = {"obstacles": obstacles_to_base, "points": points_to_base}
