"""The solve() dispatcher: registry, option checking, frames and batch shapes."""

import numpy as np
import pytest

import snakeik
from snakeik import IKResult, Status, solve
from snakeik.ik.registry import register_method, resolve_method


def _fake(robot, targets, *, scale=1.0):
    """A stand-in method: 'solves' by returning zeros and reporting the true error."""
    n = targets.shape[0]
    q = np.zeros((n, robot.n))
    tip = snakeik.fk(robot, q)
    err = np.linalg.norm(tip - targets, axis=-1) * scale
    return IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=err <= 1e-6,
        status=np.where(err <= 1e-6, Status.REACHED, Status.APPROXIMATE).astype(np.int8),
        iterations=np.ones(n, int),
        method="fake",
        tolerance_mm=1e-6,
        extras={"vp_x": targets.copy(), "raw": targets.copy()},
    )


register_method("fake-test", _fake, aliases=["fake-alias"], point_extras=("vp_x",))


def test_unknown_method_and_alias():
    with pytest.raises(ValueError, match="unknown method 'exakt'"):
        solve(snakeik.preset("paper-2link"), [1, 2, 3], method="exakt")
    assert resolve_method("virtual-points") == "paper"
    assert resolve_method("fake-alias") == "fake-test"


def test_unknown_option():
    with pytest.raises(
        TypeError, match=r"unknown option\(s\) \['sclae'\] for method 'fake-test'; valid options: \['scale'\]"
    ):
        solve(snakeik.preset("paper-2link"), [1, 2, 3], method="fake-test", sclae=2)


def test_bad_targets():
    robot = snakeik.preset("paper-2link")
    with pytest.raises(ValueError, match=r"targets must have shape \(\.\.\., 3\)"):
        solve(robot, [1, 2], method="fake-test")
    with pytest.raises(ValueError, match=r"targets must be finite.*batch index 2"):
        solve(robot, [[1, 2, 3], [1, 2, 3], [np.nan, 0, 0]], method="fake-test")


@pytest.mark.parametrize("shape", [(), (4,), (2, 3)])
def test_batch_shape_restored(shape):
    robot = snakeik.preset("paper-4link")
    t = np.random.default_rng(0).normal(size=(*shape, 3))
    res = solve(robot, t, method="fake-test")
    assert res.q.shape == (*shape, 4) and res.tip.shape == (*shape, 3)
    assert res.error_mm.shape == shape and res.status.shape == shape
    assert res.extras["vp_x"].shape == (*shape, 3)


def test_world_frame_round_trip():
    """Targets are mapped into the base frame and tips/vp_ extras back out."""
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [5, -3, 2]
    robot = snakeik.preset("paper-4link").with_base(T).with_insertion(7.0)
    target = np.array([10.0, 20.0, 30.0])
    res = solve(robot, target, method="fake-test")
    assert np.allclose(res.tip, snakeik.fk(robot, res.q), atol=1e-12)
    assert res.error_mm == pytest.approx(np.linalg.norm(res.tip - target))
    assert np.allclose(res.extras["vp_x"], target, atol=1e-12)  # mapped back to world
    assert not np.allclose(res.extras["raw"], target)  # left in the base frame


def test_statuses_enum():
    res = solve(snakeik.preset("paper-2link"), [64.12, 0, 0], method="fake-test")
    assert res.statuses is Status.REACHED and bool(res.success)
    res = solve(snakeik.preset("paper-2link"), [[64.12, 0, 0], [0, 0, 0]], method="fake-test")
    assert res.statuses == [Status.REACHED, Status.APPROXIMATE]
    assert "1/2 within" in res.summary()


def test_status_prints_its_name():
    assert str(Status.UNREACHABLE) == "UNREACHABLE" and f"{Status.REACHED}" == "REACHED"
    assert Status.CONVERGED is Status.REACHED and int(Status.COLLISION) == 5


@pytest.mark.parametrize("method, key", [("exact", "reference"), ("dls", "q0")])
def test_per_target_joint_options_follow_a_2d_batch(method, key):
    """A (k, m, n) reference / q0 is matched to (k, m, 3) targets element by element."""
    robot = snakeik.preset("paper-4link")
    q = np.random.default_rng(5).uniform(-1, 1, (2, 3, 4))
    targets = snakeik.fk(robot, q)
    res = solve(robot, targets, method=method, **{key: q})
    assert res.q.shape == (2, 3, 4)
    assert np.allclose(res.q, q, atol=1e-9)  # started at / closest to its own answer
    loop = np.stack([solve(robot, targets[i], method=method, **{key: q[i]}).q for i in range(2)])
    assert np.allclose(res.q, loop, atol=1e-12)
