"""Streaming IK for teleoperation: one joint command per tick, never a jump.

:class:`Teleop` turns a stream of tip targets (a haptic device, a tracker) into joint
commands at a fixed rate.  Each :meth:`Teleop.step`:

The tick runs in the compiled core (``cpp/src/teleop.cpp``, ``snakeik._core.Teleop``: one call per tick)
wherever the bound solver does; the same steps in Python serve the other robots (typed twists on 2 and 4
links, ranges wider than a full turn, 2n links with narrow limits).

1. solves the exact IK of the target with ``criterion="closest"`` through a
   :class:`snakeik.ik.Solver` bound once to the robot (for a 2- or 4-link module with full-turn
   ranges a call goes straight to the compiled core; each answer is what :func:`snakeik.solve`
   returns for the target and reference).  The reference is the previous tick's IK
   solution -- the posture the last command is heading for, equal to the last command once it
   has caught up (``reference="goal"``, default) -- or the last command itself
   (``reference="command"``).  Both pick the same branch of the self-motion except while the
   command lags far behind; "command" then asks the solver for a theta1 where the target has no
   branch, and its projection onto the feasible theta1 set costs more (115 against 88 us median
   CPU per tick on the 2-core machine, ``benchmarks/bench_teleop.py``, measured on the plain-float path
   that preceded the compiled core).  An unreachable target gives the
   nearest reachable configuration, and the step says so (``status`` UNREACHABLE, ``error_mm``);
2. moves every joint toward that configuration as fast as the limits allow: a discrete-time
   exact clamp (our own, not ruckig: ruckig's online update costs more per tick than the whole
   IK, and a velocity/acceleration clamp is exact in a few float operations per joint).  With
   ``dt = 1 / rate`` the joint's next velocity is the largest one from which it can still stop
   at the goal (and before a joint limit) under the acceleration limit,
   ``v_stop(e) = a dt (sqrt(1/4 + 2 |e| / (a dt^2)) - 1/2)`` (toward a joint limit the exact discrete
   stopping distance instead, :func:`limit_speed`, so the command never passes the limit), capped by the
   velocity limit, the remaining distance ``|e| / dt`` and ``v +- a dt``.  Velocity feed-forward: where
   the goal moves away along ``e``, its own speed ``(goal - previous goal) / dt`` is added to ``v_stop``,
   so a moving goal is followed without a lag (a smooth 20 mm/s stream within 1e-13 mm instead of
   ~0.13 mm); when the goal stops, the clamp brakes from the joint's speed ``v`` and overshoots by at most
   ``v^2 / 2a + v dt`` before it returns.  So the *finite differences of the commands* never exceed the
   limits: ``|q[k+1] - q[k]| <= v_max dt`` and
   ``|q[k+1] - 2 q[k] + q[k-1]| <= a_max dt^2``;
3. with ``obstacles``, keeps a collision-free way to stop: a command is accepted only if its
   clearance exceeds ``clearance_mm`` plus the distance any point of the chain can travel while
   braking from it (a bound from the reach beyond each joint); otherwise the joints brake along the
   previous command's already-certified braking path (``status`` BLOCKED).  It stops, it does not
   re-route: planning around an organ is :func:`snakeik.motion.plan.plan`'s job.

Limits default to ``ActuatorModel.default()``'s (0.838 rad/s, 40 rad/s^2 per joint; see
:func:`snakeik.motion.timing.default_limits`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import EXACT_TOL_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_float_array, as_joints, check_positive
from snakeik.motion.timing import JointLimits, resolve_limits
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

if TYPE_CHECKING:
    from snakeik.safety.meshes import MeshObstacle

__all__ = ["Teleop", "TeleopStatus", "TeleopStep", "clamp_tick", "limit_speed"]

Array = NDArray[np.float64]


def limit_speed(room: float, adt: float, dt: float) -> float:
    """The largest speed (rad/s) from which braking by ``adt`` (rad/s) per tick of ``dt`` (s) stops within
    ``room`` (rad): the exact discrete stopping distance, not its continuous approximation.

    From speed ``v = adt (m + f)`` (``m`` whole ticks, ``0 <= f < 1``) the clamp brakes through
    ``v, v - adt, ..., v - m adt`` and travels ``dt adt (m + 1) (m / 2 + f)``; the continuous formula
    ``adt (sqrt(1/4 + 2 room / (adt dt)) - 1/2)`` under-counts that by up to ``dt adt / 8`` (5e-6 rad at
    1 kHz and 40 rad/s^2), which let a joint pass its limit by that much.  With ``R = room / (adt dt)``:
    ``m`` is the largest whole number with ``m (m + 1) / 2 <= R`` and ``v = adt (m / 2 + R / (m + 1))``,
    which travels exactly ``room`` (``cpp/src/teleop.cpp`` computes the same).

    Parameters
    ----------
    room : float
        Distance to the joint limit in the direction of motion, rad (negative: none).
    adt : float
        Speed change of one tick, ``a_max dt``, rad/s (> 0).
    dt : float
        Tick, s (> 0).

    Returns
    -------
    float
        The speed, rad/s (0 for no room).
    """
    R = max(room, 0.0) / (adt * dt)
    m = math.floor((math.sqrt(8.0 * R + 1.0) - 1.0) * 0.5)
    if m * (m + 1) * 0.5 > R:
        m -= 1
    elif (m + 1) * (m + 2) * 0.5 <= R:
        m += 1
    return adt * (m * 0.5 + R / (m + 1))


def clamp_tick(
    q: list[float],
    v: list[float],
    goal: list[float],
    prev_goal: list[float],
    vmax: list[float],
    adt: list[float],
    lo: list[float],
    hi: list[float],
    dt: float,
) -> tuple[list[float], list[float], bool]:
    """One tick of the velocity/acceleration clamp toward ``goal`` (the Python tick; ``cpp/src/teleop.cpp``
    is the compiled one): per joint the largest speed from which it still stops at the goal and before its
    limit (:func:`limit_speed`), plus the goal's own speed where it moves away (feed-forward), capped by
    ``vmax`` and changed by at most ``adt`` per tick.

    Returns ``(q, v, limited)``: the new command and velocity (per joint, rad and rad/s; a prismatic
    joint in mm and mm/s alike) and whether some joint did not land on its goal.
    """
    new_q: list[float] = []
    new_v: list[float] = []
    limited = False
    for i in range(len(q)):
        qi, vi, gi = q[i], v[i], goal[i]
        vm, a_dt = vmax[i], adt[i]
        e = gi - qi
        ae = abs(e)
        # largest speed from which the joint still stops at the goal (discrete-time braking) ...
        vs = a_dt * (math.sqrt(0.25 + 2.0 * ae / (a_dt * dt)) - 0.5) if ae > 0.0 else 0.0
        # ... plus the goal's own speed where it moves away along e (velocity feed-forward: a moving
        # goal is tracked without a lag; when it stops, the clamp brakes from there)
        vff = (gi - prev_goal[i]) / dt
        vff = vff if e >= 0.0 else -vff
        if vff > 0.0:
            vs = vs + min(vff, vm)
        vd = min(vm, vs, ae / dt)
        vd = vd if e >= 0.0 else -vd
        # ... and before the joint limit in the direction of motion (none beyond an infinite limit)
        room = (hi[i] - qi) if vd > 0.0 else (qi - lo[i])
        if math.isfinite(room):
            vl = limit_speed(room, a_dt, dt)
            if abs(vd) > vl:
                vd = vl if vd > 0.0 else -vl
        vn = min(max(vd, vi - a_dt), vi + a_dt)
        vn = min(max(vn, -vm), vm)
        if vn != vd:
            limited = True
        qn = qi + vn * dt
        if vn == vd and ae <= vm * dt and abs(vd) * dt >= ae:
            qn = gi  # lands on the goal this tick (the same step, without rounding)
        qn = min(max(qn, lo[i]), hi[i])  # (an ulp past a limit after braking exactly to it)
        new_q.append(qn)
        new_v.append((qn - qi) / dt)
        if abs(qn - gi) > 1e-12:
            limited = True
    return new_q, new_v, limited


def checked_rate(rate: float) -> float:
    """A teleoperation loop's rate, Hz: positive and finite (one-line error naming ``rate``)."""
    value = check_positive(rate, "rate")
    if not math.isfinite(value):
        raise ValueError(f"rate must be finite, got {rate}")
    return value


def start_posture(robot: Robot, q0: ArrayLike | None) -> Array:
    """A teleoperation loop's start configuration (n,), rad: ``q0`` (default zeros), inside the limits."""
    n = robot.n
    q = np.zeros(n) if q0 is None else as_joints(q0, n, "q0").reshape(n)
    lim = np.asarray(robot.limits, dtype=float)
    if np.any(q < lim[:, 0]) or np.any(q > lim[:, 1]):
        raise ValueError(f"q0 must be inside the joint limits {lim.tolist()}, got {q.tolist()}")
    return q


class TeleopStatus(IntEnum):
    """What a :meth:`Teleop.step` did."""

    #: The command is at the target's IK solution.
    TRACKING = 0
    #: Moving toward the target's IK solution, limited by velocity/acceleration.
    MOVING = 1
    #: The target is out of reach: heading for (or at) the nearest reachable configuration.
    UNREACHABLE = 2
    #: The obstacle guard is braking (the next command could not keep a safe way to stop).
    BLOCKED = 3


@dataclass(frozen=True)
class TeleopStep:
    """One tick, as :attr:`Teleop.last` reports it.

    Attributes
    ----------
    q : ndarray, shape (n,)
        The command, rad.
    qd : ndarray, shape (n,)
        Its velocity ``(q - q_prev) * rate``, rad/s.
    goal : ndarray, shape (n,)
        The target's IK solution (nearest reachable configuration when unreachable), rad.
    status : TeleopStatus
    reachable : bool
        The target is within the exact solver's tolerance of the workspace.
    error_mm : float
        Distance from the IK solution's (the goal's) tip to the target, mm (0 when reachable);
        the same as :attr:`goal_error_mm`.
    tip_error_mm : float
        Distance from the *command's* tip to the target, mm: how far the arm is from where it
        is asked to be this tick (large while it is still moving there; NaN before any target).
    """

    q: Array
    qd: Array
    goal: Array
    status: TeleopStatus
    reachable: bool
    error_mm: float
    tip_error_mm: float = math.nan

    @property
    def goal_error_mm(self) -> float:
        """Distance from the goal's (the IK solution's) tip to the target, mm (= :attr:`error_mm`)."""
        return self.error_mm


class Teleop:
    """Streaming exact IK with velocity/acceleration-limited commands.

    Parameters
    ----------
    robot : Robot
        A chain the exact solver supports (the paper's 2- and 4-link modules).
    rate : float
        Ticks per second, Hz (> 0).
    limits : JointLimits or actuator model, optional
        Per-joint velocity (rad/s) and acceleration (rad/s^2) limits (default
        :func:`~snakeik.motion.timing.default_limits`).
    q0 : array_like, shape (n,), optional
        Starting command, rad (default the home posture, all zeros), at rest.
    obstacles : Spheres, Obstacles (spheres and meshes), a scene, or (centers, radii), optional
        Organs, mm, world frame: enables the braking guard (see the module docstring).  A mesh's
        clearance is its distance field's lower bound (``MeshObstacle.field``), so the guard stays safe.
    link_radius : float
        Capsule radius of every link, mm.
    clearance_mm : float
        Clearance the guard keeps, mm (>= 0).
    reference : {"goal", "command"}
        IK reference: the previous tick's IK solution (default) or the last command.

    Examples
    --------
    >>> import snakeik
    >>> from snakeik.motion.teleop import Teleop
    >>> t = Teleop(snakeik.preset("paper-4link"))
    >>> q = t.step([120.0, 5.0, 0.0]); t.status.name
    'MOVING'
    """

    def __init__(
        self,
        robot: Robot,
        rate: float = 1000.0,
        limits: JointLimits | object | None = None,
        q0: ArrayLike | None = None,
        *,
        obstacles: ObstaclesLike | None = None,
        link_radius: float = LINK_RADIUS_MM,
        clearance_mm: float = 0.0,
        reference: str = "goal",
    ) -> None:
        from snakeik.ik.bound_solver import Solver
        from snakeik.ik.exact.model import exact_model, is_long, supports_reason
        from snakeik.model.validate import check_choice

        if not isinstance(reference, str):
            raise TypeError(f"reference must be 'goal' or 'command', got {type(reference).__name__}")
        self.reference = check_choice(reference, ("goal", "command"), "reference")

        self.robot = check_robot(robot)
        self.rate = checked_rate(rate)
        self.dt = 1.0 / self.rate
        self.limits = resolve_limits(self.robot.n, limits)
        if is_long(self.robot):  # 2n links, n >= 3: the 2n-link solver, one target
            reason = supports_reason(self.robot)
            if reason is not None:
                raise ValueError(reason)
            self._m = None
        else:
            self._m = exact_model(self.robot)  # raises ValueError for a robot the exact solver cannot take
        q = start_posture(self.robot, q0)
        lim = np.asarray(self.robot.limits, dtype=float)
        self._lo = lim[:, 0].tolist()
        self._hi = lim[:, 1].tolist()
        self._vmax = self.limits.velocity.tolist()
        self._amax = self.limits.acceleration.tolist()
        self._adt = [a * self.dt for a in self._amax]
        # the exact solver bound once (robot and options checked here, not on every tick)
        # (bounded work with binding limits: docs/motion_in_time.md)
        self._solver = Solver(self.robot, "exact", criterion="closest", tol_mm=EXACT_TOL_MM, bounded=True)
        reach = float(np.sum(np.abs(self.robot.a)) + np.sum(np.abs(self.robot.d)))
        self._far = 1e6 * max(self._m.scale if self._m is not None else reach, 1.0)
        self._spheres = None if obstacles is None else Obstacles.coerce(obstacles, "obstacles")
        from snakeik.motion.cspace import ConfigChecker

        guarded = self._spheres is not None and len(self._spheres) > 0
        g = ConfigChecker.build(
            self.robot, self._spheres if guarded else None, link_radius=link_radius, required_mm=clearance_mm
        )
        # the chain in plain floats: the guard's clearance and the command's tip (tip_error_mm)
        self._dh = list(
            zip(g._a.tolist(), g._d.tolist(), g._ca.tolist(), g._sa.tolist(), g._off.tolist(), strict=True)
        )
        self._base_rows = g._base_rot.tolist()
        self._base_pt_f = g._base_pt.tolist()
        self._guard = g if guarded else None
        self._meshes: tuple[MeshObstacle, ...] = ()
        if self._guard is not None:
            self._reach = self._guard.reach.tolist()
            self._spheres_f = list(zip(g.centers.tolist(), g.radii.tolist(), strict=True))
            self._meshes = g.meshes  # their fields' lower bounds (in the core's tick and below)
            if float(self._guard.clearance(q[None])[0]) <= self._guard.required_mm:
                raise ValueError("q0 collides with the obstacles (clearance below clearance_mm)")
        self._q = q.tolist()
        self._v = [0.0] * self.robot.n
        self._goal = list(self._q)
        self._status = TeleopStatus.TRACKING
        self._reachable = True
        self._error_mm = 0.0
        self._ticks = 0
        self._target_w: tuple[float, float, float] | None = None
        # the tick in the compiled core (cpp/src/teleop.cpp) where the bound solver runs there: the same IK,
        # clamp and guard, one call per tick; otherwise (typed twists or ranges wider than a full turn on 2/4
        # links) the tick below in Python
        self._tick = self._core_tick(q)

    def _core_tick(self, q: Array) -> _core.Teleop | None:
        """The compiled tick (``snakeik._core.Teleop``) at rest at ``q``, or None."""
        from snakeik.ik.exact import native

        core = self._solver._core
        if core is None:
            return None
        robot = self.robot
        if core.long and core.criterion is not None:  # (Teleop asks for "closest" without samples)
            return None
        if core.long:
            kind, short, lim, long = 2, None, None, native.long_model(robot.at_origin())
        else:
            kind = 0 if core.criterion is None else 1
            short, lim, long = (
                native.short_model(robot.at_origin()),
                native.short_limits(robot.at_origin()),
                None,
            )
        guard = self._guard
        centers = guard.centers if guard is not None else np.empty((0, 3))
        radii = guard.radii if guard is not None else np.empty(0)
        required = guard.required_mm if guard is not None else 0.0
        reach = guard.reach if guard is not None else np.zeros(robot.n)
        a, d, ca, sa, off = (np.array(col, dtype=float) for col in zip(*self._dh, strict=True))
        return _core.Teleop(
            kind,
            short,
            lim,
            long,
            self.rate,
            np.ascontiguousarray(self.limits.velocity, dtype=float),
            np.ascontiguousarray(self.limits.acceleration, dtype=float),
            np.asarray(self._lo, dtype=float),
            np.asarray(self._hi, dtype=float),
            self.reference == "goal",
            EXACT_TOL_MM,
            core.steps,
            robot._base_is_identity,
            np.ascontiguousarray(robot.base_pose, dtype=float).reshape(16),
            np.ascontiguousarray(centers, dtype=float).reshape(-1, 3),
            np.ascontiguousarray(radii, dtype=float).reshape(-1),
            float(required),
            np.ascontiguousarray(reach, dtype=float),
            a,
            d,
            ca,
            sa,
            off,
            np.array(self._base_rows, dtype=float).reshape(9),
            np.array(self._base_pt_f, dtype=float),
            np.asarray(q, dtype=float),
            [m.field for m in (guard.meshes if guard is not None else ())],
            float(guard.link_radius if guard is not None else 0.0),
        )

    # ------------------------------------------------------------------ state
    def _state(self) -> tuple[list[float], list[float], list[float]]:
        """(command, velocity, goal) as lists."""
        t = self._tick
        if t is None:
            return self._q, self._v, self._goal
        return t.q, t.v, t.goal

    @property
    def status(self) -> TeleopStatus:
        """What the last tick did (:class:`TeleopStatus`)."""
        return self._status if self._tick is None else TeleopStatus(self._tick.status)

    @property
    def reachable(self) -> bool:
        """The last target is within the exact solver's tolerance of the workspace."""
        return self._reachable if self._tick is None else bool(self._tick.reachable)

    @property
    def error_mm(self) -> float:
        """Distance from the last IK solution's tip to the target, mm (0 when reachable)."""
        return self._error_mm if self._tick is None else float(self._tick.error_mm)

    @property
    def ticks(self) -> int:
        """Ticks since the start or the last :meth:`reset`."""
        return self._ticks if self._tick is None else int(self._tick.ticks)

    @property
    def q(self) -> Array:
        """The last command, rad, shape (n,)."""
        return np.array(self._state()[0])

    @property
    def qd(self) -> Array:
        """Its velocity, rad/s, shape (n,)."""
        return np.array(self._state()[1])

    @property
    def last(self) -> TeleopStep:
        """The last tick as a :class:`TeleopStep`."""
        q, v, goal = self._state()
        return TeleopStep(
            q=np.array(q),
            qd=np.array(v),
            goal=np.array(goal),
            status=self.status,
            reachable=self.reachable,
            error_mm=self.error_mm,
            tip_error_mm=self.tip_error_mm,
        )

    @property
    def goal_error_mm(self) -> float:
        """Distance from the goal's (the last IK solution's) tip to the last target, mm (= :attr:`error_mm`:
        0 when reachable, the distance to the nearest reachable point when not)."""
        return self.error_mm

    @property
    def tip(self) -> Array:
        """Tip of the last command, mm, world frame, shape (3,)."""
        return np.array(self._chain_points(self._state()[0])[-1])

    @property
    def tip_error_mm(self) -> float:
        """Distance from the last command's tip to the last target, mm (NaN before the first step).

        Unlike :attr:`error_mm` (the IK goal's error, 0 for any reachable target) this is how far
        the arm is from where it was asked to be: large while the limited command catches up.
        """
        if self._target_w is None:
            return math.nan
        return math.dist(self._chain_points(self._state()[0])[-1], self._target_w)

    def reset(self, q0: ArrayLike | None = None) -> None:
        """Start again at rest at ``q0`` (default all zeros)."""
        n = self.robot.n
        q = np.zeros(n) if q0 is None else as_joints(q0, n, "q0").reshape(n)
        if any(v < lo or v > hi for v, lo, hi in zip(q.tolist(), self._lo, self._hi, strict=True)):
            raise ValueError("q0 must be inside the joint limits")
        self._q, self._v, self._goal = q.tolist(), [0.0] * n, q.tolist()
        self._status, self._reachable, self._error_mm, self._ticks = TeleopStatus.TRACKING, True, 0.0, 0
        self._target_w = None
        if self._tick is not None:
            self._tick.reset(q)

    # ------------------------------------------------------------------ one tick
    def _target(self, target: object) -> Array:
        """The validated world-frame target, shape (3,), mm (also kept for :attr:`tip_error_mm`)."""
        fresh = False
        if type(target) is np.ndarray and target.shape == (3,) and target.dtype == np.float64:
            x, y, z = target.tolist()
            fresh = target.flags.c_contiguous
        else:
            # as solve() does: booleans, strings and complex numbers are not coordinates (True is not 1 mm);
            # numpy turns [True, 0.0, 0.0] into floats, so a list or tuple is looked at element by element
            if isinstance(target, (list, tuple)) and any(isinstance(v, (bool, np.bool_)) for v in target):
                raise TypeError(f"target must be 3 numbers (x, y, z in mm), got a bool in {target!r:.60}")
            arr = as_float_array(target, "target")  # type: ignore[arg-type]
            if arr.shape != (3,):
                raise ValueError(f"target must have shape (3,) (x, y, z in mm), got shape {arr.shape}")
            x, y, z = arr.tolist()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            raise ValueError(f"target must be finite, got {[x, y, z]}")
        if abs(x) > self._far or abs(y) > self._far or abs(z) > self._far:
            raise ValueError(f"target coordinates beyond {self._far:g} mm, got {[x, y, z]}")
        self._target_w = (x, y, z)
        # a contiguous float64 array goes to the tick as it is (the tick only reads it: no copy per tick)
        return target if fresh else np.array((x, y, z))  # type: ignore[return-value]

    def _ik(self, target_w: Array) -> tuple[list[float], float]:
        """(goal configuration, tip error mm) for a world-frame target ``(3,)`` mm."""
        ref = self._goal if self.reference == "goal" else self._q
        res = self._solver(target_w, reference=np.array(ref))
        return res.q.tolist(), float(res.error_mm)

    def step(self, target_xyz: ArrayLike) -> Array:
        """The next command for ``target_xyz`` (mm, world frame).

        Parameters
        ----------
        target_xyz : array_like, shape (3,)
            Tip target, mm.

        Returns
        -------
        q : ndarray, shape (n,)
            Joint command, rad; :attr:`status`, :attr:`reachable`, :attr:`error_mm` and
            :attr:`last` describe the tick.

        Raises
        ------
        ValueError, TypeError
            For a target that is not 3 finite numbers (a bool is not a number: ``TypeError``).
        """
        target = self._target(target_xyz)
        if self._tick is not None:
            return self._tick.step(target)
        goal, err = self._ik(target)
        reachable = err <= EXACT_TOL_MM
        q, v = self._q, self._v
        new_q, new_v, limited = clamp_tick(
            q, v, goal, self._goal, self._vmax, self._adt, self._lo, self._hi, self.dt
        )
        blocked = False
        if self._guard is not None and not self._safe(new_q, new_v):
            blocked = True
            new_q, new_v = self._brake(q, v)
        self._q, self._v, self._goal = new_q, new_v, goal
        self._reachable = reachable
        self._error_mm = 0.0 if reachable else err
        if blocked:
            self._status = TeleopStatus.BLOCKED
        elif not reachable:
            self._status = TeleopStatus.UNREACHABLE
        else:
            self._status = TeleopStatus.MOVING if limited else TeleopStatus.TRACKING
        self._ticks += 1
        return np.array(new_q)

    # ------------------------------------------------------------------ obstacle guard
    def _stop_motion(self, v: list[float]) -> float:
        """Upper bound (mm) on how far any point of the chain moves while braking from speeds ``v``."""
        d = 0.0
        dt = self.dt
        for vi, am, r in zip(v, self._amax, self._reach, strict=True):
            d += (vi * vi / (2.0 * am) + abs(vi) * dt) * r
        return d

    def _chain_points(self, q: list[float]) -> list[tuple[float, float, float]]:
        """Joint points (base point first, tip last) of one configuration, mm, world frame, in plain
        floats (the chain of :class:`~snakeik.motion.cspace.ConfigChecker`, Eq. 14's DH frames)."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._base_rows
        px, py, pz = self._base_pt_f
        pts = [(px, py, pz)]
        cos, sin = math.cos, math.sin
        for qi, (a, d, ca, sa, off) in zip(q, self._dh, strict=True):
            c, s = cos(qi + off), sin(qi + off)
            # new x = c x + s y, new y = -s x + c y (columns of R), origin += a new_x + d z
            nx0, nx1, nx2 = c * r00 + s * r01, c * r10 + s * r11, c * r20 + s * r21
            ny0, ny1, ny2 = -s * r00 + c * r01, -s * r10 + c * r11, -s * r20 + c * r21
            px, py, pz = px + a * nx0 + d * r02, py + a * nx1 + d * r12, pz + a * nx2 + d * r22
            pts.append((px, py, pz))
            r00, r10, r20 = nx0, nx1, nx2
            r01, r11, r21 = ca * ny0 + sa * r02, ca * ny1 + sa * r12, ca * ny2 + sa * r22
            r02, r12, r22 = -sa * ny0 + ca * r02, -sa * ny1 + ca * r12, -sa * ny2 + ca * r22
        return pts

    def clearance_mm(self, q: list[float]) -> float:
        """Minimum capsule clearance of one configuration, mm, in plain floats (the guard's test;
        the same chain and capsules as :class:`~snakeik.motion.cspace.ConfigChecker`)."""
        if self._guard is None:
            return math.inf
        pts = self._chain_points(q)
        best = math.inf
        for (ax, ay, az), (bx, by, bz) in itertools.pairwise(pts):
            ux, uy, uz = bx - ax, by - ay, bz - az
            L2 = ux * ux + uy * uy + uz * uz
            for (cx, cy, cz), r in self._spheres_f:
                wx, wy, wz = cx - ax, cy - ay, cz - az
                t = (wx * ux + wy * uy + wz * uz) / L2 if L2 > 0.0 else 0.0
                t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                dx, dy, dz = wx - t * ux, wy - t * uy, wz - t * uz
                dist = math.sqrt(dx * dx + dy * dy + dz * dz) - r
                if dist < best:
                    best = dist
        for mesh in self._meshes:  # the distance fields' lower bounds, as in the core's tick
            best = min(best, float(mesh.capsule_lower_bound(np.array(pts), self._guard.link_radius).min()))
        return best

    def _safe(self, q: list[float], v: list[float]) -> bool:
        assert self._guard is not None
        return self.clearance_mm(q) > self._guard.required_mm + self._stop_motion(v)

    def _brake(self, q: list[float], v: list[float]) -> tuple[list[float], list[float]]:
        """One step of maximal braking from the previous command (its braking path is certified)."""
        dt = self.dt
        nq, nv = [], []
        for qi, vi, adt in zip(q, v, self._adt, strict=True):
            vn = vi - adt if vi > adt else (vi + adt if vi < -adt else 0.0)
            nq.append(qi + vn * dt)
            nv.append(vn)
        return nq, nv
