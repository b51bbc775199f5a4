"""The compiled collision checker of the planners (``cpp/src/cspace.cpp``, ``snakeik._core.ConfigSpace``).

``ConfigChecker.clearance`` and ``edges_valid`` run in the core; ``tests/oracle_cspace.py`` keeps the numpy
formulation they replaced (whole-array FK, capsule-sphere distances, the level-by-level certification).
Checked: the same clearances (1e-9 mm) and the same edge verdicts on 4- and 8-link robots among spheres
and a mesh, every edge called valid is clear at 2,000 samples along it, batch rows equal single calls,
and bad shapes are refused naming the argument.
"""

from __future__ import annotations

import numpy as np
import oracle_cspace
import pytest

import snakeik
from snakeik.motion.cspace import ConfigChecker
from snakeik.safety.meshes import MeshObstacle
from snakeik.safety.obstacles import Obstacles, Spheres

PHI = (1.0 + 5.0**0.5) / 2.0


def icosahedron(center, radius: float) -> MeshObstacle:
    """A closed, outward icosahedron (a convex organ), mm."""
    v = np.array(
        [[-1, PHI, 0], [1, PHI, 0], [-1, -PHI, 0], [1, -PHI, 0], [0, -1, PHI], [0, 1, PHI],
         [0, -1, -PHI], [0, 1, -PHI], [PHI, 0, -1], [PHI, 0, 1], [-PHI, 0, -1], [-PHI, 0, 1]],
        dtype=float,
    )  # fmt: skip
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
         [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]],
        dtype=np.int64,
    )  # fmt: skip
    v = v / np.linalg.norm(v[0]) * radius + np.asarray(center, float)
    return MeshObstacle(v, f, "ico")


CASES = ("4-link spheres", "4-link spheres + mesh", "8-link spheres")


def checker(name: str) -> ConfigChecker:
    # built inside each test: a checker held by the module (e.g. in a parametrize list) would outlive the
    # extension at exit, and nanobind reports its core objects as leaked
    spheres = Spheres([[60.0, 40.0, 0.0], [-30.0, 70.0, 20.0], [40.0, -50.0, 30.0]], [12.0, 10.0, 15.0])
    if name == "8-link spheres":
        return ConfigChecker.build(
            snakeik.preset("table1-4module"), spheres, link_radius=3.0, required_mm=1.0
        )
    obstacles: Spheres | Obstacles = spheres
    if "mesh" in name:
        obstacles = Obstacles(spheres=spheres, meshes=(icosahedron([20.0, 60.0, -30.0], 14.0),))
    return ConfigChecker.build(snakeik.preset("paper-4link"), obstacles, link_radius=3.0, required_mm=0.5)


@pytest.mark.parametrize("name", CASES)
def test_clearance_and_edges_equal_the_numpy_checker(name):
    chk = checker(name)
    rng = np.random.default_rng(CASES.index(name))
    q = rng.uniform(-np.pi, np.pi, (3000, chk.n))
    np.testing.assert_allclose(chk.clearance(q), oracle_cspace.clearance(chk, q), rtol=0, atol=1e-9)
    # edges of every length, many near the obstacles
    a = rng.uniform(-np.pi, np.pi, (600, chk.n))
    b = a + rng.normal(0.0, 0.3, a.shape) * rng.choice([0.1, 1.0, 3.0], (600, 1))
    b = np.clip(b, -np.pi, np.pi)
    got = chk.edges_valid(a, b)
    want = oracle_cspace.edges_valid(chk, a, b)
    assert got.dtype == np.bool_
    np.testing.assert_array_equal(got, want)
    assert 0.1 < got.mean() < 0.95  # both kinds of edge were tested
    eight = oracle_cspace.edges_valid(chk, a, b, initial=8)
    np.testing.assert_array_equal(chk.edges_valid(a, b, initial=8), eight)
    # a valid edge is clear everywhere: 2,000 samples along each of them
    s = np.linspace(0.0, 1.0, 2000)[:, None]
    for i in np.flatnonzero(got)[:40]:
        assert oracle_cspace.clearance(chk, a[i] + s * (b[i] - a[i])).min() >= chk.required_mm - 1e-9
    # rows of a batch equal single calls
    for i in range(0, 600, 97):
        assert bool(chk.edges_valid(a[i : i + 1], b[i : i + 1])[0]) == bool(got[i])


def test_edges_leaving_the_limits_or_without_obstacles():
    robot = snakeik.Robot(
        a=[11.0, 53.12, 11.0, 53.12], alpha=[-np.pi / 2, np.pi / 2] * 2, limits=np.tile([-1.0, 1.0], (4, 1))
    )
    free = ConfigChecker.build(robot, None)
    a = np.zeros((3, 4))
    b = np.array([[0.5] * 4, [1.5, 0, 0, 0], [-0.9, 0.9, 0, 0]])
    np.testing.assert_array_equal(free.edges_valid(a, b), [True, False, True])
    assert np.all(np.isinf(free.clearance(b)))
    with pytest.raises(ValueError, match="same number of edges"):
        free.edges_valid(a, b[:2])

    with pytest.raises(ValueError, match="initial"):
        free._space.edges_valid(a, b, 0)
    with pytest.raises(ValueError, match="q must have 4 columns"):
        free._space.clearance(np.zeros((2, 3)))
