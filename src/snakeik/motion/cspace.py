"""Batched validity checks of configurations and joint-space edges, for the planners.

One :class:`ConfigChecker` holds a robot, its obstacles and the required clearance, and tests
configurations and edges in the compiled core (``cpp/src/cspace.cpp``, ``snakeik._core.ConfigSpace``):
forward kinematics of the joint points and the capsule clearance of every link to every sphere (the
``"capsule"`` detector of :mod:`snakeik.safety.collision`) and mesh (its field's lower bound).
For reports, edges (joint-space straight lines) are sampled as :mod:`snakeik.motion.path` samples
transitions (:meth:`ConfigChecker.edges_clearance`): with ``K = ceil(V / (2 sweep_tol_mm))``
steps, ``V = sum_j |dq_j| R_j``, no point of the chain is farther than ``sweep_tol_mm``
from a sample, so an edge whose samples all have clearance >= ``c + sweep_tol_mm`` has
clearance >= ``c`` everywhere (the clearance is 1-Lipschitz in the link end points).
Many edges are checked in one pass as well (their samples stacked).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.model.kinematics import fk_joints
from snakeik.model.native import core_chain
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import LINK_RADIUS_MM, SWEEP_TOL_MM
from snakeik.model.validate import check_positive
from snakeik.safety.obstacles import Obstacles, ObstaclesLike, Spheres

if TYPE_CHECKING:
    from snakeik.safety.meshes import MeshObstacle

__all__ = ["EDGE_FIRST_INTERVALS", "MAX_EDGE_SAMPLES", "ConfigChecker"]

Array = NDArray[np.float64]

#: Most samples of one batched edge check (bounds memory: ~100 bytes per sample, link and obstacle).
MAX_EDGE_SAMPLES = 2_000_000
#: The most intervals an edge's certification starts with (:meth:`ConfigChecker.edges_valid`).
EDGE_FIRST_INTERVALS = 32


@dataclass(frozen=True, eq=False)
class ConfigChecker:
    """Clearance and validity of configurations and edges against spheres and meshes.

    Build with :meth:`build`.  A configuration is *valid* when it is inside the joint
    limits and its minimum capsule clearance is ``>= required_mm``; an edge is valid when
    every sample is (``required_mm + sweep_tol_mm`` at the samples, see the module docstring).

    Attributes
    ----------
    robot : Robot
    centers : ndarray, shape (m, 3)
        Obstacle centers, mm (world frame).
    radii : ndarray, shape (m,)
        Obstacle radii plus the link radius, mm.
    required_mm : float
        Clearance a configuration must keep, mm.
    sweep_tol_mm : float
        Edge sampling tolerance, mm.
    lo, hi : ndarray, shape (n,)
        Joint limits, rad.
    reach : ndarray, shape (n,)
        ``R_j``, mm per rad.
    meshes : tuple of MeshObstacle
        Mesh obstacles (world frame): a link's clearance to them is the distance field's lower bound
        (``MeshObstacle.capsule_lower_bound``), so every validity verdict stays on the safe side.
    link_radius : float
        Capsule radius of every link, mm (for the meshes; the spheres' radii include it).
    """

    robot: Robot
    centers: Array
    radii: Array
    required_mm: float
    sweep_tol_mm: float
    lo: Array
    hi: Array
    reach: Array
    _base_rot: Array
    _base_pt: Array
    _a: Array
    _d: Array
    _ca: Array
    _sa: Array
    _off: Array
    _space: _core.ConfigSpace
    meshes: tuple[MeshObstacle, ...] = ()
    link_radius: float = 0.0

    @classmethod
    def build(
        cls,
        robot: Robot,
        obstacles: ObstaclesLike | None,
        *,
        link_radius: float = LINK_RADIUS_MM,
        required_mm: float = 0.0,
        sweep_tol_mm: float = SWEEP_TOL_MM,
    ) -> ConfigChecker:
        """A checker for ``robot`` among ``obstacles`` (mm; None or empty: everything is free).

        Parameters
        ----------
        robot : Robot
        obstacles : Spheres, Obstacles (spheres and meshes), a scene or (centers, radii), optional
        link_radius : float
            Capsule radius of every link, mm (>= 0).
        required_mm : float
            Clearance a valid configuration keeps, mm (>= 0).
        sweep_tol_mm : float
            Edge sampling tolerance, mm (> 0).
        """
        robot = check_robot(robot)
        rho = check_positive(link_radius, "link_radius", allow_zero=True)
        req = check_positive(required_mm, "required_mm", allow_zero=True)
        tol = check_positive(sweep_tol_mm, "sweep_tol_mm")
        obs = Obstacles.coerce(obstacles if obstacles is not None else Spheres(np.zeros((0, 3)), np.zeros(0)))
        sp = obs.spheres
        z = np.zeros(robot.n)
        pts = fk_joints(robot, z)
        # base frame: rotation from the first DH frame at q = 0 with theta removed is the world base
        base = np.asarray(robot.base, dtype=float)
        lengths = np.hypot(robot.a, robot.d)
        reach = np.maximum(np.cumsum(lengths[::-1])[::-1], 1e-9)
        return cls(
            robot=robot,
            centers=sp.centers.copy(),
            radii=sp.radii + rho,
            required_mm=req,
            sweep_tol_mm=tol,
            lo=np.asarray(robot.limits, dtype=float)[:, 0].copy(),
            hi=np.asarray(robot.limits, dtype=float)[:, 1].copy(),
            reach=reach,
            _base_rot=base[:3, :3].copy(),
            _base_pt=pts[0].copy(),
            _a=np.asarray(robot.a, dtype=float),
            _d=np.asarray(robot.d, dtype=float),
            _ca=np.cos(np.asarray(robot.alpha, dtype=float)),
            _sa=np.sin(np.asarray(robot.alpha, dtype=float)),
            _off=np.asarray(robot.theta_offset, dtype=float),
            meshes=obs.meshes,
            link_radius=rho,
            _space=_core.ConfigSpace(
                core_chain(robot),
                np.ascontiguousarray(sp.centers, dtype=float).reshape(-1, 3),
                np.ascontiguousarray(sp.radii + rho, dtype=float),
                [m.field for m in obs.meshes],
                float(rho),
                np.ascontiguousarray(robot.limits[:, 0], dtype=float),
                np.ascontiguousarray(robot.limits[:, 1], dtype=float),
                np.ascontiguousarray(reach, dtype=float),
                float(req),
                float(tol),
            ),
        )

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.lo.size)

    @property
    def free(self) -> bool:
        """No obstacles: every configuration inside the limits is valid."""
        return self.radii.size == 0 and not self.meshes

    def joints(self, q: ArrayLike) -> Array:
        """Joint points of configurations ``q (B, n)``: shape (B, n + 1, 3), mm (``snakeik.fk_joints``)."""
        out: Array = fk_joints(self.robot, np.asarray(q, dtype=float).reshape(-1, self.n))
        return out

    def clearance(self, q: ArrayLike) -> Array:
        """Minimum capsule clearance of configurations ``q (B, n)``, mm, shape (B,) (inf: no obstacles).

        In the compiled core (``cpp/src/cspace.cpp``, ``snakeik._core.ConfigSpace``): spheres exactly,
        meshes by their distance fields' lower bounds.
        """
        rows = np.ascontiguousarray(np.asarray(q, dtype=float).reshape(-1, self.n))
        out: Array = self._space.clearance(rows)
        return out

    def in_limits(self, q: Array) -> NDArray[np.bool_]:
        """Inside the joint limits, shape (B,)."""
        out: NDArray[np.bool_] = np.all((q >= self.lo) & (q <= self.hi), axis=-1)
        return out

    def valid(self, q: ArrayLike) -> NDArray[np.bool_]:
        """Valid configurations (limits and clearance >= ``required_mm``), shape (B,)."""
        q = np.asarray(q, dtype=float).reshape(-1, self.n)
        ok: NDArray[np.bool_] = self.in_limits(q) & (self.clearance(q) >= self.required_mm)
        return ok

    def edge_steps(self, a: Array, b: Array) -> NDArray[np.intp]:
        """Sampling steps of edges ``a (E, n) -> b (E, n)`` (>= 1 each)."""
        v = np.abs(b - a) @ self.reach
        k: NDArray[np.intp] = np.maximum(1, np.ceil(v / (2.0 * self.sweep_tol_mm))).astype(np.intp)
        return k

    def edges_clearance(self, a: ArrayLike, b: ArrayLike, *, stride: int = 1) -> Array:
        """Smallest sampled clearance along each edge ``a -> b`` (samples ``sweep_tol_mm`` apart), mm,
        shape (E,); the true minimum is at least this minus ``sweep_tol_mm``.  For reports (the
        planners certify edges with :meth:`edges_valid`).

        ``stride > 1`` checks every ``stride``-th sample only (a cheap first pass; the end
        points are always sampled).  The true clearance is at least this minus
        ``sweep_tol_mm * stride``.
        """
        a = np.asarray(a, dtype=float).reshape(-1, self.n)
        b = np.asarray(b, dtype=float).reshape(-1, self.n)
        E = a.shape[0]
        if E == 0:
            return np.empty(0)
        k = self.edge_steps(a, b)
        m = np.maximum(1, -(-k // stride))  # samples per edge besides s = 0
        total = int(m.sum()) + E
        out = np.full(E, np.inf)
        if total > MAX_EDGE_SAMPLES:  # split the batch
            half = E // 2
            if half == 0:
                raise ValueError(
                    f"an edge needs {total} samples, more than MAX_EDGE_SAMPLES = {MAX_EDGE_SAMPLES}"
                )
            out[:half] = self.edges_clearance(a[:half], b[:half], stride=stride)
            out[half:] = self.edges_clearance(a[half:], b[half:], stride=stride)
            return out
        counts = m + 1
        edge = np.repeat(np.arange(E), counts)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        j = np.arange(total) - np.repeat(starts, counts)
        s = (j / np.repeat(m, counts))[:, None]
        samples = a[edge] + s * (b[edge] - a[edge])
        clr = self.clearance(samples)
        res: Array = np.minimum.reduceat(clr, starts)
        return res

    def edges_valid(
        self, a: ArrayLike, b: ArrayLike, *, initial: int = EDGE_FIRST_INTERVALS
    ) -> NDArray[np.bool_]:
        """Edges ``a (E, n) -> b (E, n)`` whose every configuration keeps ``required_mm``, shape (E,).

        Certified, not sampled: between two configurations of an edge whose points move at
        most ``h`` mm apart, with clearances ``c0`` and ``c1`` at the ends, the clearance
        stays >= ``(c0 + c1 - h) / 2`` (1-Lipschitz).  Each edge starts with up to ``initial``
        intervals; an interval not yet certified is split in four, down
        to 29 levels, until every interval is certified or a sample is below ``required_mm``
        (invalid).  Far from obstacles an edge costs a handful of samples.  In the compiled core
        (``cpp/src/cspace.cpp``), one edge at a time.
        """
        a = np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1, self.n))
        b = np.ascontiguousarray(np.asarray(b, dtype=float).reshape(-1, self.n))
        if a.shape[0] != b.shape[0]:
            raise ValueError(f"a and b must have the same number of edges, got {a.shape[0]} and {b.shape[0]}")
        ok: NDArray[np.bool_] = self._space.edges_valid(a, b, int(initial)).view(np.bool_)
        return ok

    def path_clearance(self, path: ArrayLike) -> float:
        """Smallest sampled clearance along the polyline ``path (K, n)``, mm."""
        p = np.asarray(path, dtype=float).reshape(-1, self.n)
        if len(p) == 1 or self.free:
            return float(self.clearance(p)[0])
        return float(self.edges_clearance(p[:-1], p[1:]).min())

    def sample_uniform(self, rng: np.random.Generator, count: int) -> Array:
        """``count`` uniform configurations inside the limits (infinite ranges: [-pi, pi])."""
        lo = np.where(np.isfinite(self.lo), self.lo, -math.pi)
        hi = np.where(np.isfinite(self.hi), self.hi, math.pi)
        out: Array = rng.uniform(lo, hi, (count, self.n))
        return out
