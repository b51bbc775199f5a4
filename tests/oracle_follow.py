"""The numpy via-point rule of follow-the-lead (``snakeik.motion.follow.lead`` before the compiled step).

``first_crossing`` with the gap functions of the lead's reachable set, written with numpy on whole arrays:
an independent second formulation of ``cpp/src/follow.cpp``'s ``FollowLead::crossing`` for the tests.
Lengths mm.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from snakeik.motion.curves import point_at

_BISECT_ITERS = 80


def surface_gap(a1: float, a2: float):
    """``hypot(rho - a1, z) - a2`` of points in the lead's base frame: negative inside its reach."""

    def gap(local: NDArray[np.float64]) -> NDArray[np.float64]:
        rho = np.hypot(local[..., 0], local[..., 1])
        return np.hypot(rho - a1, local[..., 2]) - a2

    return gap


def chord_gap(radius_mm: float):
    """``|x| - radius_mm`` of points in the lead's base frame."""

    def gap(local: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.linalg.norm(local, axis=-1) - radius_mm

    return gap


def gap_in_frame(gap, T: NDArray[np.float64]):
    """``gap`` of world points, for a lead whose base frame is the world pose ``T`` (4, 4)."""
    R, o = T[:3, :3], T[:3, 3]
    return lambda p: gap((p - o) @ R)


def first_crossing(path, cum, u_start: float, gap):
    """``(point (3,), arc mm)`` where ``gap`` first goes from < 0 to >= 0 after arc ``u_start``, or None."""
    i0 = int(np.searchsorted(cum, u_start, side="right"))
    pts = np.vstack([point_at(path, u_start)[None], path[i0:]])
    us = np.concatenate([[u_start], cum[i0:]])
    g = gap(pts)
    hits = np.flatnonzero((g[:-1] < 0.0) & (g[1:] >= 0.0))
    if hits.size == 0:
        return None
    j = int(hits[0])
    lo, hi = 0.0, 1.0
    a, b = pts[j], pts[j + 1]
    for _ in range(_BISECT_ITERS):
        mid = 0.5 * (lo + hi)
        if gap((a + mid * (b - a))[None])[0] < 0.0:
            lo = mid
        else:
            hi = mid
    return a + hi * (b - a), float(us[j] + hi * (us[j + 1] - us[j]))
