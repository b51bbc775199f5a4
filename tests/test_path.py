"""Via-point paths, transitions, avoidance and the paper's Fig. 9 experiment."""

import dataclasses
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
from snakeik.ik.avoidance import avoid_exact, avoid_paper, exact_candidates
from snakeik.ik.exact import self_motion
from snakeik.ik.result import Status
from snakeik.motion.path import (
    PathResult,
    TransitionCheck,
    check_transition,
    follow_path,
    follow_scene,
    transition_steps,
)
from snakeik.paper.fig9 import fig9_experiment
from snakeik.safety.collision import check_collisions
from snakeik.safety.obstacles import Spheres
from snakeik.safety.scene import builtin_scene

sys.path.insert(0, str(Path(__file__).parent))
from independent_family import exact_family

ROBOT = snakeik.preset("paper-4link")
SCENE = builtin_scene("paper_fig9")
A, B, C = 0, 1, 2  # obstacle indices in the Fig. 9 scene


@pytest.fixture(scope="module")
def fig9():
    return fig9_experiment()["runs"]


# ---------------------------------------------------------------- transitions
def test_transition_steps_hand_case():
    # only joint 1 moves by 0.5 rad: V = 0.5 * 128.24 mm; K = ceil(V / (2 * 0.25))
    assert transition_steps(ROBOT, np.zeros(4), [0.5, 0, 0, 0]) == math.ceil(0.5 * 128.24 / 0.5)
    # only joint 4 moves: R_4 = 53.12
    assert transition_steps(ROBOT, np.zeros(4), [0, 0, 0, 0.1], sweep_tol_mm=1.0) == math.ceil(
        0.1 * 53.12 / 2
    )
    assert transition_steps(ROBOT, np.zeros(4), np.zeros(4)) == 1


@settings(max_examples=25, deadline=None)
@given(
    qa=st.lists(st.floats(-3, 3), min_size=4, max_size=4),
    qb=st.lists(st.floats(-3, 3), min_size=4, max_size=4),
)
def test_samples_are_dense_enough(qa, qb):
    # no joint point moves more than 2 * sweep_tol between samples (checked on a 10x finer grid)
    tol = 0.5
    K = transition_steps(ROBOT, qa, qb, sweep_tol_mm=tol)
    assert K >= 1  # at least the two end configurations are checked
    s = np.linspace(0, 1, 10 * K + 1)[:, None]
    pts = snakeik.fk_joints(ROBOT, np.asarray(qa) + s * (np.asarray(qb) - qa))
    # per sample interval (10 fine steps): the largest distance any joint point moves
    step = np.linalg.norm(pts[10:] - pts[:-10], axis=-1).max()
    assert step <= 2 * tol + 1e-9


def test_transition_catches_a_sweep_through_an_obstacle():
    # straight chain swung about joint 1 from -0.5 to +0.5 rad passes through a sphere on the x axis
    sphere = Spheres([[100.0, 0.0, 0.0]], [2.0])
    qa, qb = np.array([-0.5, 0, 0, 0]), np.array([0.5, 0, 0, 0])
    for q in (qa, qb):
        assert not check_collisions(ROBOT, q, sphere).any
    t = check_transition(ROBOT, qa, qb, sphere)
    assert isinstance(t, TransitionCheck) and t.any
    assert t.collides[3, 0] and not t.collides[:3, 0].any()  # only link 4 (x from 75.12 to 128.24 mm)
    assert t.min_clearance_mm < 0 and t.steps >= 128


# ---------------------------------------------------------------- the exact family
def test_exact_family_contains_the_configuration_it_came_from():
    rng = np.random.default_rng(7)
    for q0 in rng.uniform(-math.pi, math.pi, (20, 4)):
        q, idx = exact_family(ROBOT, snakeik.fk(ROBOT, q0), [q0[0]])
        assert len(q) >= 1 and np.all(idx == 0)
        assert np.min(np.abs(np.angle(np.exp(1j * (q - q0)))).max(axis=-1)) < 1e-7


def _wrapped_gap(a, b):
    return np.abs(np.angle(np.exp(1j * (a - b)))).max(axis=-1)


@pytest.mark.parametrize("name", ["paper-4link", "table1-2module"])  # a2 > a3 and a2 < a3
@pytest.mark.parametrize("rotated", [False, True])
def test_self_motion_matches_the_independent_family(name, rotated):
    """At every sampled theta1 inside the feasible intervals, the exact solver's valid
    branches are exactly the independent closed form's solutions (same count, 1e-9 rad).
    Interval end points (double root of the c4 quadratic, where the independent form's
    discriminant test may round either way) are left out."""
    c, s = math.cos(0.4), math.sin(0.4)
    base = np.array([[c, 0, s, 5], [0, 1, 0, -3], [-s, 0, c, 2], [0, 0, 0, 1.0]])
    robot = snakeik.preset(name).with_base(base) if rotated else snakeik.preset(name)
    rng = np.random.default_rng(11)
    compared = 0
    for q0 in rng.uniform(-math.pi, math.pi, (8, 4)):
        p = snakeik.fk(robot, q0)
        sm = self_motion(robot, p, samples=60)
        q_ind, idx = exact_family(robot, p, sm.theta1)
        for i in np.flatnonzero(~np.isin(sm.theta1, sm.intervals)):
            ours, theirs = sm.q[i][sm.valid[i]], q_ind[idx == i]
            assert len(ours) == len(theirs)
            for a in ours:
                assert _wrapped_gap(theirs, a).min() < 1e-9
            compared += len(ours)
    assert compared > 8 * 50


def test_exact_candidates_all_reach_the_target():
    p = SCENE.via_points()[3]
    c = exact_candidates(ROBOT, p)
    assert len(c) > 100
    np.testing.assert_array_less(np.linalg.norm(snakeik.fk(ROBOT, c.q) - p, axis=-1), 1e-6)


# ---------------------------------------------------------------- Fig. 9
def test_fig9_via_points_are_inside_reach():
    res = snakeik.solve(ROBOT, SCENE.via_points(), method="exact")
    assert np.all(res.status == Status.REACHED)
    d = np.linalg.norm(SCENE.path.dense(), axis=1)
    assert d.max() < ROBOT.reach


def test_fig9_plain_paper_ik_collides_as_in_the_paper(fig9):
    plain = fig9["paper_plain"]["result"]
    assert not plain.collisions[0].any()  # P1 clear
    assert plain.transition_collisions[0][3, A]  # link 4 on P1-P2
    assert not plain.transition_collisions[0][1].any()  # link 2 not yet
    assert plain.transition_collisions[1][1, B]  # link 2 on P2-P3
    assert not plain.collision_free


def test_fig9_avoidance_clears_every_collision(fig9):
    for method in ("paper", "exact"):
        plain, avoided = fig9[f"{method}_plain"]["result"], fig9[f"{method}_avoid"]["result"]
        assert plain.n_via_collisions + plain.n_transition_collisions > 0
        assert avoided.collision_free, avoided.collision_pairs()
        assert np.all(avoided.min_clearance_mm > 0) and np.all(avoided.transition_min_clearance_mm > 0)
    assert fig9["paper_avoid"]["result"].option[1] == "eq17"  # Eq. 17 is what clears P2
    assert np.all(fig9["exact_avoid"]["result"].status == Status.REACHED)


def test_fig9_exact_path_is_continuous(fig9):
    # neighbouring via-points are 3.6 mm apart; a branch jump would move some joint by > 1 rad
    margin = follow_scene(SCENE, method="exact", avoid=True, margin_mm=5.0)
    for res in (fig9["exact_plain"]["result"], fig9["exact_avoid"]["result"], margin):
        assert res.max_joint_step.max() < 0.25
        np.testing.assert_allclose(res.max_joint_step, np.abs(np.diff(res.q, axis=0)).max(axis=1))
    assert margin.collision_free and margin.min_clearance_mm.min() > 5.0
    assert margin.transition_min_clearance_mm.min() > 5.0  # the margin applies to transition samples too


def test_fig9_paper_method_misses_the_path_by_millimetres(fig9):
    # faithful paper method: every via-point reported (never skipped), none within 1 mm
    plain = fig9["paper_plain"]["result"]
    assert plain.unreachable == tuple(range(10)) and len(plain.q) == 10
    assert np.all(plain.status == Status.APPROXIMATE)
    assert np.all(plain.error_mm > 1.0)


def test_exact_clearance_at_least_paper_clearance():
    via = SCENE.via_points()
    ex = avoid_exact(ROBOT, via, SCENE)
    pa = avoid_paper(ROBOT, via, SCENE)
    assert np.all(ex.status == Status.REACHED)
    # per via-point, against the paper method's avoidance choice (Eq. 4 / Eq. 17 / bisector heights)
    assert np.all(ex.extras["min_clearance_mm"] >= pa.extras["min_clearance_mm"])
    # and against the postures of the paper method's avoided path
    paper_path = follow_scene(SCENE, method="paper", avoid=True)
    assert np.all(ex.extras["min_clearance_mm"] >= paper_path.min_clearance_mm)
    # and it matches the exact solver's own clearance criterion (an independent search): our
    # theta1 samples are <= 2 pi / 720 apart and no chain point moves faster than 128.24 mm/rad
    ref = snakeik.solve(ROBOT, via, method="exact", criterion="clearance", obstacles=SCENE.obstacles)
    slack = 0.5 * (2 * math.pi / 720) * ROBOT.reach
    assert np.all(ex.extras["min_clearance_mm"] >= ref.extras["min_clearance_mm"] - slack)
    np.testing.assert_array_less(ex.error_mm, 1e-6)


def test_no_collision_free_solution_is_reported():
    # an obstacle swallowing the target: every configuration touches it
    p = SCENE.via_points()[0]
    sphere = Spheres([p], [4.0])
    res = avoid_exact(ROBOT, p, sphere)
    assert res.statuses == Status.COLLISION and float(res.extras["min_clearance_mm"]) < 0
    path = follow_path(ROBOT, [p, SCENE.via_points()[1]], sphere)
    assert path.status[0] == Status.COLLISION and not path.collision_free


# ---------------------------------------------------------------- unreachable, results, bad input
def test_unreachable_via_point_continue_or_stop():
    via = np.array([SCENE.via_points()[0], [200.0, 0.0, 0.0], SCENE.via_points()[1]])
    go = follow_path(ROBOT, via, SCENE)
    assert go.unreachable == (1,) and len(go.q) == 3 and go.stopped_at is None
    assert go.status[1] == Status.UNREACHABLE and go.error_mm[1] > 70
    stop = follow_path(ROBOT, via, SCENE, on_unreachable="stop")
    assert stop.unreachable == (1,) and stop.stopped_at == 1 and len(stop.q) == 2


def test_path_result_is_frozen_and_serialisable(fig9):
    res = fig9["exact_avoid"]["result"]
    assert isinstance(res, PathResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.method = "paper"
    with pytest.raises(ValueError):
        res.q[0, 0] = 1.0
    d = json.loads(json.dumps(fig9["paper_plain"], default=lambda o: None))
    assert d["collisions"]["P1-P2"] == [[4, "A"]]


def test_bad_path_options():
    via = SCENE.via_points()[:2]
    with pytest.raises(ValueError, match="method must be one of"):
        follow_path(ROBOT, via, SCENE, method="dls")
    with pytest.raises(ValueError, match="on_unreachable must be one of"):
        follow_path(ROBOT, via, SCENE, on_unreachable="skip")
    with pytest.raises(ValueError, match="selection must be one of"):
        follow_path(ROBOT, via, SCENE, selection="nearest")
    with pytest.raises(ValueError, match=r"via_points must have shape \(k, 3\)"):
        follow_path(ROBOT, via[0], SCENE)
    with pytest.raises(ValueError, match=r"via_points must be finite"):
        follow_path(ROBOT, [[1.0, np.nan, 2.0]], SCENE)
    with pytest.raises(TypeError, match="avoid must be True or False"):
        follow_path(ROBOT, via, SCENE, avoid="yes")


# ---------------------------------------------------------------- CLI
def test_cli_path_plain_paper_reports_collisions(capsys):
    assert main(["path", "paper_fig9", "--method", "paper", "--no-avoid"]) == 1
    out = capsys.readouterr().out
    assert "link4/A" in out and "link2/B" in out and "P1-P2" in out and "unreachable via-points" in out


def test_cli_path_json_and_plot(capsys, tmp_path):
    png = tmp_path / "fig9.png"
    assert main(["path", "paper_fig9", "--json", "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["collision_free"] and len(d["q"]) == 10 and d["method"] == "exact"
    assert png.stat().st_size > 10_000


def test_cli_path_bad_scene(capsys, tmp_path):
    f = tmp_path / "s.json"
    f.write_text(
        json.dumps(
            {
                "path": {"type": "points", "points": [[1, 2, 3]]},
                "obstacles": [{"name": "kidney", "center": [0, 0, 0], "radius": -2}],
            }
        )
    )
    assert main(["path", str(f)]) == 2
    err = capsys.readouterr().err
    assert "s.json: obstacles[0] ('kidney'): radius must be >= 0 mm, got -2" in err


def test_paper_avoidance_switches_to_eq17_then_runs_out():
    # Table 3 row 7: a target the paper method reaches (0.118 mm)
    t = np.array([95.978, 20.201, -7.583])
    J = snakeik.fk_joints(ROBOT, snakeik.solve(ROBOT, t, method="paper").q)
    on_link4 = Spheres([0.5 * (J[3] + J[4])], [2.0])  # the ordinary posture's link 4 runs through it
    res = avoid_paper(ROBOT, t, on_link4)
    assert res.statuses == Status.REACHED and str(res.extras["avoid_option"]) == "eq17"
    assert float(res.error_mm) < 1.0 and float(res.extras["min_clearance_mm"]) > 0
    # an obstacle around the target itself: every alternative collides -> COLLISION, least-penetrating one
    res = avoid_paper(ROBOT, t, Spheres([t], [3.0]))
    assert res.statuses == Status.COLLISION and float(res.extras["min_clearance_mm"]) < 0
    # Eq. 16 flags even the Eq. 17 posture (links 2 and 4 have 53 mm circles)
    assert avoid_paper(ROBOT, t, on_link4, detector="paper").statuses == Status.COLLISION


def test_path_without_obstacles_and_from_a_reference():
    via = SCENE.via_points()[:3]
    res = follow_path(ROBOT, via)  # no obstacles: empty (k - 1, n, 0) transition flags
    assert res.transition_collisions.shape == (2, 4, 0) and res.collision_free
    assert np.all(np.isinf(res.min_clearance_mm)) and np.all(res.status == Status.REACHED)
    # the first via-point is the family member closest to the reference configuration
    ref = res.q[0] + 0.05
    moved = follow_path(ROBOT, via, reference=ref)
    c = exact_candidates(ROBOT, via[0])
    d = np.linalg.norm(c.q - ref, axis=-1)
    np.testing.assert_allclose(moved.q[0], c.q[np.argmin(d)], atol=0)


def test_path_result_summary_is_text_and_as_dict_numbers(fig9):
    res = fig9["exact_avoid"]["result"]
    assert isinstance(res.summary(), str) and "min clearance" in res.summary()
    d = res.as_dict()
    assert d["min_clearance_mm"] == res.min_clearance_mm.tolist() and d["collision_free"] is True


@pytest.mark.parametrize(("preset", "count"), [("paper-2link", 1), ("paper-4link", 12), ("snake-3module", 2)])
def test_paper_avoidance_takes_every_module_length(preset, count):
    # the paper method's alternatives: one VP_1 for 2 links, base angles and bisector heights for 4, the two
    # base angles for 2m >= 6 links (Eqs. 8-9); follow_path with method="paper" and avoidance runs on each
    # (it raised "option(s) ['lv'] apply to the four-link module only" for 2 links, bisector_height for 6)
    from snakeik.ik.avoidance import paper_candidates

    robot = snakeik.preset(preset)
    q = np.linspace(np.zeros(robot.n), np.full(robot.n, 0.4), 4)
    via = np.asarray(snakeik.fk(robot, q))
    cands = paper_candidates(robot, via[1])
    assert len(cands) == count and cands.labels[0] == "eq4"
    assert np.all(np.isfinite(cands.error_mm))  # (the faithful method may miss a reachable target by mm)
    obstacle = Spheres(via[1:2] + np.array([0.0, 0.0, 15.0]), np.array([5.0]))
    res = follow_path(robot, via, obstacle, method="paper", avoid=True)
    assert res.q.shape == (4, robot.n) and np.all(np.isfinite(res.q))


@pytest.mark.parametrize("preset", ["snake-3module", "snake-4module"])
def test_avoidance_paths_on_2n_link_modules(preset):
    # exact avoidance on 6 and 8 links: candidates are the exact 2n-link solver's members (closest to the
    # previous configuration and to seeded references); every via-point is reached, and where a member
    # clears the organ the chosen one does
    robot = snakeik.preset(preset)
    q = np.linspace(np.zeros(robot.n), np.full(robot.n, 0.35), 5)
    via = np.asarray(snakeik.fk(robot, q))
    closest = snakeik.solve(robot, via[2], reference=q[1]).q
    organ = Spheres(np.asarray(snakeik.fk_joints(robot, closest))[robot.n // 2][None], np.array([4.0]))
    res = follow_path(robot, via, organ, method="exact", avoid=True, link_radius=1.0)
    tips = np.asarray(snakeik.fk(robot, res.q))
    np.testing.assert_allclose(tips, via, atol=1e-6)
    clr = check_collisions(robot, res.q, organ, link_radius=1.0).min_clearance_mm
    assert np.all(clr > 0.0)
    from snakeik.ik.avoidance import exact_candidates

    cands = exact_candidates(robot, via[2], reference=q[1])
    assert len(cands) > 10 and np.allclose(cands.q[0], closest)
