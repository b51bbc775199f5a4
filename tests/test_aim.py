"""Aiming (``snakeik.ik.aim``, ``cpp/src/aim.cpp``): tip position + tool axis, the insertion stage as a joint.

Checked against values from outside the solver: every pose is verified by the DH chain of
``tests/oracle_aim.py`` (its own numpy formulation, with the stage); the number of solutions is compared
with an independent multi-start Levenberg-Marquardt scan (no wrist point, no branches); unreachable
targets against a bound derived by hand (the tip is never farther than the module's reach from the
stage's line).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import snakeik
from snakeik.ik.aim import AIM_TOL_RAD, AimResult, aim_solutions, solve_aim
from snakeik.ik.result import Status
from snakeik.model.tolerances import EXACT_TOL_MM
from tests.oracle_aim import check_verified, preset_with, random_poses, robot_tip_frames, scan

ROBOTS = ("paper-4link", "table1-2module")


def _poses(robot, count, seed, half=math.pi, s_range=(-60.0, 60.0)):
    return random_poses(robot, count, seed, half=half, stage=s_range)


@pytest.mark.parametrize("name", ROBOTS)
def test_round_trips_20000_poses(name):
    """20,000 poses made as FK of random configurations and stage positions: 100 % reached."""
    robot = snakeik.preset(name)
    _q, _s, tip, axis = _poses(robot, 20_000, seed=1)
    res = solve_aim(robot, tip, axis, threads=2)
    assert isinstance(res, AimResult) and res.shape == (20_000,)
    err, ang = check_verified(robot, res, tip, axis)
    assert res.success.all(), f"{np.count_nonzero(~res.success)} of 20,000 not reached"
    assert err.max() <= EXACT_TOL_MM and ang.max() <= AIM_TOL_RAD
    assert (res.status == Status.REACHED).all() and (res.solutions >= 1).all()


@pytest.mark.parametrize("name", ROBOTS)
def test_the_pose_a_target_was_made_from_is_among_the_solutions(name):
    robot = snakeik.preset(name)
    q, s, tip, axis = _poses(robot, 400, seed=2)
    for i in range(len(q)):
        sols = aim_solutions(robot, tip[i], axis[i])
        t, x = robot_tip_frames(robot, sols[:, :4], sols[:, 4])
        assert np.abs(t - tip[i]).max() <= 1e-6 and np.abs(x - axis[i]).max() <= 1e-6
        dq = np.abs((sols[:, :4] - q[i] + np.pi) % (2 * np.pi) - np.pi).max(axis=1)
        assert np.min(np.maximum(dq, np.abs(sols[:, 4] - s[i]) / 128.0)) < 1e-7


@pytest.mark.parametrize("name", ROBOTS)
def test_solution_count_equals_an_independent_scan(name):
    """All solutions: the count equals what multi-start LM (3,000 seeds, its own DH chain) finds."""
    robot = snakeik.preset(name)
    _q, _s, tip, axis = _poses(robot, 6, seed=3)
    for i in range(len(tip)):
        sols = aim_solutions(robot, tip[i], axis[i])
        found = scan(robot, tip[i], axis[i], seeds=3000, rng=np.random.default_rng(i))
        assert len(sols) == len(found), (i, len(sols), len(found))
        for v in found:  # every pose the scan finds is one of the solver's
            dq = np.abs((sols[:, :4] - v[:4] + np.pi) % (2 * np.pi) - np.pi).max(axis=1)
            assert np.min(np.maximum(dq, np.abs(sols[:, 4] - v[4]) / 128.0)) < 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_solution_count_equals_an_independent_scan_full(name):
    robot = snakeik.preset(name)
    _q, _s, tip, axis = _poses(robot, 60, seed=4)
    for i in range(len(tip)):
        sols = aim_solutions(robot, tip[i], axis[i])
        found = scan(robot, tip[i], axis[i], seeds=4000, rng=np.random.default_rng(100 + i))
        assert len(sols) == len(found), (i, len(sols), len(found))


def test_beyond_reach_is_unreachable_with_its_errors():
    """hypot(y, z) of every tip is at most the reach (sum of a) from the stage's line: farther targets
    are flagged, with an error no smaller than that gap, and the errors are the pose's own."""
    robot = snakeik.preset("paper-4link")
    reach = float(np.sum(robot.a))
    extra = np.array([0.5, 5.0, 50.0, 500.0])
    tip = np.c_[np.zeros(4), np.zeros(4), reach + extra]
    axis = np.tile([0.0, 0.0, 1.0], (4, 1))
    res = solve_aim(robot, tip, axis)
    assert (res.status == Status.UNREACHABLE).all() and not res.success.any()
    assert (res.error_mm >= extra - 1e-9).all()
    assert (res.solutions == 0).all()
    check_verified(robot, res, tip, axis)


def test_a_fixed_stage_cannot_aim_arbitrary_directions():
    """Insertion limits [0, 0]: four joints for five constraints; generic targets are unreachable,
    flagged with the errors of the returned pose; the poses they were made from (stage 0) are reached."""
    robot = preset_with("paper-4link", insertion_limits=[0.0, 0.0])
    _q, _s, tip, axis = _poses(robot, 50, seed=5, s_range=(0.0, 0.0))
    res = solve_aim(robot, tip, axis)
    assert res.success.all() and (res.insertion == 0).all()
    rng = np.random.default_rng(6)
    tilt = axis + 0.3 * rng.normal(size=axis.shape)
    res = solve_aim(robot, tip, tilt)
    err, ang = check_verified(robot, res, tip, tilt)
    assert not res.success.any() and (res.status == Status.UNREACHABLE).all()
    assert (ang > AIM_TOL_RAD).all() or (err > EXACT_TOL_MM).all()


def test_joint_and_insertion_limits_are_respected():
    robot = preset_with("paper-4link", limits=[[-1.0, 1.0]] * 4, insertion_limits=[-30, 30])
    _q, _s, tip, axis = _poses(robot, 2000, seed=7, half=1.0, s_range=(-30.0, 30.0))
    res = solve_aim(robot, tip, axis)
    check_verified(robot, res, tip, axis)
    assert res.success.all()
    assert (np.abs(res.q) <= 1.0).all() and (np.abs(res.insertion) <= 30.0).all()
    # targets made outside the limits: answers stay inside them, reached only where a solution lies inside
    _q, _s, tip, axis = _poses(robot, 300, seed=8, s_range=(-90.0, 90.0))
    res = solve_aim(robot, tip, axis)
    check_verified(robot, res, tip, axis)
    assert (np.abs(res.q) <= 1.0 + 1e-12).all() and (np.abs(res.insertion) <= 30.0).all()
    for i in np.flatnonzero(~res.success)[:40]:
        sols = aim_solutions(robot, tip[i], axis[i])
        inside = (np.abs(sols[:, :4]) <= 1.0).all(axis=1)
        assert not inside.any()


@pytest.mark.parametrize("criterion", ["closest", "limits"])
def test_the_choice_is_the_best_solution_by_the_criterion(criterion):
    robot = preset_with("paper-4link", limits=[[-2.0, 2.5]] * 4)
    _q, _s, tip, axis = _poses(robot, 200, seed=9, half=2.0)
    ref = np.array([0.2, -0.1, 0.4, 0.3])
    res = solve_aim(robot, tip, axis, criterion=criterion, reference=ref, reference_insertion=10.0)
    assert res.success.all()
    scale = float(np.sum(robot.a))
    mid, half = 0.25, 2.25
    for i in range(len(tip)):
        sols = aim_solutions(robot, tip[i], axis[i])
        sols = sols[((sols[:, :4] >= -2.0) & (sols[:, :4] <= 2.5)).all(axis=1)]
        dist = np.sum(((sols[:, :4] - ref + np.pi) % (2 * np.pi) - np.pi) ** 2, axis=1)
        dist = dist + ((sols[:, 4] - 10.0) / scale) ** 2
        cost = dist if criterion == "closest" else np.sum(((sols[:, :4] - mid) / half) ** 2, axis=1)
        best = sols[np.argmin(cost)]
        assert res.solutions[i] == len(sols)
        np.testing.assert_allclose(res.q[i], best[:4], atol=1e-7)
        np.testing.assert_allclose(res.insertion[i], best[4], atol=1e-6)


def test_batch_equals_loop_and_threads():
    robot = snakeik.preset("paper-4link")
    _q, _s, tip, axis = _poses(robot, 3000, seed=10)
    one = solve_aim(robot, tip, axis, threads=1)
    many = solve_aim(robot, tip, axis, threads=3)
    np.testing.assert_array_equal(one.q, many.q)
    np.testing.assert_array_equal(one.insertion, many.insertion)
    for i in range(0, 3000, 157):
        row = solve_aim(robot, tip[i], axis[i])
        assert row.shape == ()
        np.testing.assert_array_equal(row.q, one.q[i])
        np.testing.assert_array_equal(row.insertion, one.insertion[i])
        assert int(row.solutions) == int(one.solutions[i])
    grid = solve_aim(robot, tip[:12].reshape(3, 4, 3), axis[:12].reshape(3, 4, 3))
    assert grid.q.shape == (3, 4, 4) and grid.insertion.shape == (3, 4)
    np.testing.assert_array_equal(grid.q.reshape(12, 4), one.q[:12])


def test_solve_routes_direction_and_honours_the_base_pose():
    c, s = math.cos(0.4), math.sin(0.4)
    base = np.array([[c, -s, 0, 100.0], [s, c, 0, -20.0], [0, 0, 1, 35.0], [0, 0, 0, 1]])
    robot = snakeik.preset("paper-4link").with_base(base).with_insertion(7.0)
    _q, _s, tip, axis = _poses(robot, 500, seed=11)
    res = snakeik.solve(robot, tip, direction=axis, insertion=True)
    assert isinstance(res, AimResult) and res.success.all()
    check_verified(robot, res, tip, axis)
    # the pose is robot.with_insertion(s) at q: the public fk agrees
    for i in range(0, 500, 50):
        frames = np.asarray(snakeik.fk_frames(robot.with_insertion(float(res.insertion[i])), res.q[i]))
        np.testing.assert_allclose(frames[-1][:3, 3], tip[i], atol=1e-9)
        np.testing.assert_allclose(frames[-1][:3, 0], axis[i], atol=1e-12)
        np.testing.assert_allclose(res.tip[i], tip[i], atol=1e-9)
        np.testing.assert_allclose(res.axis[i], axis[i], atol=1e-12)


def test_typed_twists_are_polished_on_the_robot_itself():
    robot = snakeik.Robot(a=[11, 53.12, 11, 53.12], alpha=[-1.5708, 1.5708, -1.5708, 1.5708])
    _q, _s, tip, axis = _poses(robot, 500, seed=12)
    res = solve_aim(robot, tip, axis)
    err, ang = check_verified(robot, res, tip, axis)
    assert res.success.all() and err.max() <= 1e-9 and ang.max() <= 1e-9


def test_directions_are_normalised_and_broadcast():
    robot = snakeik.preset("paper-4link")
    _q, _s, tip, axis = _poses(robot, 20, seed=13)
    a = solve_aim(robot, tip, axis)
    b = solve_aim(robot, tip, 3.0 * axis)
    np.testing.assert_allclose(a.q, b.q, atol=1e-9)
    one = solve_aim(robot, tip, [1.0, 0.0, 0.0])
    assert one.shape == (20,)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda r, p: solve_aim(r, p, [0.0, 0.0, 0.0]), "direction must be a nonzero"),
        (lambda r, p: solve_aim(r, p, [[1.0, 0, 0]] * 2), "direction must have shape"),
        (lambda r, p: solve_aim(r, p, [1.0, 0, np.nan]), "direction"),
        (lambda r, p: solve_aim(r, p, [1.0, 0, 0], criterion="bending"), "criterion must be one of"),
        (lambda r, p: solve_aim(r, p, [1.0, 0, 0], samples=2), "samples"),
        (lambda r, p: solve_aim(r, p, [1.0, 0, 0], tol_rad=0.0), "tol_rad must be a positive"),
        (lambda r, p: solve_aim(r, p, [1.0, 0, 0], reference=[0.0] * 3), "reference"),
        (lambda r, p: solve_aim(r, p, [1.0, 0, 0], insertion="yes"), "insertion must be True or False"),
        (lambda r, p: snakeik.solve(r, p, method="dls", direction=[1.0, 0, 0]), "method 'exact' only"),
        (lambda r, p: aim_solutions(snakeik.preset("snake-3module"), p[0], [1.0, 0, 0]), "has 6 links"),
        (lambda r, p: solve_aim(snakeik.preset("paper-2link"), p, [1.0, 0, 0]), "needs 4 or more links"),
    ],
)
def test_bad_input_raises_one_line_naming_the_argument(call, match):
    robot = snakeik.preset("paper-4link")
    p = np.array([[60.0, 10.0, 20.0], [70.0, 0.0, 5.0], [50.0, 5.0, 5.0]])
    with pytest.raises(ValueError, match=match) as info:
        call(robot, p)
    assert "\n" not in str(info.value)


def test_unknown_option_with_direction_is_a_type_error():
    robot = snakeik.preset("paper-4link")
    with pytest.raises(TypeError, match="not offered with direction="):
        snakeik.solve(robot, [60.0, 0, 0], direction=[1.0, 0, 0], insertion=True, q0=[0.0] * 4)


def test_clearance_is_the_best_solution_and_measured_independently():
    """Criterion "clearance" (the Fig. 9 organs): the pose's clearance equals redundancy.min_clearance (numpy)
    of the robot at its stage, and no solution inside the limits has more."""
    from snakeik.ik.redundancy import min_clearance
    from snakeik.safety.scene import load_scene

    robot = snakeik.preset("paper-4link")
    organs = load_scene("paper_fig9").obstacles
    _q, _s, tip, axis = _poses(robot, 60, seed=14)
    res = solve_aim(robot, tip, axis, criterion="clearance", obstacles=organs, link_radius=3.0)
    assert res.success.all()
    plain = solve_aim(robot, tip, axis, obstacles=organs, link_radius=3.0)
    for i in range(len(tip)):
        mine = min_clearance(
            robot.with_insertion(float(res.insertion[i])), res.q[i], organs.centers, organs.radii, 3.0
        )
        np.testing.assert_allclose(res.clearance_mm[i], mine, atol=1e-9)
        sols = aim_solutions(robot, tip[i], axis[i])
        best = max(
            float(min_clearance(robot.with_insertion(float(v[4])), v[:4], organs.centers, organs.radii, 3.0))
            for v in sols
        )
        assert res.clearance_mm[i] == pytest.approx(best, abs=1e-6)
        assert plain.clearance_mm[i] <= res.clearance_mm[i] + 1e-9
    none = solve_aim(robot, tip[:3], axis[:3])
    assert np.isinf(none.clearance_mm).all()
    with pytest.raises(ValueError, match="needs obstacles"):
        solve_aim(robot, tip[:3], axis[:3], criterion="clearance")


def test_four_links_without_the_stage():
    """insertion=False: the stage stays at robot.insertion; poses made there are reached, tilted ones not."""
    robot = snakeik.preset("paper-4link").with_insertion(12.5)
    _q, _s, tip, axis = _poses(robot, 200, seed=15, s_range=(12.5, 12.5))
    res = snakeik.solve(robot, tip, direction=axis)  # insertion=False is the default of snakeik.solve
    assert res.success.all() and (res.insertion == 12.5).all()
    check_verified(robot, res, tip, axis)
    tilted = axis + 0.2 * np.random.default_rng(16).normal(size=axis.shape)
    res = snakeik.solve(robot, tip, direction=tilted, insertion=False)
    assert not res.success.any() and (res.insertion == 12.5).all()
    check_verified(robot, res, tip, tilted)


def test_cli_aims_a_csv_of_poses(tmp_path, capsys):
    from snakeik.cli import main

    robot = snakeik.preset("paper-4link")
    _q, _s, tip, axis = _poses(robot, 6, seed=17)
    poses = tmp_path / "poses.csv"
    poses.write_text(
        "x,y,z,dx,dy,dz\n"
        + "".join(",".join(repr(float(v)) for v in (*t, *a)) + "\n" for t, a in zip(tip, axis, strict=True))
    )
    out = tmp_path / "out.csv"
    assert main(["ik", "--input", str(poses), "--aim", "--insertion", "--output", str(out)]) == 0
    assert "6/6 poses reached" in capsys.readouterr().out
    rows = out.read_text().splitlines()
    assert rows[0] == "q1,q2,q3,q4,insertion_mm,error_mm,error_rad,success,status" and len(rows) == 7
    vals = np.array([[float(v) for v in r.split(",")[:5]] for r in rows[1:]])
    t2, a2 = robot_tip_frames(robot, vals[:, :4], vals[:, 4])
    assert np.abs(t2 - tip).max() <= 1e-6 and np.abs(a2 - axis).max() <= 1e-6
    assert main(["ik", "--input", str(poses), "--aim", "--insertion", "--json"]) == 0
    import json

    doc = json.loads(capsys.readouterr().out)
    assert doc["reached"] == 6 and len(doc["results"]) == 6 and doc["results"][0]["status"] == "REACHED"
    # a fixed stage cannot aim these: exit 1, every row flagged
    assert main(["ik", "--input", str(poses), "--aim", "--output", str(out)]) == 1
    capsys.readouterr()
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,z\n1,2,3\n")
    assert main(["ik", "--input", str(bad), "--aim"]) == 2
    assert "dx, dy, dz" in capsys.readouterr().err


@pytest.mark.parametrize("name", ROBOTS)
def test_special_postures_are_reached(name):
    """Near-singular poses: half the joints exactly at 0, +-pi/2 or pi (links 2-3 stretched straight up puts
    the wrist at the top of its reach, an isolated stage value; theta4 = pi folds the tool back: a double
    root of eq. A4); 20,000 such poses, all reached."""
    robot = snakeik.preset(name)
    rng = np.random.default_rng(18)
    q = rng.uniform(-np.pi, np.pi, (20_000, 4))
    special = np.array([0.0, np.pi / 2, -np.pi / 2, np.pi])[rng.integers(0, 4, q.shape)]
    q = np.where(rng.random(q.shape) < 0.5, special, q)
    s = rng.uniform(-50.0, 50.0, len(q))
    tip, axis = robot_tip_frames(robot, q, s)
    res = solve_aim(robot, tip, axis)
    check_verified(robot, res, tip, axis)
    assert res.success.all(), f"{np.count_nonzero(~res.success)} of 20,000 not reached"
