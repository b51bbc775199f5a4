"""The viewer's logic, without a browser: take a target (or a slider value), return what to draw.

:class:`ViewerSession` holds the robot, its scene and the user's choices (method,
criterion, branch, ghost fan); each ``set_*`` call validates its value
(:mod:`snakeik.viewer.validate`), solves, checks collisions and returns a
:class:`View` -- the joint points, which links collide, the status, the error (mm),
the solve time (µs), the minimum clearance (mm), the joint angles, the exact
feasible theta1 intervals and the ghost postures.  The viser wiring
(:mod:`snakeik.viewer.app`) only turns a :class:`View` into scene updates, and
the benchmark (``benchmarks/bench_viewer.py``) times this class directly.

A robot longer than one lead module (the ``snake-<n>module`` presets) is solved
the way follow-the-lead solves it: a method that cannot take the whole chain is
given the last 4-link module (the lead), on the base pose the body gives it;
the body behind keeps its angles.  Lengths mm, angles rad.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.bound_solver import Solver
from snakeik.ik.exact import feasible_theta1_intervals, self_motion
from snakeik.ik.redundancy import CRITERIA, joint_distance
from snakeik.ik.registry import method_info, methods, solve
from snakeik.ik.result import IKResult, Status
from snakeik.model.files import atomic_write
from snakeik.model.kinematics import fk, fk_frames, fk_joints
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LINK_RADIUS_MM
from snakeik.model.validate import as_joints
from snakeik.safety.collision import check_collisions
from snakeik.safety.obstacles import Obstacles, Spheres
from snakeik.viewer.results import Playback, ViewerInput, check_playback
from snakeik.viewer.validate import (
    RefusedValue,
    check_choice,
    check_direction,
    check_number,
    check_target,
    target_bound_mm,
)

__all__ = ["BRANCHES", "GHOST_POSTURES", "View", "ViewerSession"]

#: Branch choices: the criterion's pick, or one of the four branches of a 4-link module.
BRANCHES = ("auto", "1", "2", "3", "4")
#: Most ghost postures drawn for the self-motion fan.
GHOST_POSTURES = 16
#: theta1 samples of the self-motion behind the slider and the ghost fan (end points exact).
FAMILY_SAMPLES = 720
#: Links of the lead module a snake's target is solved with.
LEAD_LINKS = 4


@dataclass(frozen=True, eq=False)
class View:
    """Everything the page shows for one configuration.

    Attributes
    ----------
    q : ndarray, shape (n,)
        Joint angles of the whole robot, rad.
    insertion : float
        Stage position, mm.
    joints_mm : ndarray, shape (n + 1, 3)
        Joint points (capsule end points), mm, world frame.
    frames : ndarray, shape (n + 1, 4, 4)
        Joint frames (world; translations mm).
    link_collides : ndarray of bool, shape (n,)
        Link capsule touches an organ (drawn red).
    min_clearance_mm : float
        Smallest capsule-organ clearance, mm (``inf`` without organs).
    target : ndarray, shape (3,) or None
        The requested tip point, mm.
    tip : ndarray, shape (3,)
        The tip of ``q``, mm.
    error_mm : float
        ``|tip - target|``, mm (0 without a target).
    status : str
        ``Status`` name of the IK result (``"SET"`` for a configuration set from code
        or playback).
    reached : bool
    solve_us : float
        Time of the IK call, µs (0 when nothing was solved).
    method : str
    nearest_point : ndarray, shape (3,) or None
        Nearest reachable point for an unreachable target, mm.
    intervals : ndarray, shape (k, 2)
        Exact feasible theta1 intervals of the lead (rad), empty where not exact.
    theta1 : float or None
        The lead's joint-1 angle, rad (the self-motion parameter).
    branch : int or None
        The branch (1-4) of the current posture, where known.
    ghosts_mm : ndarray, shape (g, n + 1, 3)
        Joint points of the ghost postures (self-motion fan), mm.
    lead_start : int
        First joint solved by IK (0, or ``n - 4`` for a snake).
    direction : ndarray, shape (3,) or None
        The tool direction asked for when aiming (unit, world frame), else None.
    error_rad : float
        Angle between the tool axis and ``direction``, rad (0 when not aiming).
    message : str
        A note for the page (a refused value, a method that cannot solve the robot).
    """

    q: NDArray[np.float64]
    insertion: float
    joints_mm: NDArray[np.float64]
    frames: NDArray[np.float64]
    link_collides: NDArray[np.bool_]
    min_clearance_mm: float
    target: NDArray[np.float64] | None
    tip: NDArray[np.float64]
    error_mm: float
    status: str
    reached: bool
    solve_us: float
    method: str
    nearest_point: NDArray[np.float64] | None = None
    intervals: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 2)))
    theta1: float | None = None
    branch: int | None = None
    ghosts_mm: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0, 3)))
    lead_start: int = 0
    direction: NDArray[np.float64] | None = None
    error_rad: float = 0.0
    message: str = ""

    def as_dict(self) -> dict[str, object]:
        """Plain-Python numbers and lists (JSON-ready; ``inf`` clearance as ``None``)."""
        clr = self.min_clearance_mm
        return {
            "q": self.q.tolist(),
            "insertion_mm": self.insertion,
            "target": None if self.target is None else self.target.tolist(),
            "tip": self.tip.tolist(),
            "error_mm": self.error_mm,
            "status": self.status,
            "reached": self.reached,
            "solve_us": self.solve_us,
            "method": self.method,
            "min_clearance_mm": clr if math.isfinite(clr) else None,
            "colliding_links": [int(i) + 1 for i in np.flatnonzero(self.link_collides)],
            "nearest_point": None if self.nearest_point is None else self.nearest_point.tolist(),
            "intervals": self.intervals.tolist(),
            "theta1": self.theta1,
            "branch": self.branch,
            "ghosts": int(self.ghosts_mm.shape[0]),
            "direction": None if self.direction is None else self.direction.tolist(),
            "error_rad": self.error_rad,
            "message": self.message,
        }


@dataclass(frozen=True, eq=False)
class _Family:
    """The sampled self-motion of one target for one chain (cached until the target changes)."""

    key: bytes
    theta1: NDArray[np.float64]
    q: NDArray[np.float64]  # (s, b, 4)
    valid: NDArray[np.bool_]  # (s, b)


class ViewerSession:
    """The viewer's state and logic, testable without a browser.

    Parameters
    ----------
    robot : Robot
        The robot shown.
    obstacles : Spheres, Obstacles (spheres and meshes) or (centers, radii), optional
        Organs, mm.
    link_radius : float
        Capsule radius of every link, mm (the collision checker's).
    lines : sequence of array_like, each shape (k, 3)
        Polylines drawn (lumen centre-lines, paths), mm.
    via_points : array_like, shape (v, 3), optional
        Points drawn as markers, mm.
    playback : Playback, optional
        A motion to play.
    q : array_like, shape (n,), optional
        Start configuration, rad (default zeros).

    Examples
    --------
    >>> import snakeik
    >>> from snakeik.viewer.session import ViewerSession
    >>> s = ViewerSession(snakeik.preset("paper-4link"))
    >>> v = s.set_target([60.0, 20.0, 10.0])
    >>> v.reached, v.error_mm < 1e-6
    (True, True)
    """

    def __init__(
        self,
        robot: Robot,
        obstacles: Spheres | Obstacles | tuple[ArrayLike, ArrayLike] | None = None,
        *,
        link_radius: float = LINK_RADIUS_MM,
        lines: Sequence[ArrayLike] = (),
        via_points: ArrayLike | None = None,
        playback: Playback | None = None,
        q: ArrayLike | None = None,
        name: str = "",
    ) -> None:
        if not isinstance(robot, Robot):
            raise TypeError(f"robot must be a Robot, got {type(robot).__name__}")
        self.robot = robot
        self.obstacles = Obstacles.coerce(
            Spheres(np.empty((0, 3)), np.empty(0)) if obstacles is None else obstacles
        )
        self.link_radius = check_number(link_radius, "link_radius", 0.0, 1e6)
        self.lines = tuple(np.asarray(line, dtype=float).reshape(-1, 3) for line in lines)
        self.via_points = (
            np.empty((0, 3)) if via_points is None else np.asarray(via_points, float).reshape(-1, 3)
        )
        self._playback: Playback | None = None
        self.playback = playback  # checked against the robot (limits, jumps): see the property
        self.name = name or robot.name
        self.insertion = float(robot.insertion)
        self.q = np.zeros(robot.n) if q is None else as_joints(q, robot.n, "q").astype(float).copy()
        self.target: NDArray[np.float64] | None = None
        self.method = "exact"
        self.criterion = "closest"
        self.branch = "auto"
        self.ghosts = False
        #: a snake's IK moves its lead module only (the exact self-motion is the lead's)
        self.lead_only = False
        #: aiming the tool (docs/aiming.md): the unit direction its axis must point along, or None
        self.direction: NDArray[np.float64] | None = None
        self._family: _Family | None = None
        self._lead_cache: tuple[bytes, Robot] | None = None
        #: (chain, method, options but the reference, the bound solver) of the last solve
        self._ik: tuple[Robot, str, dict[str, object], Solver] | None = None
        self._now_cache: tuple[float, Robot] | None = None  # (insertion, the robot there): robot_now
        base_point = fk_joints(robot, np.zeros(robot.n))[0]
        self.target_bound_mm = target_bound_mm(float(np.sum(np.hypot(robot.a, robot.d))), base_point)
        self._chains = self._method_chains()
        self.methods = tuple(self._chains)
        if not self.methods:
            raise ValueError(f"no registered IK method can solve robot {robot.name!r} or its lead module")
        if "exact" not in self._chains:
            self.method = self.methods[0]
        self.view = self.set_q(self.q)

    @property
    def playback(self) -> Playback | None:
        """The motion the player plays (None: nothing loaded)."""
        return self._playback

    @playback.setter
    def playback(self, pb: Playback | None) -> None:
        # limits checked before the player moves anything: joint values outside the robot's limits and
        # jumps it cannot make are refused (snakeik.viewer.results.check_playback)
        self._playback = None if pb is None else check_playback(pb, self.robot)

    @classmethod
    def from_input(cls, vi: ViewerInput) -> ViewerSession:
        """A session for what :func:`snakeik.viewer.results.load_input` read."""
        q0 = None if vi.playback is None else vi.playback.q[0]
        s = cls(
            vi.robot,
            vi.obstacles,
            link_radius=vi.link_radius,
            lines=vi.lines,
            via_points=vi.via_points,
            playback=vi.playback,
            q=q0,
            name=vi.name,
        )
        if vi.playback is not None:
            s.view = s.playback_at(float(vi.playback.t[0]))
        else:  # something solved to look at: the first via-point, else the tip as loaded
            first = vi.via_points[0] if len(vi.via_points) else s.view.tip
            s.set_target(first)  # the first solve imports the solver: solve again for a true time
            s.q = q0 if q0 is not None else np.zeros(s.robot.n)
            s.set_target(first)
        return s

    # ------------------------------------------------------------------ methods and chains
    def _method_chains(self) -> dict[str, tuple[bool, bool]]:
        """Registered methods that can solve this robot -> (whole chain, lead module) supported."""
        out: dict[str, tuple[bool, bool]] = {}
        n = self.robot.n
        q_probe = np.full(n, 0.1)
        probe = fk(self.robot, q_probe)
        lead = None
        if n > LEAD_LINKS:
            lead = self.robot.sub_chain(n - LEAD_LINKS, n).with_base(
                fk_frames(self.robot, q_probe)[n - LEAD_LINKS]
            )
        for name in methods():
            ok = [False, False]
            for k, chain in enumerate((self.robot, lead)):
                if chain is None:
                    continue
                try:
                    solve(chain, probe, method=name, **self._probe_options(name))
                    ok[k] = True
                except (ValueError, TypeError, NotImplementedError):
                    pass
            if any(ok):
                out[name] = (ok[0], ok[1])
        return out

    def _start(self) -> int:
        """First joint the current method moves: 0 (the whole chain) or ``n - 4`` (the lead)."""
        whole, lead = self._chains[self.method]
        return self.robot.n - LEAD_LINKS if lead and (self.lead_only or not whole) else 0

    @staticmethod
    def _probe_options(name: str) -> dict[str, object]:
        return {"max_iterations": 1} if "max_iterations" in method_info(name).option_names else {}

    def _lead_chain(self) -> tuple[Robot, int]:
        """The chain IK solves for the current method, on the base pose the body gives it."""
        start = self._start()
        if start == 0:
            return self.robot_now(), 0
        key = self.q[:start].tobytes() + np.float64(self.insertion).tobytes()
        if self._lead_cache is None or self._lead_cache[0] != key:
            T = fk_frames(self.robot_now(), self.q)[start]
            self._lead_cache = (key, self.robot.sub_chain(start, self.robot.n).with_base(T))
        return self._lead_cache[1], start

    def robot_now(self) -> Robot:
        """The robot at the current stage position."""
        if self.insertion == float(self.robot.insertion):
            return self.robot
        # the same Robot while the stage stays put, so the bound solver of the chain is kept
        if self._now_cache is None or self._now_cache[0] != self.insertion:
            self._now_cache = (self.insertion, self.robot.with_insertion(self.insertion))
        return self._now_cache[1]

    def exact_available(self) -> bool:
        """The current method is the exact solver on a 2- or 4-link chain (slider, branches, ghosts).

        The self-motion family (:func:`snakeik.ik.exact.self_motion`) is that of one lead module.
        """
        if self.method != "exact" or "exact" not in self._chains:
            return False
        return self.robot.n - self._start() in (2, LEAD_LINKS)

    # ------------------------------------------------------------------ choices
    def set_method(self, name: object) -> View:
        """Choose the IK method (one of :attr:`methods`) and re-solve the current target."""
        self.method = check_choice(name, self.methods, "method")
        if not self._chains[self.method][1]:
            self.lead_only = False
        self._family = None
        return self._resolve()

    def set_criterion(self, name: object) -> View:
        """Choose the exact solver's redundancy criterion (closest / limits / clearance)."""
        crit = check_choice(name, CRITERIA, "criterion")
        if crit == "clearance" and len(self.obstacles) == 0:
            raise RefusedValue('criterion "clearance" needs organs in the scene; this scene has none')
        self.criterion = crit
        return self._resolve()

    def set_branch(self, name: object) -> View:
        """Choose the branch (``"auto"``, or one of ``"1"`` to ``"4"``) of the exact solution family."""
        self.branch = check_choice(name, BRANCHES, "branch")
        return self._resolve()

    def set_ghosts(self, on: object) -> View:
        """Draw (or not) the ghost fan of self-motion postures."""
        if not isinstance(on, (bool, np.bool_)):
            raise RefusedValue(f"ghosts must be true or false, got {on!r:.40}")
        self.ghosts = bool(on)
        return self._resolve()

    def set_lead_only(self, on: object) -> View:
        """Solve with the last 4-link module only, the body keeping its angles (more than 4 links)."""
        if not isinstance(on, (bool, np.bool_)):
            raise RefusedValue(f"lead only must be true or false, got {on!r:.40}")
        if on and self.robot.n <= LEAD_LINKS:
            raise RefusedValue(f"robot {self.robot.name} has no body behind a lead module")
        if on and not self._chains[self.method][1]:
            raise RefusedValue(f"method {self.method} cannot solve the lead module alone")
        self.lead_only = bool(on)
        self._family = None
        return self._resolve()

    def _resolve(self) -> View:
        if self.target is None:
            self.view = self._view(status="SET", reached=True, solve_us=0.0)
            return self.view
        return self.set_target(self.target)

    # ------------------------------------------------------------------ the interactive loop
    def set_target(self, value: object) -> View:
        """Solve for a new tip target (validated: three finite numbers within the scene bound, mm; a bool
        is not a number, as in :func:`snakeik.solve`)."""
        target = check_target(value, self.target_bound_mm)
        self.target = target
        if self.direction is not None:
            return self._aim(target, self.direction)
        chain, start = self._lead_chain()
        opts = self._options(chain, start)
        ik = self._bound_solver(chain, opts)
        t0 = time.perf_counter()
        if ik is None:
            res = solve(chain, target, method=self.method, **opts)
        else:
            res = ik(target, reference=self.q[start:] if "reference" in opts else None)
        solve_us = (time.perf_counter() - t0) * 1e6
        q_lead = np.asarray(res.q, dtype=float).reshape(-1)
        if not np.all(np.isfinite(q_lead)):
            self.view = self._view(
                status=Status(int(res.status)).name,
                reached=False,
                solve_us=solve_us,
                message=f"method {self.method} returned no finite configuration",
            )
            return self.view
        family = None
        if self.exact_available() and (self.ghosts or self.branch != "auto"):
            family = self._family_of(chain, target)
            if self.branch != "auto" and bool(res.success):
                q_lead = self._pick(family, float(q_lead[0]), q_lead, int(self.branch) - 1)
        self.q = self.q.copy()
        self.q[start:] = q_lead
        nearest = None if bool(res.success) else np.asarray(res.extras.get("nearest_point", res.tip), float)
        self.view = self._view(
            res, solve_us=solve_us, chain=chain, start=start, family=family, nearest=nearest
        )
        return self.view

    def set_direction(self, value: object) -> View:
        """Aim the tool along ``value`` (three numbers, normalised; world frame), or stop aiming (None).

        While aiming, every target is solved for its position and this direction with the insertion stage
        as a joint (:func:`snakeik.ik.aim.solve_aim`, closest to the pose shown), on robots the aim solver
        takes (4-link and 2n-link lead modules).
        """
        if value is None:
            self.direction = None
            return self._resolve()
        from snakeik.ik.aim import aim_reason

        reason = aim_reason(self.robot)
        if reason is not None:
            raise RefusedValue(f"aiming is not available for this robot: {reason}")
        self.direction = check_direction(value)
        return self._resolve()

    def _aim(self, target: NDArray[np.float64], direction: NDArray[np.float64]) -> View:
        from snakeik.ik.aim import solve_aim

        t0 = time.perf_counter()
        res = solve_aim(
            self.robot,
            target,
            direction,
            reference=self.q,
            reference_insertion=self.insertion,
            obstacles=self.obstacles if len(self.obstacles) else None,
            link_radius=self.link_radius,
        )
        solve_us = (time.perf_counter() - t0) * 1e6
        self.q = np.asarray(res.q, dtype=float).reshape(self.robot.n).copy()
        self.insertion = float(res.insertion)
        reached = bool(res.success)
        miss = f"aim missed: {float(res.error_mm):.3g} mm, {float(res.error_rad):.3g} rad"
        v = self._view(
            status=Status(int(res.status)).name,
            reached=reached,
            solve_us=solve_us,
            nearest=None if reached else np.asarray(res.tip, dtype=float),
            message="" if reached else miss,
        )
        self.view = replace(v, direction=direction.copy(), error_rad=float(res.error_rad))
        return self.view

    def set_theta1(self, value: object) -> View:
        """Move along the self-motion: the lead's joint 1 to ``value`` (rad), kept inside the feasible set.

        The value is snapped to the nearest of :data:`FAMILY_SAMPLES` samples of the
        exact feasible intervals (their end points included) where the chosen branch
        exists; every posture shown reaches the target within the solver's tolerance.
        """
        v = check_number(value, "theta1 (rad)", -math.pi, math.pi)
        if not self.exact_available():
            raise RefusedValue(f"the self-motion slider needs method exact (current: {self.method})")
        if self.target is None:
            raise RefusedValue("set a target first: the self-motion belongs to a target")
        chain, start = self._lead_chain()
        family = self._family_of(chain, self.target)
        if not family.valid.any():
            raise RefusedValue("the target is unreachable: it has no self-motion")
        b = None if self.branch == "auto" else int(self.branch) - 1
        q_lead = self._pick(family, v, self.q[start:], b)
        self.q = self.q.copy()
        self.q[start:] = q_lead
        self.view = self._view(
            status=Status.REACHED.name, reached=True, solve_us=0.0, chain=chain, start=start, family=family
        )
        return self.view

    def set_q(self, q: ArrayLike, insertion: float | None = None) -> View:
        """Show a configuration (from code or playback): joint angles (n,) rad, stage mm (bools refused)."""
        if isinstance(q, (list, tuple)) and any(isinstance(v, (bool, np.bool_)) for v in q):
            raise RefusedValue(f"q must be {self.robot.n} numbers (rad), got a bool in {q!r:.60}")
        qa = as_joints(q, self.robot.n, "q")
        if qa.shape != (self.robot.n,):
            raise ValueError(f"q must have shape ({self.robot.n},), got {qa.shape}")
        self.q = np.array(qa, dtype=float)
        if insertion is not None:
            self.insertion = check_number(insertion, "insertion (mm)")
        self.target = None
        self._family = None
        self.view = self._view(status="SET", reached=True, solve_us=0.0)
        return self.view

    def playback_at(self, time_s: object) -> View:
        """The playback's configuration at ``time_s`` (s; clamped to the motion)."""
        if self.playback is None:
            raise RefusedValue("nothing to play: open a path result, follow plan or trajectory")
        t = check_number(time_s, "time (s)", -1e12, 1e12)
        q, ins = self.playback.at(t)
        return self.set_q(q, ins if self.playback.uses_insertion else None)

    # ------------------------------------------------------------------ pieces
    def _options(self, chain: Robot, start: int) -> dict[str, object]:
        names = method_info(self.method).option_names
        opts: dict[str, object] = {}
        ref = self.q[start:]
        if "reference" in names:
            opts["reference"] = ref
        elif "q0" in names:
            opts["q0"] = ref
        if "criterion" in names:
            opts["criterion"] = self.criterion
        if len(self.obstacles) and "obstacles" in names and self.criterion == "clearance":
            opts["obstacles"] = self.obstacles
            if "link_radius" in names:
                opts["link_radius"] = self.link_radius
        return opts

    def _bound_solver(self, chain: Robot, opts: dict[str, object]) -> Solver | None:
        """The :class:`snakeik.ik.Solver` of ``chain``, the method and ``opts`` but the reference (the same
        one while none of them changes); None for a method seeded by ``q0`` (which changes every call)."""
        if "q0" in opts:
            return None
        fixed = {k: v for k, v in opts.items() if k != "reference"}
        last = self._ik
        if (
            last is not None
            and last[0] is chain
            and last[1] == self.method
            and last[2].keys() == fixed.keys()
            and all(_same_option(last[2][k], v) for k, v in fixed.items())
        ):
            return last[3]
        ik = Solver(chain, self.method, **fixed)
        self._ik = (chain, self.method, fixed, ik)
        return ik

    def _family_of(self, chain: Robot, target: NDArray[np.float64]) -> _Family:
        key = target.tobytes() + chain.base_pose.tobytes()
        if self._family is None or self._family.key != key:
            sm = self_motion(chain, target, samples=FAMILY_SAMPLES)
            self._family = _Family(key, sm.theta1, sm.q, sm.valid)
        return self._family

    @staticmethod
    def _pick(
        family: _Family, theta1: float, reference: NDArray[np.float64], branch: int | None
    ) -> NDArray[np.float64]:
        """The member at the sample nearest ``theta1``: branch ``branch``, else nearest ``reference``.

        Rad throughout.
        """
        valid = family.valid if branch is None else family.valid[:, [branch]]
        rows = np.flatnonzero(valid.any(axis=1))
        if rows.size == 0:
            raise RefusedValue(
                f"branch {branch + 1 if branch is not None else ''} does not reach this target"
            )
        d = np.abs(np.angle(np.exp(1j * (family.theta1[rows] - theta1))))
        s = int(rows[np.argmin(d)])
        if branch is not None:
            return np.asarray(family.q[s, branch], dtype=float)
        cand = np.flatnonzero(family.valid[s])
        best = cand[np.argmin(joint_distance(family.q[s, cand], reference))]
        return np.asarray(family.q[s, best], dtype=float)

    def _view(
        self,
        res: IKResult | None = None,
        *,
        status: str | None = None,
        reached: bool = True,
        solve_us: float = 0.0,
        chain: Robot | None = None,
        start: int = 0,
        family: _Family | None = None,
        nearest: NDArray[np.float64] | None = None,
        message: str = "",
    ) -> View:
        robot = self.robot_now()
        frames = fk_frames(robot, self.q)
        joints = frames[:, :3, 3]
        tip = joints[-1]
        if len(self.obstacles):
            rep = check_collisions(robot, self.q, self.obstacles, link_radius=self.link_radius)
            collides = np.asarray(rep.collides.any(axis=-1), dtype=bool)
            clearance = float(rep.min_clearance_mm)
        else:
            collides = np.zeros(robot.n, dtype=bool)
            clearance = math.inf
        target = None if self.target is None else self.target.copy()
        err = 0.0 if target is None else float(np.linalg.norm(tip - target))
        if res is not None:
            status = Status(int(res.status)).name
            reached = bool(res.success)
        intervals = np.empty((0, 2))
        theta1 = None
        branch = None
        ghosts = np.empty((0, robot.n + 1, 3))
        lead_start = self._start() if self.method in self._chains else 0
        if self.exact_available() and target is not None:
            if chain is None:
                chain, start = self._lead_chain()
            theta1 = float(self.q[start])
            try:
                intervals = feasible_theta1_intervals(chain, target)
            except ValueError:
                intervals = np.empty((0, 2))
            if family is not None:
                branch = self._branch_of(family, self.q[start:])
                if self.ghosts:
                    ghosts = self._ghosts(family, start)
        return View(
            q=self.q.copy(),
            insertion=self.insertion,
            joints_mm=joints,
            frames=frames,
            link_collides=collides,
            min_clearance_mm=clearance,
            target=target,
            tip=tip.copy(),
            error_mm=err,
            status=str(status),
            reached=reached,
            solve_us=solve_us,
            method=self.method,
            nearest_point=nearest,
            intervals=intervals,
            theta1=theta1,
            branch=branch,
            ghosts_mm=ghosts,
            lead_start=lead_start,
            message=message,
        )

    @staticmethod
    def _branch_of(family: _Family, q_lead: NDArray[np.float64]) -> int | None:
        if not family.valid.any():
            return None
        d = joint_distance(family.q, q_lead)
        d = np.where(family.valid, d, np.inf)
        return int(np.unravel_index(np.argmin(d), d.shape)[1]) + 1

    def _ghosts(self, family: _Family, start: int) -> NDArray[np.float64]:
        s_idx, b_idx = np.nonzero(family.valid)
        if s_idx.size == 0:
            return np.empty((0, self.robot.n + 1, 3))
        pick = np.unique(np.linspace(0, s_idx.size - 1, min(GHOST_POSTURES, s_idx.size)).round().astype(int))
        Q = np.repeat(self.q[None], pick.size, axis=0)
        Q[:, start:] = family.q[s_idx[pick], b_idx[pick]]
        return fk_joints(self.robot_now(), Q)

    # ------------------------------------------------------------------ saving
    def config_dict(self) -> dict[str, object]:
        """The current configuration and what it reaches, JSON-ready."""
        d: dict[str, object] = {"robot": self.robot.to_dict(), "scene": self.name}
        d.update(self.view.as_dict())
        return d

    def save_config(self, path: str | Path) -> Path:
        """Write the current configuration atomically: ``.json`` (everything) or ``.csv`` (one row).

        The CSV has the header ``q1..qn, insertion_mm, tip_x, tip_y, tip_z`` (rad, mm).

        Raises
        ------
        ValueError
            For another suffix.
        """
        p = Path(path)
        suffix = p.suffix.lower()
        v = self.view
        if suffix == ".json":
            atomic_write(p, json.dumps(self.config_dict(), indent=2, allow_nan=False) + "\n")
        elif suffix == ".csv":
            head = [f"q{i + 1}" for i in range(self.robot.n)] + ["insertion_mm", "tip_x", "tip_y", "tip_z"]
            row = [*v.q.tolist(), v.insertion, *v.tip.tolist()]
            atomic_write(p, ",".join(head) + "\n" + ",".join(repr(float(x)) for x in row) + "\n")
        else:
            raise ValueError(f"path must end in .json or .csv, got {p.name!r}")
        return p


def _same_option(a: object, b: object) -> bool:
    """The same option value: the same object (obstacles), or an equal string or number."""
    return a is b or (not isinstance(a, Spheres) and type(a) is type(b) and a == b)
