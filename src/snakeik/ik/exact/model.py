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
from numpy.typing import NDArray

from snakeik.model.angles import TWO_PI
from snakeik.model.robot import Robot
from snakeik.model.tolerances import ANGLE_EPS_RAD, EXACT_TOL_MM, LENGTH_EPS_MM
from snakeik.model.validate import check_positive

#: Longest supported link, mm: the solver works with squares and products of lengths
#: (mm^4 terms), which lose every digit near 1e70 mm; 1e20 mm keeps a wide margin.
MAX_LENGTH_MM = 1e20
_SUPPORTED = (
    "method 'exact' supports the paper's lead modules: 2- or 4-link chains with d = 0, "
    "twists alpha_i = +-pi/2 (any signs; the last twist is free), "
    f"link lengths 0 <= a_i <= {MAX_LENGTH_MM:g} mm with "
    "a_2 > 0 (and a_4 > 0, a_2 != a_3 for 4 links)"
)


#: Slack (rad) when comparing a joint range with a full turn [-pi, pi].
FULL_TURN_SLACK_RAD = 1e-12
#: A range is wider than a full turn only beyond this slack (rad).
_WIDE_SLACK_RAD = 1e-9
#: |cos(alpha_i)| above this many ANGLE_EPS_RAD: the twist is not +-pi/2.
_TWIST_EPS_FACTOR = 1e3
#: Tolerance floor in float64 ulps of the robot's scale: ``tol_mm`` below
#: ``TOL_FLOOR_ULPS * 2**-52 * max(scale, 1 mm)`` (about 9e-13 mm for "paper-4link",
#: whose solutions reach ~1.5e-13 mm) cannot be certified in float64 and is rejected.
TOL_FLOOR_ULPS = 32
#: a_2 and a_3 closer than this fraction of their sum count as equal (L = 0 in eq. 4).
_EQUAL_LENGTH_FRACTION = 1e-9


@dataclass(frozen=True)
class ExactModel:
    """Constants of a supported chain (lengths mm, angles rad), built by :func:`exact_model`."""

    #: number of links
    n: int
    #: link lengths a_1..a_n, mm
    a: tuple[float, ...]
    #: sin(alpha_i) = +-1 for the twists that matter
    eps: tuple[float, ...]
    #: theta offsets, rad
    offset: tuple[float, ...]
    #: joint ranges (n, 2), rad
    limits: NDArray[np.float64]
    #: every joint range holds [-pi, pi]: wrapped angles are always inside the limits
    full_turn: bool
    #: some joint range is narrower than a full turn: limits restrict the solutions
    binding: bool
    #: some joint range is wider than a full turn: several representatives inside
    wide: bool
    #: L = 4 (a2^2 - a3^2) of eq. 4, mm^2 (4 links; 0 for 2)
    L: float
    #: a3 - a4, the smallest value of u = a3 + a4 cos(theta4), mm
    umin: float
    #: a3 + a4, the largest value of u, mm
    umax: float
    #: sum of |a|, the length scale for tolerances, mm
    scale: float
    #: smallest accepted ``tol_mm``: ``TOL_FLOOR_ULPS`` ulps of ``max(scale, 1)``, mm
    tol_floor_mm: float
    #: per joint, ``limits - (pi, -pi)``: a reference angle outside is reduced by whole turns
    ref_lo: tuple[float, ...]
    ref_hi: tuple[float, ...]
    #: ``min(ref_lo)``, ``max(ref_hi)``: the single-target path's cheap pre-check
    ref_min: float
    ref_max: float


_CACHE: weakref.WeakKeyDictionary[Robot, ExactModel] = weakref.WeakKeyDictionary()
_LAST: list[tuple[Robot | None, ExactModel | None]] = [(None, None)]  # the last robot seen and its model


def unsupported_reason(robot: Robot) -> str | None:
    """Why the exact solver refuses ``robot`` (the text of the ``ValueError`` it raises), or None.

    Parameters
    ----------
    robot : Robot
        Any robot.

    Returns
    -------
    str or None
        None when the robot has the supported form (2 or 4 links, ``d = 0``, twists
        ``+-pi/2``, ``0 <= a_i <= MAX_LENGTH_MM``, ``a_2 > 0``; for 4 links ``a_4 > 0`` and ``a_2 != a_3``).
    """
    n = robot.n
    if n not in (2, 4):
        return f"{_SUPPORTED}; robot {robot.name!r} has {n} links"
    if np.any(np.abs(robot.d) > LENGTH_EPS_MM):
        return f"{_SUPPORTED}; robot {robot.name!r} has d = {robot.d.tolist()} mm"
    if np.any(np.abs(np.cos(robot.alpha[: n - 1])) > _TWIST_EPS_FACTOR * ANGLE_EPS_RAD):
        return f"{_SUPPORTED}; robot {robot.name!r} has twists {robot.alpha.tolist()} rad"
    a = [float(v) for v in robot.a]
    if min(a) < 0 or a[1] <= LENGTH_EPS_MM or (n == 4 and a[3] <= LENGTH_EPS_MM):
        return f"{_SUPPORTED}; robot {robot.name!r} has a = {a} mm"
    if max(a) > MAX_LENGTH_MM:
        return f"{_SUPPORTED}; robot {robot.name!r} has a = {a} mm"
    if n == 4 and abs(a[1] - a[2]) <= _EQUAL_LENGTH_FRACTION * (a[1] + a[2]):
        return f"{_SUPPORTED}; robot {robot.name!r} has a_2 == a_3 = {a[1]} mm"
    return None


def exact_model(robot: Robot) -> ExactModel:
    """Check ``robot`` against the supported form and return its constants (cached per robot).

    Parameters
    ----------
    robot : Robot
        A robot of the supported form.

    Returns
    -------
    ExactModel
        Its lengths (mm), twist signs, offsets and limits (rad), and the derived constants.

    Raises
    ------
    ValueError
        With the text of :func:`unsupported_reason` when the robot is not supported.
    """
    last_robot, last_model = _LAST[0]  # one (robot, model) tuple: read and replaced atomically
    if robot is last_robot and last_model is not None:  # one-target calls repeat the same robot
        return last_model
    model = _CACHE.get(robot)
    if model is None:
        reason = unsupported_reason(robot)
        if reason is not None:
            raise ValueError(reason)
        model = _build_model(robot)
        _CACHE[robot] = model
    _LAST[0] = (robot, model)
    return model


def _build_model(robot: Robot) -> ExactModel:
    """The constants of a robot already checked by :func:`unsupported_reason`."""
    n = robot.n
    a = tuple(float(v) for v in robot.a)
    L = umin = umax = 0.0
    if n == 4:
        L = 4.0 * (a[1] ** 2 - a[2] ** 2)
        umin, umax = a[2] - a[3], a[2] + a[3]
    eps = tuple(1.0 if math.sin(t) > 0 else -1.0 for t in robot.alpha[: n - 1])
    lim = np.array(robot.limits, dtype=float)
    width = lim[:, 1] - lim[:, 0]
    scale = float(sum(abs(v) for v in a))
    return ExactModel(
        n=n,
        a=a,
        eps=eps,
        offset=tuple(float(v) for v in robot.theta_offset),
        limits=lim,
        full_turn=bool(
            np.all(
                (lim[:, 0] <= -math.pi + FULL_TURN_SLACK_RAD) & (lim[:, 1] >= math.pi - FULL_TURN_SLACK_RAD)
            )
        ),
        binding=bool(np.any(width < TWO_PI - FULL_TURN_SLACK_RAD)),
        wide=bool(np.any(width > TWO_PI + _WIDE_SLACK_RAD)),
        L=L,
        umin=umin,
        umax=umax,
        scale=scale,
        tol_floor_mm=TOL_FLOOR_ULPS * 2.0**-52 * max(scale, 1.0),
        ref_lo=tuple(float(v) - math.pi for v in lim[:, 0]),
        ref_hi=tuple(float(v) + math.pi for v in lim[:, 1]),
        ref_min=float(lim[:, 0].min()) - math.pi,
        ref_max=float(lim[:, 1].max()) + math.pi,
    )


def check_tol(m: ExactModel, tol_mm: object) -> float:
    """``tol_mm`` as float, raising ``ValueError`` unless finite and at least ``m.tol_floor_mm``.

    float64 cannot certify a tip error below a few ulps of the robot's scale: a smaller
    tolerance would turn reachable targets into UNREACHABLE ones, so it is refused.  The
    default ``EXACT_TOL_MM`` (the very object, as the solvers' defaults pass it) is lifted
    to the floor instead: it only binds on robots longer than ~140 km.
    """
    if tol_mm is EXACT_TOL_MM:  # the default, not a user's choice: lifted to the floor on huge robots
        return max(EXACT_TOL_MM, m.tol_floor_mm)
    tol = check_positive(tol_mm, "tol_mm")  # type: ignore[arg-type]
    if tol < m.tol_floor_mm:
        raise ValueError(
            f"tol_mm must be >= {m.tol_floor_mm:.3g} mm for this robot (float64 cannot certify a tip "
            f"error below {TOL_FLOOR_ULPS} * 2**-52 times its {m.scale:.6g} mm scale), got {tol!r}"
        )
    return tol
