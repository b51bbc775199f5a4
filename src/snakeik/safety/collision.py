"""Collision detection between the links of a chain and obstacles (spheres and meshes).

Two detectors, both vectorized over any leading batch of configurations:

``"capsule"`` (default, exact)
    Each link is a capsule: the segment between consecutive joint points
    (:func:`snakeik.fk_joints`) swept by a ball of radius ``link_radius`` (mm).
    Its signed clearance to a sphere is the distance between the surfaces,
    negative when they overlap (:func:`snakeik.model.geometry.capsule_sphere_clearance`).  Against a
    mesh (:class:`~snakeik.safety.meshes.MeshObstacle`) it is ``min over the link's axis of the signed
    distance - link_radius``: the gap when clear, minus the axis's deepest penetration when not
    (exact; ``tolerance_mm > 0`` takes the fast conservative path, never above the exact value).

``"paper"`` (the paper's Eq. 16, as printed)
    Each link ``l`` is circumscribed by a circle of radius ``r_l`` equal to its
    length, each obstacle ``k`` by its sphere of radius ``d_k``; the pair is flagged
    (``PoC = 1``) when ``|k - l'| - r_l <= d_k``, where ``l'`` is the "centre point
    of circumscription" of the link.  The paper does not say where that center
    is.  Our reading (``center="joint"``, the default): the circle is the one the
    link sweeps about its own joint axis ("collision ... is analyzed based on
    individual rotation axis of each link"), so its center is the link's base
    joint ``O_{l-1}`` and its radius the link length -- the smallest circle centered
    on the joint that holds the whole link.  ``center="midpoint"`` (circle centered
    on the middle of the link, same radius) is offered for comparison.  The test is
    a distance between centers, so in 3-D it is a ball-ball test.

A contact (clearance exactly 0, or equality in Eq. 16) counts as a collision.

References
----------
Omisore et al. (2017), "Safety mechanism of the proposed IK method", Eq. 16.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.geometry import capsule_sphere_clearance, norm_last
from snakeik.model.kinematics import fk_joints
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import LINK_RADIUS_MM
from snakeik.model.validate import as_joints, check_choice, check_positive
from snakeik.safety.obstacles import Obstacles, ObstaclesLike, Spheres

__all__ = [
    "DETECTORS",
    "PAPER_CENTERS",
    "CollisionReport",
    "PaperCircles",
    "check_collisions",
    "link_clearance",
    "paper_circles",
    "paper_poc",
]

#: Detector names accepted by :func:`check_collisions`.
DETECTORS = ("capsule", "paper")
#: Readings of Eq. 16's "centre point of circumscription" of a link (``center=`` values):
#: ``"joint"``, the link's base joint (default); ``"midpoint"``, the middle of the link.
PAPER_CENTERS = ("joint", "midpoint")


def _link_lengths(robot: Robot) -> NDArray[np.float64]:
    # |O_l - O_{l-1}| for standard DH with d along the previous z and a along the new x
    return np.hypot(robot.a, robot.d)


def link_clearance(
    robot: Robot,
    q: ArrayLike,
    obstacles: ObstaclesLike | Obstacles,
    *,
    link_radius: float = LINK_RADIUS_MM,
    tolerance_mm: float = 0.0,
) -> NDArray[np.float64]:
    """Signed clearance between every link capsule and every obstacle.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles, rad.
    obstacles : Spheres, Obstacles, MeshObstacle, a scene, or (centers (m, 3), radii (m,))
        Obstacles, mm.
    link_radius : float
        Capsule radius of every link, mm (>= 0).
    tolerance_mm : float
        Meshes only: 0 exact, > 0 the fast conservative path (at most this much below exact), mm.

    Returns
    -------
    clearance_mm : ndarray, shape (..., n, m)
        Surface-to-surface distance, mm; negative means the link enters the obstacle.  Columns:
        the spheres, then the meshes.
    """
    robot = check_robot(robot)
    obs = Obstacles.coerce(obstacles)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)
    tol = check_positive(tolerance_mm, "tolerance_mm", allow_zero=True)
    return _clearance(fk_joints(robot, q), obs, rho, tol)


def _clearance(pts: NDArray[np.float64], obs: Obstacles, rho: float, tol: float) -> NDArray[np.float64]:
    # (..., n + 1, 3) joint points -> (..., n, m): spheres in closed form, meshes through the core
    sph = capsule_sphere_clearance(pts, obs.spheres.centers, obs.spheres.radii, rho)
    if not obs.meshes:
        return sph
    at = obs.mesh_points(pts)
    cols = [m.capsule_clearance(at, rho, tolerance_mm=tol)[..., None] for m in obs.meshes]
    return np.concatenate([sph, *cols], axis=-1)


@dataclass(frozen=True)
class PaperCircles:
    """The circumscribing circles of Eq. 16, one per link.

    Parameters
    ----------
    centers : ndarray, shape (..., n, 3)
        Circle centers ``l'``, mm.
    radii : ndarray, shape (n,)
        Circle radii ``r_l`` = link lengths, mm.
    """

    centers: NDArray[np.float64]
    radii: NDArray[np.float64]


def paper_circles(robot: Robot, q: ArrayLike, *, center: str = "joint") -> PaperCircles:
    """The circumscribing circles of Eq. 16: centers ``l'`` and radii ``r_l``.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles, rad.
    center : {"joint", "midpoint"}
        Where the circle of each link is centered (see the module docstring).

    Returns
    -------
    PaperCircles
        ``centers (..., n, 3)`` and ``radii (n,)``, mm.

    References
    ----------
    Omisore et al. (2017), Eq. 16.
    """
    robot = check_robot(robot)
    check_choice(center, PAPER_CENTERS, "center")
    pts = fk_joints(robot, q)
    c = pts[..., :-1, :] if center == "joint" else 0.5 * (pts[..., :-1, :] + pts[..., 1:, :])
    return PaperCircles(centers=c, radii=_link_lengths(robot))


def paper_poc(
    robot: Robot, q: ArrayLike, obstacles: ObstaclesLike, *, center: str = "joint"
) -> NDArray[np.bool_]:
    """Eq. 16: probability-of-collision flags per link-obstacle pair.

    ``PoC_{l-k} = 1`` if ``|k - l'| - r_l <= d_k`` else ``0``.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles, rad.
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Obstacles (centers ``k``, radii ``d_k``), mm.
    center : {"joint", "midpoint"}
        Reading of the link's circle center ``l'``.

    Returns
    -------
    poc : ndarray of bool, shape (..., n, m)
        ``True`` where Eq. 16 flags the pair.

    References
    ----------
    Omisore et al. (2017), Eq. 16.
    """
    return _paper_margin(robot, q, Spheres.coerce(obstacles), center) <= 0.0


def _paper_margin(robot: Robot, q: ArrayLike, spheres: Spheres, center: str) -> NDArray[np.float64]:
    # |k - l'| - r_l - d_k (mm); Eq. 16 flags where this is <= 0
    circles = paper_circles(robot, q, center=center)
    dist = norm_last(spheres.centers - circles.centers[..., :, None, :])
    margin: NDArray[np.float64] = dist - circles.radii[:, None] - spheres.radii
    return margin


@dataclass(frozen=True, eq=False)
class CollisionReport:
    """Per link-obstacle collision test of a batch of configurations.

    Parameters
    ----------
    clearance_mm : ndarray, shape (..., n, m)
        ``"capsule"``: signed surface distance, mm.  ``"paper"``: the margin of
        Eq. 16, ``|k - l'| - r_l - d_k`` in mm (flagged where <= 0); it is not a
        physical distance.
    collides : ndarray of bool, shape (..., n, m)
        The pair is in contact or overlapping (``clearance_mm <= margin_mm``).
    detector : str
        ``"capsule"`` or ``"paper"``.
    link_radius : float
        Capsule radius used, mm (``"capsule"`` only; 0 for ``"paper"``).
    names : tuple of str
        Obstacle names, one per sphere.
    """

    clearance_mm: NDArray[np.float64]
    collides: NDArray[np.bool_]
    detector: str
    link_radius: float
    names: tuple[str, ...]

    @property
    def any(self) -> NDArray[np.bool_]:
        """Whether any pair collides, shape (...)."""
        out: NDArray[np.bool_] = np.any(self.collides, axis=(-2, -1))
        return out

    @property
    def min_clearance_mm(self) -> NDArray[np.float64]:
        """Smallest clearance over all pairs, shape (...), mm (``inf`` without obstacles)."""
        if self.clearance_mm.shape[-1] == 0:
            return np.full(self.clearance_mm.shape[:-2], np.inf)
        out: NDArray[np.float64] = self.clearance_mm.min(axis=(-2, -1))
        return out

    @property
    def clearance(self) -> NDArray[np.float64]:
        """Deprecated alias of :attr:`clearance_mm`."""
        warnings.warn(
            "CollisionReport.clearance is deprecated, use clearance_mm", DeprecationWarning, stacklevel=2
        )
        return self.clearance_mm

    @property
    def min_clearance(self) -> NDArray[np.float64]:
        """Deprecated alias of :attr:`min_clearance_mm`."""
        warnings.warn(
            "CollisionReport.min_clearance is deprecated, use min_clearance_mm",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.min_clearance_mm

    def pairs(self, index: int | tuple[int, ...] = ()) -> list[tuple[int, str]]:
        """Colliding pairs of one configuration.

        Parameters
        ----------
        index : int or tuple of int
            Batch index of the configuration (``()`` for an unbatched report).

        Returns
        -------
        list of (int, str)
            ``(link number (1-based), obstacle name)`` of each colliding pair.

        Raises
        ------
        ValueError
            If ``index`` does not select exactly one configuration.
        """
        flags = np.asarray(self.collides[index])
        if flags.ndim != 2:
            raise ValueError(f"index must select one configuration, got flags of shape {flags.shape}")
        return [(int(i) + 1, self.names[int(k)]) for i, k in zip(*np.nonzero(flags), strict=True)]


def check_collisions(
    robot: Robot,
    q: ArrayLike,
    obstacles: ObstaclesLike | Obstacles,
    *,
    detector: str = "capsule",
    link_radius: float = LINK_RADIUS_MM,
    center: str = "joint",
    margin_mm: float = 0.0,
    tolerance_mm: float = 0.0,
) -> CollisionReport:
    """Test configurations against obstacles with the chosen detector.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles, rad.
    obstacles : Spheres, Obstacles, MeshObstacle, a scene, or (centers (m, 3), radii (m,))
        Obstacles, mm: spheres and meshes (the columns of the report: spheres, then meshes).
    detector : {"capsule", "paper"}
        Exact capsule test (default) or the paper's Eq. 16 (spheres only).
    link_radius : float
        Capsule radius of every link, mm (``"capsule"`` only).
    center : {"joint", "midpoint"}
        Eq. 16's circle center (``"paper"`` only): the link's base joint or its middle.
    margin_mm : float
        Safety margin, mm (>= 0): a pair whose clearance is <= this collides.
    tolerance_mm : float
        Meshes only: 0 exact (default); > 0 the fast conservative path, at most this much below
        the exact clearance and never above it, mm.

    Returns
    -------
    CollisionReport
        Clearances and flags, shape ``(..., n, m)``.

    Raises
    ------
    ValueError
        For an unknown ``detector`` or ``center``, a negative ``link_radius`` or
        ``margin_mm``, or ``q`` of the wrong shape.
    TypeError
        If ``obstacles`` is not a :class:`Spheres` or ``(centers, radii)``.
    MeshesNotSupported
        For ``detector="paper"`` with mesh obstacles (Eq. 16 is written for spheres).

    References
    ----------
    Omisore et al. (2017), Eq. 16, for ``detector="paper"``.

    Examples
    --------
    >>> import numpy as np, snakeik
    >>> from snakeik.safety.collision import check_collisions
    >>> robot = snakeik.preset("paper-4link")
    >>> rep = check_collisions(robot, np.zeros(4), ([[40.0, 0.0, 0.0]], [5.0]), link_radius=3.0)
    >>> rep.pairs(), float(rep.min_clearance_mm)
    ([(2, 'obstacle1')], -8.0)
    """
    robot = check_robot(robot)
    check_choice(detector, DETECTORS, "detector")
    check_choice(center, PAPER_CENTERS, "center")
    margin = check_positive(margin_mm, "margin_mm", allow_zero=True)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)
    tol = check_positive(tolerance_mm, "tolerance_mm", allow_zero=True)
    obs = Obstacles.coerce(obstacles)
    q = as_joints(q, robot.n, "q")
    if detector == "capsule":
        clr = _clearance(fk_joints(robot, q), obs, rho, tol)
    else:
        clr = _paper_margin(robot, q, Spheres.coerce(obs), center)
        rho = 0.0
    return CollisionReport(
        clearance_mm=clr, collides=clr <= margin, detector=detector, link_radius=rho, names=obs.names
    )
