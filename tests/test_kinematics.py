"""Forward kinematics and Jacobian against values from outside the code."""

import csv
import math
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import snakeik
from snakeik import fk, fk_frames, fk_joints, jacobian

# the paper's Table 3 as printed (package data of snakeik.paper, read here without its parser)
DATA = resources.files("snakeik.paper").joinpath("data")
ROWS = list(
    csv.DictReader(DATA.joinpath("table3_arbitrary_points.csv").read_text(encoding="utf-8").splitlines())
)
#: Row 14's printed angles give a tip 0.763 mm from its printed "actual tip";
#: no single-angle typo explains it (best single-angle fix leaves 0.32 mm).
ROW14_OFFSET_MM = 0.7629


def _row(r):
    n = int(r["module_links"])
    q = [float(r[f"theta{i}"]) for i in range(1, n + 1)]
    actual = [float(r[k]) for k in ("actual_x", "actual_y", "actual_z")]
    return n, np.array(q), np.array(actual)


@pytest.mark.parametrize("row", ROWS, ids=[r["id"] for r in ROWS])
def test_table3_actual_tips(row):
    """FK of Table 3's joint angles gives its 'actual tip' columns (angles printed to 3 decimals)."""
    n, q, actual = _row(row)
    robot = snakeik.preset("paper-2link" if n == 2 else "paper-4link")
    err = np.linalg.norm(fk(robot, q) - actual)
    if row["id"] == "14":
        assert err == pytest.approx(ROW14_OFFSET_MM, abs=1e-3)
    else:
        assert err < 0.07


def test_table1_as_printed_does_not_reproduce_table3():
    """Table 1 as printed (53.12 mm first) misses every Table 3 tip by > 7 mm."""
    errs = []
    for row in ROWS:
        n, q, actual = _row(row)
        robot = snakeik.preset("table1-1module" if n == 2 else "table1-2module")
        errs.append(np.linalg.norm(fk(robot, q) - actual))
    assert min(errs) > 7.0


# ---------------------------------------------------------------- independent formulation
def _rot(axis, ang):
    """Rodrigues rotation matrix, written independently of snakeik."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K


def _poe_fk(robot, q):
    """Product of exponentials: T(q) = exp(S1 q1) ... exp(Sn qn) M."""
    R, p = np.eye(3), np.zeros(3)
    axes, points = [], []
    for i in range(robot.n):  # home configuration, built from elementary motions
        axes.append(R[:, 2].copy())
        points.append(p.copy())
        R0 = _rot([0, 0, 1], robot.theta_offset[i])
        p = p + R @ (R0 @ np.array([robot.a[i], 0, robot.d[i]]))
        R = R @ R0 @ _rot([1, 0, 0], robot.alpha[i])
    M_p = p
    G_R, G_p = np.eye(3), np.zeros(3)
    for w, c, qi in zip(axes, points, q, strict=True):
        Ri = _rot(w, qi)
        # exp of a pure rotation about the line through c with direction w
        G_p = G_p + G_R @ (c - Ri @ c)
        G_R = G_R @ Ri
    return G_R @ M_p + G_p


@settings(max_examples=60, deadline=None)
@given(q=arrays(np.float64, 4, elements=st.floats(-math.pi, math.pi)))
def test_fk_matches_product_of_exponentials(q):
    robot = snakeik.preset("paper-4link")
    assert np.allclose(fk(robot, q), _poe_fk(robot, q), atol=1e-9, rtol=0)


@settings(max_examples=30, deadline=None)
@given(
    q=arrays(np.float64, 6, elements=st.floats(-math.pi, math.pi)),
    d=arrays(np.float64, 6, elements=st.floats(-20, 20)),
    off=arrays(np.float64, 6, elements=st.floats(-1, 1)),
)
def test_fk_matches_poe_with_offsets(q, d, off):
    robot = snakeik.Robot.from_modules(3, d=d, theta_offset=off)
    assert np.allclose(fk(robot, q), _poe_fk(robot, q), atol=1e-9, rtol=0)


def test_hand_derived_cases():
    r2 = snakeik.preset("paper-2link")
    # straight: tip on +x at 64.12 mm
    assert np.allclose(fk(r2, [0, 0]), [64.12, 0, 0], atol=1e-12)
    # theta1 = pi/2 swings the chain into +y
    assert np.allclose(fk(r2, [math.pi / 2, 0]), [0, 64.12, 0], atol=1e-12)
    # theta2 = pi/2 with alpha1 = -pi/2: joint-2 axis is -y, so link 2 turns to -z
    assert np.allclose(fk(r2, [0, math.pi / 2]), [11, 0, -53.12], atol=1e-12)
    # the paper's extra point EP = (11, 0, 0) is the default tip of link 1
    assert np.allclose(fk_joints(r2, [0, 0])[1], [11, 0, 0], atol=1e-12)


def test_insertion_and_base_pose():
    r = snakeik.preset("paper-4link")
    q = np.array([0.3, -0.2, 0.5, 0.1])
    moved = r.with_insertion(25.0)
    assert np.allclose(fk(moved, q), fk(r, q) + np.array([25.0, 0.0, 0.0]), atol=1e-12)
    T = np.eye(4)
    T[:3, :3] = _rot([0, 0, 1], math.pi / 2)
    T[:3, 3] = [1, 2, 3]
    based = r.with_base(T).with_insertion(10.0)
    expect = T[:3, :3] @ (fk(r, q) + np.array([10.0, 0.0, 0.0])) + T[:3, 3]
    assert np.allclose(fk(based, q), expect, atol=1e-12)
    assert np.allclose(fk_joints(based, q)[0], [1, 12, 3], atol=1e-12)


# ---------------------------------------------------------------- Jacobian
@settings(max_examples=40, deadline=None)
@given(q=arrays(np.float64, 4, elements=st.floats(-math.pi, math.pi)))
def test_jacobian_matches_central_differences(q):
    robot = snakeik.preset("paper-4link")
    h = 1e-6
    J = jacobian(robot, q)
    fd = np.stack([(fk(robot, q + h * e) - fk(robot, q - h * e)) / (2 * h) for e in np.eye(4)], axis=-1)
    assert J.shape == (3, 4)
    assert np.allclose(J, fd, atol=1e-6)


def test_jacobian_with_base_pose():
    robot = snakeik.preset("paper-4link").with_base(
        np.block([[_rot([1, 1, 0], 0.7), np.ones((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])
    )
    q = np.array([0.1, 0.9, -0.4, 1.3])
    h = 1e-6
    fd = np.stack([(fk(robot, q + h * e) - fk(robot, q - h * e)) / (2 * h) for e in np.eye(4)], axis=-1)
    assert np.allclose(jacobian(robot, q), fd, atol=1e-6)


# ---------------------------------------------------------------- batch shapes
@pytest.mark.parametrize("shape", [(), (5,), (3, 4)])
def test_batch_shapes_match_loop(shape):
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(1)
    q = rng.uniform(-math.pi, math.pi, (*shape, 4))
    tip, pts, frames, J = fk(robot, q), fk_joints(robot, q), fk_frames(robot, q), jacobian(robot, q)
    assert tip.shape == (*shape, 3)
    assert pts.shape == (*shape, 5, 3)
    assert frames.shape == (*shape, 5, 4, 4)
    assert J.shape == (*shape, 3, 4)
    flat = q.reshape(-1, 4)
    for k, qk in enumerate(flat):
        idx = np.unravel_index(k, shape) if shape else ()
        assert np.allclose(tip[idx], fk(robot, qk), atol=1e-12)
        assert np.allclose(pts[idx][-1], tip[idx], atol=1e-12)
        assert np.allclose(frames[idx][-1, :3, 3], tip[idx], atol=1e-12)
        assert np.allclose(J[idx], jacobian(robot, qk), atol=1e-12)


# ---------------------------------------------------------------- bad input
def test_bad_input_messages():
    robot = snakeik.preset("paper-4link")
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\).*got shape \(3,\)"):
        fk(robot, [0, 0, 0])
    with pytest.raises(ValueError, match=r"q must be finite.*batch index 1"):
        fk(robot, [[0, 0, 0, 0], [0, np.nan, 0, 0]])
    with pytest.raises(ValueError, match=r"q must be finite.*batch index \(1, 0\)"):
        fk(robot, np.array([[[0, 0, 0, 0]], [[np.inf, 0, 0, 0]]]))
    with pytest.raises(TypeError, match="q must be numeric"):
        fk(robot, ["a", "b", "c", "d"])
    with pytest.raises(ValueError, match=r"q must have shape"):
        jacobian(robot, 1.0)
    with pytest.raises(TypeError, match=r"robot must be a snakeik\.Robot"):
        fk("paper-4link", [0, 0, 0, 0])


@settings(max_examples=40, deadline=None)
@given(
    q=arrays(np.float64, 4, elements=st.floats(-math.pi, math.pi)),
    ins=st.floats(-50, 50),
    yaw=st.floats(-math.pi, math.pi),
)
def test_scalar_tip_path_equals_vectorized(q, ins, yaw):
    """fk() on one configuration takes a plain-float path; it must equal the batch path."""
    T = np.eye(4)
    T[:3, :3] = _rot([0.3, -0.5, 1.0], yaw)
    T[:3, 3] = [4, -2, 9]
    for robot in (
        snakeik.preset("paper-4link"),
        snakeik.preset("paper-4link").with_base(T).with_insertion(ins),
    ):
        single = fk(robot, q)
        batch = fk(robot, q[None, :])[0]
        assert single.shape == (3,)
        assert np.allclose(single, batch, atol=1e-12, rtol=0)
        assert np.allclose(single, fk_joints(robot, q)[-1], atol=1e-12, rtol=0)
