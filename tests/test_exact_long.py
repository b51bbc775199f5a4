"""Exact IK of 2n-link lead modules (snakeik.ik.exact.long): held-out-style evidence.

Targets are FK of random configurations (seeded, drawn here, never tuned), edge-of-reach
(straight snakes), on-axis and folded ones; unreachable ones beyond the closed-form
workspace.  The quick variant runs 2,000 targets per module; ``SNAKEIK_SLOW=1`` runs 20,000.
"""

from __future__ import annotations

import math

import numpy as np
import oracle_long
import pytest
from agreement import assert_same_configuration, one_ulp_down, one_ulp_up
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.ik.exact.long import solve_long
from snakeik.ik.exact.long_model import long_model, long_unsupported_reason
from snakeik.ik.exact.solver import solve_exact_single as solve_long_single
from snakeik.model.angles import wrap_angle

MODULES = {6: "snake-3module", 8: "snake-4module", 12: "snake-6module"}
TOL_MM = 1e-6


def _targets(robot: snakeik.Robot, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """FK of random configurations plus straight (edge of reach), on-axis and folded ones (mm)."""
    rng = np.random.default_rng(seed)
    k = n // 4
    q = rng.uniform(-math.pi, math.pi, (n - 3 * k, robot.n))
    straight = np.zeros((k, robot.n))
    straight[:, 0] = rng.uniform(-math.pi, math.pi, k)  # |p| = full reach
    folded = rng.choice([-math.pi + 1e-9, math.pi - 1e-9, 0.0], size=(k, robot.n))
    folded += rng.normal(0.0, 1e-3, folded.shape) * (rng.random(folded.shape) < 0.5)
    qs = np.concatenate([q, straight, folded])
    p = snakeik.fk(robot, qs)
    m = long_model(robot)
    # on the base axis: x = y = 0, |z| up to the reach (hypot(a1, z) <= sum a[1:])
    zmax = math.sqrt(m.reach1**2 - m.a1**2)
    axis = np.zeros((k, 3))
    axis[:, 2] = rng.uniform(-zmax, zmax, k)
    return np.concatenate([p, axis]), qs


@pytest.mark.parametrize(
    "name, why",
    [
        ("paper-4link", "4-link exact solver"),
        ("paper-2link", "4-link exact solver"),
    ],
)
def test_refuses_short_modules_naming_the_solver(name: str, why: str) -> None:
    msg = long_unsupported_reason(snakeik.preset(name))
    assert msg is not None and why in msg


def test_refusals_name_the_condition_and_the_alternative() -> None:
    base = snakeik.preset("snake-3module")
    cases = {
        "odd": snakeik.Robot(a=[11, 53.12, 11, 53.12, 11, 53.12, 11], alpha=[-1.5707963267948966] * 7),
        "d": snakeik.Robot(a=base.a, alpha=base.alpha, d=[0, 1, 0, 0, 0, 0]),
        "twist": snakeik.Robot(a=base.a, alpha=[-1.5, 1.5707963267948966] * 3),
        "fold": snakeik.Robot(a=[1, 100, 1, 2, 1, 2], alpha=base.alpha),
        "tail": snakeik.Robot(a=[11, 53.12, 11, 20, 20, 53.12], alpha=base.alpha),
    }
    words = {"odd": "even number", "d": "d = 0", "twist": "twists", "fold": "foldable", "tail": "a_4 != a_5"}
    for key, robot in cases.items():
        msg = long_unsupported_reason(robot)
        assert msg is not None and words[key] in msg and "dls" in msg, (key, msg)
    for name in ("snake-3module", "snake-4module", "snake-6module", "table1-3module", "table1-5module"):
        assert long_unsupported_reason(snakeik.preset(name)) is None


def _check_reached(robot: snakeik.Robot, n: int, seed: int) -> None:
    p, _ = _targets(robot, n, seed)
    res = solve_long(robot, p)
    err = np.linalg.norm(snakeik.fk(robot, res.q) - p, axis=-1)
    assert res.success.all(), f"{(~res.success).sum()} of {n} missed; worst {err.max():.3g} mm"
    assert err.max() <= TOL_MM
    assert np.allclose(res.error_mm, err, atol=1e-12)
    assert (res.q >= -math.pi).all() and (res.q < math.pi).all()
    assert (res.status == snakeik.Status.REACHED).all()


@pytest.mark.parametrize("links", sorted(MODULES))
def test_fk_targets_all_reached_quick(links: int) -> None:
    _check_reached(snakeik.preset(MODULES[links]), 2000, seed=links)


@pytest.mark.slow
@pytest.mark.parametrize("links", sorted(MODULES))
def test_fk_targets_all_reached_full(links: int) -> None:
    _check_reached(snakeik.preset(MODULES[links]), 20000, seed=100 + links)


@pytest.mark.parametrize("links", sorted(MODULES))
def test_unreachable_targets_flagged_with_exact_distance(links: int) -> None:
    robot = snakeik.preset(MODULES[links])
    m = long_model(robot)
    rng = np.random.default_rng(7 + links)
    # points of the boundary (straight snakes aimed anywhere), pushed out by a known gap
    d = rng.normal(size=(600, 3))
    phi = rng.uniform(-math.pi, math.pi, 600)
    c = np.stack([m.a1 * np.cos(phi), m.a1 * np.sin(phi), np.zeros(600)], axis=-1)  # O_1 circle
    u = np.stack([np.cos(phi), np.sin(phi), np.zeros(600)], axis=-1)
    v = np.tile([0.0, 0.0, 1.0], (600, 1))
    ang = rng.uniform(-math.pi / 2, math.pi / 2, 600)
    dirn = np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v  # in the meridian half-plane, outward
    gap = np.concatenate([np.full(200, 1e-3), rng.uniform(0.01, 50, 200), rng.uniform(50, 1e4, 200)])
    p = c + (m.reach1 + gap)[:, None] * dirn
    del d
    res = solve_long(robot, p)
    assert (res.status == snakeik.Status.UNREACHABLE).all()
    np.testing.assert_allclose(res.error_mm, gap, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(res.extras["workspace_gap_mm"], gap, rtol=1e-12, atol=1e-9)
    # the nearest point is on the workspace boundary and FK of q
    np.testing.assert_allclose(res.extras["nearest_point"], snakeik.fk(robot, res.q), atol=1e-9)


@pytest.mark.parametrize("links", [6, 8])
def test_batch_equals_loop_of_single_calls(links: int) -> None:
    # one target is a batch of one through the same compiled function: row i, bit for bit
    robot = snakeik.preset(MODULES[links])
    p, _ = _targets(robot, 120, seed=3 * links)
    rng = np.random.default_rng(links)
    ref = rng.uniform(-1.0, 1.0, (p.shape[0], robot.n))
    batch = solve_long(robot, p, reference=ref)
    threaded = solve_long(robot, p, reference=ref, threads=2)
    np.testing.assert_array_equal(threaded.q, batch.q)
    for i in range(p.shape[0]):
        one = solve_long_single(robot, p[i], reference=ref[i])
        assert one.q.shape == (robot.n,) and one.error_mm.shape == ()
        assert bool(one.success) == bool(batch.success[i])
        np.testing.assert_array_equal(one.q, batch.q[i])


@pytest.mark.parametrize("links", [6, 8, 12])
def test_compiled_closest_equals_the_numpy_search(links: int) -> None:
    # two implementations of one algorithm: the compiled core (what solve_long calls) and the numpy
    # rows of tests/oracle_long.py (the solver before the core), compared at the tolerances of
    # tests/agreement.py, not bit for bit (their sin/cos/atan2 may come from different libraries): the
    # same status everywhere, the same distance for unreachable targets, and for reached ones the same
    # configuration to max(1e-9 rad, 100 x the row's one-ulp response) or a counted tie.
    robot = snakeik.preset(MODULES[links])
    p, q0 = _targets(robot, 1500, seed=40 + links)
    rng = np.random.default_rng(links)
    p = np.concatenate([p, p[:200] * 1.3])  # and unreachable ones
    ref = rng.uniform(-math.pi, math.pi, (p.shape[0], robot.n))  # far references ...
    near = q0.shape[0] // 2
    ref[:near] = wrap_angle(q0[:near] + rng.normal(0.0, 0.3, (near, robot.n)))  # ... and near ones
    core = solve_long(robot, p, reference=ref)
    nq, _, nerr, nstatus = oracle_long.solve(robot, p, reference=ref, tol_mm=TOL_MM)
    np.testing.assert_array_equal(core.status, nstatus)
    np.testing.assert_allclose(core.error_mm, nerr, atol=1e-9)
    ok = core.success
    probes = tuple(solve_long(robot, f(p[ok]), reference=ref[ok]).q for f in (one_ulp_up, one_ulp_down))
    # the answers are iterates of DEFAULT_STEPS projected Gauss-Newton steps kept where they lower the
    # distance: a late step of ~1e-8 rad that changes the distance by its last bits is kept by one
    # arithmetic and not by the other (2 of 1,700 rows with numpy 2.4 on this machine): 1e-7 rad
    ties = assert_same_configuration(
        robot,
        core.q[ok],
        nq[ok],
        p[ok],
        reference=ref[ok],
        tol_mm=TOL_MM,
        probes=probes,
        iterate_rad=1e-7,
    )
    assert ties <= ok.sum() // 1000, f"{ties} ties"


CASES = [
    (6, "limits", None),
    (6, "bending", None),
    (8, "limits", None),
    (8, "bending", None),
    (6, "closest", 1.0),
    (6, "limits", 0.3),
    (8, "closest", 0.3),
    (8, "limits", 2.0),
    (8, "bending", 1.0),
]


@pytest.mark.parametrize(("links", "criterion", "half_range"), CASES)
def test_compiled_criteria_and_limits_equal_the_numpy_search(
    links: int, criterion: str, half_range: float | None
) -> None:
    # the core against tests/oracle_long.py with every criterion and with binding limits (where the
    # search runs on the core's quasi-random samples, which the oracle draws too): the same status for
    # every target, the same distance for unreached ones, the same configuration for reached ones but
    # for rare last-bit ties of the refinement, each an exact solution inside the limits
    robot = snakeik.preset(MODULES[links])
    rng = np.random.default_rng(10 * links + len(criterion))
    if half_range is None:
        p, _ = _targets(robot, 500, seed=links)
    else:
        lim = np.tile([-half_range, half_range], (robot.n, 1))
        robot = snakeik.Robot.from_modules(links // 2, limits=lim, name=f"limited-{links}")
        p = snakeik.fk(robot, rng.uniform(-half_range, half_range, (500, robot.n)))
    p = np.concatenate([p, p[:80] * 1.3])
    ref = rng.uniform(-math.pi, math.pi, (p.shape[0], robot.n))
    core = solve_long(robot, p, criterion=criterion, reference=ref)
    nq, _, nerr, nstatus = oracle_long.solve(robot, p, criterion=criterion, reference=ref, tol_mm=TOL_MM)
    if half_range is None:
        np.testing.assert_array_equal(core.status, nstatus)
        np.testing.assert_allclose(core.error_mm, nerr, atol=1e-9)
    else:
        # binding limits: the core adds a stage the oracle lacks (projected Levenberg-Marquardt steps
        # inside the limits where the sampled outer joints miss), so it reaches every target the oracle
        # reaches and more, and no unreached target is farther than the oracle's nearest point
        old = nstatus == snakeik.Status.REACHED
        assert core.success[old].all()
        assert (core.error_mm[~old] <= nerr[~old] + 1e-9).all()
        assert core.success.sum() > old.sum()
        p_in = p[: p.shape[0] - 80]  # FK of configurations inside the limits: every one has a solution
        assert core.success[: p_in.shape[0]].all()
        nq = np.where(old[:, None], nq, core.q)  # compare the configurations where both reach
    lo, hi = robot.limits[:, 0] - 1e-12, robot.limits[:, 1] + 1e-12
    assert ((core.q >= lo) & (core.q <= hi)).all()
    ok = core.success
    assert (np.linalg.norm(snakeik.fk(robot, core.q[ok]) - p[ok], axis=-1) <= TOL_MM).all()
    # apart: a tie of the criterion (its value the same to 1e-7; symmetric members of a flat self-motion
    # that the refinement reaches by last-bit different steps), at most 1 % of the rows; with binding
    # limits a step that a limit clips can be kept by one arithmetic and not by the other (seen: 3e-5 rad
    # after 6 steps, the cost 3e-5 apart), so there the costs agree to 1e-4
    apart = np.flatnonzero(ok & (np.abs(wrap_angle(core.q - nq)).max(axis=1) > 1e-6))
    assert apart.size <= max(1, ok.sum() // 100), f"{apart.size} of {ok.sum()} apart"
    m = oracle_long.long_model(robot)
    opts = oracle_long.options(m, p.shape[0], criterion=criterion, reference=ref)
    cc, cn = (oracle_long._cost(m, opts, q[apart], apart) for q in (core.q, nq))
    np.testing.assert_allclose(cc, cn, rtol=1e-7 if half_range is None else 1e-4, atol=1e-9)


def test_clearance_and_samples_equal_the_numpy_search() -> None:
    robot = snakeik.preset("snake-3module")
    p, _ = _targets(robot, 300, seed=3)
    ref = np.random.default_rng(3).uniform(-math.pi, math.pi, (p.shape[0], robot.n))
    obstacles = snakeik.Spheres(centers=[[60.0, 20.0, 30.0], [0.0, 80.0, 0.0]], radii=[15.0, 20.0])
    for kw in ({"criterion": "clearance", "obstacles": obstacles}, {"samples": 16}):
        core = solve_long(robot, p, reference=ref, **kw)
        nq, _, _, nstatus = oracle_long.solve(robot, p, reference=ref, tol_mm=TOL_MM, **kw)
        np.testing.assert_array_equal(core.status, nstatus)
        apart = np.abs(wrap_angle(core.q - nq)).max(axis=1) > 1e-6
        assert apart.sum() <= 1, kw


@settings(max_examples=25, deadline=None)
@given(
    q=st.lists(st.floats(-math.pi, math.pi), min_size=8, max_size=8),
    dq=st.lists(st.floats(-0.3, 0.3), min_size=8, max_size=8),
)
def test_property_round_trip_and_single_equals_batch(q: list[float], dq: list[float]) -> None:
    robot = snakeik.preset("snake-4module")
    p = snakeik.fk(robot, q)
    ref = np.asarray(q) + np.asarray(dq)
    res = solve_long(robot, p[None], reference=ref)
    assert bool(res.success[0])
    assert np.linalg.norm(snakeik.fk(robot, res.q[0]) - p) <= TOL_MM
    one = solve_long_single(robot, p, reference=ref)
    assert np.abs(wrap_angle(one.q - res.q[0])).max() < 1e-5


def test_reference_that_solves_is_returned() -> None:
    robot = snakeik.preset("snake-4module")
    q = np.random.default_rng(5).uniform(-2.5, 2.5, (50, 8))
    res = solve_long(robot, snakeik.fk(robot, q), reference=q)
    assert np.abs(wrap_angle(res.q - q)).max() < 1e-6


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_closest_tracks_a_smooth_path_without_jumps(seed: int) -> None:
    # fed back as reference, "closest" moves no joint more per step than the path itself does
    # (twice its largest per-step change, as a margin; measured 0.63-0.91 of it)
    robot = snakeik.preset("snake-4module")
    rng = np.random.default_rng(seed)
    q0, q1 = rng.uniform(-1.5, 1.5, (2, 8))
    path = q0 + np.linspace(0, 1, 300)[:, None] * (q1 - q0)
    p = snakeik.fk(robot, path)
    prev = path[0]
    worst = 0.0
    for x in p:
        r = solve_long_single(robot, x, reference=prev)
        assert bool(r.success)
        worst = max(worst, float(np.abs(wrap_angle(r.q - prev)).max()))
        prev = r.q
    step = float(np.abs(path[1] - path[0]).max())
    assert worst < 2 * step, (worst, step)


@pytest.mark.parametrize("criterion", ["limits", "bending"])
def test_criteria_return_exact_solutions_and_improve_their_cost(criterion: str) -> None:
    robot = snakeik.preset("snake-4module")
    p, _ = _targets(robot, 400, seed=21)
    res = solve_long(robot, p, criterion=criterion)
    assert res.success.all()
    base = solve_long(robot, p, criterion=criterion, steps=0)
    cost = (wrap_angle(res.q) ** 2).sum(axis=1)
    cost0 = (wrap_angle(base.q) ** 2).sum(axis=1)
    assert (cost <= cost0 + 1e-12).all()
    assert cost.mean() < cost0.mean()


def test_joint_limits_are_respected() -> None:
    lim = np.tile([-2.0, 2.0], (8, 1))
    robot = snakeik.Robot.from_modules(4, limits=lim, name="limited-8")
    rng = np.random.default_rng(4)
    q = rng.uniform(-2.0, 2.0, (1000, 8))
    p = snakeik.fk(robot, q)
    for criterion in ("closest", "limits", "bending"):
        res = solve_long(robot, p, criterion=criterion)
        assert (res.q >= lim[:, 0] - 1e-12).all() and (res.q <= lim[:, 1] + 1e-12).all()
        assert res.success.mean() >= 0.99, (criterion, res.success.mean())
        ok = res.success
        assert (np.linalg.norm(snakeik.fk(robot, res.q[ok]) - p[ok], axis=-1) <= TOL_MM).all()


def test_clearance_criterion_keeps_clear() -> None:
    robot = snakeik.preset("snake-3module")
    rng = np.random.default_rng(9)
    p = snakeik.fk(robot, rng.uniform(-1.5, 1.5, (60, 6)))
    obstacles = snakeik.Spheres(centers=[[60.0, 20.0, 10.0]], radii=[15.0])
    near = solve_long(robot, p, obstacles=obstacles)
    far = solve_long(robot, p, criterion="clearance", obstacles=obstacles)
    assert far.success.all()
    assert (far.extras["min_clearance_mm"] >= near.extras["min_clearance_mm"] - 1e-9).all()
    assert far.extras["min_clearance_mm"].mean() > near.extras["min_clearance_mm"].mean()


def test_typed_twists_are_polished_to_the_actual_robot() -> None:
    for tw in (1.5708, 1.57079633):
        robot = snakeik.Robot.from_modules(4, twists=(-tw, tw), name=f"typed-{tw}")
        rng = np.random.default_rng(2)
        p = snakeik.fk(robot, rng.uniform(-math.pi, math.pi, (300, 8)))
        res = solve_long(robot, p)
        assert res.success.all()
        assert np.linalg.norm(snakeik.fk(robot, res.q) - p, axis=-1).max() <= 1e-9


def test_options_are_checked() -> None:
    robot = snakeik.preset("snake-3module")
    with pytest.raises(ValueError, match="criterion"):
        solve_long(robot, [[50.0, 0, 0]], criterion="nearest")
    with pytest.raises(ValueError, match="reference"):
        solve_long(robot, [[50.0, 0, 0]], reference=np.zeros((2, 6)))
    with pytest.raises(ValueError, match="obstacles"):
        solve_long(robot, [[50.0, 0, 0]], criterion="clearance")
    with pytest.raises(ValueError, match="tol_mm"):
        solve_long(robot, [[50.0, 0, 0]], tol_mm=1e-20)
    with pytest.raises(ValueError, match="4-link"):
        solve_long(snakeik.preset("paper-4link"), [[50.0, 0, 0]])


def test_empty_batch() -> None:
    res = solve_long(snakeik.preset("snake-3module"), np.empty((0, 3)))
    assert res.q.shape == (0, 6) and res.error_mm.shape == (0,)


def test_through_snakeik_solve_matches_solve_long() -> None:
    robot = snakeik.preset("snake-4module")
    p, _ = _targets(robot, 200, seed=13)
    try:
        via = snakeik.solve(robot, p, method="exact")
    except ValueError as exc:  # the dispatch of method "exact" to this solver is issue #16's other half
        pytest.fail(f"snakeik.solve(method='exact') refuses 8 links: {exc}")
    direct = solve_long(robot, p)
    assert via.success.all()
    assert np.abs(wrap_angle(via.q - direct.q)).max() < 1e-9
    one = snakeik.solve(robot, p[0], method="exact")
    assert bool(one.success) and one.q.shape == (8,)


def test_other_link_lengths_twist_signs_and_offsets() -> None:
    # the same joint structure with random lengths, twist signs and joint offsets
    rng = np.random.default_rng(17)
    tested = 0
    while tested < 8:
        n = int(rng.choice([6, 8, 10]))
        robot = snakeik.Robot(
            a=rng.uniform(2.0, 60.0, n),
            alpha=rng.choice([-1.0, 1.0], n) * math.pi / 2,
            theta_offset=rng.uniform(-1.0, 1.0, n),
        )
        if long_unsupported_reason(robot) is not None:
            continue
        tested += 1
        p = snakeik.fk(robot, rng.uniform(-math.pi, math.pi, (200, n)))
        res = solve_long(robot, p)
        assert res.success.all()
        assert np.linalg.norm(snakeik.fk(robot, res.q) - p, axis=-1).max() <= TOL_MM
        far = p * 10.0 + 1000.0
        res = solve_long(robot, far)
        gap = res.extras["workspace_gap_mm"]
        out = gap > TOL_MM
        assert out.sum() > 150
        np.testing.assert_allclose(res.error_mm[out], gap[out], rtol=1e-12, atol=1e-9)
        assert (res.status[out] == snakeik.Status.UNREACHABLE).all() and res.success[~out].all()


@pytest.mark.parametrize(
    "target, reference, word",
    [
        ([1.0, 2.0], None, "target"),
        ([math.nan, 0.0, 0.0], None, "finite"),
        ("abc", None, "target"),
        ([50.0, 0.0, 0.0], "x", "reference"),
        ([50.0, 0.0, 0.0], [0.0] * 5, "reference"),
        ([50.0, 0.0, 0.0], [math.inf] * 6, "reference"),
    ],
)
def test_bad_input_is_refused_by_name(target: object, reference: object, word: str) -> None:
    robot = snakeik.preset("snake-3module")
    for call in (solve_long, solve_long_single):
        with pytest.raises((ValueError, TypeError), match=word):
            call(robot, target, reference=reference)  # type: ignore[arg-type]


@settings(max_examples=30, deadline=None)
@given(p=st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3))
def test_property_any_finite_target_gives_finite_honest_result(p: list[float]) -> None:
    robot = snakeik.preset("snake-3module")
    res = solve_long(robot, [p])
    assert np.isfinite(res.q).all() and np.isfinite(res.error_mm).all()
    err = np.linalg.norm(snakeik.fk(robot, res.q) - np.asarray(p), axis=-1)
    np.testing.assert_allclose(res.error_mm, err, rtol=1e-9, atol=1e-9)
    gap = float(res.extras["workspace_gap_mm"][0])
    assert bool(res.success[0]) == (gap <= TOL_MM)
    if gap > TOL_MM:
        assert res.error_mm[0] == pytest.approx(gap, rel=1e-9, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(p=st.lists(st.floats(-200.0, 200.0), min_size=3, max_size=3), links=st.sampled_from([6, 8]))
def test_property_reached_exactly_when_inside_the_closed_form_workspace(p: list[float], links: int) -> None:
    robot = snakeik.preset(MODULES[links])
    res = solve_long(robot, [p])
    gap = float(res.extras["workspace_gap_mm"][0])
    assert bool(res.success[0]) == (gap <= TOL_MM), (p, gap, float(res.error_mm[0]))
    one = solve_long_single(robot, p)
    assert bool(one.success) == bool(res.success[0])


def test_single_call_equals_its_batch_row_through_snakeik_solve():
    # snakeik.solve on one target of an 8-link module is a batch of one (steps passed through);
    # options only the 2n-link solver has are refused on 4 links
    robot = snakeik.preset("snake-4module")
    rng = np.random.default_rng(5)
    targets = snakeik.fk(robot, rng.uniform(-1.0, 1.0, (20, robot.n)))
    singles = [snakeik.solve(robot, p, steps=2) for p in targets]
    batch = snakeik.solve(robot, targets, steps=2)
    three = snakeik.solve(robot, targets, steps=3)
    assert not np.array_equal(three.q, batch.q)  # steps reached the solver
    for i, res in enumerate(singles):
        assert float(res.error_mm) <= 1e-6
        np.testing.assert_array_equal(res.q, batch.q[i])
    four = snakeik.preset("paper-4link")
    with pytest.raises(ValueError, match="'steps' is for lead modules of 6 or more links"):
        snakeik.solve(four, [50.0, 0.0, 0.0], steps=2)
    with pytest.raises(ValueError, match="'bending' is for lead modules of 6 or more links"):
        snakeik.solve(four, [50.0, 0.0, 0.0], criterion="bending")


@pytest.mark.parametrize("seed", range(6))
def test_random_robots_with_typed_twists_offsets_and_limits_reach_every_in_limit_target(seed: int) -> None:
    # lengths, twist signs, typed twists (1.5708), offsets and asymmetric binding limits drawn at random:
    # every FK target of an in-limit configuration is reached inside the limits (a joint the search puts at
    # a limit stays there while typed twists are polished), every error is |fk(q) - target|, far and
    # huge targets give finite answers inside the limits
    rng = np.random.default_rng(1000 + seed)
    n = int(rng.choice([6, 8, 10, 12]))
    for _ in range(50):  # a supported robot
        a = rng.uniform(5.0, 60.0, n)
        alpha = rng.choice([-1.0, 1.0], n) * (1.5708 if seed % 2 == 0 else math.pi / 2)
        half = rng.uniform(0.2, 3.5, n)
        lim = np.stack([-half + rng.uniform(-0.3, 0.3, n), half + rng.uniform(-0.3, 0.3, n)], axis=1)
        robot = snakeik.Robot(a=a, alpha=alpha, theta_offset=rng.uniform(-0.5, 0.5, n), limits=lim, name="r")
        if long_unsupported_reason(robot) is None:
            break
    q0 = rng.uniform(np.maximum(lim[:, 0], -3.0), np.minimum(lim[:, 1], 3.0), (60, n))
    p = snakeik.fk(robot, q0)
    p = np.concatenate([p, 3.0 * p[:5], rng.uniform(-1e8, 1e8, (3, 3)), np.zeros((1, 3))])
    for criterion in ("closest", "limits", "bending"):
        for bounded in (False, True):
            ref = rng.uniform(-5.0, 5.0, (p.shape[0], n))
            res = solve_long(robot, p, criterion=criterion, reference=ref, bounded=bounded)
            assert np.isfinite(res.q).all() and np.isfinite(res.error_mm).all()
            assert ((res.q >= lim[:, 0] - 1e-12) & (res.q <= lim[:, 1] + 1e-12)).all()
            err = np.linalg.norm(snakeik.fk(robot, res.q) - p, axis=-1)
            np.testing.assert_allclose(res.error_mm, err, rtol=1e-9, atol=1e-9)
            if not bounded:
                assert res.success[:60].all(), (criterion, res.success[:60].mean())


@pytest.mark.parametrize("kw", [{"criterion": "limits"}, {"criterion": "bending"}, {"samples": 8}])
def test_bound_solver_takes_every_criterion_and_equals_snakeik_solve(kw: dict) -> None:
    # snakeik.ik.Solver on a 2n-link module with another criterion or samples calls the core directly
    # (no per-call option parsing) and returns what snakeik.solve returns, for a batch and for one target
    lim = np.tile([-1.5, 1.5], (8, 1))
    for robot in (snakeik.preset("snake-4module"), snakeik.Robot.from_modules(4, limits=lim, name="lim-8")):
        rng = np.random.default_rng(3)
        p = snakeik.fk(robot, rng.uniform(-1.4, 1.4, (40, 8)))
        solver = snakeik.ik.Solver(robot, **kw)
        assert solver._core is not None
        want = snakeik.solve(robot, p, **kw)
        got = solver(p)
        np.testing.assert_array_equal(got.q, want.q)
        np.testing.assert_array_equal(got.status, want.status)
        for i in range(5):
            one = solver(p[i])
            np.testing.assert_array_equal(one.q, want.q[i])
            assert float(one.error_mm) == float(want.error_mm[i])
            assert float(one.extras["workspace_gap_mm"]) == float(want.extras["workspace_gap_mm"][i])
