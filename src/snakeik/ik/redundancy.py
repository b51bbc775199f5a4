"""Redundancy-resolution criteria: how to pick one configuration from a self-motion family.

The 4-link lead module has one redundant degree of freedom (theta1 sweeps a
family of exact solutions, see ``docs/exact_solver.md``); the 2-link module has
discrete branches.  A criterion scores candidate configurations; the exact
solver keeps the best valid one.  This realises the paper's future work,
"automatic selection of optimal joint configuration on run-time".

* ``"closest"``   -- smallest wrapped joint-space distance to a reference (smooth
  trajectories: no branch jumps);
* ``"limits"``    -- inside the joint limits, as near the middle of each range as
  possible (normalised squared distance);
* ``"clearance"`` -- largest minimum capsule-sphere clearance to spherical
  obstacles (ties broken by closeness to the reference).

All functions are vectorized over leading axes.  Angles rad, lengths mm.  Angles
are wrapped by the one :func:`snakeik.model.angles.wrap_angle`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.frames import points_to_world
from snakeik.model.angles import TWO_PI, wrap_angle
from snakeik.model.geometry import capsule_sphere_clearance
from snakeik.model.kinematics import fk_joints
from snakeik.model.robot import Robot

if TYPE_CHECKING:
    from snakeik.safety.meshes import MeshObstacle

__all__ = [
    "CRITERIA",
    "criterion_cost",
    "fit_into_limits",
    "joint_distance",
    "limit_violation",
    "limits_cost",
    "min_clearance",
]

#: Criterion names accepted by the exact solver.
CRITERIA = ("closest", "limits", "clearance")

#: Weight of the joint distance that breaks ties of the "limits" criterion (cost units per rad).
_LIMITS_TIE_WEIGHT = 1e-9
#: Weight of the joint distance that breaks ties of the "clearance" criterion (mm per rad).
_CLEARANCE_TIE_WEIGHT = 1e-6
#: Smallest half-width of a joint range in :func:`limits_cost`, rad (a zero-width range stays finite).
_MIN_HALF_RANGE_RAD = 1e-12

_INV_TWO_PI = 1.0 / TWO_PI


def joint_distance(q: ArrayLike, reference: ArrayLike) -> NDArray[np.float64]:
    """Wrapped joint-space distance ``sqrt(sum wrap(q - reference)^2)``, rad.

    Parameters
    ----------
    q, reference : array_like, shape (..., n)
        Joint angles, rad; broadcast against each other.

    Returns
    -------
    dist : ndarray, shape (...)
        Distance, rad, every joint difference wrapped into [-pi, pi).
    """
    d = wrap_angle(np.asarray(q) - np.asarray(reference))
    return np.sqrt(np.einsum("...i,...i->...", d, d))


def limit_violation(q: ArrayLike, limits: ArrayLike) -> NDArray[np.float64]:
    """Largest amount by which any joint leaves its limits; 0 inside.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Joint angles, rad (taken as given, not wrapped).
    limits : array_like, shape (n, 2)
        Joint ranges ``[lo, hi]``, rad.

    Returns
    -------
    violation : ndarray, shape (...)
        ``max_i max(lo_i - q_i, q_i - hi_i, 0)``, rad.
    """
    lim = np.asarray(limits, dtype=float)
    qa = np.asarray(q, dtype=float)
    over = np.maximum(np.maximum(lim[:, 0] - qa, qa - lim[:, 1]), 0.0)
    return np.asarray(over.max(axis=-1), dtype=np.float64)


def fit_into_limits(
    q: ArrayLike, limits: ArrayLike, reference: ArrayLike | None = None
) -> NDArray[np.float64]:
    """The representative ``q + 2 pi k`` of each angle that lies inside its limits.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Angles, rad (any representative).
    limits : array_like, shape (n, 2)
        Joint ranges, rad (any width; ranges wider than a full turn hold several
        representatives).
    reference : array_like, broadcastable to q, optional
        Start from the representative nearest to ``reference`` (rad) instead of the
        one in [-pi, pi) (used by the "closest" criterion on ranges wider than a
        full turn).

    Returns
    -------
    ndarray, shape (..., n)
        The starting representative when it is inside the limits, otherwise the
        nearest one inside; where no representative is inside (a range narrower
        than a full turn), the one that leaves the range least.  Rad.
    """
    lim = np.asarray(limits, dtype=float)
    qa = np.asarray(q, dtype=float)
    if reference is None:
        qa = wrap_angle(qa)
    else:
        ref = np.asarray(reference, dtype=float)
        qa = ref + wrap_angle(qa - ref)
    lo = np.broadcast_to(lim[:, 0], qa.shape)
    hi = np.broadcast_to(lim[:, 1], qa.shape)
    out = (qa < lo) | (qa > hi)
    if not out.any():
        return qa
    qa = qa.copy()
    qa[out] = _representative_inside(qa[out], lo[out], hi[out])
    return qa


def _representative_inside(
    v: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> NDArray[np.float64]:
    """For angles ``v (k,)`` outside ``[lo, hi] (k,)``: the representative inside, or the least outside."""
    with np.errstate(invalid="ignore"):
        # below lo: the smallest representative >= lo; above hi: the largest <= hi
        up = v + TWO_PI * np.ceil((lo - v) * _INV_TWO_PI)
        down = v - TWO_PI * np.ceil((v - hi) * _INV_TWO_PI)
    # no representative inside: keep the one that leaves the range least
    up = np.where((up > hi) & (lo - (up - TWO_PI) < up - hi), up - TWO_PI, up)
    down = np.where((down < lo) & (down + TWO_PI - hi < lo - down), down + TWO_PI, down)
    return np.where(v < lo, up, down)


def limits_cost(q: ArrayLike, limits: ArrayLike) -> NDArray[np.float64]:
    """Normalised squared distance from the middle of each joint range.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Joint angles, rad.
    limits : array_like, shape (n, 2)
        Joint ranges, rad; joints with an unbounded (infinite) range contribute nothing.

    Returns
    -------
    cost : ndarray, shape (...)
        ``sum_i ((q_i - mid_i) / half_i)^2``, dimensionless: 0 at the middle of every
        range, n with every joint at a limit.
    """
    lim = np.asarray(limits, dtype=float)
    finite = np.isfinite(lim).all(axis=1)
    mid = np.where(finite, lim.mean(axis=1), 0.0)
    half = np.where(finite, np.maximum(0.5 * (lim[:, 1] - lim[:, 0]), _MIN_HALF_RANGE_RAD), 1.0)
    z = np.where(finite, (np.asarray(q) - mid) / half, 0.0)
    return np.einsum("...i,...i->...", z, z)


def min_clearance(
    robot: Robot,
    q: ArrayLike,
    centers: ArrayLike,
    radii: ArrayLike,
    link_radius: float,
    meshes: Sequence[MeshObstacle] = (),
    mesh_frame: NDArray[np.float64] | None = None,
    *,
    bound: bool = False,
) -> NDArray[np.float64]:
    """Smallest capsule clearance over the links and the spheres (and meshes).

    Parameters
    ----------
    robot : Robot
        The chain whose links are the capsules (base pose and insertion honoured).
    q : array_like, shape (..., n)
        Joint angles, rad.
    centers : array_like, shape (m, 3)
        Sphere centers, mm, world frame.
    radii : array_like, shape (m,)
        Sphere radii, mm.
    link_radius : float
        Capsule radius of every link, mm.
    meshes : sequence of MeshObstacle
        Mesh obstacles: the minimum is exact (the links measured exactly in the order of cheap lower
        bounds until no bound is below the least exact value).
    mesh_frame : ndarray, shape (4, 4), optional
        The robot's frame in the meshes' frame (None: the same), mm.
    bound : bool
        Meshes by their distance fields' lower bounds where those are within the field's band, and by
        the tree within 0.1 mm beyond it (a search comparing many candidates); never above the exact
        clearance.


    Returns
    -------
    clearance_mm : ndarray, shape (...)
        Smallest signed surface distance, mm (negative: penetration); ``+inf`` when
        there are no obstacles.
    """
    qa = np.asarray(q, dtype=float)
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    out = np.full(qa.shape[:-1], np.inf)
    if c.shape[0] == 0 and not meshes:
        return out
    pts = fk_joints(robot, qa)
    if c.shape[0]:
        out = np.asarray(
            capsule_sphere_clearance(pts, c, radii, link_radius).min(axis=(-2, -1)), dtype=np.float64
        )
    if meshes and mesh_frame is not None:
        pts = points_to_world(pts, mesh_frame)
    if not meshes:
        return out
    links = np.stack([pts[..., :-1, :], pts[..., 1:, :]], axis=-2)  # (..., n, 2, 3)
    if bound:  # a search's scores: beyond the band the tree within 0.1 mm
        lower = np.stack([_mesh_lower(m, pts, links, link_radius, 0.0) for m in meshes], axis=-1)
        return np.minimum(out, lower.min(axis=(-2, -1)))
    lower = np.stack([_mesh_lower(m, pts, links, link_radius, 0.1) for m in meshes], axis=-1)  # (..., n, M)
    # the exact minimum: the links in order of their lower bounds, each measured exactly until the next
    # lower bound is no longer below the least exact value found (usually one or two links per pose)
    flat_lb = lower.reshape(-1, lower.shape[-2] * lower.shape[-1])
    flat_links = links.reshape(-1, links.shape[-3], 2, 3)
    order = np.argsort(flat_lb, axis=1)
    best = np.full(len(flat_lb), np.inf)
    rows = np.arange(len(flat_lb))
    n_meshes = lower.shape[-1]
    for k in range(order.shape[1]):
        idx = order[rows, k]
        todo = flat_lb[rows, idx] < best[rows]
        rows, idx = rows[todo], idx[todo]
        if rows.size == 0:
            break
        link, which = idx // n_meshes, idx % n_meshes
        for j in np.unique(which):
            sel = which == j
            exact_j = meshes[j].capsule_clearance(flat_links[rows[sel], link[sel]], link_radius)[:, 0]
            best[rows[sel]] = np.minimum(best[rows[sel]], exact_j)
    return np.minimum(out, best.reshape(out.shape))


def _mesh_lower(
    mesh: MeshObstacle,
    pts: NDArray[np.float64],
    links: NDArray[np.float64],
    link_radius: float,
    relative: float,
) -> NDArray[np.float64]:
    """Lower bounds of every link's clearance to a mesh: its field's, and beyond the field's band the
    larger of that and the tree's within 0.1 mm + ``relative`` times the distance, mm, shape (..., n)."""
    clr = mesh.capsule_lower_bound(pts, link_radius)
    far = clr > mesh.field.band_mm - mesh.field.error_mm - link_radius  # the field may be loose there
    if far.any():
        tree = mesh.capsule_clearance(links[far], link_radius, tolerance_mm=0.1, relative=relative)[:, 0]
        clr[far] = np.maximum(clr[far], tree)
    return clr


def criterion_cost(
    criterion: str,
    q: ArrayLike,
    reference: ArrayLike,
    limits: ArrayLike,
    clearance_mm: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Cost to minimise for ``criterion`` over candidate configurations.

    Parameters
    ----------
    criterion : {"closest", "limits", "clearance"}
        The criterion (:data:`CRITERIA`).
    q : array_like, shape (..., n)
        Candidate configurations, rad.
    reference : array_like, broadcastable to q
        Reference configuration, rad.
    limits : array_like, shape (n, 2)
        Joint ranges, rad.
    clearance_mm : array_like, shape (...), optional
        Minimum clearance of each candidate, mm (:func:`min_clearance`); required
        for ``"clearance"``.

    Returns
    -------
    cost : ndarray, shape (...)
        ``"closest"``: :func:`joint_distance`, rad; ``"limits"``: :func:`limits_cost`;
        ``"clearance"``: minus the clearance, mm.  The two last ones break ties by
        a tiny multiple of the joint distance to ``reference``.

    Raises
    ------
    ValueError
        For an unknown ``criterion``, or ``"clearance"`` without ``clearance_mm``.
    """
    dist = joint_distance(q, reference)
    if criterion == "closest":
        return dist
    if criterion == "limits":
        return limits_cost(q, limits) + _LIMITS_TIE_WEIGHT * dist
    if criterion == "clearance":
        if clearance_mm is None:
            raise ValueError('criterion "clearance" needs clearance_mm (the clearance of each candidate, mm)')
        # maximise clearance; among (numerically) equal clearances prefer the reference
        return -np.asarray(clearance_mm, dtype=float) + _CLEARANCE_TIE_WEIGHT * dist
    raise ValueError(f"criterion must be one of {list(CRITERIA)}, got {criterion!r}")
