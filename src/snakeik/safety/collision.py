"""Collision detection between the links of a chain and spherical organs.

Two detectors, both vectorized over any leading batch of configurations:

``"capsule"`` (default, exact)
    Each link is a capsule: the segment between consecutive joint points
    (:func:`snakeik.fk_joints`) swept by a ball of radius ``link_radius`` (mm).
    Its signed clearance to a sphere is the distance between the surfaces,
    negative when they overlap (:func:`snakeik.model.geometry.capsule_sphere_clearance`).

``"paper"`` (the paper's Eq. 16, as printed)
    Each link ``l`` is circumscribed by a circle of radius ``r_l`` equal to its
    length, each organ ``k`` by its sphere of radius ``d_k``; the pair is flagged
    (``PoC = 1``) when ``|k - l'| - r_l <= d_k``, where ``l'`` is the "centre point
    of circumscription" of the link.  The paper does not say where that centre
    is.  Our reading (``centre="joint"``, the default): the circle is the one the
    link sweeps about its own joint axis ("collision ... is analyzed based on
    individual rotation axis of each link"), so its centre is the link's base
    joint ``O_{l-1}`` and its radius the link length -- the smallest circle centred
    on the joint that holds the whole link.  ``centre="midpoint"`` (circle centred
    on the middle of the link, same radius) is offered for comparison.  The test is
    a distance between centres, so in 3-D it is a ball-ball test.

A contact (clearance exactly 0, or equality in Eq. 16) counts as a collision.

References
----------
Omisore et al. (2017), "Safety mechanism of the proposed IK method", Eq. 16.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snakeik.model.geometry import capsule_sphere_clearance
from snakeik.model.kinematics import _check_robot, fk_joints
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LINK_RADIUS_MM
from snakeik.model.validate import as_joints, check_choice, check_positive
from snakeik.safety.obstacles import Spheres

__all__ = [
    "DETECTORS",
    "PAPER_CENTRES",
    "CollisionReport",
    "check_collisions",
    "detector_confusion",
    "link_clearance",
    "paper_circles",
    "paper_poc",
]

#: Detector names accepted by :func:`check_collisions`.
DETECTORS = ("capsule", "paper")
#: Readings of Eq. 16's "centre point of circumscription" of a link.
PAPER_CENTRES = ("joint", "midpoint")


def _link_lengths(robot: Robot) -> np.ndarray:
    # |O_l - O_{l-1}| for standard DH with d along the previous z and a along the new x
    return np.hypot(robot.a, robot.d)


def link_clearance(robot: Robot, q, obstacles, *, link_radius: float = LINK_RADIUS_MM) -> np.ndarray:
    """Signed clearance (mm) between every link capsule and every organ.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles, rad.
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Organs, mm.
    link_radius : float
        Capsule radius of every link, mm (>= 0).

    Returns
    -------
    clearance : ndarray, shape (..., n, m)
        Surface-to-surface distance, mm; negative means the link enters the organ.
    """
    robot = _check_robot(robot)
    organs = Spheres.coerce(obstacles)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)
    pts = fk_joints(robot, q)
    return capsule_sphere_clearance(pts, organs.centers, organs.radii, rho)


def paper_circles(robot: Robot, q, *, centre: str = "joint") -> tuple[np.ndarray, np.ndarray]:
    """The circumscribing circles of Eq. 16: centres ``l'`` and radii ``r_l``.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles, rad.
    centre : {"joint", "midpoint"}
        Where the circle of each link is centred (see the module docstring).

    Returns
    -------
    centres : ndarray, shape (..., n, 3)
        Circle centres, mm.
    radii : ndarray, shape (n,)
        Circle radii = link lengths, mm.
    """
    robot = _check_robot(robot)
    check_choice(centre, PAPER_CENTRES, "centre")
    pts = fk_joints(robot, q)
    if centre == "joint":
        c = pts[..., :-1, :]
    else:
        c = 0.5 * (pts[..., :-1, :] + pts[..., 1:, :])
    return c, _link_lengths(robot)


def paper_poc(robot: Robot, q, obstacles, *, centre: str = "joint") -> np.ndarray:
    """Eq. 16: probability-of-collision flags per link-organ pair.

    ``PoC_{l-k} = 1`` if ``|k - l'| - r_l <= d_k`` else ``0``.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles, rad.
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Organs (centres ``k``, radii ``d_k``), mm.
    centre : {"joint", "midpoint"}
        Reading of the link's circle centre ``l'``.

    Returns
    -------
    poc : ndarray of bool, shape (..., n, m)
    """
    return _paper_margin(robot, q, Spheres.coerce(obstacles), centre) <= 0.0


def _paper_margin(robot, q, organs: Spheres, centre: str) -> np.ndarray:
    # |k - l'| - r_l - d_k (mm); Eq. 16 flags where this is <= 0
    c, r = paper_circles(robot, q, centre=centre)
    dist = np.linalg.norm(organs.centers - c[..., :, None, :], axis=-1)
    return dist - r[:, None] - organs.radii


@dataclass(frozen=True, eq=False)
class CollisionReport:
    """Per link-organ collision test of a batch of configurations.

    Attributes
    ----------
    clearance : ndarray, shape (..., n, m)
        ``"capsule"``: signed surface distance, mm.  ``"paper"``: the margin of
        Eq. 16, ``|k - l'| - r_l - d_k`` in mm (flagged where <= 0); it is not a
        physical distance.
    collides : ndarray of bool, shape (..., n, m)
        The pair is in contact or overlapping (``clearance <= margin_mm``).
    detector : str
        ``"capsule"`` or ``"paper"``.
    link_radius : float
        Capsule radius used, mm (``"capsule"`` only; 0 for ``"paper"``).
    names : tuple of str
        Organ names, one per sphere.
    """

    clearance: np.ndarray
    collides: np.ndarray
    detector: str
    link_radius: float
    names: tuple

    @property
    def any(self) -> np.ndarray:
        """Whether any pair collides, shape (...)."""
        return self.collides.any(axis=(-2, -1))

    @property
    def min_clearance(self) -> np.ndarray:
        """Smallest clearance over all pairs, shape (...), mm (``inf`` without organs)."""
        if self.clearance.shape[-1] == 0:
            return np.full(self.clearance.shape[:-2], np.inf)
        return self.clearance.min(axis=(-2, -1))

    def pairs(self, index=()) -> list[tuple[int, str]]:
        """Colliding ``(link number (1-based), organ name)`` pairs of one configuration."""
        flags = np.asarray(self.collides[index])
        if flags.ndim != 2:
            raise ValueError(f"index must select one configuration, got flags of shape {flags.shape}")
        return [(int(i) + 1, self.names[int(k)]) for i, k in zip(*np.nonzero(flags))]


def check_collisions(
    robot: Robot,
    q,
    obstacles,
    *,
    detector: str = "capsule",
    link_radius: float = LINK_RADIUS_MM,
    centre: str = "joint",
    margin_mm: float = 0.0,
) -> CollisionReport:
    """Test configurations against organs with the chosen detector.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles, rad.
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Organs, mm.
    detector : {"capsule", "paper"}
        Exact capsule test (default) or the paper's Eq. 16.
    link_radius : float
        Capsule radius of every link, mm (``"capsule"`` only).
    centre : {"joint", "midpoint"}
        Eq. 16's circle centre (``"paper"`` only).
    margin_mm : float
        Safety margin, mm (>= 0): a pair whose clearance is <= this collides.

    Returns
    -------
    CollisionReport

    References
    ----------
    Eq. 16 of the paper for ``detector="paper"``.
    """
    robot = _check_robot(robot)
    check_choice(detector, DETECTORS, "detector")
    check_choice(centre, PAPER_CENTRES, "centre")
    margin = check_positive(margin_mm, "margin_mm", allow_zero=True)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)
    organs = Spheres.coerce(obstacles)
    q = as_joints(q, robot.n, "q")
    if detector == "capsule":
        clr = capsule_sphere_clearance(fk_joints(robot, q), organs.centers, organs.radii, rho)
    else:
        clr = _paper_margin(robot, q, organs, centre)
        rho = 0.0
    return CollisionReport(
        clearance=clr, collides=clr <= margin, detector=detector, link_radius=rho, names=organs.names
    )


def detector_confusion(
    robot: Robot, q, obstacles, *, link_radius: float = LINK_RADIUS_MM, centre: str = "joint"
) -> dict:
    """How Eq. 16 disagrees with the exact capsule test on the same configurations.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n)
        Joint angles, rad.
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Organs, mm.
    link_radius : float
        Capsule radius for the exact test, mm.
    centre : {"joint", "midpoint"}
        Eq. 16's circle centre.

    Returns
    -------
    dict
        For ``"pairs"`` (every link-organ pair of every configuration) and
        ``"configurations"`` (any pair flagged): counts ``tp, fp, fn, tn`` with the
        exact test as truth, ``false_positive_rate = fp / (fp + tn)`` (Eq. 16 flags a
        pair the exact test finds clear), ``false_negative_rate = fn / (fn + tp)``
        (Eq. 16 misses a real collision), and ``flag_rate`` of each detector.
    """
    exact = check_collisions(robot, q, obstacles, detector="capsule", link_radius=link_radius)
    paper = check_collisions(robot, q, obstacles, detector="paper", centre=centre)
    out = {"link_radius_mm": float(link_radius), "centre": centre}
    for key, truth, flag in (
        ("pairs", exact.collides, paper.collides),
        ("configurations", exact.any, paper.any),
    ):
        truth, flag = np.asarray(truth).ravel(), np.asarray(flag).ravel()
        tp = int(np.count_nonzero(truth & flag))
        fp = int(np.count_nonzero(~truth & flag))
        fn = int(np.count_nonzero(truth & ~flag))
        tn = int(np.count_nonzero(~truth & ~flag))
        out[key] = {
            "total": int(truth.size),
            "tp": tp,
            "fp": fp,
            "fn": fn,
            "tn": tn,
            "false_positive_rate": fp / (fp + tn) if fp + tn else float("nan"),
            "false_negative_rate": fn / (fn + tp) if fn + tp else float("nan"),
            "exact_flag_rate": (tp + fn) / truth.size if truth.size else float("nan"),
            "paper_flag_rate": (tp + fp) / truth.size if truth.size else float("nan"),
        }
    return out
