"""Planning follow-the-lead motion: :func:`plan_follow` and its result, :class:`FollowPlan`.

The snake starts straight along the stage axis with its tip at the path's start.  Each
*module step*

1. advances the stage by ``lead_modules`` module lengths ``L`` (64.12 mm for the paper's
   module: 11 + 53.12 mm, straight along X at zero angles);
2. shifts joint angles ``lead_modules`` modules towards the base
   (:func:`~snakeik.motion.follow.shift_modules`);
3. solves the lead's IK to the next via-point, expressed in the lead's base frame
   (FK of the followers and the stage; :mod:`snakeik.motion.follow.lead`).

This reproduces the tip's path with the body *exactly* while the module(s) leaving the
stage are straight -- see ``docs/follow_the_lead.md`` for the derivation -- and only
approximately between module steps, where the motion is interpolated
(:data:`INTERPOLATIONS`).  The plan is a sequence of *states* (stage insertion and joint
angles): one per module step and one per sub-step between.  Lengths in mm, angles in rad.

References
----------
Omisore et al. (2017), Introduction and "Conclusion and future works"
(trans-rotational follow-the-lead); standard DH, Eq. 14.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.ik.bound_solver import Solver
from snakeik.ik.result import Status
from snakeik.model.bounds import MAX_FOLLOW_STATES
from snakeik.model.geometry import norm_last
from snakeik.model.kinematics import fk_joints
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import EXACT_TOL_MM, LENGTH_EPS_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_points, check_choice, check_int, check_positive
from snakeik.motion.curves import arc_length
from snakeik.motion.follow.lead import core_solves_lead, follow_core, lead_gap, solve_lead
from snakeik.motion.follow.shift import interpolate_states, module_length, shift_modules
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

__all__ = ["INTERPOLATIONS", "LEAD_CHORD_FRACTION", "LEAD_METHODS", "FollowPlan", "plan_follow"]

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
    core: _core.FollowLead  # the compiled step: via-points, and the lead's IK unless it reads obstacles
    interpolation: str
    method: str
    criterion: str
    obstacles: Obstacles | None
    link_radius: float
    max_steps: int | None
    lead_ik: Solver | None  # the lead's exact solver, bound once (None for "clearance": it reads obstacles)

    @property
    def advance_mm(self) -> float:
        """Stage advance per module step, ``lead_modules * L``."""
        return self.lead_modules * self.module_length_mm

    @property
    def lead_base(self) -> int:
        """Frame index of the lead's base (first lead joint index)."""
        return self.robot.n - self.lead_modules * self.robot.links_per_module

    @property
    def solves_lead(self) -> bool:
        """The compiled step solves the lead's IK too (else :meth:`solve_lead` does)."""
        return core_solves_lead(self.core)

    def joints(self, insertion: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
        """``fk_joints`` of states ``(T,)`` mm, ``(T, n)`` rad: shape (T, n + 1, 3), mm.

        The stage moves the whole chain along base X (``P_0(s) = B Tx(s)``), so every point of a state is its
        point at ``s = 0`` plus ``s`` times the base's X axis.
        """
        at0 = fk_joints(self.robot_at_zero, q)
        return np.asarray(at0 + insertion[:, None, None] * self.robot.base[:3, 0], dtype=np.float64)

    @cached_property
    def robot_at_zero(self) -> Robot:
        """The snake with its stage at 0 (built once: :meth:`joints` runs per state)."""
        return self.robot.with_insertion(0.0)

    def solve_at(
        self, insertion: float, q: NDArray[np.float64], u: float, reference: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float, int] | None:
        """At state ``(insertion, q)``: the via-point from arc ``u``, the lead solved nearest ``reference``.

        Returns ``(q with the lead's angles solved, target (3,), its arc mm, error mm, status)``, or None
        where the path does not leave the lead's reach after ``u``.
        """
        core = self.core
        if self.solves_lead:
            found, q_new, point, arc, err, status = core.solve_at(insertion, q, u, reference)
            return (q_new, np.array(point), arc, err, status) if found else None
        T = core.lead_frame(insertion, q)
        found, point, arc = core.crossing(T, u)
        if not found:
            return None
        target = np.array(point)
        sol = solve_lead(
            self.lead,
            T,
            target,
            reference,
            criterion=self.criterion,
            obstacles=self.obstacles,
            link_radius=self.link_radius,
            ik=self.lead_ik,
        )
        q_new = q.copy()
        q_new[self.lead_base :] = sol.q
        return q_new, target, arc, sol.error_mm, sol.status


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
    robot = check_robot(robot)
    L = module_length(robot)
    lpm, n = robot.links_per_module, robot.n
    N = n // lpm
    k = check_int(lead_modules, "lead_modules", minimum=1)
    if k > N:
        raise ValueError(f"lead_modules must be <= the module count {N}, got {lead_modules}")
    check_choice(interpolation, INTERPOLATIONS, "interpolation")
    check_choice(method, LEAD_METHODS, "method")
    link_radius = check_positive(link_radius, "link_radius", allow_zero=True)
    spheres = Obstacles.coerce(obstacles) if obstacles is not None else None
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
    gap = lead_gap(lead, k, LEAD_CHORD_FRACTION * k * L)
    # "clearance" reads the obstacles in the lead's moving base frame: solve_lead solves it call by call
    lead_ik = None if criterion == "clearance" else Solver(lead, "exact", criterion=criterion)
    core = follow_core(robot, pts, cum, lead_modules=k, module_length_mm=L, gap=gap, ik=lead_ik)
    return _FollowSetup(
        robot=robot,
        path=pts,
        cum=cum,
        module_length_mm=L,
        lead_modules=k,
        sub_steps=m,
        start_insertion_mm=s0,
        lead=lead,
        core=core,
        interpolation=interpolation,
        method=method,
        criterion=criterion,
        obstacles=spheres,
        link_radius=link_radius,
        max_steps=max_steps,
        lead_ik=lead_ik,
    )


def _module_step(
    setup: _FollowSetup, t: int, q: NDArray[np.float64], s: float, u: float
) -> _ModuleStep | None:
    """Step ``t``: advance the stage, shift the modules, solve the lead (None at the path's end)."""
    s_new = s + setup.advance_mm
    if setup.solves_lead:  # one call of the compiled step
        found, s_new, q_new, point, arc, err, status = setup.core.step(s, q, u)
        if not found:
            return None
        target = np.array(point)
    else:
        q_shift = shift_modules(q, setup.lead_modules, setup.robot.links_per_module)
        hit = setup.solve_at(s_new, q_shift, u, q[setup.lead_base :])
        if hit is None:
            return None
        q_new, target, arc, err, status = hit
    state = _State(s_new, q_new, t, 1.0, True, target, arc, err, status)
    return _ModuleStep(state=state, arc_mm=arc)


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
        hit = None if setup.interpolation == "joint" else setup.solve_at(si, qi, u_sub, ref)
        if hit is None:  # "joint", or the path ends inside the lead's reach: keep the interpolated lead
            tip = setup.joints(np.array([si]), qi[None])[0, -1]
            out.append(_State(si, qi, t, float(f), False, tip, math.nan, 0.0, int(Status.REACHED)))
            continue
        qi, target, u_sub, err, status = hit
        ref = qi[lb:]
        out.append(_State(si, qi, t, float(f), False, target, u_sub, err, status))
    return out


def _plan(setup: _FollowSetup, states: list[_State], stop: str) -> FollowPlan:
    robot = setup.robot
    S = np.array([r.insertion for r in states])
    Q = np.array([r.q for r in states])
    joints = setup.joints(S, Q)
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
    the next via-point (:mod:`snakeik.motion.follow.lead`):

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
