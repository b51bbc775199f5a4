"""Follow-the-lead scene files: a :mod:`snakeik.safety.scene` file plus its lumen.

:func:`load_follow_scene` reads the scene's obstacles, robot and path (the lumen's center-line
control points) and the optional ``[lumen]`` table (radius, spline), and returns a
:class:`FollowScene`: the dense center-line is the tip path for
:func:`~snakeik.motion.follow.plan_follow`, the radius is for
:func:`~snakeik.motion.follow.follow_metrics`.  Lengths in mm.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from snakeik.model.files import read_mapping
from snakeik.model.validate import check_choice, check_positive
from snakeik.motion.curves import catmull_rom
from snakeik.safety.obstacles import Obstacles
from snakeik.safety.scene import Scene

__all__ = ["FollowScene", "load_follow_scene"]


@dataclass(frozen=True, eq=False)
class FollowScene:
    """A scene (:class:`snakeik.safety.scene.Scene`) plus its lumen.

    Attributes
    ----------
    scene : Scene
        Obstacles, robot name, link radius; ``scene.path`` holds the lumen's
        center-line control points (``type = "points"``).
    centerline : ndarray, shape (k, 3)
        The dense center-line (the tip path), mm.
    lumen_radius : float or None
        Lumen radius, mm.
    """

    scene: Scene
    centerline: NDArray[np.float64]
    lumen_radius: float | None

    @property
    def obstacles(self) -> Obstacles:
        """The scene's obstacles (spheres and meshes)."""
        return self.scene.obstacles

    @property
    def link_radius(self) -> float:
        """The scene's link radius, mm."""
        return float(self.scene.link_radius)


_SCENES_DIR = Path(__file__).resolve().parents[2] / "data" / "scenes"
_LUMEN_KEYS = {"radius", "spline", "points_per_segment", "samples_per_segment", "start_tangent"}


@dataclass(frozen=True, eq=False)
class _Lumen:
    centerline: NDArray[np.float64]
    radius: float | None


def _lumen_from(data: object, where: str, control: NDArray[np.float64]) -> _Lumen:
    """The ``[lumen]`` table: the dense center-line through ``control`` and the radius."""
    if data is None:
        return _Lumen(control, None)
    if not isinstance(data, dict):
        raise ValueError(f"{where}: lumen must be a table, got {type(data).__name__}")
    unknown = sorted(set(data) - _LUMEN_KEYS)
    if unknown:
        allowed = sorted(_LUMEN_KEYS - {"samples_per_segment"})
        raise ValueError(f"{where}: lumen: unknown key(s) {unknown}; allowed: {allowed}")
    radius = data.get("radius")
    if radius is not None:
        radius = check_positive(radius, f"{where}: lumen.radius")
    spline = data.get("spline", "catmull-rom")
    check_choice(spline, ("catmull-rom", "polyline"), f"{where}: lumen.spline")
    if spline == "polyline":
        return _Lumen(control, radius)
    key = "points_per_segment"
    if "samples_per_segment" in data:
        if key in data:
            raise ValueError(
                f"{where}: lumen: give 'points_per_segment' or its old name 'samples_per_segment', not both"
            )
        warnings.warn(
            f"{where}: lumen key 'samples_per_segment' is deprecated, use 'points_per_segment'",
            DeprecationWarning,
            stacklevel=4,
        )
        key = "samples_per_segment"
    pps = data.get(key, 24)
    if isinstance(pps, bool) or not isinstance(pps, int):
        raise TypeError(f"{where}: lumen.{key} must be an integer, got {pps!r}")
    return _Lumen(catmull_rom(control, pps, start_tangent=data.get("start_tangent")), radius)


def load_follow_scene(path: str | Path) -> FollowScene:
    """Read a follow-the-lead scene (TOML/JSON, or a built-in name such as ``"lumen_demo"``).

    The file is a :mod:`snakeik.safety.scene` file (``[[obstacles]]``, ``[path]`` with
    ``type = "points"``, ``robot``, ``link_radius_mm``) plus an optional
    ``[lumen]`` table read here::

        [lumen]
        radius = 10.0                 # mm
        spline = "catmull-rom"        # or "polyline": the path points as they are
        points_per_segment = 24       # (old name samples_per_segment still read)
        start_tangent = [1.0, 0.0, 0.0]

    Parameters
    ----------
    path : str or Path
        Scene file, or the name of a built-in scene.

    Returns
    -------
    FollowScene

    Raises
    ------
    FileNotFoundError, ValueError
    """
    p = Path(path)
    if not p.is_file():
        builtin = _SCENES_DIR / f"{path}.toml"
        if builtin.is_file():
            p = builtin
        else:
            raise FileNotFoundError(f"scene file not found: {str(path)!r}")
    data = dict(read_mapping(p, "scene"))
    lumen = data.pop("lumen", None)
    scene = Scene.from_dict(data, source=p.name, base_dir=str(p.resolve().parent))
    control = scene.path.dense()
    if control.shape[0] < 2:
        raise ValueError(
            f"{p.name}: path needs at least 2 points for follow-the-lead, got {control.shape[0]}"
        )
    lum = _lumen_from(lumen, p.name, control)
    return FollowScene(scene=scene, centerline=lum.centerline, lumen_radius=lum.radius)
