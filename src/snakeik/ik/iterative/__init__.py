"""Iterative IK baselines on one batched driver: J-transpose, DLS, SVD-DLS, CCD, FABRIK.

The solver functions are imported on first access, so that reading the paper
profile (:mod:`snakeik.ik.iterative.profile`) or the method catalogue does not
import the solvers.
"""

from __future__ import annotations

import importlib

__all__ = ["solve_ccd", "solve_dls", "solve_fabrik", "solve_jacobian_transpose", "solve_svd_dls"]

_HOME = {
    "solve_ccd": "ccd",
    "solve_dls": "jacobian",
    "solve_fabrik": "fabrik",
    "solve_jacobian_transpose": "jacobian",
    "solve_svd_dls": "jacobian",
}


def __getattr__(name: str) -> object:
    if name in _HOME:
        return getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME))
