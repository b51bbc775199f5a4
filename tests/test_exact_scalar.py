"""The single-target (plain math) path agrees with the batch (numpy) path."""

import math

import numpy as np
import pytest

import snakeik
from snakeik.ik.exact.solver import solve_exact
from snakeik.ik.redundancy import joint_distance, wrap_angle

P2 = snakeik.preset("paper-2link")
P4 = snakeik.preset("paper-4link")


@pytest.mark.parametrize(
    "robot", [P2, P4, snakeik.preset("table1-2module")], ids=["2link", "4link", "table1"]
)
def test_scalar_equals_batch(robot):
    rng = np.random.default_rng(12)
    q = rng.uniform(-math.pi, math.pi, (400, robot.n))
    targets = snakeik.fk(robot, q)
    ref = rng.uniform(-1, 1, robot.n)
    batch = solve_exact(robot, targets, reference=ref)
    for i, t in enumerate(targets):
        one = snakeik.solve(robot, t, reference=ref)  # 0-d path
        assert one.q.shape == (robot.n,) and one.error_mm.shape == ()
        assert bool(one.success) == bool(batch.success[i]) and int(one.status) == int(batch.status[i])
        # same configuration; at a fold of the family (theta1 projected onto an interval end)
        # the last bits of the end point move q like a square root, hence 1e-5 rad
        assert np.abs(wrap_angle(one.q - batch.q[i])).max() < 1e-5
        assert abs(joint_distance(one.q, ref) - joint_distance(batch.q[i], ref)) < 1e-6
        assert np.isclose(one.error_mm, np.linalg.norm(snakeik.fk(robot, one.q) - t), atol=1e-12)


def test_scalar_equals_batch_to_rounding_when_theta1_of_reference_is_feasible():
    rng = np.random.default_rng(13)
    q = rng.uniform(-math.pi, math.pi, (300, 4))
    ref = q + rng.normal(0, 0.05, q.shape)
    ref[:, 0] = q[:, 0]  # theta1 of the reference reaches the target
    targets = snakeik.fk(P4, q)
    batch = solve_exact(P4, targets, reference=ref)
    for i, t in enumerate(targets):
        one = snakeik.solve(P4, t, reference=ref[i])
        assert np.abs(wrap_angle(one.q - batch.q[i])).max() < 1e-9


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"criterion": "limits", "samples": 8},
        {"tol_mm": 1e-3},
        {"reference": [0.1, 0.2, 0.3, 0.4]},
        {"reference": (0, 1, 0, 1)},
        {"reference": np.array([0.1, 0.2, 0.3, 0.4])},
    ],
)
def test_single_target_result_fields(options):
    t = snakeik.fk(P4, [0.3, -0.2, 0.5, 0.1])
    res = snakeik.solve(P4, t, **options)
    assert res.q.shape == (4,) and res.tip.shape == (3,) and res.status.shape == ()
    assert res.success.shape == () and res.iterations.shape == () and res.error_mm.shape == ()
    assert res.extras["nearest_point"].shape == (3,)
    assert res.statuses == snakeik.Status.REACHED and res.method == "exact"


def test_list_reference_equals_array_reference():
    t = snakeik.fk(P4, [1.2, -0.4, 0.8, 2.0])
    a = snakeik.solve(P4, t, reference=[0.5, 0.0, 0.0, 1.0])
    b = snakeik.solve(P4, t, reference=np.array([0.5, 0.0, 0.0, 1.0]))
    c = solve_exact(P4, t[None], reference=[0.5, 0.0, 0.0, 1.0])
    assert np.array_equal(a.q, b.q) and np.abs(wrap_angle(a.q - c.q[0])).max() < 1e-9


def test_single_unreachable_goes_through_batch_path():
    res = snakeik.solve(P4, np.array([0.0, 0.0, 400.0]))
    assert res.status == snakeik.Status.UNREACHABLE and res.error_mm > 250
    assert np.isfinite(res.q).all() and res.q.shape == (4,)


def test_single_target_validation_matches_batch():
    with pytest.raises(ValueError, match="targets must be finite"):
        snakeik.solve(P4, np.array([1.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="tol_mm must be finite and > 0"):
        snakeik.solve(P4, np.array([50.0, 0.0, 0.0]), tol_mm=-1.0)
