"""Distance geometry used by collision checks (vectorized, mm)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.model.tolerances import LENGTH_EPS_MM

__all__ = ["capsule_sphere_clearance", "norm_last", "segment_point_distance"]


#: Coordinates (mm) above which squares would overflow float64: distances are then
#: computed on inputs scaled by an exact power of two (results unchanged below it).
_BIG = 2.0**500


def _scale_of(*arrays: NDArray[np.float64]) -> float:
    """1.0, or a power of two that brings every entry of ``arrays`` to at most 2 in magnitude."""
    big = max((float(np.abs(x).max()) if x.size else 0.0) for x in arrays)
    if not big > _BIG:  # also for NaN (the caller's finite checks name it)
        return 1.0
    return math.ldexp(1.0, min(math.ceil(math.log2(big)), 1023))  # entries then <= 2 in magnitude


def _rescaled(value: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    # a distance beyond the float range is inf, quietly (documented)
    with np.errstate(over="ignore"):
        out: NDArray[np.float64] = value * scale
    return out


def norm_last(x: ArrayLike) -> NDArray[np.float64]:
    """Euclidean norm over the last axis without overflow for huge (finite) entries.

    Parameters
    ----------
    x : array_like, shape (..., k)

    Returns
    -------
    ndarray, shape (...)
        Finite for finite ``x`` unless the norm itself exceeds the float range (then ``inf``).
    """
    v = np.asarray(x, float)
    scale = _scale_of(v)
    if scale == 1.0:
        out: NDArray[np.float64] = np.linalg.norm(v, axis=-1)
        return out
    return _rescaled(np.linalg.norm(v / scale, axis=-1), scale)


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
        Scale-safe: finite for any finite input (coordinates up to the float range),
        ``inf`` only where the distance itself exceeds it; no overflow warnings.
    """
    a, b, p = np.asarray(a, float), np.asarray(b, float), np.asarray(p, float)
    scale = _scale_of(a, b, p)
    if scale != 1.0:
        # exact power-of-two scaling; lengths below LENGTH_EPS_MM keep their meaning
        return _rescaled(
            _segment_point_distance(a / scale, b / scale, p / scale, LENGTH_EPS_MM / scale), scale
        )
    return _segment_point_distance(a, b, p, LENGTH_EPS_MM)


def _segment_point_distance(
    a: NDArray[np.float64], b: NDArray[np.float64], p: NDArray[np.float64], eps: float
) -> NDArray[np.float64]:
    ab = b - a
    denom = np.einsum("...i,...i->...", ab, ab)
    long = denom > eps**2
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
        Distance between surfaces, mm; negative means penetration.  Finite for
        finite input (an obstacle at 1e300 mm is 1e300 mm away); ``+-inf`` only
        where the clearance itself exceeds the float range.  No overflow warnings.  Computed in
        the compiled core (``cpp/src/geometry.cpp``), as :func:`segment_point_distance` defines it.
    """
    pts = np.asarray(points, float)
    c = np.ascontiguousarray(centers, dtype=float).reshape(-1, 3)
    r = np.ascontiguousarray(radii, dtype=float).reshape(-1)
    if pts.ndim < 2 or pts.shape[-1] != 3 or pts.shape[-2] < 2:
        raise ValueError(f"points must have shape (..., n + 1 >= 2, 3), got shape {pts.shape}")
    lead, k = pts.shape[:-2], pts.shape[-2]
    rows = np.ascontiguousarray(pts.reshape(-1, k, 3))
    out: NDArray[np.float64] = _core.capsule_sphere_clearance(rows, c, r, float(link_radius))
    return out.reshape(*lead, k - 1, len(r))
