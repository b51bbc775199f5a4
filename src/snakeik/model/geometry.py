"""Distance geometry used by collision checks (vectorized, mm)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.tolerances import LENGTH_EPS_MM

__all__ = ["capsule_sphere_clearance", "segment_point_distance"]


def segment_point_distance(a: ArrayLike, b: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """Distance from points ``p`` to segments ``[a, b]``.

    Parameters
    ----------
    a, b : array_like, shape (..., 3)
        Segment end points, mm.
    p : array_like, shape (..., 3)
        Query points, mm; broadcast against ``a`` and ``b``.

    Returns
    -------
    dist : ndarray, shape (...)
        Distance, mm.  A segment shorter than ``LENGTH_EPS_MM`` counts as its point ``a``.
    """
    a, b, p = np.asarray(a, float), np.asarray(b, float), np.asarray(p, float)
    ab = b - a
    denom = np.einsum("...i,...i->...", ab, ab)
    long = denom > LENGTH_EPS_MM**2
    t = np.einsum("...i,...i->...", p - a, ab) / np.where(long, denom, 1.0)
    t = np.clip(np.where(long, t, 0.0), 0.0, 1.0)
    closest = a + t[..., None] * ab
    dist: NDArray[np.float64] = np.linalg.norm(p - closest, axis=-1)
    return dist


def capsule_sphere_clearance(
    points: ArrayLike, centers: ArrayLike, radii: ArrayLike, link_radius: float = 0.0
) -> NDArray[np.float64]:
    """Signed clearance between each link capsule and each sphere.

    Parameters
    ----------
    points : array_like, shape (..., n + 1, 3)
        Chain points (``fk_joints``), mm; link ``i`` is ``points[i] -> points[i + 1]``.
    centers : array_like, shape (m, 3)
        Sphere centers, mm.
    radii : array_like, shape (m,)
        Sphere radii, mm.
    link_radius : float
        Capsule radius of every link, mm.

    Returns
    -------
    clearance : ndarray, shape (..., n, m)
        Distance between surfaces, mm; negative means penetration.
    """
    pts = np.asarray(points, float)
    c = np.asarray(centers, float)
    r = np.asarray(radii, float)
    a = pts[..., :-1, None, :]
    b = pts[..., 1:, None, :]
    dist = segment_point_distance(a, b, c)
    return dist - r - float(link_radius)
