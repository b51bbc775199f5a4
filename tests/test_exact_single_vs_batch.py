"""The single-target fast path (solve_exact_single) against the batch path on >= 100,000 targets.

Mixes reachable workspace targets, near-singular configurations (u ~ 0, theta4 ~ 0
folds, the straight snake), targets on the base axis and unreachable ones, on several
robots including one with binding joint limits (which takes the batch path per target).
Tolerances as tests/test_exact_scalar.py: same status, q within 1e-5 rad (a fold moves q
like a square root of the last bits of an interval end point), joint distance to the
reference within 1e-6 rad; a rare exact tie of the criterion may be broken either way
(see _compare).
"""

import math

import numpy as np
import pytest

import snakeik
from snakeik.ik.exact.solver import solve_exact, solve_exact_single
from snakeik.ik.redundancy import joint_distance
from snakeik.model.angles import wrap_angle


def _targets(robot: snakeik.Robot, n: int, rng: np.random.Generator) -> np.ndarray:
    k = robot.n
    q = rng.uniform(-math.pi, math.pi, (n, k))
    parts = [q]
    special = rng.choice([0.0, math.pi / 2, -math.pi / 2, math.pi], (n // 10, k))
    parts.append(special + rng.normal(0, 1e-9, special.shape))  # near singular
    if k == 4:
        fold = rng.uniform(-math.pi, math.pi, (n // 10, 4))
        fold[:, 3] = rng.normal(0, 1e-7, n // 10)  # theta4 ~ 0: a fold of the family
        parts.append(fold)
        a3, a4 = robot.a[2], robot.a[3]
        if a4 >= a3:  # u = a3 + a4 cos(theta4) ~ 0: theta3 free
            uz = rng.uniform(-math.pi, math.pi, (n // 20, 4))
            uz[:, 3] = math.acos(-a3 / a4) + rng.normal(0, 1e-9, n // 20)
            parts.append(uz)
    pts = snakeik.fk(robot, np.concatenate(parts))
    axis = np.zeros((50, 3))
    axis[:, 2] = rng.uniform(-robot.reach, robot.reach, 50)  # on the base axis
    far = rng.normal(size=(20, 3))
    far *= (robot.reach * rng.uniform(1.01, 2.0, (20, 1))) / np.linalg.norm(far, axis=1, keepdims=True)
    return np.concatenate([pts, axis, far])


def _compare(robot: snakeik.Robot, targets: np.ndarray, ref: np.ndarray) -> int:
    batch = solve_exact(robot, targets, reference=ref)
    n = robot.n
    q = np.empty((len(targets), n))
    status = np.empty(len(targets), dtype=np.int8)
    err = np.empty(len(targets))
    for i, t in enumerate(targets):
        one = solve_exact_single(robot, t, reference=ref)
        q[i], status[i], err[i] = one.q, one.status, one.error_mm
    np.testing.assert_array_equal(status, batch.status)
    ok = batch.success
    assert np.all(err[ok] <= 1e-6)
    dist = np.abs(joint_distance(q[ok], ref) - joint_distance(batch.q[ok], ref))
    assert dist.max(initial=0.0) < 1e-6
    # The same configuration, except at a tie of the criterion: two configurations equally
    # near the reference, e.g. the mirror images (q1, q2, q3, q4) and (-q1, q2, -q3, q4) for a
    # target with y = 0 and reference 0.  Both paths rank the same candidates in the same
    # order, but the batch path ranks end points by the joint distance and the plain-math path
    # by its square, and wraps angles with rint instead of floor: squares 1 ulp apart can have
    # the same square root, so an exact tie may be broken either way.  A tie must be rare, and
    # both answers must reach the target (above) and be equally near the reference to 1e-9 rad.
    dq = np.abs(wrap_angle(q[ok] - batch.q[ok])).max(axis=1, initial=0.0)
    tie = dq >= 1e-5
    assert tie.sum() <= max(1, len(targets) // 10_000), f"{tie.sum()} configurations differ"
    assert dist[tie].max(initial=0.0) < 1e-9
    # unreachable targets: the same nearest point (both take the batch path)
    assert np.allclose(err[~ok], batch.error_mm[~ok], atol=1e-9)
    return len(targets)


_OFFSET = snakeik.Robot(
    a=snakeik.preset("paper-4link").a,
    alpha=[-math.pi / 2, math.pi / 2, -math.pi / 2, 0.0],
    theta_offset=[0.3, -0.2, 0.1, 0.5],
    name="4link-mirrored-offsets",
)
_LIMITED = snakeik.Robot(
    a=snakeik.preset("paper-4link").a,
    alpha=snakeik.preset("paper-4link").alpha,
    limits=np.tile([-1.5, 1.5], (4, 1)),
    name="4link+-1.5",
)


def test_single_equals_batch_on_100k_targets():
    rng = np.random.default_rng(2024)
    total = 0
    cases = [
        (snakeik.preset("paper-4link"), 40_000),
        (snakeik.preset("table1-2module"), 25_000),
        (_OFFSET, 20_000),
        (snakeik.preset("paper-2link"), 10_000),
    ]
    for robot, n in cases:
        targets = _targets(robot, n, rng)
        for ref in (np.zeros(robot.n), rng.uniform(-1, 1, robot.n)):
            half = targets[: len(targets) // 2] if ref.any() else targets[len(targets) // 2 :]
            total += _compare(robot, half, ref)
    assert total >= 100_000


@pytest.mark.parametrize("robot", [_LIMITED], ids=["limits"])
def test_single_equals_batch_with_binding_limits(robot):
    rng = np.random.default_rng(7)
    q = rng.uniform(-1.5, 1.5, (150, 4))
    _compare(robot, snakeik.fk(robot, q), np.zeros(4))
