"""The layout's rules: the library never imports the paper's reproduction; layers import only downwards;
no import circles; subpackages are lazy attributes."""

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
        "lazy = ('snakeik.paper', 'snakeik.motion.follow', 'snakeik.ik.avoidance', 'matplotlib')\n"
        "heavy = [m for m in lazy if m in sys.modules]\n"
        "assert heavy == [], heavy\n"
        "mods = [snakeik.model, snakeik.ik, snakeik.safety, snakeik.motion, snakeik.paper]\n"
        "assert snakeik.safety.collision.check_collisions\n"
        "assert snakeik.ik.avoidance.avoid_exact\n"
        "assert snakeik.motion.follow.plan_follow\n"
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
        "         'snakeik.ik.exact.solver', 'snakeik.ik.exact.batch', 'snakeik.ik.exact.long',\n"
        "         'snakeik.ik.virtual_points.solver', 'snakeik.ik.iterative.driver',\n"
        "         'snakeik.ik.tracking', 'snakeik.model.mass')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_robot_writers_load_on_first_export() -> None:
    # robot.py names no writer: snakeik.model registers them, and each is imported on its first use
    code = (
        "import sys\n"
        "from snakeik.model.presets import preset\n"
        "robot = preset('paper-2link')\n"
        "before = sorted(m for m in ('snakeik.model.urdf', 'snakeik.model.mjcf') if m in sys.modules)\n"
        "text = robot.to_urdf()\n"
        "print(before, 'snakeik.model.urdf' in sys.modules, 'snakeik.model.mjcf' in sys.modules)\n"
        "print('<robot name=\"paper-2link\">' in text, '<mujoco' in robot.to_mjcf())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == ["[] True False", "True True"]


#: Which top-level parts each part may import (docs/architecture.md, "Dependency rules").
#: ``_core`` is the compiled core (cpp/, bound as snakeik._core): below everything.
LAYERS = {
    "model": {"model", "_lazy", "_version", "_core"},
    # safety (obstacles, scenes, collision detection) is geometry on the model; IK that avoids
    # collisions (ik/avoidance.py) and the clearance criterion use it, so it sits below ik
    # mesh obstacles' distances run in the compiled core (snakeik._core.Mesh)
    "safety": {"model", "safety", "_lazy", "_core"},
    "ik": {"model", "ik", "_lazy", "_core", "safety"},
    # motion's teleoperation tick runs in the compiled core (snakeik._core.Teleop)
    "motion": {"model", "ik", "safety", "motion", "dynamics", "_lazy", "_progress", "_core"},
    # joint torques: numpy on the model (mass model, actuators), usable by motion and sweeps
    "dynamics": {"model", "dynamics", "_lazy"},
    # the MuJoCo twin: everything below it, never the viewer or sweeps
    "sim": {"model", "ik", "safety", "motion", "dynamics", "sim", "_lazy", "_progress", "plotting"},
    "viewer": {"model", "ik", "safety", "motion", "dynamics", "sim", "viewer", "_lazy"},
    "sweep": {"model", "ik", "safety", "motion", "dynamics", "sweep", "_lazy", "_progress", "plotting"},
}


def _part(module: str) -> str:
    parts = module.split(".")[1:]
    return parts[0] if parts else ""


def test_layers_import_only_what_they_may() -> None:
    offenders = []
    for layer, allowed in LAYERS.items():
        for path in (SRC / layer).rglob("*.py"):
            for name in _imports(path):
                if not name.startswith("snakeik.") or name.count(".") < 1:
                    continue
                if _part(name) not in allowed:
                    offenders.append(f"{path.relative_to(SRC)} imports {name}")
    assert offenders == []


def test_layers_form_a_stack() -> None:
    # no two parts may import each other, through any chain of parts: every arrow runs downwards
    order: list[str] = []
    pending = {part: {p for p in allowed if p in LAYERS and p != part} for part, allowed in LAYERS.items()}
    while pending:
        ground = sorted(part for part, below in pending.items() if not below - set(order))
        assert ground, f"the layers import each other in a circle: {sorted(pending)}"
        order += ground
        for part in ground:
            del pending[part]
    assert order.index("safety") < order.index("ik") < order.index("motion")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph() -> dict[str, set[str]]:
    """Module -> the snakeik modules it imports: at the top, inside functions and under TYPE_CHECKING alike.

    ``from package import name`` is an arrow to ``package.name`` where that is a module, else to
    ``package``; an import inside a function is still an arrow (a lazy import hides a circle, it does
    not open it).  Compiled modules (a ``.pyi`` stub in the tree) are leaves.
    """
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    leaves = {_module_name(p) for p in SRC.rglob("*.pyi")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module:
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    found.add(full if full in modules or full in leaves else node.module)
        arrows = set()
        for target in found:
            while target and target not in modules and target not in leaves:
                target = target.rpartition(".")[0]
            if target in modules and target != name:
                arrows.add(target)
        graph[name] = arrows
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return circles


def test_circle_finder_finds_a_circle() -> None:
    # the check below is only as good as this: a lazy import back is a circle
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _circles(graph) == [["a", "b", "c"]]


def test_no_import_circles() -> None:
    graph = _import_graph()
    assert len(graph) > 100
    assert "snakeik.model.robot" in graph["snakeik.model.urdf"]  # the writers read the robot ...
    assert _circles(graph) == []  # ... and nothing imports back: robot.py names no writer


def test_one_two_pi_and_one_wrap() -> None:
    # snakeik.model.angles holds THE TWO_PI and THE wrap_angle (the compiled core has its own, in C++)
    exceptions: set[tuple[str, str]] = set()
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


def test_exact_solver_keeps_at_most_half_of_its_python_lines() -> None:
    # issue #22: src/snakeik/ik/exact/ held about 6,800 lines of Python on 18157be, a third of them a
    # float twin of the numpy code; with the solvers in the compiled core it keeps at most half of them
    lines = sum(len(p.read_text().splitlines()) for p in (SRC / "ik" / "exact").glob("*.py"))
    print(f"src/snakeik/ik/exact: {lines} lines of Python")
    assert lines <= 3400, lines
