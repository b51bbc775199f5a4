"""Keeping aim along a path (``snakeik.motion.aim_path``): continuity, a lesion in aim, timed trajectories.

The via-points come from outside the solver: FK of a smooth joint/stage path (by the numpy chain of
``tests/oracle_aim.py``), and a cone of directions around a lesion; every pose is verified by that chain.
"""

from __future__ import annotations

import numpy as np
import pytest

import snakeik
from snakeik.ik.approach import approach_map
from snakeik.motion.aim_path import aim_path
from snakeik.motion.timing import time_parametrize
from tests.oracle_aim import robot_tip_frames

ROBOT = snakeik.preset("paper-4link")
LESION = np.array([40.0, 30.0, 40.0])


def test_a_smooth_path_is_followed_on_its_own_branch():
    t = np.linspace(0.0, 1.0, 80)
    q = np.c_[0.3 + 0.4 * t, -0.5 + 0.3 * np.sin(3 * t), 0.7 - 0.5 * t, 0.2 + 0.6 * t]
    s = 10.0 + 25.0 * t
    tip, axis = robot_tip_frames(ROBOT, q, s)
    path = aim_path(ROBOT, tip, axis, reference=q[0], reference_insertion=s[0])
    assert path.success.all() and path.jumps.size == 0
    np.testing.assert_allclose(path.q, q, atol=1e-7)  # the generating branch, kept all along
    np.testing.assert_allclose(path.insertion, s, atol=1e-6)
    t2, a2 = robot_tip_frames(ROBOT, path.q, path.insertion)
    assert np.abs(t2 - tip).max() <= 1e-6 and np.abs(a2 - axis).max() <= 1e-6
    assert path.step_rad.max() < 0.05


def _cone(count=60, half_angle=0.15):
    amap = approach_map(ROBOT, LESION, 20.0, None, count=2000)
    v0 = amap.directions[int(np.argmax(np.where(amap.reached, amap.joint_margin_rad, -1.0)))]
    a = np.cross(v0, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    b = np.cross(v0, a)
    t = np.linspace(0.0, 2 * np.pi, count)
    v = np.cos(half_angle) * v0 + np.sin(half_angle) * (np.cos(t)[:, None] * a + np.sin(t)[:, None] * b)
    return LESION - 20.0 * v, v


def test_keeping_a_lesion_in_aim_and_timing_it():
    tips, v = _cone()
    path = aim_path(ROBOT, tips, lesion=LESION)
    assert path.success.all() and path.jumps.size == 0
    np.testing.assert_allclose(path.directions, v, atol=1e-12)
    t2, a2 = robot_tip_frames(ROBOT, path.q, path.insertion)
    assert np.abs(t2 - tips).max() <= 1e-6 and np.abs(a2 - v).max() <= 1e-6
    traj = time_parametrize(ROBOT, path.q, insertion=path.insertion)
    assert traj.duration > 0 and traj.q.shape[0] == traj.insertion.shape[0]
    # exact at the via-points, joint-space interpolation in between: the aim error along the samples is small
    err = path.aim_errors(ROBOT, traj.q, traj.insertion, np.tile(LESION, (traj.q.shape[0], 1)))
    assert err.max() < 2e-3
    np.testing.assert_allclose(err[[0, -1]], 0.0, atol=1e-9)


def test_a_jump_is_reported_where_the_branch_cannot_continue():
    tip, axis = robot_tip_frames(ROBOT, np.array([[0.3, -0.5, 0.7, 0.2], [2.5, 1.0, -2.0, 1.5]]), [0.0, 50.0])
    path = aim_path(ROBOT, tip, axis, max_step_rad=0.5)
    assert path.success.all() and path.jumps.tolist() == [0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({}, "either directions"),
        ({"directions": [1.0, 0, 0], "lesion": LESION}, "either directions"),
        ({"lesion": [60.0, 0.0, 0.0]}, "coincides"),
        ({"lesion": [1.0, 2.0]}, "lesion"),
        ({"directions": [1.0, 0, 0], "max_step_rad": 0.0}, "max_step_rad"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        aim_path(ROBOT, [[60.0, 0.0, 0.0], [61.0, 0.0, 0.0]], **kwargs)


def test_cli_path_with_a_lesion(capsys):
    """``snakeik path SCENE --lesion X Y Z``: every via-point aimed (checked by FK), its clearance reported,
    exit 1 where a pose collides; --method paper refused."""
    import json

    from snakeik.cli import main
    from snakeik.safety.collision import check_collisions
    from snakeik.safety.scene import load_scene

    lesion = np.array([60.0, 25.0, 80.0])
    code = main(["path", "paper_fig9", "--lesion", *map(str, lesion), "--json"])
    doc = json.loads(capsys.readouterr().out)
    scene = load_scene("paper_fig9")
    robot = scene.make_robot()
    rows = doc["via_points"]
    assert len(rows) == len(scene.path.via_points())
    collides = False
    for row in rows:
        q, s = np.array(row["q_rad"]), row["insertion_mm"]
        F = snakeik.fk_frames(robot.with_insertion(s), q)[-1]
        target = np.array(row["target_mm"])
        d = (lesion - target) / np.linalg.norm(lesion - target)
        assert row["success"] and np.linalg.norm(F[:3, 3] - target) < 1e-6
        assert np.arccos(min(1.0, float(F[:3, 0] @ d))) < 1e-6
        rep = check_collisions(robot.with_insertion(s), q, scene.obstacles, link_radius=scene.link_radius)
        assert row["min_clearance_mm"] == pytest.approx(float(rep.min_clearance_mm), abs=1e-9)
        collides = collides or row["min_clearance_mm"] < 0.0
    assert code == (1 if collides else 0)
    assert main(["path", "paper_fig9", "--lesion", "60", "25", "80", "--method", "paper"]) == 2
    assert "--method paper" in capsys.readouterr().err


def test_an_8_link_module_keeps_a_lesion_in_aim():
    robot = snakeik.preset("snake-4module")
    q0 = np.full(robot.n, 0.2)
    F = snakeik.fk_frames(robot, q0)[-1]
    lesion = F[:3, 3] + 30.0 * F[:3, 0]
    targets = F[:3, 3] + np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 2.0, 0.5]])
    path = aim_path(robot, targets, lesion=lesion, reference=q0)
    assert path.q.shape == (3, robot.n) and path.success.all() and path.jumps.size == 0
    for k in range(3):
        G = snakeik.fk_frames(robot.with_insertion(path.insertion[k]), path.q[k])[-1]
        assert np.linalg.norm(G[:3, 3] - targets[k]) < 1e-6
        d = (lesion - targets[k]) / np.linalg.norm(lesion - targets[k])
        assert np.arccos(min(1.0, float(G[:3, 0] @ d))) < 1e-6


def test_cli_path_with_a_lesion_by_clearance(capsys):
    """``--aim-criterion clearance``: each via-point's pose is the aim solution farthest from the organs
    (checked against every solution of ``aim_solutions``), still aimed (FK)."""
    import json

    from snakeik.cli import main
    from snakeik.ik.aim import aim_solutions
    from snakeik.safety.collision import check_collisions
    from snakeik.safety.scene import load_scene

    lesion = np.array([60.0, 25.0, 80.0])
    main(["path", "paper_fig9", "--lesion", *map(str, lesion), "--aim-criterion", "clearance", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["criterion"] == "clearance"
    scene = load_scene("paper_fig9")
    robot = scene.make_robot()
    rho = scene.link_radius
    for row in doc["via_points"][:4]:
        target = np.array(row["target_mm"])
        d = (lesion - target) / np.linalg.norm(lesion - target)
        sols = aim_solutions(robot, target, d)
        best = max(
            float(
                check_collisions(
                    robot.with_insertion(s), q, scene.obstacles, link_radius=rho
                ).min_clearance_mm
            )
            for *q, s in sols
        )
        assert row["success"] and row["min_clearance_mm"] == pytest.approx(best, abs=1e-6)
    with pytest.raises(SystemExit) as exc:  # argparse refuses a criterion it does not know
        main(["path", "paper_fig9", "--lesion", "60", "25", "80", "--aim-criterion", "bogus"])
    assert exc.value.code == 2
