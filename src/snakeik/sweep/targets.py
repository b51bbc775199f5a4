"""Task regions: the grids of tip targets (mm, world frame) a design is evaluated on.

Four kinds, each a pure function, plus :class:`TargetGrid` that names one of them with its
parameters (what a sweep spec's ``[targets]`` table parses into):

* :func:`box_grid` -- a regular grid over an axis-aligned box;
* :func:`sphere_grid` -- the points of such a grid inside a sphere (a ball-shaped task region);
* :func:`joint_grid_targets` -- the FK of a regular joint grid of a reference robot, the way the
  paper builds its Table 4 workspaces (each joint in {-3.0, -2.7, ..., 3.0} for four links,
  21^4 = 194,481 configurations; the library does not import ``snakeik.paper``, so the
  construction is written here again);
* explicit points.

A seeded subsample (:func:`subsample`) keeps a sweep's cost per design bounded.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.validate import as_points, check_int

__all__ = [
    "MAX_TARGETS",
    "TARGET_KINDS",
    "TargetGrid",
    "box_grid",
    "joint_grid_targets",
    "points_digest",
    "sphere_grid",
    "subsample",
]

#: Most targets one design is evaluated on (before a subsample; a grid that would be larger raises).
MAX_TARGETS = 2_000_000
#: The kinds of :class:`TargetGrid`.
TARGET_KINDS = ("box", "sphere", "workspace", "points")

Array = NDArray[np.float64]


def _shape3(shape: ArrayLike, name: str) -> tuple[int, int, int]:
    vals = tuple(np.asarray(shape).ravel().tolist())
    if len(vals) != 3:
        raise ValueError(f"{name} must be 3 positive integers (points along x, y, z), got {shape!r}")
    out = tuple(check_int(v, f"{name}[{i}]", minimum=1, maximum=MAX_TARGETS) for i, v in enumerate(vals))
    if out[0] * out[1] * out[2] > MAX_TARGETS:
        raise ValueError(
            f"{name} {list(out)} gives more than {MAX_TARGETS} points (sweep.targets.MAX_TARGETS)"
        )
    return out[0], out[1], out[2]


def box_grid(lo: ArrayLike, hi: ArrayLike, shape: ArrayLike) -> Array:
    """A regular grid over the box ``[lo, hi]``, end points included.

    Parameters
    ----------
    lo, hi : array_like, shape (3,)
        Opposite corners, mm (``lo <= hi`` per axis).
    shape : sequence of 3 int
        Points along x, y and z (an axis with 1 point sits at the box's centre on it).

    Returns
    -------
    ndarray, shape (nx * ny * nz, 3)
        Points, mm, z fastest.

    Examples
    --------
    >>> box_grid([0, 0, 0], [10, 10, 0], (2, 3, 1)).shape
    (6, 3)
    """
    a, b = as_points(lo, "lo"), as_points(hi, "hi")
    if a.shape != (3,) or b.shape != (3,):
        raise ValueError("lo and hi must be single points (x, y, z in mm)")
    if np.any(a > b):
        raise ValueError(f"lo must be <= hi on every axis, got lo={a.tolist()} hi={b.tolist()}")
    n = _shape3(shape, "shape")
    axes = [np.linspace(a[i], b[i], n[i]) if n[i] > 1 else np.array([(a[i] + b[i]) / 2]) for i in range(3)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=-1)


def sphere_grid(center: ArrayLike, radius: float, shape: ArrayLike) -> Array:
    """The points of a regular grid over a sphere's bounding box that lie inside the sphere.

    Parameters
    ----------
    center : array_like, shape (3,)
        Sphere centre, mm.
    radius : float
        Sphere radius, mm (> 0).
    shape : sequence of 3 int
        Points of the bounding-box grid along x, y and z.

    Returns
    -------
    ndarray, shape (k, 3)
        Points with ``|p - center| <= radius``, mm.
    """
    c = as_points(center, "center")
    if c.shape != (3,):
        raise ValueError("center must be one point (x, y, z in mm)")
    r = float(radius)
    if not np.isfinite(r) or r <= 0:
        raise ValueError(f"radius must be finite and > 0 mm, got {radius!r}")
    pts = box_grid(c - r, c + r, shape)
    inside = np.linalg.norm(pts - c, axis=-1) <= r * (1 + 1e-12)  # grid points on the surface count
    return pts[inside]


def joint_grid_targets(robot_name: str, values: int, lo: float, hi: float) -> Array:
    """Tips of a regular joint grid of a preset robot: the paper's Table 4 construction.

    Every joint takes ``values`` equally spaced angles from ``lo`` to ``hi`` (end points
    included, rounded to 1e-10 rad like the paper's {-3.0, -2.7, ..., 3.0}); the targets are
    the FK of every combination, so the reference robot reaches all of them by construction.

    Parameters
    ----------
    robot_name : str
        A preset (:func:`snakeik.preset`), e.g. ``"paper-4link"``.
    values : int
        Angles per joint (the paper: 21 for four links).
    lo, hi : float
        Joint range of the grid, rad.

    Returns
    -------
    ndarray, shape (values ** n, 3)
        Tips, mm, last joint fastest.
    """
    from snakeik.model.kinematics import fk
    from snakeik.model.presets import preset

    robot = preset(robot_name)
    k = check_int(values, "values", minimum=1, maximum=MAX_TARGETS)
    if k**robot.n > MAX_TARGETS:
        raise ValueError(
            f"values ** n = {k}**{robot.n} gives more than {MAX_TARGETS} targets (sweep.targets.MAX_TARGETS)"
        )
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
        raise ValueError(f"joint range must be finite with lo <= hi (rad), got [{lo!r}, {hi!r}]")
    g = np.round(np.linspace(lo, hi, k), 10)
    mesh = np.meshgrid(*([g] * robot.n), indexing="ij")
    q = np.stack([m.ravel() for m in mesh], axis=-1)
    out: Array = fk(robot, q)
    return out


def subsample(points: ArrayLike, k: int, seed: int) -> Array:
    """A seeded random subset of ``k`` of ``points``, in their original order.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Targets, mm.
    k : int
        How many to keep (all when ``k >= N``).
    seed : int
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    ndarray, shape (min(k, N), 3)
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    k = check_int(k, "subsample", minimum=1)
    if k >= len(p):
        return p
    idx = np.sort(np.random.default_rng(seed).choice(len(p), size=k, replace=False))
    return p[idx]


def points_digest(points: ArrayLike) -> str:
    """SHA-256 (hex) of the targets' float64 bytes: the same targets give the same digest on any machine."""
    p = np.ascontiguousarray(np.asarray(points, dtype="<f8"))
    return hashlib.sha256(p.tobytes()).hexdigest()


@dataclass(frozen=True, eq=False)
class TargetGrid:
    """A task region: which :data:`TARGET_KINDS` grid, its parameters, and an optional subsample.

    Attributes
    ----------
    kind : str
        ``"box"`` (``lo``, ``hi``, ``shape``), ``"sphere"`` (``center``, ``radius``,
        ``shape``), ``"workspace"`` (``robot``, ``values``, ``joint_range``) or ``"points"``
        (``points``).
    lo, hi, center : tuple of 3 float
        mm.
    radius : float
        mm.
    shape : tuple of 3 int
        Grid points along x, y, z.
    robot : str
        Preset of a ``"workspace"`` grid.
    values : int
        Angles per joint of a ``"workspace"`` grid.
    joint_range : (float, float)
        rad.
    points : tuple of (float, float, float)
        Explicit targets, mm.
    subsample : int or None
        Keep a seeded random subset of this many targets.
    seed : int
        Seed of the subsample.
    """

    kind: str
    lo: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hi: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shape: tuple[int, int, int] = (1, 1, 1)
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 1.0
    robot: str = "paper-4link"
    values: int = 21
    joint_range: tuple[float, float] = (-3.0, 3.0)
    points: tuple[tuple[float, float, float], ...] = ()
    subsample: int | None = None
    seed: int = 0
    _cache: list[Array] = field(default_factory=list, init=False, repr=False, compare=False)

    def __getstate__(self) -> dict[str, object]:
        # ship the parameters, not the cached points: a worker rebuilds them (and the digest checks it)
        state = dict(self.__dict__)
        state["_cache"] = []
        return state

    def all_points(self) -> Array:
        """Every target of the grid before the subsample, shape (N, 3), mm."""
        if self.kind == "box":
            return box_grid(self.lo, self.hi, self.shape)
        if self.kind == "sphere":
            return sphere_grid(self.center, self.radius, self.shape)
        if self.kind == "workspace":
            return joint_grid_targets(self.robot, self.values, *self.joint_range)
        if self.kind == "points":
            return np.array(self.points, dtype=float).reshape(-1, 3)
        raise ValueError(f"kind must be one of {list(TARGET_KINDS)}, got {self.kind!r}")

    def targets(self) -> Array:
        """The task region's targets (subsampled when asked), shape (N, 3), mm; computed once.

        Returns
        -------
        ndarray, shape (N, 3)
            Read-only.
        """
        if not self._cache:
            pts = self.all_points()
            if self.subsample is not None:
                pts = subsample(pts, self.subsample, self.seed)
            pts = np.array(pts, dtype=float)
            pts.setflags(write=False)
            self._cache.append(pts)
        return self._cache[0]
