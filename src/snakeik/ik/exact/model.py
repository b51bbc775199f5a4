"""The robot data the exact solver needs, checked once and cached per robot.

The exact solver handles the paper's lead modules: 2- or 4-link chains with
``d = 0`` and twists ``alpha_i = +-pi/2`` (the last twist is free: it does not
move the tip).  See ``docs/exact_solver.md`` for the derivation.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from snakeik.model.robot import Robot
from snakeik.model.tolerances import ANGLE_EPS_RAD, LENGTH_EPS_MM

_SUPPORTED = (
    "method 'exact' supports the paper's lead modules: 2- or 4-link chains with d = 0, "
    "twists alpha_i = +-pi/2 (any signs; the last twist is free), link lengths a_i >= 0 with "
    "a_2 > 0 (and a_4 > 0, a_2 != a_3 for 4 links)"
)


@dataclass(frozen=True)
class ExactModel:
    """Constants of a supported chain (lengths mm, angles rad)."""

    n: int
    a: tuple  # link lengths a_1..a_n
    eps: tuple  # sin(alpha_i) = +-1 for the twists that matter
    offset: tuple  # theta offsets
    limits: np.ndarray  # (n, 2)
    full_turn: bool  # every joint range holds [-pi, pi]: wrapped angles are always inside the limits
    binding: bool  # some joint range is narrower than a full turn: limits restrict the solutions
    wide: bool  # some joint range is wider than a full turn: several representatives inside
    L: float  # 4 (a2^2 - a3^2)  (4 links)
    umin: float  # a3 - a4, the smallest value of u = a3 + a4 cos(theta4)
    umax: float  # a3 + a4
    scale: float  # sum of |a|, the length scale for tolerances


_CACHE: weakref.WeakKeyDictionary[Robot, ExactModel] = weakref.WeakKeyDictionary()
_LAST: list = [(None, None)]  # the last robot seen and its model


def exact_model(robot: Robot) -> ExactModel:
    """Check ``robot`` against the supported form and return its constants (cached)."""
    last = _LAST[0]  # one (robot, model) tuple: read and replaced atomically
    if robot is last[0]:  # one-target calls repeat the same robot: skip the weakref lookup
        return last[1]
    hit = _CACHE.get(robot)
    if hit is not None:
        _LAST[0] = (robot, hit)
    if hit is not None:
        return hit
    n = robot.n
    if n not in (2, 4):
        raise ValueError(f"{_SUPPORTED}; robot {robot.name!r} has {n} links")
    if np.any(np.abs(robot.d) > LENGTH_EPS_MM):
        raise ValueError(f"{_SUPPORTED}; robot {robot.name!r} has d = {robot.d.tolist()} mm")
    twists = robot.alpha[: n - 1]
    if np.any(np.abs(np.cos(twists)) > 1e3 * ANGLE_EPS_RAD):
        raise ValueError(f"{_SUPPORTED}; robot {robot.name!r} has twists {robot.alpha.tolist()} rad")
    a = tuple(float(v) for v in robot.a)
    if min(a) < 0 or a[1] <= LENGTH_EPS_MM or (n == 4 and a[3] <= LENGTH_EPS_MM):
        raise ValueError(f"{_SUPPORTED}; robot {robot.name!r} has a = {list(a)} mm")
    L = umin = umax = 0.0
    if n == 4:
        L = 4.0 * (a[1] ** 2 - a[2] ** 2)
        if abs(a[1] - a[2]) <= 1e-9 * (a[1] + a[2]):
            raise ValueError(f"{_SUPPORTED}; robot {robot.name!r} has a_2 == a_3 = {a[1]} mm")
        umin, umax = a[2] - a[3], a[2] + a[3]
    eps = tuple(1.0 if math.sin(t) > 0 else -1.0 for t in twists)
    lim = np.array(robot.limits, dtype=float)
    full = bool(np.all((lim[:, 0] <= -math.pi + 1e-12) & (lim[:, 1] >= math.pi - 1e-12)))
    binding = bool(np.any(lim[:, 1] - lim[:, 0] < 2 * math.pi - 1e-12))
    wide = bool(np.any(lim[:, 1] - lim[:, 0] > 2 * math.pi + 1e-9))
    model = ExactModel(
        n=n,
        a=a,
        eps=eps,
        offset=tuple(float(v) for v in robot.theta_offset),
        limits=lim,
        full_turn=full,
        binding=binding,
        wide=wide,
        L=L,
        umin=umin,
        umax=umax,
        scale=float(sum(abs(v) for v in a)),
    )
    _CACHE[robot] = model
    _LAST[0] = (robot, model)
    return model
