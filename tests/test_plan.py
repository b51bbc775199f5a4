"""Collision-free planning (issue #15): both planners, tip goals by self-motion, the CLI.

Paths are re-checked here with ``snakeik.safety.collision.check_collisions`` on densely
sampled edges (independent of the planners' batched certification), and the timed
trajectories with :func:`test_timing.check_trajectory`.
"""

from __future__ import annotations

import csv
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_timing import check_trajectory

import snakeik
from snakeik.motion.planning import PLANNERS, Tip, plan
from snakeik.motion.queries import fig9_query, random_query
from snakeik.safety.collision import check_collisions

ROBOT = snakeik.preset("paper-4link")
REACH = np.cumsum(np.hypot(ROBOT.a, ROBOT.d)[::-1])[::-1]


def dense_path_clearance(robot, path, obstacles, link_radius, spacing_mm=0.05):
    """Smallest capsule clearance over edge samples no more than ``spacing_mm`` of point motion apart."""
    worst = math.inf
    for a, b in itertools.pairwise(path):
        k = max(2, math.ceil(float(np.abs(b - a) @ REACH) / spacing_mm) + 1)
        s = np.linspace(0.0, 1.0, k)[:, None]
        rep = check_collisions(robot, a + s * (b - a), obstacles, link_radius=link_radius)
        worst = min(worst, float(rep.min_clearance_mm.min()))
    return worst


@pytest.fixture(scope="module")
def queries():
    rng = np.random.default_rng(7)
    return [random_query(ROBOT, rng, blocker=1.0) for _ in range(3)]


@pytest.mark.parametrize("planner", PLANNERS)
def test_planners_find_certified_paths(queries, planner):
    for i, qy in enumerate(queries[: 3 if planner == "snakeik" else 2]):
        res = plan(
            ROBOT, qy.start, qy.goal, qy.obstacles, link_radius=qy.link_radius, planner=planner, seed=i
        )
        assert res.success, res.message
        np.testing.assert_array_equal(res.path[0], qy.start)
        np.testing.assert_array_equal(res.path[-1], qy.goal)
        clr = dense_path_clearance(ROBOT, res.path, qy.obstacles, qy.link_radius)
        # the path keeps clearance_mm + tol_mm (0 + 0.25 mm) everywhere
        assert clr >= 0.25 - 1e-9, clr
        raw_len = float(np.linalg.norm(np.diff(res.raw_path, axis=0), axis=1).sum())
        assert res.path_length_rad <= raw_len + 1e-9  # shortcutting never lengthens
        traj = res.trajectory
        assert traj is not None
        check_trajectory(
            ROBOT,
            traj,
            res.path,
            traj.limits,
            tol_mm=traj.tol_mm,
            obstacles=qy.obstacles,
            link_radius=qy.link_radius,
        )


def test_tip_goal_takes_the_nearest_valid_self_motion_member():
    """The stated rule (tip_choice="nearest", default): among the self-motion members that are
    valid (limits, clearance >= clearance_mm + tol_mm), the one nearest the start in joint space."""
    from snakeik.ik.exact import self_motion
    from snakeik.safety.scene import load_scene

    scene = load_scene("paper_fig9")
    target = scene.path.dense()[40]
    start = np.zeros(4)
    res = plan(ROBOT, start, Tip(target), scene.obstacles, link_radius=3.0, timed=False)
    np.testing.assert_allclose(snakeik.fk(ROBOT, res.goal), target, atol=1e-6)
    fam = self_motion(ROBOT, target, samples=181)
    members = fam.q[fam.valid]
    clr = check_collisions(ROBOT, members, scene.obstacles, link_radius=3.0).min_clearance_mm
    ok = clr >= 0.25 - 1e-9  # clearance_mm 0 + tol_mm 0.25
    assert ok.any() and res.goal_clearance_mm >= 0.25 - 1e-9
    dist = np.linalg.norm(members - start, axis=1)
    assert np.linalg.norm(res.goal - start) <= dist[ok].min() + 1e-9
    info = res.extras["tip_choice"]["goal"]
    assert info["rule"] == "nearest" and info["distance_rad"] == pytest.approx(
        np.linalg.norm(res.goal - start)
    )
    assert "nearest valid self-motion member" in res.summary()
    # the old rule on request: the member with the most clearance
    most = plan(
        ROBOT, start, Tip(target), scene.obstacles, link_radius=3.0, timed=False, tip_choice="clearance"
    )
    assert most.goal_clearance_mm >= clr.max() - 1e-9
    assert np.linalg.norm(res.goal - start) <= np.linalg.norm(most.goal - start) + 1e-9
    # a length-3 array on a 4-joint robot is a tip as well
    res2 = plan(ROBOT, start, target, scene.obstacles, link_radius=3.0, timed=False)
    np.testing.assert_array_equal(res2.goal, res.goal)
    with pytest.raises(ValueError, match="tip_choice"):
        plan(ROBOT, start, Tip(target), timed=False, tip_choice="farthest")


def test_cli_home_to_tip_is_a_short_joint_move():
    """Issue #26: `plan paper_fig9 --goal 40 40 30` took the most-clearance member, 3.94 rad of travel."""
    from snakeik.safety.scene import load_scene

    scene = load_scene("paper_fig9")
    near = plan(ROBOT, np.zeros(4), Tip([40.0, 40.0, 30.0]), scene.obstacles, timed=False)
    most = plan(
        ROBOT, np.zeros(4), Tip([40.0, 40.0, 30.0]), scene.obstacles, timed=False, tip_choice="clearance"
    )
    assert near.success and most.success
    assert near.path_length_rad < most.path_length_rad - 1.0, (near.path_length_rad, most.path_length_rad)


def test_tip_start_is_resolved_toward_the_goal():
    goal = np.array([0.3, 0.4, -0.2, 0.5])
    tip = snakeik.fk(ROBOT, np.array([0.1, 0.5, 0.0, 0.4]))
    res = plan(ROBOT, Tip(tip), goal, None, timed=False)
    assert res.success
    from snakeik.ik.exact import self_motion

    fam = self_motion(ROBOT, tip, samples=181)
    assert np.linalg.norm(res.start - goal) <= np.linalg.norm(fam.q[fam.valid] - goal, axis=1).min() + 1e-9
    assert res.extras["tip_choice"]["start"]["rule"] == "nearest"
    assert res.extras["tip_choice"]["start"]["distance_from"] == "goal"
    # both tips: the start toward the home posture, the goal toward the resolved start
    other = snakeik.fk(ROBOT, goal)
    both = plan(ROBOT, Tip(tip), Tip(other), None, timed=False)
    info = both.extras["tip_choice"]
    assert info["start"]["distance_from"] == "home posture" and info["goal"]["distance_from"] == "start"
    assert info["start"]["distance_rad"] == pytest.approx(np.linalg.norm(both.start))
    assert info["goal"]["distance_rad"] == pytest.approx(np.linalg.norm(both.goal - both.start))
    assert (
        "start tip: nearest valid self-motion member" in both.summary()
        and "from the home posture" in both.summary()
    )


def test_start_or_goal_outside_the_joint_limits_is_refused():
    with pytest.raises(ValueError, match=r"start joint 2 = 4 rad is outside its limits"):
        plan(ROBOT, [0.0, 4.0, 0.0, 0.0], [0.1, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"goal joint 4 = -3\.2 rad"):
        plan(ROBOT, np.zeros(4), [0.1, 0.0, 0.0, -3.2])


def test_fig9_query_both_planners_same_goal():
    from snakeik.safety.scene import load_scene

    scene = load_scene("paper_fig9")
    qy = fig9_query(ROBOT, scene.obstacles, scene.path.dense(), np.random.default_rng(3))
    a = plan(ROBOT, qy.start, qy.goal, qy.obstacles, planner="snakeik", timed=False)
    b = plan(ROBOT, qy.start, qy.goal, qy.obstacles, planner="ompl-rrtconnect", timed=False, timeout_s=3.0)
    np.testing.assert_array_equal(a.goal, b.goal)
    assert a.success and b.success, (a.message, b.message)


def test_results_not_exceptions_for_invalid_or_unreachable():
    obstacles = ([[40.0, 0.0, 0.0]], [5.0])
    res = plan(ROBOT, np.zeros(4), [0.5, 0.0, 0.0, 0.0], obstacles)
    assert not res.success and "start" in res.message
    res = plan(ROBOT, [0.5, 0.5, 0.0, 0.0], Tip([500.0, 0.0, 0.0]), obstacles)
    assert not res.success and "unreachable" in res.message
    free = plan(ROBOT, np.zeros(4), [0.3, 0.2, 0.1, 0.0], None)
    assert free.success and free.message == "direct" and math.isinf(free.min_clearance_mm)


def test_cli_plan_writes_the_trajectory(tmp_path, capsys):
    from snakeik.cli import main

    out = tmp_path / "traj.csv"
    code = main(["plan", "paper_fig9", "--goal", "40", "40", "30", "--output", str(out), "--rate", "200"])
    assert code == 0
    head = next(csv.reader(out.read_text().splitlines()))
    assert head[:2] == ["t", "q1"] and head[-3:] == ["x", "y", "z"] and len(head) == 16
    assert "min clearance" in capsys.readouterr().out
    assert main(["plan", "paper_fig9", "--goal", "1", "2"]) == 2  # neither 4 joints nor a tip


def test_cli_path_timed(tmp_path):
    from snakeik.cli import main

    out = tmp_path / "p.csv"
    assert main(["path", "paper_fig9", "--timed", "--vmax", "0.5", "--amax", "10", "--output", str(out)]) == 0
    rows = np.array(list(csv.reader(out.read_text().splitlines()))[1:], dtype=float)
    dt = np.diff(rows[:, 0]).mean()
    v = np.diff(rows[:, 1:5], axis=0) / dt
    assert np.abs(v).max() <= 0.5 * 1.01
    assert main(["path", "paper_fig9", "--timed", "--vmax", "1", "2"]) == 2  # 2 values for 4 joints


_anything = st.one_of(
    st.none(),
    st.floats(),
    st.text(max_size=4),
    st.lists(st.floats(), max_size=6),
    st.lists(st.one_of(st.floats(), st.text(max_size=2)), max_size=4),
)


@settings(max_examples=40, deadline=None)
@given(
    which=st.sampled_from(
        ["start", "goal", "planner", "link_radius", "clearance_mm", "timeout_s", "seed", "tol_mm"]
    ),
    value=_anything,
)
def test_bad_input_fuzz(which, value):
    args = {"start": np.zeros(4), "goal": np.array([0.2, 0.1, 0.0, 0.0])}
    kwargs = {"timed": False, "timeout_s": 0.2}
    if which in args:
        args[which] = value
    else:
        kwargs[which] = value
    try:
        res = plan(ROBOT, args["start"], args["goal"], ([[60.0, 30.0, 0.0]], [4.0]), **kwargs)
    except (ValueError, TypeError) as exc:
        assert str(exc)
    else:
        assert isinstance(res.success, bool)
        if res.success:
            assert np.all(np.isfinite(res.path))


@pytest.mark.slow
def test_many_random_queries_both_planners():
    """Full-size check: 40 random queries, both planners, every path re-checked densely."""
    rng = np.random.default_rng(11)
    for i in range(40):
        qy = random_query(ROBOT, rng)
        for planner in PLANNERS:
            res = plan(ROBOT, qy.start, qy.goal, qy.obstacles, planner=planner, seed=i, timeout_s=2.0)
            if res.success:
                assert dense_path_clearance(ROBOT, res.path, qy.obstacles, 3.0) >= 0.25 - 1e-9
                assert res.trajectory is not None and res.trajectory.min_clearance_mm >= 0.0


def test_cli_plan_tip_choice_is_reported(capsys):
    import json

    from snakeik.cli import main

    lengths = {}
    for rule in ("nearest", "clearance"):
        args = [
            "plan",
            "paper_fig9",
            "--goal",
            "40",
            "40",
            "30",
            "--json",
            "--tip-choice",
            rule,
            "--rate",
            "100",
        ]
        assert main(args) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["tip_choice"]["goal"]["rule"] == rule and "start" not in d["tip_choice"]
        lengths[rule] = d["path_length_rad"]
    assert lengths["nearest"] < lengths["clearance"]


@pytest.mark.parametrize("preset", ["snake-3module", "snake-4module"])
def test_tip_goals_on_2n_link_modules(preset):
    # issue #23 item 4: a tip goal on a 6- or 8-link module is resolved from the exact 2n-link solver's
    # members (closest to the start and to seeded references); the rule "nearest" takes the valid one
    # nearest the start, so never farther than the solver's answer closest to the start
    robot = snakeik.preset(preset)
    start = np.zeros(robot.n)
    tip = np.asarray(snakeik.fk(robot, np.full(robot.n, 0.3)))
    res = plan(robot, start, Tip(tip), timed=False)
    assert res.success
    np.testing.assert_allclose(snakeik.fk(robot, res.goal), tip, atol=1e-6)
    closest = snakeik.solve(robot, tip, reference=start).q
    assert np.linalg.norm(res.goal - start) <= np.linalg.norm(closest - start) + 1e-9
    assert res.extras["tip_choice"]["goal"]["rule"] == "nearest"
    # an organ on that closest member's chain: the goal is another member, clear of it
    pts = np.asarray(snakeik.fk_joints(robot, closest))
    organ = snakeik.Spheres(pts[robot.n // 2][None], np.array([4.0]))
    blocked = plan(robot, start, Tip(tip), organ, link_radius=1.0, timed=False)
    assert blocked.success
    np.testing.assert_allclose(snakeik.fk(robot, blocked.goal), tip, atol=1e-6)
    assert blocked.goal_clearance_mm >= 0.25 - 1e-9
    assert np.linalg.norm(blocked.goal - closest) > 1e-6
    # beyond reach: a result that says so
    far = plan(robot, start, Tip(tip * 10.0), timed=False)
    assert not far.success and "unreachable" in far.summary()
