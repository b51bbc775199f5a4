"""Scenes: obstacles (spheres, meshes, label maps) + a path definition + the robot, from TOML/JSON.

A scene file looks like this (TOML; JSON has the same structure)::

    name = "paper_fig9"
    description = "..."
    robot = "paper-4link"        # a preset name, or a robot .json/.toml file
    link_radius_mm = 3.0         # capsule radius of every link (optional)

    [path]
    type = "sphere_circle"       # or "points"
    center = [30.0, 25.0, 55.0]  # mm
    radius_squared = 33.0        # or radius = 5.745 (mm)
    normal = [0.0, 0.0, 1.0]     # normal of the great circle's plane (optional)
    start = [1.0, 0.0, 0.0]      # direction of point 0 from the center (optional)
    n_points = 100               # points on the closed curve
    via_points = 10              # evenly chosen among the points

    [[obstacles]]
    name = "liver"
    center = [10.0, 20.0, 30.0]  # mm
    radius = 8.0                 # mm, >= 0

An obstacle may also be a surface from patient images -- ``mesh = "liver.stl"`` or
``labels = "seg.nii.gz"`` with ``label = 5`` -- placed by a ``[registration]`` table
(:mod:`snakeik.safety.anatomy` gives the keys).

With ``type = "points"`` the path is ``points = [[x, y, z], ...]`` (mm), every
point a via-point.  Errors name the file, the obstacle (index and name) and the field.

Deprecated keys, still read (with a ``DeprecationWarning``): ``[[organs]]`` for
``[[obstacles]]`` (giving both is an error) and the path's ``samples`` for ``n_points``.

The ``sphere_circle`` path is the great circle of the sphere ``|p - center| = radius``
in the plane through ``center`` with normal ``normal``::

    p_k = center + radius (cos t_k u + sin t_k v),   t_k = 2 pi k / n_points,

with ``u`` the unit projection of ``start`` onto that plane and ``v = normal x u``
(right-handed about ``normal``).  Via-point ``j`` is point ``round(j * n_points / via_points)``.
In the paper's Fig. 9 scene this is the sphere of Eq. 18.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from snakeik.model.angles import TWO_PI
from snakeik.model.bounds import MAX_CURVE_POINTS
from snakeik.model.files import read_mapping
from snakeik.model.geometry import norm_last
from snakeik.model.tolerances import LENGTH_EPS_MM, LINK_RADIUS_MM
from snakeik.safety.obstacles import Obstacles, Spheres

if TYPE_CHECKING:
    from snakeik.model.robot import Robot
    from snakeik.safety.anatomy import Registration
    from snakeik.safety.meshes import MeshObstacle

__all__ = [
    "PATH_TYPES",
    "PathSpec",
    "Scene",
    "SceneError",
    "builtin_scene",
    "builtin_scenes",
    "load_scene",
]

#: Path kinds a scene may define.
PATH_TYPES = ("sphere_circle", "points")

_SCENE_KEYS = {
    "name",
    "description",
    "robot",
    "link_radius_mm",
    "path",
    "obstacles",
    "organs",  # deprecated alias of "obstacles"
    "lumen",
    "registration",
}  # [lumen] (center-line spline, radius) is read by snakeik.motion.follow.load_follow_scene
_OBSTACLE_KEYS = {"name", "center", "radius"}
_SURFACE_KINDS = ("center", "mesh", "labels")  # exactly one names an obstacle's kind
# a registered mesh farther than this from the robot's base, beyond its reach, is taken for a frame mix-up
_FAR_MM = 1000.0
_PATH_KEYS = {
    "sphere_circle": {
        "type",
        "center",
        "radius",
        "radius_squared",
        "normal",
        "start",
        "n_points",
        "samples",  # deprecated alias of "n_points"
        "via_points",
    },
    "points": {"type", "points"},
}
_DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "scenes"

Vector = NDArray[np.float64]


class SceneError(ValueError):
    """A scene file or dictionary is malformed (subclass of ``ValueError``)."""


def _fail(where: str, msg: str) -> NoReturn:
    raise SceneError(f"{where}: {msg}")


def _robot_file(spec: str, base_dir: str) -> Path | None:
    """The robot file a scene's ``robot`` names (relative to ``base_dir``), or None for a preset name."""
    if not spec.endswith((".json", ".toml")):
        return None
    p = Path(spec)
    return Path(base_dir) / p if not p.is_absolute() and base_dir else p


def _load_robot(spec: str, base_dir: str) -> Robot:
    """The robot a scene's ``robot`` names: a preset, or a robot file relative to ``base_dir``."""
    from snakeik.model.presets import preset
    from snakeik.model.robot import Robot

    p = _robot_file(spec, base_dir)
    return preset(spec) if p is None else Robot.load(p)


def _check_robot(spec: str, where: str, base_dir: str) -> None:
    """Refuse, at load time, a ``robot`` that is neither a preset nor an existing robot file."""
    p = _robot_file(spec, base_dir)
    if p is not None:
        if not p.is_file():
            _fail(where, f"robot: robot file {str(p)!r} not found")
        return
    from snakeik.model.presets import preset

    try:
        preset(spec)
    except ValueError as exc:
        _fail(where, f"robot: {exc}")


def _deprecated_key(where: str, old: str, new: str) -> None:
    warnings.warn(f"{where}: key {old!r} is deprecated, use {new!r}", DeprecationWarning, stacklevel=4)


def _number(
    value: object, where: str, field_name: str, *, positive: bool = False, nonneg: bool = False
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        _fail(where, f"{field_name} must be a number (mm), got {value!r}")
    try:
        v = float(value)
    except OverflowError:  # a JSON integer beyond the float range
        _fail(where, f"{field_name} must be finite (no NaN or inf), got an integer too large for a float")
    if not math.isfinite(v):
        _fail(where, f"{field_name} must be finite (no NaN or inf), got {value!r}")
    if nonneg and v < 0:
        _fail(where, f"{field_name} must be >= 0 mm, got {value!r}")
    if positive and v <= 0:
        _fail(where, f"{field_name} must be > 0, got {value!r}")
    return v


def _vector(value: object, where: str, field_name: str) -> Vector:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        _fail(where, f"{field_name} must be 3 numbers [x, y, z] (mm), got {value!r}")
    return np.array([_number(v, where, f"{field_name}[{i}]") for i, v in enumerate(value)])


def _int(value: object, where: str, field_name: str, minimum: int, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        _fail(where, f"{field_name} must be an integer, got {value!r}")
    if value < minimum:
        _fail(where, f"{field_name} must be >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        _fail(where, f"{field_name} must be <= {maximum} (a size bound, snakeik.model.bounds), got {value!r}")
    return int(value)


def _check_keys(
    data: object, allowed: Collection[str], where: str, required: Sequence[str] = ()
) -> Mapping[str, Any]:
    if not isinstance(data, dict):
        _fail(where, f"expected a table/object, got {type(data).__name__}")
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        _fail(where, f"unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    for key in required:
        if key not in data:
            _fail(where, f"missing field {key!r}")
    return data


def _aliased(data: Mapping[str, Any], new: str, old: str, where: str) -> str | None:
    """The key under which ``data`` holds ``new`` (or its deprecated alias ``old``), or ``None``."""
    if new in data and old in data:
        _fail(where, f"give {new!r} or its deprecated alias {old!r}, not both")
    if old in data:
        _deprecated_key(where, old, new)
        return old
    return new if new in data else None


@dataclass(frozen=True, eq=False)
class PathSpec:
    """A path of via-points, explicit or a sampled closed curve on a sphere.

    Parameters
    ----------
    kind : str
        ``"sphere_circle"`` or ``"points"``.
    center : ndarray, shape (3,)
        Sphere center, mm (``sphere_circle``).
    radius : float
        Sphere radius, mm (``sphere_circle``).
    normal : ndarray, shape (3,)
        Normal of the circle's plane (``sphere_circle``).
    start : ndarray, shape (3,)
        Direction of point 0 from the center (``sphere_circle``).
    n_points : int
        Points on the closed curve (``sphere_circle``; file key ``n_points``).
    via_count : int
        Via-points among them (``sphere_circle``; file key ``via_points``).
    points : ndarray, shape (k, 3)
        The via-points (``points``), mm.
    """

    kind: str
    center: Vector = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.0
    normal: Vector = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    start: Vector = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    n_points: int = 0
    via_count: int = 0
    points: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))

    def _basis(self) -> tuple[Vector, Vector]:
        n = self.normal / norm_last(self.normal)
        u = self.start - (self.start @ n) * n
        if norm_last(u) <= LENGTH_EPS_MM:
            raise SceneError("path: start must not be parallel to normal")
        u = u / norm_last(u)
        return u, np.cross(n, u)

    def dense(self) -> NDArray[np.float64]:
        """All points of the path.

        Returns
        -------
        ndarray, shape (n_points, 3)
            Points on the circle, mm (the via-points for ``kind="points"``).
        """
        if self.kind == "points":
            return self.points.copy()
        u, v = self._basis()
        t = TWO_PI * np.arange(self.n_points) / self.n_points
        out: NDArray[np.float64] = self.center + self.radius * (
            np.cos(t)[:, None] * u + np.sin(t)[:, None] * v
        )
        return out

    def via_indices(self) -> NDArray[np.intp]:
        """Indices of the via-points among :meth:`dense`.

        Returns
        -------
        ndarray of int, shape (k,)
        """
        if self.kind == "points":
            return np.arange(len(self.points))
        return np.round(np.arange(self.via_count) * self.n_points / self.via_count).astype(np.intp)

    def via_points(self) -> NDArray[np.float64]:
        """The via-points.

        Returns
        -------
        ndarray, shape (k, 3)
            Via-points, mm.
        """
        return self.dense()[self.via_indices()]

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form, as written in a scene file's ``[path]`` table.

        Returns
        -------
        dict
            Read back by :meth:`from_dict`.
        """
        if self.kind == "points":
            return {"type": "points", "points": self.points.tolist()}
        return {
            "type": self.kind,
            "center": self.center.tolist(),
            "radius": self.radius,
            "normal": self.normal.tolist(),
            "start": self.start.tolist(),
            "n_points": self.n_points,
            "via_points": self.via_count,
        }

    @classmethod
    def from_dict(cls, data: object, where: str = "path") -> PathSpec:
        """Build a path from a scene file's ``[path]`` table.

        Parameters
        ----------
        data : dict
            The table (see the module docstring for its keys).
        where : str
            Prefix of error messages.

        Returns
        -------
        PathSpec

        Raises
        ------
        SceneError
            Naming ``where`` and the field, when the table is malformed.
        """
        if not isinstance(data, dict):
            _fail(where, f"expected a table/object, got {type(data).__name__}")
        kind = data.get("type", "sphere_circle")
        if kind not in PATH_TYPES:
            _fail(where, f"type must be one of {list(PATH_TYPES)}, got {kind!r}")
        _check_keys(data, _PATH_KEYS[kind], where)
        if kind == "points":
            return cls._points_from_dict(data, where)
        return cls._circle_from_dict(data, where)

    @classmethod
    def _points_from_dict(cls, data: Mapping[str, Any], where: str) -> PathSpec:
        if "points" not in data:
            _fail(where, "missing field 'points'")
        raw = data["points"]
        if not isinstance(raw, (list, tuple)) or len(raw) == 0:
            _fail(where, f"points must be a non-empty list of [x, y, z] (mm), got {raw!r}")
        pts = np.array([_vector(p, where, f"points[{i}]") for i, p in enumerate(raw)])
        return cls(kind="points", points=pts)

    @classmethod
    def _circle_from_dict(cls, data: Mapping[str, Any], where: str) -> PathSpec:
        if "center" not in data:
            _fail(where, "missing field 'center'")
        center = _vector(data["center"], where, "center")
        if ("radius" in data) == ("radius_squared" in data):
            _fail(where, "give exactly one of 'radius' (mm) or 'radius_squared' (mm^2)")
        if "radius" in data:
            radius = _number(data["radius"], where, "radius", positive=True)
        else:
            radius = math.sqrt(_number(data["radius_squared"], where, "radius_squared", positive=True))
        normal = _vector(data.get("normal", [0.0, 0.0, 1.0]), where, "normal")
        start = _vector(data.get("start", [1.0, 0.0, 0.0]), where, "start")
        if norm_last(normal) <= LENGTH_EPS_MM:
            _fail(where, f"normal must be a non-zero vector, got {normal.tolist()}")
        key = _aliased(data, "n_points", "samples", where) or "n_points"
        n_points = _int(data.get(key, 100), where, key, 1, MAX_CURVE_POINTS)
        via = _int(data.get("via_points", 10), where, "via_points", 1)
        if via > n_points:
            _fail(where, f"via_points ({via}) must be <= {key} ({n_points})")
        spec = cls(
            kind="sphere_circle",
            center=center,
            radius=radius,
            normal=normal,
            start=start,
            n_points=n_points,
            via_count=via,
        )
        try:
            spec._basis()
        except SceneError:
            _fail(where, f"start {start.tolist()} must not be parallel to normal {normal.tolist()}")
        return spec


def _read_obstacles(
    data: Mapping[str, Any], source: str, base_dir: str
) -> tuple[Spheres, list[MeshObstacle]]:
    """The ``[[obstacles]]`` (or deprecated ``[[organs]]``) tables: spheres, and meshes in patient LPS."""
    key = _aliased(data, "obstacles", "organs", source)
    if key is None:
        _fail(source, "missing field 'obstacles'")
    raw = data[key]
    if not isinstance(raw, (list, tuple)):
        _fail(source, f"{key} must be a list of tables/objects, got {type(raw).__name__}")
    names: list[str] = []
    centers: list[Vector] = []
    radii: list[float] = []
    sphere_names: list[str] = []
    meshes: list[MeshObstacle] = []
    for i, item in enumerate(raw):
        label = f"{key}[{i}]"
        if isinstance(item, dict) and isinstance(item.get("name"), str):
            label += f" ({item['name']!r})"
        where = f"{source}: {label}"
        if isinstance(item, dict) and sum(k in item for k in _SURFACE_KINDS) > 1:
            _fail(where, f"give one of {list(_SURFACE_KINDS)} (a sphere, a mesh file or a label map)")
        if isinstance(item, dict) and ("mesh" in item or "labels" in item):
            from snakeik.safety.anatomy import read_surface

            if "name" not in item:
                item = {**item, "name": f"obstacle{i + 1}"}
            mesh = read_surface(item, where, base_dir, SceneError)
            meshes.append(mesh)
            names.append(mesh.name)
            continue
        item = _check_keys(item, _OBSTACLE_KEYS, where, required=("center", "radius"))
        nm = item.get("name", f"obstacle{i + 1}")
        if not isinstance(nm, str):
            _fail(where, f"name must be a string, got {nm!r}")
        centers.append(_vector(item["center"], where, "center"))
        radii.append(_number(item["radius"], where, "radius", nonneg=True))
        names.append(nm)
        sphere_names.append(nm)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        _fail(source, f"obstacle names must be unique, repeated: {dup}")
    spheres = Spheres(np.reshape(centers, (-1, 3)), np.asarray(radii, float), tuple(sphere_names))
    return spheres, meshes


def _place_meshes(
    meshes: list[MeshObstacle], registration: Registration | None, robot: str, source: str, base_dir: str
) -> tuple[MeshObstacle, ...]:
    """Meshes moved from patient LPS into the robot's world frame, with a check for gross frame mix-ups."""
    if not meshes:
        return ()
    if registration is None:
        _fail(
            source,
            f"mesh obstacles ({', '.join(repr(m.name) for m in meshes)}) are in patient coordinates: "
            "add a [registration] table (matrix, or patient and robot fiducials)",
        )
    placed = tuple(m.transformed(registration.matrix) for m in meshes)
    if registration.patient is not None and len(registration.patient):
        fid = registration.patient
        spread = float(np.linalg.norm(fid.max(axis=0) - fid.min(axis=0)))
        for m in meshes:
            lo, hi = m.bounds
            gap = float(
                np.linalg.norm(np.maximum(0.0, np.maximum(lo - fid.max(axis=0), fid.min(axis=0) - hi)))
            )
            if gap > 2.0 * spread + float(np.linalg.norm(hi - lo)):
                _fail(
                    source,
                    f"obstacle {m.name!r} lies {gap:.0f} mm from the patient fiducials "
                    f"(spread {spread:.0f} mm): "
                    "a frame mix-up (its space, or the fiducials' LPS)?",
                )
    base, reach = _robot_reach(robot, base_dir)
    for m in placed:
        near = float(np.min(np.linalg.norm(m.vertices - base, axis=1)))
        if near > reach + _FAR_MM:
            _fail(
                source,
                f"obstacle {m.name!r} lies {near:.0f} mm from the robot's base after registration (reach "
                f"{reach:.0f} mm): a wrong space, unit or registration?",
            )
    return placed


def _robot_reach(robot: str, base_dir: str) -> tuple[Vector, float]:
    """The robot's base point and a bound of its reach (links plus insertion travel; inf if unbounded), mm."""
    r = _load_robot(robot, base_dir)
    # an unbounded insertion stage reaches anywhere along its axis: no bound (the check is then skipped)
    reach = (
        float(np.sum(np.hypot(r.a, r.d)))
        + abs(float(r.insertion))
        + float(np.max(np.abs(r.insertion_limits)))
    )
    return np.asarray(r.base, dtype=float)[:3, 3], reach


def _string(data: Mapping[str, Any], key: str, default: str, source: str, what: str) -> str:
    value = data.get(key, default)
    if not isinstance(value, str):
        _fail(source, f"{key} must be {what}, got {value!r}")
    return value


@dataclass(frozen=True, eq=False)
class Scene:
    """Obstacles around a path, for one robot.

    A scene can be passed wherever ``obstacles`` are expected: it has
    ``centers``, ``radii`` and ``names`` (``centers`` and ``radii`` raise
    :class:`~snakeik.safety.obstacles.MeshesNotSupported` when the scene has meshes).

    Parameters
    ----------
    obstacles : Obstacles
        The obstacles, mm (file key ``[[obstacles]]``): spheres and meshes, in the robot's world
        frame.
    path : PathSpec
        The path; :meth:`PathSpec.via_points` gives the IK targets.
    robot : str
        Preset name or robot file (relative paths resolve against ``base_dir``).
    link_radius : float
        Capsule radius of every link, mm.
    name : str
        Scene name.
    description : str
        One line of prose.
    base_dir : str
        Directory of the scene file (for a relative robot file), or ``""``.
    registration : Registration or None
        The patient-to-world transform (file key ``[registration]``), with its FRE.
    """

    obstacles: Obstacles
    path: PathSpec
    robot: str = "paper-4link"
    link_radius: float = LINK_RADIUS_MM
    name: str = ""
    description: str = ""
    base_dir: str = ""
    registration: Registration | None = None

    def __post_init__(self) -> None:
        if isinstance(self.obstacles, Spheres):
            object.__setattr__(self, "obstacles", Obstacles(self.obstacles))

    @property
    def organs(self) -> Obstacles:
        """Deprecated alias of :attr:`obstacles`."""
        warnings.warn("Scene.organs is deprecated, use Scene.obstacles", DeprecationWarning, stacklevel=2)
        return self.obstacles

    @property
    def centers(self) -> NDArray[np.float64]:
        """Obstacle centers, shape (m, 3), mm."""
        return self.obstacles.centers

    @property
    def radii(self) -> NDArray[np.float64]:
        """Obstacle radii, shape (m,), mm."""
        return self.obstacles.radii

    @property
    def names(self) -> tuple[str, ...]:
        """Obstacle names: the spheres', then the meshes'."""
        return self.obstacles.names

    @property
    def meshes(self) -> tuple[MeshObstacle, ...]:
        """The mesh obstacles, in the robot's world frame."""
        return self.obstacles.meshes

    def make_robot(self) -> Robot:
        """The scene's robot.

        Returns
        -------
        Robot
            The preset named by :attr:`robot`, or the robot file it names.
        """
        return _load_robot(self.robot, self.base_dir)

    def via_points(self) -> NDArray[np.float64]:
        """Shortcut for ``scene.path.via_points()``.

        Returns
        -------
        ndarray, shape (k, 3)
            Via-points, mm.
        """
        return self.path.via_points()

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form of the scene file (obstacles under ``obstacles``).

        Returns
        -------
        dict
            Read back by :meth:`from_dict`.
        """
        obs = self.obstacles.spheres
        out: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "robot": self.robot,
            "link_radius_mm": self.link_radius,
            "path": self.path.to_dict(),
            "obstacles": [
                {"name": n, "center": c.tolist(), "radius": float(r)}
                for n, c, r in zip(obs.names, obs.centers, obs.radii, strict=True)
            ]
            + [dict(m.spec) for m in self.obstacles.meshes],
        }
        if self.registration is not None:
            out["registration"] = self.registration.to_dict()
        return out

    def save(self, path: str | Path) -> Path:
        """Write the scene to ``.json`` (stdlib) or ``.toml`` (needs ``tomli-w``).

        Parameters
        ----------
        path : str or Path
            Output file; its suffix picks the format.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        ValueError
            If the suffix is neither ``.toml`` nor ``.json``.
        OSError
            If writing fails; an existing file at ``path`` is then left untouched.
        """
        from snakeik.model.files import write_mapping

        return write_mapping(path, self.to_dict(), "scene")

    @classmethod
    def from_dict(cls, data: object, *, source: str = "scene", base_dir: str = "") -> Scene:
        """Build a scene from a parsed file.

        Parameters
        ----------
        data : dict
            The parsed file (see the module docstring for its keys).
        source : str
            Prefix of error messages (the file name).
        base_dir : str
            Directory against which a relative robot file resolves.

        Returns
        -------
        Scene

        Raises
        ------
        SceneError
            Naming ``source``, the obstacle and the field, when the content is malformed.
        """
        data = _check_keys(data, _SCENE_KEYS, source, required=("path",))
        name = _string(data, "name", Path(source).stem if source != "scene" else "", source, "a string")
        desc = _string(data, "description", "", source, "a string")
        robot = _string(data, "robot", "paper-4link", source, "a preset name or a robot file")
        _check_robot(robot, source, base_dir)
        rho = _number(data.get("link_radius_mm", LINK_RADIUS_MM), source, "link_radius_mm", nonneg=True)
        path = PathSpec.from_dict(data["path"], where=f"{source}: path")
        registration = None
        if "registration" in data:
            from snakeik.safety.anatomy import read_registration

            registration = read_registration(data["registration"], f"{source}: registration", SceneError)
        spheres, meshes = _read_obstacles(data, source, base_dir)
        placed = _place_meshes(meshes, registration, robot, source, base_dir)
        return cls(
            obstacles=Obstacles(spheres, placed),
            path=path,
            robot=robot,
            link_radius=rho,
            name=name,
            description=desc,
            base_dir=base_dir,
            registration=registration,
        )

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        """Read a scene from a ``.toml`` or ``.json`` file (see :func:`load_scene`).

        Parameters
        ----------
        path : str or Path
            File name, or the name of a built-in scene.

        Returns
        -------
        Scene
        """
        return load_scene(path)


def load_scene(path: str | Path) -> Scene:
    """Read a scene from a ``.toml`` or ``.json`` file, or a built-in scene name.

    Parameters
    ----------
    path : str or Path
        File name, or the name of a built-in scene (see :func:`builtin_scenes`).

    Returns
    -------
    Scene

    Raises
    ------
    FileNotFoundError
        If the file does not exist and no built-in scene has that name.
    ValueError
        (``SceneError``) naming the file, obstacle and field when the content is malformed.
    """
    p = Path(path)
    if not p.is_file():
        if str(path) in builtin_scenes():
            return builtin_scene(str(path))
        raise FileNotFoundError(
            f"scene file not found: {str(path)!r} (built-in scenes: {', '.join(builtin_scenes())})"
        )
    data = read_mapping(p, "scene", error=SceneError)
    return Scene.from_dict(data, source=p.name, base_dir=str(p.resolve().parent))


def builtin_scenes() -> list[str]:
    """Names of the scenes shipped in ``snakeik/data/scenes``.

    Returns
    -------
    list of str
        Sorted scene names, e.g. ``["lumen_demo", "paper_fig9"]``.
    """
    return sorted(f.stem for f in _DATA_DIR.glob("*.toml"))


def builtin_scene(name: str) -> Scene:
    """A shipped scene by name.

    Parameters
    ----------
    name : str
        One of :func:`builtin_scenes`.

    Returns
    -------
    Scene

    Raises
    ------
    ValueError
        If no built-in scene has that name.

    Examples
    --------
    >>> from snakeik.safety.scene import builtin_scene
    >>> len(builtin_scene("paper_fig9").obstacles)
    3
    """
    f = _DATA_DIR / f"{name}.toml"
    if not f.is_file():
        raise ValueError(f"unknown built-in scene {name!r}; known: {', '.join(builtin_scenes())}")
    return load_scene(f)
