"""Triangle-mesh obstacles: organs and lumens from patient images (STL, OBJ, PLY), in mm.

A :class:`MeshObstacle` is data -- ``vertices (V, 3)`` in mm and ``faces (F, 3)`` -- plus how its
inside counts (``interior``):

``"solid"``
    A closed surface whose inside is obstacle (an organ).  Signed distances are negative inside.
``"free"``
    A closed surface whose inside is free space (a lumen, capped): the outside is obstacle.
``"surface"``
    The surface only (an open tube, a sheet): distances are unsigned, so only touching or
    crossing the wall counts.

Inside and outside of a closed surface are decided at the closest surface feature by its
angle-weighted pseudonormal (Baerentzen & Aanaes 2005): exact for a closed, manifold, consistently
oriented surface.  A closed file's faces are turned outward if they enclose a negative volume.

Files are read with trimesh.  Their frame is stated, never guessed: 3D Slicer (4.11 and later)
writes ``SPACE=LPS`` or ``SPACE=RAS`` into the header (STL ``solid`` line or 80-byte header, the
leading ``#`` comments of an OBJ, a PLY ``comment`` line), and :func:`read_space_tag` reads it the
way Slicer does; a file without the tag is refused unless ``space`` is given, and a tag that
contradicts ``space`` is an error.  Units (``"mm"`` or ``"m"``) are always given; an extent that
fits the other unit better by 1000x is refused.  Patient coordinates are kept in LPS (the DICOM
frame); a scene's registration maps them into the robot's world frame
(:mod:`snakeik.safety.anatomy`).

References
----------
J. A. Baerentzen, H. Aanaes, "Signed distance computation using the angle weighted
pseudonormal", IEEE TVCG 11 (2005) 243-253.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.validate import as_float_array, check_choice

if TYPE_CHECKING:
    import snakeik._core as _core

__all__ = [
    "LPS_FROM_RAS",
    "MESH_INTERIORS",
    "MESH_SPACES",
    "MESH_SUFFIXES",
    "MESH_UNITS",
    "MeshObstacle",
    "load_mesh",
    "read_space_tag",
]

#: How the inside of a mesh counts (see the module docstring).
MESH_INTERIORS = ("solid", "free", "surface")
#: Patient frames a file may be in: LPS (DICOM, Slicer's files since 4.11) or RAS (NIfTI, Slicer's views).
MESH_SPACES = ("LPS", "RAS")
#: Length units of a mesh file and their size in mm.
MESH_UNITS = {"mm": 1.0, "m": 1000.0}
#: File kinds :func:`load_mesh` reads.
MESH_SUFFIXES = (".stl", ".obj", ".ply")

# extents (bounding-box diagonal, mm) outside which a file's units are taken for the other unit by 1000x
_SMALLEST_MM = 1.0
_LARGEST_MM = 3000.0
_SPACE_RE = re.compile(rb"SPACE=(RAS|LPS)")
#: RAS -> LPS (and back): x and y change sign, a rotation by pi about z; row vectors ``p @ LPS_FROM_RAS``.
LPS_FROM_RAS = np.diag([-1.0, -1.0, 1.0])
#: What :meth:`MeshObstacle.with_record` may change: the record, not the surface.
_RECORD_FIELDS = frozenset({"name", "source", "approximation_mm", "spec"})


def _interior_code(interior: str) -> _core.MeshInterior:
    import snakeik._core as _core

    return {
        "solid": _core.MeshInterior.SOLID,
        "free": _core.MeshInterior.FREE,
        "surface": _core.MeshInterior.SURFACE,
    }[interior]


@dataclass(frozen=True, eq=False)
class MeshObstacle:
    """A triangle-mesh obstacle in the robot's world frame (or, before registration, in LPS), mm.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
        Vertex positions, mm.
    faces : ndarray of int64, shape (F, 3)
        Vertex indices of each triangle, counter-clockwise seen from outside.
    name : str
        The obstacle's name.
    interior : {"solid", "free", "surface"}
        How the inside counts (module docstring).
    closed : bool
        Whether every edge is shared by exactly two faces (a watertight surface).
    source : str
        The file it came from (``""`` if built in memory).
    approximation_mm : float
        How far, at most, the surface was moved from the one it was made from (by smoothing or a
        coarser marching-cubes step; :mod:`snakeik.safety.labelmaps`), mm; 0 for a file's own surface.

    Raises
    ------
    ValueError
        When the core refuses the mesh (a bad index, a non-finite vertex, ``interior`` "solid" or
        "free" for a surface that is not closed and consistently oriented), naming ``name``.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    name: str = "mesh"
    interior: str = "solid"
    closed: bool = True
    source: str = ""
    approximation_mm: float = 0.0
    spec: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        check_choice(self.interior, MESH_INTERIORS, "interior")
        v = np.array(as_float_array(self.vertices, "vertices"), dtype=np.float64)
        f = np.array(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"{self.name}: vertices must have shape (V, 3) in mm, got {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"{self.name}: faces must have shape (F, 3), got {f.shape}")
        v.setflags(write=False)
        f.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        _ = self.core  # build (and so check) the core mesh now, not at the first query

    def __getstate__(self) -> dict[str, Any]:
        # the compiled mesh and field are rebuilt where the obstacle is unpickled (e.g. a Dask worker)
        return {k: v for k, v in self.__dict__.items() if k not in ("core", "field")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    @cached_property
    def core(self) -> _core.Mesh:
        """The compiled mesh (box tree and pseudonormals), built once."""
        import snakeik._core as _core

        try:
            return _core.Mesh(self.vertices, self.faces, _interior_code(self.interior))
        except ValueError as exc:
            where = self.source or self.name
            raise ValueError(f"{where}: {exc}") from None

    @cached_property
    def field(self) -> _core.MeshField:
        """The conservative distance field (built on first use, then kept; snakeik/mesh_field.hpp).

        Grid spacing ``FIELD_SPACING_MM``, margin ``FIELD_MARGIN_MM`` and exact band ``FIELD_BAND_MM``
        (:mod:`snakeik.model.tolerances`); building costs one exact query per node near the surface
        (a fraction of a second for an organ).
        """
        import snakeik._core as _core
        from snakeik.model.tolerances import FIELD_BAND_MM, FIELD_MARGIN_MM, FIELD_SPACING_MM

        return _core.MeshField(self.core, FIELD_SPACING_MM, FIELD_MARGIN_MM, FIELD_BAND_MM)

    def capsule_lower_bound(self, points: ArrayLike, link_radius: float) -> NDArray[np.float64]:
        """Lower bounds of the capsule clearances from :attr:`field`: never above the exact values.

        Parameters
        ----------
        points : array_like, shape (..., k, 3)
            Joint points of chains (``k >= 2``), mm.
        link_radius : float
            Capsule radius, mm.

        Returns
        -------
        ndarray, shape (..., k - 1)
            mm; at most ``self.field.error_mm`` below the exact clearance where the link's axis comes
            within the field's band of the surface.
        """
        flat, lead = _chains(points)
        out = self.field.polyline_lower_bound(flat, float(link_radius))
        return np.asarray(out).reshape(*lead, flat.shape[1] - 1)

    def __len__(self) -> int:
        return int(self.faces.shape[0])

    @property
    def bounds(self) -> NDArray[np.float64]:
        """Axis-aligned bounds ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``, mm."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    @property
    def volume_mm3(self) -> float:
        """Enclosed volume, mm^3 (closed surfaces; > 0)."""
        return float(self.core.volume)

    def signed_distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance of points: > 0 in free space, < 0 in the obstacle, mm.

        Parameters
        ----------
        points : array_like, shape (..., 3)
            Points, mm.

        Returns
        -------
        ndarray, shape (...)
            Distances, mm (unsigned for ``interior="surface"``).
        """
        p = np.asarray(as_float_array(points, "points"), dtype=np.float64)
        if p.shape[-1:] != (3,):
            raise ValueError(f"points must have shape (..., 3) in mm, got {p.shape}")
        out = self.core.signed_distance(np.ascontiguousarray(p.reshape(-1, 3)))
        return np.asarray(out).reshape(p.shape[:-1])

    def capsule_clearance(
        self, points: ArrayLike, link_radius: float, *, tolerance_mm: float = 0.0, relative: float = 0.0
    ) -> NDArray[np.float64]:
        """Signed clearance of the capsules between consecutive points (a chain's links), mm.

        Parameters
        ----------
        points : array_like, shape (..., k, 3)
            Joint points of chains (``k >= 2``), mm.
        link_radius : float
            Capsule radius, mm.
        tolerance_mm : float
            0: exact (a clear link's gap exact, a penetration depth within ``_core.MESH_DEPTH_TOL_MM``).
            > 0: the fast conservative path -- at most this much below the exact value, never above.
        relative : float
            >= 0: the conservative path may also be this fraction of the distance low (far links).

        Returns
        -------
        ndarray, shape (..., k - 1)
            ``min over the axis of sd - link_radius``, mm; negative means the link enters the obstacle.
        """
        flat, lead = _chains(points)
        out = self.core.polyline_clearance(flat, float(link_radius), float(tolerance_mm), 1, float(relative))
        return np.asarray(out).reshape(*lead, flat.shape[1] - 1)

    def with_record(self, **changes: Any) -> MeshObstacle:
        """The same surface with other ``name``, ``source``, ``approximation_mm`` or ``spec``.

        The compiled mesh (and field) already built are kept: the surface is not rebuilt.

        Returns
        -------
        MeshObstacle
        """
        unknown = set(changes) - _RECORD_FIELDS
        if unknown:
            raise ValueError(f"with_record changes only {sorted(_RECORD_FIELDS)}, got {sorted(unknown)}")
        new = object.__new__(MeshObstacle)
        new.__dict__.update(self.__dict__)
        new.__dict__.update(changes)
        return new

    def transformed(self, matrix: ArrayLike) -> MeshObstacle:
        """The same obstacle moved by a rigid 4x4 transform ``matrix`` (mm).

        Parameters
        ----------
        matrix : array_like, shape (4, 4)
            Homogeneous rigid transform, mm.

        Returns
        -------
        MeshObstacle
        """
        m = np.asarray(matrix, dtype=np.float64)
        v = self.vertices @ m[:3, :3].T + m[:3, 3]
        return MeshObstacle(
            v,
            self.faces,
            self.name,
            self.interior,
            self.closed,
            self.source,
            self.approximation_mm,
            self.spec,
        )


def _chains(points: ArrayLike) -> tuple[NDArray[np.float64], tuple[int, ...]]:
    """Chains ``(..., k >= 2, 3)`` as one contiguous ``(N, k, 3)`` array, and their leading shape."""
    p = np.asarray(as_float_array(points, "points"), dtype=np.float64)
    if p.ndim < 2 or p.shape[-1] != 3 or p.shape[-2] < 2:
        raise ValueError(f"points must have shape (..., k >= 2, 3) in mm, got {p.shape}")
    return np.ascontiguousarray(p.reshape(-1, p.shape[-2], 3)), p.shape[:-2]


def read_space_tag(path: str | Path) -> str | None:
    """The coordinate-frame tag 3D Slicer writes into a mesh file, or ``None``.

    Searched as Slicer searches it (``vtkMRMLModelStorageNode``): the text ``SPACE=RAS`` or
    ``SPACE=LPS`` in the 80-byte header or ``solid`` line of an STL, the leading ``#`` comment
    lines of an OBJ, or the ``comment`` lines of a PLY header.

    Parameters
    ----------
    path : str or Path
        The mesh file.

    Returns
    -------
    {"LPS", "RAS"} or None
    """
    p = Path(path)
    suffix = p.suffix.lower()
    with p.open("rb") as fh:
        head = fh.read(65536)
    if suffix == ".stl":
        text = head[:80] if not head.lstrip().startswith(b"solid") else head.split(b"\n", 1)[0]
    elif suffix == ".obj":
        lines = []
        for line in head.splitlines():
            s = line.strip()
            if s and not s.startswith(b"#"):
                break
            lines.append(s)
        text = b"\n".join(lines)
    elif suffix == ".ply":
        header = head.split(b"end_header", 1)[0]
        text = b"\n".join(x for x in header.splitlines() if x.strip().startswith(b"comment"))
    else:
        return None
    found = _SPACE_RE.findall(text)
    if not found:
        return None
    return "RAS" if b"RAS" in found else "LPS"  # Slicer tests RAS first


def _faces_by_edges(faces: NDArray[np.int64]) -> NDArray[np.int64]:
    """How many faces share each undirected edge (one count per distinct edge)."""
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return np.asarray(counts, dtype=np.int64)


def merge_vertices(
    vertices: NDArray[np.float64], faces: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Coincident vertices merged (trimesh), and the triangles two of whose corners merged dropped.

    Such a triangle has no area and no place in the surface's topology.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
    faces : ndarray, shape (F, 3)

    Returns
    -------
    vertices, faces : ndarray
        The merged surface.
    """
    import trimesh

    m = trimesh.Trimesh(vertices, faces, process=True, validate=False)
    f = np.asarray(m.faces, dtype=np.int64)
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    return np.asarray(m.vertices, dtype=np.float64), f


def check_extent(vertices_mm: NDArray[np.float64], units: str, where: str) -> None:
    """Refuse a mesh whose size says its units are off by 1000x.

    Parameters
    ----------
    vertices_mm : ndarray, shape (V, 3)
        Vertices after the unit conversion, mm.
    units : str
        The units the file was read in.
    where : str
        Prefix of the message (file and key).

    Raises
    ------
    ValueError
        If the bounding-box diagonal is below 1 mm or above 3 m.
    """
    diag = float(np.linalg.norm(vertices_mm.max(axis=0) - vertices_mm.min(axis=0)))
    if diag < _SMALLEST_MM:
        raise ValueError(
            f"{where}: the mesh spans only {diag:.3g} mm with units = {units!r}; "
            'an organ in metres read as mm? (give units = "m")'
        )
    if diag > _LARGEST_MM:
        raise ValueError(
            f"{where}: the mesh spans {diag:.4g} mm with units = {units!r}; "
            'a file in mm read as metres? (give units = "mm")'
        )


def mesh_from_arrays(
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    *,
    name: str,
    interior: str | None,
    where: str,
    source: str = "",
    approximation_mm: float = 0.0,
    spec: dict[str, Any] | None = None,
) -> MeshObstacle:
    """A :class:`MeshObstacle` from merged arrays, with the topology checks of :func:`load_mesh`.

    Refuses an empty mesh and one with an edge shared by more than two faces (not manifold);
    ``interior=None`` means "solid" for a closed surface and "surface" for an open one; a closed
    surface enclosing a negative volume has its faces turned.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
        Vertices, mm (finite).
    faces : ndarray, shape (F, 3)
        Triangles.
    name : str
        The obstacle's name.
    interior : {"solid", "free", "surface"} or None
        How the inside counts (None: from the topology).
    where : str
        Prefix of error messages (file and key).
    source : str
        The file, for the record.
    approximation_mm : float
        See :class:`MeshObstacle`.
    spec : dict, optional
        The scene entry it came from (written back by ``Scene.to_dict``).

    Returns
    -------
    MeshObstacle
    """
    if len(faces) == 0:
        raise ValueError(f"{where}: the mesh has no triangles")
    counts = _faces_by_edges(faces)
    if (counts > 2).any():
        raise ValueError(
            f"{where}: {int((counts > 2).sum())} edge(s) shared by more than two faces: "
            "the surface is not manifold"
        )
    closed = bool((counts == 2).all())
    if interior is None:
        interior = "solid" if closed else "surface"
    check_choice(interior, MESH_INTERIORS, "interior")
    if interior != "surface" and not closed:
        raise ValueError(
            f"{where}: interior = {interior!r} needs a closed surface, "
            f"but {int((counts == 1).sum())} edge(s) "
            'bound a hole (use interior = "surface" for an open surface)'
        )
    if closed:
        a, b, c = (vertices[faces[:, k]] for k in range(3))
        if float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) < 0.0:
            faces = faces[:, ::-1].copy()  # inward-facing file: turn every face outward
    try:
        return MeshObstacle(
            vertices, faces, name, interior, closed, source, approximation_mm, dict(spec or {})
        )
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_mesh(
    path: str | Path,
    *,
    units: str,
    space: str | None = None,
    name: str | None = None,
    interior: str | None = None,
    where: str | None = None,
) -> MeshObstacle:
    """Read an STL, OBJ or PLY surface into patient coordinates (LPS), mm.

    Parameters
    ----------
    path : str or Path
        The file (``.stl``, ``.obj`` or ``.ply``).
    units : {"mm", "m"}
        The file's length unit (required: files do not say).
    space : {"LPS", "RAS"}, optional
        The file's patient frame.  Needed when the file carries no ``SPACE=`` tag; an error
        when it contradicts the tag.
    name : str, optional
        The obstacle's name (default: the file's stem).
    interior : {"solid", "free", "surface"}, optional
        How the inside counts (default: "solid" if the surface is closed, else "surface").
    where : str, optional
        Prefix of error messages (default: the file name).

    Returns
    -------
    MeshObstacle
        In LPS patient coordinates, mm.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        One line naming the file: an unknown suffix, no frame, a frame contradiction, an
        empty or unreadable mesh, NaN vertices, units off by 1000x, a non-manifold surface, or
        ``interior`` "solid"/"free" for an open one.
    ImportError
        If trimesh is not installed (``pip install snakeik[anatomy]``).
    """
    p = Path(path)
    here = where or p.name
    if not p.is_file():
        raise FileNotFoundError(f"{here}: mesh file not found: {str(p)!r}")
    if p.suffix.lower() not in MESH_SUFFIXES:
        raise ValueError(f"{here}: mesh files must be {', '.join(MESH_SUFFIXES)}, got {p.suffix!r}")
    check_choice(units, tuple(MESH_UNITS), "units")
    if space is not None:
        check_choice(space, MESH_SPACES, "space")
    tag = read_space_tag(p)
    if tag is not None and space is not None and tag != space:
        raise ValueError(f"{here}: the file says SPACE={tag} but space = {space!r} was given")
    frame = tag or space
    if frame is None:
        raise ValueError(
            f'{here}: the file states no frame (no SPACE=LPS or SPACE=RAS tag); give space = "LPS" or "RAS"'
        )
    try:
        import trimesh
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("reading mesh files needs trimesh: pip install snakeik[anatomy]") from exc
    try:
        raw = trimesh.load(str(p), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many kinds for a damaged file
        raise ValueError(f"{here}: cannot read the mesh ({type(exc).__name__}: {exc})") from None
    verts = np.asarray(getattr(raw, "vertices", np.empty((0, 3))), dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(getattr(raw, "faces", np.empty((0, 3))), dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise ValueError(f"{here}: the file holds no triangles")
    bad = ~np.isfinite(verts).all(axis=1)
    if bad.any():
        raise ValueError(f"{here}: vertex {int(np.argmax(bad))} is not finite (NaN or inf)")
    # merge coincident vertices (an STL stores every triangle's corners apart) to see the topology
    verts, faces = merge_vertices(verts, faces)
    verts = verts * MESH_UNITS[units]
    check_extent(verts, units, here)
    if frame == "RAS":
        verts = verts @ LPS_FROM_RAS
    return mesh_from_arrays(verts, faces, name=name or p.stem, interior=interior, where=here, source=str(p))


def _surface_gap(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], points: NDArray[np.float64]
) -> float:
    """The largest distance from `points` to the surface (vertices, faces), mm (0 without points)."""
    if len(points) == 0:
        return 0.0
    import snakeik._core as _core

    surf = _core.Mesh(vertices, faces, _core.MeshInterior.SURFACE)
    return float(np.max(np.asarray(surf.signed_distance(np.ascontiguousarray(points)))))


def surface_hausdorff_mm(
    a: tuple[NDArray[np.float64], NDArray[np.int64]], b: tuple[NDArray[np.float64], NDArray[np.int64]]
) -> float:
    """:func:`hausdorff_vertices_mm` of two surfaces given as ``(vertices, faces)`` arrays, mm."""
    return max(_surface_gap(*b, a[0]), _surface_gap(*a, b[0]))


def hausdorff_vertices_mm(a: MeshObstacle, b: MeshObstacle) -> float:
    """The symmetric vertex-to-surface Hausdorff distance between two meshes, mm.

    ``max(max over a's vertices of dist to b, max over b's vertices of dist to a)``: exact for
    the vertices, a lower bound of the surfaces' Hausdorff distance by at most the longer edge
    times the surface's deviation from flat between vertices.

    Parameters
    ----------
    a, b : MeshObstacle
        The two surfaces, mm.

    Returns
    -------
    float
        mm.
    """
    return surface_hausdorff_mm((a.vertices, a.faces), (b.vertices, b.faces))
