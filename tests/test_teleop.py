"""Streaming IK for teleoperation (issue #15): limits on the commands, unreachable targets, the guard."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.motion.teleop import Teleop, TeleopStatus
from snakeik.motion.timing import JointLimits
from snakeik.safety.collision import check_collisions

ROBOT = snakeik.preset("paper-4link")
#: Rounding slack on the finite-difference limits of the commands (relative).
ROUND = 1e-9


def stream(n: int, seed: int) -> np.ndarray:
    """Smooth random motion around a reachable tip, with jumps and excursions out of reach."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 1000.0
    centre = snakeik.fk(ROBOT, [0.3, -0.4, 0.6, 0.2])
    f = rng.uniform(0.1, 0.6, 3)
    ph = rng.uniform(0, 2 * np.pi, 3)
    p = centre + 25.0 * np.sin(2 * np.pi * f * t[:, None] + ph)
    for k in rng.choice(n, 4, replace=False):  # jumps
        p[k:] += rng.normal(0.0, 20.0, 3)
    a = int(rng.integers(0, n // 2))
    p[a : a + n // 5] *= 2.5  # an excursion outside the workspace
    return p


def run(tele: Teleop, targets: np.ndarray):
    q = [tele.q]
    status = []
    for p in targets:
        q.append(tele.step(p))
        status.append(tele.status)
    return np.array(q), status


def check_limits(q: np.ndarray, limits: JointLimits, rate: float) -> None:
    dt = 1.0 / rate
    v = np.diff(q, axis=0) / dt
    a = np.diff(q, 2, axis=0) / dt**2
    assert np.all(np.abs(v) <= limits.velocity * (1 + ROUND)), np.abs(v).max(axis=0)
    assert np.all(np.abs(a) <= limits.acceleration * (1 + ROUND)), np.abs(a).max(axis=0)
    # from rest: the first command's acceleration is limited too
    assert np.all(np.abs(v[0]) <= limits.acceleration * dt * (1 + ROUND))


@pytest.mark.parametrize("seed", [0, 1])
def test_stream_respects_limits_and_flags_unreachable(seed):
    tele = Teleop(ROBOT)
    targets = stream(3000, seed)
    q, status = run(tele, targets)
    check_limits(q, tele.limits, tele.rate)
    assert np.all(q >= -math.pi) and np.all(q <= math.pi)
    assert TeleopStatus.UNREACHABLE in status
    # unreachable exactly where the exact solver says so
    res = snakeik.solve(ROBOT, targets, method="exact")
    unreachable = np.array([s == TeleopStatus.UNREACHABLE for s in status])
    np.testing.assert_array_equal(unreachable, ~res.success)


def test_converges_and_tracks_a_held_target():
    tele = Teleop(ROBOT, limits=JointLimits.uniform(4, 2.0, 50.0))
    target = snakeik.fk(ROBOT, [0.4, 0.3, -0.5, 0.6])
    for _ in range(3000):
        q = tele.step(target)
    assert tele.status == TeleopStatus.TRACKING and tele.reachable
    np.testing.assert_allclose(snakeik.fk(ROBOT, q), target, atol=1e-6)
    assert np.all(tele.qd == 0.0)


def test_unreachable_stops_at_the_nearest_reachable_point():
    tele = Teleop(ROBOT, limits=JointLimits.uniform(4, 2.0, 50.0))
    far = np.array([300.0, 40.0, 10.0])
    for _ in range(3000):
        q = tele.step(far)
    assert tele.status == TeleopStatus.UNREACHABLE and not tele.reachable
    res = snakeik.solve(ROBOT, far, method="exact")
    assert tele.error_mm == pytest.approx(float(res.error_mm), abs=1e-6)
    np.testing.assert_allclose(np.linalg.norm(snakeik.fk(ROBOT, q) - far), tele.error_mm, atol=1e-6)
    step = tele.last
    assert step.status == TeleopStatus.UNREACHABLE and step.error_mm > 0


def test_tip_error_is_the_commanded_tips_distance():
    tele = Teleop(ROBOT)
    assert math.isnan(tele.tip_error_mm) and math.isnan(tele.last.tip_error_mm)
    target = snakeik.fk(ROBOT, [0.4, 0.3, -0.5, 0.6])
    for k in range(400):
        q = tele.step(target)
        if k in (0, 50, 399):
            d = float(np.linalg.norm(snakeik.fk(ROBOT, q) - target))
            assert tele.tip_error_mm == pytest.approx(d, abs=1e-9)
            np.testing.assert_allclose(tele.tip, snakeik.fk(ROBOT, q), atol=1e-9)
            assert tele.last.tip_error_mm == tele.tip_error_mm
            # the goal is reachable: its IK error is 0 while the arm is still on its way
            assert tele.goal_error_mm == tele.error_mm == tele.last.goal_error_mm == 0.0
    assert tele.tip_error_mm > 1.0  # 0.4 s at 0.838 rad/s is not enough to get there
    tele.reset()
    assert math.isnan(tele.tip_error_mm)


@pytest.mark.parametrize(
    "target",
    [[True, 0.0, 0.0], (60.0, True, 10.0), [np.True_, 0.0, 0.0], np.array([True, False, True]), True],
)
def test_bool_targets_are_refused_as_solve_refuses_them(target):
    tele = Teleop(ROBOT)
    with pytest.raises(TypeError, match="target"):
        tele.step(target)
    assert tele.ticks == 0


def test_scalar_joint_limits():
    """Issue #26: JointLimits(velocity=0.8, acceleration=40.0) failed later with "limits are for 1 joints"."""
    tele = Teleop(ROBOT, limits=JointLimits(velocity=0.8, acceleration=40.0))
    np.testing.assert_array_equal(tele.limits.velocity, [0.8] * 4)
    np.testing.assert_array_equal(tele.limits.acceleration, [40.0] * 4)
    q, _ = run(tele, stream(300, 5))
    check_limits(q, tele.limits, tele.rate)


def test_q0_and_actuator_limits():
    class Act:
        velocity_limit_rad_s = 0.3
        acceleration_limit_rad_s2 = 5.0

    q0 = np.array([0.2, -0.1, 0.3, 0.0])
    tele = Teleop(ROBOT, rate=500.0, limits=Act(), q0=q0)
    np.testing.assert_array_equal(tele.q, q0)
    q, _ = run(tele, stream(800, 3)[::2])
    check_limits(q, tele.limits, 500.0)
    assert np.all(tele.limits.velocity == 0.3)


def test_obstacle_guard_keeps_clearance():
    organ = ([[45.0, 30.0, 0.0]], [6.0])
    tele = Teleop(ROBOT, limits=JointLimits.uniform(4, 2.0, 40.0), obstacles=organ, clearance_mm=1.0)
    # sweep the tip across the organ's side
    s = np.linspace(0.0, 1.0, 1500)[:, None]
    a, b = snakeik.fk(ROBOT, [0.0, 0.0, 0.0, 0.0]), snakeik.fk(ROBOT, [0.9, 0.0, 0.3, 0.4])
    q, status = run(tele, a + s * (b - a))
    check_limits(q, tele.limits, tele.rate)
    clr = check_collisions(ROBOT, q, organ, link_radius=3.0).min_clearance_mm
    assert clr.min() > 1.0
    assert TeleopStatus.BLOCKED in status


def test_cli_teleop_stdin(monkeypatch, capsys, tmp_path):
    from snakeik.cli import main

    monkeypatch.setattr("sys.stdin", io.StringIO("x,y,z\n120,5,0\n120,5,1\n900,0,0\n"))
    assert main(["teleop", "--rate", "1000"]) == 0
    out = capsys.readouterr()
    lines = out.out.strip().splitlines()
    assert lines[0] == "tick,t,q1,q2,q3,q4,status,error_mm,goal_error_mm" and len(lines) == 4
    assert lines[-1].split(",")[-3] == "UNREACHABLE"
    # error_mm is the commanded tip's distance from the target (issue #26), goal_error_mm the IK goal's
    targets = np.array([[120.0, 5.0, 0.0], [120.0, 5.0, 1.0], [900.0, 0.0, 0.0]])
    for line, target in zip(lines[1:], targets, strict=True):
        cells = line.split(",")
        q = np.array(cells[2:6], dtype=float)
        assert float(cells[-2]) == pytest.approx(np.linalg.norm(snakeik.fk(ROBOT, q) - target), rel=1e-5)
    assert (
        float(lines[1].split(",")[-1]) == 0.0 and float(lines[1].split(",")[-2]) > 1.0
    )  # reachable, not there
    res = snakeik.solve(ROBOT, targets[2], method="exact")
    assert float(lines[-1].split(",")[-1]) == pytest.approx(float(res.error_mm), rel=1e-5)
    assert "3 ticks" in out.err
    src = tmp_path / "t.csv"
    src.write_text("x,y,z\n100,0,0\n")
    dst = tmp_path / "c.csv"
    assert main(["teleop", "--input", str(src), "--output", str(dst)]) == 0
    assert dst.read_text().splitlines()[1].startswith("1,0.001,")
    monkeypatch.setattr("sys.stdin", io.StringIO("1,2\n"))
    assert main(["teleop"]) == 2


@settings(max_examples=60, deadline=None)
@given(
    target=st.one_of(
        st.lists(st.one_of(st.floats(), st.text(max_size=2), st.none()), max_size=5),
        st.floats(),
        st.text(max_size=3),
        st.none(),
        st.tuples(st.floats(), st.floats(), st.floats()),
    )
)
def test_bad_targets_raise_and_leave_the_state(target):
    tele = Teleop(ROBOT)
    tele.step([110.0, 10.0, 5.0])
    before = (tele.q.copy(), tele.qd.copy(), tele.ticks)
    try:
        q = tele.step(target)
    except (ValueError, TypeError) as exc:
        assert "target" in str(exc)
        np.testing.assert_array_equal(tele.q, before[0])
        np.testing.assert_array_equal(tele.qd, before[1])
        assert tele.ticks == before[2]
    else:
        assert np.all(np.isfinite(q)) and tele.ticks == before[2] + 1


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"rate": 0.0}, "rate"),
        ({"rate": math.inf}, "rate"),
        ({"q0": [0.0, 0.0, 0.0]}, "q0"),
        ({"q0": [4.0, 0.0, 0.0, 0.0]}, "q0"),
        ({"limits": "fast"}, "limits"),
    ],
)
def test_bad_construction(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        Teleop(ROBOT, **kwargs)


@pytest.mark.slow
def test_sixty_seconds_at_1khz():
    """Full-size: 60 s of stream (60,000 ticks), zero limit violations."""
    tele = Teleop(ROBOT)
    q, _ = run(tele, stream(60_000, 5))
    check_limits(q, tele.limits, tele.rate)


@settings(max_examples=30, deadline=None)
@given(q=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4))
def test_guard_clearance_matches_check_collisions(q):
    organs = ([[45.0, 30.0, 0.0], [10.0, -40.0, 20.0]], [6.0, 4.0])
    tele = Teleop(ROBOT, obstacles=organs, link_radius=2.5)
    ref = float(check_collisions(ROBOT, np.array(q), organs, link_radius=2.5).min_clearance_mm)
    assert tele.clearance_mm(q) == pytest.approx(ref, abs=1e-9)


def test_six_link_module_is_tracked_within_the_limits():
    # a 2n-link lead module (n = 3) goes through the 2n-link exact solver's single-target path
    robot = snakeik.preset("snake-3module")
    tele = Teleop(robot)
    goal = snakeik.fk(robot, np.full(robot.n, 0.1))
    qs = np.array([tele.step(goal) for _ in range(3000)])
    vmax = tele.limits.velocity
    assert np.all(np.abs(np.diff(qs, axis=0)) <= vmax * tele.dt * (1 + 1e-9))
    assert np.linalg.norm(snakeik.fk(robot, qs[-1]) - goal) <= 1e-6
    assert tele.reachable
