"""Adversarial regression tests for method="exact" (issue 4, the tester's report).

Reference values come from outside the solver: FK of a known configuration inside
the limits (the target is then reachable, and its distance an upper bound for an
unreachable one), a configuration known to be an exact solution, or an
independent projected Levenberg-Marquardt search written here (snakeik.fk plus a
finite-difference Jacobian, many starts).
"""

import math
import warnings

import numpy as np
import pytest

import snakeik
from snakeik import Status
from snakeik.ik.exact.solver import solve_exact
from snakeik.ik.redundancy import limit_violation
from snakeik.model.angles import TWO_PI, wrap_angle


def _limited(preset, lo, hi):
    base = snakeik.preset(preset)
    return snakeik.Robot(a=base.a, alpha=base.alpha, limits=np.tile([lo, hi], (base.n, 1)), name="limited")


def _oracle_distance(robot, targets, starts=150, steps=40, seed=0):
    """Nearest point inside the limits by brute force: random + grid starts, projected LM
    (finite differences)."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    n = robot.n
    out = []
    for p in np.atleast_2d(targets):
        q = lo + (hi - lo) * rng.random((starts, n))
        corners = np.stack(
            np.meshgrid(*[[a, b] for a, b in zip(lo, hi, strict=True)], indexing="ij"), -1
        ).reshape(-1, n)
        q = np.concatenate([q, corners])
        lam = np.full(len(q), 1e-2)
        r = snakeik.fk(robot, q) - p
        f = (r * r).sum(-1)
        for _ in range(steps):
            J = np.stack(
                [
                    (snakeik.fk(robot, q + 1e-7 * np.eye(n)[k]) - snakeik.fk(robot, q - 1e-7 * np.eye(n)[k]))
                    / 2e-7
                    for k in range(n)
                ],
                axis=-1,
            )
            A = np.einsum("mki,mkj->mij", J, J) + (lam[:, None, None] + 1e-12) * np.eye(n)
            qn = np.clip(q - np.linalg.solve(A, np.einsum("mki,mk->mi", J, r)[..., None])[..., 0], lo, hi)
            rn = snakeik.fk(robot, qn) - p
            fn = (rn * rn).sum(-1)
            acc = fn < f
            q[acc], r[acc], f[acc] = qn[acc], rn[acc], fn[acc]
            lam = np.where(acc, np.maximum(lam * 0.3, 1e-10), np.minimum(lam * 10, 1e8))
        out.append(math.sqrt(f.min()))
    return np.array(out)


# --- 1. FK of a configuration inside narrow limits must be REACHED ------------------------------------
@pytest.mark.parametrize(
    "w, q",
    [
        (1.0, [-0.822, -0.587, -0.958, 0.975]),
        (1.0, [-0.422, 0.592, 0.945, -0.986]),
        (0.2, [0.178, -0.195, -0.109, -0.195]),
        (0.2, [0.098, -0.125, 0.198, -0.199]),
    ],
)
@pytest.mark.parametrize("criterion", ["closest", "limits"])
def test_fk_of_config_inside_narrow_limits_is_reached(w, q, criterion):
    robot = _limited("paper-4link", -w, w)
    target = snakeik.fk(robot, q)  # q is inside the limits, so the target is reachable
    for res in (
        snakeik.solve(robot, target, criterion=criterion),
        solve_exact(robot, target[None], criterion=criterion),
    ):
        assert np.all(res.status == Status.REACHED), f"error_mm={res.error_mm}"
        assert np.all(res.error_mm <= 1e-6)
        assert np.all(res.q >= -w - 1e-9) and np.all(res.q <= w + 1e-9)


@pytest.mark.parametrize("w", [1.0, 0.5, 0.2])
def test_random_configurations_inside_narrow_limits_are_all_reached(w):
    robot = _limited("paper-4link", -w, w)
    q = np.random.default_rng(3).uniform(-w, w, (400, 4))
    targets = snakeik.fk(robot, q)
    for criterion in ("closest", "limits"):
        res = snakeik.solve(robot, targets, criterion=criterion)
        assert res.success.all(), np.flatnonzero(~res.success)
        assert limit_violation(res.q, robot.limits).max() <= 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("w", [3.0, 2.0, 1.0, 0.5, 0.2])
def test_random_configurations_inside_narrow_limits_are_all_reached_full(w):
    robot = _limited("paper-4link", -w, w)
    q = np.random.default_rng(3).uniform(-w, w, (2000, 4))
    targets = snakeik.fk(robot, q)
    for criterion, kw in (("closest", {}), ("limits", {}), ("closest", {"samples": 256})):
        res = snakeik.solve(robot, targets, criterion=criterion, **kw)
        assert res.success.all(), np.flatnonzero(~res.success)
        assert limit_violation(res.q, robot.limits).max() <= 1e-9
    res = snakeik.solve(robot, targets, reference=q)  # "closest" returns the reference itself
    assert np.abs(res.q - q).max() < 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_random_robots_with_limit_boxes_reach_fk_of_configurations_inside(seed):
    rng = np.random.default_rng(100 + seed)
    a = rng.uniform(5, 60, 4)
    a[2] = a[1] * rng.choice([0.3, 1.6])  # a2 > a3 and a2 < a3 (table1-2module-like)
    alpha = rng.choice([-1, 1], 4) * math.pi / 2
    lo = -rng.uniform(0.2, 2.5, 4)
    hi = rng.uniform(0.2, 2.5, 4)
    robot = snakeik.Robot(a=a, alpha=alpha, theta_offset=rng.uniform(-1, 1, 4), limits=np.stack([lo, hi], 1))
    q = lo + (hi - lo) * rng.random((300, 4))
    res = snakeik.solve(robot, snakeik.fk(robot, q), criterion=["closest", "limits"][seed % 2])
    assert res.success.all(), np.flatnonzero(~res.success)
    assert limit_violation(res.q, robot.limits).max() <= 1e-9


def test_table1_2module_asymmetric_limits():
    base = snakeik.preset("table1-2module")
    limits = np.array([[-0.3, 1.2], [-1.5, 0.4], [-0.2, 1.9], [-2.0, -0.1]])
    robot = snakeik.Robot(a=base.a, alpha=base.alpha, limits=limits)
    q = limits[:, 0] + (limits[:, 1] - limits[:, 0]) * np.random.default_rng(5).random((400, 4))
    res = snakeik.solve(robot, snakeik.fk(robot, q))
    assert res.success.all() and limit_violation(res.q, limits).max() <= 1e-9


# --- 2. full-turn limits not centred on 0: returned q must lie inside robot.limits --------------------
@pytest.mark.parametrize("preset, q", [("paper-2link", [1.0, 4.0]), ("paper-4link", [1.0, 4.0, 5.5, 0.3])])
@pytest.mark.parametrize("lo, hi", [(0.0, TWO_PI), (1.0, 1.0 + TWO_PI), (-TWO_PI, 0.0), (-TWO_PI, TWO_PI)])
def test_q_inside_full_turn_limits_not_centred_on_zero(preset, q, lo, hi):
    robot = _limited(preset, lo, hi)
    target = snakeik.fk(robot, q)
    for res in (snakeik.solve(robot, target), snakeik.solve(robot, target[None])):
        assert np.all(res.success)
        qq = np.asarray(res.q).reshape(-1)
        assert np.all(qq >= lo - 1e-9) and np.all(qq <= hi + 1e-9), qq


@pytest.mark.parametrize("preset", ["paper-2link", "paper-4link"])
def test_wide_limits_closest_returns_the_representative_nearest_the_reference(preset):
    robot = _limited(preset, -TWO_PI, TWO_PI)
    q = np.random.default_rng(4).uniform(-TWO_PI, TWO_PI, (200, robot.n))
    res = snakeik.solve(robot, snakeik.fk(robot, q), reference=q)
    assert res.success.all() and np.abs(res.q - q).max() < 1e-9  # not merely equal modulo 2 pi


# --- 3. with limits, error_mm of an unreachable target: the nearest point inside the limits ----------
@pytest.mark.parametrize(
    "preset, w, target, q_known",
    [
        ("paper-4link", 0.5, [100.0, 0.0, 60.0], [-0.2739, -0.3723, 0.5, -0.5]),  # 2.565 mm (was 7.10)
        ("paper-4link", 0.5, [-128.24, 0.0, 0.0], [-0.5, -0.5, -0.5, -0.5]),  # 217.4 mm (was 248.5)
        ("paper-2link", 0.5, [-64.12, 0.0, 0.0], [-0.5, 0.5]),  # 120.7 mm (was 124.3)
    ],
)
def test_unreachable_with_limits_reports_nearest_in_limits_distance(preset, w, target, q_known):
    robot = _limited(preset, -w, w)
    target = np.array(target)
    bound = float(np.linalg.norm(snakeik.fk(robot, q_known) - target))  # q_known is inside the limits
    for res in (snakeik.solve(robot, target), solve_exact(robot, target[None])):
        assert np.all(res.status == Status.UNREACHABLE)
        assert np.all(res.error_mm <= bound + 1e-6), (res.error_mm, bound)
        assert limit_violation(res.q, robot.limits).max() <= 1e-12
        assert np.allclose(
            res.error_mm, np.linalg.norm(snakeik.fk(robot, res.q) - target, axis=-1), atol=1e-9
        )


@pytest.mark.parametrize(
    "preset, w, n",
    [
        ("paper-4link", 0.5, 12),
        ("paper-2link", 0.5, 30),
        pytest.param("paper-4link", 1.0, 60, marks=pytest.mark.slow),
        pytest.param("paper-4link", 2.0, 60, marks=pytest.mark.slow),
        pytest.param("paper-2link", 1.0, 200, marks=pytest.mark.slow),
    ],
)
def test_unreachable_with_limits_matches_an_independent_search(preset, w, n):
    robot = _limited(preset, -w, w)
    rng = np.random.default_rng(8)
    d = rng.normal(size=(n, 3))
    p = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0, 1.1 * robot.reach, (n, 1))
    res = snakeik.solve(robot, p)
    un = ~res.success
    assert un.sum() >= 5
    oracle = _oracle_distance(robot, p[un])
    # "nearest found": never worse than the brute-force search by more than 1e-3 mm (or 0.1 %)
    assert np.all(res.error_mm[un] <= oracle + np.maximum(1e-3, 1e-3 * oracle)), (
        res.error_mm[un] - oracle
    ).max()
    assert np.all(oracle > 1e-6)  # and none of them is reachable inside the limits


# --- 4. an empty batch returns empty arrays ---------------------------------------------------------
@pytest.mark.parametrize("preset", ["paper-4link", "paper-2link"])
@pytest.mark.parametrize("criterion", ["closest", "limits"])
def test_empty_batch(preset, criterion):
    robot = snakeik.preset(preset)
    res = snakeik.solve(robot, np.empty((0, 3)), criterion=criterion)
    assert res.q.shape == (0, robot.n) and res.error_mm.shape == (0,) and res.status.shape == (0,)
    assert res.extras["nearest_point"].shape == (0, 3)


# --- 5. "closest": no branch jump when the reference is next to an exact solution (theta4 near pi) ----
def test_closest_no_branch_jump_near_theta4_pi():
    robot = snakeik.preset("paper-4link")
    ref = np.array([2.39582, 0.06727, -0.97832, 3.10966])
    q_true = np.array([2.39812, 0.06994, -0.97820, 3.11195])  # 0.0042 rad from ref, an exact solution
    target = snakeik.fk(robot, q_true)
    for res in (snakeik.solve(robot, target, reference=ref), solve_exact(robot, target[None], reference=ref)):
        assert np.all(res.success)
        # was (2.8958, -1.2627, 2.889, 0.8629): 3.59 rad away
        assert np.linalg.norm(wrap_angle(res.q - ref)) <= np.linalg.norm(wrap_angle(q_true - ref)) + 1e-9


def _tracked_path(robot, q0, q1, steps=201):
    """Largest joint step (rad) when each solution is the reference of the next target."""
    Q = q0 + np.linspace(0, 1, steps)[:, None] * (q1 - q0)
    prev, worst = Q[0], 0.0
    for p in snakeik.fk(robot, Q):
        s = np.asarray(snakeik.solve(robot, p, reference=prev).q)
        worst = max(worst, float(np.abs(wrap_angle(s - prev)).max()))
        prev = s
    return worst


@pytest.mark.parametrize(
    "q0, q1",
    [
        # paths of the tester's report (seeded) through theta4 = pi, where the old solver jumped 2.4-2.8 rad
        ([2.39582, 0.06727, -0.97832, 3.10966], [2.855, 0.601, -0.954, 3.568]),
        ([-1.265, 1.081, -1.888, 2.778], [-0.948, -0.021, -1.862, 3.12]),
    ],
)
def test_path_tracking_through_the_fold_does_not_jump(q0, q1):
    robot = snakeik.preset("paper-4link")
    assert _tracked_path(robot, np.array(q0), np.array(q1)) < 0.05  # path steps are <= 0.006 rad


# --- 6. "closest" returns the reference when the target is FK of the reference, also at u = 0 ---------
def test_closest_returns_reference_at_u_zero():
    robot = snakeik.preset("paper-4link")
    t4 = math.acos(-robot.a[2] / robot.a[3])  # u = a3 + a4 cos(theta4) = 0: tip on joint 3's axis
    ref = np.array([1.7663, 0.6651, 1.3182, t4])
    res = snakeik.solve(robot, snakeik.fk(robot, ref), reference=ref)
    assert res.success
    np.testing.assert_allclose(
        wrap_angle(res.q - ref), 0.0, atol=1e-6
    )  # was theta3 = 1.7794 instead of 1.3182


def test_closest_returns_reference_at_u_zero_batch():
    robot = snakeik.preset("paper-4link")
    q = np.random.default_rng(21).uniform(-np.pi, np.pi, (300, 4))
    q[:, 3] = math.acos(-robot.a[2] / robot.a[3]) * np.sign(q[:, 3])
    res = solve_exact(robot, snakeik.fk(robot, q), reference=q)
    assert res.success.all()
    assert np.abs(wrap_angle(res.q - q)).max() < 1e-6


# --- 7. huge finite targets: UNREACHABLE, the straight pose aimed at them, finite error, no warnings ---
@pytest.mark.parametrize("preset", ["paper-4link", "paper-2link"])
@pytest.mark.parametrize("mag", [1e8, 1e80, 1e160, 1e200, 1e300])
def test_huge_target_no_crash(preset, mag):
    robot = snakeik.preset(preset)
    target = np.array([0.6, -0.48, 0.64]) * mag  # unit direction
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        single = snakeik.solve(robot, target)
        batch = snakeik.solve(robot, np.stack([target, -target, [mag, 0.0, 0.0]]))
    for res in (single, batch):
        assert np.all(res.status == Status.UNREACHABLE)
        assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.error_mm))
    # aimed at the target: the error is |p| - reach up to the first link's sideways offset
    assert abs(float(single.error_mm) - (mag - robot.reach)) <= max(robot.a[0], 1e-15 * mag)
    assert abs(float(batch.error_mm[2]) - (mag - robot.reach)) <= max(1e-9, 1e-15 * mag)


# --- 8. single-target and batch paths agree (angles compared wrapped: at the seam they may differ by 2 pi)
@pytest.mark.parametrize("preset", ["paper-4link", "paper-2link", "table1-2module"])
def test_single_equals_batch_wrapped(preset):
    robot = snakeik.preset(preset)
    rng = np.random.default_rng(9)
    q = rng.uniform(-math.pi, math.pi, (200, robot.n))
    q[:20] = math.pi * rng.choice([-1.0, 1.0], (20, robot.n))  # on the wrap seam
    targets = snakeik.fk(robot, q)
    batch = snakeik.solve(robot, targets)
    for i, t in enumerate(targets):
        one = snakeik.solve(robot, t)
        assert np.abs(wrap_angle(one.q - batch.q[i])).max() < 1e-5
        assert int(one.status) == int(batch.status[i])
