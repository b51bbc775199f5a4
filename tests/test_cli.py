"""The command line: robots, fk, python -m snakeik."""

import json
import subprocess
import sys

import numpy as np

import snakeik
from snakeik.cli import main


def test_robots_lists_presets(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "paper-4link" in out and "table1-2module" in out and "53.120" in out


def test_robots_json(capsys):
    assert main(["robots", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["paper-2link"]["a"] == [11.0, 53.12]


def test_fk_json(capsys):
    q = [0.907, 0.072, -1.394, 0.056]
    assert main(["fk", "--robot", "paper-4link", *map(str, q), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    robot = snakeik.preset("paper-4link")
    assert np.allclose(data["tip"], snakeik.fk(robot, q), atol=1e-12)
    assert np.array(data["joints"]).shape == (5, 3)


def test_fk_wrong_count(capsys):
    assert main(["fk", "--robot", "paper-2link", "1", "2", "3"]) == 2
    assert "has 2 joints, got 3 angles" in capsys.readouterr().err


def test_fk_robot_file(tmp_path, capsys):
    path = snakeik.Robot.from_modules(1, (10, 20), (0, 0)).save(tmp_path / "r.json")
    assert main(["fk", "--robot", str(path), "0", "0", "--json"]) == 0
    assert np.allclose(json.loads(capsys.readouterr().out)["tip"], [30, 0, 0])


def test_python_dash_m():
    out = subprocess.run(
        [sys.executable, "-m", "snakeik", "fk", "--robot", "paper-2link", "0", "0", "--json"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert json.loads(out)["tip"] == [64.12, 0.0, 0.0]
