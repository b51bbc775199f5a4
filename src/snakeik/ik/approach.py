"""Approach maps: from which directions can the tool point at a lesion from a standoff, clear of the organs?

The radiosurgical counterpart of the paper's reachability tables (``docs/aiming.md``, "Approach maps").
For a lesion point ``L``, a standoff ``d`` and ``count`` tool directions ``v`` spread evenly over the sphere
(a Fibonacci lattice: equal area per direction), the tip target is ``L - d v`` with the tool axis ``v``
(pointing at the lesion).  Each is solved by :func:`snakeik.ik.aim.solve_aim` (the insertion stage a
joint) with criterion ``"clearance"`` when there are organs (the solution with the most clearance),
``"limits"`` otherwise.  A direction is *feasible* when it is reached and every link capsule clears every
organ by ``margin_mm``.  The best direction is the feasible one with the largest clearance; among those
within ``CLEARANCE_TIE_MM`` of it, the largest joint margin (the smallest distance of a joint to its
limits, rad).

Lengths mm, angles rad, world frame.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.aim import solve_aim
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import LINK_RADIUS_MM
from snakeik.model.validate import as_points, check_int, check_positive
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

__all__ = ["CLEARANCE_TIE_MM", "ApproachMap", "approach_map", "sphere_directions"]

Array = NDArray[np.float64]

#: Clearances this close (mm) count as equal when the best direction is chosen (the joint margin decides).
CLEARANCE_TIE_MM = 0.01
#: Largest number of directions of one map.
MAX_DIRECTIONS = 1_000_000


@dataclass(frozen=True, eq=False)
class ApproachMap:
    """One lesion's approach map.

    Attributes
    ----------
    lesion : ndarray, shape (3,)
        The lesion point, mm (world frame).
    standoff_mm : float
        Distance from the tip to the lesion along the tool axis, mm.
    directions : ndarray, shape (M, 3)
        Unit tool axes (pointing from the tip at the lesion).
    reached : ndarray of bool, shape (M,)
        Position and direction reached inside the joint and insertion limits.
    clearance_mm : ndarray, shape (M,)
        Smallest link-organ clearance of the chosen pose, mm (``+inf`` without organs).
    joint_margin_rad : ndarray, shape (M,)
        Smallest distance of a joint angle to its limits, rad.
    feasible : ndarray of bool, shape (M,)
        ``reached`` and ``clearance_mm >= margin_mm``.
    q : ndarray, shape (M, 4)
        Joint angles of each reached direction's pose, rad (the reference, zeros, where not reached).
    insertion : ndarray, shape (M,)
        Stage position of each reached direction's pose, mm (``robot.insertion`` where not reached).
    best : int
        Index of the best feasible direction (module docstring), -1 when none is feasible.
    margin_mm : float
        The clearance a feasible direction needs, mm.
    seconds : float
        Wall time of the solves, s.
    """

    lesion: Array
    standoff_mm: float
    directions: Array
    reached: NDArray[np.bool_]
    clearance_mm: Array
    joint_margin_rad: Array
    feasible: NDArray[np.bool_]
    q: Array
    insertion: Array
    best: int
    margin_mm: float
    seconds: float

    def summary(self) -> str:
        """One line: how many directions are reached and feasible, the best one."""
        m = self.directions.shape[0]
        head = (
            f"{int(self.reached.sum())}/{m} directions reached, {int(self.feasible.sum())} clear by "
            f"{self.margin_mm:g} mm ({self.seconds * 1e3:.0f} ms)"
        )
        if self.best < 0:
            return head + "; no feasible direction"
        v = self.directions[self.best]
        return (
            f"{head}; best direction ({v[0]:.4f}, {v[1]:.4f}, {v[2]:.4f}): clearance "
            f"{self.clearance_mm[self.best]:.3g} mm, joint margin {self.joint_margin_rad[self.best]:.3g} rad"
        )


def sphere_directions(count: int) -> Array:
    """``count`` unit vectors (count, 3) spread evenly over the sphere (a Fibonacci lattice: equal areas)."""
    count = check_int(count, "count", minimum=1, maximum=MAX_DIRECTIONS)
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = i * (math.pi * (3.0 - math.sqrt(5.0)))
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.c_[r * np.cos(phi), r * np.sin(phi), z]


def approach_map(
    robot: Robot,
    lesion: ArrayLike,
    standoff_mm: float,
    obstacles: ObstaclesLike | Obstacles | None = None,
    *,
    count: int = 10_000,
    link_radius: float = LINK_RADIUS_MM,
    margin_mm: float = 0.0,
    threads: int = 0,
) -> ApproachMap:
    """The approach map of a lesion (module docstring).

    Parameters
    ----------
    robot : Robot
        A robot :func:`snakeik.ik.aim.solve_aim` covers (4 links, or 2n >= 6); its joint and insertion limits
        hold.  On 2n-link modules the map's solves try 32 seeds (``nearest=False``): "not reached" there means
        "not found".
    lesion : array_like, shape (3,)
        Lesion point, mm (world frame).
    standoff_mm : float
        Tip-to-lesion distance along the tool axis, mm (>= 0).
    obstacles : Spheres, Obstacles (spheres and meshes), a scene or (centers, radii), optional
        Organs, mm (world frame).
    count : int
        Number of directions (Fibonacci lattice).
    link_radius : float
        Capsule radius of every link, mm.
    margin_mm : float
        Clearance a feasible direction needs, mm.
    threads : int
        Threads of the batch solve (0: one per core).

    Returns
    -------
    ApproachMap
    """
    robot = check_robot(robot)
    centre = as_points(lesion, "lesion")
    if centre.shape != (3,):
        raise ValueError(f"lesion must be one point (x, y, z) in mm, got shape {centre.shape}")
    d = check_positive(standoff_mm, "standoff_mm", allow_zero=True)
    margin = float(margin_mm)
    if not math.isfinite(margin):
        raise ValueError(f"margin_mm must be finite (mm), got {margin_mm!r}")
    dirs = sphere_directions(count)
    tips = centre - d * dirs
    t0 = time.perf_counter()
    res = solve_aim(
        robot,
        tips,
        dirs,
        insertion=True,
        criterion="clearance" if obstacles is not None else "limits",
        obstacles=obstacles,
        link_radius=link_radius,
        nearest=False,
        threads=threads,
    )
    seconds = time.perf_counter() - t0
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    margin_rad = np.min(np.minimum(res.q - lo, hi - res.q), axis=-1)
    reached = np.asarray(res.success, dtype=bool)
    clearance = np.asarray(res.clearance_mm, dtype=np.float64)
    feasible = reached & (clearance >= margin)
    best = -1
    if feasible.any():
        idx = np.flatnonzero(feasible)
        top = clearance[idx].max()
        near = idx[clearance[idx] >= top - CLEARANCE_TIE_MM] if np.isfinite(top) else idx
        best = int(near[np.argmax(margin_rad[near])])
    return ApproachMap(
        lesion=centre.copy(),
        standoff_mm=d,
        directions=dirs,
        reached=reached,
        clearance_mm=clearance,
        joint_margin_rad=margin_rad,
        feasible=feasible,
        q=np.asarray(res.q),
        insertion=np.asarray(res.insertion),
        best=best,
        margin_mm=margin,
        seconds=seconds,
    )
