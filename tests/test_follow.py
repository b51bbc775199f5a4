"""Follow-the-lead planner (issue 8): exactness at module steps, interpolation, metrics, CLI."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.cli import main
from snakeik.motion.curves import arc_length, catmull_rom, point_at, polyline_distance, resample
from snakeik.motion.follow import (
    FollowPlan,
    follow_metrics,
    interpolate_states,
    load_follow_scene,
    module_length,
    plan_follow,
    shift_modules,
)
from snakeik.paper.follow_demo import demo_experiment
from snakeik.safety.obstacles import Spheres

sys.path.insert(0, str(Path(__file__).parent))
from independent_lead import analytic_lead, lead_error_mm

L = 11.0 + 53.12  # paper module length along X when straight, mm
TOL_MM = 1e-6  # "exact" reproduction, mm


def constructed_case(robot, lead_angles, base_x=0.0):
    """Independent formulation: at module step t the snake's module j (1-based) holds
    the lead angles of step t - N + j (straight before step 1) and the stage sits at
    s_0 + t L.  Returns (q (T+1, n), stage (T+1,), tips (T+1, 3))."""
    N = robot.n // 2
    T = len(lead_angles)
    s0 = base_x - N * L
    qs, ss = [], []
    for t in range(T + 1):
        q = np.zeros(robot.n)
        for j in range(1, N + 1):
            idx = t - N + j  # 1-based lead step held by module j
            if idx >= 1:
                q[2 * (j - 1) : 2 * j] = lead_angles[idx - 1]
        qs.append(q)
        ss.append(s0 + t * L)
    tips = np.array([snakeik.fk(robot.with_insertion(s), q) for s, q in zip(ss, qs, strict=False)])
    return np.array(qs), np.array(ss), tips


@pytest.fixture(scope="module")
def demo():
    return load_follow_scene("lumen_demo")


# ----------------------------------------------------------------------------- pieces
def test_module_length_is_11_plus_53_12():
    robot = snakeik.preset("snake-3module")
    assert module_length(robot) == pytest.approx(64.12, abs=1e-12)
    # the straight module is a pure translation Tx(64.12): rotation identity
    T = snakeik.fk_frames(robot.sub_chain(0, 2), [0.0, 0.0])[-1]
    np.testing.assert_allclose(
        T, np.array([[1, 0, 0, 64.12], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), atol=1e-12
    )


def test_shift_modules_hand_example_and_batch():
    q = np.arange(1.0, 7.0)
    assert shift_modules(q, 1).tolist() == [3, 4, 5, 6, 5, 6]
    assert shift_modules(q, 2).tolist() == [5, 6, 3, 4, 5, 6]  # the lead keeps its old angles
    assert shift_modules(q, 0).tolist() == q.tolist()
    batch = np.random.default_rng(0).normal(size=(4, 5, 6))
    loop = np.array([[shift_modules(b, 1) for b in row] for row in batch])
    np.testing.assert_array_equal(shift_modules(batch, 1), loop)


@pytest.mark.parametrize(
    "bad, match",
    [
        (dict(q=np.zeros(5), shift=1), "multiple of 2"),
        (dict(q=np.zeros(6), shift=4), "shift must be <= the module count 3"),
        (dict(q=np.zeros(6), shift=-1), "shift must be >= 0"),
        (dict(q=[0, 0, np.nan, 0], shift=1), "q must be finite"),
    ],
)
def test_shift_modules_bad_input(bad, match):
    with pytest.raises(ValueError, match=match):
        shift_modules(bad["q"], bad["shift"])


def test_interpolate_states_takes_the_short_way_round():
    q = interpolate_states([3.0, 0.0], [-3.0, 1.0], [0.0, 0.5, 1.0])
    np.testing.assert_allclose(q[:, 1], [0.0, 0.5, 1.0])
    assert abs(q[1, 0]) > 3.0  # through +-pi, not through 0
    assert math.isclose(math.cos(q[2, 0]), math.cos(-3.0), abs_tol=1e-12)


def test_curves_arc_length_and_resample_hand_case():
    pts = [[0, 0, 0], [3, 4, 0], [3, 4, 12]]
    np.testing.assert_allclose(arc_length(pts), [0, 5, 17])
    np.testing.assert_allclose(point_at(pts, 11.0), [3, 4, 6])
    r = resample(pts, 1.0)
    assert r.shape == (18, 3)
    np.testing.assert_allclose(np.linalg.norm(np.diff(r, axis=0), axis=1).sum(), 17.0)
    assert polyline_distance([[0, 0, 1], [6, 8, 6]], pts).tolist() == pytest.approx([1.0, 5.0])


def test_catmull_rom_interpolates_and_respects_start_tangent():
    ctrl = np.array([[0, 0, 0], [30, 0, 0], [70, 10, 5], [100, 40, 20.0]])
    c = catmull_rom(ctrl, 16, start_tangent=[1, 0, 0])
    np.testing.assert_allclose(c[::16], ctrl, atol=1e-12)
    d = c[1] - c[0]
    assert np.linalg.norm(np.cross(d / np.linalg.norm(d), [1, 0, 0])) < 0.05
    with pytest.raises(ValueError, match="coincide"):
        catmull_rom([[0, 0, 0], [0, 0, 0], [1, 0, 0]])


# ----------------------------------------------------------------------------- straight path
@pytest.mark.parametrize("interpolation", ["replay", "track", "joint"])
def test_straight_path_keeps_the_snake_straight(interpolation):
    robot = snakeik.preset("snake-3module")
    plan = plan_follow(
        robot, [[0.0, 0, 0], [3.5 * L, 0, 0]], method="exact", step_mm=L / 4, interpolation=interpolation
    )
    assert plan.n_steps == 3
    np.testing.assert_allclose(plan.q, 0.0, atol=1e-12)
    np.testing.assert_allclose(plan.joints[..., 1:], 0.0, atol=1e-12)  # every joint on the X axis
    np.testing.assert_allclose(np.diff(plan.insertion), L / 4, atol=1e-12)
    np.testing.assert_allclose(plan.tip[plan.is_key, 0], [0, L, 2 * L, 3 * L], atol=1e-9)
    met = follow_metrics(plan)
    assert met.deviation_mm.max() < TOL_MM and met.tip_error_mm.max() < TOL_MM


def test_straight_path_on_a_rotated_base():
    c, s = math.cos(0.7), math.sin(0.7)
    base = np.array([[c, -s, 0, 10], [s, c, 0, -5], [0, 0, 1, 2], [0, 0, 0, 1.0]])
    robot = snakeik.preset("snake-2module").with_base(base)
    start = base[:3, 3] + 40 * base[:3, 0]
    plan = plan_follow(robot, [start, start + 200 * base[:3, 0]])
    np.testing.assert_allclose(plan.q, 0.0, atol=1e-9)
    np.testing.assert_allclose(plan.tip[plan.is_key][-1], start + plan.n_steps * L * base[:3, 0], atol=1e-9)


# ----------------------------------------------------------------------------- exactness at module steps
def test_module_steps_body_lies_on_the_traced_path(demo):
    robot = snakeik.preset("snake-6module")
    plan = plan_follow(robot, demo.centerline, method="exact")
    N = 6
    assert plan.n_steps == 6 and plan.stop_reason == "path end"
    keys = np.flatnonzero(plan.is_key)
    tips = plan.tip[keys]
    P = plan.module_points()[keys]  # (K, N + 1, 3)
    for t in range(len(keys)):
        for j in range(N):
            back = t - (N - j)  # step whose tip P_j should sit on
            if back >= 0:
                assert np.linalg.norm(P[t, j] - tips[back]) < TOL_MM
            else:  # still on the stage axis, behind the entry
                np.testing.assert_allclose(P[t, j], [back * L, 0, 0], atol=TOL_MM)
    met = follow_metrics(plan)
    assert met.deviation_mm.max() < TOL_MM
    assert met.pose_repeat_error_mm.max() < TOL_MM
    assert met.exact_transition.all()
    assert met.tip_error_mm.max() < TOL_MM
    assert (plan.status == snakeik.Status.REACHED).all()


def _lead_bases(plan):
    """World pose (4, 4) of the lead's base frame at every sample (set by the followers)."""
    lb = plan.robot.n - plan.lead_modules * plan.robot.links_per_module
    return np.array(
        [
            snakeik.fk_frames(plan.robot.with_insertion(s), q)[lb]
            for s, q in zip(plan.insertion, plan.q, strict=False)
        ]
    )


def test_exact_lead_agrees_with_the_independent_closed_form(demo):
    """Every lead IK of the planner (exact solver) equals the closed form of one module."""
    robot = snakeik.preset("snake-6module")
    plan = plan_follow(robot, demo.centerline, method="exact", step_mm=L / 2)
    lead = robot.sub_chain(robot.n - 2, robot.n)
    solved = np.flatnonzero(np.isfinite(plan.target_arc) & (plan.target_arc > 0))
    assert solved.size == plan.n_states - 1
    for i, T in zip(solved, _lead_bases(plan)[solved], strict=False):
        qa = analytic_lead(lead, T, plan.target[i])
        assert lead_error_mm(lead, T, plan.target[i], qa) < TOL_MM
        np.testing.assert_allclose(np.cos(plan.q[i, -2:]), np.cos(qa), atol=1e-9)
        np.testing.assert_allclose(np.sin(plan.q[i, -2:]), np.sin(qa), atol=1e-9)


@settings(max_examples=8, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)), min_size=1, max_size=4))
def test_constructed_lead_angles_are_recovered(lead):
    """Tip path generated by FK from chosen lead angles: the planner finds the same angles."""
    lead = np.array(lead)
    robot = snakeik.preset("snake-4module")
    q_ref, s_ref, tips = constructed_case(robot, lead)
    path = np.vstack([tips, tips[-1] + 1e-3 * (tips[-1] - tips[-2])])  # a whisker past the end
    plan = plan_follow(robot, path, method="exact")
    keys = plan.is_key
    assert plan.n_steps == len(lead)
    np.testing.assert_allclose(plan.insertion[keys], s_ref, atol=1e-9)
    np.testing.assert_allclose(np.sin(plan.q[keys]), np.sin(q_ref), atol=1e-7)
    np.testing.assert_allclose(np.cos(plan.q[keys]), np.cos(q_ref), atol=1e-7)
    # the independent closed form recovers the same lead angles from the same lead bases
    sub = robot.sub_chain(robot.n - 2, robot.n)
    bases = _lead_bases(plan)[keys]
    for t, i in enumerate(np.flatnonzero(keys)[1:], start=1):
        qa = analytic_lead(sub, bases[t], plan.target[i])
        np.testing.assert_allclose(np.sin(qa), np.sin(lead[t - 1]), atol=1e-7)
        np.testing.assert_allclose(np.cos(qa), np.cos(lead[t - 1]), atol=1e-7)
    assert follow_metrics(plan).deviation_mm.max() < TOL_MM


def test_constructed_case_with_exact_solver_on_rotated_base():
    lead = np.array([[0.3, -0.2], [-0.1, 0.4], [0.25, 0.1]])
    c, s = math.cos(-0.4), math.sin(-0.4)
    base = np.array([[c, 0, s, 3], [0, 1, 0, 7], [-s, 0, c, -1], [0, 0, 0, 1.0]])
    robot = snakeik.preset("snake-3module").with_base(base)
    N = 3
    qs = [
        np.concatenate([lead[t - N + j - 1] if t - N + j >= 1 else np.zeros(2) for j in range(1, N + 1)])
        for t in range(len(lead) + 1)
    ]
    ss = [-N * L + t * L for t in range(len(lead) + 1)]
    tips = np.array([snakeik.fk(robot.with_insertion(si), q) for si, q in zip(ss, qs, strict=False)])
    path = np.vstack([tips, tips[-1] + 1e-3 * (tips[-1] - tips[-2])])
    plan = plan_follow(robot, path, method="exact")
    np.testing.assert_allclose(plan.q[plan.is_key], qs, atol=1e-7)


# ----------------------------------------------------------------------------- between module steps
def test_replay_and_joint_interpolation_are_exact_on_the_tip_trace(demo):
    robot = snakeik.preset("snake-6module")
    for interp in ("replay", "joint"):
        plan = plan_follow(robot, demo.centerline, step_mm=L / 4, interpolation=interp)
        met = follow_metrics(plan)
        assert plan.n_states == 6 * 4 + 1
        assert met.deviation_mm.max() < TOL_MM, interp
    replay = follow_metrics(plan_follow(robot, demo.centerline, step_mm=L / 4, interpolation="replay"))
    assert replay.tip_error_mm.max() < TOL_MM  # and the tip stays on the path
    joint = follow_metrics(plan)
    assert joint.tip_error_mm.max() > 0.5  # joint interpolation lets the tip cut corners


def test_track_interpolation_strays_by_a_bounded_amount(demo):
    """Followers are identical in "track" and "joint" runs, and in "joint" they lie on the
    joint run's tip trace; so the distance from the track run's trace is at most how far
    the joint run's trace (vertices plus half a segment) strays from it."""
    robot = snakeik.preset("snake-6module")
    track = plan_follow(robot, demo.centerline, step_mm=L / 4, interpolation="track")
    joint = plan_follow(robot, demo.centerline, step_mm=L / 4, interpolation="joint")
    mt = follow_metrics(track)
    np.testing.assert_allclose(track.module_points()[:, :-1], joint.module_points()[:, :-1], atol=1e-9)
    assert mt.tip_error_mm.max() < TOL_MM
    sub = ~track.is_key
    assert mt.deviation_mm[sub].max() > 0.1  # it does stray between module steps
    assert mt.deviation_mm[track.is_key].max() < TOL_MM
    start = track.joints[0, 0]
    bound = np.zeros(track.n_states)
    for i in range(track.n_states):
        tr = np.vstack([start, track.tip[: i + 1]])
        jt = np.vstack([start, joint.tip[: i + 1]])
        half = 0.5 * np.linalg.norm(np.diff(jt, axis=0), axis=1).max()
        bound[i] = polyline_distance(jt, tr).max() + half
    assert (mt.deviation_mm <= bound + 1e-9).all()
    assert mt.deviation_mm.max() < 0.05 * track.robot_length_mm  # under 5 % of the length


def test_beyond_the_snake_length_the_body_leaves_the_path():
    """Exact only while the module leaving the stage is straight: a 2-module snake on a
    path longer than itself deviates at step 3."""
    robot = snakeik.preset("snake-2module")
    ctrl = [[0, 0, 0], [40, 0, 0], [90, 25, 10], [140, 60, 30], [180, 100, 50.0]]
    plan = plan_follow(robot, catmull_rom(ctrl, 24, start_tangent=[1, 0, 0]))
    met = follow_metrics(plan)
    assert plan.n_steps >= 3
    assert met.exact_transition[:2].all() and not met.exact_transition[2]
    assert met.pose_repeat_error_mm[:2].max() < TOL_MM
    assert met.pose_repeat_error_mm[2] > 1.0
    assert met.deviation_mm[np.flatnonzero(plan.is_key)[3]] > 1.0


# ----------------------------------------------------------------------------- collisions, lumen, redundancy
def test_collisions_reported_for_a_scene_built_to_collide():
    robot = snakeik.preset("snake-3module")
    path = [[0.0, 0, 0], [4 * L, 0, 0]]
    plan = plan_follow(robot, path)
    t = 2
    key = np.flatnonzero(plan.is_key)[t]
    P = plan.module_points()[key]
    spheres = Spheres([P[2], [0, 80, 0]], [4.0, 5.0], ("on_path", "far"))
    met = follow_metrics(plan, obstacles=spheres, link_radius=2.0)
    hits = [c for c in met.collisions if c.state == key]
    # the obstacle sits on the boundary between modules 2 and 3: links 4 and 5 touch it
    assert {c.link for c in hits} >= {4, 5}
    assert {c.obstacle for c in met.collisions} == {"on_path"}
    assert min(c.clearance_mm for c in hits) == pytest.approx(-6.0, abs=1e-9)
    assert met.as_dict()["collisions"] == len(met.collisions) > 0
    assert isinstance(met.summary(), str) and "collisions: " in met.summary()
    assert met.clearance_mm.shape == (plan.n_states, 6, 2)
    clear = follow_metrics(plan, obstacles=Spheres([[0, 80, 0]], [5.0]), link_radius=2.0)
    assert clear.collisions == () and clear.min_clearance_mm.min() == pytest.approx(73.0)


def test_demo_scene_is_clear_and_inside_the_lumen(demo):
    assert len(demo.obstacles) == 5 and demo.lumen_radius == 10.0 and demo.link_radius == 3.0
    robot = demo.scene.make_robot()
    assert robot.n == 12
    plan = plan_follow(robot, demo.centerline, step_mm=L / 4, obstacles=demo.obstacles)
    met = follow_metrics(plan, obstacles=demo.obstacles, link_radius=3.0, lumen_radius=demo.lumen_radius)
    assert met.collisions == ()
    assert met.wall_clearance_mm.min() > 0.0


def test_redundant_two_module_lead_uses_the_criterion(demo):
    robot = snakeik.preset("snake-6module")
    closest = plan_follow(robot, demo.centerline, lead_modules=2, criterion="closest")
    clear = plan_follow(
        robot, demo.centerline, lead_modules=2, criterion="clearance", obstacles=demo.obstacles
    )
    for p in (closest, clear):
        assert p.n_steps >= 1 and follow_metrics(p).tip_error_mm.max() < TOL_MM
        np.testing.assert_allclose(np.diff(p.insertion[p.is_key]), 2 * L)
    mc = follow_metrics(clear, obstacles=demo.obstacles).min_clearance_mm[clear.is_key][1:]
    mo = follow_metrics(closest, obstacles=demo.obstacles).min_clearance_mm[closest.is_key][1:]
    assert mc.min() >= mo.min() - 1e-9


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(path=[[0, 5, 0], [100, 5, 0]]), "stage axis"),
        (dict(step_mm=100.0), "step_mm must be <= the lead length"),
        (dict(step_mm=0.0), "step_mm must be finite and > 0"),
        (dict(lead_modules=0), "lead_modules must be >= 1"),
        (dict(lead_modules=4), "lead_modules must be <= the module count 3"),
        (dict(interpolation="spline"), "interpolation must be one of"),
        (dict(method="fabrik"), "method must be one of"),
        (dict(method="analytic"), "method must be one of"),
        (dict(path=[[0, 0, 0]]), "path must have shape"),
        (dict(path=[[0, 0, 0], [np.nan, 0, 0]]), "path must be finite"),
    ],
)
def test_plan_follow_bad_input(kwargs, match):
    args = dict(path=[[0, 0, 0], [200, 0, 0]])
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        plan_follow(snakeik.preset("snake-3module"), **args)


def test_robots_unsuited_to_follow_the_lead():
    bent = snakeik.Robot.from_modules(2, (11.0, 53.12), (math.pi / 2, math.pi / 2))
    with pytest.raises(ValueError, match="straight along"):
        plan_follow(bent, [[0, 0, 0], [100, 0, 0]])
    mixed = snakeik.Robot(a=[11, 53.12, 10, 50], alpha=[-math.pi / 2, math.pi / 2] * 2)
    with pytest.raises(ValueError, match="identical modules"):
        module_length(mixed)
    with pytest.raises(TypeError, match="FollowPlan"):
        follow_metrics("plan")


def test_scene_loader_bad_lumen(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        'robot = "snake-2module"\nobstacles = []\n[path]\ntype = "points"\n'
        "points = [[0,0,0],[50,0,0],[90,20,0]]\n"
        '[lumen]\nradius = 8.0\ncolour = "red"\n'
    )
    with pytest.raises(ValueError, match=r"lumen: unknown key\(s\) \['colour'\]"):
        load_follow_scene(f)
    f.write_text(
        'robot = "snake-2module"\nobstacles = []\n[path]\ntype = "points"\npoints = [[0,0,0],[50,0,0]]\n'
        "[lumen]\nradius = -1.0\n"
    )
    with pytest.raises(ValueError, match=r"lumen\.radius must be finite and > 0"):
        load_follow_scene(f)
    f.write_text('robot = "snake-2module"\nobstacles = []\n[path]\ntype = "points"\npoints = [[0,0,0]]\n')
    with pytest.raises(ValueError, match="at least 2 points"):
        load_follow_scene(f)
    with pytest.raises(FileNotFoundError):
        load_follow_scene(tmp_path / "missing.toml")
    f.write_text(
        'robot = "snake-2module"\nobstacles = []\n[path]\ntype = "points"\n'
        "points = [[0,0,0],[50,0,0],[90,20,0]]\n"
    )
    fs = load_follow_scene(f)
    assert fs.lumen_radius is None and fs.centerline.shape == (3, 3)


# ----------------------------------------------------------------------------- CLI and demo
def test_cli_follow_demo_json(capsys, tmp_path):
    png, gif = tmp_path / "f.png", tmp_path / "f.gif"
    rc = main(
        ["follow", "lumen_demo", "--step", str(L / 2), "--json", "--plot", str(png), "--animate", str(gif)]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    s = out["metrics"]
    assert out["robot"] == "snake-6module" and out["modules"] == 6
    assert s["module_steps"] == 6 and s["exact_steps"] == 6
    assert s["deviation_max_mm"] < TOL_MM and s["collisions"] == 0
    assert len(out["states"]["q"]) == 13 and len(out["states"]["q"][0]) == 12
    assert png.stat().st_size > 10_000 and gif.read_bytes()[:3] == b"GIF"


def test_cli_follow_text_and_modules(capsys):
    assert main(["follow", "lumen_demo", "--modules", "3"]) == 0
    out = capsys.readouterr().out
    assert "snake-3module (3 modules, 6 joints" in out and "body deviation" in out


@pytest.mark.parametrize(
    "argv, match",
    [
        (["follow", "no_such_scene.toml"], "scene file not found"),
        (["follow", "lumen_demo", "--modules", "0"], "--modules must be >= 1"),
        (["follow", "lumen_demo", "--step", "-3"], "step_mm must be finite and > 0"),
    ],
)
def test_cli_follow_bad_input(capsys, argv, match):
    assert main(argv) == 2
    assert match in capsys.readouterr().err


def test_demo_experiment_quick():
    out = demo_experiment(quick=True)
    names = [r["name"] for r in out["runs"]]
    assert len(names) == len(set(names)) >= 3
    by = {
        r["interpolation"] + ("/key" if r["step_mm"] == pytest.approx(L) else ""): r["numbers"]
        for r in out["runs"]
    }
    assert by["replay/key"]["deviation_max_mm"] < TOL_MM
    assert by["replay"]["deviation_max_mm"] < TOL_MM and by["track"]["deviation_max_mm"] > 0.1
    assert all(isinstance(r["plan"], FollowPlan) for r in out["runs"])


def test_lumen_points_per_segment_and_its_old_name(tmp_path):
    f = tmp_path / "s.toml"
    head = (
        'robot = "snake-2module"\nobstacles = []\n[path]\ntype = "points"\n'
        "points = [[0,0,0],[50,0,0],[90,20,0]]\n"
    )
    f.write_text(head + "[lumen]\npoints_per_segment = 5\n")
    assert load_follow_scene(f).centerline.shape == (2 * 5 + 1, 3)
    f.write_text(head + "[lumen]\nsamples_per_segment = 5\n")
    with pytest.warns(DeprecationWarning, match="points_per_segment"):
        assert load_follow_scene(f).centerline.shape == (2 * 5 + 1, 3)
    f.write_text(head + "[lumen]\nsamples_per_segment = 5\npoints_per_segment = 5\n")
    with pytest.raises(ValueError, match="not both"):
        load_follow_scene(f)


def test_plan_and_metrics_summaries_are_text(demo):
    plan = plan_follow(snakeik.preset("snake-6module"), demo.centerline, step_mm=L / 2)
    met = follow_metrics(plan, obstacles=demo.obstacles, lumen_radius=demo.lumen_radius)
    assert "6 module steps, 13 states" in plan.summary()
    d = met.as_dict()
    assert d["n_states"] == plan.n_states == 13 and d["module_steps"] == plan.n_steps == 6
    assert "lumen wall clearance" in met.summary() and isinstance(d["wall_clearance_min_mm"], float)
