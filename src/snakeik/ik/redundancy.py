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

All functions are vectorized over leading axes.  Angles rad, lengths mm.
"""

from __future__ import annotations

import math

import numpy as np

from snakeik.model.geometry import capsule_sphere_clearance
from snakeik.model.kinematics import fk_joints
from snakeik.model.robot import Robot

__all__ = [
    "CRITERIA",
    "criterion_cost",
    "fit_into_limits",
    "joint_distance",
    "limit_violation",
    "limits_cost",
    "min_clearance",
    "wrap_angle",
]

#: Criterion names accepted by the exact solver.
CRITERIA = ("closest", "limits", "clearance")

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle):
    """Angles wrapped into [-pi, pi), rad."""
    a = np.asarray(angle, dtype=float)
    # floor is several times faster than np.remainder on floats
    return a - _TWO_PI * np.floor((a + math.pi) * (1.0 / _TWO_PI))


def joint_distance(q, reference) -> np.ndarray:
    """Wrapped joint-space distance ``sqrt(sum wrap(q - reference)^2)``, rad.

    Parameters
    ----------
    q, reference : array_like, shape (..., n)
        Broadcast against each other.

    Returns
    -------
    dist : ndarray, shape (...)
    """
    d = wrap_angle(np.asarray(q) - np.asarray(reference))
    return np.sqrt(np.einsum("...i,...i->...", d, d))


def limit_violation(q, limits) -> np.ndarray:
    """Largest amount (rad) by which any joint of ``q (..., n)`` leaves ``limits (n, 2)``; 0 inside."""
    lim = np.asarray(limits, dtype=float)
    q = np.asarray(q, dtype=float)
    over = np.maximum(np.maximum(lim[:, 0] - q, q - lim[:, 1]), 0.0)
    return over.max(axis=-1)


def fit_into_limits(q, limits, reference=None):
    """The representative ``q + 2 pi k`` of each angle that lies inside its limits.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Angles, rad (any representative).
    limits : array_like, shape (n, 2)
        Joint ranges, rad (any width; ranges wider than a full turn hold several
        representatives).
    reference : array_like, broadcastable to q, optional
        Start from the representative nearest to ``reference`` instead of the one in
        [-pi, pi) (used by the "closest" criterion on ranges wider than a full turn).

    Returns
    -------
    ndarray, shape (..., n)
        The starting representative when it is inside the limits, otherwise the
        nearest one inside; where no representative is inside (a range narrower
        than a full turn), the one that leaves the range least.
    """
    lim = np.asarray(limits, dtype=float)
    lo, hi = lim[:, 0], lim[:, 1]
    if reference is None:
        q = wrap_angle(q)
    else:
        ref = np.asarray(reference, dtype=float)
        q = ref + wrap_angle(np.asarray(q, dtype=float) - ref)
    lo, hi = np.broadcast_to(lo, q.shape), np.broadcast_to(hi, q.shape)
    out = (q < lo) | (q > hi)
    if not out.any():
        return q
    v, lo, hi = q[out], lo[out], hi[out]
    with np.errstate(invalid="ignore"):
        # below lo: the smallest representative >= lo; above hi: the largest <= hi
        up = v + _TWO_PI * np.ceil((lo - v) * (1.0 / _TWO_PI))
        down = v - _TWO_PI * np.ceil((v - hi) * (1.0 / _TWO_PI))
    # no representative inside: keep the one that leaves the range least
    up = np.where((up > hi) & (lo - (up - _TWO_PI) < up - hi), up - _TWO_PI, up)
    down = np.where((down < lo) & (down + _TWO_PI - hi < lo - down), down + _TWO_PI, down)
    q = q.copy()
    q[out] = np.where(v < lo, up, down)
    return q


def limits_cost(q, limits) -> np.ndarray:
    """Normalised squared distance from the middle of each joint range (0 at the middle, n at the limits).

    Joints with an unbounded range contribute nothing.
    """
    lim = np.asarray(limits, dtype=float)
    finite = np.isfinite(lim).all(axis=1)
    mid = np.where(finite, lim.mean(axis=1), 0.0)
    half = np.where(finite, np.maximum(0.5 * (lim[:, 1] - lim[:, 0]), 1e-12), 1.0)
    z = np.where(finite, (np.asarray(q) - mid) / half, 0.0)
    return np.einsum("...i,...i->...", z, z)


def min_clearance(robot: Robot, q, centers, radii, link_radius: float) -> np.ndarray:
    """Smallest capsule-sphere clearance (mm) over links and spheres, shape ``q.shape[:-1]``.

    ``+inf`` when there are no spheres.
    """
    q = np.asarray(q, dtype=float)
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    if c.shape[0] == 0:
        return np.full(q.shape[:-1], np.inf)
    pts = fk_joints(robot, q)
    clr = capsule_sphere_clearance(pts, c, radii, link_radius)
    return clr.min(axis=(-2, -1))


def criterion_cost(criterion: str, q, reference, limits, clearance=None) -> np.ndarray:
    """Cost to minimise for ``criterion`` over candidates ``q (..., n)``.

    Parameters
    ----------
    criterion : {"closest", "limits", "clearance"}
    q : ndarray, shape (..., n)
        Candidate configurations, rad.
    reference : ndarray, broadcastable to q
        Reference configuration, rad.
    limits : ndarray, shape (n, 2)
    clearance : ndarray, shape (...), optional
        Minimum clearance (mm) of each candidate; required for ``"clearance"``.
    """
    dist = joint_distance(q, reference)
    if criterion == "closest":
        return dist
    if criterion == "limits":
        return limits_cost(q, limits) + 1e-9 * dist
    if criterion == "clearance":
        # maximise clearance; among (numerically) equal clearances prefer the reference
        return -np.asarray(clearance) + 1e-6 * dist
    raise ValueError(f"criterion must be one of {list(CRITERIA)}, got {criterion!r}")
