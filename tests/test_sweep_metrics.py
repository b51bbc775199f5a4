"""Sweep metrics, target grids and the Pareto front (issue #17): each function on its own."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.sweep import metrics as M
from snakeik.sweep.designs import Design
from snakeik.sweep.pareto import pareto_mask
from snakeik.sweep.targets import TargetGrid, box_grid, joint_grid_targets, sphere_grid, subsample

ROBOT = snakeik.preset("paper-4link")
RNG = np.random.default_rng(17)
Q = RNG.uniform(-3, 3, (60, 4))
REACHABLE = snakeik.fk(ROBOT, Q)  # reachable by construction
FAR = np.array([[400.0, 0.0, 0.0], [0.0, 300.0, 10.0]])  # beyond the 128.24 mm reach


def test_reachable_fraction_counts_exact_reach() -> None:
    assert M.reachable_fraction(ROBOT, REACHABLE) == 1.0
    assert M.reachable_fraction(ROBOT, FAR) == 0.0
    assert M.reachable_fraction(ROBOT, np.vstack([REACHABLE[:2], FAR])) == 0.5
    r = M.solve_reach(ROBOT, REACHABLE)
    assert r.reached.all() and (r.stage == 0).all() and (r.error_mm <= 1e-6).all()
    np.testing.assert_allclose(snakeik.fk(ROBOT, r.q), REACHABLE, atol=1e-6)


def test_insertion_stage_extends_reach() -> None:
    d = Design(insertion_travel_mm=50.0)
    shifted = REACHABLE + np.array([50.0, 0.0, 0.0])  # only reachable with the stage pushed 50 mm in
    stages = [d.robot(s) for s in d.stage_positions(2)]
    assert M.reachable_fraction(stages[0], shifted) < 1.0
    r = M.solve_reach(stages, shifted)
    assert r.fraction == 1.0 and set(r.stage.tolist()) <= {0, 1} and (r.stage == 1).any()


def test_clearance_fraction() -> None:
    none = snakeik.Spheres(np.zeros((0, 3)), np.zeros(0))
    assert M.clearance_fraction(ROBOT, REACHABLE, none, clearance_mm=1.0, link_radius=3.0) == 1.0
    engulf = snakeik.Spheres([[0.0, 0.0, 0.0]], [500.0])  # the whole robot inside one organ
    assert M.clearance_fraction(ROBOT, REACHABLE, engulf, clearance_mm=0.0, link_radius=3.0) == 0.0
    organ = snakeik.Spheres([[60.0, 20.0, 30.0]], [12.0])
    fr = [
        M.clearance_fraction(ROBOT, REACHABLE, organ, clearance_mm=c, link_radius=3.0, samples=16)
        for c in (0.0, 5.0, 20.0)
    ]
    assert 1.0 >= fr[0] >= fr[1] >= fr[2]  # a larger clearance is harder to keep
    with pytest.raises(ValueError, match="clearance_mm"):
        M.clearance_fraction(ROBOT, REACHABLE, organ, clearance_mm=-1.0, link_radius=3.0)


def test_theta1_measure_and_dexterity() -> None:
    from snakeik.ik.exact import feasible_theta1_intervals

    p = REACHABLE[0]
    iv = feasible_theta1_intervals(ROBOT, p)
    assert M.theta1_measure(ROBOT, p) == pytest.approx(float(np.sum(iv[:, 1] - iv[:, 0])))
    assert M.theta1_measure(ROBOT, FAR[0]) == 0.0
    tight = Design(joint_limit_rad=0.5).robot()
    assert M.theta1_measure(tight, p) <= 1.0 + 1e-12  # inside joint 1's [-0.5, 0.5]
    lo = M.dexterity_fraction(ROBOT, REACHABLE, min_interval_rad=0.1)
    hi = M.dexterity_fraction(ROBOT, REACHABLE, min_interval_rad=3.0)
    assert 1.0 >= lo >= hi >= 0.0
    measures = [M.theta1_measure(ROBOT, t) for t in REACHABLE]
    assert hi == pytest.approx(np.mean(np.array(measures) >= 3.0))
    assert (
        M.dexterity_fraction(snakeik.preset("paper-2link"), [[40.0, 20.0, 5.0]], min_interval_rad=0.1) == 0.0
    )


def test_manipulability_is_yoshikawa() -> None:
    J = snakeik.jacobian(ROBOT, Q)
    expected = np.sqrt(np.linalg.det(J @ J.swapaxes(-1, -2)))
    np.testing.assert_allclose(M.manipulability(ROBOT, Q), expected, rtol=1e-9)
    assert M.manipulability(ROBOT, np.zeros(4)) == pytest.approx(0.0, abs=1e-6)  # straight: singular
    two = snakeik.preset("paper-2link")
    J2 = snakeik.jacobian(two, Q[:, :2])
    np.testing.assert_allclose(
        M.manipulability(two, Q[:, :2]), np.sqrt(np.linalg.det(J2.swapaxes(-1, -2) @ J2)), rtol=1e-9
    )


def test_max_static_torque_matches_the_torque_model() -> None:
    from snakeik.dynamics import gravity_torques
    from snakeik.model.mass import MassModel

    assert M.torque_model_missing() is None
    mass = MassModel(tube_outer_radius_mm=2.0)
    tau = M.max_static_torque(ROBOT, Q, mass=mass)
    np.testing.assert_array_equal(tau, np.abs(gravity_torques(ROBOT, Q, mass=mass)).max(axis=0))
    assert tau[0] == pytest.approx(
        0.0, abs=1e-12
    )  # joint 1 turns about the vertical: gravity needs no torque
    assert (tau[1:] > 0).all()
    np.testing.assert_array_equal(M.max_static_torque(ROBOT, Q, gravity_mm_s2=(0, 0, 0)), np.zeros(4))
    heavier = M.max_static_torque(ROBOT, Q, mass=Design(link_radius_mm=4.0).mass_model())
    assert (
        heavier[1:] > M.max_static_torque(ROBOT, Q, mass=Design(link_radius_mm=2.0).mass_model())[1:]
    ).all()


# --------------------------------------------------------------------- target grids
def test_target_grids() -> None:
    g = box_grid([0, 0, 0], [10, 20, 30], (2, 3, 4))
    assert (
        g.shape == (24, 3) and g.min(axis=0).tolist() == [0, 0, 0] and g.max(axis=0).tolist() == [10, 20, 30]
    )
    s = sphere_grid([5, 5, 5], 10.0, (11, 11, 11))
    assert len(s) > 0 and (np.linalg.norm(s - 5, axis=1) <= 10 + 1e-9).all()
    assert [5.0, 5.0, 15.0] in s.tolist()  # the grid point on the surface counts
    ws = joint_grid_targets("paper-4link", 3, -3.0, 3.0)
    assert ws.shape == (81, 3)
    np.testing.assert_allclose(ws[0], snakeik.fk(ROBOT, [-3.0] * 4))
    paper = joint_grid_targets("paper-4link", 21, -3.0, 3.0)  # the paper's Table 4 grid, 21^4 targets
    assert paper.shape == (194_481, 3)
    a, b = subsample(paper, 100, 5), subsample(paper, 100, 5)
    assert len(a) == 100 and np.array_equal(a, b) and not np.array_equal(a, subsample(paper, 100, 6))
    grid = TargetGrid(kind="points", points=((1.0, 2.0, 3.0),))
    assert grid.targets().tolist() == [[1.0, 2.0, 3.0]] and not grid.targets().flags.writeable
    with pytest.raises(ValueError, match="lo must be <= hi"):
        box_grid([1, 0, 0], [0, 1, 1], (2, 2, 2))


# --------------------------------------------------------------------- Pareto
def test_pareto_examples() -> None:
    v = [[0.9, 1.0], [0.8, 0.5], [0.7, 0.6], [0.9, 1.0], [math.nan, 0.1]]
    assert pareto_mask(v, [True, False]).tolist() == [True, True, False, True, False]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6), st.integers(0, 6)), min_size=1, max_size=40),
    st.lists(st.booleans(), min_size=3, max_size=3),
)
def test_pareto_front_is_exactly_the_undominated(rows: list[tuple[int, int, int]], up: list[bool]) -> None:
    v = np.array(rows, dtype=float)
    front = pareto_mask(v, up)
    g = v * np.where(up, 1, -1)

    def dominates(a: np.ndarray, b: np.ndarray) -> bool:
        return bool((a >= b).all() and (a > b).any())

    for i in range(len(v)):
        beaten = any(dominates(g[j], g[i]) for j in range(len(v)))
        assert front[i] == (not beaten)
