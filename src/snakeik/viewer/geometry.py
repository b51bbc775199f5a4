"""What the viewer draws, as arrays: capsule instances, meshes, camera framing (numpy only).

The robot is drawn from the geometry the collision checker uses
(:func:`snakeik.safety.collision.check_collisions`, ``detector="capsule"``): link ``i``
is the segment between joint points ``i`` and ``i + 1`` of :func:`snakeik.fk_joints`
swept by a ball of radius ``link_radius``, drawn as an open cylinder plus a ball at
each joint.  The scene is shown in metres (``MM_TO_SCENE``): a 128 mm module in a
metre-scale three.js scene would be a speck at the default camera distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "MM_TO_SCENE",
    "CameraFraming",
    "Mesh",
    "capsule_instances",
    "frame_camera",
    "frame_with_x",
    "quat_z_to",
    "rotation_to_wxyz",
    "unit_cylinder",
    "unit_sphere",
    "wxyz_to_rotation",
]

#: Scene units per mm: the viewer's scene is in metres.
MM_TO_SCENE = 1e-3
#: How far right of the scene's centre the camera aims, in bounding radii (the GUI panel is on the right).
PANEL_SHIFT = 0.3
#: Segments shorter than this (mm) keep the +z direction (a zero-length link).
_SHORT_MM = 1e-12


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh: ``vertices (V, 3)`` float32, ``faces (F, 3)`` uint32."""

    vertices: NDArray[np.float32]
    faces: NDArray[np.uint32]


def unit_cylinder(segments: int = 24) -> Mesh:
    """An open cylinder of radius 1 from z = 0 to z = 1 (scaled per link to ``(r, r, length)``)."""
    ang = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    verts = np.concatenate([np.c_[ring, np.zeros(segments)], np.c_[ring, np.ones(segments)]])
    i = np.arange(segments)
    j = (i + 1) % segments
    faces = np.concatenate(
        [np.stack([i, j, j + segments], -1), np.stack([i, j + segments, i + segments], -1)]
    )
    return Mesh(verts.astype(np.float32), faces.astype(np.uint32))


def unit_sphere(rings: int = 12, segments: int = 24) -> Mesh:
    """A UV sphere of radius 1 centred at the origin."""
    theta = np.linspace(0.0, math.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    verts = np.stack(
        [st * np.cos(phi), st * np.sin(phi), np.broadcast_to(ct, (rings + 1, segments))], -1
    ).reshape(-1, 3)
    faces = []
    for r in range(rings):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            c, d = a + segments, b + segments
            faces.append((a, c, b))
            faces.append((b, c, d))
    return Mesh(verts.astype(np.float32), np.array(faces, dtype=np.uint32))


def quat_z_to(direction: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternions ``(w, x, y, z)`` turning +z onto each direction.

    Parameters
    ----------
    direction : array_like, shape (..., 3)
        Directions (any length; zero-length ones give the identity).

    Returns
    -------
    ndarray, shape (..., 4)
    """
    d = np.asarray(direction, dtype=float)
    length = np.linalg.norm(d, axis=-1, keepdims=True)
    u = np.where(length > _SHORT_MM, d / np.where(length > _SHORT_MM, length, 1.0), (0.0, 0.0, 1.0))
    # half-way quaternion between z and u: (1 + z.u, z x u) normalised
    q = np.stack([1.0 + u[..., 2], -u[..., 1], u[..., 0], np.zeros(u.shape[:-1])], axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    flip = norm[..., 0] < 1e-9  # u = -z: half a turn about x
    q = np.where(flip[..., None], (0.0, 1.0, 0.0, 0.0), q / np.where(norm > 1e-9, norm, 1.0))
    return q


def rotation_to_wxyz(rot: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternions ``(w, x, y, z)`` of rotation matrices ``(..., 3, 3)`` (Shepperd's method)."""
    R = np.asarray(rot, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    w = np.sqrt(np.maximum(0.0, 1.0 + m00 + m11 + m22)) / 2.0
    x = np.sqrt(np.maximum(0.0, 1.0 + m00 - m11 - m22)) / 2.0
    y = np.sqrt(np.maximum(0.0, 1.0 - m00 + m11 - m22)) / 2.0
    z = np.sqrt(np.maximum(0.0, 1.0 - m00 - m11 + m22)) / 2.0
    x = np.copysign(x, R[..., 2, 1] - R[..., 1, 2])
    y = np.copysign(y, R[..., 0, 2] - R[..., 2, 0])
    z = np.copysign(z, R[..., 1, 0] - R[..., 0, 1])
    q = np.stack([w, x, y, z], axis=-1)
    return np.asarray(q / np.linalg.norm(q, axis=-1, keepdims=True))


def wxyz_to_rotation(wxyz: ArrayLike) -> NDArray[np.float64]:
    """The rotation matrix (3, 3) of a quaternion ``(w, x, y, z)`` (normalised here)."""
    q = np.asarray(wxyz, dtype=float).reshape(4)
    norm = float(np.linalg.norm(q))
    if not norm > 0.0 or not np.isfinite(norm):
        raise ValueError(f"wxyz must be a nonzero finite quaternion, got {q.tolist()}")
    w, x, y, z = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def frame_with_x(direction: ArrayLike) -> NDArray[np.float64]:
    """A rotation (3, 3) whose first column is the unit ``direction`` (the others: a right-handed completion
    from the world axis least aligned with it)."""
    x = np.asarray(direction, dtype=float).reshape(3)
    x = x / np.linalg.norm(x)
    helper = np.eye(3)[int(np.argmin(np.abs(x)))]
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)], axis=1)


@dataclass(frozen=True)
class CapsuleInstances:
    """Instance transforms of the link cylinders and joint balls, scene units (m).

    Attributes
    ----------
    link_positions : ndarray, shape (n, 3)
        Start point of each link.
    link_wxyzs : ndarray, shape (n, 4)
        Rotation of +z onto each link.
    link_scales : ndarray, shape (n, 3)
        ``(r, r, length)``.
    ball_positions : ndarray, shape (n + 1, 3)
        Joint points (the capsules' end caps).
    ball_scale : float
        ``r``.
    """

    link_positions: NDArray[np.float64]
    link_wxyzs: NDArray[np.float64]
    link_scales: NDArray[np.float64]
    ball_positions: NDArray[np.float64]
    ball_scale: float


def capsule_instances(joints_mm: ArrayLike, link_radius_mm: float) -> CapsuleInstances:
    """Capsule geometry of one configuration, in scene units.

    Parameters
    ----------
    joints_mm : array_like, shape (n + 1, 3)
        Joint points (:func:`snakeik.fk_joints`), mm.
    link_radius_mm : float
        Capsule radius, mm (the collision checker's ``link_radius``).
    """
    p = np.asarray(joints_mm, dtype=float) * MM_TO_SCENE
    seg = p[1:] - p[:-1]
    length = np.linalg.norm(seg, axis=-1)
    r = float(link_radius_mm) * MM_TO_SCENE
    scales = np.stack([np.full_like(length, r), np.full_like(length, r), length], axis=-1)
    return CapsuleInstances(p[:-1], quat_z_to(seg), scales, p, r)


@dataclass(frozen=True)
class CameraFraming:
    """Camera that frames the robot and its scene, scene units (m)."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    radius: float


def frame_camera(
    points_mm: ArrayLike, radii_mm: ArrayLike | None = None, fov_rad: float = 1.3
) -> CameraFraming:
    """A camera looking at the bounding sphere of ``points_mm`` (spheres of ``radii_mm`` included).

    Parameters
    ----------
    points_mm : array_like, shape (k, 3)
        Everything to show, mm (joint points, organ centres, path points).
    radii_mm : array_like, shape (k,), optional
        Radius around each point, mm (organs); default 0.
    fov_rad : float
        Vertical field of view of the camera, rad (viser's default is about 1.3).

    Returns
    -------
    CameraFraming
        The camera on a diagonal (+x, -y, +z) at the distance where the bounding
        sphere fills the view, aimed :data:`PANEL_SHIFT` radii right of its centre.
    """
    pts = np.asarray(points_mm, dtype=float).reshape(-1, 3)
    rad = np.zeros(len(pts)) if radii_mm is None else np.asarray(radii_mm, dtype=float).reshape(-1)
    lo = (pts - rad[:, None]).min(axis=0)
    hi = (pts + rad[:, None]).max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 10.0)  # at least 10 mm
    dist = 1.0 * radius / math.sin(0.5 * fov_rad)
    direction = np.array([1.0, -1.2, 0.8]) / np.linalg.norm([1.0, -1.2, 0.8])
    # aim a little right of the centre: the control panel covers the right of the page
    right = np.cross(-direction, (0.0, 0.0, 1.0))
    aim = centre + PANEL_SHIFT * radius * right / np.linalg.norm(right)
    eye = (aim + dist * direction) * MM_TO_SCENE
    c = aim * MM_TO_SCENE
    return CameraFraming(
        (float(eye[0]), float(eye[1]), float(eye[2])),
        (float(c[0]), float(c[1]), float(c[2])),
        radius * MM_TO_SCENE,
    )
