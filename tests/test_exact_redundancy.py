"""Redundancy criteria of the exact solver: each does what it says."""

import math

import numpy as np
import pytest

import snakeik
from snakeik.ik.redundancy import (
    fit_into_limits,
    joint_distance,
    limit_violation,
    limits_cost,
    min_clearance,
    wrap_angle,
)
from snakeik.safety.obstacles import Spheres

P2 = snakeik.preset("paper-2link")
P4 = snakeik.preset("paper-4link")
TOL_MM = 1e-6


@pytest.mark.parametrize("robot", [P2, P4], ids=["2link", "4link"])
def test_closest_returns_the_reference_for_its_own_tip(robot):
    ref = np.random.default_rng(0).uniform(-math.pi, math.pi, (300, robot.n))
    res = snakeik.solve(robot, snakeik.fk(robot, ref), criterion="closest", reference=ref)
    assert res.success.all()
    assert np.abs(wrap_angle(res.q - ref)).max() < 1e-7


def test_closest_one_reference_for_many_targets_and_per_target_references():
    q = np.random.default_rng(1).uniform(-3, 3, (20, 4))
    t = snakeik.fk(P4, q)
    per = snakeik.solve(P4, t.reshape(4, 5, 3), reference=q.reshape(4, 5, 4))
    assert np.abs(wrap_angle(per.q.reshape(20, 4) - q)).max() < 1e-7
    one = snakeik.solve(P4, t, reference=q[3])
    assert np.abs(wrap_angle(one.q[3] - q[3])).max() < 1e-7
    assert one.success.all()


@pytest.mark.parametrize("direction", [[1.0, 1.5, -1.0, 0.7], [-2.0, 0.5, 1.0, -0.5], [0.5, -0.5, 2.0, 1.0]])
def test_closest_tracks_a_path_without_branch_jumps(direction):
    # a smooth joint path (away from the u = 0 singularity, theta4 = acos(-a3/a4)); follow its
    # tips feeding the previous solution back as reference: the steps stay as small as the path's
    s = np.linspace(0, 1, 200)[:, None]
    path = np.array([0.3, -1.0, 0.5, 0.3]) + s * np.array(direction)
    tips = snakeik.fk(P4, path)
    q_prev = path[0]
    steps = []
    for t in tips:
        res = snakeik.solve(P4, t, criterion="closest", reference=q_prev)
        assert res.success
        steps.append(joint_distance(res.q, q_prev))
        q_prev = res.q
    path_step = joint_distance(path[1], path[0])
    assert max(steps) <= 1.1 * path_step


def test_closest_with_samples_is_never_farther():
    rng = np.random.default_rng(2)
    t = snakeik.fk(P4, rng.uniform(-3, 3, (200, 4)))
    ref = rng.uniform(-3, 3, (200, 4))
    plain = snakeik.solve(P4, t, reference=ref)
    sampled = snakeik.solve(P4, t, reference=ref, samples=32)
    assert sampled.success.all()
    assert np.all(joint_distance(sampled.q, ref) <= joint_distance(plain.q, ref) + 1e-12)


def test_limits_respects_tight_limits():
    limits = np.tile([-1.6, 1.6], (4, 1))
    robot = snakeik.Robot(a=P4.a, alpha=P4.alpha, limits=limits)
    q = np.random.default_rng(3).uniform(-1.5, 1.5, (400, 4))
    t = snakeik.fk(robot, q)
    for crit in ("limits", "closest"):
        res = snakeik.solve(robot, t, criterion=crit)
        assert res.success.all()
        assert limit_violation(res.q, limits).max() <= 1e-12
        assert np.allclose(snakeik.fk(robot, res.q), t, atol=TOL_MM)


def test_limits_prefers_the_middle_of_the_ranges():
    robot = snakeik.Robot(a=P4.a, alpha=P4.alpha, limits=[[-3, 1], [-1, 3], [-2, 2], [0, 3]])
    q = np.random.default_rng(4).uniform([-3, -1, -2, 0], [1, 3, 2, 3], (300, 4))
    t = snakeik.fk(robot, q)
    lim = snakeik.solve(robot, t, criterion="limits")
    near = snakeik.solve(robot, t, criterion="closest", reference=q)  # returns q itself
    assert lim.success.all() and limit_violation(lim.q, robot.limits).max() <= 1e-12
    # theta1 is optimised on a grid (64 samples, then two 4x finer zooms): near-optimal, not exact
    assert np.all(limits_cost(lim.q, robot.limits) <= limits_cost(near.q, robot.limits) + 1e-2)
    assert limits_cost(lim.q, robot.limits).mean() < 0.8 * limits_cost(q, robot.limits).mean()


def test_target_reachable_only_outside_limits_is_unreachable_and_inside_limits():
    limits = np.tile([-0.2, 0.2], (4, 1))
    robot = snakeik.Robot(a=P4.a, alpha=P4.alpha, limits=limits)
    t = snakeik.fk(P4, [0.0, 1.5, 1.5, 1.5])
    res = snakeik.solve(robot, t)
    assert res.status == snakeik.Status.UNREACHABLE and not res.success
    assert limit_violation(res.q, limits) <= 1e-12
    assert np.isclose(res.error_mm, np.linalg.norm(snakeik.fk(robot, res.q) - t))


def _blocking_case():
    q0 = np.array([0.2, -0.5, 0.3, 0.4])
    pts = snakeik.fk_joints(P4, q0)
    # a sphere centred on the middle of link 2 of the reference solution
    organ = Spheres(centers=[(pts[1] + pts[2]) / 2], radii=[6.0])
    return q0, snakeik.fk(P4, q0), organ


def test_clearance_increases_clearance_over_closest():
    q0, target, organ = _blocking_case()
    closest = snakeik.solve(P4, target, reference=q0, obstacles=organ, link_radius=2.0)
    clear = snakeik.solve(P4, target, criterion="clearance", obstacles=organ, link_radius=2.0, reference=q0)
    assert closest.success and clear.success
    assert closest.extras["min_clearance_mm"] < 0  # the reference cuts through the organ
    assert clear.extras["min_clearance_mm"] > 5.0
    assert np.isclose(
        clear.extras["min_clearance_mm"], min_clearance(P4, clear.q, organ.centers, organ.radii, 2.0)
    )


def test_clearance_accepts_pairs_and_world_frame_obstacles():
    q0, target, organ = _blocking_case()
    T = np.eye(4)
    T[:3, 3] = [10.0, 20.0, -5.0]
    moved = P4.with_base(T)
    res = snakeik.solve(
        moved,
        target + T[:3, 3],
        criterion="clearance",
        obstacles=(organ.centers + T[:3, 3], organ.radii),
        link_radius=2.0,
    )
    local = snakeik.solve(P4, target, criterion="clearance", obstacles=organ, link_radius=2.0)
    assert res.success
    assert np.isclose(res.extras["min_clearance_mm"], local.extras["min_clearance_mm"], atol=1e-9)


def test_clearance_batch_equals_loop():
    q0, target, organ = _blocking_case()
    targets = snakeik.fk(P4, np.random.default_rng(5).uniform(-2, 2, (6, 4)))
    batch = snakeik.solve(P4, targets, criterion="clearance", obstacles=organ, samples=16)
    for i, t in enumerate(targets):
        one = snakeik.solve(P4, t, criterion="clearance", obstacles=organ, samples=16)
        assert np.allclose(one.q, batch.q[i], atol=1e-12)


def test_helpers():
    assert np.allclose(wrap_angle([math.pi, -math.pi, 3 * math.pi, 0.5]), [-math.pi, -math.pi, -math.pi, 0.5])
    assert np.isclose(joint_distance([3.1, 0], [-3.1, 0]), 2 * math.pi - 6.2)
    lim = np.array([[0.0, 2 * math.pi], [-1.0, 1.0]])
    assert np.allclose(fit_into_limits([-0.5, 0.5], lim), [2 * math.pi - 0.5, 0.5])
    assert np.isclose(limit_violation([0.1, 1.5], lim), 0.5)
    assert np.isclose(limits_cost([math.pi, 0.0], lim), 0.0)
    assert np.isinf(min_clearance(P4, np.zeros(4), np.empty((0, 3)), np.empty(0), 1.0))
