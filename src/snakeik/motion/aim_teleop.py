"""Streaming IK that keeps the tool aimed: :class:`AimTeleop` (issue #25, "keeping aim").

Each tick takes a tip target and a tool direction -- given, or toward a fixed ``lesion`` -- and solves the
exact position + pointing IK closest to the previous solution (:func:`snakeik.ik.aim.solve_aim`, with the
insertion stage as a joint by default), then moves every joint, the stage included, toward that pose as
fast as its velocity and acceleration limits allow (the clamp of :class:`snakeik.motion.Teleop`,
:func:`~snakeik.motion.teleop.clamp_tick`: the commands' finite differences never exceed the limits).  A
target the tool cannot reach with that direction gives the nearest pose the solver finds (status
``UNREACHABLE``, with its position and angle errors).  Lengths mm, angles rad, times s.

The tick runs in Python around the compiled aim solver (one solve per tick: tens of microseconds on the
paper's module, see ``benchmarks/results/aim.md``); :class:`snakeik.motion.Teleop` is the compiled
position-only tick.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.aim import aim_reason, solve_aim
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import EXACT_TOL_MM
from snakeik.model.validate import as_points, check_positive
from snakeik.motion.teleop import TeleopStatus, checked_rate, clamp_tick, start_posture
from snakeik.motion.timing import INSERTION_LIMITS, JointLimits, resolve_limits

__all__ = ["AimTeleop"]

Array = NDArray[np.float64]

#: Aimed at or below this angle between the tool axis and the direction asked for, rad.
AIM_TELEOP_TOL_RAD = 1e-6


class AimTeleop:
    """Teleoperation that keeps the tool pointing: a tip target and a direction per tick.

    Parameters
    ----------
    robot : Robot
        A lead module the aim solver takes (4 links, or 2n >= 6 links; :func:`snakeik.ik.aim.solve_aim`);
        its ``insertion`` is the stage's start and ``insertion_limits`` bound it.
    rate : float
        Ticks per second, Hz.
    limits : JointLimits, optional
        Joint velocity and acceleration limits (default :func:`snakeik.motion.timing.default_limits`).
    q0 : array_like, shape (n,), optional
        Start configuration (at rest), rad, inside the joint limits; default zeros.
    lesion : array_like, shape (3,), optional
        A point to keep pointing at, mm (world frame): each tick's direction is from the target to it.
        Without it every :meth:`step` gives the direction.
    insertion : bool
        Move the stage as a joint (default); False keeps it at ``robot.insertion``.
    stage_limits : (float, float)
        The stage's velocity (mm/s) and acceleration (mm/s^2) limits (default those of a follow plan,
        :data:`snakeik.motion.timing.INSERTION_LIMITS`).

    Examples
    --------
    >>> import numpy as np, snakeik
    >>> robot = snakeik.preset("paper-4link").with_insertion(0.0)
    >>> tele = AimTeleop(robot, lesion=[120.0, 10.0, -20.0])
    >>> q = tele.step([90.0, 20.0, -10.0])  # one tick toward that tip, pointing at the lesion
    >>> q.shape, tele.status in tuple(snakeik.motion.TeleopStatus)
    ((4,), True)
    """

    def __init__(
        self,
        robot: Robot,
        rate: float = 1000.0,
        limits: JointLimits | object | None = None,
        q0: ArrayLike | None = None,
        *,
        lesion: ArrayLike | None = None,
        insertion: bool = True,
        stage_limits: tuple[float, float] = (INSERTION_LIMITS[0], INSERTION_LIMITS[1]),
    ) -> None:
        self.robot = check_robot(robot)
        reason = aim_reason(self.robot)
        if reason is not None:
            raise ValueError(reason)
        if not isinstance(insertion, (bool, np.bool_)):
            raise ValueError(f"insertion must be True or False, got {insertion!r}")
        self.insertion_solved = bool(insertion)
        self.rate = checked_rate(rate)
        self.dt = 1.0 / self.rate
        self.limits = resolve_limits(self.robot.n, limits)
        vs = check_positive(stage_limits[0], "stage_limits[0] (velocity, mm/s)")
        a_s = check_positive(stage_limits[1], "stage_limits[1] (acceleration, mm/s^2)")
        q = start_posture(self.robot, q0)
        lim = np.asarray(self.robot.limits, dtype=float)
        s0 = float(self.robot.insertion)
        ins_lo, ins_hi = (float(v) for v in self.robot.insertion_limits)
        self.lesion: Array | None = None
        if lesion is not None:
            p = as_points(lesion, "lesion")
            if p.shape != (3,):
                raise ValueError(
                    f"lesion must be one point of shape (3,) (x, y, z in mm), got shape {p.shape}"
                )
            self.lesion = np.array(p, dtype=float)
        # the stage is the last joint of the clamp (fixed: a zero-width range)
        self._lo = [*lim[:, 0].tolist(), ins_lo if insertion else s0]
        self._hi = [*lim[:, 1].tolist(), ins_hi if insertion else s0]
        self._vmax = [*self.limits.velocity.tolist(), vs]
        self._adt = [*(a * self.dt for a in self.limits.acceleration.tolist()), a_s * self.dt]
        self._q = [*q.tolist(), s0]
        self._v = [0.0] * (self.robot.n + 1)
        self._goal = list(self._q)
        self._status = TeleopStatus.TRACKING
        self._reachable = True
        self._error_mm = 0.0
        self._error_rad = 0.0
        self._ticks = 0

    # ------------------------------------------------------------------ state
    @property
    def q(self) -> Array:
        """The last joint command, shape (n,), rad."""
        return np.array(self._q[:-1])

    @property
    def insertion(self) -> float:
        """The last stage command, mm."""
        return float(self._q[-1])

    @property
    def qd(self) -> Array:
        """Its joint velocity, shape (n,), rad/s."""
        return np.array(self._v[:-1])

    @property
    def insertion_d(self) -> float:
        """The stage velocity, mm/s."""
        return float(self._v[-1])

    @property
    def status(self) -> TeleopStatus:
        """What the last tick did (:class:`~snakeik.motion.teleop.TeleopStatus`)."""
        return self._status

    @property
    def reachable(self) -> bool:
        """Whether the last target was reached with its direction (within 1e-6 mm and 1e-6 rad)."""
        return self._reachable

    @property
    def error_mm(self) -> float:
        """The last IK solution's tip error, mm (0 when reachable)."""
        return self._error_mm

    @property
    def error_rad(self) -> float:
        """The last IK solution's angle error, rad (0 when reachable)."""
        return self._error_rad

    @property
    def ticks(self) -> int:
        """Ticks since the start."""
        return self._ticks

    # ------------------------------------------------------------------ the tick
    def _direction(self, target: Array, direction: ArrayLike | None) -> Array:
        if direction is None:
            if self.lesion is None:
                raise ValueError("direction is needed (the AimTeleop has no lesion to point at)")
            d = self.lesion - target
            what = "the target is at the lesion: no direction to point along"
        else:
            d = as_points(direction, "direction")
            if d.shape != (3,):
                raise ValueError(f"direction must have shape (3,), got shape {d.shape}")
            what = "direction must not be the zero vector"
        norm = float(np.linalg.norm(d))
        if not norm > 0.0:
            raise ValueError(what)
        return np.asarray(d / norm, dtype=float)

    def step(self, target_xyz: ArrayLike, direction: ArrayLike | None = None) -> Array:
        """The next command for a tip target (mm) and a tool direction (toward the lesion if omitted).

        Parameters
        ----------
        target_xyz : array_like, shape (3,)
            Tip target, mm, world frame.
        direction : array_like, shape (3,), optional
            Tool axis, world frame (normalised here); default: from the target to ``lesion``.

        Returns
        -------
        q : ndarray, shape (n,)
            Joint command, rad; :attr:`insertion` is the stage command, :attr:`status`,
            :attr:`reachable`, :attr:`error_mm` and :attr:`error_rad` describe the tick.

        Raises
        ------
        ValueError
            A target or direction that is not 3 finite numbers, a zero direction, a target at the lesion.
        """
        target = as_points(target_xyz, "target")
        if target.shape != (3,):
            raise ValueError(f"target must have shape (3,) (x, y, z in mm), got shape {target.shape}")
        d = self._direction(target, direction)
        n = self.robot.n
        res = solve_aim(
            self.robot,
            target,
            d,
            insertion=self.insertion_solved,
            reference=np.array(self._goal[:-1]),
            reference_insertion=self._goal[-1] if self.insertion_solved else None,
        )
        goal = np.asarray(res.q, dtype=float).reshape(n).tolist()
        goal.append(float(res.insertion) if self.insertion_solved else self._goal[-1])
        err_mm, err_rad = float(res.error_mm), float(res.error_rad)
        reachable = err_mm <= EXACT_TOL_MM and err_rad <= AIM_TELEOP_TOL_RAD
        new_q, new_v, limited = clamp_tick(
            self._q, self._v, goal, self._goal, self._vmax, self._adt, self._lo, self._hi, self.dt
        )
        self._q, self._v, self._goal = new_q, new_v, goal
        self._reachable = reachable
        self._error_mm = 0.0 if reachable else err_mm
        self._error_rad = 0.0 if reachable else err_rad
        if not reachable:
            self._status = TeleopStatus.UNREACHABLE
        else:
            self._status = TeleopStatus.MOVING if limited else TeleopStatus.TRACKING
        self._ticks += 1
        return np.array(new_q[:-1])
