"""Exact, complete position IK for lead modules of 2n >= 6 links (``solve_long``).

The chain is split into its outer ``2n - 4`` joints and a 4-link tail.  The outer joints are
chosen by the redundancy criterion; the tail is then solved exactly, in closed form, on the
4-link solver's branch formulas in the frame the outer joints produce (two starts: the outer
joints of one minimum-norm Newton step from the criterion's centre, and the centre's own).
Where both leave the target outside the tail's workspace, the *planar anchor*, an exact
closed-form solution that exists for every target of the workspace, bounds the search: outer
joints on the segment from the criterion's choice to the anchor's are tried, the anchor
itself last; with joint ranges narrower than a full turn, quasi-random outer joints inside the
limits after that.  So every reachable target is found on full-turn ranges, and a target is
reported unreachable only outside the workspace ``hypot(r - a1, z) <= sum(a[1:])``, whose
distance is exact.  A few projected Gauss-Newton steps along the self-motion then improve the
criterion, each landing exactly on the solution set again (the tail re-solved in closed form).
Derivation: ``docs/long_modules.md``.

The solver is the compiled core's (``cpp/src/exact_long.cpp``, one target at a time, the batch a
loop over it with the GIL released); this module validates the options (one-line errors naming
each) and builds the :class:`~snakeik.ik.result.IKResult`.

References
----------
Omisore et al. (2017), Table 1 (2n links per module, twists +-pi/2), Eq. 14 (DH),
and its conclusion (n-link modules); ``docs/exact_solver.md`` (the 4-link tail).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.ik.exact import native
from snakeik.ik.exact.long_model import LongModel, long_model, long_unsupported_reason
from snakeik.ik.redundancy import min_clearance
from snakeik.ik.result import IKResult, Status
from snakeik.model.bounds import MAX_THREADS
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_TOL_MM, LINK_RADIUS_MM
from snakeik.model.validate import (
    as_per_target_joints,
    as_points,
    check_bool,
    check_choice,
    check_int,
    check_positive,
)
from snakeik.safety.meshes import MeshObstacle
from snakeik.safety.obstacles import Obstacles, Spheres

__all__ = ["LONG_CRITERIA", "LongOptions", "long_unsupported_reason", "parse_options", "solve_long"]

Array = NDArray[np.float64]

#: Redundancy criteria of :func:`solve_long`: the 4-link solver's three plus ``"bending"``
#: (least total bending, ``sum theta_i^2``: the snake as straight as the target allows).
LONG_CRITERIA = ("closest", "limits", "clearance", "bending")
#: Default refinement steps per criterion (the core's ``long_default_steps``).
DEFAULT_STEPS = {"closest": 3, "limits": 6, "clearance": 0, "bending": 6}
#: Most extra theta1 samples of the tail.
MAX_SAMPLES: int = _core.MAX_LONG_SAMPLES
_TOL_FLOOR_ULPS = 32
#: Longest module whose clearance to meshes the core measures (its chains of at most 33 points).
_MAX_MESH_LINKS = 32


@dataclass(frozen=True)
class LongOptions:
    """The options of :func:`solve_long`, validated once (:func:`parse_options`)."""

    criterion: str
    reference: Array  # (1, n) or (N, n) rad, as given (the core wraps it, or moves it into binding limits)
    steps: int
    samples: int
    centers: Array  # (m, 3) mm
    radii: Array  # (m,) mm
    link_radius: float
    has_obstacles: bool
    tol_mm: float
    meshes: tuple[MeshObstacle, ...] = ()  # compared by their fields' lower bounds, reported exactly
    mesh_frame: Array | None = None  # the base frame's pose in the meshes' frame (None: the same)
    bounded: bool = False  # a tracking loop's bounded work with binding limits (LongOptions::bounded)


def parse_options(
    m: LongModel,
    N: int,
    criterion: object = "closest",
    reference: ArrayLike | None = None,
    steps: object = None,
    samples: object = None,
    obstacles: object = None,
    link_radius: object = LINK_RADIUS_MM,
    tol_mm: object = EXACT_TOL_MM,
    bounded: object = False,
) -> LongOptions:
    """The options of :func:`solve_long` for ``N`` targets, validated (one-line errors naming each).

    Parameters
    ----------
    m : LongModel
        The chain's constants (:func:`snakeik.ik.exact.long_model.long_model`).
    N : int
        Number of targets (a per-target reference must have N rows).
    criterion, reference, steps, samples, obstacles, link_radius, tol_mm, bounded
        As for :func:`solve_long`.

    Returns
    -------
    LongOptions
        ``reference`` (1, n) or (N, n) rad, ``tol_mm`` lifted to the float64 floor where left at its
        default.
    """
    if not isinstance(criterion, str):
        raise TypeError(
            f"criterion must be a str, one of {list(LONG_CRITERIA)}, got {type(criterion).__name__}"
        )
    check_choice(criterion, LONG_CRITERIA, "criterion")
    floor = _TOL_FLOOR_ULPS * 2.0**-52 * max(m.scale, 1.0)
    if tol_mm is EXACT_TOL_MM:
        tol = max(EXACT_TOL_MM, floor)
    else:
        tol = check_positive(tol_mm, "tol_mm")  # type: ignore[arg-type]
        if tol < floor:
            raise ValueError(f"tol_mm must be >= {floor:.3g} mm for this robot (float64 floor), got {tol!r}")
    ref = np.zeros((1, m.n)) if reference is None else as_per_target_joints(reference, m.n, N, "reference")
    if steps is None:
        steps = DEFAULT_STEPS[criterion]
    nsteps = check_int(steps, "steps", minimum=0, maximum=1000)
    nsamples = 0 if samples is None else check_int(samples, "samples", minimum=0, maximum=MAX_SAMPLES)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)  # type: ignore[arg-type]
    if obstacles is None:
        if criterion == "clearance":
            raise ValueError(
                "criterion 'clearance' needs obstacles (snakeik.Spheres or (centers (m, 3), radii (m,)))"
            )
        centers, radii, has = np.empty((0, 3)), np.empty(0), False
        meshes: tuple[MeshObstacle, ...] = ()
        frame = None
    else:
        obs = Obstacles.coerce(obstacles, "obstacles")
        centers, radii, has = obs.spheres.centers, obs.spheres.radii, True
        meshes, frame = obs.meshes, obs.mesh_frame
        if meshes and m.n > _MAX_MESH_LINKS:
            raise ValueError(
                f"obstacles: meshes are measured for modules of at most {_MAX_MESH_LINKS} links, got {m.n}"
            )
    return LongOptions(
        criterion,
        ref,
        nsteps,
        nsamples,
        centers,
        radii,
        rho,
        has,
        tol,
        meshes,
        frame,
        check_bool(bounded, "bounded"),
    )


def solve_long(
    robot: Robot,
    targets: ArrayLike,
    *,
    criterion: str = "closest",
    reference: ArrayLike | None = None,
    steps: int | None = None,
    samples: int | None = None,
    obstacles: Spheres | tuple[ArrayLike, ArrayLike] | None = None,
    link_radius: float = LINK_RADIUS_MM,
    tol_mm: float = EXACT_TOL_MM,
    threads: int = 1,
    bounded: bool = False,
) -> IKResult:
    """Exact position IK for a lead module of ``2n >= 6`` links (6, 8, 10, 12, ... links).

    Parameters
    ----------
    robot : Robot
        An even number ``>= 6`` of links of the paper's joint structure (``d = 0``, twists
        ``+-pi/2``, any lengths with foldable planar segments, at most 64 links (32 with meshes);
        :func:`long_unsupported_reason` says what fails otherwise); base pose and
        insertion are ignored here (:func:`snakeik.solve` maps them).
    targets : array_like, shape (N, 3)
        Tip targets, mm, robot base frame.
    criterion : {"closest", "limits", "clearance", "bending"}
        Redundancy resolution: nearest ``reference`` (wrapped joint distance); nearest the
        middle of each joint range (normalised); the largest minimum clearance to
        ``obstacles`` (sampled, near-optimal); least total bending ``sum theta_i^2``.
    reference : array_like, shape (n,) or (N, n), optional
        Reference configuration(s), rad (default zeros).
    steps : int, optional
        Projected Gauss-Newton steps along the self-motion that improve the criterion
        (default 3 for "closest", 6 for "limits" and "bending", 0 for "clearance"); each
        lands exactly on the solution set again, a converged target stops early.
    samples : int, optional
        Extra evenly spaced theta1 candidates of the 4-link tail where its reference's
        theta1 and the offsets around it reach no exact branch (default 0).
    obstacles : Spheres or (centers (m, 3), radii (m,)), optional
        Spheres, mm, base frame; needed by "clearance"; when given the result's
        ``extras["min_clearance_mm"]`` holds each solution's clearance.
    link_radius : float
        Capsule radius of every link for clearances, mm.
    tol_mm : float
        Tip error (mm) at or below which a target is reached (default 1e-6 mm).
    threads : int
        Threads the compiled core splits a batch over (1, the default: the calling thread; 0: one per
        hardware thread; at most ``snakeik.model.bounds.MAX_THREADS``); the answers do not depend on it.
    bounded : bool
        A tracking loop's bounded work with joint ranges narrower than a full turn (what
        :class:`snakeik.motion.Teleop` asks for): where the Newton start from the reference misses (the
        tail's near candidates only), up to 40 projected Levenberg-Marquardt steps from the reference
        instead of the segment to the anchor and the sampled search, also for targets outside the
        workspace; a reachable target far from the reference may then be answered by a nearer point
        (UNREACHABLE).  No effect on full-turn ranges.

    Returns
    -------
    IKResult
        ``method="exact"``; ``status`` REACHED or UNREACHABLE; ``error_mm = |fk(q) - target|``
        (every reached target to 1e-9 mm by design).  For a target outside the workspace
        ``q`` is the straight pose aimed at it and ``error_mm`` the exact distance to the
        workspace, ``hypot(r - a1, z) - sum(a[1:])``, for full-turn joints (with binding
        limits the nearest point found, an upper bound).  ``extras``: ``nearest_point``
        (N, 3) mm, ``workspace_gap_mm`` (N,) (the signed closed-form distance, negative
        inside), ``polished`` (N,) bool (Newton steps on the actual robot were taken: typed
        twists or rounding), ``min_clearance_mm`` with obstacles.

    References
    ----------
    ``docs/long_modules.md``; Omisore et al. (2017), Table 1 and the conclusion.
    """
    m = long_model(robot)
    p = as_points(targets, "targets").reshape(-1, 3)
    N = p.shape[0]
    opts = parse_options(m, N, criterion, reference, steps, samples, obstacles, link_radius, tol_mm, bounded)
    nthreads = check_int(threads, "threads", minimum=0, maximum=MAX_THREADS)
    q, tip, err, status, gap, polished = native.solve_long(
        robot,
        p,
        opts.reference,
        opts.criterion,
        opts.steps,
        opts.samples,
        opts.tol_mm,
        nthreads,
        opts.centers if opts.criterion == "clearance" else np.empty((0, 3)),
        opts.radii if opts.criterion == "clearance" else np.empty(0),
        opts.link_radius,
        opts.meshes if opts.criterion == "clearance" else (),
        opts.mesh_frame,
        opts.bounded,
    )
    extras: dict[str, np.ndarray] = {
        "nearest_point": tip.copy(),
        "workspace_gap_mm": gap,
        "polished": polished,
    }
    if opts.has_obstacles:
        extras["min_clearance_mm"] = min_clearance(
            m.origin, q, opts.centers, opts.radii, opts.link_radius, opts.meshes, opts.mesh_frame
        )
    return IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=status == Status.REACHED,
        status=status,
        iterations=np.ones(N, dtype=np.int64),
        method="exact",
        tolerance_mm=opts.tol_mm,
        extras=extras,
    )
