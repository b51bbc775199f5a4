"""Issue #26 item 9: ``--json`` is honoured or refused in every combination of every subcommand.

A subcommand with ``--json`` prints exactly one strict JSON document on stdout in each of its
modes (one target, a file of targets, with ``--output``, ``--timed``, ``--list-methods`` ...); one
without it refuses the flag (argparse: exit 2, ``unrecognized arguments: --json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from snakeik.cli import COMMANDS, build_parser, main

#: Subcommands with --json, and the argument lists (without --json) each mode is run with.
#: ``{T}`` is a targets CSV, ``{O}`` an output file in the test's folder.
HONOURED: dict[str, list[list[str]]] = {
    "robots": [[], ["--check-table3"]],
    "fk": [["0", "0.1", "0", "0.2"]],
    "ik": [
        ["100", "0", "50"],
        ["400", "0", "0"],  # out of reach: still a JSON result (exit 1)
        ["100", "0", "50", "--method", "dls"],
        ["--input", "{T}"],
        ["--input", "{T}", "--output", "{O}"],
        ["--input", "{T}", "--obstacles", "paper_fig9", "-O", "criterion=clearance"],
        ["--list-methods"],
    ],
    "aim": [["paper_fig9", "--lesion", "40", "30", "40", "--standoff", "20", "--directions", "300"]],
    "path": [["paper_fig9"], ["paper_fig9", "--timed"], ["paper_fig9", "--output", "{O}"]],
    "follow": [["lumen_demo"], ["lumen_demo", "--timed"], ["lumen_demo", "--output", "{O}"]],
    "plan": [
        ["paper_fig9", "--goal", "0.2", "0", "0.2", "0"],
        ["paper_fig9", "--goal", "0.2", "0", "0.2", "0", "--output", "{O}"],
    ],
}

#: Subcommands without --json: arguments that parse otherwise.
REFUSED: dict[str, list[str]] = {
    "teleop": ["teleop"],
    "reproduce": ["reproduce"],
    "experiment": ["experiment", "fig10", "--out", "x"],
    "torques": ["torques", "paper-4link", "--out", "x"],
    "export": ["export", "paper-4link"],
    "import": ["import", "x.urdf"],
    "view": ["view"],
    "sweep": ["sweep", "s.toml", "--out", "x"],
    "sweep-report": ["sweep-report", "r", "--out", "x"],
}


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_the_tables_cover_every_subcommand_and_match_the_parsers():
    subs = _subparsers()
    assert len(subs) == len(COMMANDS)
    assert set(HONOURED) | set(REFUSED) == set(subs)
    with_json = {name for name, p in subs.items() if "--json" in p._option_string_actions}
    assert with_json == set(HONOURED)


def _cases() -> list[tuple[str, list[str]]]:
    return [(name, argv) for name, combos in HONOURED.items() for argv in combos]


@pytest.mark.parametrize(("name", "argv"), _cases(), ids=lambda v: v if isinstance(v, str) else " ".join(v))
def test_json_is_honoured(name, argv, tmp_path, capsys):
    targets = tmp_path / "t.csv"
    targets.write_text("x,y,z\n100,0,50\n90,10,60\n400,0,0\n")
    out = tmp_path / "o.csv"
    filled = [a.replace("{T}", str(targets)).replace("{O}", str(out)) for a in argv]
    code = main([name, *filled, "--json"])
    captured = capsys.readouterr()
    assert code in (0, 1), captured.err
    doc = json.loads(captured.out)  # the whole of stdout is one JSON document (strict: no NaN)
    assert isinstance(doc, (dict, list)) and doc
    json.dumps(doc, allow_nan=False)
    if "{O}" in argv:
        assert out.is_file() and out.stat().st_size > 0


def test_ik_batch_json_lists_every_target(tmp_path, capsys):
    targets = tmp_path / "t.csv"
    targets.write_text("x,y,z\n100,0,50\n90,10,60\n400,0,0\n")
    assert main(["ik", "--input", str(targets), "--json", "--no-progress"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert (doc["targets"], doc["reached"], doc["method"], doc["robot"]) == (3, 2, "exact", "paper-4link")
    assert [r["target"] for r in doc["results"]] == [
        [100.0, 0.0, 50.0],
        [90.0, 10.0, 60.0],
        [400.0, 0.0, 0.0],
    ]
    assert [r["success"] for r in doc["results"]] == [True, True, False]
    assert doc["results"][2]["status"] == "UNREACHABLE" and doc["status"] == {"REACHED": 2, "UNREACHABLE": 1}
    assert all(len(r["q"]) == 4 for r in doc["results"])
    assert doc["results"][0]["error_mm"] <= 1e-6
    assert doc["max_error_mm"] == max(r["error_mm"] for r in doc["results"])


def test_ik_list_methods_json_matches_the_registry(capsys):
    from snakeik.ik.registry import methods

    assert main(["ik", "--list-methods", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [m["name"] for m in doc] == methods()
    exact = doc[0]
    assert exact["tol_mm"] == 1e-6 and "criterion" in [o["name"] for o in exact["options"]]


def test_ik_list_methods_refuses_targets(capsys):
    assert main(["ik", "--list-methods", "1", "2", "3"]) == 2
    assert capsys.readouterr().err == (
        "snakeik ik: error: --list-methods lists the methods and exits: give it without targets\n"
    )


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_json_is_refused_where_there_is_none(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*REFUSED[name], "--json"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-1].endswith("error: unrecognized arguments: --json"), err
    assert not any("Traceback" in line for line in err)


def test_json_documents_never_leave_extra_text_on_stdout(tmp_path, capsys):
    """The rows note of --output is text: with --json it is not printed (stdout stays one document)."""
    out = tmp_path / "traj.csv"
    assert main(["path", "paper_fig9", "--output", str(out), "--json"]) in (0, 1)
    doc = json.loads(capsys.readouterr().out)
    assert doc["trajectory"]["output"] == str(out)
    assert Path(out).read_text().startswith("t,")
