"""Limits checked before time (issue #26, item 3 and its smaller items).

``time_parametrize`` (and so ``plan`` and the CLI's ``--timed`` paths) refuses waypoints outside
the joint limits, naming the waypoint and the joint; the viewer's player refuses samples outside
the limits and jumps a robot cannot make; the last sample of a timed trajectory is the exact end
of the motion; ``JointLimits`` takes scalars.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import snakeik
from snakeik.motion.timing import JointLimits, check_in_limits, resolve_limits, time_parametrize

ROBOT = snakeik.preset("paper-4link")


def _with_limits(robot: snakeik.Robot, lo: float, hi: float) -> snakeik.Robot:
    d = robot.to_dict()
    d["limits"] = [[lo, hi]] * robot.n
    return snakeik.Robot.from_dict(d)


# ----------------------------------------------------------------------------- time_parametrize
def test_waypoint_outside_the_limits_is_refused_naming_waypoint_and_joint():
    """The issue's case: limits +-0.5 rad, a waypoint at 2.0 rad gave 1,802 of 2,410 samples outside."""
    narrow = _with_limits(ROBOT, -0.5, 0.5)
    wp = np.array([[0.0, 0.0, 0.0, 0.0], [0.2, 0.1, 0.0, 0.0], [0.3, 2.0, 0.0, 0.0]])
    with pytest.raises(
        ValueError, match=r"^waypoints\[2\] joint 2 = 2 rad is outside its limits \[-0\.5, 0\.5\]"
    ):
        time_parametrize(narrow, wp)
    # a 10 rad waypoint on a +-pi joint (1.6 turns)
    with pytest.raises(ValueError, match=r"waypoints\[1\] joint 1 = 10 rad"):
        time_parametrize(ROBOT, [[0.0] * 4, [10.0, 0.0, 0.0, 0.0]])
    # both generators, and the message is one line
    with pytest.raises(ValueError) as info:
        time_parametrize(narrow, wp, limits=JointLimits(0.8, 40.0, 400.0), method="ruckig")
    assert "\n" not in str(info.value) and "waypoints[2] joint 2" in str(info.value)


def test_every_sample_is_inside_the_limits_for_waypoints_on_the_bounds():
    narrow = _with_limits(ROBOT, -0.5, 0.5)
    # corners on the box's faces and a rounding-sized excursion (moved onto the bound, not refused)
    wp = np.array(
        [[0.0, 0.0, 0.0, 0.0], [0.5, -0.5, 0.5, 0.5], [0.5 + 1e-12, 0.5, -0.5, 0.0], [-0.5, 0.5, 0.5, -0.5]]
    )
    for method, lim in (("toppra", JointLimits(0.8, 40.0)), ("ruckig", JointLimits(0.8, 40.0, 400.0))):
        traj = time_parametrize(narrow, wp, limits=lim, method=method, rate=500.0)
        assert np.all(traj.q >= -0.5) and np.all(traj.q <= 0.5), (method, np.abs(traj.q).max())
        np.testing.assert_array_equal(traj.q[-1], wp[-1])
    # -pi - 4e-16 (a wrapped angle) is the bound
    q = check_in_limits(ROBOT, np.array([-math.pi - 4e-16, 0.0, 0.0, 0.0]), "q")
    assert q[0] == -math.pi
    with pytest.raises(ValueError, match=r"q joint 1 = -3\.14159 rad"):
        check_in_limits(ROBOT, np.array([-math.pi - 1e-6, 0.0, 0.0, 0.0]), "q")


def test_insertion_outside_its_limits_is_refused():
    d = ROBOT.to_dict()
    d["insertion_limits"] = [-20.0, 0.0]
    robot = snakeik.Robot.from_dict(d)
    wp = np.array([[0.0] * 4, [0.1] * 4, [0.2] * 4])
    time_parametrize(robot, wp, insertion=[0.0, -10.0, -20.0])  # on the bound: fine
    with pytest.raises(ValueError, match=r"insertion\[2\] = -25 mm is outside the robot's insertion_limits"):
        time_parametrize(robot, wp, insertion=[0.0, -10.0, -25.0])


def test_collinear_waypoints_give_a_finite_trajectory():
    """Three collinear waypoints: the corner's turning angle came out as 1.5e-8 rad (acos of a dot
    product rounded below 1) and the blend's zero-length bisector made NaN samples."""
    wp = np.array([[0.0] * 4, [0.1] * 4, [0.2] * 4])
    with np.errstate(all="raise"):
        traj = time_parametrize(ROBOT, wp, insertion=[0.0, -10.0, -20.0])
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.insertion))
    np.testing.assert_allclose(traj.q[-1], wp[-1], atol=0)


# ----------------------------------------------------------------------------- the exact end time
def test_the_last_sample_is_the_exact_end_of_the_motion():
    """The issue's case: at 1 Hz a 0.38 s motion lasted 1.0 s (rounded up to the sample grid)."""
    wp = np.array([[0.0] * 4, [0.25, 0.1, -0.05, 0.0]])
    slow = time_parametrize(ROBOT, wp, rate=1.0)
    fast = time_parametrize(ROBOT, wp, rate=1000.0)
    raw = slow.extras["generator_duration_s"]
    assert 0.2 < raw < 0.9  # a sub-second motion: at 1 Hz it was rounded up to 1.0 s
    np.testing.assert_array_equal(slow.t, [0.0, slow.duration])
    # the duration is the generator's, stretched only to meet the limits on the samples (time_scale)
    assert slow.duration == pytest.approx(raw * slow.time_scale, rel=1e-12)
    assert 1.0 <= slow.time_scale < 1.01 and 1.0 <= fast.time_scale < 1.01
    assert fast.duration == pytest.approx(slow.duration, rel=0.01)
    # 1 kHz: k / rate up to the end, then the end itself
    h = np.diff(fast.t)
    np.testing.assert_allclose(h[:-1], 1e-3, rtol=0, atol=1e-12)
    assert 0.0 < h[-1] <= 1e-3 * (1 + 1e-3)
    assert fast.duration == pytest.approx(raw * fast.time_scale, rel=1e-12)
    np.testing.assert_array_equal(fast.q[-1], wp[-1])
    assert np.all(fast.qd[-1] == 0.0)


@pytest.mark.parametrize("rate", [1.0, 7.0, 250.0, 1000.0])
def test_limits_hold_on_the_uneven_last_interval(rate):
    wp = np.array([[0.0] * 4, [0.5, -0.3, 0.2, 0.1], [0.6, 0.4, -0.2, 0.0]])
    lim = JointLimits(velocity=[0.5, 1.0, 0.3, 2.0], acceleration=[5.0, 2.0, 10.0, 1.0])
    traj = time_parametrize(ROBOT, wp, limits=lim, rate=rate)
    h = np.diff(traj.t)
    v = np.diff(traj.q, axis=0) / h[:, None]
    assert np.all(np.abs(v) <= lim.velocity * (1 + 1e-9))
    if len(h) >= 2:
        a = 2.0 * np.diff(v, axis=0) / (h[1:] + h[:-1])[:, None]
        assert np.all(np.abs(a) <= lim.acceleration * (1 + 1e-9))


# ----------------------------------------------------------------------------- JointLimits with scalars
def test_scalar_joint_limits_apply_to_every_joint():
    """The issue's case: JointLimits(velocity=0.8, acceleration=40.0) failed later ("limits are for 1
    joints")."""
    lim = JointLimits(velocity=0.8, acceleration=40.0)
    assert not lim.per_joint
    traj = time_parametrize(ROBOT, [[0.0] * 4, [0.3, 0.2, 0.1, 0.0]], limits=lim)
    np.testing.assert_array_equal(traj.limits.velocity, [0.8] * 4)
    np.testing.assert_array_equal(traj.limits.acceleration, [40.0] * 4)
    assert traj.limits.jerk is None
    # a scalar beside per-joint arrays is repeated to their length
    mixed = JointLimits(velocity=0.8, acceleration=[40.0, 30.0, 20.0, 10.0], jerk=500.0)
    np.testing.assert_array_equal(mixed.velocity, [0.8] * 4)
    np.testing.assert_array_equal(mixed.jerk, [500.0] * 4)
    assert mixed.per_joint
    np.testing.assert_array_equal(resolve_limits(4, mixed).acceleration, [40.0, 30.0, 20.0, 10.0])
    # per-joint limits for another robot, or of two lengths, are refused clearly
    with pytest.raises(ValueError, match="limits are for 4 joints, the path has 2"):
        resolve_limits(2, mixed)
    with pytest.raises(ValueError, match=r"acceleration limits must have one value or one per joint \(3\)"):
        JointLimits(velocity=[1.0, 1.0, 1.0], acceleration=[1.0, 2.0])
    with pytest.raises(ValueError, match="velocity limits must be > 0"):
        JointLimits(velocity=-1.0, acceleration=1.0)


# ----------------------------------------------------------------------------- plan and the CLI
def test_plan_refuses_a_configuration_outside_the_limits():
    from snakeik.motion.planning import plan

    narrow = _with_limits(ROBOT, -1.0, 1.0)
    with pytest.raises(ValueError, match=r"^goal joint 3 = 1\.5 rad is outside its limits \[-1, 1\] rad$"):
        plan(narrow, np.zeros(4), [0.2, 0.0, 1.5, 0.0])
    res = plan(narrow, np.zeros(4), [0.2, 0.0, 0.9, 0.0])
    assert res.success and res.trajectory is not None
    assert np.all(np.abs(res.trajectory.q) <= 1.0)


def test_cli_plan_start_outside_the_limits_is_one_line_exit_2(capsys):
    from snakeik.cli import main

    code = main(["plan", "paper_fig9", "--start", "0", "4", "0", "0", "--goal", "0.1", "0", "0", "0"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "start joint 2 = 4 rad is outside its limits" in err


def test_cli_path_timed_refuses_waypoints_outside_the_limits(monkeypatch, capsys, tmp_path):
    """`snakeik path --timed` times the via-point configurations: one outside the limits is refused."""
    import snakeik.cli.path as cli_path
    from snakeik.cli import main

    real = cli_path._follow

    def bent(args):
        r = real(args)
        q = np.array(r.result.q, dtype=float)
        q[3, 1] = 3.5  # beyond pi
        return dataclasses.replace(r, result=dataclasses.replace(r.result, q=q))

    monkeypatch.setattr(cli_path, "_follow", bent)
    out = tmp_path / "traj.csv"
    code = main(["path", "paper_fig9", "--timed", "--output", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "waypoints[3] joint 2 = 3.5 rad is outside its limits" in err
    assert not out.exists()


# ----------------------------------------------------------------------------- the viewer's player
def _write_csv(path: Path, t: np.ndarray, q: np.ndarray, qd: np.ndarray | None = None) -> Path:
    n = q.shape[1]
    cols = ["t"] + [f"q{i}" for i in range(1, n + 1)]
    rows = [t[:, None], q]
    if qd is not None:
        cols += [f"qd{i}" for i in range(1, n + 1)]
        rows.append(qd)
    data = np.hstack(rows)
    path.write_text(
        ",".join(cols) + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in data) + "\n"
    )
    return path


def test_viewer_refuses_a_trajectory_with_a_jump(tmp_path):
    """The issue's case: the viewer played a trajectory CSV with a 100 rad jump."""
    from snakeik.viewer.results import JUMP_FACTOR, load_input

    t = np.arange(0.0, 1.0, 1e-3)
    q = np.outer(t, [0.3, -0.2, 0.1, 0.4])
    ok = load_input(_write_csv(tmp_path / "ok.csv", t, q))
    assert ok.playback is not None and ok.playback.kind == "trajectory"
    # 100 rad: outside the limits as well
    big = q.copy()
    big[500:, 1] += 100.0
    with pytest.raises(
        ValueError, match=r"big\.csv: sample\[500\] joint 2 = 99\.9 rad is outside its limits"
    ):
        load_input(_write_csv(tmp_path / "big.csv", t, big))
    # a jump inside the limits: -3 to 3 rad in one millisecond
    jump = q.copy()
    jump[:500, 2], jump[500:, 2] = -3.0, 3.0
    with pytest.raises(ValueError) as info:
        load_input(_write_csv(tmp_path / "jump.csv", t, jump))
    msg = str(info.value)
    assert "\n" not in msg and "jump.csv: a jump the robot cannot make between samples 499 and 500" in msg
    assert "joint 3 moves 6 rad" in msg
    # the bound: JUMP_FACTOR x the rated speed x dt without qd columns ...
    rated = resolve_limits(4).velocity[0]
    edge = np.zeros_like(q)
    edge[:, 0] = np.arange(len(t)) * 0.99 * JUMP_FACTOR * rated * 1e-3
    edge = np.clip(edge, -math.pi, math.pi)
    load_input(_write_csv(tmp_path / "edge.csv", t, edge))
    over = np.zeros_like(q)
    over[:, 0] = np.clip(np.arange(len(t)) * 1.01 * JUMP_FACTOR * rated * 1e-3, -math.pi, math.pi)
    with pytest.raises(ValueError, match="a jump the robot cannot make"):
        load_input(_write_csv(tmp_path / "over.csv", t, over))
    # ... or the file's own stated velocities when faster (a trajectory timed with --vmax 5)
    assert JUMP_FACTOR * rated < 5.0
    fast = np.zeros_like(q)
    fast[:, 0] = np.clip(5.0 * t, -math.pi, math.pi)
    qd = np.zeros_like(q)
    qd[:, 0] = 5.0
    with pytest.raises(ValueError, match="a jump"):
        load_input(_write_csv(tmp_path / "fast_no_qd.csv", t, fast))
    assert load_input(_write_csv(tmp_path / "fast.csv", t, fast, qd)).playback is not None


def test_viewer_plays_what_time_parametrize_writes(tmp_path):
    from snakeik.viewer.results import load_input

    wp = np.array([[0.0] * 4, [1.0, -0.8, 0.6, 0.5], [-0.5, 0.9, -0.9, 0.2]])
    for name, lim in (("default", None), ("fast", JointLimits(3.0, 100.0))):
        traj = time_parametrize(ROBOT, wp, limits=lim, rate=200.0)
        traj.to_csv(tmp_path / f"{name}.csv")
        vi = load_input(tmp_path / f"{name}.csv")
        assert vi.playback is not None
        np.testing.assert_array_equal(vi.playback.t, traj.t)


def test_viewer_session_and_player_refuse_a_playback_outside_the_limits():
    from snakeik.viewer.results import Playback
    from snakeik.viewer.session import ViewerSession

    t = np.array([0.0, 1.0, 2.0])
    q = np.array([[0.0] * 4, [0.5, 0.0, 0.0, 0.0], [4.0, 0.0, 0.0, 0.0]])
    pb = Playback("path", t, q, np.zeros(3), "via-point path")
    with pytest.raises(
        ValueError, match=r"via-point path: sample\[2\] joint 1 = 4 rad is outside its limits"
    ):
        ViewerSession(ROBOT, playback=pb)
    s = ViewerSession(ROBOT)
    with pytest.raises(ValueError, match="outside its limits"):
        s.playback = pb  # what the app's play() does with a plan from code
    assert s.playback is None
    # a via-point path is not timed: a large step between via-points is a joint-space line, played as such
    wide = Playback(
        "path", t, np.array([[0.0] * 4, [3.0, 0.0, 0.0, 0.0], [-3.0, 0.0, 0.0, 0.0]]), np.zeros(3), "p"
    )
    s.playback = wide
    assert s.playback is wide


def test_viewer_refuses_bool_targets():
    """The issue's case: the viewer applied x = True as 1 mm (the code handle turned it into a float)."""
    from snakeik.viewer.validate import RefusedValue

    with snakeik.viewer.show(ROBOT) as h:
        for bad in ([True, 0.0, 0.0], (60.0, True, 10.0), np.array([True, False, True])):
            with pytest.raises(RefusedValue, match="must be a number, got bool"):
                h.set_target(bad)
        v = h.set_target([60.0, 20.0, 10.0])
        assert v.reached
        with pytest.raises(RefusedValue, match="got a bool"):
            h.session.set_q([True, 0.0, 0.0, 0.0])


def test_cli_follow_timed_refuses_states_outside_the_limits(monkeypatch, capsys, tmp_path):
    """`snakeik follow --timed` times the plan's states (joints and the stage) through the same check."""
    import snakeik.cli.follow as cli_follow
    from snakeik.cli import main

    real = cli_follow._follow

    def bent(args):
        r = real(args)
        q = np.array(r.plan.q, dtype=float)
        q[1, 0] = -4.0
        return dataclasses.replace(r, plan=dataclasses.replace(r.plan, q=q))

    monkeypatch.setattr(cli_follow, "_follow", bent)
    out = tmp_path / "f.csv"
    code = main(["follow", "lumen_demo", "--timed", "--output", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "waypoints[1] joint 1 = -4 rad is outside its limits" in err
    assert not out.exists()
