"""The self-motion family: exact feasible theta1 intervals and sampled branches."""

import math

import numpy as np
import pytest

import snakeik
from snakeik.ik.exact import batch as xb
from snakeik.ik.exact import feasible_theta1_intervals, self_motion
from snakeik.ik.exact.model import exact_model
from snakeik.model.angles import wrap_angle

P2 = snakeik.preset("paper-2link")
P4 = snakeik.preset("paper-4link")
TOL_MM = 1e-6


def _best_error_at(robot, target, theta1):
    """Smallest tip error (mm) over the four closed-form branches at each theta1, via snakeik.fk."""
    m = exact_model(robot)
    th, _ = xb.branches4(m, np.asarray(theta1) + m.offset[0], *target)
    q = th - np.asarray(m.offset)
    return np.linalg.norm(snakeik.fk(robot, q) - target, axis=-1).min(axis=-1)


def _inside(t, iv, margin=0.0):
    return np.any((t[:, None] >= iv[:, 0] - margin) & (t[:, None] <= iv[:, 1] + margin), axis=1)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("name", ["paper-4link", "table1-2module"])  # a2 > a3 and a2 < a3
def test_intervals_are_exactly_the_feasible_set(seed, name):
    robot = snakeik.preset(name)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, 4)
    target = snakeik.fk(robot, q)
    iv = feasible_theta1_intervals(robot, target)
    assert iv.ndim == 2 and iv.shape[1] == 2 and np.all(iv[:, 0] <= iv[:, 1])
    assert np.all(iv >= -math.pi) and np.all(iv <= math.pi)
    assert _inside(np.array([q[0]]), iv, 1e-12)[0]  # the generating theta1 is feasible
    grid = np.linspace(-math.pi, math.pi, 4001)
    err = _best_error_at(robot, target, grid)
    inside = _inside(grid, iv)
    outside = ~_inside(grid, iv, 1e-3)
    assert np.all(err[inside] <= TOL_MM)  # every theta1 inside reaches
    assert np.all(err[outside] > TOL_MM)  # none clearly outside does


def test_stretched_target_has_a_single_point():
    q = np.array([0.7, 0.0, 0.0, 0.0])
    iv = feasible_theta1_intervals(P4, snakeik.fk(P4, q))
    assert iv.shape == (1, 2)
    assert np.allclose(iv[0], 0.7, atol=1e-6)


def test_unreachable_target_has_no_interval():
    assert feasible_theta1_intervals(P4, [300.0, 0.0, 0.0]).shape == (0, 2)
    sm = self_motion(P4, [300.0, 0.0, 0.0])
    assert not sm.reachable and sm.theta1.size == 0


def test_self_motion_branches_satisfy_fk():
    q = np.array([0.4, -1.2, 0.8, 1.9])
    target = snakeik.fk(P4, q)
    sm = self_motion(P4, target, samples=101)
    assert sm.reachable and sm.q.shape == (sm.theta1.size, 4, 4)
    assert sm.theta1.size >= 101
    err = np.linalg.norm(snakeik.fk(P4, sm.q) - target, axis=-1)
    assert np.allclose(err, sm.error_mm, atol=1e-12)
    assert np.all(err[sm.valid] <= TOL_MM)
    assert sm.valid.any(axis=1).all()  # every sample inside the intervals has a branch
    assert np.abs(wrap_angle(sm.q[..., 0] - sm.theta1[:, None])).max() < 1e-12  # q wrapped into [-pi, pi)
    # end points of every interval are among the samples
    for lo, hi in sm.intervals:
        assert np.isclose(sm.theta1, lo).any() and np.isclose(sm.theta1, hi).any()


def test_self_motion_2link_and_base_axis():
    q = np.array([0.5, 0.9])
    sm = self_motion(P2, snakeik.fk(P2, q))
    assert sm.q.shape[1:] == (1, 2) and sm.valid.all()
    assert np.isclose(sm.theta1, 0.5).any()
    z = math.sqrt(53.12**2 - 11.0**2)  # the 2-link surface crosses the z axis here
    axis = feasible_theta1_intervals(P2, [0.0, 0.0, z])
    assert np.allclose(axis, [[-math.pi, math.pi]])
    sm = self_motion(P2, [0.0, 0.0, z], samples=50)
    assert sm.valid.all() and sm.theta1.size >= 50


def test_world_frame_family():
    T = np.eye(4)
    T[:3, 3] = [1.0, 2.0, 3.0]
    robot = P4.with_base(T).with_insertion(4.0)
    q = np.array([0.4, -1.2, 0.8, 1.9])
    sm = self_motion(robot, snakeik.fk(robot, q), samples=40)
    err = np.linalg.norm(snakeik.fk(robot, sm.q) - snakeik.fk(robot, q), axis=-1)
    assert np.all(err[sm.valid] <= TOL_MM) and sm.valid.any(axis=1).all()


def test_family_bad_input():
    with pytest.raises(ValueError, match=r"target must be one point of shape \(3,\)"):
        feasible_theta1_intervals(P4, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="samples must be >= 1"):
        self_motion(P4, [50.0, 0, 0], samples=0)
    with pytest.raises(ValueError, match="supports the paper's lead modules"):
        self_motion(snakeik.preset("snake-3module"), [50.0, 0, 0])


def test_self_motion_summary_is_text():
    q = np.array([0.4, -1.2, 0.8, 1.9])
    sm = self_motion(P4, snakeik.fk(P4, q), samples=30)
    text = sm.summary()
    assert isinstance(text, str) and "self-motion of" in text
    assert f"{sm.theta1.size} samples" in text
    assert f"{int(np.count_nonzero(sm.valid))}/{sm.valid.size} configurations valid" in text
    assert self_motion(P4, [300.0, 0.0, 0.0]).summary().endswith("unreachable (no valid configuration)")
