"""Scenes: organs (spheres) + a path definition + the robot, loaded from TOML/JSON.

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
    start = [1.0, 0.0, 0.0]      # direction of sample 0 from the centre (optional)
    samples = 100                # points on the closed curve
    via_points = 10              # evenly chosen among the samples

    [[organs]]
    name = "liver"
    center = [10.0, 20.0, 30.0]  # mm
    radius = 8.0                 # mm, >= 0

With ``type = "points"`` the path is ``points = [[x, y, z], ...]`` (mm), every
point a via-point.  Errors name the file, the organ (index and name) and the field.

The ``sphere_circle`` path is the great circle of the sphere ``|p - center| = radius``
in the plane through ``center`` with normal ``normal``::

    p_k = center + radius (cos t_k u + sin t_k v),   t_k = 2 pi k / samples,

with ``u`` the unit projection of ``start`` onto that plane and ``v = normal x u``
(right-handed about ``normal``).  Via-point ``j`` is sample ``round(j * samples / via_points)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from snakeik.model.files import read_mapping
from snakeik.model.tolerances import LENGTH_EPS_MM, LINK_RADIUS_MM
from snakeik.safety.obstacles import Spheres

__all__ = ["PATH_TYPES", "PathSpec", "Scene", "builtin_scene", "builtin_scenes", "load_scene"]

#: Path kinds a scene may define.
PATH_TYPES = ("sphere_circle", "points")

_SCENE_KEYS = {
    "name",
    "description",
    "robot",
    "link_radius_mm",
    "path",
    "organs",
    "lumen",
}  # [lumen] (centre-line spline, radius) is read by snakeik.motion.follow.load_follow_scene
_ORGAN_KEYS = {"name", "center", "radius"}
_PATH_KEYS = {
    "sphere_circle": {
        "type",
        "center",
        "radius",
        "radius_squared",
        "normal",
        "start",
        "samples",
        "via_points",
    },
    "points": {"type", "points"},
}
_DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "scenes"


class SceneError(ValueError):
    """A scene file or dictionary is malformed (subclass of ``ValueError``)."""


def _fail(where: str, msg: str):
    raise SceneError(f"{where}: {msg}")


def _number(value, where: str, field_name: str, *, positive=False, nonneg=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        _fail(where, f"{field_name} must be a number (mm), got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        _fail(where, f"{field_name} must be finite (no NaN or inf), got {value!r}")
    if nonneg and v < 0:
        _fail(where, f"{field_name} must be >= 0 mm, got {value!r}")
    if positive and v <= 0:
        _fail(where, f"{field_name} must be > 0, got {value!r}")
    return v


def _vector(value, where: str, field_name: str) -> np.ndarray:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        _fail(where, f"{field_name} must be 3 numbers [x, y, z] (mm), got {value!r}")
    return np.array([_number(v, where, f"{field_name}[{i}]") for i, v in enumerate(value)])


def _int(value, where: str, field_name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        _fail(where, f"{field_name} must be an integer, got {value!r}")
    if value < minimum:
        _fail(where, f"{field_name} must be >= {minimum}, got {value!r}")
    return int(value)


def _check_keys(data, allowed: set, where: str, required=()) -> None:
    if not isinstance(data, dict):
        _fail(where, f"expected a table/object, got {type(data).__name__}")
    unknown = sorted(set(data) - allowed)
    if unknown:
        _fail(where, f"unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    for key in required:
        if key not in data:
            _fail(where, f"missing field {key!r}")


@dataclass(frozen=True, eq=False)
class PathSpec:
    """A path of via-points, explicit or a sampled closed curve on a sphere.

    Attributes
    ----------
    kind : str
        ``"sphere_circle"`` or ``"points"``.
    center : ndarray, shape (3,)
        Sphere centre, mm (``sphere_circle``).
    radius : float
        Sphere radius, mm (``sphere_circle``).
    normal, start : ndarray, shape (3,)
        Plane normal and the direction of sample 0 (``sphere_circle``).
    samples, via_count : int
        Samples on the curve and via-points among them (``sphere_circle``).
    points : ndarray, shape (k, 3)
        The via-points (``points``), mm.
    """

    kind: str
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.0
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    start: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    samples: int = 0
    via_count: int = 0
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def _basis(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.normal / np.linalg.norm(self.normal)
        u = self.start - (self.start @ n) * n
        if np.linalg.norm(u) <= LENGTH_EPS_MM:
            raise SceneError("path: start must not be parallel to normal")
        u = u / np.linalg.norm(u)
        return u, np.cross(n, u)

    def dense(self) -> np.ndarray:
        """All samples of the path, shape (samples, 3), mm (the via-points for ``points``)."""
        if self.kind == "points":
            return self.points.copy()
        u, v = self._basis()
        t = 2.0 * np.pi * np.arange(self.samples) / self.samples
        return self.center + self.radius * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)

    def via_indices(self) -> np.ndarray:
        """Indices of the via-points among :meth:`dense`, shape (k,)."""
        if self.kind == "points":
            return np.arange(len(self.points))
        return np.round(np.arange(self.via_count) * self.samples / self.via_count).astype(int)

    def via_points(self) -> np.ndarray:
        """The via-points, shape (k, 3), mm."""
        return self.dense()[self.via_indices()]

    def to_dict(self) -> dict:
        if self.kind == "points":
            return {"type": "points", "points": self.points.tolist()}
        return {
            "type": self.kind,
            "center": self.center.tolist(),
            "radius": self.radius,
            "normal": self.normal.tolist(),
            "start": self.start.tolist(),
            "samples": self.samples,
            "via_points": self.via_count,
        }

    @classmethod
    def from_dict(cls, data, where: str = "path") -> PathSpec:
        if not isinstance(data, dict):
            _fail(where, f"expected a table/object, got {type(data).__name__}")
        kind = data.get("type", "sphere_circle")
        if kind not in PATH_TYPES:
            _fail(where, f"type must be one of {list(PATH_TYPES)}, got {kind!r}")
        _check_keys(data, _PATH_KEYS[kind], where)
        if kind == "points":
            if "points" not in data:
                _fail(where, "missing field 'points'")
            raw = data["points"]
            if not isinstance(raw, (list, tuple)) or len(raw) == 0:
                _fail(where, f"points must be a non-empty list of [x, y, z] (mm), got {raw!r}")
            pts = np.array([_vector(p, where, f"points[{i}]") for i, p in enumerate(raw)])
            return cls(kind=kind, points=pts)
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
        if np.linalg.norm(normal) <= LENGTH_EPS_MM:
            _fail(where, f"normal must be a non-zero vector, got {normal.tolist()}")
        samples = _int(data.get("samples", 100), where, "samples", 1)
        via = _int(data.get("via_points", 10), where, "via_points", 1)
        if via > samples:
            _fail(where, f"via_points ({via}) must be <= samples ({samples})")
        spec = cls(
            kind=kind,
            center=center,
            radius=radius,
            normal=normal,
            start=start,
            samples=samples,
            via_count=via,
        )
        try:
            spec._basis()
        except SceneError:
            _fail(where, f"start {start.tolist()} must not be parallel to normal {normal.tolist()}")
        return spec


@dataclass(frozen=True, eq=False)
class Scene:
    """Organs around a path, for one robot.

    Attributes
    ----------
    organs : Spheres
        The organs, mm.
    path : PathSpec
        The path; :meth:`PathSpec.via_points` gives the IK targets.
    robot : str
        Preset name or robot file (relative paths resolve against ``base_dir``).
    link_radius : float
        Capsule radius of every link, mm.
    name, description : str
    base_dir : str
        Directory of the scene file (for a relative robot file), or ``""``.
    """

    organs: Spheres
    path: PathSpec
    robot: str = "paper-4link"
    link_radius: float = LINK_RADIUS_MM
    name: str = ""
    description: str = ""
    base_dir: str = ""

    @property
    def centers(self) -> np.ndarray:
        """Organ centres (so a scene can be passed as ``obstacles``), shape (m, 3)."""
        return self.organs.centers

    @property
    def radii(self) -> np.ndarray:
        """Organ radii, shape (m,)."""
        return self.organs.radii

    @property
    def names(self) -> tuple:
        return self.organs.names

    def make_robot(self):
        """The scene's :class:`snakeik.Robot` (preset, or robot file)."""
        from snakeik.model.presets import preset
        from snakeik.model.robot import Robot

        spec = self.robot
        if spec.endswith((".json", ".toml")):
            p = Path(spec)
            if not p.is_absolute() and self.base_dir:
                p = Path(self.base_dir) / p
            return Robot.load(p)
        return preset(spec)

    def via_points(self) -> np.ndarray:
        """Shortcut for ``scene.path.via_points()``, shape (k, 3), mm."""
        return self.path.via_points()

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "description": self.description,
            "robot": self.robot,
            "link_radius_mm": self.link_radius,
            "path": self.path.to_dict(),
            "organs": [
                {"name": n, "center": c.tolist(), "radius": float(r)}
                for n, c, r in zip(self.organs.names, self.organs.centers, self.organs.radii)
            ],
        }

    @classmethod
    def from_dict(cls, data, *, source: str = "scene", base_dir: str = "") -> Scene:
        """Build a scene from a parsed file; errors are prefixed with ``source``."""
        _check_keys(data, _SCENE_KEYS, source, required=("path", "organs"))
        name = data.get("name", Path(source).stem if source != "scene" else "")
        if not isinstance(name, str):
            _fail(source, f"name must be a string, got {name!r}")
        desc = data.get("description", "")
        if not isinstance(desc, str):
            _fail(source, f"description must be a string, got {desc!r}")
        robot = data.get("robot", "paper-4link")
        if not isinstance(robot, str):
            _fail(source, f"robot must be a preset name or a robot file, got {robot!r}")
        rho = _number(data.get("link_radius_mm", LINK_RADIUS_MM), source, "link_radius_mm", nonneg=True)
        path = PathSpec.from_dict(data["path"], where=f"{source}: path")
        raw = data["organs"]
        if not isinstance(raw, (list, tuple)):
            _fail(source, f"organs must be a list of tables/objects, got {type(raw).__name__}")
        names, centers, radii = [], [], []
        for i, org in enumerate(raw):
            label = f"organs[{i}]"
            if isinstance(org, dict) and isinstance(org.get("name"), str):
                label += f" ({org['name']!r})"
            where = f"{source}: {label}"
            _check_keys(org, _ORGAN_KEYS, where, required=("center", "radius"))
            nm = org.get("name", f"organ{i + 1}")
            if not isinstance(nm, str):
                _fail(where, f"name must be a string, got {nm!r}")
            centers.append(_vector(org["center"], where, "center"))
            radii.append(_number(org["radius"], where, "radius", nonneg=True))
            names.append(nm)
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            _fail(source, f"organ names must be unique, repeated: {dup}")
        organs = Spheres(np.reshape(centers, (-1, 3)), np.asarray(radii, float), tuple(names))
        return cls(
            organs=organs,
            path=path,
            robot=robot,
            link_radius=rho,
            name=name,
            description=desc,
            base_dir=base_dir,
        )

    @classmethod
    def load(cls, path) -> Scene:
        """Read a scene from a ``.toml`` or ``.json`` file."""
        return load_scene(path)


def load_scene(path) -> Scene:
    """Read a scene from a ``.toml`` or ``.json`` file, or a built-in scene name.

    Parameters
    ----------
    path : str or Path
        File name, or the name of a built-in scene (see :func:`builtin_scenes`).

    Raises
    ------
    FileNotFoundError
        If the file does not exist and no built-in scene has that name.
    ValueError
        (``SceneError``) naming the file, organ and field when the content is malformed.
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
    """Names of the scenes shipped in ``snakeik/data/scenes``."""
    return sorted(f.stem for f in _DATA_DIR.glob("*.toml"))


def builtin_scene(name: str) -> Scene:
    """A shipped scene by name, e.g. ``builtin_scene("paper_fig9")``."""
    f = _DATA_DIR / f"{name}.toml"
    if not f.is_file():
        raise ValueError(f"unknown built-in scene {name!r}; known: {', '.join(builtin_scenes())}")
    return load_scene(f)
