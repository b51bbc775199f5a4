"""Shared by the benchmarks: the old numpy solver in a subprocess (``bench_core.py``, ``agree_core.py``), the
machine, and instruction counts of child runs under callgrind.

The comparator is the pure-Python/numpy ``snakeik`` of main before the compiled core,
commit 18157be, checked out as its own worktree::

    git worktree add ../snakeik-old 18157be   # beside this checkout

and imported in a subprocess with the same interpreter.  Setting ``PYTHONPATH`` alone
is not enough: the editable install of this checkout (scikit-build-core) puts a finder
on ``sys.meta_path`` that answers ``import snakeik`` before ``PYTHONPATH`` is searched.
:func:`use_src_from_env` removes that finder in the subprocess, puts the old ``src`` first
on ``sys.path``, and the caller checks ``snakeik.__file__`` (:func:`check_imported_from`).

This module imports nothing from ``snakeik`` at import time (it must run before it).
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time
from pathlib import Path

#: Environment variable naming the ``src`` folder a worker subprocess imports ``snakeik`` from.
SRC_ENV = "SNAKEIK_BENCH_SRC"
#: The commit of the old numpy solver (main before the compiled core).
OLD_COMMIT = "18157be"
#: Where the old worktree is looked for when ``--old-src`` is not given.
DEFAULT_OLD_SRC = Path(
    os.environ.get("SNAKEIK_OLD_SRC", str(Path(__file__).resolve().parents[1].parent / "snakeik-old" / "src"))
)
REPO = Path(__file__).resolve().parents[1]
NEW_SRC = REPO / "src"


def use_src_from_env() -> str | None:
    """In a worker: import ``snakeik`` from ``$SNAKEIK_BENCH_SRC`` (if set) instead of the editable install.

    Returns the ``src`` folder used, or None when the variable is not set.
    """
    src = os.environ.get(SRC_ENV)
    if not src:
        return None
    src = os.path.realpath(src)
    if os.path.realpath(NEW_SRC) != src:  # the old code: drop the editable finder and this src
        sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith("_editable_")]
        sys.path[:] = [src] + [p for p in sys.path if os.path.realpath(p) != os.path.realpath(NEW_SRC)]
    return src


def check_imported_from(src: str | os.PathLike) -> str:
    """The folder ``snakeik`` was imported from; ``RuntimeError`` unless it lies under ``src``."""
    import snakeik

    got = Path(snakeik.__file__).resolve()
    want = Path(src).resolve()
    if want not in got.parents:
        raise RuntimeError(f"snakeik was imported from {got}, expected under {want}")
    return str(got.parent.parent)


def old_src_or_reason(path: Path | None) -> tuple[Path | None, str]:
    """``(src, "")`` if ``path`` (default :data:`DEFAULT_OLD_SRC`) holds snakeik, else ``(None, why)``."""
    src = Path(path) if path is not None else DEFAULT_OLD_SRC
    if not (src / "snakeik" / "__init__.py").is_file():
        return None, (
            f"no old snakeik at {src}: make it with `git -C {REPO} worktree add {src.parent} {OLD_COMMIT}` "
            "or pass --old-src"
        )
    return src, ""


def git_head(path: Path) -> str:
    """Short commit of the checkout holding ``path`` ('?' when git cannot tell)."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "-C", str(path), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=20,
        )
        dirty = subprocess.run(
            ["git", "-C", str(path), "status", "--porcelain", "--untracked-files=no", "--", "src", "cpp"],
            capture_output=True,
            text=True,
            timeout=20,
        )
        return out.stdout.strip() + ("+uncommitted changes" if dirty.stdout.strip() else "")
    except Exception:
        return "?"


def machine() -> dict:
    """Platform, CPUs, numpy and its SIMD extensions, load average (1, 5, 15 min) now."""
    import numpy as np

    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats  # type: ignore[import-not-found,unused-ignore]

        simd = sorted(k for k, v in feats.items() if v and k.startswith(("AVX", "FMA", "SSE4")))
    except Exception:
        simd = []
    return {
        "platform": platform.platform(),
        "processor": _cpu_model(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numpy_simd": simd,
        "load_average_at_start": [round(v, 2) for v in load],
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "note": "shared machine (2 cores, other jobs running): timings are noisy; compare ratios in one run",
    }


def load_average() -> list[float]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return [round(v, 2) for v in load]


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def callgrind_total(script: str | os.PathLike, *args: str) -> int:
    """Instructions of one run of ``python script args...`` under ``valgrind --tool=callgrind`` (noise-free;
    OpenBLAS on one thread).  Benchmarks take the difference of two runs that differ only in a count."""
    import re
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = [
            "valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, str(script), *args,
        ]  # fmt: skip
        subprocess.run(cmd, check=True, capture_output=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
        m = re.search(r"^(?:summary|totals): (\d+)", out.read_text(errors="replace"), re.M)
        if m is None:
            raise RuntimeError(f"no instruction total in callgrind's output of {cmd}")
        return int(m.group(1))
