"""The exact solver: round trips, near-singular targets, unreachable targets, shapes, errors.

Reference values come from outside the solver: snakeik.fk (the DH chain of Eq. 14),
hand-derived distances (a torus for the 2-link module, the reach sphere in the
horizontal plane) and dense FK point clouds.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik import Status
from snakeik.ik.exact.solver import solve_exact
from snakeik.model.angles import wrap_angle
from snakeik.paper.workspace import paper_workspace, subsample_indices

TOL_MM = 1e-6
ROBOTS = ("paper-2link", "paper-4link")
P2 = snakeik.preset("paper-2link")
P4 = snakeik.preset("paper-4link")


def _check_round_trip(robot, targets, res):
    """Every target reached, error_mm = |fk(q) - target| by the independent DH chain."""
    tip = snakeik.fk(robot, res.q)
    err = np.linalg.norm(tip - targets, axis=-1)
    assert np.isfinite(res.q).all()
    assert np.all(err <= TOL_MM), f"max error {err.max()} mm"
    assert np.allclose(res.error_mm, err, atol=1e-12)
    assert res.success.all() and np.all(res.status == Status.REACHED)
    assert np.all(res.iterations == 1)


@pytest.mark.parametrize("name", ROBOTS)
def test_workspace_subsample_round_trip(name):
    robot = snakeik.preset(name)
    q, targets = paper_workspace(robot)
    idx = subsample_indices(len(q), 4000)
    res = snakeik.solve(robot, targets[idx])
    _check_round_trip(robot, targets[idx], res)
    assert res.method == "exact" and res.tolerance_mm == TOL_MM


@pytest.mark.parametrize("name", (*ROBOTS, "table1-1module", "table1-2module"))
def test_random_configurations(name):
    robot = snakeik.preset(name)
    q = np.random.default_rng(7).uniform(-math.pi, math.pi, (3000, robot.n))
    targets = snakeik.fk(robot, q)
    _check_round_trip(robot, targets, snakeik.solve(robot, targets))


@pytest.mark.parametrize("name", ROBOTS)
def test_edge_of_reach_and_special_configurations(name):
    robot = snakeik.preset(name)
    rng = np.random.default_rng(11)
    special = np.array([0.0, math.pi / 2, -math.pi / 2, math.pi, -math.pi])
    q = rng.choice(special, (2000, robot.n))
    q[:500, 1:] = 0.0  # straight snake: |p| = reach, in the xy-plane
    q[:500, 0] = rng.uniform(-math.pi, math.pi, 500)
    q[500:1000] += rng.normal(0, 1e-9, (500, robot.n))  # a hair off the singularities
    targets = snakeik.fk(robot, q)
    assert np.allclose(np.linalg.norm(targets[:500], axis=-1), robot.reach)
    _check_round_trip(robot, targets, snakeik.solve(robot, targets))


def test_targets_on_the_base_axis_4link():
    # theta1 = +-pi/2, theta3 chosen so the tip lands on the z axis (x = y = 0)
    robot = P4
    z = np.linspace(-100, 100, 41)
    targets = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=-1)
    res = snakeik.solve(robot, targets)
    # reachable on the axis: the FK cloud says |z| up to ~ 116 mm is reachable ...
    cloud = snakeik.fk(robot, np.random.default_rng(0).uniform(-math.pi, math.pi, (200_000, 4)))
    near_axis = cloud[np.hypot(cloud[:, 0], cloud[:, 1]) < 0.5]
    zmax = np.abs(near_axis[:, 2]).max()
    inside = np.abs(z) < zmax - 2.0
    _check_round_trip(robot, targets[inside], snakeik.solve(robot, targets[inside]))
    assert res.success[inside].all()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4))
def test_property_round_trip_4link(q):
    target = snakeik.fk(P4, q)
    res = snakeik.solve(P4, target)
    assert res.error_mm <= TOL_MM
    assert np.linalg.norm(snakeik.fk(P4, res.q) - target) <= TOL_MM


_NEAR_SINGULAR = st.sampled_from([0.0, math.pi / 2, -math.pi / 2, math.pi, -math.pi, math.acos(-11 / 53.12)])


@settings(max_examples=80, deadline=None)
@given(
    st.lists(_NEAR_SINGULAR, min_size=4, max_size=4),
    st.lists(st.sampled_from([0.0, 1e-12, -1e-9, 1e-6, -1e-4]), min_size=4, max_size=4),
)
def test_property_near_singular_4link(base, delta):
    q = np.add(base, delta)
    target = snakeik.fk(P4, q)
    res = snakeik.solve(P4, target)
    assert res.success and res.error_mm <= TOL_MM
    assert np.linalg.norm(snakeik.fk(P4, res.q) - target) <= TOL_MM


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(_NEAR_SINGULAR, st.floats(-math.pi, math.pi)), min_size=2, max_size=2))
def test_property_round_trip_2link(q):
    target = snakeik.fk(P2, q)
    res = snakeik.solve(P2, target)
    assert res.success and np.linalg.norm(snakeik.fk(P2, res.q) - target) <= TOL_MM


# ----------------------------------------------------------------------------- unreachable
def _torus_distance(p, a1, a2):
    """Distance from p to the 2-link surface: a circle of radius a2 about (a1, 0) swept about z."""
    r = np.hypot(p[..., 0], p[..., 1])
    return np.minimum(np.abs(np.hypot(r - a1, p[..., 2]) - a2), np.abs(np.hypot(r + a1, p[..., 2]) - a2))


def test_unreachable_2link_off_surface_distance_is_exact():
    rng = np.random.default_rng(5)
    pts = rng.uniform(-80, 80, (3000, 3))
    res = snakeik.solve(P2, pts)
    d = _torus_distance(pts, 11.0, 53.12)
    off = d > 1e-3
    assert off.sum() > 2900
    assert np.all(res.status[off] == Status.UNREACHABLE) and not res.success[off].any()
    assert np.allclose(res.error_mm, d, atol=1e-9)
    assert np.allclose(np.linalg.norm(snakeik.fk(P2, res.q) - pts, axis=-1), res.error_mm, atol=1e-12)
    assert np.allclose(res.extras["nearest_point"], snakeik.fk(P2, res.q), atol=1e-12)


def test_unreachable_2link_along_the_normal():
    rng = np.random.default_rng(6)
    q = np.stack([rng.uniform(-3, 3, 200), rng.uniform(-1, 1, 200)], axis=-1)
    tip = snakeik.fk(P2, q)
    o1 = snakeik.fk_joints(P2, q)[:, 1]
    d = rng.uniform(0.01, 2.0, 200)
    unit = (tip - o1) / np.linalg.norm(tip - o1, axis=-1, keepdims=True)
    res = snakeik.solve(P2, tip + d[:, None] * unit)
    assert np.all(res.status == Status.UNREACHABLE)
    assert np.allclose(res.error_mm, d, atol=1e-9)
    assert np.allclose(res.tip, tip, atol=1e-9)


def test_unreachable_4link_horizontal_beyond_reach():
    ang = np.linspace(-math.pi, math.pi, 25, endpoint=False)
    R = P4.reach + np.linspace(0.5, 100, 25)
    pts = np.stack([R * np.cos(ang), R * np.sin(ang), np.zeros_like(R)], axis=-1)
    res = snakeik.solve(P4, pts)
    assert np.all(res.status == Status.UNREACHABLE)
    assert np.allclose(res.error_mm, R - P4.reach, atol=1e-6)


def test_unreachable_4link_nearest_point_beats_dense_cloud():
    rng = np.random.default_rng(8)
    dirs = rng.normal(size=(40, 3))
    pts = dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * rng.uniform(130, 200, (40, 1))
    res = snakeik.solve(P4, pts)
    assert np.all(res.status == Status.UNREACHABLE) and np.isfinite(res.error_mm).all()
    assert np.all(res.error_mm >= np.linalg.norm(pts, axis=1) - P4.reach - 1e-9)
    cloud = snakeik.fk(P4, rng.uniform(-math.pi, math.pi, (100_000, 4)))
    brute = np.array([np.linalg.norm(cloud - p, axis=1).min() for p in pts])
    assert np.all(res.error_mm <= brute + 1e-6)
    assert np.allclose(np.linalg.norm(snakeik.fk(P4, res.q) - pts, axis=-1), res.error_mm, atol=1e-12)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-200, 200), min_size=3, max_size=3), st.sampled_from(ROBOTS))
def test_property_any_target_is_an_outcome(p, name):
    robot = snakeik.preset(name)
    res = snakeik.solve(robot, p)
    assert np.isfinite(res.q).all() and np.isfinite(res.error_mm)
    assert np.isclose(res.error_mm, np.linalg.norm(snakeik.fk(robot, res.q) - p), atol=1e-12)
    assert bool(res.success) == (res.error_mm <= TOL_MM)
    assert int(res.status) == (Status.REACHED if res.success else Status.UNREACHABLE)
    if np.linalg.norm(p) > robot.reach:
        assert not res.success and res.error_mm >= np.linalg.norm(p) - robot.reach - 1e-9


def test_mixed_batch_never_nan():
    pts = np.array([[500.0, 0, 0], [0, 0, 0], [1e-12, 0, 1e-12], [60.0, 10, -20], [0, 0, 500.0]])
    for robot in (P2, P4):
        res = snakeik.solve(robot, pts)
        assert np.isfinite(res.q).all() and np.isfinite(res.error_mm).all() and np.isfinite(res.tip).all()
        assert set(np.unique(res.status)) <= {Status.REACHED, Status.UNREACHABLE}
        assert np.array_equal(res.success, res.error_mm <= TOL_MM)


# ----------------------------------------------------------------------------- shapes, frames, batches
@pytest.mark.parametrize("shape", [(), (1,), (7,), (2, 3), (2, 2, 2)])
@pytest.mark.parametrize("name", ROBOTS)
def test_batch_shapes(name, shape):
    robot = snakeik.preset(name)
    q = np.random.default_rng(1).uniform(-3, 3, (*shape, robot.n))
    targets = snakeik.fk(robot, q)
    res = snakeik.solve(robot, targets)
    assert res.q.shape == (*shape, robot.n) and res.error_mm.shape == shape
    assert res.tip.shape == (*shape, 3) and res.status.shape == shape
    assert res.extras["nearest_point"].shape == (*shape, 3)
    assert np.all(res.error_mm <= TOL_MM)


@pytest.mark.parametrize("name", ROBOTS)
def test_batch_equals_loop(name):
    robot = snakeik.preset(name)
    rng = np.random.default_rng(2)
    targets = np.concatenate(
        [snakeik.fk(robot, rng.uniform(-3, 3, (40, robot.n))), rng.uniform(-150, 150, (10, 3))]
    )
    batch = solve_exact(robot, targets)
    for i, t in enumerate(targets):
        one = solve_exact(robot, t[None])
        # angles compared wrapped: at the wrap seam the two may differ by 2 pi
        assert np.abs(wrap_angle(one.q[0] - batch.q[i])).max() <= 1e-12
        assert one.status[0] == batch.status[i]
        assert np.isclose(one.error_mm[0], batch.error_mm[i], atol=1e-12)


def test_world_frame_base_and_insertion():
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [5.0, -3.0, 2.0]
    robot = P4.with_base(T).with_insertion(12.5)
    q = np.random.default_rng(4).uniform(-3, 3, (50, 4))
    targets = snakeik.fk(robot, q)
    res = snakeik.solve(robot, targets)
    _check_round_trip(robot, targets, res)
    assert np.allclose(res.extras["nearest_point"], targets, atol=1e-9)
    one = snakeik.solve(robot, targets[0])
    assert one.error_mm <= TOL_MM and np.allclose(one.tip, targets[0], atol=1e-9)


def test_theta_offsets_respected():
    robot = snakeik.Robot(a=P4.a, alpha=P4.alpha, theta_offset=[0.3, -0.2, 0.1, 0.5])
    q = np.random.default_rng(9).uniform(-3, 3, (200, 4))
    targets = snakeik.fk(robot, q)
    _check_round_trip(robot, targets, snakeik.solve(robot, targets))


def test_mirrored_twists_supported():
    robot = snakeik.Robot(a=P4.a, alpha=-P4.alpha)
    q = np.random.default_rng(10).uniform(-3, 3, (300, 4))
    targets = snakeik.fk(robot, q)
    _check_round_trip(robot, targets, snakeik.solve(robot, targets))


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "robot, what",
    [
        (snakeik.Robot(a=[11, 53.12, 11], alpha=[-math.pi / 2, math.pi / 2, 0.0]), "has 3 links"),
        (snakeik.Robot(a=[11, 53.12], alpha=[0.3, 0.0]), "twists"),
        (snakeik.Robot(a=[11, 53.12], alpha=[-math.pi / 2, math.pi / 2], d=[1.0, 0.0]), "d ="),
        (snakeik.Robot(a=[11, 20, 20, 5], alpha=[-math.pi / 2, math.pi / 2] * 2), "a_2 == a_3"),
    ],
)
def test_unsupported_robot_raises(robot, what):
    with pytest.raises(ValueError, match="supports the paper's lead modules") as info:
        snakeik.solve(robot, [10.0, 0.0, 0.0])
    assert what in str(info.value)


@pytest.mark.parametrize(
    "options, exc, msg",
    [
        ({"criterion": "fastest"}, ValueError, "criterion must be one of"),
        ({"samples": -1}, ValueError, "samples must be >= 0"),
        ({"samples": 2.5}, TypeError, "samples must be an integer"),
        ({"tol_mm": 0.0}, ValueError, "tol_mm must be finite and > 0"),
        ({"tol_mm": "small"}, TypeError, "tol_mm must be a number"),
        ({"reference": [0.0, 1.0]}, ValueError, r"reference must have shape \(\.\.\., 4\)"),
        ({"reference": np.zeros((3, 4))}, ValueError, "one row per target"),
        ({"reference": [0.0, np.nan, 0.0, 0.0]}, ValueError, "reference must be finite"),
        ({"criterion": "clearance"}, ValueError, "needs obstacles"),
        ({"obstacles": "organs"}, TypeError, "obstacles must be snakeik.Spheres"),
        ({"link_radius": -1.0}, ValueError, "link_radius must be finite and >= 0"),
        ({"bogus": 1}, TypeError, "unknown option"),
    ],
)
@pytest.mark.parametrize("n_targets", [1, 5])
def test_bad_options_raise(options, exc, msg, n_targets):
    targets = snakeik.fk(P4, np.zeros((n_targets, 4)))
    with pytest.raises(exc, match=msg):
        snakeik.solve(P4, targets[0] if n_targets == 1 else targets, **options)


@pytest.mark.parametrize("options", [{}, {"criterion": "limits"}, {"samples": 8}])
def test_pieces_of_a_batch_equal_one_call(options):
    # every row is solved alone by the core (a batch is a loop over one target): slices and threads
    # give the same answers bit for bit
    rng = np.random.default_rng(21)
    targets = np.concatenate([snakeik.fk(P4, rng.uniform(-3, 3, (40, 4))), [[300.0, 0, 0]]])
    ref = rng.uniform(-1, 1, (41, 4))
    whole = solve_exact(P4, targets, reference=ref, **options)
    parts = [
        solve_exact(P4, targets[k : k + 7], reference=ref[k : k + 7], **options) for k in range(0, 41, 7)
    ]
    np.testing.assert_array_equal(np.concatenate([p.q for p in parts]), whole.q)
    np.testing.assert_array_equal(np.concatenate([p.status for p in parts]), whole.status)
    threaded = solve_exact(
        P4, np.repeat(targets, 60, axis=0), reference=np.repeat(ref, 60, axis=0), threads=2, **options
    )
    np.testing.assert_array_equal(threaded.q, np.repeat(whole.q, 60, axis=0))


@pytest.mark.parametrize("seed", range(12))
def test_other_link_lengths_twist_signs_and_offsets(seed):
    # the derivation only needs d = 0 and twists +-pi/2: random modules of that form
    rng = np.random.default_rng(100 + seed)
    while True:
        a = rng.uniform([0, 5, 0, 5], [60, 60, 60, 60])
        if abs(a[1] - a[2]) > 1.0:
            break
    n = 2 if seed % 3 == 0 else 4
    robot = snakeik.Robot(
        a=a[:n], alpha=rng.choice([-1, 1], n) * math.pi / 2, theta_offset=rng.uniform(-1, 1, n)
    )
    q = rng.uniform(-math.pi, math.pi, (300, n))
    targets = snakeik.fk(robot, q)
    _check_round_trip(robot, targets, snakeik.solve(robot, targets))
    for t in targets[:5]:
        assert snakeik.solve(robot, t).error_mm <= TOL_MM
