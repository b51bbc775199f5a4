"""Aiming checked by outside libraries: the exported URDF (yourdfpy, pinocchio) and MJCF (MuJoCo) put the tip
frame of an aim answer on the target with its x axis (the tool axis) along the direction.

The tip link / site ``tip`` of ``Robot.to_urdf`` / ``Robot.to_mjcf`` is DH frame n: the tool frame.  Poses
(joints and the insertion stage, m in the files) come from ``snakeik.ik.aim.solve_aim``; the targets from
FK of random configurations, so every one is reachable.
"""

from __future__ import annotations

import numpy as np
import pytest

import snakeik
from snakeik.ik.aim import solve_aim
from tests.oracle_aim import robot_tip_frames
from tests.test_interop_export import LOADERS

CASES = [
    (name, loader)
    for name in ("paper-4link", "snake-3module")
    for loader in ("yourdfpy", "pinocchio", "mujoco")
]


@pytest.mark.parametrize(("name", "loader"), CASES)
def test_the_tool_frame_of_an_aim_answer_in_another_library(name, loader):
    robot = snakeik.preset(name)
    rng = np.random.default_rng(7)
    q0 = rng.uniform(-np.pi, np.pi, (40, robot.n))
    s0 = rng.uniform(-50.0, 50.0, 40)
    tip, axis = robot_tip_frames(robot, q0, s0)
    res = solve_aim(robot, tip, axis, insertion=True)
    assert res.success.all()
    fmt, load = LOADERS[loader]
    text = robot.to_urdf() if fmt == "urdf" else robot.to_mjcf()
    _pts, frames = load(text, robot, res.q, res.insertion)
    np.testing.assert_allclose(frames[:, :3, 3] * 1000.0, tip, atol=1e-6)  # the files are in metres
    np.testing.assert_allclose(frames[:, :3, 0], axis, atol=1e-9)
