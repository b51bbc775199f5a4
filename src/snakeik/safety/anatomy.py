"""Anatomy in scene files: mesh and label-map obstacles and the patient-to-robot registration.

A scene's ``[[obstacles]]`` entry is a sphere (``center``, ``radius``: in the robot's world
frame, mm, as in the paper) or a surface in patient coordinates::

    [[obstacles]]
    name = "liver"
    mesh = "liver.stl"          # STL / OBJ / PLY, relative to the scene file
    units = "mm"                # or "m"
    space = "LPS"               # or "RAS"; required when the file has no SPACE= tag
    interior = "solid"          # optional: "solid" (closed organ), "free" (closed lumen), "surface"

    [[obstacles]]
    name = "kidney"
    labels = "seg.nii.gz"       # a NIfTI label map
    label = 5
    smooth = 0                  # optional Taubin iterations; step = 1 optional marching-cubes step

and a ``[registration]`` table maps patient LPS coordinates into the robot's world frame (mm)::

    [registration]
    matrix = [[1, 0, 0, tx], [0, 1, 0, ty], [0, 0, 1, tz], [0, 0, 0, 1]]   # rigid, mm

or, from fiducials located in both frames (rigid least squares, :func:`snakeik.sim.registration.fit_rigid`)::

    [registration]
    patient = [[x, y, z], ...]  # LPS, mm (>= 3, not collinear)
    robot = [[x, y, z], ...]    # the same points in the robot's world frame, mm

whose fiducial registration error (RMS, mm) the scene reports (:attr:`Registration.fre_mm`).
Without ``[registration]`` a scene with meshes is refused: patient and robot frames are never
assumed equal.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from snakeik.safety.meshes import MESH_INTERIORS, MESH_SPACES, MESH_UNITS, MeshObstacle

__all__ = [
    "LABEL_KEYS",
    "MESH_KEYS",
    "REGISTRATION_KEYS",
    "RIGID_TOL",
    "Registration",
    "read_registration",
    "read_surface",
]

#: Keys of a mesh-file obstacle entry.
MESH_KEYS = {"name", "mesh", "units", "space", "interior"}
#: Keys of a label-map obstacle entry.
LABEL_KEYS = {"name", "labels", "label", "units", "space", "interior", "smooth", "step"}
#: Keys of the ``[registration]`` table.
REGISTRATION_KEYS = {"matrix", "patient", "robot"}
#: Largest deviation of a registration matrix's rotation from orthonormal, ``max |R^T R - I|``.
RIGID_TOL = 1e-6


def _fail(where: str, msg: str, error: type[ValueError]) -> NoReturn:
    raise error(f"{where}: {msg}")


@dataclass(frozen=True, eq=False)
class Registration:
    """The patient (LPS) to robot-world transform of a scene.

    Parameters
    ----------
    matrix : ndarray, shape (4, 4)
        Rigid homogeneous transform, mm: ``x_world = R x_LPS + t``.
    fre_mm : float or None
        Fiducial registration error (RMS over the fiducials), mm; ``None`` for a given matrix.
    fiducials : int
        Fiducials it was fitted to (0 for a given matrix).
    patient, robot : ndarray, shape (k, 3)
        The fiducials in both frames, mm (empty for a given matrix).
    """

    matrix: NDArray[np.float64]
    fre_mm: float | None = None
    fiducials: int = 0
    patient: NDArray[np.float64] | None = None
    robot: NDArray[np.float64] | None = None

    def apply(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Map patient LPS points ``(..., 3)`` into the robot's world frame, mm."""
        out: NDArray[np.float64] = points @ self.matrix[:3, :3].T + self.matrix[:3, 3]
        return out

    def to_dict(self) -> dict[str, Any]:
        """The ``[registration]`` table."""
        if self.fiducials and self.patient is not None and self.robot is not None:
            return {"patient": self.patient.tolist(), "robot": self.robot.tolist()}
        return {"matrix": self.matrix.tolist()}


def _points(value: object, where: str, key: str, error: type[ValueError]) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        _fail(where, f"{key} must be a list of [x, y, z] (mm), got {value!r}", error)
    if arr.ndim != 2 or arr.shape[1] != 3:
        _fail(where, f"{key} must be a list of [x, y, z] (mm), got shape {arr.shape}", error)
    if not np.isfinite(arr).all():
        _fail(where, f"{key} must be finite (no NaN or inf)", error)
    return arr


def read_registration(data: object, where: str, error: type[ValueError]) -> Registration:
    """Parse a ``[registration]`` table.

    Parameters
    ----------
    data : dict
        The table.
    where : str
        Prefix of error messages (file and table).
    error : type
        The exception to raise (a ``ValueError`` subclass).

    Returns
    -------
    Registration

    Raises
    ------
    ValueError
        (``error``) naming the key: unknown keys, both or neither of ``matrix`` and the
        fiducials, a matrix that is not 4x4 rigid, fiducial sets of different sizes, fewer than 3
        or collinear fiducials.
    """
    if not isinstance(data, dict):
        _fail(where, f"expected a table/object, got {type(data).__name__}", error)
    unknown = sorted(set(data) - REGISTRATION_KEYS)
    if unknown:
        _fail(where, f"unknown key(s) {unknown}; allowed: {sorted(REGISTRATION_KEYS)}", error)
    has_fid = "patient" in data or "robot" in data
    if ("matrix" in data) == has_fid:
        _fail(where, "give either 'matrix' (4x4, mm) or fiducials 'patient' and 'robot'", error)
    if "matrix" in data:
        try:
            m = np.asarray(data["matrix"], dtype=np.float64)
        except (TypeError, ValueError):
            _fail(where, f"matrix must be 4 rows of 4 numbers, got {data['matrix']!r}", error)
        if m.shape != (4, 4):
            _fail(where, f"matrix must be 4x4, got shape {m.shape}", error)
        if not np.isfinite(m).all():
            _fail(where, "matrix must be finite (no NaN or inf)", error)
        if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], atol=0.0, rtol=0.0):
            _fail(where, f"matrix's last row must be [0, 0, 0, 1], got {m[3].tolist()}", error)
        r = m[:3, :3]
        dev = float(np.abs(r.T @ r - np.eye(3)).max())
        if dev > RIGID_TOL or np.linalg.det(r) < 0.0:
            _fail(
                where,
                f"matrix must be rigid (a rotation, no scale or mirror: max |R^T R - I| = {dev:.3g}, "
                f"det R = {np.linalg.det(r):.6g}); LPS/RAS is a frame, say it with the obstacle's 'space'",
                error,
            )
        return Registration(m)
    if "patient" not in data or "robot" not in data:
        _fail(where, "fiducials need both 'patient' (LPS, mm) and 'robot' (world, mm)", error)
    a = _points(data["patient"], where, "patient", error)
    b = _points(data["robot"], where, "robot", error)
    if a.shape != b.shape:
        _fail(where, f"patient and robot must list the same fiducials, got {len(a)} and {len(b)}", error)
    if len(a) < 3:
        _fail(where, f"a rigid fit needs at least 3 fiducials, got {len(a)}", error)
    centered = a - a.mean(axis=0)
    sv = np.linalg.svd(centered, compute_uv=False)
    if sv[1] <= 1e-9 * max(sv[0], 1.0):
        _fail(
            where, "the patient fiducials are collinear: the rotation about their line is undetermined", error
        )
    from snakeik.model.rigid import fit_rigid, fre

    fit = fit_rigid(a, b)
    return Registration(fit.matrix(), float(fre(fit, a, b)), len(a), a, b)


def _choice(
    item: Mapping[str, Any], key: str, choices: tuple[str, ...], where: str, error: type[ValueError]
) -> Any:
    value = item.get(key)
    if value is not None and value not in choices:
        _fail(where, f"{key} must be one of {list(choices)}, got {value!r}", error)
    return value


def read_surface(item: Mapping[str, Any], where: str, base_dir: str, error: type[ValueError]) -> MeshObstacle:
    """A mesh or label-map obstacle entry, read into patient LPS coordinates.

    Parameters
    ----------
    item : dict
        The entry (keys :data:`MESH_KEYS` or :data:`LABEL_KEYS`).
    where : str
        Prefix of error messages (file and entry).
    base_dir : str
        The scene file's directory (relative paths resolve against it).
    error : type
        The exception to raise for bad content (a ``ValueError`` subclass).

    Returns
    -------
    MeshObstacle
        In LPS, mm; ``spec`` the entry as given.
    """
    kind = "mesh" if "mesh" in item else "labels"
    allowed = MESH_KEYS if kind == "mesh" else LABEL_KEYS
    unknown = sorted(set(item) - allowed)
    if unknown:
        _fail(where, f"unknown key(s) {unknown} for a {kind} obstacle; allowed: {sorted(allowed)}", error)
    file = item[kind]
    if not isinstance(file, str) or not file:
        _fail(where, f"{kind} must be a file name, got {file!r}", error)
    path = Path(file)
    if not path.is_absolute() and base_dir:
        path = Path(base_dir) / path
    if not path.is_file():
        _fail(where, f"{kind}: file {str(path)!r} not found", error)
    units = _choice(item, "units", tuple(MESH_UNITS), where, error)
    space = _choice(item, "space", MESH_SPACES, where, error)
    interior = _choice(item, "interior", MESH_INTERIORS, where, error)
    name = item.get("name")
    if name is not None and not isinstance(name, str):
        _fail(where, f"name must be a string, got {name!r}", error)
    spec = dict(item)
    spec[kind] = str(path.resolve())
    try:
        if kind == "mesh":
            from snakeik.safety.meshes import load_mesh

            if units is None:
                _fail(where, 'units must be given for a mesh file ("mm" or "m"): files do not say', error)
            mesh = load_mesh(
                path, units=units, space=space, name=name, interior=interior, where=f"{where}: {file}"
            )
        else:
            from snakeik.safety.labelmaps import mesh_from_labels

            if "label" not in item:
                _fail(where, "missing field 'label' (the label value to contour)", error)
            mesh = mesh_from_labels(
                path,
                item["label"],
                units=units,
                space=space,
                name=name,
                interior=interior,
                smooth=item.get("smooth", 0),
                step=item.get("step", 1),
                where=f"{where}: {file}",
            )
    except error:
        raise
    except (ValueError, FileNotFoundError) as exc:
        raise error(str(exc)) from None
    return mesh.with_record(spec=spec)
