"""Teleoperation that keeps the tool aimed (``snakeik.motion.AimTeleop``, issue #25).

Checked from the commands alone, by FK of ``robot.with_insertion(stage)``: their finite differences stay
within the joint and stage limits; a smooth stream around a lesion is followed exactly (tip within 1e-6
mm of the target, tool axis within 1e-6 rad of the direction to the lesion) once settled; a fixed target with
a given direction is reached and held; a direction that cannot be met says so with its errors; a fixed
stage stays put; bad input is refused naming the argument.
"""

from __future__ import annotations

import numpy as np
import pytest

import snakeik
from snakeik.motion import AimTeleop, TeleopStatus
from snakeik.motion.timing import INSERTION_LIMITS

RATE = 1000.0
ROBOT = snakeik.preset("paper-4link").with_insertion(0.0)


def pose(robot, q, s):
    F = snakeik.fk_frames(robot.with_insertion(s), q)[-1]
    return F[:3, 3], F[:3, 0]


def angle(a, b) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)))


def check_limits(tele: AimTeleop, Q: np.ndarray, S: np.ndarray) -> None:
    dt = 1.0 / RATE
    v, a = tele.limits.velocity, tele.limits.acceleration
    dq = np.diff(Q, axis=0) / dt
    assert np.all(np.abs(dq) <= v * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(np.diff(dq, axis=0)) / dt <= a * (1 + 1e-9) + 1e-9)
    ds = np.diff(S) / dt
    assert np.all(np.abs(ds) <= INSERTION_LIMITS[0] * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(np.diff(ds)) / dt <= INSERTION_LIMITS[1] * (1 + 1e-9) + 1e-9)


def test_a_smooth_stream_around_a_lesion_is_followed_exactly():
    q0 = np.array([0.3, -0.4, 0.5, 0.6])
    tip, axis = pose(ROBOT, q0, 0.0)
    lesion = tip + 30.0 * axis
    tele = AimTeleop(ROBOT, rate=RATE, q0=q0, lesion=lesion)
    Q, S = [tele.q], [tele.insertion]
    t = np.arange(4000) / RATE
    targets = tip + 5.0 * np.stack([np.cos(0.6 * t) - 1.0, np.sin(0.6 * t), 0.0 * t], axis=1)
    worst_mm = worst_rad = 0.0
    goals = []
    for k, p in enumerate(targets):
        Q.append(tele.step(p))
        S.append(tele.insertion)
        goals.append(list(tele._goal))
        assert tele.reachable
        if k >= 2000:  # settled
            got_tip, got_axis = pose(ROBOT, Q[-1], S[-1])
            worst_mm = max(worst_mm, float(np.linalg.norm(got_tip - p)))
            worst_rad = max(worst_rad, angle(got_axis, lesion - p))
    # the stream asks for less than the limits allow (else the command lags, as it must)
    speed = np.abs(np.diff(np.array(goals), axis=0)).max(axis=0) * RATE
    assert np.all(speed < 0.9 * np.r_[tele.limits.velocity, INSERTION_LIMITS[0]])
    assert worst_mm < 1e-6 and worst_rad < 1e-6
    assert tele.status == TeleopStatus.TRACKING and tele.ticks == len(targets)
    check_limits(tele, np.array(Q), np.array(S))


def test_a_fixed_target_and_direction_are_reached_and_held():
    q_goal, s_goal = np.array([-0.5, 0.7, 0.2, -0.4]), 6.0
    tip, axis = pose(ROBOT, q_goal, s_goal)
    tele = AimTeleop(ROBOT, rate=RATE)
    Q, S = [tele.q], [tele.insertion]
    for _ in range(6000):
        Q.append(tele.step(tip, axis))
        S.append(tele.insertion)
    got_tip, got_axis = pose(ROBOT, Q[-1], S[-1])
    assert np.linalg.norm(got_tip - tip) < 1e-6 and angle(got_axis, axis) < 1e-6
    assert tele.status == TeleopStatus.TRACKING and np.all(tele.qd == 0.0) and tele.insertion_d == 0.0
    check_limits(tele, np.array(Q), np.array(S))


def test_an_unreachable_aim_says_so_and_a_fixed_stage_stays():
    tele = AimTeleop(ROBOT, rate=RATE, insertion=False)
    tip, axis = pose(ROBOT, np.array([0.2, 0.3, -0.2, 0.4]), 0.0)
    for _ in range(50):
        tele.step(tip + np.array([0.0, 0.0, 5.0]), axis)  # off the pose the fixed stage allows
    assert tele.status == TeleopStatus.UNREACHABLE and not tele.reachable
    assert tele.error_mm > 0.0 or tele.error_rad > 0.0
    assert tele.insertion == 0.0
    far = AimTeleop(ROBOT, rate=RATE, insertion=False)
    far.step([5000.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    assert far.status == TeleopStatus.UNREACHABLE and far.error_mm > 4000.0


def test_an_8_link_module_keeps_aim_too():
    robot = snakeik.preset("snake-4module").with_insertion(0.0)
    q0 = np.full(robot.n, 0.2)
    tip, axis = pose(robot, q0, 0.0)
    tele = AimTeleop(robot, rate=RATE, q0=q0, lesion=tip + 25.0 * axis)
    for k in range(300):
        q = tele.step(tip + np.array([0.0, 0.002 * k, 0.0]))
    assert tele.reachable
    got_tip, _ = pose(robot, q, tele.insertion)
    assert np.linalg.norm(got_tip - (tip + np.array([0.0, 0.002 * 299, 0.0]))) < 1e-3  # a slow drift


@pytest.mark.parametrize(
    "kwargs, step, match",
    [
        ({}, ([100.0, 0.0, 0.0],), "direction is needed"),
        ({}, ([100.0, 0.0, 0.0], [0.0, 0.0, 0.0]), "zero vector"),
        ({"lesion": [100.0, 0.0, 0.0]}, ([100.0, 0.0, 0.0],), "at the lesion"),
        ({}, ([100.0, 0.0], [1.0, 0.0, 0.0]), "target must have shape"),
        ({}, ([100.0, 0.0, float("nan")], [1.0, 0.0, 0.0]), "target"),
        ({"lesion": [1.0, 2.0]}, None, "lesion must have shape"),
        ({"insertion": 1}, None, "insertion must be True or False"),
        ({"rate": 0.0}, None, "rate"),
    ],
)
def test_bad_input_names_the_argument(kwargs, step, match):
    with pytest.raises(ValueError, match=match):
        tele = AimTeleop(ROBOT, **kwargs)
        tele.step(*step)


def test_robots_the_aim_solver_does_not_take_are_refused():
    with pytest.raises(ValueError, match=r"(?i)aim|4-link|links"):
        AimTeleop(snakeik.preset("paper-2link"))


def test_cli_teleop_with_a_lesion(tmp_path, capsys):
    """``snakeik teleop --lesion``: the commands, stage included, settle on the aimed pose (checked by FK of
    the last row); the error columns are the commanded pose's own; ``--scene`` is refused with it."""
    import csv

    from snakeik.cli import main

    robot = snakeik.preset("paper-4link")
    q_goal, s_goal = np.array([0.3, -0.5, 0.7, 0.2]), 3.0
    tip, axis = pose(robot, q_goal, s_goal)
    lesion = tip + 30.0 * axis
    src = tmp_path / "targets.csv"
    src.write_text("x,y,z\n" + "\n".join([",".join(map(repr, tip.tolist()))] * 3000) + "\n")
    out = tmp_path / "commands.csv"
    argv = ["teleop", "--input", str(src), "--output", str(out), "--lesion", *map(repr, lesion.tolist())]
    assert main(argv) == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 3000 and list(rows[0])[-6:] == [
        "insertion", "status", "error_mm", "error_rad", "goal_error_mm", "goal_error_rad",
    ]  # fmt: skip
    last = rows[-1]
    q = np.array([float(last[f"q{i + 1}"]) for i in range(4)])
    got_tip, got_axis = pose(robot, q, float(last["insertion"]))
    assert np.linalg.norm(got_tip - tip) < 1e-6 and angle(got_axis, lesion - tip) < 1e-6
    assert last["status"] == "TRACKING" and float(last["error_mm"]) < 1e-6 and float(last["error_rad"]) < 1e-6
    assert main([*argv, "--scene", "paper_fig9"]) == 2
    assert "--lesion" in capsys.readouterr().err
