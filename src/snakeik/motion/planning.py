"""Collision-free motion planning among spherical organs: plan, shortcut, time-parametrise.

:func:`plan` follows the pipeline MoveIt made standard -- plan a geometric path, check
it, shortcut it, then time-parametrise it -- each a separate step:

* start and goal are joint configurations ``(n,)`` (inside the joint limits: one outside is a
  ``ValueError`` naming the joint) or tip targets (a :class:`Tip`, or a length-3 array for a
  robot with ``n != 3``).  A tip is turned into one member of the exact solver's whole
  self-motion family (:func:`snakeik.ik.exact.self_motion`, every branch, theta1 sampled over
  the feasible intervals) by a stated rule, ``tip_choice``: ``"nearest"`` (default) takes,
  among the members that are valid (inside the limits, clearance at least the path's
  required clearance), the one nearest in joint space (Euclidean, rad) to the other end of
  the motion -- a tip goal to the start, a tip start to the goal configuration (to the home
  posture, all zeros, when both are tips; the goal is then resolved against the resolved
  start); ``"clearance"`` takes the member with the largest clearance.  Nearest keeps a short
  tip move a short joint move (the most-clearance member cost 3.94 rad of travel for a 100 mm
  tip move); the result's ``extras["tip_choice"]`` says what was chosen;
* ``planner="snakeik"`` (:mod:`snakeik.motion.planner_snakeik`: batched, lazy and
  self-motion aware) or ``planner="ompl-rrtconnect"`` (:mod:`snakeik.motion.planner_ompl`,
  the established baseline), both against the same :class:`~snakeik.motion.cspace.ConfigChecker`;
* :func:`shortcut` (the same for both planners): greedy furthest-visible jumps, then random
  shortcuts between points of the path, all certified in batches;
* :func:`~snakeik.motion.timing.time_parametrize` of the result.

The clearance a path keeps is ``clearance_mm + tol_mm``: ``tol_mm`` is the deviation the
time parametrisation's corner blends may add, so the *timed* trajectory still keeps
``clearance_mm`` (>= 0) at every sample.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import LINK_RADIUS_MM, SWEEP_TOL_MM
from snakeik.model.validate import as_float_array, check_choice, check_finite, check_int, check_positive
from snakeik.motion.cspace import ConfigChecker
from snakeik.motion.planner_snakeik import SearchResult, plan_snakeik
from snakeik.motion.timing import JointLimits, TimedTrajectory, time_parametrize
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

__all__ = ["PLANNERS", "TIP_CHOICES", "PlanResult", "Tip", "plan", "shortcut"]

Array = NDArray[np.float64]

#: Planner names :func:`plan` accepts.
PLANNERS = ("snakeik", "ompl-rrtconnect")
#: theta1 samples of the self-motion family when a tip goal is resolved.
GOAL_SAMPLES = 181
#: Rules :func:`plan` turns a tip start/goal into a configuration by.
TIP_CHOICES = ("nearest", "clearance")


@dataclass(frozen=True)
class Tip:
    """A tip target, mm (world frame), as a start or goal of :func:`plan`."""

    xyz: tuple[float, float, float]

    def __init__(self, xyz: ArrayLike) -> None:
        p = as_float_array(xyz, "tip").reshape(-1)
        if p.shape != (3,):
            raise ValueError(f"a tip target must have 3 coordinates (x, y, z in mm), got shape {p.shape}")
        check_finite(p, "tip", last_axis=False)
        object.__setattr__(self, "xyz", (float(p[0]), float(p[1]), float(p[2])))


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Outcome of :func:`plan`.

    Attributes
    ----------
    success : bool
        A certified collision-free path was found.
    message : str
        Why not, when not (or the stage that found it).
    planner : str
    start, goal : ndarray, shape (n,)
        The configurations planned between, rad (a tip start/goal resolved by self-motion).
    raw_path : ndarray, shape (k, n)
        The planner's path, rad (empty when none).
    path : ndarray, shape (k', n)
        After shortcutting, rad.
    planning_time_s : float
        Search time, s (from valid start and goal configurations to a certified path).
    resolve_time_s : float
        Time to turn tip start/goal into configurations (self-motion) and check them, s.
    shortcut_time_s : float
        Shortcutting time, s.
    path_length_rad : float
        Euclidean joint-space length of ``path``, rad.
    min_clearance_mm : float
        Smallest sampled capsule clearance along ``path`` (samples ``sweep_tol_mm`` apart), mm.
    trajectory : TimedTrajectory or None
        The time-parametrised path (``timed=True`` and success).
    goal_clearance_mm : float
        Clearance of the goal configuration, mm.
    """

    success: bool
    message: str
    planner: str
    start: Array
    goal: Array
    raw_path: Array
    path: Array
    planning_time_s: float
    resolve_time_s: float
    shortcut_time_s: float
    path_length_rad: float
    min_clearance_mm: float
    trajectory: TimedTrajectory | None
    goal_clearance_mm: float
    extras: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        """One line."""
        if not self.success:
            return f"{self.planner}: no path ({self.message}) after {self.planning_time_s * 1e3:.3g} ms"
        dur = f", trajectory {self.trajectory.duration:.3g} s" if self.trajectory is not None else ""
        tips = ""
        for end in ("start", "goal"):
            info = self.extras.get("tip_choice", {}).get(end)
            if info:
                away = f"{info['distance_rad']:.3f} rad from the {info['distance_from']}"
                tips += f"; {end} tip: {info['chosen']}, {away}"
        return (
            f"{self.planner}: path of {len(self.path)} configurations ({self.message}) in "
            f"{self.planning_time_s * 1e3:.3g} ms (+{self.shortcut_time_s * 1e3:.3g} ms shortcut), "
            f"length {self.path_length_rad:.3f} rad, min clearance {self.min_clearance_mm:.3f} mm{dur}{tips}"
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain numbers and lists (for JSON)."""
        return {
            "success": self.success,
            "message": self.message,
            "planner": self.planner,
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "path": self.path.tolist(),
            "planning_time_s": self.planning_time_s,
            "resolve_time_s": self.resolve_time_s,
            "shortcut_time_s": self.shortcut_time_s,
            "path_length_rad": self.path_length_rad,
            "min_clearance_mm": self.min_clearance_mm if math.isfinite(self.min_clearance_mm) else None,
            "goal_clearance_mm": self.goal_clearance_mm if math.isfinite(self.goal_clearance_mm) else None,
            "trajectory": None if self.trajectory is None else self.trajectory.as_dict(),
            "tip_choice": self.extras.get("tip_choice", {}),
        }


def path_length(path: Array) -> float:
    """Euclidean joint-space length of a polyline ``(k, n)``, rad."""
    if len(path) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _parse_end(robot: Robot, value: object, name: str) -> tuple[Array | None, Array | None]:
    """``(configuration, None)`` or ``(None, tip)`` for a start/goal argument (checked)."""
    from snakeik.motion.timing import check_in_limits

    if isinstance(value, Tip):
        return None, np.array(value.xyz)
    arr = as_float_array(value, name).reshape(-1)  # type: ignore[arg-type]
    check_finite(arr, name, last_axis=False)
    if arr.size == robot.n:
        return check_in_limits(robot, arr, name), None
    if arr.size == 3:
        return None, arr
    raise ValueError(
        f"{name} must be a configuration ({robot.n},) rad or a tip target (3,) mm, got shape {arr.shape}"
    )


def _tip_members(robot: Robot, tip: Array, toward: Array) -> Array:
    """Valid members (k, n) of the self-motion of ``tip`` (mm, world frame), rad (inside the limits): the
    samples of :func:`snakeik.ik.avoidance.exact_candidates` (``GOAL_SAMPLES`` theta1 samples x every branch
    for 2 and 4 links; for 2n >= 6 links the exact answers closest to ``toward`` and to seeded references)."""
    from snakeik.ik.avoidance import exact_candidates

    return np.asarray(exact_candidates(robot, tip, samples=GOAL_SAMPLES, reference=toward).q)


def _resolve_tip(
    robot: Robot, tip: Array, checker: ConfigChecker, name: str, toward: Array, toward_name: str, rule: str
) -> tuple[Array | None, str, dict[str, Any]]:
    """The self-motion member of ``tip`` chosen by ``rule`` (see :func:`plan`), or None with the reason."""

    # beyond the chain's total length no configuration reaches: say so without the family's arithmetic
    d = tip - checker.joints(np.zeros((1, robot.n)))[0, 0]
    reach = float(np.hypot(robot.a, robot.d).sum())
    far = float(np.abs(d).max())
    if far > 2.0 * reach + 1.0 or float(np.linalg.norm(d)) > reach + 1e-6:
        return (
            None,
            f"{name} tip {tip.tolist()} is unreachable (farther than the chain's length {reach:g} mm)",
            {},
        )
    cand = _tip_members(robot, tip, toward)
    if not len(cand):
        return None, f"{name} tip {tip.tolist()} is unreachable", {}
    clr = checker.clearance(cand)
    ok = checker.valid(cand)
    dist = np.linalg.norm(cand - toward, axis=1)
    if rule == "nearest" and ok.any():
        best = int(np.argmin(np.where(ok, dist, np.inf)))
        how = "nearest valid self-motion member"
    else:
        best = int(np.argmax(clr))
        how = "most-clearance self-motion member" + ("" if rule == "clearance" else " (none valid)")
    info = {
        "rule": rule,
        "chosen": how,
        "members": len(cand),
        "valid_members": int(ok.sum()),
        "distance_rad": float(dist[best]),
        "distance_from": toward_name,
        "clearance_mm": float(clr[best]),
    }
    return cand[best], "", info


def shortcut(
    checker: ConfigChecker, path: Array, rng: np.random.Generator, *, rounds: int = 12, batch: int = 32
) -> Array:
    """Shorten a certified polyline ``path (k, n)`` keeping every edge certified.

    Greedy: from each kept configuration jump to the furthest later one with a certified
    edge (all candidates of one configuration in one batch).  Then ``rounds`` rounds of
    ``batch`` random pairs of points on the path (anywhere along its edges); the valid pair
    that saves the most length replaces the stretch between them.
    """
    if len(path) <= 2:
        return path.copy()
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        js = np.arange(len(path) - 1, i, -1)
        ok = checker.edges_valid(np.tile(path[i], (len(js), 1)), path[js])
        j = int(js[int(np.argmax(ok))]) if ok.any() else i + 1
        out.append(path[j])
        i = j
    p = np.array(out)
    for _ in range(rounds):
        if len(p) <= 2:
            break
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        total = cum[-1]
        s = np.sort(rng.uniform(0.0, total, (batch, 2)), axis=1)
        ia = np.clip(np.searchsorted(cum, s[:, 0], side="right") - 1, 0, len(seg) - 1)
        ib = np.clip(np.searchsorted(cum, s[:, 1], side="right") - 1, 0, len(seg) - 1)
        keep = ib > ia
        if not keep.any():
            continue
        s, ia, ib = s[keep], ia[keep], ib[keep]
        fa = ((s[:, 0] - cum[ia]) / np.maximum(seg[ia], 1e-300))[:, None]
        fb = ((s[:, 1] - cum[ib]) / np.maximum(seg[ib], 1e-300))[:, None]
        qa = p[ia] + fa * (p[ia + 1] - p[ia])
        qb = p[ib] + fb * (p[ib + 1] - p[ib])
        saving = (s[:, 1] - s[:, 0]) - np.linalg.norm(qb - qa, axis=1)
        ok = checker.edges_valid(qa, qb) & (saving > 1e-9)
        if not ok.any():
            continue
        k = int(np.argmax(np.where(ok, saving, -np.inf)))
        p = np.vstack([p[: ia[k] + 1], qa[k], qb[k], p[ib[k] + 1 :]])
        keep_pts = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-12])
        p = p[keep_pts]
    return p


def plan(
    robot: Robot,
    start: ArrayLike | Tip,
    goal: ArrayLike | Tip,
    obstacles: ObstaclesLike | None = None,
    *,
    link_radius: float = LINK_RADIUS_MM,
    planner: str = "snakeik",
    clearance_mm: float = 0.0,
    tol_mm: float = SWEEP_TOL_MM,
    timeout_s: float = 1.0,
    seed: int | None = 0,
    simplify: bool = True,
    timed: bool = True,
    limits: JointLimits | object | None = None,
    rate: float = 1000.0,
    method: str = "auto",
    tip_choice: str = "nearest",
) -> PlanResult:
    """Plan a collision-free joint motion from ``start`` to ``goal`` among spheres.

    Parameters
    ----------
    robot : Robot
        The chain.
    start, goal : array_like of shape (n,) (rad) or (3,) (mm, a tip target), or Tip
        Configurations (inside ``robot.limits``) or tip targets; a tip becomes the self-motion
        member chosen by ``tip_choice`` (use :class:`Tip` when ``n == 3``).
    obstacles : Spheres or (centers (m, 3), radii (m,)), optional
        Organs, mm (world frame).
    link_radius : float
        Capsule radius of every link, mm.
    planner : {"snakeik", "ompl-rrtconnect"}
        Search (see the module docstring).
    clearance_mm : float
        Clearance the timed trajectory keeps at every point, mm (>= 0).
    tol_mm : float
        Corner-blend tolerance of the time parametrisation, mm (> 0); the path keeps
        ``clearance_mm + tol_mm``.
    timeout_s : float
        Search time budget, s (> 0).
    seed : int or None
        Random seed (None: fresh entropy).
    simplify : bool
        Shortcut the path (:func:`shortcut`).
    timed : bool
        Time-parametrise the result (:func:`~snakeik.motion.timing.time_parametrize`).
    limits, rate, method
        Passed to :func:`~snakeik.motion.timing.time_parametrize`.
    tip_choice : {"nearest", "clearance"}
        Which self-motion member a tip start/goal becomes: ``"nearest"`` (default), the valid
        member (inside the limits, clearance >= ``clearance_mm + tol_mm``) nearest in joint
        space to the other end (a tip goal: the start; a tip start: the goal configuration,
        or the home posture when both are tips), else, when none is valid, the one with the
        most clearance; ``"clearance"``: the one with the most clearance.  Reported in
        ``extras["tip_choice"]``.

    Returns
    -------
    PlanResult
        ``success`` False (with ``message``) when a start/goal is invalid, unreachable or no
        path was found in time: a result, not an exception.

    Raises
    ------
    ValueError, TypeError
        For bad arguments (naming the argument), a start/goal configuration outside the joint
        limits (naming the joint) included.
    """
    robot = check_robot(robot)
    if not isinstance(planner, str):
        raise TypeError(f"planner must be a str, one of {list(PLANNERS)}, got {type(planner).__name__}")
    check_choice(planner, PLANNERS, "planner")
    clr = check_positive(clearance_mm, "clearance_mm", allow_zero=True)
    tol = check_positive(tol_mm, "tol_mm")
    budget = check_positive(timeout_s, "timeout_s")
    if not math.isfinite(budget):
        raise ValueError(f"timeout_s must be finite, got {timeout_s}")
    if seed is not None:
        seed = check_int(seed, "seed", minimum=0)
    if not isinstance(tip_choice, str):
        raise TypeError(
            f"tip_choice must be a str, one of {list(TIP_CHOICES)}, got {type(tip_choice).__name__}"
        )
    check_choice(tip_choice, TIP_CHOICES, "tip_choice")
    qs_given, tip_s = _parse_end(robot, start, "start")
    qg_given, tip_g = _parse_end(robot, goal, "goal")
    spheres = Obstacles.coerce(obstacles, "obstacles") if obstacles is not None else None
    checker = ConfigChecker.build(
        robot, spheres, link_radius=link_radius, required_mm=clr + tol, sweep_tol_mm=SWEEP_TOL_MM
    )
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    q_start, q_goal, why_s, why_g = qs_given, qg_given, "", ""
    choice: dict[str, Any] = {}
    if tip_s is not None:
        home = np.clip(np.zeros(robot.n), checker.lo, checker.hi)
        toward, toward_name = (qg_given, "goal") if qg_given is not None else (home, "home posture")
        q_start, why_s, choice["start"] = _resolve_tip(
            robot, tip_s, checker, "start", toward, toward_name, tip_choice
        )
    if tip_g is not None and q_start is not None:
        q_goal, why_g, choice["goal"] = _resolve_tip(
            robot, tip_g, checker, "goal", q_start, "start", tip_choice
        )
    empty = np.empty((0, robot.n))

    def fail(
        message: str, qs: Array | None, qg: Array | None, t: float, tr: float, raw: Array = empty
    ) -> PlanResult:
        z = np.full(robot.n, np.nan)
        g = qg if qg is not None else z
        gc = float(checker.clearance(g[None])[0]) if qg is not None else math.nan
        return PlanResult(
            False,
            message,
            planner,
            qs if qs is not None else z,
            g,
            raw,
            empty,
            t,
            tr,
            0.0,
            math.nan,
            math.nan,
            None,
            gc,
            {"tip_choice": choice},
        )

    if q_start is None or q_goal is None:
        return fail(why_s or why_g, q_start, q_goal, 0.0, time.perf_counter() - t0)
    for name, q in (("start", q_start), ("goal", q_goal)):
        if not bool(checker.valid(q[None])[0]):
            c = float(checker.clearance(q[None])[0])
            where = (
                "outside the joint limits"
                if not bool(checker.in_limits(q[None])[0])
                else (f"clearance {c:.3f} mm < required {checker.required_mm:.3f} mm")
            )
            return fail(
                f"{name} configuration is not valid ({where})", q_start, q_goal, 0.0, time.perf_counter() - t0
            )
    t_resolve = time.perf_counter() - t0
    t0 = time.perf_counter()
    remaining = budget
    if planner == "snakeik":
        res: SearchResult = plan_snakeik(checker, q_start, q_goal, timeout_s=remaining, rng=rng)
    else:
        from snakeik.motion.planner_ompl import plan_ompl

        res = plan_ompl(checker, q_start, q_goal, timeout_s=remaining, rng=rng)
    t_plan = time.perf_counter() - t0
    if len(res.path) == 0:
        return fail(f"no path found within {budget:g} s", q_start, q_goal, t_plan, t_resolve)
    raw = res.path
    certified = bool(np.all(checker.edges_valid(raw[:-1], raw[1:]))) if len(raw) > 1 else True
    if not certified:
        return fail("the planner's path failed certification", q_start, q_goal, t_plan, t_resolve, raw)
    t1 = time.perf_counter()
    path = shortcut(checker, raw, rng) if simplify else raw.copy()
    t_short = time.perf_counter() - t1
    traj = None
    if timed:
        traj = time_parametrize(
            robot,
            path,
            limits=limits,
            rate=rate,
            method=method,
            tol_mm=tol,
            obstacles=spheres,
            link_radius=link_radius,
        )
    return PlanResult(
        success=True,
        message=res.stage,
        planner=planner,
        start=q_start,
        goal=q_goal,
        raw_path=raw,
        path=path,
        planning_time_s=t_plan,
        resolve_time_s=t_resolve,
        shortcut_time_s=t_short,
        path_length_rad=path_length(path),
        min_clearance_mm=checker.path_clearance(path),
        trajectory=traj,
        goal_clearance_mm=float(checker.clearance(q_goal[None])[0]),
        extras={"configurations_checked": res.configurations_checked, "tip_choice": choice},
    )
