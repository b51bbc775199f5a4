"""Which path a single target takes (issue #16 item 5) -- behaviour, not timing.

An unreachable target used to fall back to the numpy batch path (3-4 ms for one call); since the
compiled core (issue #22) one target is a batch of one through the same C++ function, with the
closed-form nearest boundary point (eq. 8' of docs/exact_solver.md).
"""

from __future__ import annotations

import math

import numpy as np
import oracle_batch as xo
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.ik.exact import batch as xb
from snakeik.ik.exact.model import exact_model

P4 = snakeik.preset("paper-4link")
T2 = snakeik.preset("table1-2module")
ISSUE_TARGETS = [[300.0, 0.0, 0.0], [128.3, 0.0, 0.0], [0.0, 0.0, 140.0]]


@pytest.mark.parametrize("target", ISSUE_TARGETS)
def test_unreachable_single_target_is_its_row_of_the_batch(target):
    # one target is a batch of one through the same compiled function: the same answer, bit for bit
    batch = snakeik.solve(P4, np.array([target]))
    one = snakeik.solve(P4, np.array(target))
    assert one.status == snakeik.Status.UNREACHABLE and not bool(one.success)
    assert np.array_equal(one.q, batch.q[0])
    assert np.array_equal(one.error_mm, batch.error_mm[0])
    np.testing.assert_allclose(one.extras["nearest_point"], one.tip)
    np.testing.assert_allclose(snakeik.fk(P4, one.q), one.tip, atol=1e-9)


def test_unreachable_distances_are_the_known_ones():
    res = snakeik.solve(P4, np.array(ISSUE_TARGETS))
    np.testing.assert_allclose(res.error_mm[:2], [300.0 - 128.24, 128.3 - 128.24], atol=1e-9)
    assert res.error_mm[2] > 0.0 and np.isfinite(res.q).all()


@pytest.mark.parametrize("robot", [P4, T2], ids=["paper-4link", "table1-2module"])
def test_closed_form_nearest_point_is_never_worse_than_the_grid(robot):
    m = exact_model(robot)
    rng = np.random.default_rng(5)
    d = rng.normal(size=(3000, 3))
    P = d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(0.0, 300.0, (3000, 1))
    res = snakeik.solve(robot, P)
    un = ~res.success
    assert un.sum() > 500
    x, y, z = P[un].T
    th_grid, _ = xo.nearest4(m, x, y, z)
    th_closed, d_closed = xo.nearest4_closed(m, x, y, z, np.zeros(x.size))
    err_grid = np.linalg.norm(xb.fk_theta(m, th_grid) - P[un], axis=1)
    err_closed = np.linalg.norm(xb.fk_theta(m, th_closed) - P[un], axis=1)
    assert (err_closed <= err_grid + 1e-9).all()
    np.testing.assert_allclose(d_closed, err_closed, atol=1e-9)  # the torus distance is the tip's
    # the compiled core (what snakeik.solve answered) computes the same closed form, one target at a time
    np.testing.assert_allclose(res.error_mm[un], err_closed, atol=1e-9)
    assert (res.error_mm[un] <= err_grid + 1e-9).all()


def test_two_link_unreachable_single_equals_batch():
    robot = snakeik.preset("paper-2link")
    targets = np.array([[100.0, 0.0, 0.0], [0.0, 0.0, 80.0], [30.0, 20.0, 1.0]])
    batch = snakeik.solve(robot, targets)
    for p, q, e in zip(targets, batch.q, batch.error_mm, strict=True):
        one = snakeik.solve(robot, p)
        assert not bool(one.success)
        assert np.array_equal(one.q, q) and np.array_equal(one.error_mm, e)  # the same compiled call


@settings(max_examples=80, deadline=None)
@given(
    p=st.lists(st.floats(-300.0, 300.0), min_size=3, max_size=3),
    ref=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
)
def test_single_equals_batch_on_any_target(p, ref):
    one = snakeik.solve(P4, np.array(p), reference=np.array(ref))
    batch = snakeik.solve(P4, np.array([p]), reference=np.array([ref]))
    assert int(one.status) == int(batch.status[0])
    np.testing.assert_allclose(one.error_mm, batch.error_mm[0], atol=1e-9)
    if bool(one.success):
        np.testing.assert_allclose(snakeik.fk(P4, one.q), p, atol=1e-6)


@pytest.mark.parametrize("name", ["paper-4link", "snake-4module"])
def test_one_target_from_strided_arrays_equals_the_contiguous_call(name):
    # the one-target call hands the core raw pointers: a strided target or reference view must give the
    # answer of the same values in contiguous arrays, and that answer is the target's row of a batch
    robot = snakeik.preset(name)
    rng = np.random.default_rng(7)
    q = rng.uniform(-1.0, 1.0, (robot.n, 5))
    tips = np.asfortranarray(snakeik.fk(robot, q.T))  # (5, 3) F-ordered: each row is a strided view
    refs = np.asfortranarray(q.T + 0.1)  # (5, n) F-ordered
    ik = snakeik.ik.Solver(robot)
    batch = snakeik.solve(robot, np.ascontiguousarray(tips), reference=np.ascontiguousarray(refs))
    for i in range(5):
        assert not tips[i].flags.c_contiguous and not refs[i].flags.c_contiguous
        for res in (ik(tips[i], reference=refs[i]), snakeik.solve(robot, tips[i], reference=refs[i])):
            assert bool(res.success)
            np.testing.assert_array_equal(res.q, batch.q[i])
            np.testing.assert_array_equal(res.tip, batch.tip[i])
            assert float(res.error_mm) == float(batch.error_mm[i])
