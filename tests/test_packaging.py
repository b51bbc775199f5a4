"""Packaging: the sdist and the wheel carry every subpackage, the type marker and the package data.

The quick tests read ``pyproject.toml`` and the source tree.  The wheel itself is checked by
``test_wheel_contents`` / ``test_sdist_contents``: on a distribution built beforehand when
``SNAKEIK_DIST`` names its folder (what ``.ci/run`` does after ``python -m build``), else by
building one with ``python -m build`` (slow: needs ``build`` and setuptools from PyPI).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

import snakeik

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "snakeik"

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _subpackages() -> list[str]:
    """Every package under src/snakeik, as a path relative to src (``snakeik/ik/exact``)."""
    return sorted(str(p.parent.relative_to(SRC.parent).as_posix()) for p in SRC.rglob("__init__.py"))


#: The data files the package must ship (scikit-build-core ships the whole src/snakeik folder).
_DATA_GLOBS = ("py.typed", "_core.pyi", "paper/data/*.csv", "data/scenes/*.toml", "data/anatomy/*")


def _package_data() -> list[str]:
    """Files to ship besides the modules, relative to src (``snakeik/paper/data/table2.csv``)."""
    return sorted(p.relative_to(SRC.parent).as_posix() for g in _DATA_GLOBS for p in SRC.glob(g))


def test_every_folder_with_python_is_a_package() -> None:
    # every folder of modules is a regular package (importable subpackage, listed in the API reference)
    folders = {p.parent for p in SRC.rglob("*.py") if "__pycache__" not in p.parts}
    missing = sorted(str(f.relative_to(SRC)) for f in folders if not (f / "__init__.py").exists())
    assert missing == []


def test_package_data_globs_match_files() -> None:
    assert _pyproject()["tool"]["scikit-build"]["wheel"]["packages"] == ["src/snakeik"]
    for g in _DATA_GLOBS:
        assert list(SRC.glob(g)), f"data glob {g!r} matches no file under src/snakeik"
    assert (SRC / "py.typed").is_file()


def test_version_defined_once() -> None:
    meta = _pyproject()
    assert "version" in meta["project"]["dynamic"]
    assert meta["tool"]["scikit-build"]["metadata"]["version"] == {
        "provider": "scikit_build_core.metadata.regex",
        "input": "src/snakeik/_version.py",
    }
    from snakeik._version import __version__

    assert snakeik.__version__ == __version__
    out = subprocess.run(
        [sys.executable, "-m", "snakeik", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == f"snakeik {__version__}"


def test_license_declared() -> None:
    meta = _pyproject()["project"]
    assert meta["license"] == "BSD-3-Clause"
    assert "BSD 3-Clause License" in (ROOT / "LICENSE").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def dist_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    given = os.environ.get("SNAKEIK_DIST")
    if given:
        return Path(given)
    if os.environ.get("SNAKEIK_SLOW") != "1":
        pytest.skip(
            "packaging: builds the sdist and wheel: set SNAKEIK_SLOW=1, "
            "or SNAKEIK_DIST=<folder of a built dist>"
        )
    pytest.importorskip("build")
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)],
        check=True,
        capture_output=True,
        text=True,
    )
    return out


def _one(folder: Path, pattern: str) -> Path:
    found = sorted(folder.glob(pattern))
    assert len(found) == 1, f"expected one {pattern} in {folder}, found {[p.name for p in found]}"
    return found[0]


def test_wheel_contents(dist_dir: Path) -> None:
    wheel = _one(dist_dir, f"snakeik-{snakeik.__version__}-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "snakeik/py.typed" in names
    # the compiled core, and no build or cache debris
    assert [n for n in names if n.startswith("snakeik/_core.") and n.endswith((".so", ".pyd"))]
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
    assert [n for n in names if n.startswith("snakeik/paper/data/") and n.endswith(".csv")]
    assert [n for n in names if n.startswith("snakeik/data/scenes/") and n.endswith(".toml")]
    missing = [f for f in _package_data() if f not in names]
    missing += [f"{p}/__init__.py" for p in _subpackages() if f"{p}/__init__.py" not in names]
    assert missing == []
    assert f"snakeik-{snakeik.__version__}.dist-info/licenses/LICENSE" in names


def test_sdist_contents(dist_dir: Path) -> None:
    sdist = _one(dist_dir, f"snakeik-{snakeik.__version__}.tar.gz")
    prefix = f"snakeik-{snakeik.__version__}/"
    with tarfile.open(sdist) as tar:
        names = {n.removeprefix(prefix) for n in tar.getnames()}
    required = ["pyproject.toml", "README.md", "LICENSE", "CMakeLists.txt", "cpp/CMakeLists.txt"]
    required += ["bindings/core.cpp", "cpp/include/snakeik/kinematics.hpp", "cpp/src/kinematics.cpp"]
    required += [f"src/{f}" for f in _package_data()]
    required += [f"src/{p}/__init__.py" for p in _subpackages()]
    assert [f for f in required if f not in names] == []
    assert not [n for n in names if n.startswith(("build/", ".venv/", "results/"))]
