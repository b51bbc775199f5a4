"""Via-point path following with collision checks at the via-points and in between.

:func:`follow_path` solves each via-point in turn, keeps continuity (the chosen
solution is the one closest to the previous configuration among the
collision-free candidates), and checks each transition: the joint-space segment
``q(s) = q_a + s (q_b - q_a)``, ``s`` in [0, 1], sampled finely enough that no point
of the chain moves more than ``2 sweep_tol_mm`` between samples.

The choice at each via-point is :mod:`snakeik.ik.avoidance`'s
(:func:`~snakeik.ik.avoidance.score_candidates`,
:func:`~snakeik.ik.avoidance.order_candidates`,
:func:`~snakeik.ik.avoidance.choose_candidate`); the path adds the preference
for a candidate whose transition from the previous via-point is collision-free.

Transition sampling bound.  A point on link ``l`` moves, per unit ``s``, by at most
``V = sum_j |dq_j| R_j`` with ``R_j = sum_{k >= j} |link_k|`` (joint ``j`` turns the
rest of the chain about an axis through its origin, and every point beyond it is
within ``R_j`` of that axis).  With ``K = ceil(V / (2 sweep_tol_mm))`` equal steps,
every intermediate configuration is within ``sweep_tol_mm`` (per point) of a sample,
and the capsule clearance is 1-Lipschitz in the link end points, so
``true min clearance >= sampled min clearance - sweep_tol_mm``: any penetration
deeper than ``sweep_tol_mm`` is caught.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.avoidance import (
    BISECTOR_FRACTIONS,
    FAMILY_SAMPLES,
    SELECTIONS,
    Candidates,
    candidate_status,
    choose_candidate,
    exact_candidates,
    order_candidates,
    paper_admissible,
    paper_candidates,
    score_candidates,
)
from snakeik.ik.bound_solver import Solver
from snakeik.ik.result import IKResult, Status
from snakeik.model.bounds import MAX_THETA1_SAMPLES, MAX_TRANSITION_STEPS
from snakeik.model.geometry import norm_last
from snakeik.model.kinematics import fk
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import EXACT_TOL_MM, LINK_RADIUS_MM, PAPER_TOL_MM, SWEEP_TOL_MM
from snakeik.model.validate import as_joints, as_points, check_choice, check_int, check_positive
from snakeik.safety.collision import DETECTORS, check_collisions
from snakeik.safety.obstacles import Obstacles, ObstaclesLike, Spheres
from snakeik.safety.scene import Scene

__all__ = [
    "PATH_METHODS",
    "SELECTIONS",
    "PathResult",
    "TransitionCheck",
    "check_transition",
    "follow_path",
    "follow_scene",
    "transition_steps",
]

#: IK methods :func:`follow_path` supports.
PATH_METHODS = ("exact", "paper")
_STOP_CHOICES = ("continue", "stop")
#: How many of the preferred collision-free candidates get a transition check.
_TRANSITION_TRIES = 12


# --------------------------------------------------------------------------- transitions
def transition_steps(
    robot: Robot, q_a: ArrayLike, q_b: ArrayLike, *, sweep_tol_mm: float = SWEEP_TOL_MM
) -> int:
    """Number of equal joint-space steps for a transition (see the module docstring).

    Parameters
    ----------
    robot : Robot
    q_a, q_b : array_like, shape (n,)
        End configurations, rad.
    sweep_tol_mm : float
        Largest distance (mm) from any intermediate link point to its nearest sample.

    Returns
    -------
    int
        ``K >= 1``; the samples are ``s = 0, 1/K, ..., 1``.
    """
    tol = check_positive(sweep_tol_mm, "sweep_tol_mm")
    dq = np.abs(as_joints(q_b, robot.n, "q_b") - as_joints(q_a, robot.n, "q_a"))
    lengths = np.hypot(robot.a, robot.d)
    reach_beyond = np.cumsum(lengths[::-1])[::-1]  # R_j = sum_{k >= j} |link_k|
    speed = float(dq @ reach_beyond)
    steps = speed / (2.0 * tol)
    if not steps <= MAX_TRANSITION_STEPS:
        raise ValueError(
            f"sweep_tol_mm {tol} mm needs {steps:.3g} steps for this transition; at most "
            f"{MAX_TRANSITION_STEPS} (snakeik.model.bounds.MAX_TRANSITION_STEPS): use a larger sweep_tol_mm"
        )
    return max(1, math.ceil(steps))


@dataclass(frozen=True, eq=False)
class TransitionCheck:
    """Collisions along one joint-space transition (:func:`check_transition`).

    Attributes
    ----------
    collides : ndarray of bool, shape (n, m)
        Link-obstacle pairs flagged at any sample.
    min_clearance_mm : float
        Smallest sampled capsule clearance, mm (``inf`` without obstacles); the true
        minimum is at least this minus ``sweep_tol_mm``.
    steps : int
        ``K`` (the transition is checked at ``K + 1`` configurations).
    """

    collides: NDArray[np.bool_]
    min_clearance_mm: float
    steps: int

    @property
    def any(self) -> bool:
        """Whether any pair collides anywhere along the transition."""
        return bool(self.collides.any())


def check_transition(
    robot: Robot,
    q_a: ArrayLike,
    q_b: ArrayLike,
    obstacles: ObstaclesLike,
    *,
    detector: str = "capsule",
    link_radius: float = LINK_RADIUS_MM,
    margin_mm: float = 0.0,
    sweep_tol_mm: float = SWEEP_TOL_MM,
) -> TransitionCheck:
    """Collisions along the straight joint-space move from ``q_a`` to ``q_b``.

    Parameters
    ----------
    robot : Robot
    q_a, q_b : array_like, shape (n,)
        End configurations, rad.
    obstacles : Spheres, Obstacles (spheres and meshes), Scene, or (centers (m, 3), radii (m,))
        Obstacles, mm.
    detector : {"capsule", "paper"}
        Test deciding what collides (the clearance is always the capsule's).
    link_radius : float
        Capsule radius, mm.
    margin_mm : float
        Required clearance, mm (>= 0).
    sweep_tol_mm : float
        Sampling resolution, mm (:func:`transition_steps`).

    Returns
    -------
    TransitionCheck
    """
    spheres = Obstacles.coerce(obstacles)
    K = transition_steps(robot, q_a, q_b, sweep_tol_mm=sweep_tol_mm)
    qa, qb = np.asarray(q_a, float), np.asarray(q_b, float)
    s = np.linspace(0.0, 1.0, K + 1)[:, None]
    qs = qa + s * (qb - qa)
    cap = check_collisions(
        robot, qs, spheres, detector="capsule", link_radius=link_radius, margin_mm=margin_mm
    )
    if detector == "capsule":
        hits = cap.collides
    else:
        hits = check_collisions(robot, qs, spheres, detector="paper", margin_mm=margin_mm).collides
    mc = float(cap.min_clearance_mm.min()) if len(spheres) else math.inf
    return TransitionCheck(collides=np.asarray(hits.any(axis=0)), min_clearance_mm=mc, steps=K)


# --------------------------------------------------------------------------- result
def _ro(a: ArrayLike) -> NDArray[Any]:
    out = np.array(a)
    out.setflags(write=False)
    return out


def _pairs(flags: NDArray[np.bool_], names: tuple[str, ...]) -> list[tuple[int, str]]:
    return [(int(link) + 1, names[int(k)]) for link, k in zip(*np.nonzero(flags), strict=True)]


@dataclass(frozen=True, eq=False)
class PathResult:
    """Outcome of :func:`follow_path` (``k`` via-points attempted, ``n`` links, ``m`` obstacles).

    Attributes
    ----------
    targets : ndarray, shape (K, 3)
        All via-points given, mm.
    q : ndarray, shape (k, n)
        Chosen joint angles per attempted via-point, rad (for an unreachable one,
        the nearest configuration the method found).
    tip : ndarray, shape (k, 3)
        ``fk(q)``, mm.
    error_mm : ndarray, shape (k,)
        Tip error, mm.
    status : ndarray of int8, shape (k,)
        :class:`Status` per via-point: REACHED (and collision-free), COLLISION (the
        chosen configuration collides), UNREACHABLE / APPROXIMATE (not reached).
    min_clearance_mm : ndarray, shape (k,)
        Smallest capsule clearance of the chosen configuration, mm.
    collisions : ndarray of bool, shape (k, n, m)
        Link-obstacle pairs flagged by ``detector`` at each via-point.
    transition_collisions : ndarray of bool, shape (k - 1, n, m)
        Pairs flagged anywhere along each transition.
    transition_min_clearance_mm : ndarray, shape (k - 1,)
        Smallest sampled capsule clearance along each transition, mm.
    max_joint_step : ndarray, shape (k - 1,)
        ``max_j |q_{i+1, j} - q_{i, j}|`` per transition, rad.
    transition_steps : ndarray of int, shape (k - 1,)
        Sampling steps used per transition.
    option : tuple of str
        Which candidate was used at each via-point (``"plain"`` without avoidance).
    unreachable : tuple of int
        Indices of via-points not reached within the method's tolerance.
    stopped_at : int or None
        Index where the path stopped (``on_unreachable="stop"``), else None.
    method, detector, selection : str
    avoid : bool
    link_radius, tolerance_mm, sweep_tol_mm : float
    obstacle_names : tuple of str
    """

    targets: NDArray[np.float64]
    q: NDArray[np.float64]
    tip: NDArray[np.float64]
    error_mm: NDArray[np.float64]
    status: NDArray[np.int8]
    min_clearance_mm: NDArray[np.float64]
    collisions: NDArray[np.bool_]
    transition_collisions: NDArray[np.bool_]
    transition_min_clearance_mm: NDArray[np.float64]
    max_joint_step: NDArray[np.float64]
    transition_steps: NDArray[np.int_]
    option: tuple[str, ...]
    unreachable: tuple[int, ...]
    stopped_at: int | None
    method: str
    detector: str
    selection: str
    avoid: bool
    link_radius: float
    tolerance_mm: float
    sweep_tol_mm: float
    obstacle_names: tuple[str, ...] = field(default=())

    @property
    def n_via_collisions(self) -> int:
        """Via-points whose chosen configuration collides."""
        return int(np.count_nonzero(self.collisions.any(axis=(-2, -1))))

    @property
    def n_transition_collisions(self) -> int:
        """Transitions along which some pair collides."""
        return int(np.count_nonzero(self.transition_collisions.any(axis=(-2, -1))))

    @property
    def collision_free(self) -> bool:
        """No collision at any via-point or along any transition."""
        return self.n_via_collisions == 0 and self.n_transition_collisions == 0

    def collision_pairs(self) -> dict[str, list[tuple[int, str]]]:
        """Flagged pairs per via-point and transition (1-based ``P``).

        Returns
        -------
        dict
            ``{"P3": [(link, obstacle name), ...], "P1-P2": [...]}``, links 1-based.
        """
        out = {}
        for i, flags in enumerate(self.collisions):
            pairs = _pairs(flags, self.obstacle_names)
            if pairs:
                out[f"P{i + 1}"] = pairs
        for i, flags in enumerate(self.transition_collisions):
            pairs = _pairs(flags, self.obstacle_names)
            if pairs:
                out[f"P{i + 1}-P{i + 2}"] = pairs
        return out

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python numbers and lists (e.g. for JSON)."""
        return {
            "method": self.method,
            "avoid": self.avoid,
            "detector": self.detector,
            "selection": self.selection,
            "link_radius_mm": self.link_radius,
            "tolerance_mm": self.tolerance_mm,
            "sweep_tol_mm": self.sweep_tol_mm,
            "targets": self.targets.tolist(),
            "q": self.q.tolist(),
            "tip": self.tip.tolist(),
            "error_mm": self.error_mm.tolist(),
            "status": [Status(int(s)).name for s in self.status],
            "min_clearance_mm": self.min_clearance_mm.tolist(),
            "transition_min_clearance_mm": self.transition_min_clearance_mm.tolist(),
            "max_joint_step_rad": self.max_joint_step.tolist(),
            "transition_steps": self.transition_steps.tolist(),
            "option": list(self.option),
            "unreachable": list(self.unreachable),
            "stopped_at": self.stopped_at,
            "collision_free": self.collision_free,
            "n_via_collisions": self.n_via_collisions,
            "n_transition_collisions": self.n_transition_collisions,
            "collisions": {k: [[link, name] for link, name in v] for k, v in self.collision_pairs().items()},
        }

    def summary(self) -> str:
        """One line: method, collisions, worst clearance, largest joint step."""
        step = float(self.max_joint_step.max()) if self.max_joint_step.size else 0.0
        worst = float(np.min(self.min_clearance_mm)) if self.min_clearance_mm.size else math.inf
        return (
            f"{self.method} ({'avoid' if self.avoid else 'plain'}, {self.detector}): "
            f"{len(self.q)}/{len(self.targets)} via-points, {self.n_via_collisions} colliding via-points, "
            f"{self.n_transition_collisions} colliding transitions, min clearance {worst:.2f} mm, "
            f"max joint step {step:.3f} rad, unreachable {list(self.unreachable)}"
        )


# --------------------------------------------------------------------------- options
@dataclass(frozen=True)
class _PathOptions:
    """Validated options of :func:`follow_path`."""

    method: str
    avoid: bool
    detector: str
    link_radius: float
    margin_mm: float
    selection: str
    on_unreachable: str
    sweep_tol_mm: float
    tol_mm: float
    fractions: tuple[float, ...]
    samples: int


def _path_options(
    *,
    method: str,
    avoid: bool,
    detector: str,
    link_radius: float,
    margin_mm: float,
    selection: str | None,
    on_unreachable: str,
    sweep_tol_mm: float,
    tol_mm: float | None,
    fractions: Sequence[float],
    samples: int,
) -> _PathOptions:
    check_choice(method, PATH_METHODS, "method")
    check_choice(detector, DETECTORS, "detector")
    check_choice(on_unreachable, _STOP_CHOICES, "on_unreachable")
    selection = "closest" if selection is None else selection
    check_choice(selection, SELECTIONS, "selection")
    if not isinstance(avoid, (bool, np.bool_)):
        raise TypeError(f"avoid must be True or False, got {avoid!r}")
    default_tol = PAPER_TOL_MM if method == "paper" else EXACT_TOL_MM
    return _PathOptions(
        method=method,
        avoid=bool(avoid),
        detector=detector,
        link_radius=check_positive(link_radius, "link_radius", allow_zero=True),
        margin_mm=check_positive(margin_mm, "margin_mm", allow_zero=True),
        selection=selection,
        on_unreachable=on_unreachable,
        sweep_tol_mm=check_positive(sweep_tol_mm, "sweep_tol_mm"),
        tol_mm=check_positive(tol_mm if tol_mm is not None else default_tol, "tol_mm"),
        fractions=tuple(fractions),
        samples=check_int(samples, "samples", minimum=1, maximum=MAX_THETA1_SAMPLES),
    )


# --------------------------------------------------------------------------- candidates
class _Solvers:
    """The registry solvers of one :func:`follow_path` call, each a :class:`snakeik.ik.Solver` bound to the
    robot on its first use (robot and options checked once, not at every via-point)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._bound: dict[tuple[str, tuple[tuple[str, Any], ...]], Solver] = {}

    def solve(self, target: NDArray[np.float64], method: str, **options: Any) -> IKResult:
        """``snakeik.solve(robot, target, method, **options)`` through the bound solver of these options."""
        key = (method, tuple(sorted(options.items())))
        ik = self._bound.get(key)
        if ik is None:
            ik = self._bound[key] = Solver(self.robot, method, **options)
        return ik(target)


def _solver_candidate(
    solvers: _Solvers, target: NDArray[np.float64], method: str, label: str, **options: Any
) -> Candidates:
    """The registry solver's one solution as a candidate (its own tolerance)."""
    res = solvers.solve(target, method, **options)
    return Candidates(
        q=np.asarray(res.q, float).reshape(1, -1),
        error_mm=np.atleast_1d(np.asarray(res.error_mm, float)),
        labels=(label,),
        tolerance_mm=float(res.tolerance_mm),
    )


def _plain_candidate(
    robot: Robot,
    target: NDArray[np.float64],
    previous: NDArray[np.float64],
    opts: _PathOptions,
    solvers: _Solvers,
) -> Candidates:
    """The ordinary solution: Eq. 4 (paper), or the family member closest to ``previous`` (exact)."""
    if opts.method == "paper":
        return _solver_candidate(solvers, target, "paper", "plain", tol_mm=opts.tol_mm)
    # the same preference as with avoidance, without the collision filter
    c = exact_candidates(robot, target, samples=opts.samples, reference=previous)
    if not len(c):
        return _solver_candidate(solvers, target, "exact", "plain")
    i = int(order_candidates(c, np.zeros(len(c)), previous, "closest")[0])
    return Candidates(
        q=c.q[i : i + 1], error_mm=c.error_mm[i : i + 1], labels=("plain",), tolerance_mm=c.tolerance_mm
    )


def _avoid_candidates(
    robot: Robot,
    target: NDArray[np.float64],
    previous: NDArray[np.float64],
    opts: _PathOptions,
    solvers: _Solvers,
) -> Candidates:
    """The alternatives avoidance chooses from (:mod:`snakeik.ik.avoidance`)."""
    if opts.method == "paper":
        return paper_candidates(robot, target, fractions=opts.fractions, tol_mm=opts.tol_mm)
    c = exact_candidates(robot, target, samples=opts.samples, reference=previous)
    if len(c):
        return c
    # family empty on the grid: let the exact solver decide
    sol = _solver_candidate(solvers, target, "exact", "exact-solver")
    return Candidates(q=sol.q, error_mm=sol.error_mm, labels=sol.labels, tolerance_mm=EXACT_TOL_MM)


# --------------------------------------------------------------------------- one via-point
@dataclass(frozen=True, eq=False)
class _ViaPoint:
    """The configuration chosen at one via-point."""

    q: NDArray[np.float64]
    status: Status
    label: str


def _transition(
    robot: Robot,
    q_a: NDArray[np.float64],
    q_b: NDArray[np.float64],
    obstacles: Obstacles | Spheres,
    opts: _PathOptions,
) -> TransitionCheck:
    return check_transition(
        robot,
        q_a,
        q_b,
        obstacles,
        detector=opts.detector,
        link_radius=opts.link_radius,
        margin_mm=opts.margin_mm,
        sweep_tol_mm=opts.sweep_tol_mm,
    )


def _solve_via_point(
    robot: Robot,
    index: int,
    target: NDArray[np.float64],
    previous: NDArray[np.float64],
    obstacles: Obstacles | Spheres,
    opts: _PathOptions,
    solvers: _Solvers,
) -> _ViaPoint:
    """Candidates of one via-point, scored and chosen as avoidance does, preferring a clean transition."""
    if opts.avoid:
        cands = _avoid_candidates(robot, target, previous, opts, solvers)
    else:
        cands = _plain_candidate(robot, target, previous, opts, solvers)
    scores = score_candidates(
        robot,
        cands.q,
        obstacles,
        detector=opts.detector,
        link_radius=opts.link_radius,
        margin_mm=opts.margin_mm,
    )
    # admissible: reaches within tol; for the paper method, which misses some
    # reachable targets by several mm, also any alternative no worse than the
    # ordinary (Eq. 4) solution by more than tol (docs/safety.md)
    admissible = paper_admissible(cands) if (opts.method == "paper" and opts.avoid) else cands.reached
    # the paper method's first via-point follows the paper's order (Eq. 4 first)
    first_paper = index == 0 and opts.method == "paper" and opts.selection == "closest"
    order = order_candidates(cands, scores.clearance_mm, previous, "paper" if first_paper else opts.selection)

    def clean_transition(j: int) -> bool:
        return not _transition(robot, previous, cands.q[j], obstacles, opts).any

    choice = choose_candidate(
        scores,
        admissible,
        order,
        accept=clean_transition if index > 0 else None,
        tries=_TRANSITION_TRIES,
    )
    pick, clean = (int(np.argmin(cands.error_mm)), False) if choice is None else (choice.index, choice.clean)
    return _ViaPoint(
        q=cands.q[pick],
        status=candidate_status(bool(cands.reached[pick]), clean, opts.method),
        label=cands.labels[pick] if opts.avoid else "plain",
    )


# --------------------------------------------------------------------------- follow
def follow_path(
    robot: Robot,
    via_points: ArrayLike,
    obstacles: ObstaclesLike | None = None,
    *,
    method: str = "exact",
    avoid: bool = True,
    detector: str = "capsule",
    link_radius: float = LINK_RADIUS_MM,
    margin_mm: float = 0.0,
    selection: str | None = None,
    on_unreachable: str = "continue",
    reference: ArrayLike | None = None,
    sweep_tol_mm: float = SWEEP_TOL_MM,
    tol_mm: float | None = None,
    fractions: Sequence[float] = BISECTOR_FRACTIONS,
    samples: int = FAMILY_SAMPLES,
    plan: str = "via-point",
) -> PathResult:
    """Solve a path of via-points one after the other, with collision checks.

    Parameters
    ----------
    robot : Robot
    via_points : array_like, shape (k, 3)
        Tip targets in order, mm (world frame).
    obstacles : Spheres, Obstacles (spheres and meshes), Scene, or (centers (m, 3), radii (m,)), optional
        Obstacles, mm (none by default).
    method : {"exact", "paper"}
        IK method.
    avoid : bool
        Search alternative solutions (the paper's Eq. 17 + bisector heights, or the
        exact self-motion family) instead of taking the ordinary solution.
    detector : {"capsule", "paper"}
        Test deciding what collides: the exact capsule test or the paper's Eq. 16.
    link_radius : float
        Capsule radius, mm.
    margin_mm : float
        Required clearance, mm (>= 0).
    selection : {"closest", "paper", "safest"}, optional
        Preference among collision-free candidates (default ``"closest"`` to the
        previous configuration).  With ``"closest"`` the paper method's first
        via-point takes the paper's order (Eq. 4 unless it collides, then Eq. 17,
        then bisector heights); the exact method's first via-point is compared with
        ``reference``.  ``"paper"`` applies the paper's order at every via-point.
    on_unreachable : {"continue", "stop"}
        What to do at a via-point not reached within tolerance: keep going from the
        nearest configuration found, or stop there.  Either way it is listed in
        ``unreachable``.
    reference : array_like, shape (n,), optional
        Configuration before the first via-point, rad (default all zeros, the paper's
        default pose); used for continuity only, no transition is checked from it.
    sweep_tol_mm : float
        Transition sampling resolution, mm (module docstring).
    tol_mm : float, optional
        Reach tolerance, mm (default ``PAPER_TOL_MM`` for paper, ``EXACT_TOL_MM`` for exact).
    fractions : sequence of float
        Bisector-height fractions for the paper method's avoidance.
    samples : int
        theta1 samples of the exact family.
    plan : {"via-point", "path"}
        ``"via-point"`` (default): each via-point chosen after the previous one, as
        above.  ``"path"``: the whole path planned at once by
        :func:`snakeik.solve_path` (one continuous solution, its default ``samples``;
        needs ``method="exact"`` and ``avoid=False``; collisions are checked and flagged,
        not avoided);
        ``option`` is ``"path"`` for every via-point.

    Returns
    -------
    PathResult
    """
    robot = check_robot(robot)
    if plan not in ("via-point", "path"):
        raise ValueError(f"plan must be one of ['via-point', 'path'], got {plan!r}")
    if plan == "path" and (method != "exact" or avoid):
        raise ValueError(
            "plan='path' needs method='exact' and avoid=False (snakeik.solve_path plans the IK only)"
        )
    opts = _path_options(
        method=method,
        avoid=avoid,
        detector=detector,
        link_radius=link_radius,
        margin_mm=margin_mm,
        selection=selection,
        on_unreachable=on_unreachable,
        sweep_tol_mm=sweep_tol_mm,
        tol_mm=tol_mm,
        fractions=fractions,
        samples=samples,
    )
    pts = as_points(via_points, "via_points")
    if pts.ndim != 2 or pts.shape[0] == 0:
        raise ValueError(f"via_points must have shape (k, 3) with k >= 1, got shape {pts.shape}")
    spheres = Obstacles.coerce(obstacles if obstacles is not None else Spheres(np.zeros((0, 3)), np.zeros(0)))
    previous = (
        np.zeros(robot.n)
        if reference is None
        else as_joints(reference, robot.n, "reference").reshape(robot.n)
    )

    chosen: list[_ViaPoint] = []
    transitions: list[TransitionCheck] = []
    unreachable: list[int] = []
    stopped = None
    planned = None
    if plan == "path":
        from snakeik.ik.tracking import solve_path

        planned = solve_path(robot, pts, reference=previous, tol_mm=opts.tol_mm).result  # its own samples
    solvers = _Solvers(robot)
    for i, p in enumerate(pts):
        if planned is None:
            via = _solve_via_point(robot, i, p, previous, spheres, opts, solvers)
        else:
            ok = bool(planned.success[i])
            via = _ViaPoint(q=planned.q[i].copy(), status=candidate_status(ok, True, "exact"), label="path")
        if via.status in (Status.UNREACHABLE, Status.APPROXIMATE):
            unreachable.append(i)
        if i > 0:
            transitions.append(_transition(robot, previous, via.q, spheres, opts))
        chosen.append(via)
        previous = via.q
        if via.status in (Status.UNREACHABLE, Status.APPROXIMATE) and opts.on_unreachable == "stop":
            stopped = i
            break
    return _path_result(robot, pts, spheres, chosen, transitions, tuple(unreachable), stopped, opts)


def _path_result(
    robot: Robot,
    pts: NDArray[np.float64],
    obstacles: Obstacles | Spheres,
    chosen: list[_ViaPoint],
    transitions: list[TransitionCheck],
    unreachable: tuple[int, ...],
    stopped: int | None,
    opts: _PathOptions,
) -> PathResult:
    """Check the chosen configurations once more as a batch and pack the :class:`PathResult`."""
    q = np.array([v.q for v in chosen])
    tip = fk(robot, q)
    err = norm_last(tip - pts[: len(q)])
    cap = check_collisions(
        robot, q, obstacles, detector="capsule", link_radius=opts.link_radius, margin_mm=opts.margin_mm
    )
    if opts.detector == "capsule":
        flags = cap.collides
    else:
        flags = check_collisions(robot, q, obstacles, detector="paper", margin_mm=opts.margin_mm).collides
    status = np.array([int(v.status) for v in chosen], dtype=np.int8)
    status[(status == Status.REACHED) & flags.any(axis=(-2, -1))] = Status.COLLISION
    tc = np.array([t.collides for t in transitions], bool).reshape(len(transitions), robot.n, len(obstacles))
    return PathResult(
        targets=_ro(pts),
        q=_ro(q),
        tip=_ro(tip),
        error_mm=_ro(err),
        status=_ro(status),
        min_clearance_mm=_ro(cap.min_clearance_mm),
        collisions=_ro(flags),
        transition_collisions=_ro(tc),
        transition_min_clearance_mm=_ro(np.array([t.min_clearance_mm for t in transitions], float)),
        max_joint_step=_ro(np.abs(np.diff(q, axis=0)).max(axis=-1) if len(q) > 1 else np.zeros(0)),
        transition_steps=_ro(np.array([t.steps for t in transitions], int)),
        option=tuple(v.label for v in chosen),
        unreachable=unreachable,
        stopped_at=stopped,
        method=opts.method,
        detector=opts.detector,
        selection=opts.selection,
        avoid=opts.avoid,
        link_radius=opts.link_radius,
        tolerance_mm=opts.tol_mm,
        sweep_tol_mm=opts.sweep_tol_mm,
        obstacle_names=tuple(obstacles.names or ()),
    )


def follow_scene(scene: Scene, *, method: str = "exact", avoid: bool = True, **options: Any) -> PathResult:
    """:func:`follow_path` on a :class:`snakeik.safety.scene.Scene`.

    Parameters
    ----------
    scene : Scene
        Gives the robot, the via-points, the obstacles and the link radius (mm; an
        explicit ``link_radius`` option wins).
    method, avoid, **options
        As for :func:`follow_path`.

    Returns
    -------
    PathResult
    """
    options.setdefault("link_radius", scene.link_radius)
    return follow_path(
        scene.make_robot(), scene.via_points(), scene.obstacles, method=method, avoid=avoid, **options
    )
