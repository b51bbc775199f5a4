"""The exact solver's calls into the compiled core (:mod:`snakeik._core`, ``cpp/src/exact_short.cpp``).

The core solves criterion ``"closest"`` on full-turn joint ranges without samples or obstacles for 2- and
4-link modules: one target at a time, the batch a loop over it with the GIL released.  This module holds the
robot's :class:`snakeik._core.ShortModel` (built once per robot) and the one call; the options are the ones
:func:`snakeik.ik.exact.solver.solve_exact` has already validated.
"""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

import snakeik._core as _core
from snakeik.model.native import core_chain
from snakeik.model.robot import Robot

if TYPE_CHECKING:
    from snakeik.ik.exact.model import ExactModel
    from snakeik.ik.exact.search import Options

__all__ = ["handles", "short_model", "solve_closest"]

Array = NDArray[np.float64]

_MODELS: weakref.WeakKeyDictionary[Robot, _core.ShortModel] = weakref.WeakKeyDictionary()


def short_model(robot: Robot) -> _core.ShortModel:
    """The core's constants of a 2- or 4-link ``robot`` (cached per robot; the robot's form is checked first
    by :func:`snakeik.ik.exact.model.exact_model`)."""
    model = _MODELS.get(robot)
    if model is None:
        model = _MODELS[robot] = _core.short_model(core_chain(robot))
    return model


def handles(m: ExactModel, opts: Options) -> bool:
    """Whether the core solves these options: criterion "closest", ranges that hold [-pi, pi], no samples,
    no obstacles (ranges wider than a full turn are mapped to their representative afterwards)."""
    return opts.criterion == "closest" and m.full_turn and opts.samples == 0 and not opts.has_obstacles


def solve_closest(
    robot: Robot, targets: Array, reference: Array, tol_mm: float, tracking: bool, threads: int = 1
) -> tuple[Array, Array, Array, NDArray[np.int8]]:
    """Criterion "closest" in the core for ``targets (N, 3)`` mm (base frame).

    Parameters
    ----------
    robot : Robot
        A 2- or 4-link module of the supported form.
    targets : ndarray, shape (N, 3)
        Finite targets, mm, base frame.
    reference : ndarray, shape (1, n) or (N, n)
        Reduced reference(s), rad, joint space (a broadcast view is passed as its one row).
    tol_mm : float
        Reached at or below this tip error, mm.
    tracking : bool
        A reference was given (look for the nearest member of the self-motion).
    threads : int
        Threads for the batch (1: the calling thread; 0: one per hardware thread).

    Returns
    -------
    q, tip, error_mm, status : ndarray
        ``(N, n)`` rad, ``(N, 3)`` mm, ``(N,)`` mm and ``(N,)`` :class:`snakeik.Status` codes (int8).
    """
    if reference.shape[0] > 1 and reference.strides[0] == 0:
        reference = reference[:1]
    return _core.solve_short_closest(
        short_model(robot),
        np.ascontiguousarray(targets, dtype=np.float64),
        np.ascontiguousarray(reference, dtype=np.float64),
        float(tol_mm),
        bool(tracking),
        int(threads),
    )
