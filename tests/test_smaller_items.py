"""Issue #26 item 9 ("smaller"): bools are not coordinates, and a per-target option of another shape
is not paired with the targets row by row.

The viewer's websocket frames are in ``test_viewer_frames.py``; the other entries of the list are
tested where their code is tested (the final report of the issue lists each test).
"""

from __future__ import annotations

import numpy as np
import pytest

import snakeik
from snakeik.model.validate import as_float_array, as_per_target_joints

ROBOT = snakeik.preset("paper-4link")
Q = np.array([0.3, -0.2, 0.5, 0.1])
TARGET = snakeik.fk(ROBOT, Q)

# --------------------------------------------------------------------------- bools in lists
#: numpy turns these into int or float arrays (True -> 1): each would have been a target 1 mm off.
BOOL_TARGETS = [
    [True, 0, 50],
    [1.0, True, 50.0],
    (50.0, 0.0, True),
    [np.True_, 0.0, 50.0],
    [[10.0, 0.0, 50.0], [10.0, False, 50.0]],
    [[10.0, 0.0, 50.0], (True, 0.0, 50.0)],
    [np.array([10.0, 0.0, 50.0]), [0.0, 0.0, True]],
    [[[10.0, 0.0, 50.0]], [[0.0, 0.0, np.False_]]],
]


@pytest.mark.parametrize("method", snakeik.ik.methods())
@pytest.mark.parametrize("targets", BOOL_TARGETS, ids=range(len(BOOL_TARGETS)))
def test_solve_refuses_a_bool_inside_a_list_of_targets(method, targets):
    with pytest.raises(TypeError, match=r"^targets must be numeric .*got a bool in (list|tuple) ") as info:
        snakeik.solve(ROBOT, targets, method=method)
    assert "\n" not in str(info.value)


def test_solve_still_takes_the_same_targets_without_the_bool():
    """The check is on bools only: ints and numpy scalars in lists are numbers, solved as floats."""
    want = snakeik.solve(ROBOT, np.array([10.0, 0.0, 50.0]))
    for targets in ([10, 0, 50], [np.int64(10), 0.0, np.float32(50)], (10.0, np.int8(0), 50)):
        got = snakeik.solve(ROBOT, targets)
        np.testing.assert_array_equal(got.q, want.q)
    res = snakeik.solve(ROBOT, [TARGET.tolist(), TARGET.tolist()])
    assert res.success.all() and np.abs(snakeik.fk(ROBOT, res.q) - TARGET).max() <= 1e-6


def test_a_bool_in_joint_angles_is_refused_naming_the_argument():
    with pytest.raises(TypeError, match=r"^q must be numeric .*got a bool in list"):
        snakeik.fk(ROBOT, [True, 0.0, 0.0, 0.0])
    with pytest.raises(TypeError, match=r"^q must be numeric .*got a bool"):
        snakeik.fk(ROBOT, [[0.1, 0.0, 0.0, 0.0], [0.0, False, 0.0, 0.0]])
    with pytest.raises(TypeError, match=r"^reference must be numeric .*got a bool"):
        snakeik.solve(ROBOT, TARGET, reference=[0.0, True, 0.0, 0.0])


def test_as_float_array_bools_and_numbers():
    assert as_float_array([1, 2.5, np.int8(3)], "x").tolist() == [1.0, 2.5, 3.0]
    assert as_float_array([], "x").shape == (0,)
    assert as_float_array([[], []], "x").shape == (2, 0)
    for bad in ([True], [[1.0], [False]], ([1.0, (2.0, np.True_)],), [np.array([True, False])]):
        with pytest.raises(TypeError, match=r"^x must be numeric"):
            as_float_array(bad, "x")


# --------------------------------------------------------------------------- per-target shapes
def test_as_per_target_joints_shapes():
    n, count = 4, 6
    one = np.arange(n, dtype=float)
    assert as_per_target_joints(one, n, count, "reference").shape == (1, n)
    assert as_per_target_joints(one.reshape(1, 1, n), n, count, "reference").shape == (1, n)
    rows = np.arange(count * n, dtype=float).reshape(count, n)
    np.testing.assert_array_equal(as_per_target_joints(rows, n, count, "reference"), rows)
    for shape in [(2, 3, n), (3, 2, n), (1, count, n), (count, 1, n), (2, n), (count + 1, n)]:
        with pytest.raises(ValueError) as info:
            as_per_target_joints(np.zeros(shape), n, count, "reference")
        text = str(info.value)
        assert text.startswith(f"reference must have shape ({n},) or one row per target ({count}, {n}), ")
        assert f"got shape {shape}" in text and "\n" not in text


def _refused(fn, **kwargs):
    with pytest.raises(ValueError, match=r"^reference must have shape \(4,\) or one row per target") as info:
        fn(**kwargs)
    return str(info.value)


def test_solve_refuses_a_reference_of_another_shape_but_the_same_size():
    """6 targets and a (2, 3, 4) reference: it was reshaped to (6, 4) and paired row by row."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, (6, 4))
    targets = snakeik.fk(ROBOT, q)
    text = _refused(snakeik.solve, robot=ROBOT, targets=targets, reference=q.reshape(2, 3, 4))
    assert "got shape (2, 3, 4)" in text
    # targets of leading shape (2, 3): the reference (3, 2, 4) has their size but not their layout
    _refused(snakeik.solve, robot=ROBOT, targets=targets.reshape(2, 3, 3), reference=q.reshape(3, 2, 4))
    # 2n-link robots (ik/exact/long.py) and a bound Solver alike
    long = snakeik.preset("table1-2module")
    ql = rng.uniform(-0.3, 0.3, (6, long.n))
    with pytest.raises(ValueError, match=rf"^reference must have shape \({long.n},\) or one row per target"):
        snakeik.solve(long, snakeik.fk(long, ql), reference=ql.reshape(2, 3, long.n))
    with pytest.raises(ValueError, match=r"^reference must have shape"):
        snakeik.ik.Solver(ROBOT)(targets.reshape(2, 3, 3), reference=q.reshape(3, 2, 4))


def test_solve_takes_one_reference_or_one_per_target():
    """The shapes that mean something: one configuration, one row per target, the targets' layout."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, (6, 4))
    targets = snakeik.fk(ROBOT, q)
    for ref in (q[0], q[:1], q):
        assert snakeik.solve(ROBOT, targets, reference=ref).success.all()
    res = snakeik.solve(ROBOT, targets.reshape(2, 3, 3), reference=q.reshape(2, 3, 4))
    assert res.q.shape == (2, 3, 4)
    # each target solved near its own reference row, which is one of its solutions
    np.testing.assert_allclose(res.q.reshape(6, 4), q, atol=1e-6)


def test_iterative_q0_of_another_shape_but_the_same_size_is_refused():
    """6 targets and a (2, 3, 4) q0: it was reshaped to (6, 4) and paired row by row (like reference)."""
    rng = np.random.default_rng(1)
    q = rng.uniform(-0.5, 0.5, (6, 4))
    targets = snakeik.fk(ROBOT, q)
    refused = r"^q0 must hold one configuration \(4,\) or one per target \(6, 4\)"
    with pytest.raises(ValueError, match=refused):
        snakeik.solve(ROBOT, targets, method="dls", q0=q.reshape(2, 3, 4))
    # the accepted shapes: one configuration, one row per target, and the targets' own leading shape
    one = snakeik.solve(ROBOT, targets, method="dls", q0=q[0])
    rows = snakeik.solve(ROBOT, targets, method="dls", q0=q)
    lead = snakeik.solve(ROBOT, targets.reshape(2, 3, 3), method="dls", q0=q.reshape(2, 3, 4))
    assert one.q.shape == rows.q.shape == (6, 4) and lead.q.shape == (2, 3, 4)
    np.testing.assert_array_equal(lead.q.reshape(6, 4), rows.q)  # the same computation, row by row
