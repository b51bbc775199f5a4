"""Redundancy criteria of the exact solver: each does what it says."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracle_limits import crossing_theta1, nearest_in_limits, theta2_crossings

import snakeik
from snakeik.ik.exact import batch as xb
from snakeik.ik.exact.model import exact_model
from snakeik.ik.redundancy import (
    criterion_cost,
    fit_into_limits,
    joint_distance,
    limit_violation,
    limits_cost,
    min_clearance,
)
from snakeik.model.angles import TWO_PI, wrap_angle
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
    reference = np.array([0.2, -0.5, 0.3, 0.4])
    pts = snakeik.fk_joints(P4, reference)
    # a sphere centered on the middle of link 2 of the reference solution
    obstacle = Spheres(centers=[(pts[1] + pts[2]) / 2], radii=[6.0])
    return reference, snakeik.fk(P4, reference), obstacle


def test_clearance_increases_clearance_over_closest():
    reference, target, obstacle = _blocking_case()
    closest = snakeik.solve(P4, target, reference=reference, obstacles=obstacle, link_radius=2.0)
    clear = snakeik.solve(
        P4, target, criterion="clearance", obstacles=obstacle, link_radius=2.0, reference=reference
    )
    assert closest.success and clear.success
    assert closest.extras["min_clearance_mm"] < 0  # the reference cuts through the obstacle
    assert clear.extras["min_clearance_mm"] > 5.0
    assert np.isclose(
        clear.extras["min_clearance_mm"], min_clearance(P4, clear.q, obstacle.centers, obstacle.radii, 2.0)
    )


def test_clearance_accepts_pairs_and_world_frame_obstacles():
    _, target, obstacle = _blocking_case()
    T = np.eye(4)
    T[:3, 3] = [10.0, 20.0, -5.0]
    moved = P4.with_base(T)
    res = snakeik.solve(
        moved,
        target + T[:3, 3],
        criterion="clearance",
        obstacles=(obstacle.centers + T[:3, 3], obstacle.radii),
        link_radius=2.0,
    )
    local = snakeik.solve(P4, target, criterion="clearance", obstacles=obstacle, link_radius=2.0)
    assert res.success
    assert np.isclose(res.extras["min_clearance_mm"], local.extras["min_clearance_mm"], atol=1e-9)


def test_clearance_batch_equals_loop():
    *_, obstacle = _blocking_case()
    targets = snakeik.fk(P4, np.random.default_rng(5).uniform(-2, 2, (6, 4)))
    batch = snakeik.solve(P4, targets, criterion="clearance", obstacles=obstacle, samples=16)
    for i, t in enumerate(targets):
        one = snakeik.solve(P4, t, criterion="clearance", obstacles=obstacle, samples=16)
        assert np.allclose(one.q, batch.q[i], atol=1e-12)


def test_helpers():
    assert np.allclose(wrap_angle([math.pi, -math.pi, 3 * math.pi, 0.5]), [-math.pi, -math.pi, -math.pi, 0.5])
    assert np.isclose(joint_distance([3.1, 0], [-3.1, 0]), 2 * math.pi - 6.2)
    lim = np.array([[0.0, 2 * math.pi], [-1.0, 1.0]])
    assert np.allclose(fit_into_limits([-0.5, 0.5], lim), [2 * math.pi - 0.5, 0.5])
    assert np.isclose(limit_violation([0.1, 1.5], lim), 0.5)
    assert np.isclose(limits_cost([math.pi, 0.0], lim), 0.0)
    assert np.isinf(min_clearance(P4, np.zeros(4), np.empty((0, 3)), np.empty(0), 1.0))


def test_criterion_cost_names_and_clearance_mm():
    q = np.array([[0.1, 0.2, 0.3, 0.4], [1.0, -1.0, 0.5, 0.0]])
    ref = np.zeros(4)
    lim = np.tile([-math.pi, math.pi], (4, 1))
    assert np.allclose(criterion_cost("closest", q, ref, lim), joint_distance(q, ref))
    clr = np.array([3.0, 7.0])
    cost = criterion_cost("clearance", q, ref, lim, clearance_mm=clr)
    assert int(np.argmin(cost)) == 1  # the larger clearance wins
    with pytest.raises(ValueError, match="needs clearance_mm"):
        criterion_cost("clearance", q, ref, lim)
    with pytest.raises(ValueError, match="criterion must be one of"):
        criterion_cost("nearest", q, ref, lim)


@pytest.mark.parametrize("robot", [P2, P4], ids=["2link", "4link"])
def test_nearest_in_limits_is_inside_and_reports_its_error(robot):
    limits = np.tile([-0.3, 0.3], (robot.n, 1))
    limited = snakeik.Robot(a=robot.a, alpha=robot.alpha, limits=limits)
    m = exact_model(limited)
    rng = np.random.default_rng(6)
    targets = snakeik.fk(robot, rng.uniform(-3, 3, (12, robot.n)))
    starts = rng.uniform(-0.3, 0.3, (12, 2, robot.n))
    found = nearest_in_limits(m, limited, targets, starts)
    assert found.q.shape == (12, robot.n) and found.error_mm.shape == (12,)
    assert limit_violation(found.q, limits).max() <= 1e-12
    assert np.allclose(found.error_mm, np.linalg.norm(snakeik.fk(limited, found.q) - targets, axis=-1))
    # no start does better than the point found
    start_err = np.linalg.norm(snakeik.fk(limited, starts) - targets[:, None], axis=-1).min(axis=1)
    assert np.all(found.error_mm <= start_err + 1e-9)


def test_limit_crossings_put_the_joint_at_its_limit():
    # eq. 10: theta1 where theta4 (a quadratic in c) or theta3 (linear in cos psi, sin psi) is at a limit
    limits = np.array([[-1.6, 1.6], [-1.6, 1.6], [-1.2, 1.3], [-1.1, 1.4]])
    robot = snakeik.Robot(a=P4.a, alpha=P4.alpha, limits=limits)
    m = exact_model(robot)
    targets = snakeik.fk(P4, np.random.default_rng(8).uniform(-3, 3, (40, 4)))
    x, y, z = targets.T.copy()
    cr = crossing_theta1(m, x, y, z)
    assert cr.shape == (40, 2 + 8 + 4)  # joint 1: 2; theta4: 2 limits x 2 roots x +-psi; theta3: 2 x 2
    assert np.allclose(cr[:, :2], limits[0])
    t4_hits = t3_hits = 0
    for i in range(40):
        for k in range(2, 10):  # theta4 at a limit: that branch exists and has theta4 = +-limit
            if np.isfinite(cr[i, k]):
                th, viol = xb.branches4(m, np.array([cr[i, k]]), x[i], y[i], z[i])
                gap = np.abs(np.abs(th[0, :, 3])[:, None] - np.abs(limits[3]))
                assert gap[viol[0] <= 1e-6].min() < 1e-6
                t4_hits += 1
        for k, t3 in zip(range(10, 14), np.repeat(limits[2], 2), strict=True):
            if np.isfinite(cr[i, k]):  # K sin t3 = 2 e2 q_z (a3 + a2 cos t3) at this theta1
                qx, qy, qz = xb.frame1(m, cr[i, k], x[i], y[i], z[i])
                a2, a3, a4 = P4.a[1], P4.a[2], P4.a[3]
                K = qx * qx + qy * qy + qz * qz - a2 * a2 - a4 * a4 + a3 * a3
                e2 = m.eps[1]
                assert abs(K * math.sin(t3) - 2 * e2 * qz * (a3 + a2 * math.cos(t3))) < 1e-6 * (1 + abs(K))
                t3_hits += 1
    assert t4_hits > 40 and t3_hits > 40


def test_theta2_crossings_are_bisected_to_the_limit():
    limits = np.array([[-3.0, 3.0], [-0.9, 1.1], [-3.0, 3.0], [-3.0, 3.0]])
    robot = snakeik.Robot(a=P4.a, alpha=P4.alpha, limits=limits)
    m = exact_model(robot)
    targets = snakeik.fk(P4, np.random.default_rng(9).uniform(-2, 2, (30, 4)))
    x, y, z = targets.T.copy()
    t1 = np.linspace(-math.pi, math.pi, 64, endpoint=False)[None, :].repeat(30, axis=0)
    cr = theta2_crossings(m, t1, x, y, z, np.zeros(30), 1e-6)
    assert cr.shape == (30, 2 * 4 * 4)  # 2 limits x 4 crossings x 4 branches
    hits = 0
    for i, k in zip(*np.nonzero(np.isfinite(cr)), strict=True):
        th, viol = xb.branches4(m, np.array([cr[i, k]]), x[i], y[i], z[i])
        gap = np.abs(wrap_angle(th[0, :, 1][:, None] - limits[1])).min(axis=1)
        assert gap[viol[0] <= 1e-6].min() < 1e-7  # a bracket of ~0.1 rad after 30 bisections
        hits += 1
    assert hits > 20


@pytest.mark.parametrize("shape", [(), (5,), (2, 3)])
def test_criteria_keep_the_leading_shape(shape):
    rng = np.random.default_rng(10)
    q = rng.uniform(-3, 3, (*shape, 4))
    ref = rng.uniform(-3, 3, 4)
    lim = np.tile([-2.0, 2.0], (4, 1))
    obstacle = Spheres(centers=[[20.0, 0.0, 10.0]], radii=[5.0])
    for value in (
        joint_distance(q, ref),
        limit_violation(q, lim),
        limits_cost(q, lim),
        min_clearance(P4, q, obstacle.centers, obstacle.radii, 1.0),
    ):
        assert np.shape(value) == shape
    assert fit_into_limits(q, lim).shape == q.shape
    flat = min_clearance(P4, q.reshape(-1, 4), obstacle.centers, obstacle.radii, 1.0)
    assert np.allclose(np.reshape(min_clearance(P4, q, obstacle.centers, obstacle.radii, 1.0), -1), flat)


@settings(max_examples=200, deadline=None)
@given(
    q=st.floats(-20.0, 20.0),
    lo=st.floats(-10.0, 10.0),
    width=st.floats(0.0, 15.0),
)
def test_fit_into_limits_is_the_same_angle_inside_or_least_outside(q, lo, width):
    lim = np.array([[lo, lo + width]])
    out = float(fit_into_limits([q], lim)[0])
    assert abs(wrap_angle(out - q)) < 1e-9  # the same angle, another representative
    reps = q + TWO_PI * np.arange(-8, 9)  # every representative that could matter
    best = limit_violation(reps[:, None], lim).min()
    assert float(limit_violation([out], lim)) <= best + 1e-9  # inside when one is, else the least outside
