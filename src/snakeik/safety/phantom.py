"""A small abdominal phantom made by the project, with surfaces known in closed form.

Three ellipsoid organs and a curved tubular lumen, given in patient LPS coordinates (mm), and a
label volume that voxelizes them on a grid with a stated affine (RAS, as NIfTI stores it).
Because every surface is analytic, tests can compare what snakeik reads from the files with the
truth: :func:`surface_distance` is the exact distance from points to an organ's surface.

Labels: 1 liver, 2 stomach, 3 kidney (ellipsoids), 4 lumen (a tube of radius
``LUMEN_RADIUS_MM`` about a circular arc).  The shipped files in ``snakeik/data/anatomy`` are
written by ``python -m snakeik.safety.phantom DIR`` (needs nibabel, scikit-image and trimesh):
``abdomen_labels.nii.gz`` (all four labels) and ``liver.stl`` (the liver's analytic surface: a
subdivided icosahedron, 1,280 triangles, its vertices on the ellipsoid; tagged ``SPACE=LPS`` in the
80-byte header as 3D Slicer writes it).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "LUMEN_ARC",
    "LUMEN_RADIUS_MM",
    "ORGANS",
    "VOXEL_AFFINE",
    "VOXEL_SHAPE",
    "Ellipsoid",
    "label_volume",
    "lumen_distance",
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
LUMEN_ARC = ((0.0, -20.0, -40.0), 70.0, (-0.2, 2.6))
#: The lumen's radius, mm.
LUMEN_RADIUS_MM = 10.0
#: The voxel grid: shape and the voxel-to-RAS affine (2 mm voxels, the first two axes running toward
#: patient right and anterior, i.e. a radiological L->R / P->A flip of the index axes).
VOXEL_SHAPE = (120, 100, 80)
VOXEL_AFFINE = np.array(
    [[-2.0, 0.0, 0.0, 120.0], [0.0, -2.0, 0.0, 100.0], [0.0, 0.0, 2.0, -80.0], [0.0, 0.0, 0.0, 1.0]]
)

_LPS_FROM_RAS = np.array([-1.0, -1.0, 1.0])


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


def _voxel_centers_lps() -> NDArray[np.float64]:
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in VOXEL_SHAPE], indexing="ij"), axis=-1).reshape(-1, 3)
    ras = ijk @ VOXEL_AFFINE[:3, :3].T + VOXEL_AFFINE[:3, 3]
    out: NDArray[np.float64] = ras * _LPS_FROM_RAS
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


def write_phantom(directory: str | Path) -> list[Path]:
    """Write ``abdomen_labels.nii.gz`` and ``liver.stl`` into ``directory``.

    Parameters
    ----------
    directory : str or Path
        Output folder (created if missing).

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
    return [labels, stl]


if __name__ == "__main__":  # pragma: no cover - the generator of the shipped files
    for f in write_phantom(sys.argv[1] if len(sys.argv) > 1 else "."):
        print(f)
