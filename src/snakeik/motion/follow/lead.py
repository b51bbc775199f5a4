"""The lead module of follow-the-lead: its reachable surface, its next via-point and its IK.

A 1-module lead of the paper's kind (2 links ``Rz(q1) Tx(a1) Rx(+-pi/2)``,
``Rz(q2) Tx(a2) ...``, ``d = 0``) reaches, from a given base frame, the surface of
revolution about its base z axis of the circle of radius ``a2`` centred at
``rho = a1``; a longer lead reaches a volume, and its next via-point is taken on a
sphere about its base (:func:`chord_gap`).  The next via-point is where the path
first leaves the reachable set (:func:`first_crossing`), and the lead's IK is the
exact solver in the lead's base frame (:func:`solve_lead`).

All lengths in mm, angles in rad.

References
----------
Omisore et al. (2017), standard DH (Eq. 14); docs/follow_the_lead.md, "The via-point rule".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.registry import solve
from snakeik.model.robot import Robot
from snakeik.motion.curves import point_at
from snakeik.safety.obstacles import Obstacles, ObstaclesLike, Spheres

if TYPE_CHECKING:
    from snakeik.ik.bound_solver import Solver

__all__ = [
    "GapFunction",
    "LeadSolution",
    "PathCrossing",
    "chord_gap",
    "first_crossing",
    "gap_in_frame",
    "solve_lead",
    "spheres_in_frame",
    "surface_gap",
]

#: ``gap(points (..., 3)) -> (...)``: negative inside the lead's reachable set, mm.
GapFunction = Callable[[NDArray[np.float64]], NDArray[np.float64]]

_BISECT_ITERS = 80


def surface_gap(module: Robot) -> GapFunction:
    """Signed distance-like function to the reachable surface of one paper-like module.

    For links ``Rz(q1) Tx(a1) Rx(+-pi/2)``, ``Rz(q2) Tx(a2) ...`` with ``d = 0`` the
    tip in the module's base frame is ``Rz(q1) (a1 + a2 cos q2, 0, +-a2 sin q2)``:
    the surface of revolution about z of the circle of radius ``a2`` centred at
    ``rho = a1``.  Its outer sheet is ``hypot(rho - a1, z) = a2``; the gap is
    negative inside.

    Parameters
    ----------
    module : Robot
        The 2-link lead module, at its origin.

    Returns
    -------
    GapFunction
        ``hypot(rho - a1, z) - a2`` of points in the module's base frame, mm.

    Raises
    ------
    ValueError
        If the module is not a 2-link module with ``d = 0`` and a first twist of +-pi/2.
    """
    a1, a2 = float(module.a[0]), float(module.a[1])
    if module.n != 2 or np.any(module.d != 0.0) or abs(math.cos(module.alpha[0])) > 1e-12:
        raise ValueError(
            "the 1-module lead needs a 2-link module with d = 0 and a first twist of +-pi/2 "
            "(the paper's module); use lead_modules >= 2 for other modules"
        )

    def gap(local: NDArray[np.float64]) -> NDArray[np.float64]:
        rho = np.hypot(local[..., 0], local[..., 1])
        return np.asarray(np.hypot(rho - a1, local[..., 2]) - a2, dtype=np.float64)

    return gap


def chord_gap(radius_mm: float) -> GapFunction:
    """``|p| - radius_mm``: the sphere about the lead's base on which a redundant lead's via-point lies.

    Parameters
    ----------
    radius_mm : float
        Sphere radius, mm.

    Returns
    -------
    GapFunction
    """

    def gap(local: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.linalg.norm(local, axis=-1) - radius_mm, dtype=np.float64)

    return gap


def gap_in_frame(gap: GapFunction, T: NDArray[np.float64]) -> GapFunction:
    """``gap`` of world points, for a lead whose base frame is the world pose ``T`` (4, 4)."""
    R, o = T[:3, :3], T[:3, 3]

    def world(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return gap((p - o) @ R)

    return world


@dataclass(frozen=True, eq=False)
class PathCrossing:
    """Where a path leaves the lead's reachable set (:func:`first_crossing`).

    Attributes
    ----------
    point : ndarray, shape (3,)
        The crossing, mm, world frame.
    arc_mm : float
        Its arc length along the path, mm.
    """

    point: NDArray[np.float64]
    arc_mm: float


def first_crossing(
    path: NDArray[np.float64], cum: NDArray[np.float64], u_start: float, gap: GapFunction
) -> PathCrossing | None:
    """First point after arc length ``u_start`` where ``gap`` goes from < 0 to >= 0.

    Parameters
    ----------
    path : ndarray, shape (k, 3)
        Polyline, mm.
    cum : ndarray, shape (k,)
        Its cumulative arc length (:func:`snakeik.motion.curves.arc_length`), mm.
    u_start : float
        Arc length to search from, mm.
    gap : GapFunction
        World-frame gap (:func:`gap_in_frame`).

    Returns
    -------
    PathCrossing or None
        None when the path does not leave the set after ``u_start``.
    """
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
    for _ in range(_BISECT_ITERS):  # g is continuous along the segment
        mid = 0.5 * (lo + hi)
        if gap((a + mid * (b - a))[None])[0] < 0.0:
            lo = mid
        else:
            hi = mid
    return PathCrossing(point=a + hi * (b - a), arc_mm=float(us[j] + hi * (us[j + 1] - us[j])))


def spheres_in_frame(obstacles: ObstaclesLike | Obstacles, T: ArrayLike) -> Spheres | Obstacles:
    """World-frame obstacles expressed in the frame of world pose ``T``.

    Parameters
    ----------
    obstacles : Spheres, Obstacles (spheres and meshes) or (centers (m, 3), radii (m,))
        Obstacles, mm, world frame.
    T : array_like, shape (4, 4)
        Pose of the frame in the world (e.g. the lead's base frame).

    Returns
    -------
    Spheres or Obstacles
        Centers ``(c - T[:3, 3]) @ T[:3, :3]``, same radii and names; meshes keep their place, with
        ``T`` as the frame of the points handed to them (:func:`snakeik.ik.frames.obstacles_to_base`).
    """
    from snakeik.ik.frames import obstacles_to_base

    return obstacles_to_base(obstacles, np.asarray(T, dtype=float))


@dataclass(frozen=True, eq=False)
class LeadSolution:
    """The lead's IK at one state (:func:`solve_lead`).

    Attributes
    ----------
    q : ndarray, shape (n_lead,)
        Lead joint angles, rad.
    error_mm : float
        Tip error, mm.
    status : int
        :class:`snakeik.Status` code.
    """

    q: NDArray[np.float64]
    error_mm: float
    status: int


def solve_lead(
    lead: Robot,
    T_base: NDArray[np.float64],
    target: NDArray[np.float64],
    reference: ArrayLike,
    *,
    criterion: str,
    obstacles: Spheres | Obstacles | None,
    link_radius: float,
    ik: Solver | None = None,
) -> LeadSolution:
    """Exact lead IK (:func:`snakeik.solve`) in the lead's base frame ``T_base``.

    ``lead`` is at its origin: the target (and, for the ``"clearance"`` criterion, the
    obstacles) are moved into the lead's base frame here rather than by giving the lead
    ``T_base`` as its base, because building a Robot per call costs more than the solve.
    Only ``"clearance"`` reads the obstacles; for the others a caller that solves many
    states passes ``ik``, the exact solver bound once to ``lead`` and ``criterion``.

    Parameters
    ----------
    lead : Robot
        The lead's sub-chain, at its origin.
    T_base : ndarray, shape (4, 4)
        World pose of the lead's base frame.
    target : ndarray, shape (3,)
        Tip target, mm, world frame.
    reference : array_like, shape (n_lead,)
        Lead angles to stay close to, rad.
    criterion : str
        Exact solver's criterion.
    obstacles : Spheres, optional
        Obstacles, mm, world frame.
    link_radius : float
        Capsule radius, mm.
    ik : snakeik.ik.Solver, optional
        ``Solver(lead, "exact", criterion=criterion)``, built once by the caller; used whenever the
        obstacles are not read (the answer is the same as without it).

    Returns
    -------
    LeadSolution
    """
    R, o = T_base[:3, :3], T_base[:3, 3]
    opts: dict[str, object] = {}
    if criterion == "clearance" and obstacles is not None and len(obstacles):
        # the obstacles move with the lead's base each call: a bound solver cannot hold them
        opts.update(obstacles=spheres_in_frame(obstacles, T_base), link_radius=link_radius)
    if ik is not None and not opts:
        res = ik((target - o) @ R, reference=np.asarray(reference, float))
    else:
        res = solve(
            lead,
            (target - o) @ R,
            method="exact",
            criterion=criterion,
            reference=np.asarray(reference, float),
            **opts,
        )
    return LeadSolution(
        q=np.asarray(res.q, float).reshape(-1), error_mm=float(res.error_mm), status=int(res.status)
    )
