"""Organs from label maps: one label of a NIfTI segmentation turned into a closed surface, mm.

A label volume (TotalSegmentator, 3D Slicer's segment export, ...) holds one integer per voxel.
The voxels equal to ``label`` are padded by one empty voxel on every side (so the surface closes
at the volume's border) and contoured at 0.5 by marching cubes (scikit-image, Lewiner's method);
the vertices, in voxel indices ``(i, j, k)``, are mapped by the image's voxel-to-world affine::

    x_RAS = A[:3, :3] @ (i, j, k) + A[:3, 3]        (mm, NIfTI's RAS+ world)

with ``A`` the sform when its code is > 0, else the qform when its code is > 0 (nibabel's rule); an
image with neither has no patient frame and is refused.  The result is turned to LPS (x and y
change sign) like every patient-frame mesh in snakeik (:mod:`snakeik.safety.meshes`).

The surface of a binary mask lies within half a voxel of the voxel boundary; optional Taubin
smoothing (``smooth`` iterations) and a coarser marching-cubes ``step`` move it further, and
:attr:`~snakeik.safety.meshes.MeshObstacle.approximation_mm` reports by how much: the symmetric
vertex-to-surface Hausdorff distance between the full-resolution contour and the result.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.safety.meshes import (
    LPS_FROM_RAS,
    MESH_UNITS,
    MeshObstacle,
    check_extent,
    merge_vertices,
    mesh_from_arrays,
    surface_hausdorff_mm,
)

__all__ = ["LABEL_SUFFIXES", "mesh_from_labels", "voxel_to_ras"]

#: File kinds :func:`mesh_from_labels` reads.
LABEL_SUFFIXES = (".nii", ".nii.gz")
# NIfTI's xyz unit names (nibabel) and their size in mm
_NIFTI_UNITS = {"mm": 1.0, "meter": 1000.0, "micron": 1e-3}


def _suffix_ok(p: Path) -> bool:
    return p.name.lower().endswith(LABEL_SUFFIXES)


def voxel_to_ras(image: Any, where: str) -> NDArray[np.float64]:
    """The voxel-to-world (RAS+, in the file's units) affine of a NIfTI image.

    Parameters
    ----------
    image : nibabel.Nifti1Image or Nifti2Image
        The image.
    where : str
        Prefix of error messages.

    Returns
    -------
    ndarray, shape (4, 4)
        The sform if its code is > 0, else the qform if its code is > 0.

    Raises
    ------
    ValueError
        If neither is set (no patient frame).
    """
    sform, scode = image.header.get_sform(coded=True)
    if scode and int(scode) > 0:
        return np.asarray(sform, dtype=np.float64)
    qform, qcode = image.header.get_qform(coded=True)
    if qcode and int(qcode) > 0:
        return np.asarray(qform, dtype=np.float64)
    raise ValueError(f"{where}: the image has neither an sform nor a qform (both codes 0): no patient frame")


def _unit_scale(image: Any, units: str | None, where: str) -> float:
    header_units = image.header.get_xyzt_units()[0]
    if header_units in _NIFTI_UNITS:
        scale = _NIFTI_UNITS[header_units]
        if units is not None and MESH_UNITS.get(units) != scale:
            raise ValueError(
                f"{where}: the image header says its lengths are in {header_units}, not {units!r}"
            )
        return scale
    if units is None:
        raise ValueError(f'{where}: the image header states no length unit; give units = "mm" or "m"')
    if units not in MESH_UNITS:
        raise ValueError(f"{where}: units must be one of {sorted(MESH_UNITS)}, got {units!r}")
    return MESH_UNITS[units]


def _contour(mask: NDArray[np.bool_], step: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Marching cubes of a padded mask: vertices in voxel indices of the unpadded volume, faces."""
    from skimage.measure import marching_cubes

    padded = np.pad(mask, 1).astype(np.float32)
    verts, faces, _, _ = marching_cubes(padded, 0.5, step_size=step, allow_degenerate=True)
    return np.asarray(verts, dtype=np.float64) - 1.0, np.asarray(faces, dtype=np.int64)


def mesh_from_labels(
    path: str | Path,
    label: int,
    *,
    units: str | None = None,
    space: str | None = None,
    name: str | None = None,
    interior: str | None = None,
    smooth: int = 0,
    step: int = 1,
    where: str | None = None,
) -> MeshObstacle:
    """The surface of one label of a NIfTI label map, in LPS patient coordinates, mm.

    Parameters
    ----------
    path : str or Path
        A ``.nii`` or ``.nii.gz`` label volume (3-D, integer labels).
    label : int
        The label value to contour.
    units : {"mm", "m"}, optional
        Needed only when the header states no length unit; an error when it contradicts it.
    space : {"RAS"}, optional
        NIfTI's world is RAS+ by definition; anything else is refused as a frame mix-up.
    name : str, optional
        The obstacle's name (default ``label<value>``).
    interior : {"solid", "free", "surface"}, optional
        How the inside counts (default "solid": an organ; "free" for a lumen's segmentation).
    smooth : int
        Taubin smoothing iterations (0: none).
    step : int
        Marching-cubes step in voxels (1: full resolution; larger is coarser).
    where : str, optional
        Prefix of error messages (default: the file name).

    Returns
    -------
    MeshObstacle
        Closed, outward; ``approximation_mm`` the distance smoothing and ``step`` moved it.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        One line naming the file: not a NIfTI file, no frame, a unit or frame contradiction, not
        3-D, the label absent (the labels present are listed), or a degenerate surface.
    ImportError
        If nibabel or scikit-image is missing (``pip install snakeik[anatomy]``).
    """
    p = Path(path)
    here = where or p.name
    if not p.is_file():
        raise FileNotFoundError(f"{here}: label map not found: {str(p)!r}")
    if not _suffix_ok(p):
        raise ValueError(f"{here}: label maps must be NIfTI ({', '.join(LABEL_SUFFIXES)}), got {p.name!r}")
    if isinstance(label, bool) or not isinstance(label, (int, np.integer)):
        raise ValueError(f"{here}: label must be an integer, got {label!r}")
    for key, value in (("smooth", smooth), ("step", step)):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, np.integer))
            or value < (0 if key == "smooth" else 1)
        ):
            raise ValueError(
                f"{here}: {key} must be an integer >= {0 if key == 'smooth' else 1}, got {value!r}"
            )
    if space is not None and space != "RAS":
        raise ValueError(f"{here}: NIfTI world coordinates are RAS+ by definition, got space = {space!r}")
    try:
        import nibabel
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "reading label maps needs nibabel and scikit-image: pip install snakeik[anatomy]"
        ) from exc
    try:
        image = nibabel.load(str(p))
    except Exception as exc:  # nibabel raises several kinds for a damaged file
        raise ValueError(f"{here}: cannot read the label map ({type(exc).__name__}: {exc})") from None
    affine = voxel_to_ras(image, here)
    scale = _unit_scale(image, units, here)
    data = np.asanyarray(image.dataobj)  # type: ignore[attr-defined]
    if data.ndim == 4 and data.shape[3] == 1:
        data = data[..., 0]
    if data.ndim != 3:
        raise ValueError(f"{here}: a label map must be 3-D, got shape {data.shape}")
    mask = data == label
    if not mask.any():
        present = np.unique(data)
        shown = ", ".join(str(int(v)) for v in present[present != 0][:12])
        raise ValueError(f"{here}: label {int(label)} is absent (labels present: {shown or 'none'})")

    def to_lps(ijk: NDArray[np.float64]) -> NDArray[np.float64]:
        ras = (ijk @ affine[:3, :3].T + affine[:3, 3]) * scale
        out: NDArray[np.float64] = ras @ LPS_FROM_RAS
        return out

    verts, faces = merge_vertices(*_contour(mask, 1))
    full = to_lps(verts)
    check_extent(full, units or "mm", here)
    out_v, out_f = verts, faces
    if step > 1:
        out_v, out_f = merge_vertices(*_contour(mask, int(step)))
    if smooth > 0:
        import trimesh

        tm = trimesh.Trimesh(out_v, out_f, process=False)
        trimesh.smoothing.filter_taubin(tm, iterations=int(smooth))
        out_v = np.asarray(tm.vertices, dtype=np.float64)
    out = to_lps(out_v)
    approx = 0.0 if (step == 1 and smooth == 0) else surface_hausdorff_mm((full, faces), (out, out_f))
    return mesh_from_arrays(
        out,
        out_f,
        name=name or f"label{int(label)}",
        interior=interior or "solid",
        where=here,
        source=str(p),
        approximation_mm=approx,
    )
