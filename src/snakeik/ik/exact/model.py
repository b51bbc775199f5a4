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
from snakeik.model.tolerances import EXACT_TOL_MM, LENGTH_EPS_MM
from snakeik.model.validate import check_positive

#: Longest supported link, mm: the solver works with squares and products of lengths
#: (mm^4 terms), which lose every digit near 1e70 mm; 1e20 mm keeps a wide margin.
MAX_LENGTH_MM = 1e20
#: A twist within this of +-pi/2 (rad) is accepted as typed (``1.5708`` as ``snakeik robots``
#: prints it is 3.7e-6 rad off, ``1.57079633`` 3.2e-9 rad): the closed form solves the nominal
#: geometry (twists exactly +-pi/2), then :data:`POLISH_STEPS` Newton steps on the actual robot
#: take the tip error from about ``TYPED_TWIST_TOL_RAD * sum|a|`` (0.013 mm on "paper-4link")
#: to rounding (quadratic convergence: 1e-2 -> 1e-5 -> 1e-11 mm).  Four decimals of pi/2
#: are off by at most 5e-5 rad; 1e-4 rad accepts them with a factor-2 margin.
TYPED_TWIST_TOL_RAD = 1e-4
#: Most Newton steps on the actual robot after the nominal closed form (robots with typed twists);
#: a target stops once its tip error is at the float64 floor (``tol_floor_mm / 32``). Quadratic
#: convergence needs 2-4; next to a singular configuration (theta4 = 0) convergence is linear.
POLISH_STEPS = 12
#: A twist whose cosine is at most this counts as nominal (float pi/2 has cos = 6.1e-17): no polish.
NOMINAL_COS = 1e-15
_SUPPORTED = (
    "method 'exact' supports the paper's lead modules: 2- or 4-link chains with d = 0, "
    f"twists alpha_i = +-pi/2 (any signs, within {TYPED_TWIST_TOL_RAD:g} rad; the last twist is free), "
    f"link lengths 0 <= a_i <= {MAX_LENGTH_MM:g} mm with "
    "a_2 > 0 (and a_4 > 0, a_2 != a_3 for 4 links)"
)
#: What to use instead, appended to every refusal.
_INSTEAD = "use method='dls' (iterative, any chain) instead"
#: Module of the 2n-link (n >= 3) exact solver, loaded lazily where it exists.
_LONG_MODULE = "snakeik.ik.exact.long"


#: Slack (rad) when comparing a joint range with a full turn [-pi, pi].
FULL_TURN_SLACK_RAD = 1e-12
#: A range is wider than a full turn only beyond this slack (rad).
_WIDE_SLACK_RAD = 1e-9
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
    #: every twist that moves the tip is +-pi/2 to float precision (|cos| <= NOMINAL_COS): the
    #: closed form is exact on the robot itself; False: it solves the nominal geometry and
    #: :data:`POLISH_STEPS` Newton steps on the robot follow (robots with typed twists)
    nominal: bool = True
    #: ``sqrt(sum_i (sum_{k >= i} |a_k|)^2)``, mm/rad: a bound on |d tip / d q| over all configurations
    #: (joint i's axis is at most ``sum_{k >= i} |a_k|`` from the tip), so members within joint
    #: distance D of a reference have their tips within ``lipschitz_mm * D`` of its tip
    lipschitz_mm: float = 0.0


_CACHE: weakref.WeakKeyDictionary[Robot, ExactModel] = weakref.WeakKeyDictionary()
_LAST: list[tuple[Robot | None, ExactModel | None]] = [(None, None)]  # the last robot seen and its model


def twist_error(alpha: NDArray[np.float64]) -> tuple[int, float]:
    """Index and size (rad) of the largest departure of ``alpha`` from +-pi/2.

    Parameters
    ----------
    alpha : ndarray, shape (k,)
        Twists that move the tip (the last one of a chain does not), rad.

    Returns
    -------
    (index, error_rad) : tuple of int and float
        ``error_rad = | |wrap(alpha_i)| - pi/2 |`` at its largest (0 and 0.0 for ``k = 0``).
    """
    if alpha.size == 0:
        return 0, 0.0
    w = np.abs(np.arctan2(np.sin(alpha), np.cos(alpha)))
    off = np.abs(w - math.pi / 2)
    i = int(np.argmax(off))
    return i, float(off[i])


def unsupported_reason(robot: Robot) -> str | None:
    """Why the 2-/4-link exact solver refuses ``robot`` (the text of the ``ValueError`` it raises), or None.

    Parameters
    ----------
    robot : Robot
        Any robot.

    Returns
    -------
    str or None
        None when the robot has the supported form (2 or 4 links, ``d = 0``, twists
        within ``TYPED_TWIST_TOL_RAD`` of ``+-pi/2``, ``0 <= a_i <= MAX_LENGTH_MM``,
        ``a_2 > 0``; for 4 links ``a_4 > 0`` and ``a_2 != a_3``).  Otherwise one
        sentence: the supported form, the first condition that fails (with the values)
        and the method to use instead.
    """
    n = robot.n
    name = robot.name
    if n not in (2, 4):
        more = ""
        if n >= 6 and n % 2 == 0:
            more = (
                f" (even-link modules of 6 or more links are solved by {_LONG_MODULE}, through "
                "snakeik.solve or snakeik.ik.exact.model.supports_reason, not by this 2/4-link model)"
            )
        return f"{_SUPPORTED}; robot {name!r} has {n} links{more}; {_INSTEAD}"
    return _form_reason(robot)


def _form_reason(robot: Robot) -> str | None:
    """The checks of :func:`unsupported_reason` after the number of links."""
    n = robot.n
    name = robot.name
    d = np.asarray(robot.d, dtype=float)
    if np.any(np.abs(d) > LENGTH_EPS_MM):
        i = int(np.argmax(np.abs(d)))
        return (
            f"{_SUPPORTED}; robot {name!r} has d = {d.tolist()} mm "
            f"(condition d_i = 0 fails at d_{i + 1} = {float(d[i])!r} mm); {_INSTEAD}"
        )
    alpha = np.asarray(robot.alpha[: n - 1], dtype=float)
    if not np.all(np.isfinite(alpha)):
        return f"{_SUPPORTED}; robot {name!r} has twists {robot.alpha.tolist()} rad (not finite); {_INSTEAD}"
    i, err = twist_error(alpha)
    if err > TYPED_TWIST_TOL_RAD:
        return (
            f"{_SUPPORTED}; robot {name!r} has twists {robot.alpha.tolist()} rad "
            f"(condition |alpha_i| = pi/2 within {TYPED_TWIST_TOL_RAD:g} rad fails at "
            f"alpha_{i + 1} = {float(alpha[i])!r} rad, {err:.3g} rad from +-pi/2); {_INSTEAD}"
        )
    a = [float(v) for v in robot.a]
    if min(a) < 0:
        return f"{_SUPPORTED}; robot {name!r} has a = {a} mm (condition a_i >= 0 fails); {_INSTEAD}"
    if a[1] <= LENGTH_EPS_MM or (n == 4 and a[3] <= LENGTH_EPS_MM):
        which = "a_2 > 0" if a[1] <= LENGTH_EPS_MM else "a_4 > 0"
        return f"{_SUPPORTED}; robot {name!r} has a = {a} mm (condition {which} fails); {_INSTEAD}"
    if max(a) > MAX_LENGTH_MM:
        return (
            f"{_SUPPORTED}; robot {name!r} has a = {a} mm "
            f"(condition a_i <= {MAX_LENGTH_MM:g} mm fails); {_INSTEAD}"
        )
    if n == 4 and abs(a[1] - a[2]) <= _EQUAL_LENGTH_FRACTION * (a[1] + a[2]):
        return (
            f"{_SUPPORTED}; robot {name!r} has a_2 == a_3 = {a[1]} mm "
            f"(condition a_2 != a_3 fails: eq. 4 degenerates); {_INSTEAD}"
        )
    return None


def _long_solver() -> object | None:
    """The module :data:`_LONG_MODULE` (2n-link exact solver) where it exists, else None."""
    import importlib

    try:
        return importlib.import_module(_LONG_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name != _LONG_MODULE:
            raise
        return None


def is_long(robot: Robot) -> bool:
    """Whether ``robot`` goes to the 2n-link solver (an even number >= 6 of links)."""
    return robot.n >= 6 and robot.n % 2 == 0


def supports_reason(robot: Robot) -> str | None:
    """Why ``method="exact"`` refuses ``robot``, or None: the registry's ``supports`` check.

    2- and 4-link modules as :func:`unsupported_reason`; an even number >= 6 of links by
    ``snakeik.ik.exact.long.long_unsupported_reason`` where that module exists.

    Parameters
    ----------
    robot : Robot
        Any robot.

    Returns
    -------
    str or None
        None when ``method="exact"`` solves ``robot``, else the refusal (one sentence).
    """
    if is_long(robot):
        long = _long_solver()
        if long is not None:
            reason: str | None = long.long_unsupported_reason(robot)  # type: ignore[attr-defined]
            return reason
    reason = unsupported_reason(robot)
    if reason is not None and robot.n not in (2, 4) and _long_solver() is not None:
        # the refusal of an odd chain also says that longer even modules are solved
        reason = reason.replace("2- or 4-link chains", "2- or 4-link chains (or 2m links, m >= 3)", 1)
    return reason


def model_or_none(robot: Robot) -> ExactModel | None:
    """:func:`exact_model` of a 2- or 4-link robot; None for an even number >= 6 of links.

    The single-target entry's first call: the robot of the previous call is answered from
    the one-entry cache before anything else is looked at.
    """
    last_robot, last_model = _LAST[0]
    if robot is last_robot and last_model is not None:
        return last_model
    if is_long(robot):
        return None
    return exact_model(robot)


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
        lipschitz_mm=math.sqrt(sum(sum(abs(v) for v in a[i:]) ** 2 for i in range(n))),
        nominal=bool(np.all(np.abs(np.cos(np.asarray(robot.alpha[: n - 1], dtype=float))) <= NOMINAL_COS)),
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
