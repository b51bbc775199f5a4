"""The users of the bound solver (issue #22): what they solve equals what snakeik.solve answers.

Teleop, solve_path and follow-the-lead solve through one :class:`snakeik.ik.Solver` built once instead
of calling :func:`snakeik.solve` per tick/target/state.  Here each one's IK answers are recomputed with
plain :func:`snakeik.solve` calls on the same targets and references.

Tolerances: both sides run the same exact solver on the same inputs; they may differ only where the
world -> base map is written differently (``(t - o) @ R`` against a per-component rotation), i.e. in
the last bits of a ~100 mm target (~1e-14 mm), which moves joint angles by orders of magnitude less
than 1e-9 rad away from singular targets (targets here are generic: random configurations' tips).
Besides, the reached goals are checked against forward kinematics (a value from outside the solver).
"""

from __future__ import annotations

import numpy as np
import pytest

import snakeik
from snakeik.ik.bound_solver import Solver
from snakeik.ik.tracking import solve_path
from snakeik.model.tolerances import EXACT_TOL_MM
from snakeik.motion.follow.lead import solve_lead
from snakeik.motion.teleop import Teleop

Q_TOL = 1e-9  # rad
MM_TOL = 1e-9  # mm


def _pose(angle: float, offset: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    T[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]  # about y: the base axis tilts
    T[:3, 3] = offset
    return T


def _robots() -> dict[str, snakeik.Robot]:
    r4 = snakeik.preset("paper-4link")
    tight = r4._replaced(limits=[[-1.0, 1.0]] * 4)  # ranges narrower than a full turn
    return {
        "paper-4link": r4,
        "paper-2link": snakeik.preset("paper-2link"),
        "4link-based": r4.with_base(_pose(0.7, (10.0, -5.0, 3.0))),
        # base pose + narrow ranges: the targets the old Teleop path put in the wrong frame
        "4link-based-limits": tight.with_base(_pose(-0.4, (-8.0, 4.0, 12.0))),
        "8link": snakeik.preset("snake-4module"),
    }


def _targets(robot: snakeik.Robot, seed: int, count: int = 6) -> np.ndarray:
    """Tips of random in-range configurations, some pushed out of reach (x 1.3)."""
    rng = np.random.default_rng(seed)
    lim = np.asarray(robot.limits)
    q = rng.uniform(0.9 * lim[:, 0], 0.9 * lim[:, 1], (count, robot.n))
    scale = np.where(np.arange(count) % 3 == 2, 1.3, 1.0)[:, None]
    return snakeik.fk(robot, q) * scale


@pytest.mark.parametrize("name", list(_robots()))
@pytest.mark.parametrize("reference", ["goal", "command"])
def test_teleop_goal_is_snakeik_solve(name, reference):
    robot = _robots()[name]
    tele = Teleop(robot, reference=reference)
    reached = 0
    for k, target in enumerate(_targets(robot, seed=len(name))):
        for _ in range(3 if k % 2 else 1):  # some targets held for a few ticks (goal reused as reference)
            ref = tele.last.goal if reference == "goal" else tele.q
            want = snakeik.solve(robot, target, reference=ref, bounded=True)  # the tick's IK
            tele.step(target)
            got = tele.last
            np.testing.assert_allclose(got.goal, want.q, rtol=0, atol=Q_TOL)
            assert got.reachable == bool(float(want.error_mm) <= EXACT_TOL_MM)
            assert got.error_mm == pytest.approx(0.0 if got.reachable else float(want.error_mm), abs=MM_TOL)
            if got.reachable:  # the goal reaches the target by forward kinematics
                reached += 1
                assert np.linalg.norm(snakeik.fk(robot, got.goal) - target) <= 1e-6
    assert reached > 0


@pytest.mark.parametrize("name", ["paper-4link", "4link-based-limits"])
def test_teleop_unreachable_goal_is_the_nearest_configuration_of_snakeik_solve(name):
    robot = _robots()[name]
    target = snakeik.fk(robot, np.full(robot.n, 0.3)) * 2.0  # twice as far: out of reach
    tele = Teleop(robot)
    want = snakeik.solve(robot, target, reference=np.zeros(robot.n), bounded=True)
    tele.step(target)
    assert not tele.reachable and not bool(want.success)
    np.testing.assert_allclose(tele.last.goal, want.q, rtol=0, atol=Q_TOL)
    assert tele.error_mm == pytest.approx(float(want.error_mm), abs=MM_TOL)
    # the error is the distance from the goal's tip (forward kinematics) to the target
    assert tele.error_mm == pytest.approx(
        float(np.linalg.norm(snakeik.fk(robot, tele.last.goal) - target)), abs=1e-9
    )


def test_solve_path_greedy_is_a_chain_of_snakeik_solves():
    robot = snakeik.preset("snake-3module")  # 6 links: tracked greedily (no sampled family)
    rng = np.random.default_rng(11)
    qs = np.linspace(rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), 12)
    pts = snakeik.fk(robot, qs)
    pts[7] *= 1.4  # one unreachable target
    for ref in (None, qs[0]):
        sol = solve_path(robot, pts, reference=ref)
        assert sol.planner == "greedy"
        prev = ref
        for t in range(len(pts)):
            want = (
                snakeik.solve(robot, pts[t], reference=prev)
                if prev is not None
                else snakeik.solve(robot, pts[t])
            )
            np.testing.assert_allclose(sol.result.q[t], want.q, rtol=0, atol=Q_TOL)
            prev = np.asarray(want.q)
        ok = np.asarray(sol.result.success)
        assert ok.sum() == len(pts) - 1 and not ok[7]


@pytest.mark.parametrize("criterion", ["closest", "limits"])
def test_solve_lead_with_a_bound_solver_is_snakeik_solve_on_the_moved_lead(criterion):
    lead = snakeik.preset("paper-4link")
    ik = Solver(lead, "exact", criterion=criterion)
    rng = np.random.default_rng(5)
    for k in range(6):
        T = _pose(rng.uniform(-1, 1), tuple(rng.uniform(-30, 30, 3)))
        moved = lead.with_base(T)  # the lead on its base pose: an independent route to the same IK
        target = snakeik.fk(moved, rng.uniform(-1.5, 1.5, 4)) * (1.3 if k == 4 else 1.0)
        ref = rng.uniform(-1, 1, 4)
        got = solve_lead(lead, T, target, ref, criterion=criterion, obstacles=None, link_radius=3.0, ik=ik)
        want = snakeik.solve(moved, target, criterion=criterion, reference=ref)
        plain = solve_lead(lead, T, target, ref, criterion=criterion, obstacles=None, link_radius=3.0)
        np.testing.assert_allclose(got.q, want.q, rtol=0, atol=Q_TOL)
        assert got.error_mm == pytest.approx(float(want.error_mm), abs=MM_TOL)
        assert got.status == int(want.status)
        np.testing.assert_array_equal(got.q, plain.q)  # the same solve with and without the bound solver
