"""Issue #26 item 5: Ctrl-C gives one line on stderr and exit 130 in every subcommand, no traceback.

Finished files stay and no half-written one is left (the writers are atomic). Real SIGINTs are sent
to ``snakeik reproduce --quick`` and ``snakeik ik --input big.csv --output out.csv`` once they are
working (their first progress line, or CPU time used); the in-process tests cover every subcommand.
"""

from __future__ import annotations

import csv
import os
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from snakeik import _progress
from snakeik.cli import COMMANDS, EXIT_INTERRUPTED, main

#: A progress line of snakeik._progress (not a tty): ``desc: done/total (pct%) in T[, ETA T | , done]``.
PROGRESS_LINE = re.compile(r"^.+: [\d,]+(/[\d,]+ \(\d+%\))? (in|done in) [\d.]+ (s|min)")

#: Minimal arguments that parse for each subcommand (run() is replaced, so nothing is read).
ARGV = {
    "robots": ["robots"],
    "fk": ["fk", "0"],
    "ik": ["ik", "1", "2", "3"],
    "aim": ["aim", "paper_fig9", "--lesion", "40", "30", "40", "--standoff", "20"],
    "path": ["path", "paper_fig9"],
    "follow": ["follow", "lumen_demo"],
    "plan": ["plan", "paper_fig9", "--goal", "0", "0", "0", "0"],
    "teleop": ["teleop"],
    "reproduce": ["reproduce"],
    "experiment": ["experiment", "fig10", "--out", "x"],
    "torques": ["torques", "paper-4link", "--out", "x"],
    "export": ["export", "paper-4link"],
    "import_urdf": ["import", "x.urdf"],
    "view": ["view"],
    "sweep": ["sweep", "s.toml", "--out", "x"],
    "sweep_report": ["sweep-report", "r", "--out", "x"],
}


def test_argv_table_covers_every_subcommand():
    assert set(ARGV) == set(COMMANDS)


@pytest.mark.parametrize("module", COMMANDS)
def test_keyboard_interrupt_in_any_subcommand_is_one_line_and_130(module, monkeypatch, capsys):
    import importlib

    mod = importlib.import_module(f"snakeik.cli.{module}")

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(mod, "run", interrupted)
    code = main(ARGV[module])
    err = capsys.readouterr().err
    assert code == EXIT_INTERRUPTED == 130
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"snakeik {ARGV[module][0]}: interrupted"), err
    assert "Traceback" not in err
    assert _progress.get_mode() == "terminal"  # main restores the library's default


def test_interrupt_notes_say_where_the_finished_results_are(monkeypatch, capsys):
    from snakeik.cli import ik, reproduce, sweep

    def interrupted(args):
        raise KeyboardInterrupt

    for mod in (ik, reproduce, sweep):
        monkeypatch.setattr(mod, "run", interrupted)
    assert main(["sweep", "s.toml", "--out", "res.parquet"]) == 130
    assert capsys.readouterr().err == (
        "snakeik sweep: interrupted; finished rows are in res.parquet: rerun the same command to resume\n"
    )
    assert main(["reproduce", "--out", "R"]) == 130
    assert "tables and figures are in R (README.md not updated)" in capsys.readouterr().err
    assert main(["ik", "--input", "t.csv", "--output", "o.csv"]) == 130
    assert capsys.readouterr().err == "snakeik ik: interrupted; nothing written to o.csv\n"
    assert main(["ik", "1", "2", "3"]) == 130
    assert capsys.readouterr().err == "snakeik ik: interrupted\n"


def test_interrupt_while_building_the_parser(monkeypatch, capsys):
    import snakeik.cli as cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", interrupted)
    assert main(["robots"]) == 130
    assert capsys.readouterr().err == "snakeik: interrupted\n"


def test_interrupt_while_writing_leaves_no_partial_file(tmp_path, monkeypatch, capsys):
    """Ctrl-C in the middle of ik's CSV writer: the old --output stays, no temporary file."""
    from snakeik.cli import ik

    src = tmp_path / "t.csv"
    src.write_text("x,y,z\n100,0,50\n90,10,50\n")
    out = tmp_path / "o.csv"
    out.write_text("old\n")
    real = ik._write_csv

    def half_then_interrupt(stream, sol):
        real(stream, sol)
        stream.flush()
        raise KeyboardInterrupt

    monkeypatch.setattr(ik, "_write_csv", half_then_interrupt)
    assert main(["ik", "--input", str(src), "--output", str(out), "--no-progress"]) == 130
    assert capsys.readouterr().err == f"snakeik ik: interrupted; nothing written to {out}\n"
    assert out.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.csv", "t.csv"]


# --------------------------------------------------------------------------- real SIGINTs
def _start(args: list[str], cwd: Path, interval: str | None = "0.2") -> subprocess.Popen[bytes]:
    env = dict(os.environ)
    env.pop("SNAKEIK_PROGRESS_INTERVAL", None)
    if interval is not None:
        env["SNAKEIK_PROGRESS_INTERVAL"] = interval
    return subprocess.Popen(
        [sys.executable, "-m", "snakeik", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=cwd,
        env=env,
    )


def _first_stderr_line(proc: subprocess.Popen[bytes], timeout: float = 120.0) -> bytes:
    """Block until the process writes its first stderr line (or exits); the bytes read so far."""
    assert proc.stderr is not None
    fd = proc.stderr.fileno()
    got = b""
    deadline = time.monotonic() + timeout
    while b"\n" not in got:
        left = deadline - time.monotonic()
        assert left > 0, f"no stderr line within {timeout} s"
        ready, _, _ = select.select([fd], [], [], left)
        if ready:
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            got += chunk
    return got


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of ``pid`` from /proc (Linux)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _interrupt(proc: subprocess.Popen[bytes], head: bytes = b"") -> tuple[int, list[str]]:
    assert proc.poll() is None, "the command ended before it was interrupted: make its input larger"
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=120)
    err = (head + rest).decode()
    assert "Traceback" not in err, err
    return proc.returncode, err.splitlines()


def _not_progress(lines: list[str]) -> list[str]:
    return [ln for ln in lines if ln.strip() and not PROGRESS_LINE.match(ln)]


def _assert_complete(folder: Path) -> list[str]:
    """No temporary (``.name.*.tmp``) file in ``folder``; every file there whole (CSV rows, PNG end)."""
    names = sorted(p.name for p in folder.iterdir())
    assert not [n for n in names if n.startswith(".")], names
    for p in folder.iterdir():
        data = p.read_bytes()
        assert data, p
        if p.suffix == ".png":
            assert data.startswith(b"\x89PNG") and data.endswith(b"IEND\xaeB`\x82"), p
        elif p.suffix == ".csv":
            rows = list(csv.reader(data.decode().splitlines()))
            assert len(rows) >= 2 and len({len(r) for r in rows}) == 1, p
        elif p.suffix == ".md":
            assert data.endswith(b"\n"), p
    return names


def test_sigint_to_reproduce_quick(tmp_path):
    out = tmp_path / "results"
    proc = _start(["reproduce", "--quick", "--out", str(out)], tmp_path)
    head = _first_stderr_line(proc)  # the first progress line: it is working (comparison step)
    code, lines = _interrupt(proc, head)
    assert code == 130, lines
    last = _not_progress(lines)
    assert last == [
        f"snakeik reproduce: interrupted; the finished experiments' tables and figures are in {out} "
        "(README.md not updated)"
    ], lines
    names = _assert_complete(out)
    assert "table3_angles.csv" in names  # the finished experiment's files stay
    assert "README.md" not in names and "summary.json" not in names


def _big_csv(path: Path, rows: int) -> Path:
    rng = np.random.default_rng(0)
    pts = rng.uniform([-80.0, -80.0, 20.0], [80.0, 80.0, 120.0], (rows, 3))
    np.savetxt(path, pts, delimiter=",", header="x,y,z", comments="", fmt="%.6f")
    return path


def test_sigint_to_ik_batch(tmp_path):
    """ccd solves about 10,000 targets per 1.5 s: 60,000 keep it busy long after the first progress line."""
    big = _big_csv(tmp_path / "big.csv", 60_000)
    out = tmp_path / "out.csv"
    out.write_text("old\n")
    proc = _start(["ik", "--input", str(big), "--output", str(out), "--method", "ccd"], tmp_path)
    head = _first_stderr_line(proc)
    assert PROGRESS_LINE.match(head.decode().splitlines()[0]), head
    code, lines = _interrupt(proc, head)
    assert code == 130, lines
    assert _not_progress(lines) == [f"snakeik ik: interrupted; nothing written to {out}"], lines
    assert out.read_text() == "old\n"  # untouched: not half-written, not replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.csv", "out.csv"]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux) to see the CPU time")
def test_sigint_to_ik_batch_without_progress_is_exactly_one_line(tmp_path):
    big = _big_csv(tmp_path / "big.csv", 60_000)
    out = tmp_path / "out.csv"
    proc = _start(
        ["ik", "--input", str(big), "--output", str(out), "--method", "ccd", "--no-progress"], tmp_path
    )
    deadline = time.monotonic() + 120
    while proc.poll() is None and _cpu_seconds(proc.pid) < 1.5:  # imports done, reading or solving
        assert time.monotonic() < deadline
        time.sleep(0.05)
    code, lines = _interrupt(proc)
    assert code == 130
    assert lines == [f"snakeik ik: interrupted; nothing written to {out}"]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.csv"]


SWEEP_SPEC = """
name = "sigint"
seed = 7
scenes = ["paper_fig9"]
[design]
connecting_mm = [9.0, 9.5, 10.0, 10.5, 11.0, 11.5, 12.0, 12.5]
proper_mm = [45.0, 53.12]
lead_links = [4]
link_radius_mm = [2.0, 3.0]
[targets]
type = "box"
lo = [-20.0, -60.0, -20.0]
hi = [100.0, 60.0, 80.0]
shape = [8, 8, 8]
subsample = 120
[metrics]
clearance_mm = 1.0
clearance_samples = 8
dexterity_rad = 0.5
torque = true
[execution]
designs_per_task = 1
flush_seconds = 0.0
"""


def test_sigint_to_sweep_keeps_finished_rows(tmp_path):
    """32 designs at about 6 per second, serially: interrupted after the first progress line."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SWEEP_SPEC)
    out = tmp_path / "res.parquet"
    proc = _start(["sweep", str(spec), "--out", str(out), "--workers", "0"], tmp_path)
    head = _first_stderr_line(proc)
    code, lines = _interrupt(proc, head)
    assert code == 130, lines
    assert _not_progress(lines) == [
        f"snakeik sweep: interrupted; finished rows are in {out}: rerun the same command to resume"
    ], lines
    assert list(out.glob("part-*.parquet"))  # finished rows kept
    assert not list(out.glob(".part-*")) and not (out / "_lock").exists()


def test_sigint_on_a_terminal_clears_the_bar_before_the_line(tmp_path):
    """stderr a terminal (a pty of 100 columns): tqdm's bar is closed, the message has its own line."""
    import fcntl
    import pty
    import struct
    import termios

    big = _big_csv(tmp_path / "big.csv", 60_000)
    out = tmp_path / "out.csv"
    argv = [
        sys.executable,
        "-m",
        "snakeik",
        "ik",
        "--input",
        str(big),
        "--output",
        str(out),
        "--method",
        "ccd",
    ]
    pid, fd = pty.fork()
    if pid == 0:  # the child: a window size, else tqdm draws a bar of 0 columns
        try:
            fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
            os.execv(sys.executable, argv)
        finally:
            os._exit(127)  # never back into pytest in the forked child
    got = b""
    deadline = time.monotonic() + 120
    try:
        while b"ik ccd:" not in got:  # the bar is drawn: it is solving
            assert time.monotonic() < deadline, got
            if select.select([fd], [], [], 0.5)[0]:
                got += os.read(fd, 4096)
        os.kill(pid, signal.SIGINT)
        while True:
            try:
                chunk = os.read(fd, 4096)
            except OSError:  # EIO: the child has gone
                break
            if not chunk:
                break
            got += chunk
    finally:
        _, status = os.waitpid(pid, 0)
        os.close(fd)
    assert os.waitstatus_to_exitcode(status) == 130
    text = got.decode()
    assert "Traceback" not in text
    message = f"snakeik ik: interrupted; nothing written to {out}"
    before, _, after = text.rpartition(message)
    assert before and after.strip() == "", text
    assert before.endswith("\r") or before.endswith("\n"), text  # on a line of its own, the bar erased
    assert not out.exists()


def test_close_all_closes_every_open_bar():
    """In process: two bars left open (as an interrupted loop leaves them) are closed."""
    import io

    from tqdm import tqdm

    bars = [tqdm(total=10, file=io.StringIO()) for _ in range(2)]
    bars[0].update(3)
    assert all(b in tqdm._instances for b in bars)
    _progress.close_all()
    assert not any(b in tqdm._instances for b in bars)
    assert all(b.disable for b in bars)  # tqdm marks a closed bar disabled
    _progress.close_all()  # nothing open: nothing happens
