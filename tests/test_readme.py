"""The README stays true: its Python examples run, its test command is the one CI runs, its links resolve."""

from __future__ import annotations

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
