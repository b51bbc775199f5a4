"""The command line: robots, fk, python -m snakeik."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import snakeik
from snakeik.cli import EXIT_BROKEN_PIPE, main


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


def test_module_subcommands_all_exist():
    # every name in COMMANDS is a module (the parser no longer skips missing ones)
    from snakeik.cli import COMMANDS, build_parser

    # a module's command is its name with "_" as "-" (sweep_report -> sweep-report); import_urdf is `import`
    # (a Python keyword cannot name a module)
    help_text = build_parser().format_help()
    commands = ["import" if name == "import_urdf" else name.replace("_", "-") for name in COMMANDS]
    listed = {line.split()[0] for line in help_text.splitlines() if line.startswith("    ") and line.split()}
    missing = [name for name in commands if name not in listed]
    assert missing == [], help_text


@pytest.mark.skipif(shutil.which("head") is None, reason="needs the head command")
@pytest.mark.parametrize("args", [["robots"], ["robots", "--json"]])
def test_closed_pipe_through_head_is_quiet(args):
    # `snakeik robots | head -1`: whether the write races head's exit or not, no traceback
    for _ in range(5):
        snake = subprocess.Popen(
            [sys.executable, "-m", "snakeik", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        head = subprocess.Popen(["head", "-1"], stdin=snake.stdout, stdout=subprocess.PIPE)
        snake.stdout.close()  # head holds the only read end
        first, _ = head.communicate(timeout=60)
        err = snake.stderr.read()
        snake.stderr.close()
        assert snake.wait(timeout=60) in (0, EXIT_BROKEN_PIPE)
        assert err == b""
        assert first.decode().startswith("paper-2link" if args == ["robots"] else "{")


def test_closed_pipe_exits_141_without_traceback():
    # the reader is gone before the first write: deterministic broken pipe
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "snakeik", "robots"], stdout=w, stderr=subprocess.PIPE, timeout=60
        )
    finally:
        os.close(w)
    assert proc.returncode == EXIT_BROKEN_PIPE == 141
    assert proc.stderr == b""
