"""The compiled search (``cpp/src/exact_search.cpp``: every criterion, samples, joint limits)
against the numpy candidate search it replaced (``tests/oracle_search.py``, until 0.3
``snakeik.ik.exact.search``): two implementations of one algorithm, compared at the tolerances of
``tests/agreement.py``, not bit for bit.

Per target: the same status; for targets both reach, the same configuration (q within ``Q_RAD``, or within
``FOLD_RAD`` at a fold of the self-motion, or a tie of the criterion's cost); for targets outside the limits,
both answers inside the limits with the same distance to within what 30 projected Levenberg-Marquardt steps
converge to (the nearest point *found*, an upper bound of the true one).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from agreement import FOLD_RAD, Q_RAD, angle_gap, at_fold
from oracle_search import solve_batch

import snakeik
from snakeik.ik.exact import native
from snakeik.ik.exact.model import exact_model
from snakeik.ik.exact.options import parse_options
from snakeik.ik.redundancy import criterion_cost, min_clearance

#: Criterion costs of two answers that are the same member to rounding, or equally good members: "closest"
#: is a distance in rad of a few ulp-accurate angles; "limits" adds 1e-9 x that distance (its tie-break).
COST_TIE = 1e-8
#: Distances of the nearest points found inside the limits: 30 projected LM steps from the same starts
#: converge to ~1e-5 mm on these modules; two arithmetics may stop at iterates that far apart.
NEAREST_MM = 1e-4

PAPER4 = snakeik.preset("paper-4link")
PAPER2 = snakeik.preset("paper-2link")


def _robot(base: snakeik.Robot, lo: float, hi: float) -> snakeik.Robot:
    return snakeik.Robot(a=base.a, alpha=base.alpha, limits=np.tile([lo, hi], (base.n, 1)), name="limited")


def _compare(
    robot: snakeik.Robot, targets: np.ndarray, criterion: str, samples=None, reference=None, obstacles=None
) -> None:
    robot = robot.at_origin()
    m = exact_model(robot)
    opts = parse_options(
        m, targets.shape[0], criterion=criterion, samples=samples, reference=reference, obstacles=obstacles
    )
    q_np = solve_batch(m, targets, opts, robot).q
    q_c, tip, err, status = native.solve_search(
        robot,
        targets,
        opts.reference,
        criterion,
        opts.samples,
        opts.tol_mm,
        opts.tracking,
        1,
        opts.centers,
        opts.radii,
        opts.link_radius,
    )
    err_np = np.linalg.norm(np.asarray(snakeik.fk(robot, q_np)) - targets, axis=1)
    np.testing.assert_allclose(tip, snakeik.fk(robot, q_c), atol=1e-9)
    np.testing.assert_array_equal(status == 0, err_np <= opts.tol_mm)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    assert np.all((q_c >= lo - 1e-12) & (q_c <= hi + 1e-12))
    ok = status == 0
    gap = angle_gap(q_c[ok], q_np[ok])
    ref = np.asarray(opts.reference)[ok]

    def cost_of(q: np.ndarray) -> np.ndarray:
        clr = None
        if criterion == "clearance":
            clr = min_clearance(robot, q, opts.centers, opts.radii, opts.link_radius)
        return criterion_cost(criterion, q, ref, m.limits, clr)

    cost = np.abs(cost_of(q_c[ok]) - cost_of(q_np[ok]))
    same = (gap <= Q_RAD) | (at_fold(q_c[ok], q_np[ok]) & (gap <= FOLD_RAD)) | (cost <= COST_TIE)
    bad = ~same
    assert not bad.any(), f"{int(bad.sum())} rows differ: q by {gap[bad].max()} rad, cost {cost[bad].max()}"
    np.testing.assert_allclose(err[~ok], err_np[~ok], atol=NEAREST_MM)


@pytest.mark.parametrize("half", [0.3, 1.0, 2.0])
@pytest.mark.parametrize("criterion", ["closest", "limits"])
def test_binding_limits_agree_with_the_numpy_search(half: float, criterion: str) -> None:
    rng = np.random.default_rng(int(10 * half) + len(criterion))
    robot = _robot(PAPER4, -half, half)
    inside = np.asarray(snakeik.fk(robot, rng.uniform(-half, half, (150, 4))))
    anywhere = np.asarray(snakeik.fk(robot, rng.uniform(-math.pi, math.pi, (150, 4))))
    targets = np.concatenate([inside, anywhere, anywhere[:30] * 1.4])  # and beyond reach
    _compare(robot, targets, criterion)
    _compare(robot, anywhere, criterion, reference=rng.uniform(-half, half, (150, 4)))


@pytest.mark.parametrize(
    ("criterion", "samples"), [("limits", None), ("limits", 7), ("closest", 16), ("closest", 1)]
)
def test_full_turn_criteria_and_samples_agree_with_the_numpy_search(criterion: str, samples) -> None:
    rng = np.random.default_rng(3 + (samples or 0))
    targets = np.asarray(snakeik.fk(PAPER4, rng.uniform(-math.pi, math.pi, (300, 4))))
    targets = np.concatenate([targets, targets[:40] * 1.5])
    _compare(PAPER4, targets, criterion, samples=samples)
    _compare(PAPER4, targets[:100], criterion, samples=samples, reference=rng.uniform(-3, 3, (100, 4)))


@pytest.mark.parametrize("half", [1.0, math.pi])
def test_clearance_agrees_with_the_numpy_search(half: float) -> None:
    rng = np.random.default_rng(21)
    robot = _robot(PAPER4, -half, half)
    targets = np.asarray(snakeik.fk(robot, rng.uniform(-half, half, (200, 4))))
    spheres = snakeik.Spheres(np.array([[60.0, 20.0, 0.0], [40.0, -30.0, 25.0]]), np.array([12.0, 8.0]))
    _compare(robot, targets, "clearance", obstacles=spheres)
    _compare(
        robot, targets[:80], "clearance", samples=16, obstacles=spheres, reference=rng.uniform(-1, 1, (80, 4))
    )
    one = snakeik.Spheres(np.array([[30.0, 0.0, 10.0]]), np.array([5.0]))
    _compare(_robot(PAPER2, -half, half), targets[:50, :] * 0.5, "clearance", obstacles=one)


def test_ranges_that_are_not_a_full_turn_about_zero_agree() -> None:
    # [0, 2 pi]: a full turn that does not hold [-pi, pi] (not binding; the representative moves)
    rng = np.random.default_rng(8)
    robot = _robot(PAPER4, 0.0, 2 * math.pi)
    targets = np.asarray(snakeik.fk(robot, rng.uniform(0, 2 * math.pi, (200, 4))))
    _compare(robot, targets, "closest")
    _compare(robot, targets, "closest", reference=rng.uniform(0, 6, (200, 4)))
    _compare(robot, targets, "limits")


@pytest.mark.parametrize("half", [1.0, math.pi])
def test_two_links_agree_with_the_numpy_search(half: float) -> None:
    rng = np.random.default_rng(11)
    robot = _robot(PAPER2, -half, half)
    targets = np.asarray(snakeik.fk(robot, rng.uniform(-math.pi, math.pi, (200, 2))))
    _compare(robot, targets, "limits")
    _compare(robot, targets + rng.normal(0.0, 1.0, targets.shape), "closest")


def test_solve_routes_limits_through_the_core_and_single_equals_batch() -> None:
    # snakeik.solve and the bound Solver answer from the core's search; a single call is a batch of one
    rng = np.random.default_rng(2)
    robot = _robot(PAPER4, -1.0, 1.0)
    targets = np.asarray(snakeik.fk(robot, rng.uniform(-1.0, 1.0, (40, 4))))
    for criterion in ("closest", "limits"):
        batch = snakeik.solve(robot, targets, criterion=criterion)
        assert batch.success.all()
        ik = snakeik.ik.Solver(robot, criterion=criterion)
        for i in range(0, 40, 7):
            one = snakeik.solve(robot, targets[i], criterion=criterion)
            np.testing.assert_array_equal(one.q, batch.q[i])
            bound = ik(targets[i])
            np.testing.assert_array_equal(bound.q, batch.q[i])
            assert bound.q.shape == (4,) and bound.error_mm.shape == ()
        np.testing.assert_array_equal(ik(targets).q, batch.q)
        threaded = snakeik.solve(robot, np.repeat(targets, 5, axis=0), criterion=criterion, threads=2)
        np.testing.assert_array_equal(threaded.q, np.repeat(batch.q, 5, axis=0))


def test_search_binding_checks_its_arrays() -> None:
    import snakeik._core as core

    robot = _robot(PAPER4, -1.0, 1.0).at_origin()
    model, lim = native.short_model(robot), native.short_limits(robot)
    ok = np.zeros((1, 3)), np.zeros((1, 4))
    none = np.empty((0, 3)), np.empty(0), 0.0
    limits = core.Criterion.LIMITS
    with pytest.raises(ValueError, match="targets must have 3 columns"):
        core.solve_short_search(model, lim, np.zeros((2, 2)), ok[1], limits, 0, 1e-6, False, *none)
    with pytest.raises(ValueError, match="reference must have 4 columns"):
        core.solve_short_search(model, lim, ok[0], np.zeros((1, 3)), limits, 0, 1e-6, False, *none)
    with pytest.raises(ValueError, match="samples must be >= 0"):
        core.solve_short_search(model, lim, ok[0], ok[1], limits, -1, 1e-6, False, *none)
    with pytest.raises(ValueError, match="radii must have 1 values"):
        core.solve_short_search(
            model, lim, ok[0], ok[1], limits, 0, 1e-6, False, np.zeros((1, 3)), np.zeros(2), 1.0
        )
    assert lim.grid_count == 6**4


@pytest.mark.parametrize("links", [4, 8])
def test_option_bounded_checks_its_type_and_changes_nothing_on_full_turns(links: int) -> None:
    robot = snakeik.preset("paper-4link" if links == 4 else "snake-4module")
    rng = np.random.default_rng(links)
    p = snakeik.fk(robot, rng.uniform(-2.0, 2.0, (200, links)))
    ref = rng.uniform(-2.0, 2.0, (200, links))
    a = snakeik.solve(robot, p, reference=ref)
    b = snakeik.solve(robot, p, reference=ref, bounded=True)
    np.testing.assert_array_equal(a.q, b.q)  # full-turn ranges: the option does nothing
    with pytest.raises(TypeError, match="bounded must be True or False"):
        snakeik.solve(robot, p[0], bounded=1)
    # binding limits: every FK target of an in-limit configuration reached inside the limits
    lim = np.tile([-0.5, 0.5], (links, 1))
    limited = snakeik.Robot(a=robot.a, alpha=robot.alpha, limits=lim, name="limited")
    q0 = rng.uniform(-0.5, 0.5, (200, links))
    res = snakeik.solve(limited, snakeik.fk(limited, q0), reference=q0 + 0.05, bounded=True)
    assert res.success.all()
    assert (np.abs(res.q) <= 0.5 + 1e-12).all()


@pytest.mark.parametrize("lim", [(-0.3, 0.3), (-1.0, 1.0), (-2.0, 2.0), (-0.2, 1.1), (0.5, 2.5)])
def test_bounded_search_reaches_every_target_with_a_solution_inside_the_limits(
    lim: tuple[float, float],
) -> None:
    # option bounded (4 links): no sample floor, no midpoints, a coarser theta2 bisection -- the candidates
    # still hold a solution of every target that has one inside the limits (every in-limit arc of the
    # self-motion ends at a limit crossing or a feasible-set end), far references or not
    base = snakeik.preset("paper-4link")
    limits = np.tile(lim, (4, 1))
    robot = snakeik.Robot(a=base.a, alpha=base.alpha, limits=limits, name="limited")
    rng = np.random.default_rng(int(100 * (lim[1] - lim[0])))
    q0 = rng.uniform(lim[0], lim[1], (500, 4))
    p = snakeik.fk(robot, q0)
    res = snakeik.solve(robot, p, reference=rng.uniform(-3.0, 3.0, (500, 4)), bounded=True)
    assert res.success.all()
    assert ((res.q >= limits[:, 0] - 1e-12) & (res.q <= limits[:, 1] + 1e-12)).all()
    assert (np.linalg.norm(snakeik.fk(robot, res.q) - p, axis=-1) <= 1e-6).all()
