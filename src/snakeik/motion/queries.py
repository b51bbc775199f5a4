"""Seeded random planning queries: organ scenes around a robot, collision-free start and goal.

Used by ``benchmarks/bench_plan.py`` and the planner tests, so both draw the same kind of
problem.  :func:`random_query` places spherical organs on and around the chain itself:
in half of the queries one *blocker* on a link of the posture half-way between start and
goal (so that the straight joint-space motion is often blocked), the rest on links of random postures;
start and goal are re-drawn until both keep ``margin_mm`` of clearance.
:func:`fig9_query` starts from a scene's organs (the paper's Fig. 9 scene: organs A, B, C),
adds 0-2 jittered extra organs and picks start and goal on the scene's path: a
configuration (clearance criterion) at one path point, a *tip* goal at another.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from snakeik.model.robot import Robot
from snakeik.motion.cspace import ConfigChecker
from snakeik.safety.obstacles import Spheres

__all__ = ["Query", "fig9_query", "random_query"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Query:
    """One planning problem: ``start`` (n,) rad, ``goal`` (n,) rad or a tip (3,) mm, organs."""

    robot: Robot
    obstacles: Spheres
    start: Array
    goal: Array
    goal_is_tip: bool
    link_radius: float
    label: str


def _link_point(checker: ConfigChecker, q: Array, rng: np.random.Generator) -> Array:
    pts = checker.joints(q[None])[0]
    i = int(rng.integers(1, len(pts) - 1)) if len(pts) > 2 else 0
    f = rng.uniform(0.2, 0.8)
    out: Array = pts[i] + f * (pts[i + 1] - pts[i])
    return out


def random_query(
    robot: Robot,
    rng: np.random.Generator,
    *,
    n_obstacles: tuple[int, int] = (2, 4),
    radius_mm: tuple[float, float] = (4.0, 10.0),
    link_radius: float = 3.0,
    margin_mm: float = 1.0,
    span_rad: float = 2.0,
    tries: int = 200,
    blocker: float = 0.5,
) -> Query:
    """A random organ scene around ``robot`` with collision-free start and goal configurations.

    Parameters
    ----------
    robot : Robot
    rng : numpy Generator
        The seeded source of randomness.
    n_obstacles : (int, int)
        Inclusive range of the number of organs.
    radius_mm : (float, float)
        Organ radius range, mm.
    link_radius : float
        Capsule radius of the links, mm.
    margin_mm : float
        Clearance start and goal keep, mm.
    span_rad : float
        Start and goal joints are drawn in ``[-span_rad, span_rad]`` (within the limits).
    tries : int
        Attempts before ``RuntimeError``.
    blocker : float
        Probability that the first organ sits on a link of the half-way posture.
    """
    free = ConfigChecker.build(robot, None, link_radius=link_radius)
    lo = np.maximum(free.lo, -span_rad)
    hi = np.minimum(free.hi, span_rad)
    for _ in range(tries):
        start, goal = rng.uniform(lo, hi), rng.uniform(lo, hi)
        k = int(rng.integers(n_obstacles[0], n_obstacles[1] + 1))
        block = bool(rng.uniform() < blocker)
        centers = [_link_point(free, 0.5 * (start + goal), rng)] if block else []
        while len(centers) < k:
            centers.append(_link_point(free, rng.uniform(lo, hi), rng) + rng.normal(0.0, 5.0, 3))
        radii = rng.uniform(radius_mm[0], radius_mm[1], k)
        sp = Spheres(np.array(centers), radii)
        chk = ConfigChecker.build(robot, sp, link_radius=link_radius, required_mm=margin_mm)
        if chk.valid(np.stack([start, goal])).all():
            return Query(robot, sp, start, goal, False, link_radius, "random-blocked" if block else "random")
    raise RuntimeError("no collision-free start/goal found; loosen the query parameters")


def fig9_query(
    robot: Robot,
    obstacles: Spheres,
    path_points: Array,
    rng: np.random.Generator,
    *,
    link_radius: float = 3.0,
    margin_mm: float = 1.0,
    tries: int = 200,
) -> Query:
    """A query on a scene with fixed organs (the Fig. 9 scene): extra jittered organs, start at one
    path point (the exact solver's clearance criterion), a tip goal at another."""
    from snakeik.ik.exact.solver import solve_exact

    for _ in range(tries):
        extra = int(rng.integers(0, 3))
        centers = [obstacles.centers]
        radii = [obstacles.radii]
        for _ in range(extra):
            j = int(rng.integers(len(obstacles)))
            centers.append((obstacles.centers[j] + rng.normal(0.0, 15.0, 3))[None])
            radii.append(np.array([rng.uniform(4.0, 8.0)]))
        sp = Spheres(np.vstack(centers), np.concatenate(radii))
        i, j = rng.choice(len(path_points), 2, replace=False)
        res = solve_exact(
            robot, path_points[i][None], criterion="clearance", obstacles=sp, link_radius=link_radius
        )
        if not bool(res.success[0]):
            continue
        start = res.q[0]
        chk = ConfigChecker.build(robot, sp, link_radius=link_radius, required_mm=margin_mm)
        if not bool(chk.valid(start[None])[0]):
            continue
        goal = np.asarray(path_points[j], dtype=float)
        goal = goal + rng.normal(0.0, 1.0, 3)
        return Query(robot, sp, start, goal, True, link_radius, "fig9")
    raise RuntimeError("no collision-free start found on the path")
