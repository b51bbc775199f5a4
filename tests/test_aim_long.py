"""Aiming lead modules of 2n >= 6 links (``cpp/src/aim_long.cpp``): 20,000 FK-made poses per module.

Every pose is verified by the independent numpy chain of ``tests/oracle_aim.py``.  The modules are redundant
for a position and a direction (2n joints, and the stage, for 5 constraints), so there is a family of
solutions: the tests check that each answer is one (within 1e-6 mm and 1e-6 rad), inside the limits, the
reported errors are the pose's own, and the batch equals its rows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import snakeik
from snakeik.ik.aim import solve_aim
from snakeik.ik.redundancy import min_clearance
from snakeik.ik.result import Status
from snakeik.safety.scene import load_scene
from tests.oracle_aim import check_verified, preset_with, random_poses, robot_tip_frames

MODULES = ("snake-3module", "snake-4module", "snake-6module")  # 6, 8 and 12 links


def _poses(robot, count, seed, stage=(0.0, 0.0), half=math.pi):
    return random_poses(robot, count, seed, half=half, stage=stage)


@pytest.mark.parametrize("name", MODULES)
def test_20000_poses_with_a_fixed_stage(name):
    robot = snakeik.preset(name)
    _q, _s, tip, axis = _poses(robot, 20_000, seed=1)
    res = solve_aim(robot, tip, axis, insertion=False, threads=2)
    check_verified(robot, res, tip, axis)
    assert res.success.all(), f"{np.count_nonzero(~res.success)} of 20,000 not reached"
    assert (res.insertion == 0.0).all() and res.q.shape == (20_000, robot.n)


@pytest.mark.parametrize("name", MODULES)
def test_20000_poses_with_the_stage_solved(name):
    robot = preset_with(name, insertion_limits=[-40.0, 40.0])
    _q, _s, tip, axis = _poses(robot, 20_000, seed=2, stage=(-40.0, 40.0))
    res = solve_aim(robot, tip, axis, insertion=True, threads=2)
    check_verified(robot, res, tip, axis)
    assert res.success.all(), f"{np.count_nonzero(~res.success)} of 20,000 not reached"
    assert (np.abs(res.insertion) <= 40.0).all()


def test_limits_are_respected_and_the_batch_equals_its_rows():
    robot = preset_with("snake-3module", limits=[[-1.5, 1.5]] * 6)
    _q, _s, tip, axis = _poses(robot, 600, seed=3, half=1.5)
    res = solve_aim(robot, tip, axis, threads=3)
    check_verified(robot, res, tip, axis)
    assert res.success.all() and (np.abs(res.q) <= 1.5).all()
    for i in range(0, 600, 61):
        row = solve_aim(robot, tip[i], axis[i])
        np.testing.assert_array_equal(row.q, res.q[i])
        assert int(row.status) == int(res.status[i])


def test_closest_stays_near_the_reference_and_other_criteria_converge():
    robot = snakeik.preset("snake-4module")
    q, _s, tip, axis = _poses(robot, 300, seed=4)
    near = solve_aim(robot, tip, axis, reference=q + 0.01)  # a reference next to the generating pose
    assert near.success.all()
    assert np.abs((near.q - q + np.pi) % (2 * np.pi) - np.pi).max() < 0.05
    organs = load_scene("paper_fig9").obstacles
    clear = solve_aim(robot, tip[:60], axis[:60], criterion="clearance", obstacles=organs, link_radius=3.0)
    check_verified(robot, clear, tip[:60], axis[:60])
    assert clear.success.all()
    for i in range(0, 60, 7):
        pose = robot.with_insertion(float(clear.insertion[i]))
        mine = min_clearance(pose, clear.q[i], organs.centers, organs.radii, 3.0)
        np.testing.assert_allclose(clear.clearance_mm[i], mine, atol=1e-9)
    lim = solve_aim(robot, tip[:60], axis[:60], criterion="limits")
    assert lim.success.all()


def test_targets_beyond_reach_are_flagged_with_their_errors():
    robot = snakeik.preset("snake-3module")
    reach = float(np.sum(robot.a))
    tip = np.array([[0.0, 0.0, reach + 5.0], [0.0, reach + 50.0, 0.0]])
    axis = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    res = solve_aim(robot, tip, axis)
    assert (res.status == Status.UNREACHABLE).all() and not res.success.any()
    assert (res.error_mm >= np.array([5.0, 50.0]) - 1e-9).all()
    check_verified(robot, res, tip, axis)


@pytest.mark.parametrize("name", MODULES)
def test_special_postures_are_reached(name):
    """Half the joints exactly at 0, +-pi/2 or pi (straight and folded sub-chains): all 5,000 reached."""
    robot = snakeik.preset(name)
    rng = np.random.default_rng(19)
    q = rng.uniform(-np.pi, np.pi, (5_000, robot.n))
    special = np.array([0.0, np.pi / 2, -np.pi / 2, np.pi])[rng.integers(0, 4, q.shape)]
    q = np.where(rng.random(q.shape) < 0.5, special, q)
    tip, axis = robot_tip_frames(robot, q, np.zeros(len(q)))
    res = solve_aim(robot, tip, axis, insertion=False, threads=2)
    check_verified(robot, res, tip, axis)
    assert res.success.all(), f"{np.count_nonzero(~res.success)} of 5,000 not reached"
