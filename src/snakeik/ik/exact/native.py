"""The exact solvers' calls into the compiled core (:mod:`snakeik._core`: ``cpp/src/exact_short.cpp``,
``cpp/src/exact_search.cpp``, ``cpp/src/exact_long.cpp``).

The core solves criterion ``"closest"`` on full-turn joint ranges without samples or obstacles for 2- and
4-link modules (``solve_short_closest``), for 2- and 4-link modules criteria ``"closest"``, ``"limits"``
and ``"clearance"`` with samples and any joint ranges (``solve_short_search``), and modules of 2n >= 6
links with every criterion, samples and joint ranges (``solve_long``): one target at a time, the batch a
loop over it with the GIL released.  This module holds the robot's :class:`snakeik._core.ShortModel` or
:class:`snakeik._core.LongModel` (built once per robot) and the calls; the options are the ones
:func:`snakeik.ik.exact.solver.solve_exact` and :func:`snakeik.ik.exact.long.solve_long` have already
validated.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

import snakeik._core as _core
from snakeik.model.native import core_chain
from snakeik.model.robot import Robot
from snakeik.model.tolerances import SEARCH_MESH_TOL_MM

if TYPE_CHECKING:
    from snakeik.ik.exact.model import ExactModel
    from snakeik.safety.meshes import MeshObstacle

__all__ = [
    "NEAREST_RADIUS",
    "handles",
    "handles_search",
    "long_criterion",
    "long_model",
    "search_criterion",
    "short_limits",
    "short_model",
    "solve_closest",
    "solve_long",
    "solve_search",
]

Array = NDArray[np.float64]

#: Criterion "closest" with a reference returns the nearest member of the self-motion among those within
#: this joint distance (rad) of the reference (``docs/tracking.md``; the core's ``kNearestRadius``).
NEAREST_RADIUS: float = _core.NEAREST_RADIUS

_MODELS: weakref.WeakKeyDictionary[Robot, _core.ShortModel] = weakref.WeakKeyDictionary()
_LONG_MODELS: weakref.WeakKeyDictionary[Robot, _core.LongModel] = weakref.WeakKeyDictionary()
_LIMITS: weakref.WeakKeyDictionary[Robot, _core.ShortLimits] = weakref.WeakKeyDictionary()

#: The criteria of the core's search.
_SEARCH_CRITERIA = {
    "closest": _core.Criterion.CLOSEST,
    "limits": _core.Criterion.LIMITS,
    "clearance": _core.Criterion.CLEARANCE,
}
_NO_CENTERS = np.empty((0, 3))
_NO_RADII = np.empty(0)


def short_model(robot: Robot) -> _core.ShortModel:
    """The core's constants of a 2- or 4-link ``robot`` (cached per robot; the robot's form is checked first
    by :func:`snakeik.ik.exact.model.exact_model`)."""
    model = _MODELS.get(robot)
    if model is None:
        model = _MODELS[robot] = _core.short_model(core_chain(robot))
    return model


def long_model(robot: Robot) -> _core.LongModel:
    """The core's constants of a module of 2n >= 6 links (cached per robot; the robot's form is checked
    first by :func:`snakeik.ik.exact.long_model.long_model`)."""
    model = _LONG_MODELS.get(robot)
    if model is None:
        model = _LONG_MODELS[robot] = _core.long_model(core_chain(robot))
    return model


def short_limits(robot: Robot) -> _core.ShortLimits:
    """What the core's search needs of a 2- or 4-link ``robot`` beyond its model (the chain, and the grid
    of the nearest point inside binding limits); cached per robot."""
    lim = _LIMITS.get(robot)
    if lim is None:
        lim = _LIMITS[robot] = _core.short_limits(core_chain(robot), short_model(robot))
    return lim


def search_criterion(criterion: str) -> _core.Criterion:
    """The core's code of a criterion of its search (:func:`handles_search`)."""
    return _SEARCH_CRITERIA[criterion]


def handles_search(criterion: str) -> bool:
    """Whether the core's search answers ``criterion`` (with any samples, joint ranges and obstacles, 2 and
    4 links)."""
    return criterion in _SEARCH_CRITERIA


def solve_search(
    robot: Robot,
    targets: Array,
    reference: Array,
    criterion: str,
    samples: int,
    tol_mm: float,
    tracking: bool,
    threads: int = 1,
    centers: Array = _NO_CENTERS,
    radii: Array = _NO_RADII,
    link_radius: float = 0.0,
    meshes: Sequence[MeshObstacle] = (),
    mesh_frame: Array | None = None,
    bounded: bool = False,
) -> tuple[Array, Array, Array, NDArray[np.int8]]:
    """Criteria "closest", "limits" and "clearance" with ``samples`` and any joint ranges: the core's search.

    Parameters are those of :func:`solve_closest`, with ``criterion`` (:func:`handles_search`), ``samples``
    (theta1 samples, >= 0; binding limits use at least ``snakeik._core.DEFAULT_SAMPLES``) and for
    "clearance" the spheres ``centers (m, 3)``, ``radii (m,)`` mm (base frame) and the links' capsule
    ``link_radius`` mm, and ``meshes`` (measured by their conservative distance fields,
    ``MeshObstacle.field``; ``mesh_frame`` the base frame's pose in theirs, None: the same); ``bounded``: a
    tracking loop's bounded work with binding limits (``SearchOptions::bounded`` in
    ``cpp/include/snakeik/exact_search.hpp``).  Returns ``q``, ``tip``, ``error_mm`` and ``status`` as
    :func:`solve_closest` does (``q`` inside the limits).
    """
    if reference.shape[0] > 1 and reference.strides[0] == 0:
        reference = reference[:1]
    cores, fields, pose = mesh_args(meshes, mesh_frame)
    return _core.solve_short_search(
        short_model(robot),
        short_limits(robot),
        np.ascontiguousarray(targets, dtype=np.float64),
        np.ascontiguousarray(reference, dtype=np.float64),
        _SEARCH_CRITERIA[criterion],
        int(samples),
        float(tol_mm),
        bool(tracking),
        np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 3),
        np.ascontiguousarray(radii, dtype=np.float64).reshape(-1),
        float(link_radius),
        int(threads),
        cores,
        SEARCH_MESH_TOL_MM,
        fields,
        pose,
        bounded,
    )


def mesh_args(
    meshes: Sequence[MeshObstacle], frame: Array | None
) -> tuple[list[_core.Mesh], list[_core.MeshField], list[float]]:
    """The core's view of mesh obstacles: their compiled meshes, their distance fields, and the pose
    (row-major 4x4 values) of the points' frame in the meshes' frame (``[]``: the same frame)."""
    pose = [] if frame is None else np.asarray(frame, dtype=np.float64).reshape(16).tolist()
    return [m.core for m in meshes], [m.field for m in meshes], pose


def handles(m: ExactModel, criterion: str, samples: int) -> bool:
    """Whether the core solves these options: criterion "closest", ranges that hold [-pi, pi], no samples
    (ranges wider than a full turn are mapped to their representative afterwards; obstacles do not change
    the answer of "closest", their clearances are computed afterwards)."""
    return criterion == "closest" and m.full_turn and samples == 0


def solve_closest(
    robot: Robot, targets: Array, reference: Array, tol_mm: float, tracking: bool, threads: int = 1
) -> tuple[Array, Array, Array, NDArray[np.int8]]:
    """Criterion "closest" in the core for ``targets (N, 3)`` mm (base frame).

    Parameters
    ----------
    robot : Robot
        A 2- or 4-link module of the supported form.
    targets : ndarray, shape (N, 3)
        Finite targets, mm, base frame.
    reference : ndarray, shape (1, n) or (N, n)
        Reduced reference(s), rad, joint space (a broadcast view is passed as its one row).
    tol_mm : float
        Reached at or below this tip error, mm.
    tracking : bool
        A reference was given (look for the nearest member of the self-motion).
    threads : int
        Threads for the batch (1: the calling thread; 0: one per hardware thread).

    Returns
    -------
    q, tip, error_mm, status : ndarray
        ``(N, n)`` rad, ``(N, 3)`` mm, ``(N,)`` mm and ``(N,)`` :class:`snakeik.Status` codes (int8).
    """
    if reference.shape[0] > 1 and reference.strides[0] == 0:
        reference = reference[:1]
    return _core.solve_short_closest(
        short_model(robot),
        np.ascontiguousarray(targets, dtype=np.float64),
        np.ascontiguousarray(reference, dtype=np.float64),
        float(tol_mm),
        bool(tracking),
        int(threads),
    )


_LONG_CRITERIA = {
    "closest": _core.LongCriterion.CLOSEST,
    "limits": _core.LongCriterion.LIMITS,
    "clearance": _core.LongCriterion.CLEARANCE,
    "bending": _core.LongCriterion.BENDING,
}


def long_criterion(criterion: str) -> _core.LongCriterion:
    """The core's code of a criterion of the 2n-link solver (:data:`snakeik.ik.exact.long.LONG_CRITERIA`)."""
    return _LONG_CRITERIA[criterion]


def solve_long(
    robot: Robot,
    targets: Array,
    reference: Array,
    criterion: str,
    steps: int,
    samples: int,
    tol_mm: float,
    threads: int = 1,
    centers: Array = _NO_CENTERS,
    radii: Array = _NO_RADII,
    link_radius: float = 0.0,
    meshes: Sequence[MeshObstacle] = (),
    mesh_frame: Array | None = None,
    bounded: bool = False,
) -> tuple[Array, Array, Array, NDArray[np.int8], Array, NDArray[np.bool_]]:
    """The 2n-link solver in the core for ``targets (N, 3)`` mm (base frame).

    Parameters
    ----------
    robot : Robot
        A module of 2n >= 6 links of the supported form (any joint ranges and twists).
    targets : ndarray, shape (N, 3)
        Finite targets, mm, base frame.
    reference : ndarray, shape (1, n) or (N, n)
        Reference(s), rad (a broadcast view is passed as its one row); the core wraps them, or moves
        them into binding limits.
    criterion : {"closest", "limits", "clearance", "bending"}
        The redundancy criterion (:data:`snakeik.ik.exact.long.LONG_CRITERIA`).
    steps, samples : int
        Projected Gauss-Newton steps (0..1000) and extra theta1 samples of the tail.
    tol_mm : float
        Reached at or below this tip error, mm.
    threads : int
        Threads for the batch (1: the calling thread; 0: one per hardware thread).
    centers, radii, link_radius, meshes, mesh_frame
        The obstacles of "clearance": spheres ``(m, 3)``, ``(m,)`` mm (base frame), the links' capsule
        radius mm, meshes (their conservative distance fields) and the base frame's pose in theirs.

    Returns
    -------
    q, tip, error_mm, status, workspace_gap_mm, polished : ndarray
        ``(N, n)`` rad, ``(N, 3)`` mm, ``(N,)`` mm, ``(N,)`` :class:`snakeik.Status` codes (int8),
        ``(N,)`` mm (signed distance to the workspace) and ``(N,)`` bool (Newton steps on the robot's
        own twists kept).
    """
    if reference.shape[0] > 1 and reference.strides[0] == 0:
        reference = reference[:1]
    cores, fields, pose = mesh_args(meshes, mesh_frame)
    q, tip, err, status, gap, polished = _core.solve_long(
        long_model(robot),
        np.ascontiguousarray(targets, dtype=np.float64),
        np.ascontiguousarray(reference, dtype=np.float64),
        _LONG_CRITERIA[criterion],
        int(steps),
        int(samples),
        float(tol_mm),
        np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 3),
        np.ascontiguousarray(radii, dtype=np.float64).reshape(-1),
        float(link_radius),
        int(threads),
        cores,
        SEARCH_MESH_TOL_MM,
        fields,
        pose,
        bounded,
    )
    return q, tip, err, status, gap, polished.view(np.bool_)
