"""Follow-the-lead motion of a whole snake on the insertion stage (the paper's future work).

A snake of ``N`` identical modules (``2N`` links) sits on the translational stage,
which moves it along the base X axis.  The *lead* is the distal module (the last
``links_per_module`` links, at the tip); module 1 is the proximal one, on the stage.
Each *module step*

1. advances the stage by one module length ``L`` (64.12 mm for the paper's
   module: 11 + 53.12 mm, straight along X at zero angles);
2. shifts joint angles one module towards the base: module ``k`` takes the angles
   module ``k + 1`` had ("the IK solution of the nth module can be assumed by the
   (n+1)th module in the subsequent iteration", paper, Introduction);
3. solves the lead's IK to the next via-point, expressed in the lead's base frame
   (FK of the followers and the stage; :mod:`snakeik.motion.lead`).

This reproduces the tip's path with the body *exactly* while the module(s)
leaving the stage are straight -- see ``docs/follow_the_lead.md`` for the
derivation -- and only approximately between module steps, where the motion is
interpolated (``interpolation="track"`` or ``"joint"``).

The plan is a sequence of *states* (stage insertion and joint angles): one per
module step and one per sub-step between.  :func:`follow_metrics` measures it.

All lengths are in mm, angles in rad.

References
----------
Omisore et al. (2017), Introduction and "Conclusion and future works"
(trans-rotational follow-the-lead); standard DH, Eq. 14.
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.result import Status
from snakeik.model.angles import wrap_angle
from snakeik.model.bounds import MAX_FOLLOW_STATES
from snakeik.model.geometry import capsule_sphere_clearance, norm_last
from snakeik.model.kinematics import _check_robot, fk_frames, fk_joints
from snakeik.model.robot import Robot
from snakeik.model.tolerances import ANGLE_EPS_RAD, EXACT_TOL_MM, LENGTH_EPS_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_joints, as_points, check_choice, check_int, check_positive
from snakeik.motion.curves import arc_length, catmull_rom, polyline_distance
from snakeik.motion.lead import (
    GapFunction,
    LeadSolution,
    PathCrossing,
    chord_gap,
    first_crossing,
    gap_in_frame,
    solve_lead,
    surface_gap,
)
from snakeik.safety.obstacles import ObstaclesLike, Spheres
from snakeik.safety.scene import Scene

__all__ = [
    "INTERPOLATIONS",
    "LEAD_CHORD_FRACTION",
    "LEAD_METHODS",
    "CollisionEvent",
    "FollowMetrics",
    "FollowPlan",
    "FollowScene",
    "follow_metrics",
    "interpolate_states",
    "load_follow_scene",
    "module_length",
    "plan_follow",
    "shift_modules",
]

#: Motion between module steps (``docs/follow_the_lead.md``): ``"replay"`` -- the lead
#: re-solves IK at every sub-step and each follower replays the angles the module
#: ahead had one step earlier (fractional module shift); ``"track"`` -- the lead
#: re-solves IK, the followers interpolate linearly between the module-step states;
#: ``"joint"`` -- every joint interpolates linearly between the module-step states.
INTERPOLATIONS = ("replay", "track", "joint")
#: How the lead's IK is solved: ``"exact"`` through :func:`snakeik.solve`.
LEAD_METHODS = ("exact",)
#: For a lead of >= 2 modules, the next via-point is the first path point at
#: this fraction of the lead's straight length from the lead's base.
LEAD_CHORD_FRACTION = 0.95


# ----------------------------------------------------------------------------- geometry
def module_length(robot: Robot) -> float:
    """Length (mm) of one module when straight, after checking the chain suits follow-the-lead.

    The chain must consist of identical modules of ``links_per_module`` links whose
    zero-angle transform is a pure translation ``Tx(L)`` along X, so a straight snake
    lies along the stage axis.  For the paper's module ``L = 11 + 53.12 = 64.12`` mm.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    float
        ``L``, mm.

    Raises
    ------
    ValueError
        If the modules differ or are not straight along X at zero angles.
    """
    robot = _check_robot(robot)
    lpm = robot.links_per_module
    if robot.n % lpm:
        raise ValueError(f"robot has {robot.n} links, not a whole number of {lpm}-link modules")
    cols = np.stack(
        [robot.a, robot.alpha, robot.d, robot.theta_offset, robot.limits[:, 0], robot.limits[:, 1]]
    ).reshape(6, -1, lpm)
    if not np.all(cols == cols[:, :1]):
        raise ValueError(
            "follow-the-lead needs identical modules (same DH columns and limits in every module)"
        )
    T = fk_frames(robot.sub_chain(0, lpm), np.zeros(lpm))[-1]
    if not (
        np.allclose(T[:3, :3], np.eye(3), atol=1e-9)
        and np.allclose(T[1:3, 3], 0.0, atol=1e-9)
        and T[0, 3] > LENGTH_EPS_MM
    ):
        raise ValueError(
            "follow-the-lead needs modules that are straight along +X at zero joint angles "
            f"(module transform at q = 0 must be Tx(L)); got translation {T[:3, 3].round(6).tolist()}"
        )
    return float(T[0, 3])


def shift_modules(q: ArrayLike, shift: int, links_per_module: int = 2) -> NDArray[np.float64]:
    """Shift joint angles ``shift`` modules towards the base (follow-the-lead).

    Module ``k`` takes the angles of module ``k + shift``; the last ``shift``
    modules (the lead) keep their old angles, as the starting guess for the
    lead's next IK.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Joint angles, rad; ``n`` a multiple of ``links_per_module``.
    shift : int
        Modules to shift by (>= 0, at most the module count).
    links_per_module : int

    Returns
    -------
    q_shifted : ndarray, shape (..., n)

    Examples
    --------
    >>> shift_modules([1, 2, 3, 4, 5, 6], 1).tolist()
    [3.0, 4.0, 5.0, 6.0, 5.0, 6.0]
    """
    q = np.asarray(q, dtype=float)
    lpm = check_int(links_per_module, "links_per_module", minimum=1)
    if q.ndim == 0 or q.shape[-1] % lpm:
        raise ValueError(f"q must have shape (..., n) with n a multiple of {lpm}, got shape {q.shape}")
    q = as_joints(q, q.shape[-1], "q")
    k = check_int(shift, "shift", minimum=0)
    if k * lpm > q.shape[-1]:
        raise ValueError(f"shift must be <= the module count {q.shape[-1] // lpm}, got {shift}")
    out = np.array(q, copy=True)
    c = k * lpm
    if c:
        out[..., :-c] = q[..., c:]
    return out


def interpolate_states(q_a: ArrayLike, q_b: ArrayLike, fraction: ArrayLike) -> NDArray[np.float64]:
    """Joint-space interpolation ``q_a + f * wrap(q_b - q_a)`` (shortest way round).

    Parameters
    ----------
    q_a, q_b : array_like, shape (n,)
        Joint angles at two module steps, rad.
    fraction : array_like, shape (m,)
        Fractions in [0, 1].

    Returns
    -------
    q : ndarray, shape (m, n)
    """
    qa, qb = np.asarray(q_a, float), np.asarray(q_b, float)
    f = np.asarray(fraction, float).reshape(-1, 1)
    return np.asarray(qa + f * wrap_angle(qb - qa), dtype=np.float64)


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class FollowPlan:
    """A follow-the-lead motion: ``T`` states, at module steps and the sub-steps between.

    Attributes
    ----------
    robot : Robot
        The whole snake (its own insertion is ignored; see ``insertion``).
    path : ndarray, shape (k, 3)
        The tip's path (dense polyline), mm, world frame.
    q : ndarray, shape (T, n)
        Joint angles at every state, rad.
    insertion : ndarray, shape (T,)
        Stage position along base X at every state, mm.
    joints : ndarray, shape (T, n + 1, 3)
        ``fk_joints`` of every state (index 0 the stage point, -1 the tip), mm.
    step : ndarray of int, shape (T,)
        Module step the state belongs to (0 = start; sub-steps before step ``t``
        carry ``t``).
    fraction : ndarray, shape (T,)
        Position inside the step, in (0, 1]; 1 at a module step (0 for the start).
    is_key : ndarray of bool, shape (T,)
        True at module steps (and the start).
    target : ndarray, shape (T, 3)
        The lead's IK target (a path point), mm; for ``"joint"`` sub-steps the tip itself.
    target_arc : ndarray, shape (T,)
        Arc length of ``target`` along ``path``, mm (NaN for ``"joint"`` sub-steps).
    ik_error_mm : ndarray, shape (T,)
        ``|tip - target|`` of the lead's IK, mm (0 where no IK was solved).
    status : ndarray of int8, shape (T,)
        :class:`snakeik.Status` of the lead's IK (REACHED where none was solved).
    module_length_mm : float
        ``L``, the stage advance per module.
    lead_modules : int
        Modules in the lead (the stage advances ``lead_modules * L`` per step).
    interpolation, method : str
    stop_reason : str
        Why planning stopped (``"path end"``, ``"max_steps"``, ``"insertion limit"``).
    """

    robot: Robot
    path: NDArray[np.float64]
    q: NDArray[np.float64]
    insertion: NDArray[np.float64]
    joints: NDArray[np.float64]
    step: NDArray[np.int_]
    fraction: NDArray[np.float64]
    is_key: NDArray[np.bool_]
    target: NDArray[np.float64]
    target_arc: NDArray[np.float64]
    ik_error_mm: NDArray[np.float64]
    status: NDArray[np.int8]
    module_length_mm: float
    lead_modules: int
    interpolation: str
    method: str
    stop_reason: str

    @property
    def n_states(self) -> int:
        """States in the plan, ``T``."""
        return int(self.q.shape[0])

    @property
    def n_steps(self) -> int:
        """Module steps taken (excluding the start)."""
        return int(self.is_key.sum()) - 1

    @property
    def n_modules(self) -> int:
        """Modules in the snake, ``N``."""
        return self.robot.n // self.robot.links_per_module

    @property
    def tip(self) -> NDArray[np.float64]:
        """Tip positions, shape (T, 3), mm."""
        return self.joints[:, -1]

    @property
    def robot_length_mm(self) -> float:
        """Straight length of the whole snake, ``N * L`` mm."""
        return self.n_modules * self.module_length_mm

    def module_points(self) -> NDArray[np.float64]:
        """Module boundary points ``P_0 .. P_N`` (stage point .. tip), shape (T, N + 1, 3), mm."""
        return self.joints[:, :: self.robot.links_per_module]

    def summary(self) -> str:
        """One line: robot, module steps, states, stop reason."""
        return (
            f"follow-the-lead plan: {self.robot.name} ({self.n_modules} modules, lead {self.lead_modules}), "
            f"{self.n_steps} module steps, {self.n_states} states, interpolation {self.interpolation}, "
            f"stopped at {self.stop_reason}"
        )


@dataclass(frozen=True)
class CollisionEvent:
    """One link-obstacle contact at one state: ``clearance_mm < 0`` (capsule test)."""

    state: int
    step: int
    link: int  # 1-based link index along the whole snake
    module: int  # 1-based module index (1 = proximal, N = lead)
    obstacle: str
    clearance_mm: float


@dataclass(frozen=True, eq=False)
class FollowMetrics:
    """How well the body follows the tip (see ``docs/follow_the_lead.md``).

    Attributes
    ----------
    tip_error_mm : ndarray, shape (T,)
        Distance from the tip to the path, mm.
    deviation_mm, deviation_mean_mm : ndarray, shape (T,)
        Max / mean distance of the module boundary points ``P_0 .. P_{N-1}`` from
        the path the tip has traced up to that state (the polyline of earlier tip
        positions, preceded by the straight start along the stage axis), mm.
    joint_deviation_mm : ndarray, shape (T,)
        Max distance of every joint point but the tip from the same trace, mm
        (includes the corner the 11 mm link cuts inside each module).
    pose_repeat_error_mm : ndarray, shape (K,)
        At module step ``t = 1..K``: max distance between each follower module's joint
        points and those the module ``lead_modules`` ahead had at step ``t - 1``, mm.
    exact_transition : ndarray of bool, shape (K,)
        Whether the modules leaving the stage at step ``t`` were straight (the
        condition for exact reproduction).
    clearance_mm : ndarray, shape (T, n, m)
        Capsule-sphere clearance of every link and obstacle, mm.
    collisions : tuple of CollisionEvent
    wall_clearance_mm : ndarray, shape (T,) or None
        ``lumen_radius - link_radius - max distance of the body from the center-line``, mm.
    robot_length_mm : float
    is_key : ndarray of bool, shape (T,)
        The plan's module-step states.
    obstacle_names : tuple of str
    """

    tip_error_mm: NDArray[np.float64]
    deviation_mm: NDArray[np.float64]
    deviation_mean_mm: NDArray[np.float64]
    joint_deviation_mm: NDArray[np.float64]
    pose_repeat_error_mm: NDArray[np.float64]
    exact_transition: NDArray[np.bool_]
    clearance_mm: NDArray[np.float64]
    collisions: tuple[CollisionEvent, ...]
    wall_clearance_mm: NDArray[np.float64] | None
    robot_length_mm: float
    is_key: NDArray[np.bool_]
    obstacle_names: tuple[str, ...] = ()

    @property
    def min_clearance_mm(self) -> NDArray[np.float64]:
        """Smallest obstacle clearance per state, shape (T,), mm (inf without obstacles)."""
        if self.clearance_mm.shape[-1] == 0:
            return np.full(self.clearance_mm.shape[0], np.inf)
        return np.asarray(self.clearance_mm.min(axis=(-2, -1)), dtype=np.float64)

    def as_dict(self) -> dict[str, Any]:
        """Scalar metrics (plain Python), mm and % of the robot length.

        Returns
        -------
        dict
            ``n_states``, ``module_steps``, tip error, body deviation (max and mean,
            mm and %, at and between module steps), joint deviation, pose repeat
            error, ``exact_steps`` (leading exact module steps), clearances and
            collision counts; ``wall_clearance_min_mm`` with a lumen.
        """
        L = self.robot_length_mm
        key, sub = self.is_key, ~self.is_key

        def mx(a: NDArray[np.float64], m: NDArray[np.bool_]) -> float:
            return float(a[m].max()) if m.any() else 0.0

        def mean(a: NDArray[np.float64], m: NDArray[np.bool_]) -> float:
            return float(a[m].mean()) if m.any() else 0.0

        out: dict[str, Any] = {
            "n_states": int(self.tip_error_mm.size),
            "module_steps": int(key.sum()) - 1,
            "robot_length_mm": L,
            "tip_error_max_mm": float(self.tip_error_mm.max()),
            "deviation_max_mm": float(self.deviation_mm.max()),
            "deviation_mean_mm": float(self.deviation_mean_mm.mean()),
            "deviation_max_pct": 100.0 * float(self.deviation_mm.max()) / L,
            "deviation_mean_pct": 100.0 * float(self.deviation_mean_mm.mean()) / L,
            "deviation_max_at_steps_mm": mx(self.deviation_mm, key),
            "deviation_max_between_steps_mm": mx(self.deviation_mm, sub),
            "deviation_mean_between_steps_mm": mean(self.deviation_mean_mm, sub),
            "joint_deviation_max_mm": float(self.joint_deviation_mm.max()),
            "pose_repeat_error_max_mm": float(self.pose_repeat_error_mm.max())
            if self.pose_repeat_error_mm.size
            else 0.0,
            "exact_steps": int(np.cumprod(self.exact_transition).sum()) if self.exact_transition.size else 0,
            "min_clearance_mm": float(self.min_clearance_mm.min()),
            "collisions": len(self.collisions),
            "colliding_states": len({c.state for c in self.collisions}),
            "colliding_links": sorted({c.link for c in self.collisions}),
            "colliding_obstacles": sorted({c.obstacle for c in self.collisions}),
        }
        if self.wall_clearance_mm is not None:
            out["wall_clearance_min_mm"] = float(self.wall_clearance_mm.min())
        return out

    def summary(self) -> str:
        """A few lines: tip error, body deviation, exact steps, clearances, collisions."""
        s = self.as_dict()
        lines = [
            f"tip error max {s['tip_error_max_mm']:.3g} mm over {s['n_states']} states, "
            f"{s['module_steps']} module steps",
            f"body deviation from the tip's trace: max {s['deviation_max_mm']:.4g} mm "
            f"({s['deviation_max_pct']:.3g} % of length), mean {s['deviation_mean_mm']:.4g} mm "
            f"({s['deviation_mean_pct']:.3g} %); at module steps {s['deviation_max_at_steps_mm']:.3g} mm, "
            f"between {s['deviation_max_between_steps_mm']:.4g} mm",
            f"exact module steps {s['exact_steps']} of {s['module_steps']} "
            f"(pose repeat error max {s['pose_repeat_error_max_mm']:.3g} mm)",
        ]
        if "wall_clearance_min_mm" in s:
            lines.append(f"lumen wall clearance min {s['wall_clearance_min_mm']:.3f} mm")
        lines.append(
            f"obstacle clearance min {s['min_clearance_mm']:.3f} mm; collisions: {s['collisions']}"
            + (
                f" (links {s['colliding_links']}, obstacles {s['colliding_obstacles']})"
                if s["collisions"]
                else ""
            )
        )
        return "\n".join(lines)


# ----------------------------------------------------------------------------- planner
@dataclass(frozen=True, eq=False)
class _FollowSetup:
    """Validated inputs of :func:`plan_follow` and what follows from them."""

    robot: Robot
    path: NDArray[np.float64]
    cum: NDArray[np.float64]  # arc length along path, mm
    module_length_mm: float
    lead_modules: int
    sub_steps: int  # states per module step (m); 1 = module steps only
    start_insertion_mm: float
    lead: Robot  # the lead's sub-chain, at its origin
    lead_gap: GapFunction  # reachable set of the lead, in its base frame
    interpolation: str
    method: str
    criterion: str
    obstacles: Spheres | None
    link_radius: float
    max_steps: int | None

    @property
    def advance_mm(self) -> float:
        """Stage advance per module step, ``lead_modules * L``."""
        return self.lead_modules * self.module_length_mm

    @property
    def lead_base(self) -> int:
        """Frame index of the lead's base (first lead joint index)."""
        return self.robot.n - self.lead_modules * self.robot.links_per_module

    def frames(self, insertion: float, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """World frames of the snake at one state, shape (n + 1, 4, 4)."""
        return fk_frames(self.robot.with_insertion(insertion), q)

    def crossing(self, T_lead: NDArray[np.float64], u_start: float) -> PathCrossing | None:
        """The lead's next via-point from lead base ``T_lead``, searching from arc length ``u_start``."""
        return first_crossing(self.path, self.cum, u_start, gap_in_frame(self.lead_gap, T_lead))

    def solve_lead(
        self, T_lead: NDArray[np.float64], target: NDArray[np.float64], reference: NDArray[np.float64]
    ) -> LeadSolution:
        return solve_lead(
            self.lead,
            T_lead,
            target,
            reference,
            criterion=self.criterion,
            obstacles=self.obstacles,
            link_radius=self.link_radius,
        )


@dataclass(frozen=True, eq=False)
class _State:
    """One state of the plan (one row of :class:`FollowPlan`)."""

    insertion: float
    q: NDArray[np.float64]
    step: int
    fraction: float
    is_key: bool
    target: NDArray[np.float64]
    target_arc: float
    ik_error_mm: float
    status: int


@dataclass(frozen=True, eq=False)
class _ModuleStep:
    """The state after one module step, and the path arc its via-point sits at."""

    state: _State
    arc_mm: float


def _sub_steps_per_step(step_mm: float | None, advance: float, k: int, L: float) -> int:
    """``m``: states per module step for a stage step of ``step_mm`` (rounded to ``advance / m``)."""
    if step_mm is None:
        return 1
    step_mm = check_positive(step_mm, "step_mm")
    if step_mm > advance * (1 + 1e-12):
        raise ValueError(
            f"step_mm must be <= the lead length {advance:.4f} mm ({k} module(s) x {L:.4f} mm), got {step_mm}"
        )
    m = advance / step_mm - 1e-9
    if m > MAX_FOLLOW_STATES:
        raise ValueError(
            f"step_mm {step_mm} mm gives {m:.3g} states per module step; at most {MAX_FOLLOW_STATES} "
            "(snakeik.model.bounds.MAX_FOLLOW_STATES): use a larger step_mm"
        )
    return math.ceil(m)


def _start_insertion(robot: Robot, start: NDArray[np.float64], length_mm: float) -> float:
    """Stage position at which the straight snake's tip is at ``start`` (on the stage axis)."""
    B = robot.base
    rel = start - B[:3, 3]
    x0 = float(rel @ B[:3, 0])
    off = float(norm_last(rel - x0 * B[:3, 0]))
    if off > EXACT_TOL_MM:
        raise ValueError(
            f"path[0] must lie on the stage axis (base X) so the straight snake's tip can start there; "
            f"it is {off:.6g} mm off the axis"
        )
    return x0 - length_mm


def _follow_setup(
    robot: Robot,
    path: ArrayLike,
    *,
    lead_modules: int,
    step_mm: float | None,
    interpolation: str,
    method: str,
    criterion: str,
    obstacles: ObstaclesLike | None,
    link_radius: float,
    max_steps: int | None,
) -> _FollowSetup:
    robot = _check_robot(robot)
    L = module_length(robot)
    lpm, n = robot.links_per_module, robot.n
    N = n // lpm
    k = check_int(lead_modules, "lead_modules", minimum=1)
    if k > N:
        raise ValueError(f"lead_modules must be <= the module count {N}, got {lead_modules}")
    check_choice(interpolation, INTERPOLATIONS, "interpolation")
    check_choice(method, LEAD_METHODS, "method")
    link_radius = check_positive(link_radius, "link_radius", allow_zero=True)
    spheres = Spheres.coerce(obstacles) if obstacles is not None else None
    pts = as_points(path, "path")
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise ValueError(f"path must have shape (k, 3) with k >= 2 (a polyline in mm), got shape {pts.shape}")
    cum = arc_length(pts)
    if cum[-1] <= LENGTH_EPS_MM:
        raise ValueError("path has zero length")
    m = _sub_steps_per_step(step_mm, k * L, k, L)
    if max_steps is not None:
        max_steps = check_int(max_steps, "max_steps", minimum=1, maximum=MAX_FOLLOW_STATES)
    # module steps until the lead has run the path (it stops at the path end), times states per step
    steps = cum[-1] / (k * L) + 2.0
    if max_steps is not None:
        steps = min(steps, max_steps)
    if steps * m > MAX_FOLLOW_STATES:
        raise ValueError(
            f"a {cum[-1]:.6g} mm path with step_mm {step_mm} mm needs about {steps * m:.3g} states; at most "
            f"{MAX_FOLLOW_STATES} (snakeik.model.bounds.MAX_FOLLOW_STATES): use a larger step_mm or max_steps"
        )
    s0 = _start_insertion(robot, pts[0], N * L)
    lead = robot.sub_chain(n - k * lpm, n)
    gap = surface_gap(lead) if k == 1 else chord_gap(LEAD_CHORD_FRACTION * k * L)
    return _FollowSetup(
        robot=robot,
        path=pts,
        cum=cum,
        module_length_mm=L,
        lead_modules=k,
        sub_steps=m,
        start_insertion_mm=s0,
        lead=lead,
        lead_gap=gap,
        interpolation=interpolation,
        method=method,
        criterion=criterion,
        obstacles=spheres,
        link_radius=link_radius,
        max_steps=max_steps,
    )


def _module_step(
    setup: _FollowSetup, t: int, q: NDArray[np.float64], s: float, u: float
) -> _ModuleStep | None:
    """Step ``t``: advance the stage, shift the modules, solve the lead (None at the path's end)."""
    lb = setup.lead_base
    s_new = s + setup.advance_mm
    q_new = shift_modules(q, setup.lead_modules, setup.robot.links_per_module)
    T_lb = setup.frames(s_new, q_new)[lb]
    hit = setup.crossing(T_lb, u)
    if hit is None:
        return None
    sol = setup.solve_lead(T_lb, hit.point, q[lb:])
    q_new[lb:] = sol.q
    state = _State(s_new, q_new, t, 1.0, True, hit.point, hit.arc_mm, sol.error_mm, sol.status)
    return _ModuleStep(state=state, arc_mm=hit.arc_mm)


def _sub_steps(
    setup: _FollowSetup,
    t: int,
    before: _State,
    after: _State,
    u: float,
    history: list[NDArray[np.float64]],
) -> list[_State]:
    """The ``m - 1`` states between two module-step states (``interpolation``)."""
    m, lb = setup.sub_steps, setup.lead_base
    if m == 1:
        return []
    k, lpm = setup.lead_modules, setup.robot.links_per_module
    fr = np.arange(1, m) / m
    Q = interpolate_states(before.q, after.q, fr)
    u_sub, ref = u, before.q[lb:]
    out = []
    for i, (f, qi) in enumerate(zip(fr, Q, strict=True)):
        si = before.insertion + f * setup.advance_mm
        if setup.interpolation == "replay":
            # fractional shift: every follower takes the angles the module ahead had
            # one step (lead_modules * L of insertion) earlier
            qi = shift_modules(history[i], k, lpm)
            qi[lb:] = Q[i, lb:]
        F = setup.frames(si, qi)
        hit = None if setup.interpolation == "joint" else setup.crossing(F[lb], u_sub)
        if hit is None:  # "joint", or the path ends inside the lead's reach: keep the interpolated lead
            out.append(_State(si, qi, t, float(f), False, F[-1, :3, 3], math.nan, 0.0, int(Status.REACHED)))
            continue
        u_sub = hit.arc_mm
        sol = setup.solve_lead(F[lb], hit.point, ref)
        qi = qi.copy()
        qi[lb:] = sol.q
        ref = sol.q
        out.append(_State(si, qi, t, float(f), False, hit.point, u_sub, sol.error_mm, sol.status))
    return out


def _plan(setup: _FollowSetup, states: list[_State], stop: str) -> FollowPlan:
    robot = setup.robot
    S = np.array([r.insertion for r in states])
    Q = np.array([r.q for r in states])
    joints = np.array([fk_joints(robot.with_insertion(si), qi) for si, qi in zip(S, Q, strict=True)])
    return FollowPlan(
        robot=robot,
        path=setup.path,
        q=Q,
        insertion=S,
        joints=joints,
        step=np.array([r.step for r in states], dtype=int),
        fraction=np.array([r.fraction for r in states]),
        is_key=np.array([r.is_key for r in states], dtype=bool),
        target=np.array([r.target for r in states]),
        target_arc=np.array([r.target_arc for r in states]),
        ik_error_mm=np.array([r.ik_error_mm for r in states]),
        status=np.array([r.status for r in states], dtype=np.int8),
        module_length_mm=setup.module_length_mm,
        lead_modules=setup.lead_modules,
        interpolation=setup.interpolation,
        method=setup.method,
        stop_reason=stop,
    )


def plan_follow(
    robot: Robot,
    path: ArrayLike,
    *,
    lead_modules: int = 1,
    step_mm: float | None = None,
    interpolation: str = "replay",
    method: str = "exact",
    criterion: str = "closest",
    obstacles: ObstaclesLike | None = None,
    link_radius: float = LINK_RADIUS_MM,
    max_steps: int | None = None,
) -> FollowPlan:
    """Plan follow-the-lead motion of the whole snake along a tip path.

    The snake starts straight along the stage axis with its tip at ``path[0]``
    (so it is retracted behind the path's start by its own length).  Each module
    step advances the stage by ``lead_modules * L``, shifts the angles by
    ``lead_modules`` modules (:func:`shift_modules`) and solves the lead's IK to
    the next via-point (:mod:`snakeik.motion.lead`):

    - 1-module lead (default, the paper's lead module, 2 DOF): the via-point is the
      first point where the path leaves the lead's reachable surface (the outer sheet
      ``hypot(rho - 11, z) = 53.12`` in the lead's base frame), so every via-point is
      reached exactly and the lead has no redundancy to spend;
    - lead of >= 2 modules (redundant): the first path point at
      ``LEAD_CHORD_FRACTION * lead length`` from the lead's base; the exact solver's
      ``criterion`` (``"closest"`` to the previous lead angles = continuity,
      ``"clearance"``, ``"limits"``) picks the configuration.

    Parameters
    ----------
    robot : Robot
        ``N`` identical modules straight along +X at zero angles (see :func:`module_length`).
    path : array_like, shape (k, 3)
        Tip path as a dense polyline (e.g. :func:`snakeik.motion.curves.catmull_rom`), mm,
        world frame; ``path[0]`` must lie on the stage axis (base X).
    lead_modules : int
        Modules in the lead (1 .. N).
    step_mm : float, optional
        Stage advance per state, mm; default one step (``lead_modules * L``).  A
        smaller value is rounded down to ``lead_modules * L / m`` for a whole ``m``.
    interpolation : {"replay", "track", "joint"}
        Between module steps.  ``"replay"``: the lead re-solves IK to stay on the
        path at every sub-step and every follower takes the angles the module ahead
        had at the same sub-step of the previous module step (exact, like the module
        steps).  ``"track"``: the lead re-solves IK, the followers interpolate in
        joint space between the two module-step states.  ``"joint"``: every joint
        interpolates between the two module-step states (the tip leaves the path).
    method : {"exact"}
        Lead IK: :func:`snakeik.solve` with ``method="exact"``.
    criterion : str
        Exact solver's choice among solutions (``"closest"`` uses the previous lead
        angles as ``reference``).
    obstacles : Spheres or (centers, radii), optional
        Obstacles, mm; passed to the exact solver (and to :func:`follow_metrics` by the CLI).
    link_radius : float
        Capsule radius of the links, mm.
    max_steps : int, optional
        Stop after this many module steps.

    Returns
    -------
    FollowPlan

    Raises
    ------
    ValueError
        If the robot is not a chain of identical straight modules, the path is not
        on the stage axis at its start, or an option is invalid.
    """
    setup = _follow_setup(
        robot,
        path,
        lead_modules=lead_modules,
        step_mm=step_mm,
        interpolation=interpolation,
        method=method,
        criterion=criterion,
        obstacles=obstacles,
        link_radius=link_radius,
        max_steps=max_steps,
    )
    n, m = setup.robot.n, setup.sub_steps
    ilim = setup.robot.insertion_limits
    state = _State(
        setup.start_insertion_mm,
        np.zeros(n),
        0,
        0.0,
        True,
        setup.path[0].copy(),
        0.0,
        0.0,
        int(Status.REACHED),
    )
    states = [state]
    u = 0.0
    # sub-step states of the previous step; before the start the snake was straight
    history = [np.zeros(n)] * m
    stop = "path end"
    t = 0
    while True:
        if setup.max_steps is not None and t >= setup.max_steps:
            stop = "max_steps"
            break
        if not (ilim[0] <= state.insertion + setup.advance_mm <= ilim[1]):
            stop = "insertion limit"
            break
        step = _module_step(setup, t + 1, state.q, state.insertion, u)
        if step is None:
            break
        t += 1
        between = _sub_steps(setup, t, state, step.state, u, history)
        history = [*(b.q for b in between), step.state.q]
        states += [*between, step.state]
        state, u = step.state, step.arc_mm
    return _plan(setup, states, stop)


# ----------------------------------------------------------------------------- metrics
def _link_points(joints: NDArray[np.float64], per_link: int = 4) -> NDArray[np.float64]:
    """Points along every link, shape (..., n * per_link + 1, 3)."""
    a, b = joints[..., :-1, :], joints[..., 1:, :]
    f = np.arange(per_link) / per_link
    pts = a[..., None, :] + f[:, None] * (b - a)[..., None, :]
    pts = pts.reshape((*joints.shape[:-2], -1, 3))
    return np.concatenate([pts, joints[..., -1:, :]], axis=-2)


@dataclass(frozen=True, eq=False)
class _Deviation:
    """Body deviation from the tip's trace per state, mm."""

    max_mm: NDArray[np.float64]
    mean_mm: NDArray[np.float64]
    joint_max_mm: NDArray[np.float64]


def _deviation(plan: FollowPlan) -> _Deviation:
    J, lpm = plan.joints, plan.robot.links_per_module
    T = J.shape[0]
    start, tip = J[0, 0], J[:, -1]
    dev, dev_mean, jdev = np.zeros(T), np.zeros(T), np.zeros(T)
    for i in range(T):
        trace = np.vstack([start[None], tip[: i + 1]])
        d_mod = polyline_distance(J[i, 0:-1:lpm], trace)  # P_0 .. P_{N-1}
        d_all = polyline_distance(J[i, :-1], trace)
        dev[i], dev_mean[i], jdev[i] = d_mod.max(), d_mod.mean(), d_all.max()
    return _Deviation(max_mm=dev, mean_mm=dev_mean, joint_max_mm=jdev)


@dataclass(frozen=True, eq=False)
class _PoseRepeat:
    """Per module step: follower vs predecessor pose error (mm), and whether the step was exact."""

    error_mm: NDArray[np.float64]
    exact: NDArray[np.bool_]


def _pose_repeat(plan: FollowPlan) -> _PoseRepeat:
    J, lpm = plan.joints, plan.robot.links_per_module
    N, k = plan.n_modules, plan.lead_modules
    keys = np.flatnonzero(plan.is_key)
    rep, exact = [], []
    for a, b in itertools.pairwise(keys):
        worst = 0.0
        for j in range(N - k):
            now = J[b, j * lpm : (j + 1) * lpm + 1]
            before = J[a, (j + k) * lpm : (j + k + 1) * lpm + 1]
            worst = max(worst, float(norm_last(now - before).max()))
        rep.append(worst)
        exact.append(bool(np.all(np.abs(wrap_angle(plan.q[a, : k * lpm])) <= ANGLE_EPS_RAD)))
    return _PoseRepeat(error_mm=np.array(rep), exact=np.array(exact, dtype=bool))


def _collision_events(
    plan: FollowPlan, clearance_mm: NDArray[np.float64], names: tuple[str, ...]
) -> tuple[CollisionEvent, ...]:
    lpm = plan.robot.links_per_module
    return tuple(
        CollisionEvent(
            state=int(i),
            step=int(plan.step[i]),
            link=int(link) + 1,
            module=int(link) // lpm + 1,
            obstacle=names[o],
            clearance_mm=float(clearance_mm[i, link, o]),
        )
        for i, link, o in zip(*np.nonzero(clearance_mm < 0.0), strict=True)
    )


def follow_metrics(
    plan: FollowPlan,
    *,
    obstacles: ObstaclesLike | None = None,
    link_radius: float = LINK_RADIUS_MM,
    lumen_radius: float | None = None,
) -> FollowMetrics:
    """Tip error, body deviation from the traced path, pose repeat error and collisions.

    Parameters
    ----------
    plan : FollowPlan
    obstacles : Spheres or (centers, radii), optional
        Obstacles, mm; every link of every module is checked at every state.
    link_radius : float
        Capsule radius, mm.
    lumen_radius : float, optional
        Lumen radius around ``plan.path`` (its center-line), mm; enables ``wall_clearance_mm``.

    Returns
    -------
    FollowMetrics
    """
    if not isinstance(plan, FollowPlan):
        raise TypeError(f"plan must be a FollowPlan (from plan_follow), got {type(plan).__name__}")
    link_radius = check_positive(link_radius, "link_radius", allow_zero=True)
    J = plan.joints
    dev = _deviation(plan)
    rep = _pose_repeat(plan)
    names: tuple[str, ...] = ()
    if obstacles is not None:
        spheres = Spheres.coerce(obstacles)
        clr = capsule_sphere_clearance(J, spheres.centers, spheres.radii, link_radius)
        names = tuple(spheres.names or ())
    else:
        clr = np.zeros((J.shape[0], plan.robot.n, 0))
    wall = None
    if lumen_radius is not None:
        lumen_radius = check_positive(lumen_radius, "lumen_radius")
        center = np.vstack([J[0, 0][None], plan.path])  # the straight start along the stage axis
        wall = lumen_radius - link_radius - polyline_distance(_link_points(J), center).max(axis=-1)
    return FollowMetrics(
        tip_error_mm=polyline_distance(J[:, -1], plan.path),
        deviation_mm=dev.max_mm,
        deviation_mean_mm=dev.mean_mm,
        joint_deviation_mm=dev.joint_max_mm,
        pose_repeat_error_mm=rep.error_mm,
        exact_transition=rep.exact,
        clearance_mm=clr,
        collisions=_collision_events(plan, clr, names),
        wall_clearance_mm=wall,
        robot_length_mm=plan.robot_length_mm,
        is_key=plan.is_key.copy(),
        obstacle_names=names,
    )


# ----------------------------------------------------------------------------- scenes
@dataclass(frozen=True, eq=False)
class FollowScene:
    """A scene (:class:`snakeik.safety.scene.Scene`) plus its lumen.

    Attributes
    ----------
    scene : Scene
        Obstacles, robot name, link radius; ``scene.path`` holds the lumen's
        center-line control points (``type = "points"``).
    centerline : ndarray, shape (k, 3)
        The dense center-line (the tip path), mm.
    lumen_radius : float or None
        Lumen radius, mm.
    """

    scene: Scene
    centerline: NDArray[np.float64]
    lumen_radius: float | None

    @property
    def obstacles(self) -> Spheres:
        """The scene's obstacles."""
        return self.scene.obstacles

    @property
    def link_radius(self) -> float:
        """The scene's link radius, mm."""
        return float(self.scene.link_radius)


_SCENES_DIR = Path(__file__).resolve().parent.parent / "data" / "scenes"
_LUMEN_KEYS = {"radius", "spline", "points_per_segment", "samples_per_segment", "start_tangent"}


@dataclass(frozen=True, eq=False)
class _Lumen:
    centerline: NDArray[np.float64]
    radius: float | None


def _lumen_from(data: object, where: str, control: NDArray[np.float64]) -> _Lumen:
    """The ``[lumen]`` table: the dense center-line through ``control`` and the radius."""
    if data is None:
        return _Lumen(control, None)
    if not isinstance(data, dict):
        raise ValueError(f"{where}: lumen must be a table, got {type(data).__name__}")
    unknown = sorted(set(data) - _LUMEN_KEYS)
    if unknown:
        allowed = sorted(_LUMEN_KEYS - {"samples_per_segment"})
        raise ValueError(f"{where}: lumen: unknown key(s) {unknown}; allowed: {allowed}")
    radius = data.get("radius")
    if radius is not None:
        radius = check_positive(radius, f"{where}: lumen.radius")
    spline = data.get("spline", "catmull-rom")
    check_choice(spline, ("catmull-rom", "polyline"), f"{where}: lumen.spline")
    if spline == "polyline":
        return _Lumen(control, radius)
    key = "points_per_segment"
    if "samples_per_segment" in data:
        if key in data:
            raise ValueError(
                f"{where}: lumen: give 'points_per_segment' or its old name 'samples_per_segment', not both"
            )
        warnings.warn(
            f"{where}: lumen key 'samples_per_segment' is deprecated, use 'points_per_segment'",
            DeprecationWarning,
            stacklevel=4,
        )
        key = "samples_per_segment"
    pps = data.get(key, 24)
    if isinstance(pps, bool) or not isinstance(pps, int):
        raise TypeError(f"{where}: lumen.{key} must be an integer, got {pps!r}")
    return _Lumen(catmull_rom(control, pps, start_tangent=data.get("start_tangent")), radius)


def load_follow_scene(path: str | Path) -> FollowScene:
    """Read a follow-the-lead scene (TOML/JSON, or a built-in name such as ``"lumen_demo"``).

    The file is a :mod:`snakeik.safety.scene` file (``[[obstacles]]``, ``[path]`` with
    ``type = "points"``, ``robot``, ``link_radius_mm``) plus an optional
    ``[lumen]`` table read here::

        [lumen]
        radius = 10.0                 # mm
        spline = "catmull-rom"        # or "polyline": the path points as they are
        points_per_segment = 24       # (old name samples_per_segment still read)
        start_tangent = [1.0, 0.0, 0.0]

    Parameters
    ----------
    path : str or Path
        Scene file, or the name of a built-in scene.

    Returns
    -------
    FollowScene

    Raises
    ------
    FileNotFoundError, ValueError
    """
    from snakeik.model.files import read_mapping

    p = Path(path)
    if not p.is_file():
        builtin = _SCENES_DIR / f"{path}.toml"
        if builtin.is_file():
            p = builtin
        else:
            raise FileNotFoundError(f"scene file not found: {str(path)!r}")
    data = dict(read_mapping(p, "scene"))
    lumen = data.pop("lumen", None)
    scene = Scene.from_dict(data, source=p.name, base_dir=str(p.resolve().parent))
    control = scene.path.dense()
    if control.shape[0] < 2:
        raise ValueError(
            f"{p.name}: path needs at least 2 points for follow-the-lead, got {control.shape[0]}"
        )
    lum = _lumen_from(lumen, p.name, control)
    return FollowScene(scene=scene, centerline=lum.centerline, lumen_radius=lum.radius)
