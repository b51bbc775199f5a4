"""The layout's rules: the library never imports the paper's reproduction; subpackages are lazy attributes."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import snakeik

SRC = Path(snakeik.__file__).resolve().parent
ALLOWED = {"paper", "cli"}  # the only places that may import snakeik.paper


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_library_never_imports_paper() -> None:
    offenders = []
    checked = 0
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        if rel.parts[0] in ALLOWED:
            continue
        checked += 1
        bad = sorted(n for n in _imports(path) if n == "snakeik.paper" or n.startswith("snakeik.paper."))
        if bad:
            offenders.append(f"{rel}: {bad}")
    assert checked > 20
    assert offenders == []


def test_no_relative_imports_of_moved_modules() -> None:
    # every intra-package import is absolute (snakeik.x.y), so a module's place is visible where it is used
    relative = []
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        relative += [
            f"{path.relative_to(SRC)}:{n.lineno}"
            for n in ast.walk(tree)
            if isinstance(n, ast.ImportFrom) and n.level
        ]
    assert relative == []


def test_subpackages_are_lazy_attributes() -> None:
    code = (
        "import sys, snakeik\n"
        "lazy = ('snakeik.paper', 'snakeik.motion.follow', 'snakeik.safety.avoidance', 'matplotlib')\n"
        "heavy = [m for m in lazy if m in sys.modules]\n"
        "assert heavy == [], heavy\n"
        "mods = [snakeik.model, snakeik.ik, snakeik.safety, snakeik.motion, snakeik.paper]\n"
        "assert snakeik.safety.collision.check_collisions\n"
        "assert snakeik.ik.exact.self_motion\n"
        "assert snakeik.ik.method_info('virtual-points').name == 'paper'\n"
        "assert snakeik.paper.reproduce.reproduce\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_unknown_attribute_raises() -> None:
    import pytest

    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        snakeik.nope  # noqa: B018


def test_import_snakeik_stays_light() -> None:
    # `import snakeik` loads numpy and the small core; plotting, TOML writing, progress bars,
    # the CLI and every solver module wait until they are used
    code = (
        "import sys, snakeik\n"
        "heavy = ('matplotlib', 'tomli_w', 'tqdm', 'argparse', 'snakeik.plotting', 'snakeik.cli',\n"
        "         'snakeik.safety.scene', 'snakeik.safety.collision', 'snakeik.motion',\n"
        "         'snakeik.ik.exact.solver', 'snakeik.ik.exact.batch', 'snakeik.ik.exact.scalar',\n"
        "         'snakeik.ik.virtual_points.solver', 'snakeik.ik.iterative.driver',\n"
        "         'snakeik.ik.tracking', 'snakeik.model.mass')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


#: Which top-level parts each part may import (docs/architecture.md, "Dependency rules").
LAYERS = {
    "model": {"model", "_lazy", "_version"},
    "ik": {"model", "ik", "_lazy", "safety.obstacles"},
    "safety": {"model", "ik", "safety", "_lazy"},
    "motion": {"model", "ik", "safety", "motion", "dynamics", "_lazy", "_progress"},
    # joint torques: numpy on the model (mass model, actuators), usable by motion and sweeps
    "dynamics": {"model", "dynamics", "_lazy"},
    # the MuJoCo twin: everything below it, never the viewer or sweeps
    "sim": {"model", "ik", "safety", "motion", "dynamics", "sim", "_lazy", "_progress", "plotting"},
    "viewer": {"model", "ik", "safety", "motion", "dynamics", "sim", "viewer", "_lazy"},
    "sweep": {"model", "ik", "safety", "motion", "dynamics", "sweep", "_lazy", "_progress", "plotting"},
}


def _part(module: str) -> str:
    parts = module.split(".")[1:]
    if parts[:2] == ["safety", "obstacles"]:
        return "safety.obstacles"
    return parts[0] if parts else ""


def test_layers_import_only_what_they_may() -> None:
    offenders = []
    for layer, allowed in LAYERS.items():
        for path in (SRC / layer).rglob("*.py"):
            for name in _imports(path):
                if not name.startswith("snakeik.") or name.count(".") < 1:
                    continue
                part = _part(name)
                if part not in allowed and part.split(".")[0] not in allowed:
                    offenders.append(f"{path.relative_to(SRC)} imports {name}")
    assert offenders == []


def test_one_two_pi_and_one_wrap() -> None:
    # snakeik.model.angles holds THE TWO_PI and THE wrap_angle; the one exception is the
    # single-target path's float wrap, which the exact solver's generator inlines into its
    # hot loop (ik/exact/scalar.py, documented there as wrap_angle for a float).
    exceptions = {("ik/exact/scalar.py", "_wrap")}
    found = []
    for path in SRC.rglob("*.py"):
        rel = str(path.relative_to(SRC))
        if rel == "model/angles.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and "wrap" in node.name.lower():
                if (rel, node.name) not in exceptions:
                    found.append(f"{rel}: def {node.name}")
            elif isinstance(node, ast.Assign | ast.AnnAssign):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                found += [
                    f"{rel}: {t.id} ="
                    for t in targets
                    if isinstance(t, ast.Name) and t.id.lstrip("_") == "TWO_PI"
                ]
    assert found == []
