"""Issue #18, CLI and file side: no lost file, no traceback, strict loaders, valid JSON.

Items 2 (atomic writes), 8 (tracebacks: closed pipe, OSError, RecursionError), 12 (strict CSV
and file loaders) and the CLI part of 4 (``--json`` never prints NaN/Infinity).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import snakeik
from snakeik.cli import EXIT_BROKEN_PIPE, main
from snakeik.cli._common import dump_json, parse_number
from snakeik.cli.ik import parse_value, read_targets
from snakeik.model.files import atomic_output, atomic_path, atomic_write, read_mapping

R = snakeik.preset("paper-4link")
OLD = "old content, must survive\n"


def _targets_csv(path: Path, n: int = 5) -> Path:
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, size=(n, R.n))
    pts = np.array([snakeik.fk(R, qi) for qi in q])
    path.write_text("x,y,z\n" + "".join(",".join(repr(float(v)) for v in p) + "\n" for p in pts))
    return path


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _run_cli(*args: str, preexec=None, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "snakeik", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=preexec,
    )


# ------------------------------------------------------------------ item 2: atomic writes
def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "o.txt"
    out.write_text(OLD)
    atomic_write(out, "new\n")
    assert out.read_text() == "new\n"
    atomic_write(out, b"bytes")
    assert out.read_bytes() == b"bytes"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.txt"]


def test_atomic_output_failure_mid_write_keeps_old_file(tmp_path):
    out = tmp_path / "o.csv"
    out.write_text(OLD)
    with pytest.raises(OSError, match="disk full"), atomic_output(out, "w") as fh:
        fh.write("half a row,")
        raise OSError(28, "disk full")
    assert out.read_text() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.csv"]  # temporary removed


def test_atomic_path_keeps_suffix_and_permissions(tmp_path):
    out = tmp_path / "fig.png"
    out.write_text(OLD)
    os.chmod(out, 0o640)
    with atomic_path(out) as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path
        tmp.write_bytes(b"png")
    assert out.read_bytes() == b"png"
    assert (out.stat().st_mode & 0o777) == 0o640


def test_atomic_helpers_reject_a_directory(tmp_path):
    with pytest.raises(IsADirectoryError, match="directory"):
        atomic_write(tmp_path, "x")
    with pytest.raises(ValueError, match="mode"):
        atomic_output(tmp_path / "x", "a").__enter__()


def test_ik_output_failure_mid_write_keeps_old_file(tmp_path, capsys, monkeypatch):
    import snakeik.cli.ik as ik

    src = _targets_csv(tmp_path / "t.csv")
    out = tmp_path / "s.csv"
    out.write_text(OLD)
    real = ik._write_csv

    def failing(stream, sol):
        real(stream, sol)
        raise OSError(28, "No space left on device", str(out))

    monkeypatch.setattr(ik, "_write_csv", failing)
    code = main(["ik", "--input", str(src), "--output", str(out), "--no-progress"])
    assert code == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "No space left on device" in line and "s.csv" in line
    assert out.read_text() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.csv", "t.csv"]


def test_ik_output_is_a_directory(tmp_path, capsys):
    src = _targets_csv(tmp_path / "t.csv")
    (tmp_path / "out").mkdir()
    assert main(["ik", "--input", str(src), "--output", str(tmp_path / "out"), "--no-progress"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "directory" in line and "out" in line


def test_ik_output_success_still_written(tmp_path, capsys):
    src = _targets_csv(tmp_path / "t.csv")
    out = tmp_path / "s.csv"
    out.write_text(OLD)
    assert main(["ik", "--input", str(src), "--output", str(out), "--no-progress"]) == 0
    text = out.read_text()
    assert text.startswith("q1,q2,q3,q4,error_mm,success,status\n") and len(text.splitlines()) == 6


@pytest.mark.skipif(sys.platform == "win32", reason="needs resource.setrlimit")
def test_ik_output_file_size_limit_keeps_old_file(tmp_path):
    import resource

    src = _targets_csv(tmp_path / "t.csv", n=200)
    out = tmp_path / "s.csv"
    out.write_text(OLD)

    def limit() -> None:  # writes past 2 kB fail with EFBIG (Python ignores SIGXFSZ)
        resource.setrlimit(resource.RLIMIT_FSIZE, (2048, 2048))

    proc = _run_cli("ik", "--input", str(src), "--output", str(out), "--no-progress", preexec=limit)
    assert proc.returncode == 2, proc.stderr
    line = _one_error_line(proc.stderr)
    assert "too large" in line.lower() and "s.csv" in line
    assert out.read_text() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.csv", "t.csv"]


def test_plot_save_failure_keeps_old_file(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from snakeik.plotting import save

    out = tmp_path / "f.png"
    out.write_text(OLD)
    fig = Figure()

    def boom(self, fname, **kw):
        Path(fname).write_bytes(b"half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", boom)
    with pytest.raises(OSError, match="No space"):
        save(fig, out)
    assert out.read_text() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]


def test_plot_save_writes_png(tmp_path):
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from snakeik.plotting import save

    out = tmp_path / "f.png"
    out.write_text(OLD)
    save(Figure(), out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]


def test_reproduce_table_write_is_atomic(tmp_path, monkeypatch):
    from snakeik.paper.reproduce import tables
    from snakeik.paper.reproduce.tables import Table, write_table

    md = tmp_path / "t.md"
    md.write_text(OLD)
    monkeypatch.setattr(tables, "to_markdown", lambda t: (_ for _ in ()).throw(OSError(28, "full")))
    with pytest.raises(OSError):
        write_table(Table(name="t", title="T", columns=("a",), rows=((1,),)), tmp_path)
    assert md.read_text() == OLD


# ------------------------------------------------------------------ item 8: tracebacks
def test_reproduce_out_not_a_directory():
    proc = _run_cli("reproduce", "--out", "/dev/null/x", "--quick", "--no-figures", "--no-progress")
    assert proc.returncode == 2
    line = _one_error_line(proc.stderr)
    assert line == "snakeik reproduce: error: --out '/dev/null/x': '/dev/null' is not a folder"  # issue #26


@pytest.mark.skipif(shutil.which("head") is None, reason="needs the head command")
def test_ik_input_through_head_is_quiet(tmp_path):
    src = _targets_csv(tmp_path / "big.csv", n=3000)
    for _ in range(3):
        snake = subprocess.Popen(
            [sys.executable, "-m", "snakeik", "ik", "--input", str(src), "--no-progress"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        head = subprocess.Popen(["head", "-1"], stdin=snake.stdout, stdout=subprocess.PIPE)
        snake.stdout.close()
        first, _ = head.communicate(timeout=120)
        err = snake.stderr.read()
        snake.stderr.close()
        assert snake.wait(timeout=120) in (0, EXIT_BROKEN_PIPE)
        assert err == b""
        assert first.decode().startswith("q1,q2,q3,q4,error_mm")


def test_ik_input_closed_pipe_exits_141(tmp_path):
    src = _targets_csv(tmp_path / "t.csv", n=50)
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "snakeik", "ik", "--input", str(src), "--no-progress"],
            stdout=w,
            stderr=subprocess.PIPE,
            timeout=120,
        )
    finally:
        os.close(w)
    assert proc.returncode == EXIT_BROKEN_PIPE
    assert proc.stderr == b""


def test_deeply_nested_robot_json(tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text('{"a":' * 100_000 + "1" + "}" * 100_000)
    assert main(["fk", "--robot", str(deep), "0", "0"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "deep.json" in line and "nested too deeply" in line


def test_deeply_nested_robot_toml(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(ValueError, match=r"deep\.toml"):
        read_mapping(deep, "robot")


@pytest.mark.parametrize(
    "exc, needle",
    [
        (OSError(5, "Input/output error", "/some/file.csv"), "'/some/file.csv': Input/output error"),
        (MemoryError(), "out of memory"),
        (RecursionError("maximum recursion depth exceeded"), "nested too deeply"),
    ],
)
def test_top_level_catches_os_memory_recursion(monkeypatch, capsys, exc, needle):
    import snakeik.cli.robots as robots

    def boom(args):
        raise exc

    monkeypatch.setattr(robots, "run", boom)
    assert main(["robots"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith("snakeik robots: error:") and needle in line


# ------------------------------------------------------------------ item 12: strict loaders
@pytest.mark.parametrize("cell", ["1_000", "0x10", "true", "nan", "inf", "-Infinity", "1e999", "1,5"])
def test_csv_rejects_non_plain_numerals(tmp_path, cell):
    f = tmp_path / "t.csv"
    f.write_text(f'x,y,z\n"{cell}",0,0\n')
    with pytest.raises(ValueError, match=r"t\.csv.*row 1"):
        read_targets(f)


def test_csv_underscore_via_cli(tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text("x,y,z\n1_000,0,0\n")
    assert main(["ik", "--input", str(f), "--no-progress"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "t.csv" in line and "1_000" in line


def test_csv_accepts_plain_numerals(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("x,y,z\n60, 10 ,5\n-1.5e1,+.5,3.\n1E+2,0,-0\n")
    np.testing.assert_array_equal(read_targets(f), [[60, 10, 5], [-15, 0.5, 3], [100, 0, 0]])
    g = tmp_path / "g.csv"
    g.write_text("60,10,5\n")
    np.testing.assert_array_equal(read_targets(g), [[60, 10, 5]])


def test_csv_headerless_first_row_strict(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("1_0,2,3\n")
    with pytest.raises(ValueError, match=r"t\.csv"):
        read_targets(f)


def test_csv_duplicate_column_rejected(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("x,x,y,z\n1,2,3,4\n")
    with pytest.raises(ValueError, match=r"t\.csv.*duplicate column.*x"):
        read_targets(f)


def test_csv_directory_is_not_file_not_found(tmp_path, capsys):
    d = tmp_path / "d.csv"
    d.mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        read_targets(d)
    assert main(["ik", "--input", str(d)]) == 2
    assert "directory" in _one_error_line(capsys.readouterr().err)


def test_csv_decode_error_names_file(tmp_path):
    f = tmp_path / "t.csv"
    f.write_bytes(b"x,y,z\n\xff\xfe,0,0\n")
    with pytest.raises(ValueError, match=r"t\.csv.*not UTF-8"):
        read_targets(f)


def test_mapping_directory_decode_and_duplicate_keys(tmp_path):
    d = tmp_path / "r.json"
    d.mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        read_mapping(d, "robot")
    b = tmp_path / "b.toml"
    b.write_bytes(b"a = '\xff'\n")
    with pytest.raises(ValueError, match=r"b\.toml.*not UTF-8"):
        read_mapping(b, "robot")
    k = tmp_path / "k.json"
    k.write_text('{"a": 1, "a": 2}')
    with pytest.raises(ValueError, match=r"k\.json.*duplicate key 'a'"):
        read_mapping(k, "robot")
    with pytest.raises(FileNotFoundError, match="robot file not found"):
        read_mapping(tmp_path / "missing.json", "robot")


def test_robot_file_directory_via_cli(tmp_path, capsys):
    d = tmp_path / "r.json"
    d.mkdir()
    assert main(["fk", "--robot", str(d), "0", "0"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "r.json" in line and "directory" in line


def test_command_line_numbers_strict(capsys):
    with pytest.raises(SystemExit) as info:
        main(["ik", "1_000", "0", "0"])
    assert info.value.code == 2
    assert "1_000" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["fk", "0", "0x1"])
    assert parse_number(" -2.5e1 ", "x") == -25.0
    with pytest.raises(ValueError, match=r"^q must be"):
        parse_number("nan", "q")


def test_option_values_strict():
    assert parse_value("1_000") == "1_000"  # left a string: the method's check names the option
    assert parse_value("0x10") == "0x10"
    assert parse_value("8") == 8 and parse_value("-2.5") == -2.5
    assert parse_value("0, 0.1,0,0") == [0.0, 0.1, 0.0, 0.0]
    assert parse_value("1_0,2") == "1_0,2"
    assert parse_value("inf") == float("inf")  # a float, for the method to reject by name


# ------------------------------------------------------------------ item 4 (CLI part): valid JSON
def test_dump_json_never_prints_nan_or_infinity():
    with pytest.raises(ValueError, match="non-finite"):
        dump_json({"q": np.array([np.nan, 1.0])})
    with pytest.raises(ValueError, match="non-finite"):
        dump_json({"e": float("-inf")})
    assert json.loads(dump_json({"q": np.array([1.0, 2.0]), "n": np.int64(3)})) == {"q": [1.0, 2.0], "n": 3}


def test_ik_json_is_strict_json(capsys):
    t = snakeik.fk(R, [0.3, -0.2, 0.5, 0.1])
    for method in ("exact", "paper", "dls"):
        code = main(["ik", "--json", "--method", method, *map(repr, t.tolist())])
        out = capsys.readouterr().out
        assert code in (0, 1)
        json.loads(out, parse_constant=lambda c: pytest.fail(f"invalid JSON constant {c}"))


def test_ik_json_non_finite_result_is_one_line_error(monkeypatch, capsys):
    import snakeik.cli.ik as ik

    fake = SimpleNamespace(
        q=np.array([-np.inf, 0.0, 0.0, 0.0]),
        tip=np.array([np.nan] * 3),
        error_mm=np.float64(np.nan),
        success=np.bool_(False),
        status=np.int8(int(ik.Status.UNREACHABLE)),
        extras={},
    )
    monkeypatch.setattr(ik, "solve", lambda *a, **kw: fake)
    assert main(["ik", "--json", "60", "10", "5"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "non-finite" in _one_error_line(err)


def test_summary_written_as_json_strict(tmp_path, capsys):
    src = _targets_csv(tmp_path / "t.csv")
    assert (
        main(["ik", "--input", str(src), "--output", str(tmp_path / "s.csv"), "--json", "--no-progress"]) == 0
    )
    json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(c))


def test_atomic_write_special_targets(tmp_path):
    atomic_write(os.devnull, "discarded")  # written in place, /dev/null stays a device
    assert not Path(os.devnull).is_file()
    real = tmp_path / "real.txt"
    real.write_text(OLD)
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    atomic_write(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    if os.geteuid() != 0:  # root may write read-only files
        ro = tmp_path / "ro.txt"
        ro.write_text(OLD)
        os.chmod(ro, 0o444)
        with pytest.raises(PermissionError):
            atomic_write(ro, "x")
        assert ro.read_text() == OLD


def test_ik_output_dev_null(tmp_path, capsys):
    src = _targets_csv(tmp_path / "t.csv")
    assert main(["ik", "--input", str(src), "--output", os.devnull, "--no-progress"]) == 0
    assert not Path(os.devnull).is_file()


def test_follow_plot_into_a_directory(tmp_path):
    pytest.importorskip("matplotlib")
    (tmp_path / "p.png").mkdir()
    proc = _run_cli("follow", "lumen_demo", "--plot", str(tmp_path / "p.png"))
    assert proc.returncode == 2
    line = _one_error_line(proc.stderr)
    assert "p.png" in line and "directory" in line


@pytest.mark.parametrize(
    "content",
    [
        b"",
        b"x,y,z\n",
        b"\xef\xbb\xbfx,y,z\n60,10,5\n",
        b"\x00\x01\x02",
        b'x,y,z\n"60,10,5\n',
        b"x,y\n1,2\n",
        b"x,y,z\n1,2\n",
        b"x,y,z\n1,2,3,4\n",
        b"x,y,z\n" + b"9" * 400 + b",0,0\n",
        b"x,y,z\n1e308,-1e308,1e308\n",
        b"\xff\xfe\x00x\x00",
    ],
)
def test_malformed_csv_never_tracebacks(tmp_path, capsys, content):
    f = tmp_path / "t.csv"
    f.write_bytes(content)
    code = main(["ik", "--input", str(f), "--no-progress"])
    out, err = capsys.readouterr()
    assert code in (0, 1, 2)
    if code == 2:
        assert "t.csv" in _one_error_line(err)
    else:
        assert err == "" and out.startswith("q1,")


def test_robot_json_booleans_rejected_via_cli(tmp_path, capsys):
    d = snakeik.preset("paper-2link").to_dict()
    d["a"] = [True, False]
    f = tmp_path / "b.json"
    f.write_text(json.dumps(d))
    assert main(["fk", "--robot", str(f), "0", "0"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "b.json" in line and "'a'" in line and "boolean" in line
