"""``snakeik ik``: one target, CSV batch, options, errors."""

import csv
import json

import numpy as np
import pytest

import snakeik
from snakeik.cli import main
from snakeik.cli.ik import parse_options, parse_value

P4 = snakeik.preset("paper-4link")


def test_single_target_text(capsys):
    t = snakeik.fk(P4, [0.3, -0.2, 0.5, 0.1])
    assert main(["ik", "--robot", "paper-4link", "--method", "exact", *map(str, t)]) == 0
    out = capsys.readouterr().out
    assert "REACHED" in out and "q      =" in out


def test_single_target_json_round_trip(capsys):
    t = snakeik.fk(P4, [0.3, -0.2, 0.5, 0.1])
    assert main(["ik", *map(repr, t.tolist()), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "REACHED" and data["success"] is True
    assert np.linalg.norm(snakeik.fk(P4, data["q"]) - t) <= 1e-6
    assert len(data["extras"]["nearest_point"]) == 3


def test_negative_coordinates_and_unreachable(capsys):
    assert main(["ik", "--robot", "paper-2link", "--json", "--", "-50", "20", "-10"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "UNREACHABLE" and data["error_mm"] > 0


def test_options_pass_through(capsys):
    q = [0.3, -0.2, 0.5, 0.1]
    t = snakeik.fk(P4, q)
    assert (
        main(
            [
                "ik",
                *map(repr, t.tolist()),
                "--json",
                "-O",
                "reference=0.3,-0.2,0.5,0.1",
                "--option",
                "criterion=closest",
                "-O",
                "tol_mm=1e-6",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert np.allclose(data["q"], q, atol=1e-7)


def test_parse_values():
    assert parse_value("true") is True and parse_value("off") is False and parse_value("none") is None
    assert parse_value("3") == 3 and isinstance(parse_value("3"), int)
    assert parse_value("1e-3") == 1e-3 and parse_value("0,1.5") == [0.0, 1.5]
    assert parse_value("closest") == "closest"
    assert parse_options(["link-radius=2", "samples=8"]) == {"link_radius": 2, "samples": 8}
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_options(["samples"])


def _write_targets(path, targets, header="x,y,z"):
    with open(path, "w", newline="") as fh:
        if header:
            fh.write(header + "\n")
        for row in targets:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")


@pytest.mark.parametrize("header", ["x,y,z", "z,x,y", None])
def test_batch_csv(tmp_path, capsys, header):
    rng = np.random.default_rng(0)
    targets = snakeik.fk(P4, rng.uniform(-3, 3, (50, 4)))
    targets[7] = [400.0, 0.0, 0.0]
    cols = {"x,y,z": [0, 1, 2], "z,x,y": [2, 0, 1], None: [0, 1, 2]}[header]
    _write_targets(tmp_path / "t.csv", targets[:, cols], header)
    out = tmp_path / "s.csv"
    # exit status 1: one target (row 7) is not reached
    assert (
        main(
            [
                "ik",
                "--robot",
                "paper-4link",
                "--method",
                "exact",
                "--input",
                str(tmp_path / "t.csv"),
                "--output",
                str(out),
                "--no-progress",
            ]
        )
        == 1
    )
    assert "49/50 reached" in capsys.readouterr().out
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["q1", "q2", "q3", "q4", "error_mm", "success", "status"]
    q = np.array([[float(r[f"q{i}"]) for i in range(1, 5)] for r in rows])
    err = np.linalg.norm(snakeik.fk(P4, q) - targets, axis=-1)
    assert np.all(err[np.arange(50) != 7] <= 1e-6)
    assert rows[7]["status"] == "UNREACHABLE" and rows[7]["success"] == "false"
    assert np.isclose(float(rows[7]["error_mm"]), 400.0 - P4.reach)


def test_batch_csv_to_stdout_and_json_summary(tmp_path, capsys):
    targets = snakeik.fk(P4, np.zeros((3, 4)))
    _write_targets(tmp_path / "t.csv", targets)
    assert main(["ik", "--input", str(tmp_path / "t.csv")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("q1,q2,q3,q4,error_mm") and len(lines) == 4
    assert (
        main(["ik", "--input", str(tmp_path / "t.csv"), "--output", str(tmp_path / "s.csv"), "--json"]) == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["reached"] == 3 and summary["status"] == {"REACHED": 3}


def test_other_methods_through_the_registry(tmp_path, capsys):
    t = snakeik.fk(P4, [0.3, -0.2, 0.5, 0.1])
    assert main(["ik", "--method", "dls", *map(repr, t.tolist()), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["method"] == "dls"


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["ik", "1", "2"], "give one target as X Y Z"),
        (["ik", "1", "2", "3", "-O", "bogus=1"], "unknown option"),
        (["ik", "1", "2", "3", "-O", "criterion=best"], "criterion must be one of"),
        (["ik", "1", "2", "3", "--method", "magic"], "unknown method"),
        (["ik", "--input", "/nonexistent.csv"], "not found"),
        (["ik", "1", "2", "3", "--output", "x.csv"], "--output needs --input"),
        (["ik", "--robot", "table1-1module", "--method", "exact", "1", "2", "3", "-O", "q0=1"], "q0"),
    ],
)
def test_errors(capsys, argv, msg):
    assert main(argv) == 2
    assert msg in capsys.readouterr().err


def test_bad_csv(tmp_path, capsys):
    (tmp_path / "bad.csv").write_text("a,b,c\n1,2,3\n")
    assert main(["ik", "--input", str(tmp_path / "bad.csv")]) == 2
    assert "header must name columns x, y, z" in capsys.readouterr().err
    (tmp_path / "bad2.csv").write_text("x,y,z\n1,2\n")
    assert main(["ik", "--input", str(tmp_path / "bad2.csv")]) == 2
    assert "data row 1" in capsys.readouterr().err


@pytest.mark.parametrize(
    "text, msg",
    [
        ("", "no targets (empty file)"),
        ("\n\n", "no targets (empty file)"),
        ("x,y,z\n", "no targets (only the header"),
        ("\ufeffx,y,z\n", "no targets (only the header"),
    ],
)
def test_csv_without_targets_is_a_clear_error(tmp_path, capsys, text, msg):
    (tmp_path / "t.csv").write_text(text, encoding="utf-8")
    assert main(["ik", "--input", str(tmp_path / "t.csv")]) == 2
    assert msg in capsys.readouterr().err


def test_csv_with_utf8_bom_is_accepted(tmp_path, capsys):
    t = snakeik.fk(snakeik.preset("paper-4link"), [0.3, -0.2, 0.5, 0.1])
    (tmp_path / "t.csv").write_text(
        "\ufeffx,y,z\n" + ",".join(map(repr, t.tolist())) + "\n", encoding="utf-8"
    )
    out = tmp_path / "s.csv"
    assert main(["ik", "--input", str(tmp_path / "t.csv"), "--output", str(out)]) == 0
    rows = list(csv.reader(out.read_text().splitlines()))
    assert len(rows) == 2 and rows[1][-2:] == ["true", "REACHED"]
    q = np.array([float(v) for v in rows[1][:4]])
    assert np.linalg.norm(snakeik.fk(snakeik.preset("paper-4link"), q) - t) < 1e-6


def test_obstacles_from_a_builtin_scene(capsys):
    from snakeik.safety.scene import builtin_scene

    scene = builtin_scene("paper_fig9")
    target = scene.via_points()[0]
    assert (
        main(
            [
                "ik",
                *map(repr, target.tolist()),
                "--obstacles",
                "paper_fig9",
                "-O",
                "criterion=clearance",
                "-O",
                "link_radius=1.0",
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert data["success"] is True
    direct = snakeik.solve(P4, target, criterion="clearance", obstacles=scene, link_radius=1.0)
    assert np.isclose(data["extras"]["min_clearance_mm"], direct.extras["min_clearance_mm"])
    assert main(["ik", "1", "2", "3", "--obstacles", "nowhere_scene"]) == 2
    assert "scene file not found" in capsys.readouterr().err


def test_unsupported_robot_file_is_one_line_error(tmp_path, capsys):
    # a 3-link chain: exact solves 2m-link lead modules only, and says so
    path = tmp_path / "three.json"
    snakeik.Robot(a=[11, 53.12, 11], alpha=[-1.5707963267948966, 1.5707963267948966, 0.0]).save(path)
    assert main(["ik", "--robot", str(path), "--method", "exact", "1", "2", "3"]) == 2
    err = capsys.readouterr().err
    assert "supports the paper's lead modules" in err and "has 3 links" in err
    assert len(err.strip().splitlines()) == 1
