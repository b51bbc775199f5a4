"""A parsed URDF chain and its own forward kinematics, the reference an import is checked against.

:class:`UrdfJoint` is one ``<joint>`` as parsed (lengths in mm).  :func:`chain_points` is the
plain product of the URDF's transforms, ``origin_1 @ motion_1(q_1) @ origin_2 @ ...`` with
``motion = Rot(axis, q)`` (Rodrigues) for a revolute joint and ``Trans(axis * s)`` for the
prismatic stage, independent of any DH construction.  :func:`import_mismatch` evaluates an
imported :class:`~snakeik.model.robot.Robot` and this product at a few hundred configurations
and says, per link, how far apart they are.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from snakeik.model.kinematics import fk_frames
from snakeik.model.robot import Robot

__all__ = [
    "AXIS_POINT_MM",
    "CHECK_CONFIGS",
    "Reference",
    "UrdfJoint",
    "chain_points",
    "import_mismatch",
    "reference",
]

Array = NDArray[np.float64]

#: Configurations at which an import is compared with its URDF (random, fixed seed, q = 0 first).
CHECK_CONFIGS = 300
#: Distance (mm) along each joint axis of the second check point of a link.
AXIS_POINT_MM = 10.0
#: Stage positions (mm) sampled when the travel of a prismatic stage is not finite.
_OPEN_TRAVEL_MM = 100.0


@dataclass(frozen=True)
class UrdfJoint:
    """One parsed URDF ``<joint>``: lengths in mm, ``axis`` a unit vector."""

    name: str
    kind: str
    parent: str
    child: str
    origin: Array  # (4, 4), mm
    axis: Array  # (3,), unit
    limits: tuple[float, float] | None  # rad or mm
    mimic: bool  # follows another joint (<mimic>): not a snakeik joint
    defaulted: tuple[str, ...] = ()  # <limit> attributes absent from the file ("lower", "upper")

    @property
    def revolute(self) -> bool:
        return self.kind in ("revolute", "continuous")


def _rotations(axis: Array, angle: Array) -> Array:
    """Rotations about the unit ``axis`` by ``angle (m,)`` (Rodrigues), shape (m, 3, 3)."""
    c, s = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None]
    ux, uy, uz = axis
    k = np.array([[0.0, -uz, uy], [uz, 0.0, -ux], [-uy, ux, 0.0]])
    return c * np.eye(3) + s * k + (1.0 - c) * np.outer(axis, axis)


def chain_points(chain: Sequence[UrdfJoint], q: Array, s: Array) -> tuple[Array, Array]:
    """Check points of every link and the tip by the product of the URDF transforms.

    Parameters
    ----------
    chain : sequence of UrdfJoint
        The joints from the base link to the tip link, base first (fixed, revolute and at
        most one prismatic joint).
    q : ndarray, shape (m, n)
        Values of the ``n`` revolute joints, rad.
    s : ndarray, shape (m,)
        Value of the prismatic joint, mm (ignored without one).

    Returns
    -------
    points : ndarray, shape (m, n, 2, 3)
        For revolute joint ``k``: its origin and the point :data:`AXIS_POINT_MM` along its axis
        (both rigid in the link before it), mm, in the base link's frame.
    tip : ndarray, shape (m, 3)
        The tip link's origin, mm.
    """
    m = q.shape[0]
    rot = np.broadcast_to(np.eye(3), (m, 3, 3))
    pos = np.zeros((m, 3))
    points = np.empty((m, q.shape[1], 2, 3))
    k = 0
    for joint in chain:
        pos = pos + rot @ joint.origin[:3, 3]
        rot = rot @ joint.origin[:3, :3]
        if joint.revolute:
            points[:, k, 0] = pos
            points[:, k, 1] = pos + rot @ (AXIS_POINT_MM * joint.axis)
            rot = rot @ _rotations(joint.axis, q[:, k])
            k += 1
        elif joint.kind == "prismatic":
            pos = pos + (rot @ joint.axis) * s[:, None]
    return points, pos


@dataclass(frozen=True)
class Reference:
    """The URDF chain's check points at the configurations an import is compared at."""

    q: Array  # (m, n), rad
    s: Array  # (m,), mm
    points: Array  # (m, n, 2, 3), mm
    tip: Array  # (m, 3), mm


def reference(
    chain: Sequence[UrdfJoint],
    n: int,
    travel: tuple[float, float],
    insertion: float,
    *,
    configs: int = CHECK_CONFIGS,
) -> Reference:
    """:func:`chain_points` at ``q = 0`` and random ``q`` in ``[-pi, pi]`` (fixed seed).

    The joint limits are ignored on purpose: the geometry must hold at every angle.  Stage values
    (mm): ``insertion``, both ends of ``travel`` (clipped to +-100 mm when open) and 5 random ones
    inside it, in turn.
    """
    rng = np.random.default_rng(20261224)
    q = rng.uniform(-np.pi, np.pi, (configs, n))
    q[0] = 0.0
    lo, hi = travel
    if not (np.isfinite(lo) and np.isfinite(hi)):
        lo, hi = max(lo, -_OPEN_TRAVEL_MM), min(hi, _OPEN_TRAVEL_MM)
    stages = np.unique(np.r_[insertion, lo, hi, rng.uniform(lo, hi, 5)]) if hi > lo else np.r_[insertion]
    s = stages[np.arange(configs) % stages.size]
    points, tip = chain_points(chain, q, s)
    return Reference(q, s, points, tip)


def import_mismatch(robot: Robot, local: Array, ref: Reference) -> Array:
    """How far the imported ``robot`` is from the URDF chain, per link (mm).

    Parameters
    ----------
    robot : Robot
        The import, ``n`` links.
    local : ndarray, shape (n, 2, 3)
        The check points of :func:`chain_points` at the zero configuration, in the coordinates of
        DH frame ``k`` (frame 0: the base pose), mm.
    ref : Reference
        The URDF chain's check points (:func:`reference`).

    Returns
    -------
    ndarray, shape (n + 1,)
        ``err[k]``: largest distance (mm) over the configurations between the two models' check
        points of joint ``k + 1`` (rigid in link ``k``) for ``k < n``; ``err[n]``: of the tip.
    """
    n = robot.n
    err = np.zeros(n + 1)
    for value in np.unique(ref.s):
        rows = ref.s == value
        frames = fk_frames(robot.with_insertion(float(value)), ref.q[rows])  # (r, n + 1, 4, 4)
        got = (frames[:, :n, None, :3, :3] @ local[None, :, :, :, None])[..., 0] + frames[:, :n, None, :3, 3]
        err[:n] = np.maximum(err[:n], np.abs(got - ref.points[rows]).max(axis=(0, 2, 3)))
        err[n] = max(err[n], float(np.abs(frames[:, n, :3, 3] - ref.tip[rows]).max()))
    return err
