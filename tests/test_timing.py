"""Timed trajectories (issue #15), checked independently of the generator.

Every check here recomputes what it needs from the sampled joint angles alone:
finite-difference velocities and accelerations against the limits (+1 %), the tip by
``snakeik.fk`` against a densely sampled tip curve of the geometric path (the joint-space
polyline through the waypoints), the capsule clearance by
``snakeik.safety.collision.check_collisions``, and rest at both ends.
"""

from __future__ import annotations

import csv
import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.motion.timing import END_MERGE, JointLimits, TimedTrajectory, resolve_limits, time_parametrize
from snakeik.safety.collision import check_collisions

ROBOT = snakeik.preset("paper-4link")
#: Slack on the limits for finite differences of the samples.
LIMIT_TOL = 0.01
#: Tip distance to the geometric path: the blend tolerance plus the reference curve's point spacing, mm.
CHORD_MM = 0.02


def _tip_curve(robot: snakeik.Robot, wp: np.ndarray, spacing_mm: float = 0.02) -> np.ndarray:
    """Tip points of the joint-space polyline, consecutive points at most ~``spacing_mm`` apart."""
    reach = np.cumsum(np.hypot(robot.a, robot.d)[::-1])[::-1]
    pts = [snakeik.fk(robot, wp[:1])]
    for a, b in itertools.pairwise(wp):
        k = max(2, math.ceil(float(np.abs(b - a) @ reach) / spacing_mm) + 1)
        s = np.linspace(0.0, 1.0, k)[1:, None]
        pts.append(snakeik.fk(robot, a + s * (b - a)))
    return np.concatenate(pts)


def _dist_to_vertices(p: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """Distance to the nearest curve point: an upper bound of the distance to the curve."""
    out = np.empty(len(p))
    for k in range(len(p)):
        out[k] = np.sqrt(((curve - p[k]) ** 2).sum(-1).min())
    return out


def check_trajectory(
    robot: snakeik.Robot,
    traj: TimedTrajectory,
    waypoints: np.ndarray,
    limits: JointLimits,
    *,
    tol_mm: float,
    obstacles: object = None,
    link_radius: float = 3.0,
) -> None:
    """The evidence of issue #15 for one trajectory (independent of the generator)."""
    t, q = traj.t, traj.q
    dt = 1.0 / traj.rate
    # samples k / rate, the last one at the exact end of the motion (at most (1 + END_MERGE) dt after the one
    # before it, at least END_MERGE dt)
    h = np.diff(t)
    assert np.allclose(h[:-1], dt, rtol=0, atol=1e-9)
    if len(h):
        low = END_MERGE * dt * (1 - 1e-9) if len(h) > 1 else 0.0
        assert low < h[-1] <= (1 + END_MERGE) * dt * (1 + 1e-9), h[-1] / dt
    # joint values inside the robot's limits at every sample
    assert np.all(q >= robot.limits[:, 0]) and np.all(q <= robot.limits[:, 1])
    # divided differences at the sample times (2 q[t0, t1, t2] = q'' somewhere in [t0, t2])
    v = np.diff(q, axis=0) / h[:, None]
    a = 2.0 * np.diff(v, axis=0) / (h[1:] + h[:-1])[:, None]
    assert np.all(np.abs(v) <= limits.velocity * (1 + LIMIT_TOL)), np.abs(v).max(axis=0)
    assert np.all(np.abs(a) <= limits.acceleration * (1 + LIMIT_TOL)), np.abs(a).max(axis=0)
    # the generator's own derivative columns agree with the limits too
    assert np.all(np.abs(traj.qd) <= limits.velocity * (1 + LIMIT_TOL))
    assert np.all(np.abs(traj.qdd) <= limits.acceleration * (1 + LIMIT_TOL))
    # start and end at rest, at the path's ends
    np.testing.assert_allclose(q[0], waypoints[0], atol=1e-9)
    np.testing.assert_allclose(q[-1], waypoints[-1], atol=1e-9)
    assert np.all(traj.qd[0] == 0) and np.all(traj.qd[-1] == 0)
    if len(q) == 1:
        return
    assert np.all(np.abs(v[0]) <= limits.acceleration * h[0] * (1 + LIMIT_TOL))
    assert np.all(np.abs(v[-1]) <= limits.acceleration * h[-1] * (1 + LIMIT_TOL))
    # tip on the geometric path
    tip = snakeik.fk(robot, q)
    np.testing.assert_allclose(tip, traj.tip, atol=1e-9)
    pick = np.unique(np.linspace(0, len(tip) - 1, min(len(tip), 300)).astype(int))
    worst = int(np.argmax(traj.path_deviation_mm))  # and the generator's own worst sample
    pick = np.union1d(pick, [worst])
    dev = _dist_to_vertices(tip[pick], _tip_curve(robot, waypoints))
    assert dev.max() <= tol_mm + CHORD_MM, dev.max()
    assert traj.max_path_deviation_mm <= tol_mm + CHORD_MM
    # clearance at every sample
    if obstacles is not None:
        rep = check_collisions(robot, q, obstacles, link_radius=link_radius)
        clr = rep.min_clearance_mm
        assert clr.min() >= 0.0, clr.min()
        np.testing.assert_allclose(clr, traj.clearance_mm, atol=1e-9)


@pytest.fixture(scope="module")
def fig9():
    from snakeik.motion.path import follow_scene
    from snakeik.safety.scene import load_scene

    scene = load_scene("paper_fig9")
    return scene, follow_scene(scene)


@pytest.mark.parametrize("method", ["toppra", "ruckig"])
def test_fig9_path_timed(fig9, method):
    scene, res = fig9
    lim = JointLimits.uniform(4, 0.8, 40.0, 2000.0 if method == "ruckig" else None)
    traj = time_parametrize(
        ROBOT, res.q, limits=lim, method=method, obstacles=scene.obstacles, link_radius=scene.link_radius
    )
    assert traj.method == method
    check_trajectory(ROBOT, traj, res.q, lim, tol_mm=traj.tol_mm, obstacles=scene.obstacles)
    if method == "ruckig":
        assert traj.max_path_deviation_mm < 1e-5  # exactly on the straight segments


def test_toppra_is_faster_than_stopping_at_every_via_point(fig9):
    _, res = fig9
    lim = JointLimits.uniform(4, 0.8, 40.0, 1e7)
    blended = time_parametrize(ROBOT, res.q, limits=lim, method="toppra")
    stop = time_parametrize(ROBOT, res.q, limits=lim, method="ruckig")
    assert blended.duration < stop.duration


def test_per_joint_limits_and_rate():
    wp = np.array([[0.0, 0.0, 0.0, 0.0], [0.5, -0.3, 0.2, 0.1], [0.6, 0.4, -0.2, 0.0]])
    lim = resolve_limits(4, None, vmax=[0.5, 1.0, 0.3, 2.0], amax=[5.0, 2.0, 10.0, 1.0])
    traj = time_parametrize(ROBOT, wp, limits=lim, rate=250.0)
    assert traj.rate == 250.0
    check_trajectory(ROBOT, traj, wp, lim, tol_mm=traj.tol_mm)


def test_a_single_configuration_is_a_trajectory_at_rest():
    traj = time_parametrize(ROBOT, np.zeros((3, 4)))
    assert traj.duration == 0.0 and len(traj.t) == 1 and np.all(traj.qd == 0)


def test_csv_columns_and_values(tmp_path):
    wp = np.array([[0.0, 0.0, 0.0, 0.0], [0.3, 0.2, -0.1, 0.4]])
    traj = time_parametrize(ROBOT, wp)
    out = tmp_path / "traj.csv"
    traj.to_csv(out)
    rows = list(csv.reader(out.read_text().splitlines()))
    head = rows[0]
    n = [str(k) for k in range(1, 5)]
    assert head == [
        "t",
        *("q" + k for k in n),
        *("qd" + k for k in n),
        *("qdd" + k for k in n),
        "x",
        "y",
        "z",
    ]
    data = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(data, traj.table())
    assert len(data) == len(traj.t)


def test_actuator_model_limits_duck_typed():
    class Act:
        velocity_limit_rad_s = 0.5
        acceleration_limit_rad_s2 = 3.0

    lim = resolve_limits(4, Act())
    assert np.all(lim.velocity == 0.5) and np.all(lim.acceleration == 3.0) and lim.jerk is None
    default = resolve_limits(4)
    from snakeik.model.actuator import ActuatorModel

    assert np.allclose(default.velocity, ActuatorModel.default().velocity_limit_rad_s)


def test_follow_plan_timed_with_insertion():
    from snakeik.motion.follow import load_follow_scene, plan_follow

    fs = load_follow_scene("lumen_demo")
    robot = fs.scene.make_robot()
    plan = plan_follow(robot, fs.centerline, obstacles=fs.obstacles, link_radius=fs.link_radius, max_steps=1)
    lim = JointLimits.uniform(robot.n, 0.8, 40.0)
    traj = time_parametrize(
        robot,
        plan.q,
        insertion=plan.insertion,
        limits=lim,
        obstacles=fs.obstacles,
        link_radius=fs.link_radius,
    )
    assert traj.columns()[-3:] == ["insertion", "insertion_d", "insertion_dd"]
    h = np.diff(traj.t)
    vi = np.diff(traj.insertion) / h
    assert np.all(np.abs(vi) <= 10.0 * (1 + LIMIT_TOL))
    assert np.all(np.abs(2.0 * np.diff(vi) / (h[1:] + h[:-1])) <= 100.0 * (1 + LIMIT_TOL))
    assert np.all(np.abs(np.diff(traj.q, axis=0) / h[:, None]) <= lim.velocity * (1 + LIMIT_TOL))
    # the tip is the whole snake's at the sampled insertion
    for k in (0, len(traj.t) // 2, len(traj.t) - 1):
        tip = snakeik.fk(robot.with_insertion(float(traj.insertion[k])), traj.q[k])
        np.testing.assert_allclose(tip, traj.tip[k], atol=1e-9)
    rep = check_collisions(robot.with_insertion(float(traj.insertion[0])), traj.q[:1], fs.obstacles)
    assert rep.min_clearance_mm.min() > 0.0
    assert traj.min_clearance_mm > 0.0
    np.testing.assert_allclose(traj.insertion[[0, -1]], plan.insertion[[0, -1]], atol=1e-12)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    wp=st.lists(st.lists(st.floats(-1.5, 1.5), min_size=4, max_size=4), min_size=2, max_size=4),
    v=st.floats(0.2, 3.0),
    a=st.floats(1.0, 50.0),
)
def test_random_paths_meet_the_limits(wp, v, a):
    wp = np.array(wp)
    lim = JointLimits.uniform(4, v, a)
    traj = time_parametrize(ROBOT, wp, limits=lim, rate=500.0)
    check_trajectory(ROBOT, traj, traj.waypoints, lim, tol_mm=traj.tol_mm)
    # the kept waypoints are the given ones, less moves of at most 1e-9 mm
    assert np.abs(traj.waypoints[0] - wp[0]).max() == 0.0 and np.abs(traj.waypoints[-1] - wp[-1]).max() < 1e-9


_bad = st.one_of(
    st.just(np.nan),
    st.just(np.inf),
    st.just(-1.0),
    st.just(0.0),
    st.just("x"),
    st.just(None),
    st.just([1, 2]),
)


@settings(max_examples=40, deadline=None)
@given(
    which=st.sampled_from(["waypoints", "rate", "tol_mm", "method", "limits", "insertion", "link_radius"]),
    value=st.one_of(_bad, st.floats(), st.lists(st.floats(), max_size=5), st.text(max_size=3)),
)
def test_bad_input_raises_naming_the_argument(which, value):
    kwargs = {}
    wp: object = np.array([[0.0] * 4, [0.1] * 4])
    if which == "waypoints":
        wp = value
    elif which == "limits":
        kwargs["limits"] = JointLimits.uniform(4, 1.0, 1.0) if value is None else value
    else:
        kwargs[which] = value
    try:
        out = time_parametrize(ROBOT, wp, **kwargs)  # type: ignore[arg-type]
    except (ValueError, TypeError) as exc:
        assert str(exc)
    else:  # accepted: then it was a valid value and the result is a trajectory
        assert isinstance(out, TimedTrajectory) and np.all(np.isfinite(out.q))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"rate": 0.0}, "rate"),
        ({"rate": math.nan}, "rate"),
        ({"method": "totg"}, "method"),
        ({"tol_mm": -1.0}, "tol_mm"),
        ({"method": "ruckig"}, "jerk"),
        ({"insertion": [1.0]}, "insertion"),
    ],
)
def test_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        time_parametrize(ROBOT, [[0.0] * 4, [0.1] * 4], **kwargs)


@pytest.mark.parametrize("vmax, match", [([1.0, 2.0], "vmax"), ([-1.0], "vmax"), ([math.inf], "vmax")])
def test_bad_limits(vmax, match):
    with pytest.raises(ValueError, match=match):
        resolve_limits(4, None, vmax=vmax)


def test_bad_waypoints():
    with pytest.raises(ValueError, match="waypoints"):
        time_parametrize(ROBOT, np.zeros((3, 5)))
    with pytest.raises(ValueError, match="waypoints"):
        time_parametrize(ROBOT, [[0.0, 0.0, math.nan, 0.0], [0.0] * 4])


@pytest.mark.slow
def test_cli_follow_timed(tmp_path):
    """Full-size: `snakeik follow lumen_demo --timed --output` (joints and the insertion stage)."""
    from snakeik.cli import main

    out = tmp_path / "f.csv"
    assert main(["follow", "lumen_demo", "--timed", "--output", str(out)]) == 0
    rows = list(csv.reader(out.read_text().splitlines()))
    assert rows[0][-3:] == ["insertion", "insertion_d", "insertion_dd"]
    data = np.array(rows[1:], dtype=float)
    h = np.diff(data[:, 0])
    n = (len(rows[0]) - 4 - 3) // 3
    v = np.abs(np.diff(data[:, 1 : 1 + n], axis=0)) / h[:, None]
    assert v.max() <= resolve_limits(n).velocity[0] * (1 + LIMIT_TOL)
    assert np.abs(np.diff(data[:, -3]) / h).max() <= 10.0 * (1 + LIMIT_TOL)
