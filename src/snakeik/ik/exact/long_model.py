"""The robot data of the long-module exact solver (2n >= 6 links), checked once and cached per robot.

A lead module of ``2n`` links of the paper's joint structure (``d = 0``, twists
``+-pi/2``) is split into its *outer* ``2n - 4`` joints and a 4-link *tail*, which
the 4-link exact solver (:mod:`snakeik.ik.exact.solver`) solves in closed form in
the frame the outer joints produce.  The *planar anchor* (``docs/long_modules.md``,
"Workspace") proves every target of the workspace reachable and gives one exact
solution in closed form; this module precomputes the groups it uses.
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
    #: link lengths (n,), mm
    a: NDArray[np.float64]
    #: nominal twists (n,), exactly +-pi/2, rad
    alpha: NDArray[np.float64]
    #: the robot's own twists (n,), rad (differ from ``alpha`` by at most TWIST_TOL_RAD)
    alpha_actual: NDArray[np.float64]
    #: the twists differ from +-pi/2 (answers are polished on the actual robot)
    typed: bool
    #: theta offsets (n,), rad
    offset: NDArray[np.float64]
    #: joint ranges (n, 2), rad
    limits: NDArray[np.float64]
    #: every range holds [-pi, pi]
    full_turn: bool
    #: the 4-link tail as a robot (nominal twists, its own offsets and limits)
    tail: Robot
    #: the robot itself at its origin (no base pose, no insertion): clearances in the base frame
    origin: Robot
    #: sin(alpha_1) = +-1
    e1: float
    #: a_1, mm
    a1: float
    #: reach beyond O_1, ``sum(a[1:])``, mm
    reach1: float
    #: planar segment lengths (n/2,), mm: a2 + a3, a4 + a5, ..., a_{n-2} + a_{n-1}, a_n
    seg: NDArray[np.float64]
    #: planar rotation sense of each segment's joint (joint 2m about +-z_1), +-1
    sense: NDArray[np.float64]
    #: segment -> group (0, 1, 2) of the planar anchor's contiguous 3-partition
    group: NDArray[np.intp]
    #: group lengths (3,), mm (a group may be empty: length 0)
    glen: tuple[float, float, float]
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


def _partition(seg: NDArray[np.float64]) -> NDArray[np.intp]:
    """A contiguous 3-partition of the segments with every group at most half the total.

    The longest prefix with sum <= S/2, then the next segment alone, then the rest:
    each is <= S/2 (the prefix by construction, the single segment by foldability, the rest
    because prefix + next > S/2).  ``docs/long_modules.md``, "The planar anchor".
    """
    half = 0.5 * float(seg.sum())
    group = np.zeros(seg.size, dtype=np.intp)
    acc, i = 0.0, 0
    while i < seg.size and acc + seg[i] <= half * (1.0 + 1e-12):
        acc += seg[i]
        i += 1
    if i < seg.size:
        group[i] = 1
        group[i + 1 :] = 2
    return group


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
    n = robot.n
    a = np.array(robot.a, dtype=float)
    alpha_actual = np.array(robot.alpha, dtype=float)
    alpha = alpha_actual.copy()
    alpha[: n - 1] = np.where(np.sin(alpha_actual[: n - 1]) > 0, math.pi / 2, -math.pi / 2)
    typed = bool(np.any(alpha[: n - 1] != alpha_actual[: n - 1]))
    e = np.where(np.sin(alpha) > 0, 1.0, -1.0)
    seg = _segments(a)
    # joint 2m turns segment m about z_{2m-1} = sense_m z_1 (docs/long_modules.md):
    # with theta_{2m+1} = 0, z_{2m+1} = -e_{2m} e_{2m+1} z_{2m-1}
    sense = np.ones(n // 2)
    for m in range(1, n // 2):
        sense[m] = sense[m - 1] * (-e[2 * m - 1] * e[2 * m])
    group = _partition(seg)
    glen = tuple(float(seg[group == g].sum()) for g in range(3))
    lim = np.array(robot.limits, dtype=float)
    full = bool(
        np.all((lim[:, 0] <= -math.pi + _FULL_TURN_SLACK_RAD) & (lim[:, 1] >= math.pi - _FULL_TURN_SLACK_RAD))
    )
    tail = Robot(
        a=a[n - 4 :],
        alpha=alpha[n - 4 :],
        theta_offset=np.asarray(robot.theta_offset)[n - 4 :],
        limits=lim[n - 4 :],
        name=f"{robot.name}:tail",
    )
    model = LongModel(
        n=n,
        k=n - 4,
        a=a,
        alpha=alpha,
        alpha_actual=alpha_actual,
        typed=typed,
        offset=np.array(robot.theta_offset, dtype=float),
        limits=lim,
        full_turn=full,
        tail=tail,
        origin=Robot(a=a, alpha=alpha_actual, theta_offset=robot.theta_offset, limits=lim, name=robot.name),
        e1=float(e[0]),
        a1=float(a[0]),
        reach1=float(a[1:].sum()),
        seg=seg,
        sense=sense,
        group=group,
        glen=(glen[0], glen[1], glen[2]),
        scale=float(np.abs(a).sum()),
    )
    _CACHE[robot] = model
    return model
