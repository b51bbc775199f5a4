"""The README stays true: its Python examples run, its test command is the one CI runs, its links resolve."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

_FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.MULTILINE | re.DOTALL)


def _blocks(language: str) -> list[str]:
    return [body for lang, body in _FENCE.findall(README) if lang == language]


def test_readme_has_python_examples() -> None:
    assert len(_blocks("python")) >= 1


def test_python_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # every ```python block, in order, in one namespace (a later block may use an earlier one's names)
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "__readme__"}
    for i, code in enumerate(_blocks("python"), start=1):
        exec(compile(code, f"README.md python block {i}", "exec"), namespace)
    # the quick start's names exist and mean what the README says
    import numpy as np

    import snakeik

    res = namespace["res"]
    assert isinstance(res, snakeik.IKResult)
    assert bool(np.all(res.success))
    batch = namespace["batch"]
    assert isinstance(batch, snakeik.IKResult)
    assert batch.q.shape == (1000, 4)


def _test_command() -> str:
    commands = [line for body in _blocks("bash") for line in body.splitlines() if "-m pytest" in line]
    assert len(commands) == 1, commands
    return commands[0].strip()


def test_readme_test_command_is_what_ci_runs() -> None:
    command = _test_command()
    assert command == (
        'python3 -m venv .venv && .venv/bin/pip install -q -e ".[test]" && .venv/bin/python -m pytest -q'
    )
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert command in [line.strip() for line in ci]
    # and it is CI's last command, so everything before it is a pre-check
    assert [line.strip() for line in ci if line.strip() and not line.lstrip().startswith("#")][-1] == command


def test_relative_links_resolve() -> None:
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README)
    local = [link for link in links if "://" not in link]
    assert local, "the README links its docs"
    assert [link for link in local if not (ROOT / link).exists()] == []


# ------------------------------------------------- numbers generated from docs/results, examples that run
RESULTS = ROOT / "docs" / "results"
GENERATED_DOCS = ("README.md", "docs/digital_twin.md")


@pytest.mark.parametrize("doc", GENERATED_DOCS)
def test_generated_blocks_equal_the_committed_results(doc: str) -> None:
    from snakeik.paper.reproduce.generated import render

    text = (ROOT / doc).read_text(encoding="utf-8")
    assert "<!-- BEGIN generated fig10-" in text
    # stale: rerun `python -m snakeik.paper.reproduce.generated README.md docs/digital_twin.md`
    assert render(text, RESULTS) == text


def _budget_csv() -> dict[tuple[str, str], float]:
    import csv

    with open(RESULTS / "fig10_budget.csv", newline="", encoding="utf-8") as f:
        return {(r["posture"], r["term"]): float(r["mean (mm)"]) for r in csv.DictReader(f)}


def test_readme_fig10_numbers_are_those_of_docs_results() -> None:
    # read independently of the generator: the offsets' range over the four postures
    means = _budget_csv()
    offsets = [v for (_, term), v in means.items() if term == "offset vs model"]
    mechanism = [v for (_, term), v in means.items() if term == "mechanism"]
    assert len(offsets) == 4
    block = README.split("<!-- BEGIN generated fig10-readme", 1)[1].split("<!-- END generated", 1)[0]
    text = " ".join(block.split("\n", 1)[1].split())
    assert f"offsets come out at {min(offsets):.2f}–{max(offsets):.2f} mm" in text
    assert f"mechanism (mostly the 0.5° backlash) {min(mechanism):.2f}–{max(mechanism):.2f} mm" in text
    summary = json.loads((RESULTS / "summary.json").read_text(encoding="utf-8"))
    assert f"seed {summary['settings']['seed']}" in text
    assert summary["settings"]["quick"] is False  # docs/results is a full run
    # and the seed is the one `snakeik experiment fig10` uses by default
    from snakeik.paper.experiments.fig10 import DEFAULT_SEED

    assert summary["settings"]["seed"] == DEFAULT_SEED


def test_stale_or_unknown_blocks_are_rewritten_or_refused(tmp_path: Path) -> None:
    from snakeik.paper.reproduce.generated import main, render

    stale = (
        "a\n<!-- BEGIN generated fig10-readme: x -->\nold 0.78–0.89 mm\n"
        "<!-- END generated fig10-readme -->\nb\n"
    )
    new = render(stale, RESULTS)
    assert new.startswith("a\n<!-- BEGIN generated fig10-readme: x -->\nWith the assumed") and new.endswith(
        "<!-- END generated fig10-readme -->\nb\n"
    )
    assert "old 0.78" not in new and render(new, RESULTS) == new
    doc = tmp_path / "doc.md"
    doc.write_text(stale, encoding="utf-8")
    assert main(["--check", "--results", str(RESULTS), str(doc)]) == 1
    assert doc.read_text(encoding="utf-8") == stale  # --check writes nothing
    assert main(["--results", str(RESULTS), str(doc)]) == 0
    assert doc.read_text(encoding="utf-8") == new
    with pytest.raises(ValueError, match="generated block 'nope' is unknown"):
        render("<!-- BEGIN generated nope -->\n<!-- END generated nope -->", RESULTS)
    with pytest.raises(ValueError, match=r"cannot read the Fig\. 10 tables"):
        render(stale, tmp_path)


def _bash_commands() -> list[str]:
    """Every snakeik command line of the README's bash blocks, comments stripped."""
    lines = []
    for body in _blocks("bash"):
        for line in body.splitlines():
            line = line.split(" #", 1)[0].strip()
            if "snakeik " in line:
                lines.append("snakeik " + line.split("snakeik ", 1)[1])
    return lines


def _option_values(command: str, *options: str) -> list[str]:
    words = command.split()
    return [words[i + 1] for i, w in enumerate(words[:-1]) if w in options]


def test_readme_examples_do_not_overwrite_each_others_files() -> None:
    writers: dict[str, set[str]] = {}
    for command in _bash_commands():
        for out in _option_values(command, "--output", "--out", "--plot", "--animate"):
            writers.setdefault(out.rstrip("/"), set()).add(command)
    assert writers, "the README's examples write files"
    assert {out: cmds for out, cmds in writers.items() if len(cmds) > 1} == {}


def test_readme_examples_inputs_are_shipped() -> None:
    inputs = [v for c in _bash_commands() for v in _option_values(c, "--input")]
    inputs += [w for c in _bash_commands() for w in c.split() if w.startswith("docs/")]
    assert "docs/examples/targets.csv" in inputs
    assert [p for p in inputs if not (ROOT / p).is_file()] == []


def test_readme_csv_example_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from snakeik.cli import main

    (command,) = [c for c in _bash_commands() if "--input docs/examples/targets.csv" in c]
    argv = command.split()[1:]
    argv[argv.index("--input") + 1] = str(ROOT / "docs/examples/targets.csv")
    argv[argv.index("--output") + 1] = str(tmp_path / "solutions.csv")
    assert main(argv) == 0  # every shipped target is reached
    rows = (tmp_path / "solutions.csv").read_text(encoding="utf-8").splitlines()
    assert rows[0].startswith("q1,q2,q3,q4,error_mm") and len(rows) == 1 + 10
    assert "10/10 reached" in capsys.readouterr().out
