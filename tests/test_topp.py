"""The compiled TOPP-RA (``cpp/src/topp.cpp``, ``snakeik._core.topp_ra``) against the ``toppra`` package.

The same blended paths that ``time_parametrize`` builds (the fig9 path, random joint-space polylines) and
the same grid go through both: the path velocities agree to 1e-6 of their maximum and the durations to
1e-6.  Independently of toppra: the profile keeps every constraint of the interpolation discretisation at
every grid interval, is at rest at both ends, and on a straight 1-joint path equals the hand-derived
time-optimal trapezoid (accelerate at amax, cruise at vmax, brake at amax).
"""

from __future__ import annotations

import numpy as np
import pytest

import snakeik
import snakeik._core as _core
from snakeik.motion import timing as T

toppra = pytest.importorskip("toppra")
import toppra.algorithm as algo  # noqa: E402
import toppra.constraint as constraint  # noqa: E402

ROBOT = snakeik.preset("paper-4link")


def sections(waypoints: np.ndarray, tol_mm: float = 0.25) -> list:
    """The blended sections ``time_parametrize`` times, with their scaled limits."""
    got: list = []
    orig = T._toppra_profile

    def grab(p, vlim, alim):
        got.append((p, np.asarray(vlim, float), np.asarray(alim, float)))
        return orig(p, vlim, alim)

    T._toppra_profile = grab
    try:
        T.time_parametrize(ROBOT, waypoints, tol_mm=tol_mm)
    finally:
        T._toppra_profile = orig
    return got


def toppra_sd(p, grid, vlim, alim) -> np.ndarray:
    class Path(toppra.interpolator.AbstractGeometricPath):
        def __call__(self, ss, order=0):
            return p(np.asarray(ss, dtype=float), order)

        @property
        def dof(self):
            return int(p.c.shape[1])

        @property
        def path_interval(self):
            return np.array([0.0, p.total])

    inst = algo.TOPPRA(
        [constraint.JointVelocityConstraint(vlim), constraint.JointAccelerationConstraint(alim)],
        Path(),
        gridpoints=grid,
        solver_wrapper="seidel",
    )
    inst.compute_parameterization(0.0, 0.0)
    return np.asarray(inst.problem_data.sd_vec, dtype=float)


def duration(grid: np.ndarray, sd: np.ndarray) -> float:
    ds, v = np.diff(grid), sd[:-1] + sd[1:]
    return float(np.sum(np.where(v > 0, 2 * ds / np.where(v > 0, v, 1.0), 0.0)))


def random_paths(count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.5, 1.5, (int(rng.integers(2, 9)), 4)) for _ in range(count)]


def check_constraints(grid, dq, ddq, sd, vlim, alim) -> None:
    """Every constraint of the interpolation scheme, interval by interval (relative slack 1e-9)."""
    x = sd**2
    delta = np.diff(grid)
    u = (x[1:] - x[:-1]) / (2 * delta)
    assert np.all(np.abs(dq) * sd[:, None] <= vlim * (1 + 1e-9) + 1e-12)
    at_i = dq[:-1] * u[:, None] + ddq[:-1] * x[:-1, None]
    at_next = dq[1:] * u[:, None] + ddq[1:] * x[1:, None]
    assert np.all(np.abs(at_i) <= alim * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(at_next) <= alim * (1 + 1e-6) + 1e-9)
    assert sd[0] == 0.0 and sd[-1] == 0.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_compiled_topp_ra_equals_toppra_on_blended_paths(seed):
    paths = random_paths(6, seed)
    if seed == 0:
        from snakeik.motion.path import follow_scene
        from snakeik.safety.scene import load_scene

        paths.append(np.asarray(follow_scene(load_scene("paper_fig9")).q))
    checked = 0
    for wp in paths:
        for p, vlim, alim in sections(wp):
            grid = T._grid(p)
            dq, ddq = np.ascontiguousarray(p(grid, 1)), np.ascontiguousarray(p(grid, 2))
            sd, status = _core.topp_ra(grid, dq, ddq, vlim, alim)
            assert status == 0
            ref = toppra_sd(p, grid, vlim, alim)
            assert np.max(np.abs(sd - ref)) <= 1e-6 * np.max(ref)
            assert duration(grid, sd) == pytest.approx(duration(grid, ref), rel=1e-6)
            check_constraints(grid, dq, ddq, sd, vlim, alim)
            checked += 1
    assert checked >= 6


def test_a_straight_one_joint_path_is_the_time_optimal_trapezoid():
    """q = s on [0, 2] rad, vmax 0.8 rad/s, amax 4 rad/s^2: x(s) = min(2 a s, v^2, 2 a (S - s)), up to the
    forward pass's margin (x lowered by at most 1e-4 of itself per step) and the grid."""
    S, v, a = 2.0, 0.8, 4.0
    grid = np.linspace(0.0, S, 2001)
    dq = np.ones((grid.size, 1))
    ddq = np.zeros((grid.size, 1))
    sd, status = _core.topp_ra(grid, dq, ddq, np.array([v]), np.array([a]))
    assert status == 0
    want = np.sqrt(np.minimum(np.minimum(2 * a * grid, v**2), 2 * a * (S - grid)))
    assert np.max(np.abs(sd - want)) < 2e-3 * v
    # the trapezoid's duration: S / v + v / a
    assert duration(grid, sd) == pytest.approx(S / v + v / a, rel=2e-3)


def test_an_uncontrollable_or_bad_problem_says_so():
    grid = np.linspace(0.0, 1.0, 11)
    dq = np.ones((11, 1))
    sd, status = _core.topp_ra(grid, dq, np.zeros((11, 1)), np.array([1.0]), np.array([1.0]), 0.0, 25.0)
    assert status == 1 and np.isnan(sd).all()  # an end velocity of 5 > vmax cannot be met
    sd, status = _core.topp_ra(grid, dq, np.zeros((11, 1)), np.array([0.0]), np.array([1.0]))
    assert status == 2
    with pytest.raises(ValueError, match="amax"):
        _core.topp_ra(grid, dq, np.zeros((11, 1)), np.array([1.0]), np.array([1.0, 2.0]))
