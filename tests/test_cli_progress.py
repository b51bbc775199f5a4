"""Issue #26 item 6: progress on stderr when it is not a terminal, silenced by ``--no-progress``.

One mechanism (:mod:`snakeik._progress`): a tqdm bar on a terminal, else a line every
``$SNAKEIK_PROGRESS_INTERVAL`` seconds (default 5 s, never more often) with done/total and ETA.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from snakeik import _progress
from snakeik.cli import main

LINE = re.compile(
    r"^(?P<desc>.+): (?P<done>[\d,]+)/(?P<total>[\d,]+) \((?P<pct>\d+)%\) in [\d.]+ s(?P<rest>.*)$"
)


class Clock:
    """A fake :func:`time.monotonic` the test moves by hand."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def clock(monkeypatch):
    c = Clock()
    monkeypatch.setattr(_progress.time, "monotonic", c)
    return c


def _lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.strip()]


# ----------------------------------------------------------------------- the line logger
def test_lines_at_most_one_per_interval_with_eta_and_a_last_line(clock, capsys):
    bar = _progress._Lines(None, total=100, desc="ik exact", every_s=5.0)
    for _ in range(16):  # 16 updates within 4 s: nothing yet
        clock.t += 0.25
        bar.update(1)
    assert capsys.readouterr().err == ""
    clock.t += 1.0  # 5.0 s after the start
    bar.update(4)
    assert capsys.readouterr().err == "ik exact: 20/100 (20%) in 5.0 s, ETA 20 s\n"
    for _ in range(4):  # 4 s later: still within the interval
        clock.t += 1.0
        bar.update(5)
    assert capsys.readouterr().err == ""
    clock.t += 1.0
    bar.update(20)
    assert capsys.readouterr().err == "ik exact: 60/100 (60%) in 10 s, ETA 6.7 s\n"
    clock.t += 0.5
    bar.update(40)  # the end: the last line at once, not again at close()
    bar.close()
    bar.close()
    assert capsys.readouterr().err == "ik exact: 100/100 (100%) in 10 s, done\n"


def test_a_short_loop_prints_nothing(clock, capsys):
    bar = _progress._Lines(range(50), total=50, desc="quick", every_s=5.0)
    for _ in bar:
        clock.t += 0.01
    assert capsys.readouterr().err == ""


def test_iterating_and_unknown_total(clock, capsys):
    def gen():
        for i in range(3):
            clock.t += 3.0
            yield i

    bar = _progress._Lines(gen(), total=None, desc="twin trials", every_s=5.0)
    assert list(bar) == [0, 1, 2]
    assert _lines(capsys.readouterr().err) == ["twin trials: 2 done in 6.0 s", "twin trials: 3 done in 9.0 s"]


def test_format_seconds():
    assert [_progress.format_seconds(s) for s in (0.04, 9.96, 12.4, 59.4, 61, 3599, 3600, 7440)] == [
        "0.0 s",
        "10.0 s",
        "12 s",
        "59 s",
        "1 min 01 s",
        "59 min 59 s",
        "1 h 00 min",
        "2 h 04 min",
    ]


# ----------------------------------------------------------------------- interval and mode
def test_interval_default_and_env(monkeypatch):
    monkeypatch.delenv(_progress.INTERVAL_ENV, raising=False)
    assert _progress.interval_s() == _progress.DEFAULT_INTERVAL_S == 5.0
    monkeypatch.setenv(_progress.INTERVAL_ENV, " 0.25 ")
    assert _progress.interval_s() == 0.25


@pytest.mark.parametrize("bad", ["0", "-1", "abc", "nan", "inf", "1_0"])
def test_bad_interval_is_refused_naming_the_variable(bad, monkeypatch, capsys):
    monkeypatch.setenv(_progress.INTERVAL_ENV, bad)
    with pytest.raises(ValueError, match=r"^SNAKEIK_PROGRESS_INTERVAL must be a positive number of seconds"):
        _progress.interval_s()
    assert main(["robots"]) == 2  # refused before any work, one line
    err = capsys.readouterr().err
    want = f"{_progress.INTERVAL_ENV} must be a positive number of seconds, got {bad!r}"
    assert err == f"snakeik robots: error: {want}\n"


def test_what_progress_shows(monkeypatch):
    """stderr is not a terminal here (pytest captures it)."""
    items = [1, 2, 3]
    assert _progress.get_mode() == "terminal"
    assert _progress.progress(items, disable=None) is items  # the library default: nothing off a terminal
    assert _progress.progress(items, disable=True) is items
    assert isinstance(_progress.progress(items, disable=False), _progress._Lines)
    with _progress.mode("auto"):
        shown = _progress.progress(items, desc="x")
        assert isinstance(shown, _progress._Lines) and shown.total == 3
        assert _progress.progress(items, disable=True) is items
    with _progress.mode("off"):
        assert _progress.progress(items) is items
        assert isinstance(_progress.progress(disable=None), _progress._Null)
    assert _progress.get_mode() == "terminal"
    with pytest.raises(ValueError, match="progress mode must be one of terminal, auto, off, got 'loud'"):
        _progress.set_mode("loud")  # type: ignore[arg-type]


# ----------------------------------------------------------------------- the commands
def _targets(path: Path, n: int) -> Path:
    rng = np.random.default_rng(1)
    pts = rng.uniform([-80.0, -80.0, 20.0], [80.0, 80.0, 120.0], (n, 3))
    np.savetxt(path, pts, delimiter=",", header="x,y,z", comments="", fmt="%.6f")
    return path


def test_ik_batch_prints_progress_lines_off_a_terminal(tmp_path, monkeypatch, capsys):
    """In process: every chunk of 10,000 targets is an update; a tiny interval prints each."""
    monkeypatch.setenv(_progress.INTERVAL_ENV, "1e-9")
    src = _targets(tmp_path / "t.csv", 25_000)
    assert main(["ik", "--input", str(src), "--output", str(tmp_path / "o.csv")]) == 1
    err = _lines(capsys.readouterr().err)
    assert [LINE.match(ln)["done"] for ln in err] == ["10,000", "20,000", "25,000"], err
    assert all(LINE.match(ln)["desc"] == "ik exact" for ln in err)
    assert "ETA" in err[0] and err[-1].endswith(", done")
    assert _progress.get_mode() == "terminal"


def test_no_progress_silences_ik(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(_progress.INTERVAL_ENV, "1e-9")
    src = _targets(tmp_path / "t.csv", 25_000)
    assert main(["ik", "--input", str(src), "--output", str(tmp_path / "o.csv"), "--no-progress"]) == 1
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("flag", [[], ["--no-progress"]])
def test_reproduce_progress_and_no_progress(flag, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(_progress.INTERVAL_ENV, "1e-9")
    argv = ["reproduce", "--only", "workspace", "--targets", "400", "--no-figures", "--out", str(tmp_path)]
    assert main(argv + flag) == 0
    err = _lines(capsys.readouterr().err)
    if flag:
        assert err == []
    else:
        assert err and all(LINE.match(ln) for ln in err), err


def test_sweep_progress_flag_maps_to_the_mode():
    from argparse import Namespace

    from snakeik.cli import _progress_mode

    assert _progress_mode(Namespace(progress=None)) == "auto"
    assert _progress_mode(Namespace(progress=True)) == "auto"
    assert _progress_mode(Namespace(progress=False)) == "off"
    assert _progress_mode(Namespace(no_progress=True)) == "off"
    assert _progress_mode(Namespace(no_progress=False)) == "auto"


@pytest.mark.parametrize(
    "argv",
    [
        ["ik", "--help"],
        ["reproduce", "--help"],
        ["experiment", "--help"],
        ["sweep", "--help"],
    ],
)
def test_long_running_commands_have_no_progress(argv, capsys):
    with pytest.raises(SystemExit):
        main(argv)
    assert "--no-progress" in capsys.readouterr().out


def test_progress_lines_from_a_real_subprocess_with_stderr_piped(tmp_path):
    """A log or CI: stderr is a pipe; a line per interval with done/total and ETA, none with --no-progress."""
    src = _targets(tmp_path / "t.csv", 12_000)
    env = {**os.environ, _progress.INTERVAL_ENV: "0.2"}
    for flag, expect_lines in (([], True), (["--no-progress"], False)):
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "snakeik",
                "ik",
                "--input",
                str(src),
                "--output",
                str(tmp_path / "o.csv"),
                "--method",
                "ccd",
                *flag,
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
        )
        assert proc.returncode == 1, proc.stderr  # some random targets are out of reach
        lines = _lines(proc.stderr)
        if not expect_lines:
            assert lines == []
            continue
        assert len(lines) == 2, proc.stderr  # ccd: about 1.5 s per chunk of 10,000 > 0.2 s
        matches = [LINE.match(ln) for ln in lines]
        assert all(matches), lines
        assert [m["done"] for m in matches] == ["10,000", "12,000"]
        assert [m["total"] for m in matches] == ["12,000", "12,000"]
        assert matches[0]["rest"].startswith(", ETA ") and matches[1]["rest"] == ", done"
