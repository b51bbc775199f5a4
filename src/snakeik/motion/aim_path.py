"""Keeping aim along a path: position + tool direction at every via-point, continuous from one to the next.

:func:`aim_path` solves a sequence of tip targets with a tool direction each (or a fixed lesion to keep
pointing at: the direction from each target to the lesion) by :func:`snakeik.ik.aim.solve_aim` with the
insertion stage as a joint.  Continuity as for positions: each via-point is solved with criterion
``"closest"`` to the previous answer (joints, and the stage over the module's length), so the branch is
kept wherever it continues; a step whose joint change exceeds ``max_step_rad`` is reported in ``jumps``
(an unavoidable branch change: the previous branch has no solution there inside the limits).  The result
feeds :func:`snakeik.motion.timing.time_parametrize` with ``insertion=`` for a timed trajectory; between
via-points that trajectory interpolates in joint space, so the aim is exact at the via-points only
(:meth:`AimPath.aim_errors` measures it along any samples).

Lengths mm, angles rad, world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.aim import solve_aim
from snakeik.model.angles import wrap_angle
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import LINK_RADIUS_MM
from snakeik.model.validate import as_points, check_positive
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

__all__ = ["DEFAULT_MAX_STEP_RAD", "AimPath", "aim_path"]

Array = NDArray[np.float64]

#: A via-point step whose largest joint change exceeds this (rad) is reported as a jump.
DEFAULT_MAX_STEP_RAD = 0.5


@dataclass(frozen=True, eq=False)
class AimPath:
    """The poses of :func:`aim_path`.

    Attributes
    ----------
    q : ndarray, shape (K, n)
        Joint angles per via-point, rad.
    insertion : ndarray, shape (K,)
        Stage position per via-point, mm.
    directions : ndarray, shape (K, 3)
        The unit tool directions asked for (world frame).
    error_mm, error_rad : ndarray, shape (K,)
        Tip and tool-axis errors of each pose (mm, rad).
    success : ndarray of bool, shape (K,)
        Both within the solver's tolerances.
    step_rad : ndarray, shape (K - 1,)
        Largest wrapped joint change between consecutive poses, rad.
    jumps : ndarray of int
        Indices ``k`` of the steps ``k -> k + 1`` larger than ``max_step_rad``.
    """

    q: Array
    insertion: Array
    directions: Array
    error_mm: Array
    error_rad: Array
    success: NDArray[np.bool_]
    step_rad: Array
    jumps: NDArray[np.intp]

    def aim_errors(self, robot: Robot, q: ArrayLike, insertion: ArrayLike, targets: ArrayLike) -> Array:
        """Angle between the tool axis of poses ``(q, insertion)`` and the directions to ``targets``' aims.

        For a timed trajectory sampled between via-points: ``targets`` are the points the tool should point
        at (the lesion repeated, or the via-points' ``target + direction``); returns rad, shape (M,).
        """
        from snakeik.model.kinematics import fk_frames

        qa = np.asarray(q, dtype=np.float64).reshape(-1, robot.n)
        sa = np.asarray(insertion, dtype=np.float64).reshape(-1)
        aims = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
        out = np.empty(qa.shape[0])
        for i in range(qa.shape[0]):
            frame = np.asarray(fk_frames(robot.with_insertion(float(sa[i])), qa[i]))[-1]
            want = aims[i] - frame[:3, 3]
            n = np.linalg.norm(want)
            axis = frame[:3, 0]
            out[i] = (
                math.atan2(float(np.linalg.norm(np.cross(axis, want))), float(axis @ want)) if n > 0 else 0.0
            )
        return out


def aim_path(
    robot: Robot,
    targets: ArrayLike,
    directions: ArrayLike | None = None,
    *,
    lesion: ArrayLike | None = None,
    reference: ArrayLike | None = None,
    reference_insertion: float | None = None,
    obstacles: ObstaclesLike | Obstacles | None = None,
    link_radius: float = LINK_RADIUS_MM,
    max_step_rad: float = DEFAULT_MAX_STEP_RAD,
    criterion: str = "closest",
) -> AimPath:
    """Solve via-points with a tool direction each, continuous from one to the next (module docstring).

    Parameters
    ----------
    robot : Robot
        A lead module :func:`snakeik.ik.aim.solve_aim` takes (4 links, or 2n >= 6 links).
    targets : array_like, shape (K, 3)
        Tip via-points, mm (world frame).
    directions : array_like, shape (K, 3) or (3,), optional
        Tool directions (normalised here).  Give this or ``lesion``.
    lesion : array_like, shape (3,), optional
        A point to keep pointing at: the direction at each via-point is ``lesion - target``.
    reference : array_like, shape (n,), optional
        Joint reference of the first via-point, rad (default zeros).
    reference_insertion : float, optional
        Stage reference of the first via-point, mm (default ``robot.insertion``).
    obstacles : Spheres, Obstacles (spheres and meshes), a scene or (centers, radii), optional
        Organs: what ``criterion="clearance"`` keeps away from.
    link_radius : float
        Capsule radius, mm.
    max_step_rad : float
        Joint change above which a step is reported as a jump, rad.
    criterion : {"closest", "limits", "clearance"}
        How each via-point's pose is chosen among its solutions: ``"closest"`` to the previous pose
        (continuity, the default), or by :func:`snakeik.ik.aim.solve_aim`'s other criteria
        (``"clearance"`` needs ``obstacles``; a change of branch then shows in ``jumps``).

    Returns
    -------
    AimPath
    """
    robot = check_robot(robot)
    pts = as_points(targets, "targets")
    if pts.ndim != 2 or pts.shape[0] < 1:
        raise ValueError(f"targets must have shape (K, 3) with K >= 1, got {pts.shape}")
    if (directions is None) == (lesion is None):
        raise ValueError(
            "give either directions (one per target, or one for all) or lesion (a point to aim at)"
        )
    if lesion is not None:
        at = as_points(lesion, "lesion")
        if at.shape != (3,):
            raise ValueError(f"lesion must be one point (x, y, z) in mm, got shape {at.shape}")
        dirs = at - pts
        if not (np.linalg.norm(dirs, axis=1) > 1e-9).all():
            raise ValueError("lesion coincides with a via-point: no direction to point along there")
    else:
        dirs = np.broadcast_to(np.asarray(directions, dtype=np.float64), pts.shape)
    step_limit = check_positive(max_step_rad, "max_step_rad")
    k = pts.shape[0]
    q = np.empty((k, robot.n))
    s = np.empty(k)
    err, err_rad, ok = np.empty(k), np.empty(k), np.empty(k, dtype=bool)
    unit = np.empty((k, 3))
    ref, ref_s = reference, reference_insertion
    for i in range(k):
        res = solve_aim(
            robot,
            pts[i],
            dirs[i],
            reference=ref,
            reference_insertion=ref_s,
            obstacles=obstacles,
            link_radius=link_radius,
            criterion=criterion,
        )
        q[i], s[i] = res.q, float(res.insertion)
        err[i], err_rad[i], ok[i] = float(res.error_mm), float(res.error_rad), bool(res.success)
        unit[i] = dirs[i] / np.linalg.norm(dirs[i])
        ref, ref_s = q[i], s[i]
    step = np.abs(wrap_angle(np.diff(q, axis=0))).max(axis=1) if k > 1 else np.empty(0)
    return AimPath(
        q=q,
        insertion=s,
        directions=unit,
        error_mm=err,
        error_rad=err_rad,
        success=ok,
        step_rad=step,
        jumps=np.flatnonzero(step > step_limit),
    )
