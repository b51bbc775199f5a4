"""``snakeik sweep-report`` (issue #17): Pareto figures and the best designs, the paper's design marked."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from snakeik.sweep.execute import run_sweep
from snakeik.sweep.spec import load_spec
from snakeik.sweep.store import results_as_rows

BIN = Path(sys.executable).parent

SPEC = """
name = "report"
seed = 2
scenes = ["paper_fig9"]
[design]
connecting_mm = [9.0, 11.0]
proper_mm = [45.0, 53.12]
lead_links = [2, 3, 4]
on_unsupported = "report"
[targets]
type = "sphere"
center = [30.0, 25.0, 45.0]
radius = 35.0
shape = [5, 5, 5]
[metrics]
clearance_mm = 2.0
clearance_samples = 4
dexterity_rad = 0.5
torque = true
"""


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("report")
    (tmp / "spec.toml").write_text(SPEC)
    run = run_sweep(load_spec(tmp / "spec.toml"), tmp / "results.parquet", workers=0)
    assert run.designs == 12 and run.unsupported == 4  # the 3-link modules
    return tmp / "results.parquet"


def test_unsupported_designs_get_a_status(results: Path) -> None:
    rows = results_as_rows(results)
    bad = [r for r in rows if r["status"] == "unsupported"]
    assert len(bad) == 4 and all(r["lead_links"] == 3 and "3 links" in r["reason"] for r in bad)
    assert all(r["reach_fraction"] != r["reach_fraction"] for r in bad)  # NaN: not evaluated


def test_report_files_and_paper_design(results: Path, tmp_path: Path) -> None:
    done = subprocess.run(
        [str(BIN / "snakeik"), "sweep-report", str(results), "--out", str(tmp_path / "rep"), "--top", "3"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "1 rows of the paper's design" in done.stdout
    png = tmp_path / "rep" / "pareto.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    md = (tmp_path / "rep" / "best_designs.md").read_text()
    assert "★ paper" in md and "4 designs not evaluated (status `unsupported`" in md
    with open(tmp_path / "rep" / "best_designs.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert 1 <= len(table) <= 4  # at most --top from the front, plus the paper's design
    paper = [r for r in table if r["paper_design"] == "True"]
    assert len(paper) == 1 and paper[0]["connecting_mm"] == "11.0" and paper[0]["proper_mm"] == "53.12"
    rows = [r for r in results_as_rows(results) if r["status"] == "ok"]
    best_reach = max(r["reach_fraction"] for r in rows)
    front = [r for r in table if r["pareto"] == "True"]
    assert float(front[0]["reach_fraction"]) == best_reach  # sorted by reach first


def test_report_errors_are_one_line(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    for target, needle in (
        (tmp_path / "nope", "not found"),
        (tmp_path / "empty", "not a sweep result directory"),
    ):
        done = subprocess.run(
            [str(BIN / "snakeik"), "sweep-report", str(target), "--out", str(tmp_path / "rep")],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 2 and needle in done.stderr and done.stderr.count("\n") == 1, done.stderr
