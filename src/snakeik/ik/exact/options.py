"""The options of the 2-/4-link exact solver, validated once into one value (:func:`parse_options`).

:func:`snakeik.ik.exact.solver.solve_exact` parses its keyword options here for every call;
:class:`snakeik.ik.Solver` and ``solve_exact_single``'s per-robot ``CoreCall`` parse them once and
keep the value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.ik.exact.model import ExactModel, check_tol
from snakeik.ik.redundancy import CRITERIA
from snakeik.model.angles import TWO_PI
from snakeik.model.bounds import MAX_THETA1_SAMPLES, MAX_THREADS
from snakeik.model.tolerances import EXACT_TOL_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_per_target_joints, check_bool, check_choice, check_int, check_positive
from snakeik.safety.meshes import MeshObstacle
from snakeik.safety.obstacles import Obstacles, Spheres

__all__ = ["DEFAULT_SAMPLES", "Options", "parse_options", "reduce_reference"]

#: theta1 samples used by the "limits" and "clearance" criteria when ``samples`` is not given (the core's
#: ``kDefaultSamples``; binding limits use at least this many).
DEFAULT_SAMPLES: int = _core.DEFAULT_SAMPLES


@dataclass(frozen=True)
class Options:
    """The validated options of one solve (:func:`snakeik.ik.exact.solver.solve_exact`)."""

    criterion: str
    reference: np.ndarray  # (N, n) joint space, rad
    samples: int
    centers: np.ndarray  # (m, 3) obstacle centers, mm
    radii: np.ndarray  # (m,) mm
    link_radius: float  # mm
    tol_mm: float
    has_obstacles: bool
    #: a reference was given: "closest" looks for the nearest member (docs/tracking.md); with the
    #: default (zeros, no previous solution to stay near) the local answer is kept, as before
    tracking: bool = True
    #: threads of the compiled core for a batch (0: one per hardware thread)
    threads: int = 1
    #: mesh obstacles; the search measures them by their distance fields
    meshes: tuple[MeshObstacle, ...] = ()
    #: the base frame's pose in the meshes' frame (None: the same), 4x4 mm
    mesh_frame: np.ndarray | None = None
    #: a tracking loop's bounded work with binding limits (``SearchOptions::bounded`` of the core)
    bounded: bool = False


Array = NDArray[np.float64]

_EMPTY = np.empty((0, 3))


def parse_options(
    m: ExactModel,
    N: int,
    *,
    criterion: str = "closest",
    reference: ArrayLike | None = None,
    samples: int | None = None,
    obstacles: Spheres | Obstacles | tuple[ArrayLike, ArrayLike] | None = None,
    link_radius: float = LINK_RADIUS_MM,
    tol_mm: float = EXACT_TOL_MM,
    threads: int = 1,
    bounded: bool = False,
) -> Options:
    """The options of :func:`solve_exact` for ``N`` targets of model ``m``, validated once into one value.

    Parameters are those of :func:`solve_exact` (``steps`` is refused for 2/4 links before this).
    Returns the :class:`Options` (``reference`` of shape (N, n), reduced).
    """
    if not isinstance(criterion, str):
        raise TypeError(f"criterion must be a str, one of {sorted(CRITERIA)}, got {type(criterion).__name__}")
    check_choice(criterion, CRITERIA, "criterion")
    tol = check_tol(m, tol_mm)
    if reference is None:
        ref = np.zeros((N, m.n))
    else:
        ref = reduce_reference(m, as_per_target_joints(reference, m.n, N, "reference"))
        if ref.shape[0] == 1:
            ref = np.broadcast_to(ref, (N, m.n))
    if samples is None:
        samples = 0 if criterion == "closest" else DEFAULT_SAMPLES
    samples = check_int(samples, "samples", minimum=0, maximum=MAX_THETA1_SAMPLES)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)
    if obstacles is None:
        if criterion == "clearance":
            raise ValueError(
                "criterion 'clearance' needs obstacles (snakeik.Spheres or (centers (m, 3), radii (m,)))"
            )
        meshes: tuple[MeshObstacle, ...] = ()
        frame = None
        centers, radii, has = _EMPTY, np.empty(0), False
    else:
        obs = Obstacles.coerce(obstacles, "obstacles")
        centers, radii, has = obs.spheres.centers, obs.spheres.radii, True
        meshes, frame = obs.meshes, obs.mesh_frame
    nthreads = check_int(threads, "threads", minimum=0, maximum=MAX_THREADS)
    return Options(
        criterion,
        ref,
        samples,
        centers,
        radii,
        rho,
        tol,
        has,
        reference is not None,
        nthreads,
        meshes,
        frame,
        check_bool(bounded, "bounded"),
    )


def reduce_reference(m: ExactModel, ref: Array) -> Array:
    """``ref (N, n)`` with each angle outside ``[lo - pi, hi + pi]`` of its joint reduced by whole turns.

    An angle above ``hi + pi`` moves into ``(hi - pi, hi + pi]``, one below ``lo - pi`` into
    ``[lo - pi, lo + pi)``: the same angle, the same nearest representative inside the limits,
    without the precision a huge angle (1e9 rad) loses.  Angles inside stay bit-identical.
    """
    lo, hi = np.array(m.ref_lo), np.array(m.ref_hi)
    above, below = ref > hi, ref < lo
    if not (above.any() or below.any()):
        return ref
    with np.errstate(invalid="ignore"):
        up = ref - TWO_PI * np.ceil((ref - hi) / TWO_PI)
        down = ref + TWO_PI * np.ceil((lo - ref) / TWO_PI)
    return np.where(above, up, np.where(below, down, ref))
