"""Robots as users type them (issue #16 item 4): twists within 1e-4 rad of +-pi/2 are solved by
``exact`` -- closed form on the nominal geometry, then Newton steps on the robot itself -- to a tip
error <= 1e-9 mm, single and batch; the result says the polish ran; refusals name the failed
condition and the method to use instead."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.ik.exact.model import TYPED_TWIST_TOL_RAD, supports_reason, unsupported_reason

TWISTS = [1.5708, 1.57079633, -1.5708, -1.57079633]


def _robot(n: int, tw: float, signs: tuple[int, ...]) -> snakeik.Robot:
    a = [11.0, 53.12, 11.0, 53.12][:n]
    return snakeik.Robot(a=a, alpha=[s * tw for s in signs], name=f"typed-{n}-{tw}")


CASES = [
    (n, tw, signs)
    for tw in (1.5708, 1.57079633)
    for n, signs in (
        (2, (-1, 1)),
        (2, (1, -1)),
        (4, (-1, 1, -1, 1)),
        (4, (1, -1, 1, -1)),
        (4, (1, 1, -1, -1)),
    )
]


@pytest.mark.parametrize("n, tw, signs", CASES)
def test_typed_twists_solve_to_1e9_mm_batch_and_single(n, tw, signs):
    robot = _robot(n, tw, signs)
    assert supports_reason(robot) is None
    rng = np.random.default_rng(n * 100 + len(str(tw)))
    q = rng.uniform(-math.pi, math.pi, (400, n))
    P = snakeik.fk(robot, q)
    res = snakeik.solve(robot, P)
    assert res.success.all()
    assert res.error_mm.max() <= 1e-9
    np.testing.assert_allclose(snakeik.fk(robot, res.q), P, atol=1e-9)  # the robot's own FK
    assert "polish_steps" in res.extras and (res.iterations == 1 + res.extras["polish_steps"]).all()
    assert (
        res.extras["polish_steps"] >= 1
    ).all()  # the closed form alone misses: it ran on the nominal robot
    for p in P[:40]:
        one = snakeik.solve(robot, p)
        assert bool(one.success) and float(one.error_mm) <= 1e-9
        assert int(one.extras["polish_steps"]) >= 1


def test_nominal_robot_is_not_polished():
    res = snakeik.solve(snakeik.preset("paper-4link"), [[60.0, 20.0, 10.0]])
    assert "polish_steps" not in res.extras and (res.iterations == 1).all()


def test_typed_twists_keep_reference_and_base_frame():
    robot = _robot(4, 1.5708, (-1, 1, -1, 1))
    T = np.eye(4)
    T[:3, 3] = [3.0, -4.0, 5.0]
    moved = robot.with_base(T).with_insertion(2.0)
    q = np.array([0.3, -0.4, 0.5, 0.6])
    p = snakeik.fk(moved, q)
    res = snakeik.solve(moved, p, reference=q)
    assert float(res.error_mm) <= 1e-9
    np.testing.assert_allclose(
        res.q, q, atol=1e-6
    )  # the nominal answer is ~1e-4 rad off; Newton keeps it near


def test_typed_twists_unreachable_is_flagged_with_a_finite_nearest_point():
    robot = _robot(4, 1.57079633, (-1, 1, -1, 1))
    res = snakeik.solve(robot, [[300.0, 0.0, 0.0], [0.0, 0.0, 140.0]])
    assert (res.status == snakeik.Status.UNREACHABLE).all()
    assert np.isfinite(res.q).all()
    np.testing.assert_allclose(res.error_mm[0], 300.0 - 128.24, atol=1e-4)


@settings(max_examples=40, deadline=None)
@given(
    err=st.floats(-TYPED_TWIST_TOL_RAD, TYPED_TWIST_TOL_RAD),
    q=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
)
def test_any_twist_within_the_tolerance_solves_single_equals_batch(err, q):
    robot = snakeik.Robot(
        a=[11.0, 53.12, 11.0, 53.12], alpha=[-(math.pi / 2 + err), math.pi / 2, -math.pi / 2, 1.0]
    )
    p = snakeik.fk(robot, q)
    one = snakeik.solve(robot, p)
    batch = snakeik.solve(robot, p[None])
    assert float(one.error_mm) <= 1e-9
    np.testing.assert_allclose(batch.q[0], one.q, atol=1e-12)


@pytest.mark.parametrize(
    "robot, condition",
    [
        (
            snakeik.Robot(a=[11, 53.12, 11, 53.12], alpha=[-1.5, 1.5708, -1.5708, 1.5708]),
            "alpha_1 = -1.5 rad",
        ),
        (snakeik.Robot(a=[11, 53.12, 11, 53.12], alpha=[-1.5708, 1.5708, -1.5706, 1.5708]), "alpha_3"),
        (snakeik.Robot(a=[11, 53.12], alpha=[-math.pi / 2, math.pi / 2], d=[0.0, 2.0]), "d_2 = 2.0 mm"),
        (
            snakeik.Robot(a=[11, 20, 20, 5], alpha=[-math.pi / 2, math.pi / 2] * 2),
            "condition a_2 != a_3 fails",
        ),
        (snakeik.Robot(a=[11, 0.0, 20, 5], alpha=[-math.pi / 2, math.pi / 2] * 2), "condition a_2 > 0 fails"),
        (snakeik.Robot(a=[11, 53.12, 11], alpha=[-math.pi / 2, math.pi / 2, 0.0]), "has 3 links"),
    ],
)
def test_refusal_names_the_failed_condition_and_the_method_instead(robot, condition):
    reason = unsupported_reason(robot)
    assert reason is not None and condition in reason
    assert "use method='dls'" in reason
    with pytest.raises(ValueError, match="supports the paper's lead modules") as info:
        snakeik.solve(robot, [10.0, 0.0, 0.0])
    assert condition in str(info.value)
    # the method named instead does solve it (or returns a flagged result)
    res = snakeik.solve(robot, snakeik.fk(robot, np.full(robot.n, 0.2)), method="dls")
    assert res.q.shape == (robot.n,)


def test_twist_just_beyond_the_tolerance_is_refused():
    robot = snakeik.Robot(a=[11.0, 53.12], alpha=[math.pi / 2 + 2 * TYPED_TWIST_TOL_RAD, 0.0])
    assert "alpha_1" in (unsupported_reason(robot) or "")


@pytest.mark.parametrize("seed", range(4))
def test_typed_twists_with_binding_limits_reach_every_in_limit_target(seed: int) -> None:
    # random 4-link robots with twists 1.5708, offsets and asymmetric joint limits: the closed form's
    # nominal answer often has a joint at a limit, and the polish on the actual robot holds such a joint
    # there (or starts again 1e-3 rad inside it) instead of stepping out of the limits: every FK target of
    # an in-limit configuration is reached inside the limits, with either criterion and far references
    rng = np.random.default_rng(200 + seed)
    for _ in range(5):
        a = rng.uniform(5.0, 60.0, 4)
        half = rng.uniform(0.4, 3.0, 4)
        lim = np.stack([-half + rng.uniform(-0.3, 0.3, 4), half + rng.uniform(-0.3, 0.3, 4)], axis=1)
        robot = snakeik.Robot(
            a=a,
            alpha=rng.choice([-1.0, 1.0], 4) * 1.5708,
            theta_offset=rng.uniform(-0.5, 0.5, 4),
            limits=lim,
            name="typed-limited",
        )
        q0 = rng.uniform(np.maximum(lim[:, 0], -3.0), np.minimum(lim[:, 1], 3.0), (200, 4))
        p = snakeik.fk(robot, q0)
        for criterion in ("closest", "limits"):
            res = snakeik.solve(robot, p, criterion=criterion, reference=rng.uniform(-3.0, 3.0, (200, 4)))
            assert res.success.all(), (criterion, res.success.mean())
            assert ((res.q >= lim[:, 0] - 1e-12) & (res.q <= lim[:, 1] + 1e-12)).all()
            assert (np.linalg.norm(snakeik.fk(robot, res.q) - p, axis=-1) <= 1e-6).all()
