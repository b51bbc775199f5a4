"""Time parametrisation of joint paths under per-joint velocity, acceleration and jerk limits.

A *geometric path* in snakeik is a sequence of configurations joined by joint-space
straight lines (what :func:`~snakeik.motion.path.follow_path` checks transition by
transition, what a follow plan steps through, what the planner returns).
:func:`time_parametrize` turns it into a trajectory sampled at a fixed rate, with two
generators, each made for its job:

``"toppra"`` (time-optimal along the path; velocity and acceleration)
    The corners of the polyline are rounded by circular blends (Kunz & Stilman 2012,
    the path TOTG and MoveIt use) of bounded deviation, so the path is C1 and the motion
    need not stop at every via-point; TOPP-RA (Pham & Pham 2018, the algorithm of the ``toppra``
    package, here in the compiled core: ``cpp/src/topp.cpp``) then finds the time-optimal path
    velocity under the joint limits.  The blends are built in the
    scaled coordinates ``y_j = R_j q_j`` (``R_j`` the reach beyond joint ``j``, mm), where
    a deviation of ``d`` moves no point of the chain by more than ``sqrt(n) d``; they are
    sized so that no point moves off the polyline's sweep by more than ``tol_mm``.

``"ruckig"`` (jerk-limited, rest at every via-point)
    Each straight segment is one rest-to-rest, time-optimal, jerk-limited profile of the
    path parameter (``ruckig``, Berscheid & Kroeger 2021) with the joint limits mapped onto
    it, so the configuration stays *exactly* on the segment and the jerk is bounded.

``"auto"`` picks ``"ruckig"`` when a jerk limit is given, else ``"toppra"``.

TOPP-RA enforces its constraints at grid points, so between them a limit can be passed by
a little; every trajectory is therefore checked on its own samples (finite differences
of the sampled positions and the analytic derivatives) and slowed down uniformly in time
until every limit holds.  Waypoints outside the robot's joint limits are refused before
anything is timed, and the last sample is the exact end of the motion (the samples are
``k / rate`` before it).  The result also carries, per sample, the tip's distance to the
geometric path's tip curve and the minimum capsule clearance.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.model.files import atomic_output
from snakeik.model.kinematics import fk_joints
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import LINK_RADIUS_MM, SWEEP_TOL_MM
from snakeik.model.validate import as_float_array, check_choice, check_finite, check_positive
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

__all__ = [
    "DEFAULT_ACCELERATION_RAD_S2",
    "DEFAULT_VELOCITY_RAD_S",
    "END_MERGE",
    "INSERTION_LIMITS",
    "LIMIT_RANGE",
    "MAX_SAMPLES",
    "METHODS",
    "JointLimits",
    "TimedTrajectory",
    "check_in_limits",
    "check_insertion_in_limits",
    "default_limits",
    "resolve_limits",
    "time_parametrize",
]

Array = NDArray[np.float64]

#: Generators :func:`time_parametrize` accepts.
METHODS = ("auto", "toppra", "ruckig")
#: Joint velocity limit (rad/s) when no actuator model is available (the value
#: ``ActuatorModel.default()`` gives: 4000 rpm rated speed / 1250 reduction).
DEFAULT_VELOCITY_RAD_S = 0.8377580409572781
#: Joint acceleration limit (rad/s^2) when no actuator model is available.
DEFAULT_ACCELERATION_RAD_S2 = 40.0
#: Insertion stage limits of a follow plan: velocity mm/s, acceleration mm/s^2, jerk mm/s^3.
INSERTION_LIMITS = (10.0, 100.0, 2000.0)
#: Most samples of one trajectory (duration * rate + 1); beyond it ``ValueError``.
MAX_SAMPLES = 10_000_000
#: Waypoints whose point motion (``sum_j R_j |dq_j|``, mm) from the previous kept one is at most
#: this are dropped (a move below it is not a motion; the last waypoint is kept exact).
MIN_MOVE_MM = 1e-9
#: Relative gap (of ``1 / rate``) below which the last grid time before the end of a trajectory is
#: dropped, so that the last interval (to the exact end) is never a rounding-sized sliver.
END_MERGE = 1e-3
#: Jerk limit (per second times the acceleration limit) of the rest-to-rest fallback when TOPP-RA fails.
FALLBACK_JERK_PER_S = 1000.0
#: Relative margin the final check keeps below every limit (the samples meet limit * (1 - LIMIT_MARGIN)).
LIMIT_MARGIN = 1e-6
#: TOPP-RA runs on the limits times (1 - TOPP_MARGIN): it meets its constraints at the grid points only, so a
#: time-optimal profile on the limits themselves passes them between grid points by ~1e-6 and needed a second
#: sampling pass, stretched by ~1e-4; with this margin the first pass usually meets the check.
TOPP_MARGIN = 1e-4
#: Range every joint limit (velocity rad/s, acceleration rad/s^2, jerk rad/s^3) must lie in: below
#: it the generators lose all precision (TOPP-RA returned a 0 s trajectory for vmax = 1e-300, ruckig
#: raised), above it they are no limit at all; outside it ``ValueError``.
LIMIT_RANGE = (1e-6, 1e9)
#: Turning angle (rad) above which a corner is a reversal: the motion stops there.
_REVERSAL_RAD = math.pi - 1e-3
#: Grid points of TOPP-RA per section (plus the piece boundaries and arc resolution).
_GRID_POINTS = 600
#: Largest turning of an arc between two grid points, rad.
_ARC_STEP_RAD = 0.01
#: Fewest grid intervals on one arc.
_ARC_MIN_STEPS = 16


# ----------------------------------------------------------------------------- limits
@dataclass(frozen=True, eq=False)
class JointLimits:
    """Per-joint kinematic limits.

    Each limit is one value per joint, or one value for every joint: a scalar (or an
    array of one entry) beside per-joint arrays is repeated to their length, and limits
    that are all single values apply to a robot of any number of joints
    (:meth:`for_joints` repeats them when they are used).

    Parameters
    ----------
    velocity : float or array_like, shape (n,)
        Largest absolute joint velocity, rad/s (> 0).
    acceleration : float or array_like, shape (n,)
        Largest absolute joint acceleration, rad/s^2 (> 0).
    jerk : float or array_like, shape (n,), optional
        Largest absolute joint jerk, rad/s^3 (> 0); None: unlimited.

    Raises
    ------
    ValueError
        Naming the limit: a non-positive, non-finite or out-of-range value
        (:data:`LIMIT_RANGE`), or per-joint arrays of different lengths.

    Examples
    --------
    >>> JointLimits(velocity=0.8, acceleration=40.0).for_joints(4).velocity.tolist()
    [0.8, 0.8, 0.8, 0.8]
    """

    velocity: Array
    acceleration: Array
    jerk: Array | None = None

    def __post_init__(self) -> None:
        arrays: dict[str, Array] = {}
        for name in ("velocity", "acceleration", "jerk"):
            value = getattr(self, name)
            if value is None:
                continue
            arr = as_float_array(value, name).reshape(-1)
            check_finite(arr, name, last_axis=False)
            if arr.size == 0 or (arr <= 0).any():
                raise ValueError(f"{name} limits must be > 0, got {arr.tolist()}")
            _check_range(arr, f"{name} limits")
            arrays[name] = arr
        n = max(a.size for a in arrays.values())
        for name, arr in arrays.items():
            if arr.size not in (1, n):
                sizes = {k: v.size for k, v in arrays.items()}
                raise ValueError(
                    f"{name} limits must have one value or one per joint ({n}), got {arr.size} "
                    f"(sizes {sizes})"
                )
            out = np.full(n, arr[0]) if arr.size == 1 else arr.copy()
            out.setflags(write=False)
            object.__setattr__(self, name, out)

    @property
    def n(self) -> int:
        """Number of joints (1 for limits given as single values: see :attr:`per_joint`)."""
        return int(self.velocity.size)

    @property
    def per_joint(self) -> bool:
        """The limits are for :attr:`n` joints (False: one value each, for any number of joints)."""
        return self.n > 1

    def for_joints(self, n: int) -> JointLimits:
        """These limits for ``n`` joints: single values repeated, per-joint ones checked.

        Raises
        ------
        ValueError
            When the limits are per joint for another number of joints.
        """
        if self.n == n:
            return self
        if self.n != 1:
            raise ValueError(f"limits are for {self.n} joints, the path has {n}")
        j = None if self.jerk is None else np.full(n, self.jerk[0])
        return JointLimits(np.full(n, self.velocity[0]), np.full(n, self.acceleration[0]), j)

    @classmethod
    def uniform(cls, n: int, velocity: float, acceleration: float, jerk: float | None = None) -> JointLimits:
        """The same limits for ``n`` joints (rad/s, rad/s^2, rad/s^3)."""
        j = None if jerk is None else np.full(n, float(jerk))
        return cls(np.full(n, float(velocity)), np.full(n, float(acceleration)), j)

    @classmethod
    def from_actuator(cls, actuator: object, n: int) -> JointLimits:
        """Limits from an actuator model (duck-typed: ``velocity_limit_rad_s``,
        ``acceleration_limit_rad_s2``, optionally ``jerk_limit_rad_s3``), the same for ``n`` joints."""
        try:
            v = float(actuator.velocity_limit_rad_s)  # type: ignore[attr-defined]
            a = float(actuator.acceleration_limit_rad_s2)  # type: ignore[attr-defined]
        except AttributeError:
            raise TypeError(
                "limits must be JointLimits or an actuator model with velocity_limit_rad_s and "
                f"acceleration_limit_rad_s2, got {type(actuator).__name__}"
            ) from None
        j = getattr(actuator, "jerk_limit_rad_s3", None)
        return cls.uniform(n, v, a, None if j is None else float(j))

    def with_jerk(self, jerk: Array | None) -> JointLimits:
        """The same velocity and acceleration limits with another jerk limit."""
        return JointLimits(self.velocity, self.acceleration, jerk)

    def as_dict(self) -> dict[str, Any]:
        """Plain lists (rad/s, rad/s^2, rad/s^3)."""
        return {
            "velocity_rad_s": self.velocity.tolist(),
            "acceleration_rad_s2": self.acceleration.tolist(),
            "jerk_rad_s3": None if self.jerk is None else self.jerk.tolist(),
        }


def default_limits(n: int) -> JointLimits:
    """The default limits for ``n`` joints: ``ActuatorModel.default()``'s when
    :mod:`snakeik.model.actuator` is present, else :data:`DEFAULT_VELOCITY_RAD_S` and
    :data:`DEFAULT_ACCELERATION_RAD_S2` (the same figures); no jerk limit."""
    try:
        from snakeik.model.actuator import ActuatorModel  # type: ignore[import-not-found,unused-ignore]
    except ImportError:  # pragma: no cover - the actuator model ships with snakeik
        return JointLimits.uniform(n, DEFAULT_VELOCITY_RAD_S, DEFAULT_ACCELERATION_RAD_S2)
    return JointLimits.from_actuator(ActuatorModel.default(), n)


def _per_joint(value: object, n: int, name: str) -> Array | None:
    if value is None:
        return None
    arr = as_float_array(value, name).reshape(-1)  # type: ignore[arg-type]
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.size != n:
        raise ValueError(f"{name} must be one value or one per joint ({n}), got {arr.size}")
    check_finite(arr, name, last_axis=False)
    if (arr <= 0).any():
        raise ValueError(f"{name} must be > 0, got {arr.tolist()}")
    _check_range(arr, name)
    return arr


def _check_range(arr: Array, name: str) -> None:
    """``ValueError`` naming ``name`` unless every entry lies in :data:`LIMIT_RANGE`."""
    lo, hi = LIMIT_RANGE
    if (arr < lo).any() or (arr > hi).any():
        raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}], got {arr.tolist()}")


def check_in_limits(robot: Robot, q: ArrayLike, name: str) -> Array:
    """Configurations inside ``robot.limits``, or a one-line ``ValueError`` naming the first one outside.

    Parameters
    ----------
    robot : Robot
        The chain whose ``limits`` (rad) apply.
    q : array_like, shape (n,) or (K, n)
        Configurations, rad (finite; shape checked by the caller).
    name : str
        The argument, for the message (``"waypoints"``, ``"start"``, ...): row ``k`` of a
        ``(K, n)`` array is named ``name[k]``.

    Returns
    -------
    ndarray, shape of ``q``
        ``q`` with values at most :data:`~snakeik.ik.result.LIMIT_ROUNDING_RAD` outside their
        range moved onto the bound (rounding, e.g. ``-pi - 4e-16``); a copy only when one moved.

    Raises
    ------
    ValueError
        ``"waypoints[3] joint 2 = 2 rad is outside its limits [-0.5, 0.5] rad (5 values outside in all)"``.
    """
    from snakeik.ik.result import LIMIT_ROUNDING_RAD

    arr = np.asarray(q, dtype=float)
    lim = np.asarray(robot.limits, dtype=float)
    lo, hi = lim[:, 0], lim[:, 1]
    over = np.maximum(lo - arr, arr - hi)
    bad = over > LIMIT_ROUNDING_RAD
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        j = idx[-1]
        where = name if arr.ndim == 1 else f"{name}[{idx[0]}]"
        count = int(bad.sum())
        more = f" ({count} values outside in all)" if count > 1 else ""
        raise ValueError(
            f"{where} joint {j + 1} = {arr[idx]:.6g} rad is outside its limits "
            f"[{lo[j]:.6g}, {hi[j]:.6g}] rad{more}"
        )
    if (over > 0.0).any():
        arr = np.clip(arr, lo, hi)
    return arr


def check_insertion_in_limits(robot: Robot, insertion: Array, name: str = "insertion") -> None:
    """``ValueError`` naming the first stage position (mm) outside ``robot.insertion_limits``."""
    lo, hi = (float(v) for v in robot.insertion_limits)
    bad = (insertion < lo) | (insertion > hi)
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(
            f"{name}[{k}] = {insertion[k]:.6g} mm is outside the robot's insertion_limits [{lo:g}, {hi:g}] mm"
        )


def resolve_limits(
    n: int,
    limits: JointLimits | object | None = None,
    *,
    vmax: ArrayLike | None = None,
    amax: ArrayLike | None = None,
    jmax: ArrayLike | None = None,
) -> JointLimits:
    """The limits to use: ``limits`` (JointLimits or an actuator model) or the defaults,
    overridden by ``vmax`` / ``amax`` / ``jmax`` (one value or one per joint).

    Parameters
    ----------
    n : int
        Number of joints.
    limits : JointLimits or actuator model, optional
        Base limits (default :func:`default_limits`).
    vmax, amax, jmax : float or array_like of shape (n,), optional
        rad/s, rad/s^2, rad/s^3.

    Returns
    -------
    JointLimits
    """
    if limits is None:
        base = default_limits(n)
    elif isinstance(limits, JointLimits):
        base = limits
    else:
        base = JointLimits.from_actuator(limits, n)
    base = base.for_joints(n)
    v = _per_joint(vmax, n, "vmax")
    a = _per_joint(amax, n, "amax")
    j = _per_joint(jmax, n, "jmax")
    return JointLimits(
        base.velocity if v is None else v,
        base.acceleration if a is None else a,
        base.jerk if j is None else j,
    )


# ----------------------------------------------------------------------------- the blended path
@dataclass(frozen=True, eq=False)
class _Pieces:
    """A C1 path of lines and circular arcs in scaled coordinates, parametrised by arc length.

    Piece ``k`` starts at ``s0[k]``; a line is ``p + sigma u`` (``x = p``, ``y = u``,
    ``r = inf``), an arc ``c + r (x cos(sigma / r) + y sin(sigma / r))``.  ``seg`` is the
    polyline segment the piece belongs to (an arc: the incoming segment).
    """

    s0: Array
    length: Array
    is_arc: NDArray[np.bool_]
    c: Array
    x: Array
    y: Array
    r: Array
    seg: NDArray[np.intp]
    ell: Array

    @property
    def total(self) -> float:
        return float(self.s0[-1] + self.length[-1])

    def index(self, s: Array) -> NDArray[np.intp]:
        k: NDArray[np.intp] = np.clip(np.searchsorted(self.s0, s, side="right") - 1, 0, self.s0.size - 1)
        return k

    def __call__(self, s: Array, order: int = 0) -> Array:
        if order not in (0, 1, 2):
            raise ValueError(f"order must be 0, 1 or 2, got {order}")
        return self.orders(s)[order]

    def orders(self, s: Array) -> tuple[Array, Array, Array]:
        """The path and its first two derivatives at arc lengths ``s`` (one piece lookup for the three)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.total)
        k = self.index(s)
        sig = np.clip(s - self.s0[k], 0.0, self.length[k])[..., None]
        arc = self.is_arc[k][..., None]
        r = np.where(arc, self.r[k][..., None], 1.0)
        th = sig / r
        cs, sn = np.cos(th), np.sin(th)
        x, y = self.x[k], self.y[k]
        radial = x * cs + y * sn
        p0: Array = np.where(arc, self.c[k] + r * radial, x + sig * y)
        p1: Array = np.where(arc, -x * sn + y * cs, y)
        p2: Array = np.where(arc, -radial / r, np.zeros_like(y))
        return p0, p1, p2


def _blend_sections(pts: Array, delta: float) -> list[_Pieces]:
    """Round the corners of the polyline ``pts (K, d)`` (scaled coordinates, no repeated points)
    by circular blends deviating at most ``delta`` from it; split it at reversals."""
    sections: list[_Pieces] = []
    d = pts.shape[1]
    rows: list[
        tuple[bool, Array, Array, Array, float, float, int, float]
    ] = []  # arc?, c, x, y, r, length, seg, ell
    seg_vec = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg_vec, axis=1)
    dirs = seg_vec / seg_len[:, None]
    cursor = pts[0].copy()
    zero = np.zeros(d)

    def close() -> None:
        if rows:
            lengths = np.array([r[5] for r in rows])
            sections.append(
                _Pieces(
                    s0=np.concatenate([[0.0], np.cumsum(lengths)[:-1]]),
                    length=lengths,
                    is_arc=np.array([r[0] for r in rows]),
                    c=np.array([r[1] for r in rows]),
                    x=np.array([r[2] for r in rows]),
                    y=np.array([r[3] for r in rows]),
                    r=np.array([r[4] for r in rows]),
                    seg=np.array([r[6] for r in rows], dtype=np.intp),
                    ell=np.array([r[7] for r in rows]),
                )
            )
            rows.clear()

    def line_to(end: Array, seg: int) -> None:
        nonlocal cursor
        length = float(np.linalg.norm(end - cursor))
        if length > 0.0:
            rows.append((False, zero, cursor.copy(), (end - cursor) / length, math.inf, length, seg, 0.0))
        cursor = end.copy()

    for i in range(1, len(pts) - 1):
        u1, u2 = dirs[i - 1], dirs[i]
        # turning angle, accurate near 0 and pi (acos of a dot product near 1 gave 1.5e-8 rad for
        # collinear segments, and then a blend with a zero-length bisector: NaN)
        alpha = 2.0 * math.atan2(float(np.linalg.norm(u2 - u1)), float(np.linalg.norm(u2 + u1)))
        if alpha > _REVERSAL_RAD:
            line_to(pts[i], i - 1)
            close()
            continue
        if alpha < 1e-9 or delta <= 0.0:
            line_to(pts[i], i - 1)
            continue
        half = math.tan(alpha / 2.0)
        ell = min(
            seg_len[i - 1] / 2.0,
            seg_len[i] / 2.0,
            delta * math.sin(alpha / 2.0) / (1.0 - math.cos(alpha / 2.0)),
        )
        r = ell / half
        bis = u2 - u1
        c = pts[i] + bis / np.linalg.norm(bis) * (r / math.cos(alpha / 2.0))
        start = pts[i] - ell * u1
        xv = (start - c) / np.linalg.norm(start - c)
        line_to(start, i - 1)
        rows.append((True, c, xv, u1.copy(), r, alpha * r, i - 1, ell))
        cursor = pts[i] + ell * u2
    line_to(pts[-1], len(pts) - 2)
    close()
    return sections


def _grid(p: _Pieces) -> Array:
    """TOPP-RA grid points of a section: every piece boundary, arcs at least every _ARC_STEP_RAD."""
    h = p.total / _GRID_POINTS
    parts = []
    for k in range(p.s0.size):
        L = float(p.length[k])
        m = max(1, math.ceil(L / h))
        if p.is_arc[k]:
            m = max(m, _ARC_MIN_STEPS, math.ceil(L / p.r[k] / _ARC_STEP_RAD))
        parts.append(p.s0[k] + np.linspace(0.0, L, m + 1)[:-1])
    parts.append(np.array([p.total]))
    g = np.unique(np.concatenate(parts))
    return g


# ----------------------------------------------------------------------------- profiles
@dataclass(frozen=True, eq=False)
class _Profile:
    """One rest-to-rest section: ``evaluate(t)`` -> (y, y', y'') at local times ``t`` in [0, duration]."""

    duration: float
    evaluate: Callable[[Array], tuple[Array, Array, Array]]
    #: (segment, on an arc, the arc's half-extent ell) at local times
    piece_of: Callable[[Array], tuple[NDArray[np.intp], NDArray[np.bool_], Array]]


def _toppra_profile(p: _Pieces, vlim: Array, alim: Array) -> _Profile:
    """TOPP-RA (Pham & Pham 2018) of one section in the compiled core (``snakeik._core.topp_ra``,
    ``cpp/src/topp.cpp``): the time-optimal path velocity at the grid points (:func:`_grid`) under the
    joint velocity and acceleration limits, the interpolation discretisation of the ``toppra`` package
    (``tests/test_topp.py`` checks the two agree), at rest at both ends."""
    grid = _grid(p)
    _, d1, d2 = p.orders(grid)
    sd, status = _core.topp_ra(
        grid,
        np.ascontiguousarray(d1, dtype=float),
        np.ascontiguousarray(d2, dtype=float),
        np.ascontiguousarray(vlim, dtype=float),
        np.ascontiguousarray(alim, dtype=float),
    )
    if status != 0 or not np.all(np.isfinite(sd)):
        raise RuntimeError(
            f"TOPP-RA found no parametrisation of the path (status {status}: "
            f"{'uncontrollable' if status == 1 else 'bad input'})"
        )
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
    sd[0] = sd[-1] = 0.0
    ds = np.diff(grid)
    v_sum = sd[:-1] + sd[1:]
    dt = np.where(v_sum > 0, 2.0 * ds / np.where(v_sum > 0, v_sum, 1.0), 0.0)
    u = np.where(ds > 0, (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * np.where(ds > 0, ds, 1.0)), 0.0)
    tg = np.concatenate([[0.0], np.cumsum(dt)])

    def evaluate(t: Array) -> tuple[Array, Array, Array]:
        i = np.clip(np.searchsorted(tg, t, side="right") - 1, 0, ds.size - 1)
        tau = np.clip(t - tg[i], 0.0, dt[i])
        s = np.minimum(grid[i] + sd[i] * tau + 0.5 * u[i] * tau**2, grid[i + 1])
        sdot = np.maximum(sd[i] + u[i] * tau, 0.0)[:, None]
        p0, d1, d2 = p.orders(s)
        return p0, d1 * sdot, d2 * sdot**2 + d1 * u[i][:, None]

    def piece_of(t: Array) -> tuple[NDArray[np.intp], NDArray[np.bool_], Array]:
        i = np.clip(np.searchsorted(tg, t, side="right") - 1, 0, ds.size - 1)
        tau = np.clip(t - tg[i], 0.0, dt[i])
        s = np.minimum(grid[i] + sd[i] * tau + 0.5 * u[i] * tau**2, grid[i + 1])
        k = p.index(s)
        return p.seg[k], p.is_arc[k], p.ell[k]

    return _Profile(float(tg[-1]), evaluate, piece_of)


def _ruckig_segment(a: Array, b: Array, seg: int, lim_v: Array, lim_a: Array, lim_j: Array) -> _Profile:
    """Rest-to-rest jerk-limited profile of ``s`` in [0, 1] along ``a + s (b - a)`` (scaled coordinates)."""
    try:
        import ruckig  # type: ignore[import-untyped,import-not-found,unused-ignore]
    except ModuleNotFoundError as exc:  # pragma: no cover - installed with the motion extra
        raise ModuleNotFoundError(
            'time parametrisation with method="ruckig" needs ruckig: pip install "snakeik[motion]"'
        ) from exc
    d = b - a
    ad = np.abs(d)
    moving = ad > 0
    vs = float(np.min(lim_v[moving] / ad[moving]))
    as_ = float(np.min(lim_a[moving] / ad[moving]))
    js = float(np.min(lim_j[moving] / ad[moving]))
    otg = ruckig.Ruckig(1)
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vs], [as_], [js]
    traj = ruckig.Trajectory(1)
    try:
        res = otg.calculate(inp, traj)
    except ruckig.RuckigError as exc:  # limits it cannot work with: one line, naming the segment
        first = next((ln.strip() for ln in str(exc).splitlines() if ln.strip()), type(exc).__name__)
        raise ValueError(
            f"ruckig cannot time segment {seg} under these limits (velocity/acceleration/jerk of the "
            f"path parameter {vs:.3g}, {as_:.3g}, {js:.3g}): {first}"
        ) from None
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise ValueError(f"ruckig failed on segment {seg}: {res}")
    duration = float(traj.duration)

    def evaluate(t: Array) -> tuple[Array, Array, Array]:
        vals = np.array([traj.at_time(float(min(max(ti, 0.0), duration))) for ti in t]).reshape(-1, 3)
        s, sd, sdd = vals[:, 0:1], vals[:, 1:2], vals[:, 2:3]
        return a + s * d, sd * d, sdd * d

    def piece_of(t: Array) -> tuple[NDArray[np.intp], NDArray[np.bool_], Array]:
        shape = np.shape(t)
        return np.full(shape, seg, dtype=np.intp), np.zeros(shape, dtype=bool), np.zeros(shape)

    return _Profile(duration, evaluate, piece_of)


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class TimedTrajectory:
    """A trajectory sampled at a fixed rate (``T`` samples, ``n`` joints).

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times, s: ``t[k] = k / rate`` except the last, which is the exact end of the
        motion (the duration, not rounded to the grid): the last interval is in
        ``[END_MERGE / rate, (1 + END_MERGE) / rate)``.
    q, qd, qdd : ndarray, shape (T, n)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s^2) from the generator.
    tip : ndarray, shape (T, 3)
        Tip position, mm (world frame).
    rate : float
        Samples per second, Hz.
    method : str
        ``"toppra"`` or ``"ruckig"``.
    limits : JointLimits
        The limits it respects.
    waypoints : ndarray, shape (K, n)
        The geometric path's configurations (joint-space straight lines between them).
    path_deviation_mm : ndarray, shape (T,)
        Distance from each sample's tip to the geometric path's tip curve, mm.
    clearance_mm : ndarray, shape (T,)
        Minimum capsule clearance at each sample, mm (``inf`` without obstacles).  Against a mesh
        obstacle: exact wherever it is below the mesh's field band (6 mm), else a lower bound above it.
    tol_mm : float
        The blend tolerance the path was built with, mm: no point of the chain leaves the
        polyline's sweep by more than this.
    time_scale : float
        Factor (>= 1) by which the generator's timing was slowed to meet every limit on the samples.
    insertion, insertion_d, insertion_dd : ndarray, shape (T,), optional
        Insertion stage position (mm), velocity (mm/s), acceleration (mm/s^2) for follow plans.
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array
    tip: Array
    rate: float
    method: str
    limits: JointLimits
    waypoints: Array
    path_deviation_mm: Array
    clearance_mm: Array
    tol_mm: float
    time_scale: float
    insertion: Array | None = None
    insertion_d: Array | None = None
    insertion_dd: Array | None = None
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Duration, s."""
        return float(self.t[-1])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def max_path_deviation_mm(self) -> float:
        """Largest tip distance to the geometric path over the samples, mm."""
        return float(self.path_deviation_mm.max()) if self.path_deviation_mm.size else 0.0

    @property
    def min_clearance_mm(self) -> float:
        """Smallest capsule clearance over the samples, mm (``inf`` without obstacles)."""
        return float(self.clearance_mm.min()) if self.clearance_mm.size else math.inf

    @property
    def max_tip_step_mm(self) -> float:
        """Largest tip movement between consecutive samples, mm."""
        if len(self.t) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.tip, axis=0), axis=1).max())

    @property
    def collision_free(self) -> bool:
        """Every sample has clearance > 0."""
        return bool(np.all(self.clearance_mm > 0.0))

    def columns(self) -> list[str]:
        """CSV header: ``t, q1..qn, qd1..qdn, qdd1..qddn, x, y, z`` (+ insertion columns)."""
        n = self.n
        cols = ["t"] + [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]
        cols += [f"qdd{i + 1}" for i in range(n)] + ["x", "y", "z"]
        if self.insertion is not None:
            cols += ["insertion", "insertion_d", "insertion_dd"]
        return cols

    def table(self) -> Array:
        """The samples as one array, shape (T, len(columns()))."""
        parts = [self.t[:, None], self.q, self.qd, self.qdd, self.tip]
        if self.insertion is not None:
            assert self.insertion_d is not None and self.insertion_dd is not None
            parts += [self.insertion[:, None], self.insertion_d[:, None], self.insertion_dd[:, None]]
        return np.hstack(parts)

    def to_csv(self, path: str | Path) -> None:
        """Write the samples as CSV (header :meth:`columns`), atomically."""
        with atomic_output(path) as fh:
            w = csv.writer(fh)
            w.writerow(self.columns())
            for row in self.table():
                w.writerow([repr(float(v)) for v in row])

    def summary(self) -> str:
        """One line: generator, duration, samples, deviation, clearance."""
        clr = self.min_clearance_mm
        return (
            f"timed trajectory ({self.method}): {self.duration:.4g} s, {len(self.t)} samples at "
            f"{self.rate:g} Hz, max tip deviation from the path {self.max_path_deviation_mm:.3g} mm "
            f"(tolerance {self.tol_mm:g} mm), max tip step {self.max_tip_step_mm:.3g} mm, "
            f"min clearance {'n/a' if math.isinf(clr) else f'{clr:.3f} mm'}"
        )

    def as_dict(self) -> dict[str, Any]:
        """Scalar figures (for JSON)."""
        clr = self.min_clearance_mm
        return {
            "method": self.method,
            "duration_s": self.duration,
            "samples": len(self.t),
            "rate_hz": self.rate,
            "max_path_deviation_mm": self.max_path_deviation_mm,
            "tol_mm": self.tol_mm,
            "max_tip_step_mm": self.max_tip_step_mm,
            "min_clearance_mm": None if math.isinf(clr) else clr,
            "time_scale": self.time_scale,
            "limits": self.limits.as_dict(),
        }


# ----------------------------------------------------------------------------- helpers
def _reach_beyond(robot: Robot) -> Array:
    """``R_j = sum_{k >= j} |link_k|`` (mm): a joint-j turn of 1 rad moves no point more than R_j."""
    lengths = np.hypot(robot.a, robot.d)
    r: Array = np.cumsum(lengths[::-1])[::-1]
    return np.maximum(r, 1e-9)


def _insertion_axis(robot: Robot) -> Array:
    """World direction of the insertion stage (unit), from two stage positions."""
    z = np.zeros(robot.n)
    lo = float(robot.insertion_limits[0]) if np.isfinite(robot.insertion_limits[0]) else 0.0
    p0 = fk_joints(robot.with_insertion(lo), z)[0]
    p1 = fk_joints(robot.with_insertion(lo + 1.0), z)[0]
    axis: Array = p1 - p0
    return axis


def _point_polyline_distance(p: Array, curve: Array) -> Array:
    """Distance of points ``p (N, 3)`` to the polyline ``curve (M, 3)``, mm: exact (the smallest
    point-segment distance), in the compiled core (``snakeik._core.point_polyline_distance``, groups of
    segments pruned by bounding balls)."""
    out: Array = _core.point_polyline_distance(
        np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(curve, dtype=float)
    )
    return out


def _sample_times(duration: float, rate: float) -> Array:
    """Sample times, s: ``k / rate`` for every grid time before ``duration``, then ``duration`` itself.

    The last interval is the rest of the motion, at most ``1 / rate``; a grid time within
    :data:`END_MERGE` ``/ rate`` of the end is dropped (the last interval is then at most
    ``(1 + END_MERGE) / rate``), so no interval is a rounding-sized sliver.
    """
    if duration <= 0.0:
        return np.zeros(1)
    m = math.ceil(duration * rate - 1e-9)  # intervals: grid times 0 .. m-1, then the end
    if m + 1 > MAX_SAMPLES:
        raise ValueError(
            f"the trajectory lasts {duration:.4g} s: {m + 1} samples at {rate:g} Hz, more than "
            f"MAX_SAMPLES = {MAX_SAMPLES}; use a lower rate"
        )
    grid = np.arange(m, dtype=np.float64) / rate
    if m > 1 and duration - grid[-1] < END_MERGE / rate:
        grid = grid[:-1]
    t: Array = np.append(grid, duration)
    return t


def _fd_scale(q: Array, qd: Array, qdd: Array, t: Array, lim: Array, alim: Array) -> float:
    """Factor by which time must stretch so that sampled velocities/accelerations (divided
    differences of ``q`` at the sample times ``t`` and the analytic ``qd``, ``qdd``) meet the limits."""
    rv = float(np.max(np.abs(qd) / lim)) if len(qd) else 0.0
    ra = float(np.max(np.abs(qdd) / alim)) if len(qdd) else 0.0
    if len(q) >= 2:
        h = np.diff(t)[:, None]
        v = np.diff(q, axis=0) / h
        rv = max(rv, float(np.max(np.abs(v) / lim)))
        if len(q) >= 3:
            # second divided difference: 2 q[t0, t1, t2] = q''(xi) for some xi in [t0, t2]
            a = 2.0 * np.diff(v, axis=0) / (h[1:] + h[:-1])
            ra = max(ra, float(np.max(np.abs(a) / alim)))
    return max(1.0, rv, math.sqrt(ra))


# ----------------------------------------------------------------------------- entry point
def time_parametrize(
    robot: Robot,
    waypoints: ArrayLike,
    *,
    limits: JointLimits | object | None = None,
    rate: float = 1000.0,
    method: str = "auto",
    tol_mm: float = SWEEP_TOL_MM,
    obstacles: ObstaclesLike | None = None,
    link_radius: float = LINK_RADIUS_MM,
    insertion: ArrayLike | None = None,
    insertion_limits: Sequence[float] = INSERTION_LIMITS,
) -> TimedTrajectory:
    """Time-parametrise the joint path through ``waypoints`` and sample it at ``rate``.

    Parameters
    ----------
    robot : Robot
        The chain (its insertion is used unless ``insertion`` is given).
    waypoints : array_like, shape (K, n)
        Configurations, rad; the geometric path is the joint-space straight lines between
        consecutive ones (consecutive repeats are dropped).
    limits : JointLimits or actuator model, optional
        Per-joint limits (default :func:`default_limits`).  A jerk limit is honoured by
        ``"ruckig"`` only.
    rate : float
        Samples per second, Hz (> 0).
    method : {"auto", "toppra", "ruckig"}
        Generator (see the module docstring); ``"auto"``: ruckig when ``limits`` has a jerk
        limit, else toppra.
    tol_mm : float
        Corner blend tolerance, mm (> 0, ``"toppra"``): no point of the chain moves more than
        this off the polyline's sweep, so clearances drop by at most this much.
    obstacles : Spheres or (centers, radii), optional
        Obstacles, mm, for the per-sample clearance (world frame).
    link_radius : float
        Capsule radius of every link, mm.
    insertion : array_like, shape (K,), optional
        Insertion stage position per waypoint, mm (follow plans): an extra axis with
        ``insertion_limits`` (mm/s, mm/s^2, mm/s^3).
    insertion_limits : (float, float, float)
        Stage velocity, acceleration, jerk limits.

    Returns
    -------
    TimedTrajectory
        Starts and ends at rest, the last sample at the exact end of the motion; every sample
        inside the joint limits, every sampled velocity and acceleration within the limits.

    Raises
    ------
    ValueError
        For bad shapes, non-finite values, a waypoint outside ``robot.limits`` or an insertion
        outside ``robot.insertion_limits`` (the first one named: ``waypoints[k] joint j``),
        non-positive limits/rate/tolerance, an unknown method, or a trajectory of more than
        :data:`MAX_SAMPLES` samples.

    Notes
    -----
    Limits are checked before time: the joint limits are a box, so the straight segment
    between two waypoints inside them stays inside, and so do the corner blends (each lies in
    the triangle of its corner); no step between waypoints inside the limits is a motion the
    robot cannot make once timed.  A waypoint outside them is refused rather than clipped
    (clipping would change the path the caller checked).
    """
    robot = check_robot(robot)
    if not isinstance(method, str):
        raise TypeError(f"method must be a str, one of {list(METHODS)}, got {type(method).__name__}")
    check_choice(method, METHODS, "method")
    rate = check_positive(rate, "rate")
    tol = check_positive(tol_mm, "tol_mm")
    rho = check_positive(link_radius, "link_radius", allow_zero=True)
    wp = as_float_array(waypoints, "waypoints")
    if wp.ndim != 2 or wp.shape[1] != robot.n or wp.shape[0] < 1:
        raise ValueError(f"waypoints must have shape (K, {robot.n}) with K >= 1, got shape {wp.shape}")
    check_finite(wp, "waypoints")
    # limits checked before time: a trajectory is never built through a configuration the robot cannot take
    wp = check_in_limits(robot, wp, "waypoints")
    lim = resolve_limits(robot.n, limits)
    spheres = None if obstacles is None else Obstacles.coerce(obstacles, "obstacles")
    weights = _reach_beyond(robot)
    vlim, alim = lim.velocity, lim.acceleration
    jlim = lim.jerk
    ins = None
    if insertion is not None:
        ins = as_float_array(insertion, "insertion").reshape(-1)
        if ins.shape != (wp.shape[0],):
            raise ValueError(
                f"insertion must have shape ({wp.shape[0]},) (one per waypoint), got {ins.shape}"
            )
        check_finite(ins, "insertion", last_axis=False)
        check_insertion_in_limits(robot, ins)
        il = np.asarray(insertion_limits, dtype=float).reshape(-1)
        if il.size != 3 or not np.all(np.isfinite(il)) or (il <= 0).any():
            raise ValueError(f"insertion_limits must be 3 positive numbers, got {list(insertion_limits)}")
        wp = np.hstack([wp, ins[:, None]])
        weights = np.append(weights, 1.0)
        vlim, alim = np.append(vlim, il[0]), np.append(alim, il[1])
        jlim = None if jlim is None else np.append(jlim, il[2])
    if method == "auto":
        method = "ruckig" if jlim is not None else "toppra"
    if method == "ruckig" and jlim is None:
        raise ValueError('method "ruckig" needs a jerk limit (jmax, or limits with jerk)')

    # consecutive waypoints closer than MIN_MOVE_MM (point motion) are one
    keep = [0]
    for i in range(1, len(wp)):
        if float(np.abs(wp[i] - wp[keep[-1]]) @ weights) > MIN_MOVE_MM:
            keep.append(i)
    if len(wp) > 1 and keep[-1] != len(wp) - 1:
        keep[-1] = len(wp) - 1 if len(keep) > 1 else keep[-1]
    wp_unique = wp[keep]
    y = wp_unique * weights  # scaled coordinates, mm
    dof = wp.shape[1]
    profiles: list[_Profile] = []
    if len(y) >= 2:
        if method == "toppra":
            for sec in _blend_sections(y, tol / math.sqrt(dof)):
                try:
                    profiles.append(
                        _toppra_profile(
                            sec, vlim * weights * (1 - TOPP_MARGIN), alim * weights * (1 - TOPP_MARGIN)
                        )
                    )
                except RuntimeError:
                    # TOPP-RA found no profile (a numerically degenerate section): stop at its
                    # via-points instead, rest to rest with a jerk limit far above the others
                    big = alim * weights * FALLBACK_JERK_PER_S
                    for i in range(int(sec.seg.min()), int(sec.seg.max()) + 1):
                        profiles.append(
                            _ruckig_segment(y[i], y[i + 1], i, vlim * weights, alim * weights, big)
                        )
        else:
            assert jlim is not None
            for i in range(len(y) - 1):
                profiles.append(
                    _ruckig_segment(y[i], y[i + 1], i, vlim * weights, alim * weights, jlim * weights)
                )
    raw = sum(p.duration for p in profiles)
    scale = 1.0
    for _ in range(12):
        t = _sample_times(raw * scale, rate)
        Y, Yd, Ydd, where = _sample(profiles, t / scale, y[0])
        Yd, Ydd = Yd / scale, Ydd / scale**2
        q, qd, qdd = Y / weights, Yd / weights, Ydd / weights
        need = _fd_scale(q, qd, qdd, t, vlim * (1 - LIMIT_MARGIN), alim * (1 - LIMIT_MARGIN))
        if need <= 1.0:
            break
        scale *= need * (1.0 + 1e-4)
    else:  # pragma: no cover - the stretch converges in one or two rounds
        raise RuntimeError("time parametrisation could not meet the limits on the samples")
    q[0], q[-1] = wp_unique[0], wp_unique[-1]
    qd[0] = qd[-1] = 0.0
    qdd[0] = qdd[-1] = 0.0
    # the blends stay in the convex hull of their corners, so inside the limits (a box) up to rounding
    q[:, : robot.n] = check_in_limits(robot, q[:, : robot.n], "the sampled trajectory (internal error)")
    joints_of = _joints_function(robot, ins is not None)
    joints = joints_of(q)
    tip = joints[:, -1]
    dev = _deviation(joints_of, tip, Y, where, y, weights, min(tol, SWEEP_TOL_MM))
    if spheres is not None and len(spheres):
        clr = _clearance(joints, spheres, rho)
    else:
        clr = np.full(len(t), np.inf)
    n = robot.n
    return TimedTrajectory(
        t=t,
        q=q[:, :n].copy(),
        qd=qd[:, :n].copy(),
        qdd=qdd[:, :n].copy(),
        tip=tip,
        rate=rate,
        method=method,
        limits=lim,
        waypoints=wp_unique[:, :n].copy(),
        path_deviation_mm=dev,
        clearance_mm=clr,
        tol_mm=tol,
        time_scale=scale if raw > 0 else 1.0,
        insertion=None if ins is None else q[:, n].copy(),
        insertion_d=None if ins is None else qd[:, n].copy(),
        insertion_dd=None if ins is None else qdd[:, n].copy(),
        extras={"generator_duration_s": raw},
    )


@dataclass(frozen=True, eq=False)
class _Where:
    """Where each sample is: polyline segment, on a corner arc, the arc's half-extent (scaled mm)."""

    seg: NDArray[np.intp]
    arc: NDArray[np.bool_]
    ell: Array


def _sample(profiles: list[_Profile], t: Array, y0: Array) -> tuple[Array, Array, Array, _Where]:
    """Concatenated rest-to-rest profiles at generator times ``t``."""
    d = y0.size
    Y = np.tile(y0, (len(t), 1))
    Yd = np.zeros((len(t), d))
    Ydd = np.zeros((len(t), d))
    seg = np.zeros(len(t), dtype=np.intp)
    arc = np.zeros(len(t), dtype=bool)
    ell = np.zeros(len(t))
    if not profiles:
        return Y, Yd, Ydd, _Where(seg, arc, ell)
    ends = np.cumsum([p.duration for p in profiles])
    starts = ends - np.array([p.duration for p in profiles])
    which = np.clip(np.searchsorted(ends, t, side="left"), 0, len(profiles) - 1)
    for i, p in enumerate(profiles):
        sel = np.nonzero(which == i)[0]
        if sel.size:
            local = np.clip(t[sel] - starts[i], 0.0, p.duration)
            Y[sel], Yd[sel], Ydd[sel] = p.evaluate(local)
            seg[sel], arc[sel], ell[sel] = p.piece_of(local)
    return Y, Yd, Ydd, _Where(seg, arc, ell)


def _joints_function(robot: Robot, with_insertion: bool) -> Callable[[Array], Array]:
    """Joint points ``(T, n + 1, 3)`` of configurations (the last column: insertion, mm)."""
    if not with_insertion:
        return lambda q: fk_joints(robot, q)
    base = robot.with_insertion(
        float(robot.insertion_limits[0]) if np.isfinite(robot.insertion_limits[0]) else 0.0
    )
    ins0 = float(base.insertion)
    axis = _insertion_axis(robot)

    def joints(qi: Array) -> Array:
        out: Array = fk_joints(base, qi[:, : robot.n]) + (qi[:, robot.n] - ins0)[:, None, None] * axis
        return out

    return joints


def _deviation(
    joints_of: Callable[[Array], Array],
    tip: Array,
    Y: Array,
    where: _Where,
    y: Array,
    weights: Array,
    tol: float,
) -> Array:
    """Tip distance (mm) of each sample to the geometric path's tip curve.

    A sample on a straight piece lies on its segment (up to rounding): its deviation is the tip
    distance to the projection of its scaled configuration onto the segment.  A sample on a
    corner arc is compared with the tip curve of the polyline within ``ell`` of the corner on
    both sides (points ``tol / 4`` apart in tip motion), as a point-to-polyline distance.
    """
    dev = np.zeros(len(tip))
    if len(y) < 2 or len(tip) == 0:
        return dev
    seg = np.clip(where.seg, 0, len(y) - 2)
    line = ~where.arc
    if line.any():
        a, b = y[seg[line]], y[seg[line] + 1]
        ab = b - a
        w = np.clip(
            np.einsum("ij,ij->i", Y[line] - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1
        )
        proj = a + w[:, None] * ab
        dev[line] = np.linalg.norm(joints_of(proj / weights)[:, -1] - tip[line], axis=1)
    d = y.shape[1]
    for s_ in np.unique(seg[where.arc]):
        sel = np.nonzero(where.arc & (seg == s_))[0]
        c = int(s_) + 1
        ell = float(where.ell[sel].max())
        m = max(2, min(100_000, math.ceil(math.sqrt(d) * ell / (tol / 4.0)) + 1))
        u = np.linspace(0.0, 1.0, m)[:, None]
        before = y[c] + u[::-1] * ell * (y[c - 1] - y[c]) / np.linalg.norm(y[c - 1] - y[c])
        after = y[c] + u[1:] * ell * (y[c + 1] - y[c]) / np.linalg.norm(y[c + 1] - y[c])
        curve = joints_of(np.vstack([before, after]) / weights)[:, -1]
        dev[sel] = _point_polyline_distance(tip[sel], curve)
    return dev


def _clearance(joints: Array, obstacles: Obstacles, rho: float) -> Array:
    """Smallest link clearance per sample, mm: exact for spheres; for a mesh exact wherever its distance
    field's lower bound comes within the field's band, the field's lower bound elsewhere (farther)."""
    from snakeik.model.geometry import capsule_sphere_clearance

    spheres = obstacles.spheres
    out = np.full(len(joints), np.inf)
    if len(spheres):
        for k in range(0, len(joints), 20_000):
            c = capsule_sphere_clearance(joints[k : k + 20_000], spheres.centers, spheres.radii, rho)
            out[k : k + 20_000] = c.min(axis=(-2, -1))
    for mesh in obstacles.meshes:
        clr = mesh.capsule_lower_bound(joints, rho).min(axis=-1)
        near = clr < mesh.field.band_mm - rho
        if near.any():
            clr[near] = mesh.capsule_clearance(joints[near], rho).min(axis=-1)
        out = np.minimum(out, clr)
    return out
