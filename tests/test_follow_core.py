"""The compiled follow-the-lead step (``cpp/src/follow.cpp``, ``snakeik._core.FollowLead``).

Checked against a second formulation of every part: the numpy via-point rule (``tests/oracle_follow.py``),
``snakeik.fk_frames`` of the robot with its stage moved, ``shift_modules`` and the lead's bound ``Solver``;
and against the geometry of follow-the-lead itself (the body on the tip's trace while the modules leaving
the stage are straight), on 12-module snakes with leads of 1-4 modules (2, 4, 6 and 8 links).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracle_follow import chord_gap, first_crossing, gap_in_frame, surface_gap

import snakeik
from snakeik.model.angles import wrap_angle
from snakeik.motion.curves import arc_length, catmull_rom
from snakeik.motion.follow import module_length, plan_follow, shift_modules
from snakeik.motion.follow.lead import follow_core, lead_gap
from snakeik.motion.follow.plan import LEAD_CHORD_FRACTION

TOL_MM = 1e-6
N_MODULES = 12


def wavy_path(length_mm: float, seed: int, amplitude_mm: float = 35.0) -> np.ndarray:
    """A smooth path from the origin (on the stage axis) along +X with seeded side-to-side waves, mm."""
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, length_mm, 12)
    side = rng.uniform(-amplitude_mm, amplitude_mm, (12, 2)) * np.minimum(x / 200.0, 1.0)[:, None]
    return catmull_rom(np.c_[x, side], 30, start_tangent=[1.0, 0.0, 0.0])


def snake_and_core(lead_modules: int, path: np.ndarray, criterion: str = "closest"):
    robot = snakeik.Robot.from_modules(N_MODULES)
    L = module_length(robot)
    lpm = robot.links_per_module
    lead = robot.sub_chain(robot.n - lead_modules * lpm, robot.n)
    gap = lead_gap(lead, lead_modules, LEAD_CHORD_FRACTION * lead_modules * L)
    ik = snakeik.ik.Solver(lead, "exact", criterion=criterion)
    core = follow_core(
        robot, path, arc_length(path), lead_modules=lead_modules, module_length_mm=L, gap=gap, ik=ik
    )
    oracle_gap = surface_gap(gap.a1, gap.a2) if lead_modules == 1 else chord_gap(gap.radius_mm)
    return robot, L, lead, ik, core, oracle_gap


@pytest.mark.parametrize("lead_modules", [1, 2, 3, 4])
def test_a_module_step_is_the_shift_the_lead_frame_the_via_point_and_the_bound_solver(lead_modules):
    path = wavy_path(1900.0, seed=lead_modules)
    cum = arc_length(path)
    robot, L, lead, ik, core, gap = snake_and_core(lead_modules, path)
    assert core.kind == (2 if lead.n >= 6 else 0)
    lb = robot.n - lead.n
    s, q, u = -N_MODULES * L, np.zeros(robot.n), 0.0
    steps = 0
    while True:
        found, s_new, q_new, point, arc, err, status = core.step(s, q, u)
        # the same step by its parts, each from outside the core's step
        q_shift = shift_modules(q, lead_modules)
        T = snakeik.fk_frames(robot.with_insertion(s + lead_modules * L), q_shift)[lb]
        np.testing.assert_allclose(core.lead_frame(s + lead_modules * L, q_shift), T, rtol=0, atol=1e-9)
        hit = first_crossing(path, cum, u, gap_in_frame(gap, T))
        assert found == (hit is not None)
        if not found:
            assert s_new == s and np.array_equal(q_new, q)  # nothing moves at the path's end
            break
        np.testing.assert_allclose(point, hit[0], rtol=0, atol=1e-9)
        assert abs(arc - hit[1]) < 1e-9
        assert s_new == pytest.approx(s + lead_modules * L, abs=1e-12)
        np.testing.assert_array_equal(q_new[:lb], q_shift[:lb])
        res = ik((np.asarray(point) - T[:3, 3]) @ T[:3, :3], reference=q[lb:])
        assert np.abs(wrap_angle(q_new[lb:] - res.q)).max() < 1e-9
        assert int(status) == int(res.status) and err == pytest.approx(float(res.error_mm), abs=1e-9)
        assert status == int(snakeik.Status.REACHED) and err < TOL_MM
        # the lead's tip is on the via-point (world frame)
        tip = snakeik.fk(robot.with_insertion(s_new), q_new)
        assert np.linalg.norm(tip - point) < TOL_MM
        s, q, u = s_new, q_new, arc
        steps += 1
    assert steps >= N_MODULES // lead_modules  # at least until inserted by its own length


@pytest.mark.parametrize("lead_modules", [1, 2, 3, 4])
def test_twelve_modules_follow_the_tip_exactly_while_the_stage_feeds_straight_modules(lead_modules):
    """Module boundaries of step t sit where those lead_modules ahead were at step t - 1 (full frames),
    for every transition whose modules leaving the stage are straight (docs/follow_the_lead.md)."""
    path = wavy_path(1900.0, seed=10 + lead_modules)
    robot = snakeik.Robot.from_modules(N_MODULES)
    plan = plan_follow(robot, path, lead_modules=lead_modules)
    keys = np.flatnonzero(plan.is_key)
    P = plan.module_points()[keys]
    exact = 0
    for t in range(1, len(keys)):
        leaving = plan.q[keys[t - 1], : lead_modules * robot.links_per_module]
        if np.any(leaving != 0.0):
            continue
        np.testing.assert_allclose(P[t, :-lead_modules], P[t - 1, lead_modules:], rtol=0, atol=TOL_MM)
        exact += 1
    assert exact >= N_MODULES // lead_modules  # every transition while the snake is inserted by its length
    assert plan.ik_error_mm[keys].max() < TOL_MM
    assert (plan.status == snakeik.Status.REACHED).all()
    np.testing.assert_allclose(plan.tip[keys[1:]], plan.target[keys[1:]], rtol=0, atol=TOL_MM)


@pytest.mark.parametrize("interpolation", ["replay", "track", "joint"])
def test_sub_steps_solve_the_lead_as_the_module_steps_do(interpolation):
    path = wavy_path(1300.0, seed=3)
    robot = snakeik.Robot.from_modules(N_MODULES)
    plan = plan_follow(robot, path, step_mm=64.12 / 4, interpolation=interpolation)
    solved = np.isfinite(plan.target_arc) & (plan.target_arc > 0)
    assert solved[plan.is_key][1:].all()
    if interpolation == "joint":
        assert not solved[~plan.is_key].any()
        np.testing.assert_allclose(plan.target[~plan.is_key], plan.tip[~plan.is_key], rtol=0, atol=1e-9)
    else:
        assert solved.sum() == plan.n_states - 1
        np.testing.assert_allclose(plan.tip[solved], plan.target[solved], rtol=0, atol=TOL_MM)
        assert np.all(np.diff(plan.target_arc[solved]) > 0)  # via-points move forward along the path
    # the joints of every state are fk_joints of the robot with its stage at that state's insertion
    for i in range(0, plan.n_states, 7):
        ref = snakeik.fk_joints(robot.with_insertion(plan.insertion[i]), plan.q[i])
        np.testing.assert_allclose(plan.joints[i], ref, rtol=0, atol=1e-9)


def test_a_lead_with_narrow_limits_uses_the_core_search_and_stays_inside():
    base = snakeik.Robot.from_modules(N_MODULES)
    limits = np.tile([-1.2, 1.2], (base.n, 1))
    robot = snakeik.Robot(a=base.a, alpha=base.alpha, limits=limits, links_per_module=2, name="limited")
    path = wavy_path(1300.0, seed=5, amplitude_mm=20.0)
    plan = plan_follow(robot, path, lead_modules=2, criterion="limits")
    assert plan.n_steps >= 4
    assert np.all(plan.q >= -1.2) and np.all(plan.q <= 1.2)
    keys = np.flatnonzero(plan.is_key)[1:]
    reached = plan.status[keys] == snakeik.Status.REACHED
    assert reached.any()
    assert plan.ik_error_mm[keys][reached].max() < TOL_MM
    # the core's search chose them: the same as the bound Solver of the lead with that criterion
    lead = robot.sub_chain(robot.n - 4, robot.n)
    ik = snakeik.ik.Solver(lead, "exact", criterion="limits")
    lb = robot.n - 4
    for i, k in enumerate(keys):
        T = snakeik.fk_frames(robot.with_insertion(plan.insertion[k]), plan.q[k])[lb]
        prev = plan.q[np.flatnonzero(plan.is_key)[i], lb:]
        res = ik((plan.target[k] - T[:3, 3]) @ T[:3, :3], reference=prev)
        assert np.abs(wrap_angle(plan.q[k, lb:] - res.q)).max() < 1e-9


def test_clearance_leads_find_via_points_in_the_core_and_solve_in_python():
    path = wavy_path(1300.0, seed=7)
    robot, L, lead, _ik, _core, gap = snake_and_core(2, path, criterion="closest")
    none = follow_core(
        robot, path, arc_length(path), lead_modules=2, module_length_mm=L,
        gap=lead_gap(lead, 2, LEAD_CHORD_FRACTION * 2 * L), ik=None,
    )  # fmt: skip
    assert none.kind == 3
    q = np.zeros(robot.n)
    found, q2, point, _arc, _err, _status = none.solve_at(-N_MODULES * L + 2 * L, q, 0.0)
    assert found and np.array_equal(q2, q)  # no IK: the angles stay
    T = none.lead_frame(-N_MODULES * L + 2 * L, q)
    hit = first_crossing(path, arc_length(path), 0.0, gap_in_frame(gap, T))
    np.testing.assert_allclose(point, hit[0], rtol=0, atol=1e-9)
    spheres = snakeik.Spheres(centers=[[100.0, 40.0, 0.0]], radii=[10.0])
    plan = plan_follow(robot, path, lead_modules=2, criterion="clearance", obstacles=spheres)
    keys = np.flatnonzero(plan.is_key)[1:]
    assert plan.ik_error_mm[keys].max() < TOL_MM


def test_via_point_search_from_any_arc_and_frame_matches_numpy():
    """Random lead frames and start arcs (inside, on and past the path's ends)."""
    rng = np.random.default_rng(2)
    path = wavy_path(900.0, seed=9)
    cum = arc_length(path)
    for lead_modules in (1, 2):
        robot, L, _lead, _ik, core, gap = snake_and_core(lead_modules, path)
        for _ in range(300):
            s = rng.uniform(-N_MODULES * L, 300.0)
            q = rng.uniform(-0.5, 0.5, robot.n)
            T = core.lead_frame(s, q)
            u = float(rng.choice([rng.uniform(-5, cum[-1] + 5), 0.0, cum[-1], cum[rng.integers(len(cum))]]))
            found, point, arc = core.crossing(T, u)
            hit = first_crossing(path, cum, u, gap_in_frame(gap, T))
            assert found == (hit is not None)
            if found:
                np.testing.assert_allclose(point, hit[0], rtol=0, atol=1e-9)
                assert abs(arc - hit[1]) < 1e-9


def test_core_follow_lead_bad_shapes_name_the_argument():
    import snakeik._core as _core
    from snakeik.model.native import core_chain

    robot = snakeik.Robot.from_modules(3)
    chain = core_chain(robot)
    path = np.zeros((5, 3))
    args = dict(
        kind=3, snake=chain, links_per_module=2, lead_modules=1, module_length=64.12, gap=0, gap_a1=11.0,
        gap_a2=53.12, gap_radius=0.0, path=path, cum=np.arange(5.0), tol_mm=1e-6, long_steps=3,
        criterion=_core.Criterion.CLOSEST, samples=0, short_model=None, short_limits=None, long_model=None,
    )  # fmt: skip
    with pytest.raises(ValueError, match="cum"):
        _core.FollowLead(**{**args, "cum": np.arange(4.0)})
    with pytest.raises(ValueError, match="lead_modules"):
        _core.FollowLead(**{**args, "lead_modules": 4})
    with pytest.raises(ValueError, match="short_model"):
        _core.FollowLead(**{**args, "kind": 0})
    core = _core.FollowLead(**args)
    with pytest.raises(ValueError, match="q must have 6 values"):
        core.step(0.0, np.zeros(5), 0.0)
    assert math.isfinite(core.lead_frame(0.0, np.zeros(6))[0, 3])
