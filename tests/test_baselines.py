"""Iterative baselines: Jacobian transpose, DLS, SVD-DLS, CCD, hinge FABRIK (issue 5)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from agreement import ITERATIVE_Q_RAD, PROBE_RAD, angle_gap, one_ulp_up
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik import Status
from snakeik.ik.iterative.driver import Chain, chain_frames
from snakeik.ik.iterative.jacobian import position_jacobian
from snakeik.model.angles import wrap_angle
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.experiments.baselines import run_workspace

METHODS = ("jacobian-transpose", "dls", "svd-dls", "ccd", "fabrik")
#: Methods that converge to 1e-3 mm from a nearby start on every robot.
LOCAL = {"dls": {}, "svd-dls": {}}
ROBOTS = ("paper-2link", "paper-4link", "snake-3module")  # 2, 4 and 6 links
TOL_MM = 1e-3


def _easy(robot, k=20, seed=0):
    """Targets = FK of small random configurations, and a start 0.1 rad away from them."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.5, 0.5, (k, robot.n))
    return q, snakeik.fk(robot, q), q + rng.uniform(-0.1, 0.1, q.shape)


def _random_robot(rng, n):
    return snakeik.Robot(
        a=rng.uniform(5, 40, n),
        alpha=rng.choice([-math.pi / 2, math.pi / 2, 0.3], n),
        d=rng.uniform(-5, 5, n),
        theta_offset=rng.uniform(-1, 1, n),
    )


# ---------------------------------------------------------------- kinematics used by the loop


@pytest.mark.parametrize("n", [1, 3, 6])
def test_chain_frames_match_fk_frames(n):
    rng = np.random.default_rng(n)
    robot = _random_robot(rng, n)
    q = rng.uniform(-3, 3, (7, n))
    F = chain_frames(Chain(robot), q.T)
    ref = snakeik.fk_frames(robot, q)  # (7, n+1, 4, 4)
    for got, col in ((F.o, 3), (F.x, 0), (F.y, 1), (F.z, 2)):
        np.testing.assert_allclose(np.transpose(got, (2, 0, 1)), ref[..., :3, col], atol=1e-12)
    np.testing.assert_allclose(
        np.transpose(position_jacobian(F), (2, 1, 0)), snakeik.jacobian(robot, q), atol=1e-12
    )


def test_wrap_angle_keeps_fk():
    robot = snakeik.preset("paper-4link")
    q = np.array([[7.0, -9.5, math.pi, 20.0]])
    w = wrap_angle(q)
    assert np.all((w >= -math.pi) & (w < math.pi))
    np.testing.assert_allclose(snakeik.fk(robot, w), snakeik.fk(robot, q), atol=1e-9)


# ---------------------------------------------------------------- convergence


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("method", sorted(LOCAL))
def test_converges_on_easy_targets(method, name):
    robot = snakeik.preset(name)
    _q, t, q0 = _easy(robot)
    res = snakeik.solve(robot, t, method=method, q0=q0, max_iterations=2000, **LOCAL[method])
    assert res.success.all(), res.error_mm.max()
    assert (res.status == Status.CONVERGED).all()
    assert res.error_mm.max() <= TOL_MM
    np.testing.assert_allclose(res.tip, t, atol=TOL_MM)


@pytest.mark.parametrize("method", ["dls", "svd-dls"])
@pytest.mark.parametrize("name", ROBOTS)
def test_dls_converges_from_zero_pose(method, name):
    """The paper's profile (lambda = 1, alpha = 1, start at q = 0) solves easy targets quickly."""
    robot = snakeik.preset(name)
    rng = np.random.default_rng(5)
    t = snakeik.fk(robot, rng.uniform(-0.3, 0.3, (20, robot.n)))
    res = snakeik.solve(robot, t, method=method)
    assert res.success.all()
    assert res.iterations.max() < 50


@pytest.mark.parametrize(
    "method, options", [("ccd", {}), ("jacobian-transpose", {"gain": "buss"}), ("fabrik", {})]
)
def test_first_order_methods_converge_on_easy_targets(method, options):
    """CCD, FABRIK and the (Buss-gain) transpose converge on the 2-link module; on 4 and
    6 links they converge linearly (zig-zag along the redundant solution set), so most
    but not all easy targets reach 1e-3 mm within 2000 iterations (docs/baselines.md)."""
    two = snakeik.preset("paper-2link")
    _, t, q0 = _easy(two)
    res = snakeik.solve(two, t, method=method, q0=q0, **options)
    assert res.success.all() and res.iterations.max() <= 10
    for name in ("paper-4link", "snake-3module"):
        robot = snakeik.preset(name)
        _q, t, q0 = _easy(robot)
        res = snakeik.solve(robot, t, method=method, q0=q0, max_iterations=2000, **options)
        assert res.success.mean() >= 0.9, name
        assert res.error_mm.max() < 0.05, name


def test_ccd_error_never_increases():
    """Each CCD joint update is the exact 1-D minimiser, so a sweep cannot increase the error."""
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(8)
    t = snakeik.fk(robot, rng.uniform(-3, 3, (50, 4)))
    prev = np.linalg.norm(snakeik.fk(robot, np.zeros(4)) - t, axis=-1)
    for k in (1, 2, 5, 10, 30):
        err = snakeik.solve(robot, t, method="ccd", max_iterations=k).error_mm
        assert np.all(err <= prev + 1e-9)
        prev = err


def test_fabrik_converges_on_planar_chain():
    """With parallel axes a hinge is a planar ball joint, where FABRIK is known to converge."""
    planar = snakeik.Robot(a=[30.0, 20.0, 10.0], alpha=[0.0, 0.0, 0.0])
    rng = np.random.default_rng(2)
    q = rng.uniform(-0.8, 0.8, (20, 3))
    t = snakeik.fk(planar, q)
    res = snakeik.solve(planar, t, method="fabrik", max_iterations=2000)
    assert res.success.all(), res.error_mm.max()


def test_fabrik_position_only_backward_pass_stalls():
    """Documented: without matching hinge axes the backward pass stops short of the target
    (here on the 2-link module: where the reaching sphere meets joint 1's circle)."""
    robot = snakeik.preset("paper-2link")
    _q, t, q0 = _easy(robot)
    axes = snakeik.solve(robot, t, method="fabrik", q0=q0)
    plain = snakeik.solve(robot, t, method="fabrik", q0=q0, match_axes=False)
    assert axes.success.all()
    assert not plain.success.any() and np.median(plain.error_mm) > 0.5
    np.testing.assert_allclose(plain.tip, snakeik.fk(robot, plain.q), atol=1e-12)


def test_dls_and_svd_dls_take_the_same_step():
    """Buss Sec. 7: J^T (J J^T + l^2 I)^-1 = sum sigma/(sigma^2 + l^2) v u^T."""
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(9)
    t = snakeik.fk(robot, rng.uniform(-2, 2, (30, 4)))
    q0 = rng.uniform(-2, 2, (30, 4))
    for damping in (1.0, 7.5):
        a = snakeik.solve(robot, t, method="dls", q0=q0, max_iterations=1, damping=damping)
        b = snakeik.solve(robot, t, method="svd-dls", q0=q0, max_iterations=1, damping=damping)
        np.testing.assert_allclose(a.q, b.q, atol=1e-10)


def test_dls_step_matches_formula():
    """One DLS step from q0 equals the closed form built from snakeik.jacobian."""
    robot = snakeik.preset("paper-4link")
    q0 = np.array([0.3, -0.7, 1.1, 0.4])
    t = np.array([40.0, 30.0, -20.0])
    J = snakeik.jacobian(robot, q0)
    e = t - snakeik.fk(robot, q0)
    lam, alpha = 2.0, 0.5
    expected = q0 + alpha * J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(3), e)
    res = snakeik.solve(robot, t, method="dls", q0=q0, max_iterations=1, damping=lam, gain=alpha)
    np.testing.assert_allclose(res.q, wrap_angle(expected), atol=1e-12)
    res = snakeik.solve(robot, t, method="jacobian-transpose", q0=q0, max_iterations=1, gain=1e-4)
    np.testing.assert_allclose(res.q, wrap_angle(q0 + 1e-4 * J.T @ e), atol=1e-12)


def test_ccd_single_joint_step_is_optimal():
    """For one hinge, one CCD sweep lands on the angle closest to the target (brute-force check)."""
    robot = snakeik.Robot(a=[20.0], alpha=[0.4], d=[3.0])
    t = np.array([5.0, 14.0, 9.0])
    res = snakeik.solve(robot, t, method="ccd", max_iterations=1)
    grid = np.linspace(-math.pi, math.pi, 200001)[:, None]
    best = np.linalg.norm(snakeik.fk(robot, grid) - t, axis=-1).min()
    assert res.error_mm == pytest.approx(best, abs=1e-6)


# ---------------------------------------------------------------- result contract


@pytest.mark.parametrize("method", METHODS)
def test_error_is_fk_distance_and_q_finite(method):
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(4)
    t = snakeik.fk(robot, rng.uniform(-3, 3, (40, 4)))
    t[0] = [500.0, 0.0, 0.0]  # unreachable
    res = snakeik.solve(robot, t, method=method, max_iterations=60)
    assert np.isfinite(res.q).all()
    np.testing.assert_allclose(res.tip, snakeik.fk(robot, res.q), atol=1e-12)
    np.testing.assert_allclose(
        res.error_mm, np.linalg.norm(snakeik.fk(robot, res.q) - t, axis=-1), atol=1e-12
    )
    np.testing.assert_array_equal(res.success, res.error_mm <= res.tolerance_mm)
    np.testing.assert_array_equal(res.success, res.status == Status.CONVERGED)
    assert res.method == method
    assert not res.success[0] and res.status[0] == Status.MAX_ITERATIONS and res.iterations[0] == 60
    assert (res.iterations <= 60).all()
    assert res.extras["time_s"].shape == (40,) and (res.extras["time_s"] > 0).all()


@pytest.mark.parametrize("method", METHODS)
def test_start_at_answer_returns_at_once(method):
    robot = snakeik.preset("paper-4link")
    q = np.array([[0.3, -1.2, 2.0, 0.5], [-2.5, 0.1, -0.4, 1.9]])
    res = snakeik.solve(robot, snakeik.fk(robot, q), method=method, q0=q)
    np.testing.assert_array_equal(res.iterations, 0)
    np.testing.assert_array_equal(res.status, Status.CONVERGED)
    np.testing.assert_array_equal(res.q, q)


@pytest.mark.parametrize("method", METHODS)
def test_max_iterations_zero_returns_start(method):
    robot = snakeik.preset("paper-4link")
    t = np.array([30.0, 40.0, 10.0])
    res = snakeik.solve(robot, t, method=method, max_iterations=0)
    np.testing.assert_array_equal(res.q, np.zeros(4))
    assert res.iterations == 0 and res.status == Status.MAX_ITERATIONS


@pytest.mark.parametrize(
    ("method", "options"),
    [*((m, {}) for m in METHODS), ("jacobian-transpose", {"gain": "buss"})],
    ids=[*METHODS, "jacobian-transpose-buss"],
)
def test_batch_equals_loop(method, options):
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(7)
    t = snakeik.fk(robot, rng.uniform(-3, 3, (6, 4)))
    q0 = rng.uniform(-1, 1, (6, 4))
    batch = snakeik.solve(robot, t, method=method, q0=q0, max_iterations=25, **options)
    compared = 0
    for i in range(6):
        one = snakeik.solve(robot, t[i], method=method, q0=q0[i], max_iterations=25, **options)
        # A batch and its row run the same numpy code on arrays of other lengths, which numpy
        # may give to other SIMD kernels: not bit for bit (tests/agreement.py).  Where the
        # answer is well posed (a target one ulp away gives q within PROBE_RAD) q agrees to
        # ITERATIVE_Q_RAD; the transpose at unit gain diverges here and is chaotic (one ulp
        # moves its q by 1.9-3.1 rad on all six targets), so there only its honest error is
        # checked, and the transpose with Buss's gain (one-ulp response <= 1.5e-14 rad) is compared.
        probe = snakeik.solve(robot, one_ulp_up(t[i]), method=method, q0=q0[i], max_iterations=25, **options)
        if angle_gap(probe.q, one.q) <= PROBE_RAD:
            compared += 1
            assert angle_gap(one.q, batch.q[i]) <= ITERATIVE_Q_RAD
            assert one.iterations == batch.iterations[i]
            assert one.status == batch.status[i]
        err = np.linalg.norm(snakeik.fk(robot, one.q) - t[i])
        assert float(one.error_mm) == pytest.approx(err, rel=1e-12, abs=1e-12)
        assert bool(one.success) == (float(one.error_mm) <= float(one.tolerance_mm))
    if (method, options) != ("jacobian-transpose", {}):  # well posed: one-ulp responses <= 1e-10 rad
        assert compared == 6


@pytest.mark.parametrize("shape", [(), (5,), (2, 3)])
def test_batch_shapes_and_per_target_q0(shape):
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(1)
    q = rng.uniform(-0.5, 0.5, (*shape, 4))
    res = snakeik.solve(robot, snakeik.fk(robot, q), method="dls", q0=q)
    assert res.q.shape == (*shape, 4) and res.error_mm.shape == shape
    assert np.all(res.iterations == 0)


def test_world_frame_base_is_honoured():
    robot = snakeik.preset("paper-4link").with_insertion(25.0)
    q = np.array([0.4, -0.3, 0.2, 0.6])
    t = snakeik.fk(robot, q)
    res = snakeik.solve(robot, t, method="svd-dls")
    assert res.success
    np.testing.assert_allclose(snakeik.fk(robot, res.q), t, atol=TOL_MM)


def test_fabrik_returns_true_joint_angles():
    """Hinge FABRIK reports a joint vector whose FK is the reported tip, and joint positions from it."""
    robot = snakeik.preset("snake-3module")
    rng = np.random.default_rng(11)
    t = snakeik.fk(robot, rng.uniform(-2, 2, (25, robot.n)))
    res = snakeik.solve(robot, t, method="fabrik", max_iterations=40)
    assert res.q.shape == (25, robot.n) and np.isfinite(res.q).all()
    assert np.all((res.q >= -math.pi) & (res.q < math.pi))
    np.testing.assert_allclose(res.tip, snakeik.fk(robot, res.q), atol=1e-12)
    pts = snakeik.fk_joints(robot, res.q)
    np.testing.assert_allclose(
        np.linalg.norm(np.diff(pts, axis=-2), axis=-1), np.broadcast_to(robot.a, (25, robot.n)), atol=1e-9
    )


def test_clamp_limits_keeps_iterates_inside():
    limits = np.array([[-0.2, 0.2], [-0.5, 0.1], [-0.2, 0.2], [-0.3, 0.3]])
    robot = snakeik.Robot(a=[11.0, 53.12, 11.0, 53.12], alpha=[-math.pi / 2, math.pi / 2] * 2, limits=limits)
    t = snakeik.fk(robot, [1.0, 1.0, 1.0, 1.0])  # outside the limits
    for method in METHODS:
        res = snakeik.solve(robot, t, method=method, clamp_limits=True, max_iterations=50)
        assert np.all(res.q >= limits[:, 0] - 1e-15) and np.all(res.q <= limits[:, 1] + 1e-15), method


def test_stall_detection():
    """An unreachable target: DLS stops improving and is declared STALLED."""
    robot = snakeik.preset("paper-4link")
    t = np.array([[400.0, 10.0, 5.0], [40.0, 30.0, 20.0]])
    res = snakeik.solve(robot, t, method="dls", stall_iterations=10, stall_tol_mm=1e-6)
    assert res.status[0] == Status.STALLED and res.iterations[0] < 500
    assert res.error_mm[0] >= np.linalg.norm(t[0]) - robot.reach - 1e-9  # no pose does better
    assert res.status[1] == Status.CONVERGED


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.6, 0.6), min_size=4, max_size=4))
def test_property_dls_fk_of_solution(q):
    robot = snakeik.preset("paper-4link")
    t = snakeik.fk(robot, q)
    res = snakeik.solve(robot, t, method="dls", q0=np.asarray(q) + 0.05)
    assert res.success
    np.testing.assert_allclose(snakeik.fk(robot, res.q), t, atol=TOL_MM)


# ---------------------------------------------------------------- bad options


@pytest.mark.parametrize(
    "method, options, exc, words",
    [
        ("dls", {"gain": -1.0}, ValueError, "gain"),
        ("dls", {"gain": "buss"}, TypeError, "gain"),
        ("jacobian-transpose", {"gain": "fast"}, ValueError, "gain"),
        ("dls", {"damping": 0.0}, ValueError, "damping"),
        ("svd-dls", {"damping": -1.0}, ValueError, "damping"),
        ("dls", {"damping": "x"}, TypeError, "damping"),
        ("ccd", {"max_iterations": 2.5}, TypeError, "max_iterations"),
        ("ccd", {"max_iterations": -1}, ValueError, "max_iterations"),
        ("fabrik", {"tol_mm": 0.0}, ValueError, "tol_mm"),
        ("fabrik", {"tol_mm": float("nan")}, ValueError, "tol_mm"),
        ("dls", {"q0": [0.0, 0.0]}, ValueError, "q0"),
        ("dls", {"q0": np.zeros((3, 4))}, ValueError, "q0"),
        ("dls", {"q0": [0.0, np.nan, 0.0, 0.0]}, ValueError, "q0"),
        ("ccd", {"stall_iterations": 0}, ValueError, "stall_iterations"),
        ("ccd", {"stall_tol_mm": -1.0}, ValueError, "stall_tol_mm"),
        ("fabrik", {"clamp_limits": "yes"}, TypeError, "clamp_limits"),
        ("fabrik", {"match_axes": 1}, TypeError, "match_axes"),
        ("ccd", {"gain": 1.0}, TypeError, "gain"),  # CCD has no gain
        ("dls", {"max_iter": 5}, TypeError, "max_iter"),
    ],
)
def test_bad_options_raise_clear_errors(method, options, exc, words):
    robot = snakeik.preset("paper-4link")
    with pytest.raises(exc, match=words):
        snakeik.solve(robot, np.array([[30.0, 40.0, 10.0], [20.0, 10.0, 5.0]]), method=method, **options)


# ---------------------------------------------------------------- Table 5 experiment


def test_run_workspace_figures_are_consistent():
    out = run_workspace("dls", subsample=300, timing_sample=3, max_iterations=100)
    n = out["n_targets"]
    assert n == 300 and sum(out["error_bins"].values()) == n
    assert out["success_1mm"] == pytest.approx(out["error_bins"]["le_1mm"] / n)
    assert out["success_3mm"] == pytest.approx(
        (out["error_bins"]["le_1mm"] + out["error_bins"]["1_to_3mm"]) / n
    )
    assert out["success_1mm"] > 0.9  # the paper: 98.9 % for DLS
    assert sum(out["status_counts"].values()) == n
    assert out["iterations_max"] <= 100 and out["options"] == {"max_iterations": 100}
    frac = out["curve"]["fraction_converged"]
    assert all(b >= a for a, b in itertools.pairwise(frac)) and frac[-1] == pytest.approx(out["converged"])
    assert out["single"]["n"] == 3 and sum(out["single"]["estimated_time_bins"].values()) == n
    paper = {r["method"]: r for r in paper_data.table5()}["jacobian_dls"]
    assert out["paper"]["e_le_1mm"] == int(paper["e_le_1mm"]) == 192389


def test_run_workspace_rejects_bad_arguments():
    with pytest.raises(ValueError, match="n_links"):
        run_workspace("dls", n_links=3)
    with pytest.raises(ValueError, match="subsample"):
        run_workspace("dls", subsample=0)
    with pytest.raises(ValueError, match="unknown method"):
        run_workspace("newton", subsample=10)
    with pytest.raises(TypeError, match="max_iter"):
        run_workspace("dls", subsample=10, timing_sample=0, max_iter=3)


@pytest.mark.parametrize("method", METHODS)
def test_singular_starts_and_targets_stay_finite(method):
    """Straight snake start (q0 = 0, a singular pose), targets on the base axis, at the
    base point and at full reach: no warnings, finite angles, consistent errors."""
    import warnings

    robot = snakeik.preset("paper-4link")
    t = np.array(
        [[100.0, 0.0, 0.0], [0.0, 0.0, 0.0], [robot.reach, 0.0, 0.0], [0.0, 0.0, 40.0], [-60.0, 0.0, 0.0]]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = snakeik.solve(robot, t, method=method, max_iterations=100)
    assert np.isfinite(res.q).all()
    np.testing.assert_allclose(
        res.error_mm, np.linalg.norm(snakeik.fk(robot, res.q) - t, axis=-1), atol=1e-12
    )
    assert res.status[2] == Status.CONVERGED and res.iterations[2] == 0  # q0 = 0 is the answer


@pytest.mark.slow
@pytest.mark.parametrize("method, key", [("dls", "jacobian_dls"), ("svd-dls", "jacobian_svd_dls")])
def test_full_workspace_dls_matches_table5(method, key):
    """Full 194,481-target workspace (SNAKEIK_SLOW=1): the damped methods land within
    1.5 percentage points of the paper's Table 5 success at 1 mm and at 3 mm."""
    out = run_workspace(method, timing_sample=0)
    row = {r["method"]: r for r in paper_data.table5()}[key]
    total = out["n_targets"]
    assert total == 194_481
    paper_1 = int(row["e_le_1mm"]) / total
    paper_3 = (int(row["e_le_1mm"]) + int(row["e_1_to_3mm"])) / total
    assert abs(out["success_1mm"] - paper_1) < 0.015
    assert abs(out["success_3mm"] - paper_3) < 0.015
