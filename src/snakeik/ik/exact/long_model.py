"""The robot check of the long-module exact solver (2n >= 6 links) and its constants, cached per robot.

A lead module of ``2n`` links of the paper's joint structure (``d = 0``, twists
``+-pi/2``) is split into its *outer* ``2n - 4`` joints and a 4-link *tail*, which
the compiled core (``cpp/src/exact_long.cpp``) solves in closed form in the frame the
outer joints produce; :func:`long_unsupported_reason` says why a robot is refused, and
:class:`LongModel` holds what the Python layer needs (validation, the workspace, the
clearances of the answers); the core builds its own model of the chain.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from snakeik.model.robot import Robot
from snakeik.model.tolerances import LENGTH_EPS_MM

__all__ = ["TWIST_TOL_RAD", "LongModel", "long_model", "long_unsupported_reason"]

#: A twist within this of +-pi/2 (rad) is accepted: the nominal +-pi/2 geometry is solved in
#: closed form and the answer polished by Newton steps on the actual robot (``1.5708`` is
#: 3.7e-6 rad from pi/2: what ``snakeik robots`` prints).
TWIST_TOL_RAD = 1e-4
#: Longest supported link, mm (as :data:`snakeik.ik.exact.model.MAX_LENGTH_MM`).
MAX_LENGTH_MM = 1e20
#: a_{2n-2} and a_{2n-1} closer than this fraction of their sum count as equal (the tail's L = 0).
_EQUAL_LENGTH_FRACTION = 1e-9
#: Slack (rad) when comparing a joint range with a full turn.
_FULL_TURN_SLACK_RAD = 1e-12

_INSTEAD = "use method 'dls' (damped least squares, any robot) instead"


@dataclass(frozen=True)
class LongModel:
    """Constants of a supported 2n-link chain (lengths mm, angles rad), built by :func:`long_model`."""

    #: number of links (even, >= 6)
    n: int
    #: outer joints, ``n - 4``
    k: int
    #: theta offsets (n,), rad
    offset: NDArray[np.float64]
    #: joint ranges (n, 2), rad
    limits: NDArray[np.float64]
    #: every range holds [-pi, pi]
    full_turn: bool
    #: the robot itself at its origin (no base pose, no insertion): clearances in the base frame
    origin: Robot
    #: a_1, mm
    a1: float
    #: reach beyond O_1, ``sum(a[1:])``, mm: the workspace is ``hypot(r - a1, z) <= reach1``
    reach1: float
    #: sum of |a|, mm
    scale: float


_CACHE: weakref.WeakKeyDictionary[Robot, LongModel] = weakref.WeakKeyDictionary()


def long_unsupported_reason(robot: Robot) -> str | None:
    """Why the long-module exact solver refuses ``robot``, or None.

    Parameters
    ----------
    robot : Robot
        Any robot.

    Returns
    -------
    str or None
        None for an even number ``2n >= 6`` of links with ``d = 0``, twists within
        :data:`TWIST_TOL_RAD` of ``+-pi/2`` (any signs; the last one is free), link lengths
        ``0 <= a_i <= 1e20`` mm with ``a_{2n-2} > 0``, ``a_{2n} > 0``, ``a_{2n-2} != a_{2n-1}``
        (the 4-link tail's conditions), and *foldable* planar segments: with
        ``L = (a2 + a3, a4 + a5, ..., a_{2n-2} + a_{2n-1}, a_{2n})``, ``2 max L <= sum L``
        (then the workspace is known in closed form, ``docs/long_modules.md``).  Otherwise a
        message naming the condition that failed and the method to use instead.
    """
    n = robot.n
    name = robot.name
    if n < 6 or n % 2:
        if n in (2, 4):
            return (
                f"the long-module solver handles 2n >= 6 links; robot {name!r} has {n}: "
                "use the 4-link exact solver (snakeik.ik.exact.solve_exact)"
            )
        return (
            f"exact IK of long modules needs an even number >= 6 of links; robot {name!r} has {n}: {_INSTEAD}"
        )
    if np.any(np.abs(robot.d) > LENGTH_EPS_MM):
        return f"exact IK needs d = 0 on every link; robot {name!r} has d = {robot.d.tolist()} mm: {_INSTEAD}"
    off = np.abs(np.abs(robot.alpha[: n - 1]) - math.pi / 2)
    if np.any(off > TWIST_TOL_RAD):
        j = int(np.argmax(off > TWIST_TOL_RAD))
        return (
            f"exact IK needs twists within {TWIST_TOL_RAD:g} rad of +-pi/2 (the last one is free); "
            f"robot {name!r} has alpha[{j}] = {float(robot.alpha[j])!r} rad: {_INSTEAD}"
        )
    a = np.asarray(robot.a, dtype=float)
    if a.min() < 0 or a.max() > MAX_LENGTH_MM:
        return (
            f"exact IK needs link lengths 0 <= a_i <= {MAX_LENGTH_MM:g} mm; robot {name!r} has "
            f"a = {a.tolist()}: {_INSTEAD}"
        )
    if a[n - 3] <= LENGTH_EPS_MM or a[n - 1] <= LENGTH_EPS_MM:
        return (
            f"exact IK needs a_{n - 2} > 0 and a_{n} > 0 (the 4-link tail); robot {name!r} has "
            f"a = {a.tolist()}: {_INSTEAD}"
        )
    if abs(a[n - 3] - a[n - 2]) <= _EQUAL_LENGTH_FRACTION * (a[n - 3] + a[n - 2]):
        return (
            f"exact IK needs a_{n - 2} != a_{n - 1} (the 4-link tail's quadratic degenerates); "
            f"robot {name!r} has both {a[n - 3]} mm: {_INSTEAD}"
        )
    seg = _segments(a)
    if 2.0 * seg.max() > seg.sum() * (1.0 + 1e-12):
        return (
            f"exact IK of long modules needs foldable planar segments, 2 max(L) <= sum(L) for "
            f"L = (a2+a3, a4+a5, ..., a_{n}) = {np.round(seg, 6).tolist()} mm (then the workspace "
            f"is known in closed form); robot {name!r} fails it: {_INSTEAD}"
        )
    return None


def _segments(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Planar segment lengths: ``a2 + a3, a4 + a5, ..., a_{n-2} + a_{n-1}, a_n`` (mm)."""
    n = a.size
    seg = [a[2 * m - 1] + a[2 * m] for m in range(1, n // 2)]
    seg.append(a[n - 1])
    return np.array(seg, dtype=float)


def long_model(robot: Robot) -> LongModel:
    """Check ``robot`` and return its constants (cached per robot).

    Raises
    ------
    ValueError
        With the text of :func:`long_unsupported_reason`.
    """
    model = _CACHE.get(robot)
    if model is not None:
        return model
    reason = long_unsupported_reason(robot)
    if reason is not None:
        raise ValueError(reason)
    a = np.array(robot.a, dtype=float)
    lim = np.array(robot.limits, dtype=float)
    full = bool(
        np.all((lim[:, 0] <= -math.pi + _FULL_TURN_SLACK_RAD) & (lim[:, 1] >= math.pi - _FULL_TURN_SLACK_RAD))
    )
    offset = np.array(robot.theta_offset, dtype=float)
    model = LongModel(
        n=robot.n,
        k=robot.n - 4,
        offset=offset,
        limits=lim,
        full_turn=full,
        origin=Robot(a=a, alpha=robot.alpha, theta_offset=offset, limits=lim, name=robot.name),
        a1=float(a[0]),
        reach1=float(a[1:].sum()),
        scale=float(np.abs(a).sum()),
    )
    _CACHE[robot] = model
    return model
