"""Regression tests for issue #18 (reliability) in the model, safety and motion layers.

Items 4 (non-finite limits, strict JSON), 7 (size bounds), 9 (errors name the
argument) and 11 (no warnings with huge coordinates).
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

import snakeik
from snakeik import Robot
from snakeik.model import bounds
from snakeik.model.geometry import capsule_sphere_clearance, norm_last, segment_point_distance
from snakeik.model.validate import as_float_array, as_points, check_int
from snakeik.motion.curves import catmull_rom, polyline_distance, resample
from snakeik.motion.follow import load_follow_scene, plan_follow
from snakeik.motion.path import follow_path, transition_steps
from snakeik.safety.collision import check_collisions, link_clearance
from snakeik.safety.scene import PathSpec, SceneError


@pytest.fixture
def R() -> Robot:
    return snakeik.preset("paper-4link")


def _strict_json(text: str) -> object:
    def bad(token: str) -> object:
        raise AssertionError(f"non-standard JSON constant {token}")

    return json.loads(text, parse_constant=bad)


# ---------------------------------------------------------------- item 4: limits, strict JSON
@pytest.mark.parametrize(
    "lim",
    [[-math.inf, -math.inf], [0.0, math.inf], [-math.inf, 0.0], [math.inf, math.inf], [math.nan, 1.0]],
)
def test_non_finite_joint_limits_rejected_naming_joint(R: Robot, lim: list[float]) -> None:
    limits = np.tile([-1.0, 1.0], (4, 1))
    limits[2] = lim
    with pytest.raises(ValueError, match=r"limits\[2\] must be finite"):
        Robot(R.a, R.alpha, limits=limits)


def test_empty_joint_range_rejected(R: Robot) -> None:
    with pytest.raises(ValueError, match=r"limits\[0\] has lower > upper"):
        Robot(R.a, R.alpha, limits=[[1.0, -1.0]] + [[-1.0, 1.0]] * 3)


def test_fixed_joint_and_full_turn_allowed(R: Robot) -> None:
    r = Robot(R.a, R.alpha, limits=[[0.2, 0.2], [-math.pi, math.pi], [-1, 1], [-1, 1]])
    res = snakeik.solve(r, snakeik.fk(r, [0.2, 0.3, 0.1, -0.2]))
    assert res.success and np.isfinite(res.q).all()


def test_insertion_limits_unbounded_side_saved_as_strict_json(R: Robot, tmp_path: object) -> None:
    r = Robot(R.a, R.alpha, insertion=5.0, insertion_limits=[0.0, math.inf])
    path = r.save(tmp_path / "r.json")  # type: ignore[operator]
    text = path.read_text()
    assert "Infinity" not in text and "NaN" not in text
    data = _strict_json(text)
    assert isinstance(data, dict) and data["insertion_limits"] == [0.0, None]
    back = Robot.load(path)
    assert back.insertion_limits.tolist() == [0.0, math.inf]
    assert back.insertion == 5.0
    assert json.dumps(r.to_dict(), allow_nan=False)


def test_insertion_limits_round_trip_toml(R: Robot, tmp_path: object) -> None:
    pytest.importorskip("tomli_w")
    r = Robot(R.a, R.alpha, insertion_limits=[-math.inf, 40.0])
    back = Robot.load(r.save(tmp_path / "r.toml"))  # type: ignore[operator]
    assert back.insertion_limits.tolist() == [-math.inf, 40.0]


def test_insertion_limits_empty_rejected(R: Robot) -> None:
    with pytest.raises(ValueError, match="insertion_limits"):
        Robot(R.a, R.alpha, insertion_limits=[-math.inf, -math.inf])


def test_robot_save_failure_leaves_old_file(R: Robot, tmp_path: object) -> None:
    target = tmp_path / "r.json"  # type: ignore[operator]
    R.save(target)
    old = target.read_text()
    (tmp_path / "d.json").mkdir()  # type: ignore[operator]
    with pytest.raises(OSError):
        R.save(tmp_path / "d.json")  # type: ignore[operator]
    assert target.read_text() == old


# ---------------------------------------------------------------- item 9: errors name the argument
@pytest.mark.parametrize("bad", ["x", None, True, "1.5"])
def test_insertion_not_a_number(R: Robot, bad: object) -> None:
    with pytest.raises(TypeError, match="insertion"):
        Robot(R.a, R.alpha, insertion=bad)  # type: ignore[arg-type]


def test_robot_json_null_insertion(R: Robot) -> None:
    data = R.to_dict() | {"insertion": None}
    with pytest.raises(TypeError, match="insertion"):
        Robot.from_dict(data)


@pytest.mark.parametrize("key", ["a", "alpha", "limits", "d"])
def test_robot_json_booleans_rejected(R: Robot, key: str) -> None:
    data = R.to_dict()
    col = data[key]
    data[key] = [[True, False]] * 4 if key == "limits" else [True, False, True, 1.0]
    assert col != data[key]
    with pytest.raises(TypeError, match=repr(key)):
        Robot.from_dict(data)


def test_bool_array_is_not_numeric(R: Robot) -> None:
    with pytest.raises(TypeError, match="a must be numeric"):
        Robot([True, False, True, False], R.alpha)
    with pytest.raises(TypeError, match="targets"):
        as_points(np.array([True, False, True]), "targets")
    with pytest.raises(TypeError, match="targets"):
        as_points("1 2 3", "targets")


def test_python_int_overflow_names_targets(R: Robot) -> None:
    with pytest.raises(ValueError, match="targets"):
        snakeik.solve(R, [10**400, 0, 0])
    with pytest.raises(ValueError, match="targets"):
        as_points([[1.0, 2.0, 3.0], [10**400, 0, 0]])


def test_float_array_fast_path_unchanged() -> None:
    x = np.array([1.0, 2.0, 3.0])
    assert as_float_array(x, "x") is x
    assert as_float_array([1, 2, 3], "x").dtype == np.float64


def test_follow_path_obstacles_none_and_bad_via_points(R: Robot) -> None:
    pts = snakeik.fk(R, np.array([[0.1, 0.2, 0.3, 0.1], [0.2, 0.1, 0.3, 0.1]]))
    res = follow_path(R, pts, None)
    assert len(res.q) == 2 and np.isfinite(res.q).all()
    with pytest.raises(TypeError, match="via_points"):
        follow_path(R, None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="via_points"):
        follow_path(R, np.zeros((0, 3)), None)


# ---------------------------------------------------------------- item 7: size bounds
def test_bounds_are_documented_positive_ints() -> None:
    names = [n for n in dir(bounds) if n.startswith("MAX_")]
    assert len(names) >= 6
    for n in names:
        v = getattr(bounds, n)
        assert isinstance(v, int) and v > 0
    assert "MAX_LINKS" in (bounds.__doc__ or "") or bounds.__doc__


def test_robot_file_modules_bomb() -> None:
    with pytest.raises(ValueError, match=r"n_modules must be <= 10000"):
        Robot.from_dict({"modules": 100_000_000})
    with pytest.raises(ValueError, match="MAX_LINKS"):
        Robot.from_modules(6000)  # 12,000 links
    with pytest.raises(ValueError, match="MAX_LINKS"):
        Robot(np.ones(bounds.MAX_LINKS + 1), np.zeros(bounds.MAX_LINKS + 1))
    assert Robot.from_modules(12).n == 24


def test_check_int_maximum() -> None:
    assert check_int(5, "k", minimum=1, maximum=5) == 5
    with pytest.raises(ValueError, match=r"k must be <= 5"):
        check_int(6, "k", minimum=1, maximum=5)


def test_follow_step_bomb() -> None:
    fs = load_follow_scene("lumen_demo")
    robot = fs.scene.make_robot()
    with pytest.raises(ValueError, match=r"step_mm .*MAX_FOLLOW_STATES"):
        plan_follow(robot, fs.centerline, step_mm=1e-9)
    with pytest.raises(ValueError, match=r"step_mm"):
        plan_follow(robot, fs.centerline, step_mm=0.001)
    with pytest.raises(ValueError, match=r"max_steps must be <="):
        plan_follow(robot, fs.centerline, max_steps=10**12)


def _circle(**extra: object) -> dict[str, object]:
    return {"type": "sphere_circle", "center": [30.0, 25.0, 55.0], "radius": 5.0, "via_points": 4} | extra


def test_scene_n_points_bomb() -> None:
    with pytest.raises(SceneError, match=r"n_points must be <= 1000000"):
        PathSpec.from_dict(_circle(n_points=10**11))
    with pytest.raises(SceneError, match=r"n_points must be an integer"):
        PathSpec.from_dict(_circle(n_points=1e11))
    with pytest.warns(DeprecationWarning), pytest.raises(SceneError, match=r"samples must be <="):
        PathSpec.from_dict(_circle(samples=10**11))
    assert PathSpec.from_dict(_circle(n_points=100)).dense().shape == (100, 3)


def test_curve_bombs() -> None:
    ctrl = np.array([[0.0, 0, 0], [10, 0, 0], [20, 5, 0]])
    with pytest.raises(ValueError, match="points_per_segment must be <="):
        catmull_rom(ctrl, 10**9)
    with pytest.raises(ValueError, match=r"points_per_segment .*MAX_CURVE_POINTS"):
        catmull_rom(np.cumsum(np.ones((100, 3)), axis=0), 50_000)
    with pytest.raises(ValueError, match=r"spacing .*MAX_CURVE_POINTS"):
        resample(ctrl, 1e-9)
    assert catmull_rom(ctrl, 24).shape == (49, 3)


def test_transition_and_samples_bombs(R: Robot) -> None:
    with pytest.raises(ValueError, match="sweep_tol_mm"):
        transition_steps(R, np.zeros(4), np.ones(4), sweep_tol_mm=1e-12)
    assert transition_steps(R, np.zeros(4), np.ones(4)) >= 1
    pts = snakeik.fk(R, np.array([[0.1, 0.2, 0.3, 0.1]]))
    with pytest.raises(ValueError, match="samples must be <="):
        follow_path(R, pts, None, samples=10**20)


def test_polyline_distance_chunked_equals_direct() -> None:
    rng = np.random.default_rng(3)
    line = rng.normal(size=(300, 3)) * 20
    pts = rng.normal(size=(5000, 3)) * 20  # 1.5e6 pairs: more than one chunk
    direct = segment_point_distance(line[None, :-1], line[None, 1:], pts[:, None]).min(axis=1)
    # chunks are the same numpy code on arrays of other shapes, which numpy may give to other
    # SIMD kernels (tests/agreement.py): equal to rounding of distances <= ~200 mm (ulp 2.8e-14
    # mm, a dozen operations), not bit for bit
    np.testing.assert_allclose(polyline_distance(pts, line), direct, rtol=0, atol=1e-12)
    assert polyline_distance(np.zeros((0, 3)), line).shape == (0,)


# ---------------------------------------------------------------- item 11: no warnings, scale-safe
@pytest.mark.parametrize(
    ("center", "radius"),
    [
        ([1e300, 0, 0], 1.0),
        ([1e300, 1e300, 1e300], 1.0),
        ([1e200, 0, 0], 1e250),
        ([-1.7e308, 1.7e308, 0], 1e308),
    ],
)
def test_clearance_huge_obstacle_finite_no_warning(R: Robot, center: list[float], radius: float) -> None:
    q = np.array([0.1, 0.2, 0.3, 0.1])
    obs = (np.array([center]), np.array([radius]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clr = link_clearance(R, q, obs)
        rep = check_collisions(R, q, obs)
    assert np.isfinite(clr).all()
    # halves: the hypot of the last case exceeds the float range; tip offsets are negligible
    expected = 2.0 * (math.hypot(*(c / 2.0 for c in center)) - radius / 2.0)
    assert np.allclose(clr, expected, rtol=1e-12)
    assert bool(rep.any) == (expected < 0)  # the 1e250 sphere swallows the robot


def test_clearance_beyond_float_range_is_inf_quietly() -> None:
    pts = np.array([[-1.7e308, -1.7e308, -1.7e308], [-1.7e308, -1.7e308, -1.69e308]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = capsule_sphere_clearance(pts, np.array([[1.7e308, 1.7e308, 1.7e308]]), np.array([0.0]))
        n = norm_last(np.array([1.7e308, 1.7e308, 1.7e308]))
    assert c.shape == (1, 1) and c[0, 0] == math.inf
    assert n == math.inf


def test_scaled_distance_matches_small_scale() -> None:
    rng = np.random.default_rng(0)
    a, b, p = (rng.normal(size=(50, 3)) for _ in range(3))
    base = segment_point_distance(a, b, p)
    big = segment_point_distance(a * 2.0**900, b * 2.0**900, p * 2.0**900)
    assert np.allclose(big / 2.0**900, base, rtol=1e-14)
    assert np.array_equal(norm_last(a), np.linalg.norm(a, axis=-1))


@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ('{"modules": 100000000}', ValueError),
        ('{"a": [true, false], "alpha": [0, 0]}', TypeError),
        ('{"a": [1, 1], "alpha": [0, 0], "insertion": null}', TypeError),
        ('{"a": [1, 1], "alpha": [0, 0], "limits": [[0, 1], [-1e999, 1]]}', ValueError),
    ],
)
def test_robot_load_errors_name_the_file(tmp_path: object, text: str, kind: type[Exception]) -> None:
    path = tmp_path / "bad_robot.json"  # type: ignore[operator]
    path.write_text(text)
    with pytest.raises(kind, match=r"^bad_robot\.json: "):
        Robot.load(path)


def test_complex_and_int_overflow_options(R: Robot) -> None:
    with pytest.raises(TypeError, match="q must be numeric"):
        snakeik.fk(R, np.array([1j, 0, 0, 0]))
    with pytest.raises(ValueError, match="link_radius"):
        link_clearance(R, np.zeros(4), (np.zeros((1, 3)), np.ones(1)), link_radius=10**400)


@pytest.mark.parametrize("method", ["exact", "paper"])
@pytest.mark.parametrize("scale", [1e154, 1e300])
def test_follow_path_huge_via_point_unreachable_no_warning(R: Robot, method: str, scale: float) -> None:
    from snakeik.ik.avoidance import exact_candidates

    pts = np.array([snakeik.fk(R, [0.1, 0.2, 0.3, 0.1]), [scale, -scale, scale]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = follow_path(R, pts, None, method=method)
        cands = exact_candidates(R, pts[1])
    assert np.isfinite(res.q).all()
    assert cands.q.shape == (0, 4)
    assert len(exact_candidates(R, pts[0]).q) > 0
