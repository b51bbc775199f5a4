"""Scene files: the Fig. 9 scene, round trips, and bad-input messages."""

import json
import math

import numpy as np
import pytest

from snakeik.safety.scene import PathSpec, Scene, builtin_scene, builtin_scenes, load_scene

GOOD = {
    "name": "t",
    "robot": "paper-4link",
    "link_radius_mm": 2.0,
    "path": {
        "type": "sphere_circle",
        "center": [30.0, 25.0, 55.0],
        "radius_squared": 33.0,
        "n_points": 100,
        "via_points": 10,
    },
    "obstacles": [
        {"name": "A", "center": [0.0, 40.0, 50.0], "radius": 10.0},
        {"name": "B", "center": [-20.0, 25.0, 12.0], "radius": 8.0},
    ],
}


def _bad(mutate):
    d = json.loads(json.dumps(GOOD))
    mutate(d)
    return d


def test_paper_fig9_scene():
    assert "paper_fig9" in builtin_scenes()
    sc = builtin_scene("paper_fig9")
    assert sc.robot == "paper-4link" and sc.link_radius == 3.0 and len(sc.obstacles) == 3
    dense = sc.path.dense()
    assert dense.shape == (100, 3)
    # Eq. 18: (x - 30)^2 + (y - 25)^2 + (z - 55)^2 = 33
    lhs = ((dense - [30.0, 25.0, 55.0]) ** 2).sum(axis=1)
    np.testing.assert_allclose(lhs, 33.0, atol=1e-9)
    via = sc.via_points()
    assert via.shape == (10, 3)
    np.testing.assert_array_equal(sc.path.via_indices(), np.arange(0, 100, 10))
    np.testing.assert_allclose(via, dense[::10])
    np.testing.assert_allclose(via[0], [30.0 + math.sqrt(33.0), 25.0, 55.0], atol=1e-12)  # start = +x
    # the obstacles stay off the path itself
    gap = np.linalg.norm(dense[:, None] - sc.obstacles.centers, axis=-1) - sc.obstacles.radii
    assert gap.min() > 5.0


def test_load_scene_accepts_a_builtin_name_and_a_scene_is_obstacles():
    sc = load_scene("paper_fig9")
    from snakeik.safety.obstacles import Spheres

    s = Spheres.coerce(sc)
    np.testing.assert_array_equal(s.centers, sc.obstacles.centers)
    assert s.names == ("A", "B", "C")


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_round_trip(tmp_path, suffix):
    sc = Scene.from_dict(GOOD)
    f = tmp_path / f"scene{suffix}"
    if suffix == ".json":
        f.write_text(json.dumps(sc.to_dict()))
    else:
        import tomli_w

        f.write_text(tomli_w.dumps(sc.to_dict()))
    back = load_scene(f)
    np.testing.assert_allclose(back.via_points(), sc.via_points(), atol=1e-12)
    np.testing.assert_array_equal(back.obstacles.radii, [10.0, 8.0])
    assert back.obstacles.names == ("A", "B") and back.link_radius == 2.0
    assert back.make_robot().name == "paper-4link"


def test_points_path_and_circle_parameterisation():
    sc = Scene.from_dict(
        _bad(lambda d: d.__setitem__("path", {"type": "points", "points": [[1, 2, 3], [4, 5, 6]]}))
    )
    np.testing.assert_array_equal(sc.via_points(), [[1, 2, 3], [4, 5, 6]])
    ps = PathSpec.from_dict(
        {
            "center": [0, 0, 0],
            "radius": 2.0,
            "normal": [0, 0, 1],
            "start": [1, 0, 0],
            "n_points": 4,
            "via_points": 2,
        }
    )
    np.testing.assert_allclose(ps.dense(), [[2, 0, 0], [0, 2, 0], [-2, 0, 0], [0, -2, 0]], atol=1e-12)
    np.testing.assert_array_equal(ps.via_indices(), [0, 2])


@pytest.mark.parametrize(
    "mutate, message",
    [
        (
            lambda d: d["obstacles"][1].__setitem__("radius", -3.0),
            r"obstacles\[1\] \('B'\): radius must be >= 0 mm, got -3.0",
        ),
        (lambda d: d["obstacles"][0].pop("radius"), r"obstacles\[0\] \('A'\): missing field 'radius'"),
        (lambda d: d["obstacles"][0].pop("center"), r"obstacles\[0\] \('A'\): missing field 'center'"),
        (
            lambda d: d["obstacles"][1].__setitem__("center", [1.0, float("nan"), 2.0]),
            r"obstacles\[1\] \('B'\): center\[1\] must be finite \(no NaN or inf\)",
        ),
        (
            lambda d: d["obstacles"][0].__setitem__("radius", float("inf")),
            r"obstacles\[0\] \('A'\): radius must be finite",
        ),
        (
            lambda d: d["obstacles"][0].__setitem__("center", [1.0, 2.0]),
            r"obstacles\[0\] \('A'\): center must be 3 numbers",
        ),
        (
            lambda d: d["obstacles"][0].__setitem__("radius", "big"),
            r"obstacles\[0\] \('A'\): radius must be a number",
        ),
        (
            lambda d: d["obstacles"][0].__setitem__("radious", 3.0),
            r"obstacles\[0\] \('A'\): unknown key\(s\) \['radious'\]",
        ),
        (
            lambda d: d["obstacles"][1].__setitem__("name", "A"),
            r"obstacle names must be unique, repeated: \['A'\]",
        ),
        (lambda d: d.__setitem__("colour", "red"), r"unknown key\(s\) \['colour'\]"),
        (lambda d: d.pop("obstacles"), r"missing field 'obstacles'"),
        (lambda d: d.pop("path"), r"missing field 'path'"),
        (lambda d: d.__setitem__("link_radius_mm", -1.0), r"link_radius_mm must be >= 0 mm"),
        (lambda d: d["path"].__setitem__("type", "ellipse"), r"path: type must be one of"),
        (lambda d: d["path"].__setitem__("radius", 5.0), r"path: give exactly one of 'radius'"),
        (
            lambda d: d["path"].__setitem__("via_points", 200),
            r"path: via_points \(200\) must be <= n_points \(100\)",
        ),
        (lambda d: d["path"].__setitem__("n_points", 1.5), r"path: n_points must be an integer"),
        (lambda d: d["path"].__setitem__("normal", [0, 0, 0]), r"path: normal must be a non-zero vector"),
        (
            lambda d: d["path"].__setitem__("start", [0, 0, 2]),
            r"path: start .* must not be parallel to normal",
        ),
        (lambda d: d["path"].__setitem__("spin", 1), r"path: unknown key\(s\) \['spin'\]"),
        (lambda d: d["path"].__setitem__("radius_squared", -33.0), r"path: radius_squared must be > 0"),
    ],
)
def test_bad_scene_messages(mutate, message):
    with pytest.raises(ValueError, match=message):
        Scene.from_dict(_bad(mutate), source="bad.toml")


def test_bad_scene_message_names_the_file(tmp_path):
    f = tmp_path / "organs.toml"
    f.write_text(
        'robot = "paper-4link"\n[path]\ntype = "points"\npoints = [[1.0, 2.0, 3.0]]\n'
        '[[obstacles]]\nname = "liver"\ncenter = [0.0, 0.0, nan]\nradius = 4.0\n'
    )
    with pytest.raises(
        ValueError, match=r"organs.toml: obstacles\[0\] \('liver'\): center\[2\] must be finite"
    ):
        load_scene(f)
    f.write_text("robot = \n")
    with pytest.raises(ValueError, match=r"organs.toml: cannot parse TOML"):
        load_scene(f)
    with pytest.raises(FileNotFoundError, match="scene file not found"):
        load_scene(tmp_path / "missing.toml")
    (tmp_path / "scene.yaml").write_text("x: 1")
    with pytest.raises(ValueError, match=r"must end in \.toml or \.json"):
        load_scene(tmp_path / "scene.yaml")


def test_obstacles_key_and_deprecated_organs_alias():
    new = Scene.from_dict(GOOD)
    old = json.loads(json.dumps(GOOD))
    old["organs"] = old.pop("obstacles")
    with pytest.warns(DeprecationWarning, match="'organs' is deprecated, use 'obstacles'"):
        back = Scene.from_dict(old, source="old.toml")
    np.testing.assert_array_equal(back.obstacles.centers, new.obstacles.centers)
    assert back.obstacles.names == new.obstacles.names == ("A", "B")
    both = json.loads(json.dumps(GOOD))
    both["organs"] = both["obstacles"]
    with pytest.raises(
        ValueError, match=r"old\.toml: give 'obstacles' or its deprecated alias 'organs', not both"
    ):
        Scene.from_dict(both, source="old.toml")
    with pytest.warns(DeprecationWarning, match=r"Scene\.organs is deprecated"):
        assert new.organs is new.obstacles


def test_deprecated_samples_key_is_n_points():
    old = json.loads(json.dumps(GOOD))
    old["path"]["samples"] = old["path"].pop("n_points")
    with pytest.warns(DeprecationWarning, match="'samples' is deprecated, use 'n_points'"):
        sc = Scene.from_dict(old)
    assert sc.path.n_points == 100
    np.testing.assert_allclose(sc.via_points(), Scene.from_dict(GOOD).via_points(), atol=0)
    old["path"]["n_points"] = 100
    with pytest.raises(ValueError, match="give 'n_points' or its deprecated alias 'samples', not both"):
        Scene.from_dict(old)


def test_builtin_scenes_use_the_new_keys():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        for name in builtin_scenes():
            assert len(builtin_scene(name).obstacles) > 0


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_save_writes_obstacles(tmp_path, suffix):
    sc = Scene.from_dict(GOOD)
    path = sc.save(tmp_path / f"scene{suffix}")
    text = path.read_text()
    assert "obstacles" in text and "organs" not in text and "n_points" in text
    back = load_scene(path)
    np.testing.assert_array_equal(back.obstacles.radii, sc.obstacles.radii)
    assert back.path.n_points == sc.path.n_points
    with pytest.raises(ValueError, match=r"must end in \.toml or \.json"):
        sc.save(tmp_path / "scene.yaml")


def test_default_obstacle_names():
    d = json.loads(json.dumps(GOOD))
    for item in d["obstacles"]:
        item.pop("name")
    assert Scene.from_dict(d).names == ("obstacle1", "obstacle2")
