"""Approach maps of a lesion (``snakeik.ik.approach``, ``snakeik aim``): every claim checked independently.

The best direction's pose is verified by the numpy DH chain of ``tests/oracle_aim.py`` (tip at
``lesion - standoff v``, tool axis ``v``) and its clearance by ``snakeik.ik.redundancy.min_clearance``;
feasibility follows its definition; the Fibonacci directions are unit vectors of equal area (z uniform).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import snakeik
from snakeik.cli import main
from snakeik.ik.approach import approach_map, sphere_directions
from snakeik.ik.redundancy import min_clearance
from snakeik.safety.scene import load_scene
from tests.oracle_aim import robot_tip_frames

LESION = np.array([40.0, 30.0, 40.0])


def test_sphere_directions_are_unit_and_equal_area():
    d = sphere_directions(20_000)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    # equal area on the sphere <=> z uniform on [-1, 1] (Archimedes): compare quantiles
    np.testing.assert_allclose(
        np.quantile(d[:, 2], [0.1, 0.25, 0.5, 0.75, 0.9]), [-0.8, -0.5, 0, 0.5, 0.8], atol=2e-3
    )
    assert abs(d[:, 0].mean()) < 1e-3 and abs(d[:, 1].mean()) < 1e-3


def test_map_of_the_fig9_scene():
    robot = snakeik.preset("paper-4link")
    organs = load_scene("paper_fig9").obstacles
    amap = approach_map(robot, LESION, 20.0, organs, count=2000, link_radius=3.0, margin_mm=1.0)
    assert amap.directions.shape == (2000, 3)
    assert 0 < amap.reached.sum() < 2000  # some directions reach the lesion, some cannot
    np.testing.assert_array_equal(amap.feasible, amap.reached & (amap.clearance_mm >= 1.0))
    b = amap.best
    assert b >= 0 and amap.feasible[b]
    v = amap.directions[b]
    tip, axis = robot_tip_frames(robot, amap.q[b][None], [amap.insertion[b]])
    np.testing.assert_allclose(tip[0], LESION - 20.0 * v, atol=1e-6)
    np.testing.assert_allclose(axis[0], v, atol=1e-6)
    mine = min_clearance(
        robot.with_insertion(float(amap.insertion[b])), amap.q[b], organs.centers, organs.radii, 3.0
    )
    np.testing.assert_allclose(amap.clearance_mm[b], mine, atol=1e-9)
    feasible = np.flatnonzero(amap.feasible)
    assert amap.clearance_mm[b] >= amap.clearance_mm[feasible].max() - 0.01
    assert "best direction" in amap.summary()


def test_map_without_organs_and_with_an_impossible_margin():
    robot = snakeik.preset("paper-4link")
    free = approach_map(robot, LESION, 20.0, None, count=300)
    assert np.isinf(free.clearance_mm).all() and free.best >= 0
    organs = load_scene("paper_fig9").obstacles
    none = approach_map(robot, LESION, 20.0, organs, count=300, margin_mm=1e6)
    assert none.best == -1 and not none.feasible.any() and "no feasible direction" in none.summary()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lesion": [1.0, 2.0]}, "lesion"),
        ({"standoff_mm": -1.0}, "standoff_mm"),
        ({"count": 0}, "count"),
        ({"margin_mm": float("nan")}, "margin_mm"),
    ],
)
def test_bad_input(kwargs, match):
    args = {"lesion": LESION, "standoff_mm": 20.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        approach_map(snakeik.preset("paper-4link"), args.pop("lesion"), args.pop("standoff_mm"), **args)


def test_cli_aim_writes_the_map_and_json(tmp_path, capsys):
    png = tmp_path / "map.png"
    argv = ["aim", "paper_fig9", "--lesion", "40", "30", "40", "--standoff", "20", "--directions", "500"]
    assert main([*argv, "--plot", str(png), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["directions"] == 500 and 0 < doc["feasible"] <= doc["reached"] <= 500
    assert len(doc["best"]["direction"]) == 3 and doc["plot"] == str(png)
    assert png.is_file() and png.stat().st_size > 10_000
    assert main([*argv, "--margin", "1e6"]) == 1
    assert "no feasible direction" in capsys.readouterr().out
    assert main([*argv, "--plot", str(tmp_path / "missing" / "m.png")]) == 2
    assert main(["aim", "paper_fig9", "--lesion", "40", "30", "40", "--standoff", "-5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "standoff" in err[-1]


def test_map_of_a_six_link_module():
    robot = snakeik.preset("snake-3module")
    organs = load_scene("paper_fig9").obstacles
    amap = approach_map(robot, LESION, 20.0, organs, count=200, link_radius=3.0)
    assert amap.q.shape == (200, 6) and amap.reached.sum() > 150
    b = amap.best
    assert b >= 0
    tip, axis = robot_tip_frames(robot, amap.q[b][None], [amap.insertion[b]])
    np.testing.assert_allclose(tip[0], LESION - 20.0 * amap.directions[b], atol=1e-6)
    np.testing.assert_allclose(axis[0], amap.directions[b], atol=1e-6)
