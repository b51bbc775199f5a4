"""A small abdominal phantom made by the project, with surfaces known in closed form.

Three ellipsoid organs and a curved tubular lumen, given in patient LPS coordinates (mm), and a
label volume that voxelizes them on a grid with a stated affine (RAS, as NIfTI stores it).
Because every surface is analytic, tests can compare what snakeik reads from the files with the
truth: :func:`surface_distance` is the exact distance from points to an organ's surface.

Labels: 1 liver, 2 stomach, 3 kidney (ellipsoids), 4 lumen (a tube of radius
``LUMEN_RADIUS_MM`` about a circular arc).  The shipped files in ``snakeik/data/anatomy`` are
written by ``python -m snakeik.safety.phantom DIR`` (needs nibabel, scikit-image and trimesh):
``abdomen_labels.nii.gz`` (all four labels), ``liver.stl`` (the liver's analytic surface: a
subdivided icosahedron, 1,280 triangles, its vertices on the ellipsoid; tagged ``SPACE=LPS`` in the
80-byte header as 3D Slicer writes it) and ``lumen.stl`` (the lumen's wall as an open tube, its vertices
on the analytic surface, both ends open); and the follow-the-lead scene
``snakeik/data/scenes/abdomen_follow.toml`` whose registration (:data:`FOLLOW_REGISTRATION`) brings
the lumen's entrance to the world origin with the entering tangent along +x (the insertion axis).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from snakeik.safety.meshes import LPS_FROM_RAS

__all__ = [
    "FOLLOW_REGISTRATION",
    "LUMEN_ARC",
    "LUMEN_RADIUS_MM",
    "ORGANS",
    "VOXEL_AFFINE",
    "VOXEL_SHAPE",
    "Ellipsoid",
    "label_volume",
    "lumen_centerline",
    "lumen_distance",
    "lumen_tube",
    "surface_distance",
    "write_phantom",
]


@dataclass(frozen=True)
class Ellipsoid:
    """An axis-aligned ellipsoid organ in LPS, mm."""

    label: int
    name: str
    center: tuple[float, float, float]
    axes: tuple[float, float, float]


#: The organs (LPS, mm).
ORGANS = (
    Ellipsoid(1, "liver", (-60.0, 10.0, 20.0), (55.0, 40.0, 35.0)),
    Ellipsoid(2, "stomach", (45.0, 0.0, 35.0), (30.0, 22.0, 26.0)),
    Ellipsoid(3, "kidney", (20.0, 55.0, 5.0), (24.0, 14.0, 16.0)),
)
#: The lumen's center-line: a circular arc (center, radius, from/to angle in rad) in the plane z = -40 mm.
LUMEN_ARC = ((0.0, 0.0, -40.0), 80.0, (-0.2, 2.4))
#: The lumen's radius, mm.
LUMEN_RADIUS_MM = 14.0
#: The voxel grid: shape and the voxel-to-RAS affine (2 mm voxels, the first two axes running toward
#: patient right and anterior, i.e. a radiological L->R / P->A flip of the index axes).
VOXEL_SHAPE = (120, 100, 80)
VOXEL_AFFINE = np.array(
    [[-2.0, 0.0, 0.0, 120.0], [0.0, -2.0, 0.0, 100.0], [0.0, 0.0, 2.0, -80.0], [0.0, 0.0, 0.0, 1.0]]
)


def _follow_registration() -> NDArray[np.float64]:
    # LPS -> world: the arc's start to the origin, its start tangent onto +x
    (cx, cy, cz), radius, (a0, _) = LUMEN_ARC
    start = np.array([cx + radius * np.cos(a0), cy + radius * np.sin(a0), cz])
    tangent = np.array([-np.sin(a0), np.cos(a0), 0.0])
    phi = -np.arctan2(tangent[1], tangent[0])
    rot = np.array([[np.cos(phi), -np.sin(phi), 0.0], [np.sin(phi), np.cos(phi), 0.0], [0.0, 0.0, 1.0]])
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = -rot @ start
    return out


#: The follow-the-lead scene's registration (LPS -> world, mm): the lumen's entrance at the origin, the
#: entering direction along +x.
FOLLOW_REGISTRATION = _follow_registration()


def _ellipsoid_distance(points: NDArray[np.float64], axes: NDArray[np.float64]) -> NDArray[np.float64]:
    """Exact distance from points (k, 3) (ellipsoid frame) to the ellipsoid's surface, mm (Eberly's root)."""
    a = np.asarray(axes, dtype=np.float64)
    y = np.abs(points)
    out = np.empty(len(y))
    for i, p in enumerate(y):
        # closest point x_j = a_j^2 p_j / (a_j^2 + t), with t the root of sum (a_j p_j / (a_j^2 + t))^2 = 1
        def f(t: float, p: NDArray[np.float64] = p) -> float:
            return float(np.sum((a * p / (a * a + t)) ** 2) - 1.0)

        lo = -float(np.min(a * a)) + 1e-12 * float(np.min(a * a))
        hi = float(np.max(a) * np.linalg.norm(p)) + 1.0
        if f(0.0) < 0.0:  # inside: t in (-min a^2, 0]
            hi = 0.0
        else:
            lo = 0.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if f(mid) > 0.0:
                lo = mid
            else:
                hi = mid
        t = 0.5 * (lo + hi)
        x = a * a * p / (a * a + t)
        out[i] = float(np.linalg.norm(p - x))
    return out


def surface_distance(organ: Ellipsoid, points_lps: NDArray[np.float64]) -> NDArray[np.float64]:
    """Exact (unsigned) distance from LPS points (k, 3) to an organ's surface, mm."""
    p = np.asarray(points_lps, dtype=np.float64).reshape(-1, 3) - np.asarray(organ.center)
    return _ellipsoid_distance(p, np.asarray(organ.axes))


def lumen_distance(points_lps: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed distance from LPS points (k, 3) to the lumen's center-line arc minus its radius, mm."""
    center, radius, (a0, a1) = LUMEN_ARC
    p = np.asarray(points_lps, dtype=np.float64).reshape(-1, 3) - np.asarray(center)
    ang = np.clip(np.arctan2(p[:, 1], p[:, 0]), a0, a1)
    nearest = np.stack([radius * np.cos(ang), radius * np.sin(ang), np.zeros_like(ang)], axis=1)
    out: NDArray[np.float64] = np.linalg.norm(p - nearest, axis=1) - LUMEN_RADIUS_MM
    return out


def lumen_centerline(count: int) -> NDArray[np.float64]:
    """``count`` points along the lumen's center-line arc, from its entrance, in LPS, mm."""
    center, radius, (a0, a1) = LUMEN_ARC
    ang = np.linspace(a0, a1, count)
    out: NDArray[np.float64] = np.asarray(center) + radius * np.stack(
        [np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1
    )
    return out


def lumen_tube(rings: int = 120, sides: int = 32) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The lumen's wall as an open triangulated tube (both ends open), vertices on the surface, LPS, mm."""
    center, radius, (a0, a1) = LUMEN_ARC
    ang = np.linspace(a0, a1, rings)
    phi = 2.0 * np.pi * np.arange(sides) / sides
    radial = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1)  # outward from the arc's center
    up = np.array([0.0, 0.0, 1.0])
    ring_center = np.asarray(center) + radius * radial
    v = (
        ring_center[:, None, :]
        + LUMEN_RADIUS_MM * np.cos(phi)[None, :, None] * radial[:, None, :]
        + LUMEN_RADIUS_MM * np.sin(phi)[None, :, None] * up
    ).reshape(-1, 3)
    faces = []
    for i in range(rings - 1):
        for j in range(sides):
            a, b = i * sides + j, i * sides + (j + 1) % sides
            c, d = a + sides, b + sides
            faces += [(a, b, d), (a, d, c)]
    return v, np.asarray(faces, dtype=np.int64)


def _voxel_centers_lps() -> NDArray[np.float64]:
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in VOXEL_SHAPE], indexing="ij"), axis=-1).reshape(-1, 3)
    ras = ijk @ VOXEL_AFFINE[:3, :3].T + VOXEL_AFFINE[:3, 3]
    out: NDArray[np.float64] = ras @ LPS_FROM_RAS
    return out


def label_volume() -> NDArray[np.uint8]:
    """The label volume (``VOXEL_SHAPE``, uint8): a voxel takes the label whose solid holds its center."""
    p = _voxel_centers_lps()
    lab = np.zeros(len(p), dtype=np.uint8)
    for organ in ORGANS:
        q = (p - np.asarray(organ.center)) / np.asarray(organ.axes)
        lab[np.einsum("ij,ij->i", q, q) <= 1.0] = organ.label
    lab[lumen_distance(p) <= 0.0] = 4
    return lab.reshape(VOXEL_SHAPE)


def write_phantom(directory: str | Path, scenes: str | Path | None = None) -> list[Path]:
    """Write ``abdomen_labels.nii.gz``, ``liver.stl`` and ``lumen.stl`` into ``directory``.

    Parameters
    ----------
    directory : str or Path
        Output folder (created if missing).
    scenes : str or Path, optional
        Where to write ``abdomen_follow.toml`` (its mesh paths relative to ``directory``).

    Returns
    -------
    list of Path
        The files written.
    """
    import nibabel
    import trimesh

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    img = nibabel.Nifti1Image(label_volume(), None)
    img.set_sform(VOXEL_AFFINE, code=1)
    img.set_qform(VOXEL_AFFINE, code=1)
    img.header.set_xyzt_units("mm")
    labels = out / "abdomen_labels.nii.gz"
    nibabel.save(img, labels)
    liver = ORGANS[0]
    ico = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    verts = np.asarray(ico.vertices) * np.asarray(liver.axes) + np.asarray(liver.center)
    stl = out / "liver.stl"
    data = trimesh.Trimesh(verts, ico.faces, process=False).export(file_type="stl")
    assert isinstance(data, bytes)  # binary STL
    stl.write_bytes(b"3D Slicer output. SPACE=LPS".ljust(80, b"\0") + data[80:])
    written = [labels, stl]
    tube_v, tube_f = lumen_tube()
    lumen = out / "lumen.stl"
    data = trimesh.Trimesh(tube_v, tube_f, process=False).export(file_type="stl")
    assert isinstance(data, bytes)
    lumen.write_bytes(b"3D Slicer output. SPACE=LPS".ljust(80, b"\0") + data[80:])
    written.append(lumen)
    if scenes is not None:
        written.append(_write_follow_scene(Path(scenes), out))
    return written


def _write_follow_scene(scenes: Path, anatomy: Path) -> Path:
    import os

    rel = Path(os.path.relpath(anatomy, scenes))
    reg = FOLLOW_REGISTRATION
    pts = lumen_centerline(15) @ reg[:3, :3].T + reg[:3, 3]
    rows = ",\n".join(f"    [{x:.4f}, {y:.4f}, {z:.4f}]" for x, y, z in pts)
    matrix = ", ".join("[" + ", ".join(f"{v:.12f}" for v in row) + "]" for row in reg)
    text = f"""# Follow-the-lead through the phantom's lumen (written by `python -m snakeik.safety.phantom`).
# The lumen's wall is an open tube mesh (lumen.stl, interior "surface": the wall is the obstacle), the
# stomach and the kidney come from the label map; the registration brings the lumen's entrance to the
# world origin with the entering direction along +x, the snake's insertion axis.  The [path] points are
# the lumen's analytic center-line (snakeik.safety.phantom.lumen_centerline) in the world frame.
name = "abdomen_follow"
description = "A 12-joint snake follows the phantom's curved lumen (a tube mesh) past label-map organs."
robot = "snake-6module"
link_radius_mm = 3.0

[path]
type = "points"
points = [
{rows},
]

[lumen]
radius = {LUMEN_RADIUS_MM}
spline = "catmull-rom"
points_per_segment = 8
start_tangent = [1.0, 0.0, 0.0]

[[obstacles]]
name = "lumen_wall"
mesh = "{(rel / "lumen.stl").as_posix()}"
units = "mm"
interior = "surface"

[[obstacles]]
name = "stomach"
labels = "{(rel / "abdomen_labels.nii.gz").as_posix()}"
label = 2

[[obstacles]]
name = "kidney"
labels = "{(rel / "abdomen_labels.nii.gz").as_posix()}"
label = 3

[registration]
matrix = [{matrix}]
"""
    scenes.mkdir(parents=True, exist_ok=True)
    path = scenes / "abdomen_follow.toml"
    path.write_text(text)
    return path


if __name__ == "__main__":  # pragma: no cover - the generator of the shipped files
    args = sys.argv[1:]
    for f in write_phantom(args[0] if args else ".", args[1] if len(args) > 1 else None):
        print(f)
