"""Robot model: presets, construction, validation, files."""

import json
import math

import numpy as np
import pytest

import snakeik
from snakeik import Robot, preset, presets


def test_presets_listed_and_built():
    names = presets()
    for name in ("paper-2link", "paper-4link", "table1-1module", "table1-2module"):
        assert name in names
    r4 = preset("paper-4link")
    assert r4.n == 4 and r4.links_per_module == 2 and r4.n_modules == 2
    assert r4.a.tolist() == [11, 53.12, 11, 53.12]
    assert np.allclose(r4.alpha, [-math.pi / 2, math.pi / 2] * 2)
    assert r4.reach == pytest.approx(128.24)
    t1 = preset("table1-3module")
    assert t1.n == 6 and t1.a[:2].tolist() == [53.12, 11]
    assert np.allclose(t1.alpha[:2], [math.pi / 2, -math.pi / 2])
    assert preset("snake-3module").n == 6  # n modules -> 2n links
    assert preset("snake-6module").n == 12  # the authors' earlier 12-DOF robot


def test_unknown_preset():
    with pytest.raises(ValueError, match="unknown robot preset 'paper-3link'"):
        preset("paper-3link")
    with pytest.raises(ValueError, match="unknown robot preset"):
        preset("table1-0module")


def test_from_modules_and_arrays_are_readonly():
    r = Robot.from_modules(3, (11, 53.12), (-math.pi / 2, math.pi / 2))
    assert r.n == 6 and r.a.tolist() == [11, 53.12] * 3
    with pytest.raises(ValueError):
        r.a[0] = 5.0
    with pytest.raises(AttributeError):
        r.name = "x"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(a=[1, 2], alpha=[0]), r"alpha must have shape \(2,\)"),
        (dict(a=[], alpha=[]), "at least one link"),
        (dict(a=[1, np.nan], alpha=[0, 0]), "a must be finite"),
        (dict(a=[1, 2], alpha=[0, 0], limits=[[1, 0], [0, 1]]), r"limits\[0\] has lower > upper"),
        (dict(a=[1], alpha=[0], base=np.ones((3, 3))), r"base must be a \(4, 4\)"),
        (dict(a=[1], alpha=[0], base=2 * np.eye(4)), "rigid"),
        (dict(a=[1], alpha=[0], insertion=5, insertion_limits=[0, 1]), "outside insertion_limits"),
    ],
)
def test_validation_messages(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Robot(**kwargs)


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_save_load_round_trip(tmp_path, suffix):
    r = Robot.from_modules(
        2, (10, 40), (-1.2, 1.2), name="mine", limits=[[-1, 1], [-2, 2], [-1, 1], [-2, 2]]
    ).with_insertion(12.5)
    path = r.save(tmp_path / f"robot{suffix}")
    back = Robot.load(path)
    assert back.name == "mine" and back.insertion == 12.5
    for key in ("a", "alpha", "d", "theta_offset", "limits", "base"):
        assert np.array_equal(getattr(back, key), getattr(r, key))
    q = np.array([0.1, 0.2, 0.3, 0.4])
    assert np.allclose(snakeik.fk(back, q), snakeik.fk(r, q), atol=1e-12)


def test_load_module_description(tmp_path):
    path = tmp_path / "r.toml"
    path.write_text('name = "three"\nmodules = 3\nlink_lengths = [11.0, 53.12]\n')
    r = Robot.load(path)
    assert r.n == 6 and r.name == "three"


def test_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="robot file not found"):
        Robot.load(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match=r"bad.json: cannot parse JSON"):
        Robot.load(bad)
    unk = tmp_path / "unk.json"
    unk.write_text(json.dumps({"a": [1], "alpha": [0], "lenghts": [1]}))
    with pytest.raises(ValueError, match=r"unknown robot keys \['lenghts'\]"):
        Robot.load(unk)
    missing = tmp_path / "missing.json"
    missing.write_text(json.dumps({"a": [1]}))
    with pytest.raises(ValueError, match="missing required key 'alpha'"):
        Robot.load(missing)
    txt = tmp_path / "r.yaml"
    txt.write_text("a: 1")
    with pytest.raises(ValueError, match=r"r.yaml: robot file must end in .toml or .json"):
        Robot.load(txt)


def test_sub_chain_and_at_origin():
    r = preset("snake-3module").with_insertion(30)
    lead = r.sub_chain(4, 6)
    assert lead.n == 2 and lead.a.tolist() == [11, 53.12]
    assert r.at_origin().insertion == 0.0
    with pytest.raises(ValueError, match="empty"):
        r.sub_chain(6, 6)


def test_file_reader_edge_cases(tmp_path):
    """One reader serves robots and scenes: BOM accepted, non-table top level rejected."""
    bom = tmp_path / "bom.json"
    bom.write_bytes(b"\xef\xbb\xbf" + json.dumps({"a": [5.0], "alpha": [0.0]}).encode())
    assert Robot.load(bom).a.tolist() == [5.0]
    lst = tmp_path / "list.json"
    lst.write_text("[1, 2, 3]")
    with pytest.raises(ValueError, match=r"list\.json: expected a table/object at the top level, got list"):
        Robot.load(lst)
    bad = tmp_path / "bad.toml"
    bad.write_text("a = [1,\n")
    with pytest.raises(ValueError, match=r"bad.toml: cannot parse TOML"):
        Robot.load(bad)


def test_base_reflection_is_rejected():
    # an orthonormal matrix with det = -1 (mirror in the x-y plane) is not a rotation
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=r"base must be a proper rotation \(det = \+1.*got det = -1"):
        Robot(a=[1.0], alpha=[0.0], base=mirror)
    with pytest.raises(ValueError, match="base must be a proper rotation"):
        preset("paper-4link").with_base(mirror)
    # a proper rotation within ROTATION_TOL is accepted
    from snakeik.model.tolerances import ROTATION_TOL

    c, s = math.cos(0.3), math.sin(0.3)
    rz = np.array([[c, -s, 0, 5.0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    assert np.array_equal(Robot(a=[1.0], alpha=[0.0], base=rz).base, rz)
    nudged = rz.copy()
    nudged[0, 0] += ROTATION_TOL / 10
    Robot(a=[1.0], alpha=[0.0], base=nudged)
    nudged[0, 0] += 10 * ROTATION_TOL
    with pytest.raises(ValueError, match="rigid"):
        Robot(a=[1.0], alpha=[0.0], base=nudged)


@pytest.mark.parametrize(
    "robot, expected",
    [
        (preset("paper-2link"), 1),
        (preset("paper-4link"), 2),
        (preset("snake-6module"), 6),
        (Robot(a=[30.0, 20.0, 10.0], alpha=[0.0] * 3), 1),  # trailing link is not a module
        (Robot(a=[30.0, 20.0, 10.0], alpha=[0.0] * 3, links_per_module=1), 3),
        (preset("snake-3module").sub_chain(0, 3), 1),
    ],
)
def test_n_modules_is_an_int(robot, expected):
    assert robot.n_modules == expected and type(robot.n_modules) is int


def test_constructor_keywords_and_replace_keep_validation():
    r = Robot(a=[1.0, 2.0], alpha=[0.0, 0.0], links_per_module=1, name="two")
    moved = r.with_insertion(4.0)
    assert moved.insertion == 4.0 and moved.name == "two" and moved.links_per_module == 1
    np.testing.assert_array_equal(moved.base_pose[:3, 3], [4.0, 0.0, 0.0])
    assert moved.at_origin().insertion == 0.0
    with pytest.raises(TypeError, match="links_per_module must be an integer"):
        Robot(a=[1.0], alpha=[0.0], links_per_module=1.5)
