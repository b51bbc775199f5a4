"""Reliability regressions for ``paper`` and the iterative methods (issue #18, items 3, 6, 9, 10)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from agreement import ITERATIVE_Q_RAD, PROBE_RAD, angle_gap, one_ulp_up

import snakeik
from snakeik.ik.result import Status, flag_outside_limits, safe_norm

R = snakeik.preset("paper-4link")
LIMITED = snakeik.Robot(
    a=R.a, alpha=R.alpha, d=R.d, theta_offset=R.theta_offset, limits=[[-1.0, 1.0]] * R.n, name="limited"
)
ITERATIVE = ("jacobian-transpose", "dls", "svd-dls", "ccd", "fabrik")
ALL = ("paper", *ITERATIVE)
#: fewer iterations keep the 2,000-target test quick; the policy does not depend on them
FAST = {"max_iterations": 60}


def _targets(n: int, seed: int = 18) -> np.ndarray:
    """Reachable targets: fk of random configurations over the full turn."""
    rng = np.random.default_rng(seed)
    return np.asarray(snakeik.fk(R, rng.uniform(-np.pi, np.pi, (n, R.n))))


def _solve_quiet(robot: snakeik.Robot, targets: object, method: str, **options: object) -> snakeik.IKResult:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return snakeik.solve(robot, targets, method=method, **options)


def _options(method: str) -> dict[str, object]:
    """Quick settings; Buss's gain for the transpose (the paper's unit gain reaches nothing)."""
    if method == "paper":
        return {}
    return {**FAST, "gain": "buss"} if method == "jacobian-transpose" else dict(FAST)


# ----------------------------------------------------------------------------- item 3
@pytest.mark.parametrize("method", ALL)
def test_no_success_outside_limits_2000_targets(method: str) -> None:
    targets = _targets(2000)
    res = _solve_quiet(LIMITED, targets, method, **_options(method))
    lo, hi = LIMITED.limits[:, 0], LIMITED.limits[:, 1]
    inside = ((res.q >= lo) & (res.q <= hi)).all(axis=-1)
    assert not np.any(res.success & ~inside)
    # the flagged ones say why, and their error is still the honest distance
    flagged = res.status == Status.OUTSIDE_LIMITS
    assert flagged.any()  # the reproducer: 145-255 of 2,000 were successes outside the limits
    assert not res.success[flagged].any()
    assert np.all(res.error_mm[flagged] <= res.tolerance_mm)
    assert np.all(~inside[flagged])
    np.testing.assert_allclose(res.error_mm, np.linalg.norm(snakeik.fk(LIMITED, res.q) - targets, axis=-1))
    assert np.array_equal(res.success, (res.error_mm <= res.tolerance_mm) & inside)


@pytest.mark.parametrize("method", ITERATIVE)
def test_clamp_limits_keeps_q_inside(method: str) -> None:
    targets = _targets(300, seed=3)
    res = _solve_quiet(LIMITED, targets, method, clamp_limits=True, **_options(method))
    lo, hi = LIMITED.limits[:, 0], LIMITED.limits[:, 1]
    assert np.all((res.q >= lo) & (res.q <= hi))
    assert not np.any(res.status == Status.OUTSIDE_LIMITS)
    assert res.success.any()


@pytest.mark.parametrize("method", ALL)
def test_single_target_outside_limits_is_flagged(method: str) -> None:
    """One validation and one policy for a single target and a batch (item 10's spirit)."""
    targets = _targets(400, seed=5)
    batch = _solve_quiet(LIMITED, targets, method, **_options(method))
    i = int(np.flatnonzero(batch.status == Status.OUTSIDE_LIMITS)[0])
    one = _solve_quiet(LIMITED, targets[i], method, **_options(method))
    assert one.shape == ()
    assert int(one.status) == Status.OUTSIDE_LIMITS
    assert not bool(one.success)
    # a batch and its row run the same numpy code on arrays of other lengths, which numpy may
    # give to other SIMD kernels, and an iteration can amplify a last-bit difference
    # (tests/agreement.py): where the answer is well posed (a target one ulp away gives q
    # within PROBE_RAD), the same answer to ITERATIVE_Q_RAD, not bit for bit
    probe = _solve_quiet(LIMITED, one_ulp_up(targets[i]), method, **_options(method))
    if angle_gap(probe.q, one.q) <= PROBE_RAD:
        assert angle_gap(one.q, batch.q[i]) <= ITERATIVE_Q_RAD


def test_whole_turn_equivalent_inside_limits_is_used() -> None:
    """Limits [0, 2 pi]: a wrapped angle -0.5 is the same joint position as 2 pi - 0.5."""
    limits = np.array([[0.0, 2 * np.pi], [0.0, 2 * np.pi]])
    q = np.array([[-0.5, 1.0], [0.5, 7.0], [-1e-12, 1.0], [-0.5, 1.0]])
    ok = np.array([True, True, True, False])
    status = np.array([0, 0, 0, 2], dtype=np.int8)
    tip = np.zeros((4, 3))
    err = np.zeros(4)
    calls: list[list[int]] = []

    def refresh(rows: np.ndarray, q_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        calls.append(rows.tolist())
        return np.ones((rows.size, 3)), np.full(rows.size, 0.5)

    q2, _, err2, success, st = flag_outside_limits(
        q, limits, ok, status, refresh, tip, err, 1.0, Status.STALLED
    )
    np.testing.assert_allclose(q2[:3], [[2 * np.pi - 0.5, 1.0], [0.5, 7.0 - 2 * np.pi], [0.0, 1.0]])
    assert q2[2, 0] == 0.0  # a rounding-level violation goes onto the bound
    np.testing.assert_array_equal(q2[3], q[3])  # a failure is left as it is
    assert calls == [[0, 1, 2]]
    np.testing.assert_array_equal(err2, [0.5, 0.5, 0.5, 0.0])
    assert success.tolist() == [True, True, True, False] and st.tolist() == [0, 0, 0, 2]
    # a moved target whose refreshed error misses the tolerance becomes the method's miss status
    _, _, _, s3, st3 = flag_outside_limits(q, limits, ok, status, refresh, tip, err, 0.1, Status.STALLED)
    assert not s3.any() and st3.tolist() == [3, 3, 3, 2]
    # no equivalent angle inside [-1, 1] for 2.0: flagged
    lim1 = np.array([[-1.0, 1.0]])
    _, _, _, s4, st4 = flag_outside_limits(
        np.array([[2.0]]),
        lim1,
        np.array([True]),
        np.zeros(1, np.int8),
        refresh,
        tip[:1],
        err[:1],
        1.0,
        Status.STALLED,
    )
    assert not s4[0] and st4[0] == Status.OUTSIDE_LIMITS
    # nothing outside: the very same objects come back (figures unchanged bit for bit)
    q5, t5, e5, s5, st5 = flag_outside_limits(q2, limits, ok, status, refresh, tip, err, 1.0, Status.STALLED)
    assert q5 is q2 and t5 is tip and e5 is err and s5 is ok and st5 is status


def test_preset_results_bit_for_bit_with_wrap_edge() -> None:
    """On limits [-pi, pi] a failure at -pi - 4e-16 (wrap rounding) is not touched."""
    targets = _targets(400, seed=1)
    res = _solve_quiet(R, targets, "ccd", max_iterations=100)
    np.testing.assert_array_equal(res.error_mm, np.linalg.norm(snakeik.fk(R, res.q) - targets, axis=-1))
    lo, hi = R.limits[:, 0], R.limits[:, 1]
    assert np.all(((res.q >= lo) & (res.q <= hi)).all(axis=-1)[res.success])


@pytest.mark.parametrize("method", ALL)
def test_unbinding_limits_unchanged(method: str) -> None:
    """On the preset (limits [-pi, pi]) no result is flagged: the policy changes nothing there."""
    res = _solve_quiet(R, _targets(500, seed=9), method, **_options(method))
    assert not np.any(res.status == Status.OUTSIDE_LIMITS)
    assert res.success.any()


# ----------------------------------------------------------------------------- item 6
HUGE = (
    [-1e308, 1e308, 1e308],
    [1e308, 0.0, 0.0],
    [1e200, 0.0, 0.0],
    [1e160, 1e160, 0.0],
    [1e154, -3e153, 2e150],
    [0.0, 0.0, -1e300],
    [1.7e308, 1.7e308, -1.7e308],  # |t| beyond float64: error_mm saturates at 1.797e308
)


@pytest.mark.parametrize("method", ALL)
@pytest.mark.parametrize("target", HUGE)
def test_huge_targets_finite_no_warnings(method: str, target: list[float]) -> None:
    res = _solve_quiet(R, target, method)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.tip))
    assert np.isfinite(res.error_mm)
    assert np.all(np.abs(res.q) <= np.pi)
    assert not bool(res.success)
    t = np.asarray(target)
    expected = float(safe_norm(np.asarray(snakeik.fk(R, res.q)) - t))
    assert float(res.error_mm) == pytest.approx(expected, rel=1e-12)
    assert float(res.error_mm) >= float(safe_norm(t)) - 200.0  # the robot is ~130 mm long


@pytest.mark.parametrize("method", ITERATIVE)
def test_huge_targets_batch_equals_loop(method: str) -> None:
    targets = np.array([*HUGE, [50.0, 20.0, 10.0]])
    batch = _solve_quiet(R, targets, method, **FAST)
    for i, t in enumerate(targets):
        one = _solve_quiet(R, t, method, **FAST)
        # Not bit for bit (tests/agreement.py): a huge target's error is |target| to within the
        # reach whatever q, hence rel 1e-12; the iteration towards it is chaotic (a target one
        # ulp away moves q by radians), so q is compared only where it is well posed (q of the
        # target one ulp away within PROBE_RAD)
        assert np.isfinite(one.q).all() and (np.abs(one.q) <= np.pi).all()
        if np.abs(t).max() > 1e100:
            assert not bool(one.success) and not bool(batch.success[i])
            assert float(one.error_mm) == pytest.approx(float(batch.error_mm[i]), rel=1e-12)
        probe = _solve_quiet(R, one_ulp_up(t), method, **FAST)
        if angle_gap(probe.q, one.q) <= PROBE_RAD:
            assert angle_gap(one.q, batch.q[i]) <= ITERATIVE_Q_RAD
            assert bool(one.success) == bool(batch.success[i])


def test_safe_norm_matches_plain_norm_and_survives_overflow() -> None:
    v = np.random.default_rng(0).normal(size=(50, 3)) * 100
    np.testing.assert_array_equal(safe_norm(v), np.linalg.norm(v, axis=-1))
    big = np.array([[-1e308, 1e308, 1e308]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert safe_norm(big)[0] == pytest.approx(np.sqrt(3) * 1e308)
        assert safe_norm(np.full((1, 3), 1.7e308))[0] == np.finfo(np.float64).max


# ----------------------------------------------------------------------------- item 9
@pytest.mark.parametrize("damping", [1e-200, 1e-160, 1e-30])
def test_dls_tiny_damping_no_linalg_error(damping: float) -> None:
    """Reproducer: damping=1e-200 raised LinAlgError 'Singular matrix' at the singular start q = 0."""
    target = np.asarray(snakeik.fk(R, [0.3, -0.2, 0.5, 0.1]))
    res = _solve_quiet(R, target, "dls", damping=damping)
    assert np.all(np.isfinite(res.q)) and np.isfinite(res.error_mm)
    assert float(res.error_mm) == pytest.approx(float(np.linalg.norm(snakeik.fk(R, res.q) - target)))


@pytest.mark.parametrize("method", ["dls", "svd-dls"])
def test_huge_damping_names_option(method: str) -> None:
    with pytest.raises(ValueError, match="damping"):
        snakeik.solve(R, [10.0, 10.0, 10.0], method=method, damping=1e200)


@pytest.mark.parametrize("method", ["jacobian-transpose", "dls", "svd-dls"])
def test_huge_gain_names_option(method: str) -> None:
    with pytest.raises(ValueError, match="gain"):
        snakeik.solve(R, [10.0, 10.0, 10.0], method=method, gain=1e300)


@pytest.mark.parametrize("method", ALL)
@pytest.mark.parametrize("targets", [[10**400, 0, 0], [[10**400, 0, 0], [1.0, 2.0, 3.0]]])
def test_int_overflowing_float_names_targets(method: str, targets: object) -> None:
    with pytest.raises(ValueError, match="targets"):
        snakeik.solve(R, targets, method=method)


@pytest.mark.parametrize("method", ITERATIVE)
def test_q0_overflowing_float_names_q0(method: str) -> None:
    with pytest.raises(ValueError, match="q0"):
        snakeik.solve(R, [10.0, 10.0, 10.0], method=method, q0=[10**400, 0, 0, 0])


@pytest.mark.parametrize("method", ITERATIVE)
@pytest.mark.parametrize("n_targets", [1, 2])
def test_bad_options_rejected_alike_for_one_and_many(method: str, n_targets: int) -> None:
    """Item 10's spirit: one validation path for a single target and a batch."""
    targets = np.tile([[10.0, 10.0, 10.0]], (n_targets, 1))[0 if n_targets == 1 else slice(None)]
    for bad, exc in (
        ({"tol_mm": float("inf")}, ValueError),
        ({"tol_mm": -1.0}, ValueError),
        ({"max_iterations": -1}, ValueError),
        ({"clamp_limits": "yes"}, TypeError),
        ({"q0": [np.nan] * R.n}, ValueError),
    ):
        name = next(iter(bad))
        with pytest.raises(exc, match=name):
            snakeik.solve(R, targets, method=method, **bad)


@pytest.mark.parametrize("method", ITERATIVE)
def test_max_iterations_bounded(method: str) -> None:
    """A resource bomb (item 7's spirit): 10**12 iterations would run for days on an unreachable target."""
    with pytest.raises(ValueError, match="max_iterations"):
        snakeik.solve(R, [1e4, 0.0, 0.0], method=method, max_iterations=10**12)


@pytest.mark.parametrize("key", ["lv", "bisector_height"])
def test_paper_huge_lengths_are_refused_by_name(key: str) -> None:
    # issue #18 items 6/11 (fuzz find): lv=1e154 overflowed in Eq. 7 with a RuntimeWarning
    robot = snakeik.preset("paper-4link")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=key):
            snakeik.solve(robot, [100.0, 50.0, 20.0], method="paper", **{key: 1e154})
        res = snakeik.solve(robot, [100.0, 50.0, 20.0], method="paper", **{key: 1e100})
    assert np.all(np.isfinite(res.q)) and np.isfinite(res.error_mm)
