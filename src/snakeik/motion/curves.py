"""Path utilities for follow-the-lead: polylines, arc length, smooth center-lines.

A path is a polyline ``points (k, 3)`` in mm.  Smooth curves (a lumen's
center-line) are sampled densely into such a polyline by :func:`catmull_rom`;
everything else works on the polyline by arc length.  numpy only.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.bounds import MAX_CURVE_POINTS, MAX_POINTS_PER_SEGMENT
from snakeik.model.geometry import norm_last, segment_point_distance
from snakeik.model.tolerances import LENGTH_EPS_MM
from snakeik.model.validate import as_points, check_int, check_positive

__all__ = ["arc_length", "catmull_rom", "point_at", "polyline_distance", "resample"]


#: Point-segment pairs evaluated at once by :func:`polyline_distance` (bounds its memory).
_TABLE_ENTRIES = 1 << 20


def _polyline(points: ArrayLike, name: str = "points", minimum: int = 2) -> NDArray[np.float64]:
    pts = as_points(points, name)
    if pts.ndim != 2 or pts.shape[0] < minimum:
        raise ValueError(
            f"{name} must have shape (k, 3) with k >= {minimum} (a polyline in mm), got shape {pts.shape}"
        )
    return pts


def arc_length(points: ArrayLike) -> NDArray[np.float64]:
    """Cumulative arc length along a polyline.

    Parameters
    ----------
    points : array_like, shape (k, 3)
        Polyline vertices, mm.

    Returns
    -------
    s : ndarray, shape (k,)
        ``s[0] = 0``, ``s[i]`` the length (mm) from vertex 0 to vertex ``i``.
    """
    pts = _polyline(points, minimum=1)
    seg = norm_last(np.diff(pts, axis=0))
    return np.concatenate([[0.0], np.cumsum(seg)])


def point_at(points: ArrayLike, s: ArrayLike) -> NDArray[np.float64]:
    """Points at arc lengths ``s`` along a polyline (clamped to its ends).

    Parameters
    ----------
    points : array_like, shape (k, 3)
        Polyline vertices, mm.
    s : array_like, shape (...)
        Arc lengths, mm.

    Returns
    -------
    p : ndarray, shape (..., 3)
    """
    pts = _polyline(points)
    cum = arc_length(pts)
    u = np.clip(np.asarray(s, dtype=float), 0.0, cum[-1])
    return np.stack([np.interp(u, cum, pts[:, i]) for i in range(3)], axis=-1)


def resample(points: ArrayLike, spacing: float) -> NDArray[np.float64]:
    """Resample a polyline at (nearly) uniform arc-length spacing.

    Parameters
    ----------
    points : array_like, shape (k, 3)
        Polyline vertices, mm.
    spacing : float
        Wanted spacing, mm (> 0).  The actual spacing is ``length / ceil(length / spacing)``
        so both ends are kept.

    Returns
    -------
    out : ndarray, shape (m, 3)
    """
    pts = _polyline(points)
    spacing = check_positive(spacing, "spacing")
    total = arc_length(pts)[-1]
    count = math.ceil(total / spacing - 1e-9)
    if count > MAX_CURVE_POINTS:
        raise ValueError(
            f"spacing {spacing} mm over a {total:.6g} mm polyline gives {count} points; "
            f"at most {MAX_CURVE_POINTS} (snakeik.model.bounds.MAX_CURVE_POINTS)"
        )
    m = max(int(count), 1)
    return point_at(pts, np.linspace(0.0, total, m + 1))


def catmull_rom(
    control: ArrayLike, points_per_segment: int = 24, *, start_tangent: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Sample a centripetal Catmull-Rom spline through control points.

    The curve passes through every control point and is C1.  Centripetal
    parameterisation (knot spacing ``|P_{i+1} - P_i|^0.5``) avoids cusps and
    self-intersections (Yuksel et al., 2011).

    Parameters
    ----------
    control : array_like, shape (k, 3)
        Control points, mm, k >= 2; consecutive points must differ.
    points_per_segment : int
        Points per span between two control points (>= 1).
    start_tangent : array_like, shape (3,), optional
        Direction of the curve at the first point (e.g. the insertion axis
        ``[1, 0, 0]``).  Default: towards the second point.

    Returns
    -------
    points : ndarray, shape ((k - 1) * points_per_segment + 1, 3)
    """
    P = _polyline(control, "control")
    m = check_int(points_per_segment, "points_per_segment", minimum=1, maximum=MAX_POINTS_PER_SEGMENT)
    total = (P.shape[0] - 1) * m + 1
    if total > MAX_CURVE_POINTS:
        raise ValueError(
            f"points_per_segment {m} with {P.shape[0]} control points gives {total} points; "
            f"at most {MAX_CURVE_POINTS} (snakeik.model.bounds.MAX_CURVE_POINTS)"
        )
    seg = norm_last(np.diff(P, axis=0))
    if (seg <= LENGTH_EPS_MM).any():
        i = int(np.argmax(seg <= LENGTH_EPS_MM))
        raise ValueError(f"control points {i} and {i + 1} coincide; consecutive control points must differ")
    if start_tangent is None:
        first = 2 * P[0] - P[1]
    else:
        t = as_points(start_tangent, "start_tangent")
        if t.shape != (3,) or norm_last(t) <= LENGTH_EPS_MM:
            raise ValueError(f"start_tangent must be a non-zero vector of shape (3,), got {t.tolist()}")
        first = P[0] - seg[0] * t / norm_last(t)
    ext = np.vstack([first, P, 2 * P[-1] - P[-2]])
    out = [P[:1]]
    u = np.linspace(0.0, 1.0, m + 1)[1:]
    for i in range(len(P) - 1):
        p0, p1, p2, p3 = ext[i : i + 4]
        t0 = 0.0
        t1 = t0 + norm_last(p1 - p0) ** 0.5
        t2 = t1 + norm_last(p2 - p1) ** 0.5
        t3 = t2 + norm_last(p3 - p2) ** 0.5
        t = (t1 + u * (t2 - t1))[:, None]
        a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1
        a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2
        a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3
        b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2
        b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3
        out.append((t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2)
    return np.vstack(out)


def polyline_distance(points: ArrayLike, polyline: ArrayLike) -> NDArray[np.float64]:
    """Distance from points to the nearest point of a polyline.

    Parameters
    ----------
    points : array_like, shape (..., 3)
        Query points, mm.
    polyline : array_like, shape (k, 3)
        Polyline vertices, mm (k >= 1; one vertex is a point).

    Returns
    -------
    dist : ndarray, shape (...)
        mm.
    """
    p = as_points(points, "points")
    line = _polyline(polyline, "polyline", minimum=1)
    if line.shape[0] == 1:
        return norm_last(p - line[0])
    a, b = line[:-1], line[1:]
    flat = p.reshape(-1, 1, 3)
    # chunks of points keep the (points x segments) table near _TABLE_ENTRIES (memory bound)
    chunk = max(1, _TABLE_ENTRIES // a.shape[0])
    d = np.concatenate(
        [
            segment_point_distance(a[None], b[None], flat[i : i + chunk]).min(axis=1)
            for i in range(0, len(flat), chunk)
        ]
        or [np.zeros(0)]
    )
    return d.reshape(p.shape[:-1])
