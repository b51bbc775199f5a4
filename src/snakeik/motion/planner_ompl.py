"""The OMPL baseline: RRTConnect (Kuffner & LaValle 2000) in joint space, snakeik's capsule
checker as OMPL's state validity checker.

OMPL (PyPI ``ompl`` 2.x, nanobind bindings: states come from ``space.allocState()``, a
plain Python callable is a validity checker) checks motions by discrete sampling at
``setStateValidityCheckingResolution`` (a fraction of the space's extent).  The
resolution is set so that consecutive checks move no point of the chain by more than
``2 sweep_tol_mm`` (``|dq|_2 <= 2 sweep_tol_mm / |R|_2``), the same sampling rule as
:mod:`snakeik.motion.path`; every state check is one call of the capsule clearance of one
configuration.  OMPL's answer is re-certified by the same edge test the snakeik planner
uses before it counts as a success.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from snakeik.motion.cspace import ConfigChecker
from snakeik.motion.planner_snakeik import SearchResult

__all__ = ["plan_ompl"]

Array = NDArray[np.float64]


def _import_ompl() -> tuple[object, object, object]:
    try:
        from ompl import base as ob  # type: ignore[import-untyped,import-not-found,unused-ignore]
        from ompl import geometric as og  # type: ignore[import-untyped,import-not-found,unused-ignore]
        from ompl import util as ou  # type: ignore[import-untyped,import-not-found,unused-ignore]
    except ModuleNotFoundError as exc:
        raise ModuleNotFoundError(
            'planner="ompl-rrtconnect" needs OMPL\'s Python bindings: pip install "snakeik[motion]"'
        ) from exc
    return ob, og, ou


def plan_ompl(
    checker: ConfigChecker, start: Array, goal: Array, *, timeout_s: float, rng: np.random.Generator
) -> SearchResult:
    """RRTConnect from ``start`` to ``goal`` (both valid, rad) within ``timeout_s`` seconds."""
    ob, og, ou = _import_ompl()
    ou.setLogLevel(ou.LOG_NONE)  # type: ignore[attr-defined]
    ou.RNG.setSeed(int(rng.integers(1, 2**31 - 1)))  # type: ignore[attr-defined]
    n = checker.n
    lo = np.where(np.isfinite(checker.lo), checker.lo, -math.pi)
    hi = np.where(np.isfinite(checker.hi), checker.hi, math.pi)
    space = ob.RealVectorStateSpace(n)  # type: ignore[attr-defined]
    bounds = ob.RealVectorBounds(n)  # type: ignore[attr-defined]
    for i in range(n):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)  # type: ignore[attr-defined]
    counter = [0]
    req = checker.required_mm + checker.sweep_tol_mm

    def valid(state: object) -> bool:
        counter[0] += 1
        q = np.array([state[i] for i in range(n)])  # type: ignore[index]
        return bool(checker.clearance(q[None])[0] >= req)

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    extent = float(np.linalg.norm(hi - lo))
    step = 2.0 * checker.sweep_tol_mm / float(np.linalg.norm(checker.reach))
    si.setStateValidityCheckingResolution(max(step / extent, 1e-6))
    s, g = space.allocState(), space.allocState()
    for i in range(n):
        s[i] = float(start[i])
        g[i] = float(goal[i])
    ss.setStartAndGoalStates(s, g)
    ss.setPlanner(og.RRTConnect(si))  # type: ignore[attr-defined]
    t0 = time.perf_counter()
    status = ss.solve(float(timeout_s))
    del t0
    exact = ss.haveExactSolutionPath() if bool(status) else False
    if not exact:
        return SearchResult(np.empty((0, n)), "", counter[0])
    path = ss.getSolutionPath()
    out = np.array([[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())])
    return SearchResult(out, "rrtconnect", counter[0])
