"""Reliability of method "exact" (issue #18): tolerances, references, option checks, bounds.

Each test is built from a reproducer of the issue; the item number is in its docstring.
"""

from __future__ import annotations

import contextlib
import math
import time
import warnings

import numpy as np
import pytest
from agreement import Q_RAD, angle_gap, assert_same_configuration, one_ulp_down, one_ulp_up

import snakeik
from snakeik.ik.exact import self_motion
from snakeik.ik.exact.model import MAX_LENGTH_MM, TOL_FLOOR_ULPS, exact_model
from snakeik.ik.exact.solver import reduce_reference, solve_exact, solve_exact_single
from snakeik.model.bounds import MAX_THETA1_SAMPLES
from snakeik.model.tolerances import EXACT_TOL_MM

R = snakeik.preset("paper-4link")


def _reachable(robot: snakeik.Robot, n: int = 200, seed: int = 18) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, robot.n))
    return q, np.asarray(snakeik.fk(robot, q))


def _scaled(scale: float) -> snakeik.Robot:
    return snakeik.Robot(
        a=[11.0 * scale, 53.12 * scale, 11.0 * scale, 53.12 * scale], alpha=R.alpha, d=R.d, name="scaled"
    )


# ----------------------------------------------------------------------------- item 1: tiny tolerances
def test_issue_reproducer_tiny_tol_is_refused_not_unreachable() -> None:
    """#18 item 1: tol_mm=1e-15 gave UNREACHABLE (41.6 mm) for a reachable target."""
    t = snakeik.fk(R, [0.3, -0.2, 0.5, 0.1])
    with pytest.raises(ValueError, match="tol_mm") as info:
        snakeik.solve(R, t, tol_mm=1e-15)
    assert "float64" in str(info.value)
    floor = exact_model(R).tol_floor_mm
    assert floor == pytest.approx(TOL_FLOOR_ULPS * 2.0**-52 * 128.24)
    assert 1e-13 < floor < 1e-12
    res = snakeik.solve(R, t, tol_mm=floor)
    assert bool(res.success) and int(res.status) == snakeik.Status.REACHED and float(res.error_mm) <= floor


@pytest.mark.parametrize("tol", [1e-14, 1e-15, 1e-20, 0.0])
def test_tiny_tol_over_200_targets_raises_or_reaches(tol: float) -> None:
    """#18 item 1: every tolerance either raises a clear ValueError or reaches all 200 targets."""
    _, targets = _reachable(R)
    for call in (
        lambda: snakeik.solve(R, targets, tol_mm=tol),
        lambda: snakeik.solve(R, targets[0], tol_mm=tol),
    ):
        try:
            res = call()
        except ValueError as exc:
            assert "tol_mm" in str(exc)
        else:
            assert np.all(res.success)
            assert np.all(res.status == snakeik.Status.REACHED)


def test_tolerance_at_the_floor_reaches_200_targets_single_and_batch() -> None:
    """#18 item 1: at the documented floor every reachable target is REACHED, batch == loop."""
    _, targets = _reachable(R)
    floor = exact_model(R).tol_floor_mm
    batch = snakeik.solve(R, targets, tol_mm=floor)
    assert batch.success.all() and (batch.error_mm <= floor).all()
    probes = np.stack(
        [snakeik.solve(R, move(targets), tol_mm=floor).q for move in (one_ulp_up, one_ulp_down)]
    )
    for i, t in enumerate(targets):
        one = snakeik.solve(R, t, tol_mm=floor)
        assert bool(one.success)
        # one target is a batch of one; compared as the same solution to rounding, scaled by the
        # answer's one-ulp response (tests/agreement.py), so that this holds whichever path serves it
        assert_same_configuration(
            R, one.q, batch.q[i], t, reference=np.zeros(4), tol_mm=floor, probes=probes[:, i]
        )


def test_self_motion_refuses_tiny_tol() -> None:
    """#18 item 1: self_motion would mark a reachable target's family all invalid."""
    t = snakeik.fk(R, [0.3, -0.2, 0.5, 0.1])
    with pytest.raises(ValueError, match="tol_mm"):
        self_motion(R, t, tol_mm=1e-15)
    assert self_motion(R, t, tol_mm=exact_model(R).tol_floor_mm).reachable


def test_default_tol_is_lifted_on_huge_robots() -> None:
    """#18 items 1/9: the default tolerance never turns a huge robot's reachable target UNREACHABLE."""
    big = _scaled(1e9)
    floor = exact_model(big).tol_floor_mm
    assert floor > EXACT_TOL_MM
    _, targets = _reachable(big, 50)
    res = snakeik.solve(big, targets)
    assert res.success.all() and res.tolerance_mm == floor
    assert bool(snakeik.solve(big, targets[0]).success)
    with pytest.raises(ValueError, match="tol_mm"):  # an explicit tolerance below the floor
        snakeik.solve(big, targets, tol_mm=1e-6 * 1.0000001)


# ----------------------------------------------------------------------------- item 5: huge references
@pytest.mark.parametrize("theta1", [1e9, 1e12, -1e12, 1e15, 7.0, -20.0])
def test_huge_reference_still_reaches_200_targets(theta1: float) -> None:
    """#18 item 5: reference theta1 ~ 1e9..1e12 rad made 127/200 reachable targets UNREACHABLE."""
    _, targets = _reachable(R)
    ref = [theta1, 0.0, 0.0, 0.0]
    batch = snakeik.solve(R, targets, reference=ref)
    assert batch.success.all()
    assert (np.abs(batch.q) <= np.pi).all()
    near = reduce_reference(exact_model(R), np.array([ref]))[0]  # the reference the solver ranks by
    probes = np.stack(
        [snakeik.solve(R, move(targets), reference=ref).q for move in (one_ulp_up, one_ulp_down)]
    )
    for i in range(0, 200, 20):
        one = snakeik.solve(R, targets[i], reference=ref)
        assert bool(one.success)
        # the same solution to rounding, scaled by the answer's one-ulp response (at a fold
        # theta4 = 0 q moves like the square root of the last bits; tests/agreement.py)
        assert_same_configuration(
            R, one.q, batch.q[i], targets[i], reference=near, tol_mm=EXACT_TOL_MM, probes=probes[:, i]
        )
    for crit in ("limits",):
        assert snakeik.solve(R, targets[:20], reference=ref, criterion=crit).success.all()


def test_reduce_reference_keeps_angles_and_in_range_values() -> None:
    """#18 item 5: the reduction moves only angles beyond the limits +- pi, by whole turns."""
    m = exact_model(R)
    inside = np.array([[0.3, -6.0, 6.2, -3.5]])
    assert reduce_reference(m, inside) is inside
    ref = np.array([[1e9, -1e12, 7.0, -7.0]])
    out = reduce_reference(m, ref)
    assert (out >= -2 * np.pi).all() and (out <= 2 * np.pi).all()
    np.testing.assert_allclose(np.cos(out), np.cos(ref), atol=1e-3)
    np.testing.assert_allclose(np.sin(out), np.sin(ref), atol=1e-3)
    assert out[0, 2] == pytest.approx(7.0 - 2 * np.pi) and out[0, 3] == pytest.approx(-7.0 + 2 * np.pi)


# ----------------------------------------------------------------------------- item 10 / 9: validation
_T1 = np.asarray(snakeik.fk(R, [0.3, -0.2, 0.5, 0.1]))
_BAD_OPTIONS: list[tuple[str, object]] = [
    ("link_radius", float("inf")),
    ("link_radius", float("nan")),
    ("link_radius", -1.0),
    ("link_radius", "x"),
    ("criterion", "nearest"),
    ("criterion", np.ones(4)),
    ("criterion", None),
    ("samples", -1),
    ("samples", 1.5),
    ("samples", 10**20),
    ("samples", MAX_THETA1_SAMPLES + 1),
    ("samples", True),
    ("tol_mm", 0.0),
    ("tol_mm", -1.0),
    ("tol_mm", float("nan")),
    ("tol_mm", float("inf")),
    ("tol_mm", 1e-20),
    ("tol_mm", "x"),
    ("reference", [0.0, 0.0, 0.0]),
    ("reference", [0.0] * 5),
    ("reference", [[0.0] * 4] * 3),
    ("reference", [float("nan"), 0.0, 0.0, 0.0]),
    ("reference", [float("inf"), 0.0, 0.0, 0.0]),
]


@pytest.mark.parametrize(("name", "value"), _BAD_OPTIONS, ids=[f"{n}={v!r}" for n, v in _BAD_OPTIONS])
def test_single_and_batch_reject_the_same_options(name: str, value: object) -> None:
    """#18 items 10/9: link_radius=inf was accepted for one target, rejected for two."""
    errors = []
    for targets in (_T1, _T1[None], np.stack([_T1, _T1])):
        with pytest.raises((ValueError, TypeError)) as info:
            snakeik.solve(R, targets, **{name: value})
        assert name in str(info.value)
        errors.append(type(info.value))
    with pytest.raises(errors[0]):
        solve_exact_single(R, _T1, **{name: value})  # type: ignore[arg-type]
    assert len(set(errors)) == 1


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("link_radius", 0.0),
        ("link_radius", 2),
        ("samples", 0),
        ("tol_mm", 1e-3),
        ("reference", [9.0, 0, 0, 0]),
    ],
)
def test_single_and_batch_accept_the_same_options(name: str, value: object) -> None:
    """#18 item 10: accepted values give the same answer for one target and a batch."""
    one = snakeik.solve(R, _T1, **{name: value})
    two = snakeik.solve(R, np.stack([_T1, _T1]), **{name: value})
    # one target is a batch of one (all these go to the compiled core, which solves each target
    # alone); equal to rounding (tests/agreement.py), whichever path serves an option
    assert angle_gap(one.q, two.q[0]) <= Q_RAD
    assert bool(one.success) and two.success.all()


def test_huge_links_name_the_lengths() -> None:
    """#18 item 9: link lengths 1e150 raised "cannot convert float NaN to integer"."""
    big = _scaled(1e150)
    for targets in ([1e150, 1e150, 0.0], [[1e150, 1e150, 0.0]] * 2):
        with pytest.raises(ValueError, match=r"a = \[") as info:
            snakeik.solve(big, targets)
        assert f"{MAX_LENGTH_MM:g}" in str(info.value)


def test_links_at_the_length_bound_still_solve() -> None:
    """#18 item 9: up to the bound the exact solver reaches reachable targets (no warnings)."""
    big = _scaled(MAX_LENGTH_MM / 60.0)
    _, targets = _reachable(big, 100)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = snakeik.solve(big, targets)
        far = snakeik.solve(big, [[1e300, 0.0, 0.0]] * 2)
    assert res.success.all()
    assert np.isfinite(far.error_mm).all() and not far.success.any()


# ----------------------------------------------------------------------------- item 7: samples bound
def test_samples_bound_is_a_quick_clear_error() -> None:
    """#18 item 7: samples=100000000 was killed for memory, 10**7 took > 30 s."""
    for samples in (10**7, 100_000_000):
        start = time.perf_counter()
        with pytest.raises(ValueError, match="samples"):
            snakeik.solve(R, _T1, criterion="limits", samples=samples)
        with pytest.raises(ValueError, match="samples"):
            snakeik.solve(R, [_T1, _T1], criterion="limits", samples=samples)
        with pytest.raises(ValueError, match="samples"):
            self_motion(R, _T1, samples=samples)
        assert time.perf_counter() - start < 1.0


def test_samples_at_the_bound_run() -> None:
    """#18 item 7: the largest allowed samples runs (bounded memory per chunk)."""
    res = snakeik.solve(R, _T1, criterion="limits", samples=MAX_THETA1_SAMPLES)
    assert bool(res.success)
    fam = self_motion(R, _T1, samples=MAX_THETA1_SAMPLES)
    assert fam.reachable


# ----------------------------------------------------------------------------- item 11: no warnings
def test_clearance_with_far_obstacle_no_warnings() -> None:
    """#18 item 11: clearance with an obstacle at 1e300 warned (overflow) under -W error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for targets in (_T1, np.stack([_T1, _T1])):
            res = snakeik.solve(R, targets, criterion="clearance", obstacles=([[1e300, 0, 0]], [1.0]))
            assert np.all(res.success)
            clr = np.asarray(res.extras["min_clearance_mm"])
            assert np.isfinite(clr).all() and (clr > 1e299).all()


def test_half_infinite_limits_rejected_or_warning_free() -> None:
    """#18 item 11: limits [0, inf] with exact warned; Robot may refuse them (item 4)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            robot = snakeik.Robot(a=R.a, alpha=R.alpha, d=R.d, limits=[[0.0, math.inf]] * 4)
        except ValueError as exc:
            assert "limits" in str(exc)
            return
        res = snakeik.solve(robot, [_T1, _T1])
    assert np.isfinite(res.q).all() and np.isfinite(res.error_mm).all()


# ----------------------------------------------------------------------------- item 13: aliasing
def test_nearest_point_is_not_the_tip_array() -> None:
    """#18 item 13: res.extras["nearest_point"] was the same object as res.tip."""
    for res in (
        snakeik.solve(R, _T1),
        snakeik.solve(R, np.stack([_T1, _T1])),
        snakeik.solve(R, [500.0, 0.0, 0.0]),  # unreachable: batch path for one target
        solve_exact(R, _T1[None]),
        solve_exact_single(R, _T1),
    ):
        near = res.extras["nearest_point"]
        assert near is not res.tip and not np.shares_memory(near, res.tip)
        np.testing.assert_array_equal(near, res.tip)
        before = np.array(near, copy=True)
        with contextlib.suppress(ValueError):  # a read-only tip is fine too
            res.tip[...] = 0.0
        np.testing.assert_array_equal(near, before)
