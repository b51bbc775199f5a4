"""Via-point path following with collision checks at the via-points and in between.

:func:`follow_path` solves each via-point in turn, keeps continuity (the chosen
solution is the one closest to the previous configuration among the
collision-free candidates), and checks each transition: the joint-space segment
``q(s) = q_a + s (q_b - q_a)``, ``s`` in [0, 1], sampled finely enough that no point
of the chain moves more than ``2 sweep_tol_mm`` between samples.

Transition sampling bound.  A point on link ``l`` moves, per unit ``s``, by at most
``V = sum_j |dq_j| R_j`` with ``R_j = sum_{k >= j} |link_k|`` (joint ``j`` turns the
rest of the chain about an axis through its origin, and every point beyond it is
within ``R_j`` of that axis).  With ``K = ceil(V / (2 sweep_tol_mm))`` equal steps,
every intermediate configuration is within ``sweep_tol_mm`` (per point) of a sample,
and the capsule clearance is 1-Lipschitz in the link end points, so
``true min clearance >= sampled min clearance - sweep_tol_mm``: any penetration
deeper than ``sweep_tol_mm`` is caught.

:func:`paper_fig9_experiment` runs the paper's path-with-obstacles experiment (Fig. 9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from snakeik.ik.result import Status
from snakeik.model.kinematics import _check_robot, fk
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_TOL_MM, LINK_RADIUS_MM, PAPER_TOL_MM, SWEEP_TOL_MM
from snakeik.model.validate import as_joints, as_points, check_choice, check_int, check_positive
from snakeik.safety.avoidance import (
    BISECTOR_FRACTIONS,
    FAMILY_SAMPLES,
    Candidates,
    exact_candidates,
    paper_admissible,
    paper_candidates,
)
from snakeik.safety.collision import DETECTORS, check_collisions
from snakeik.safety.obstacles import Spheres

__all__ = [
    "PATH_METHODS",
    "SELECTIONS",
    "PathResult",
    "check_transition",
    "follow_path",
    "follow_scene",
    "paper_fig9_experiment",
    "transition_steps",
]

#: IK methods :func:`follow_path` supports.
PATH_METHODS = ("exact", "paper")
#: Candidate orderings: ``closest`` to the previous configuration, the ``paper``'s
#: order (Eq. 4, Eq. 17, bisector heights), or ``safest`` (largest clearance).
SELECTIONS = ("closest", "paper", "safest")
_STOP_CHOICES = ("continue", "stop")
#: How many of the preferred collision-free candidates get a transition check.
_TRANSITION_TRIES = 12


def transition_steps(robot: Robot, q_a, q_b, *, sweep_tol_mm: float = SWEEP_TOL_MM) -> int:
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
    return max(1, int(math.ceil(speed / (2.0 * tol))))


def check_transition(
    robot: Robot,
    q_a,
    q_b,
    obstacles,
    *,
    detector: str = "capsule",
    link_radius: float = LINK_RADIUS_MM,
    margin_mm: float = 0.0,
    sweep_tol_mm: float = SWEEP_TOL_MM,
) -> tuple[np.ndarray, float, int]:
    """Collisions along the straight joint-space move from ``q_a`` to ``q_b``.

    Returns
    -------
    collides : ndarray of bool, shape (n, m)
        Link-organ pairs flagged at any sample.
    min_clearance : float
        Smallest sampled capsule clearance, mm (``inf`` without organs); the true
        minimum is at least this minus ``sweep_tol_mm``.
    steps : int
        ``K`` (the number of samples is ``K + 1``).
    """
    organs = Spheres.coerce(obstacles)
    K = transition_steps(robot, q_a, q_b, sweep_tol_mm=sweep_tol_mm)
    qa, qb = np.asarray(q_a, float), np.asarray(q_b, float)
    s = np.linspace(0.0, 1.0, K + 1)[:, None]
    qs = qa + s * (qb - qa)
    cap = check_collisions(
        robot, qs, organs, detector="capsule", link_radius=link_radius, margin_mm=margin_mm
    )
    if detector == "capsule":
        hits = cap.collides
    else:
        hits = check_collisions(robot, qs, organs, detector="paper", margin_mm=margin_mm).collides
    mc = float(cap.min_clearance.min()) if len(organs) else math.inf
    return hits.any(axis=0), mc, K


def _ro(a):
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class PathResult:
    """Outcome of :func:`follow_path` (``k`` via-points attempted, ``n`` links, ``m`` organs).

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
    min_clearance : ndarray, shape (k,)
        Smallest capsule clearance of the chosen configuration, mm.
    collisions : ndarray of bool, shape (k, n, m)
        Link-organ pairs flagged by ``detector`` at each via-point.
    transition_collisions : ndarray of bool, shape (k - 1, n, m)
        Pairs flagged anywhere along each transition.
    transition_min_clearance : ndarray, shape (k - 1,)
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
    organ_names : tuple of str
    """

    targets: np.ndarray
    q: np.ndarray
    tip: np.ndarray
    error_mm: np.ndarray
    status: np.ndarray
    min_clearance: np.ndarray
    collisions: np.ndarray
    transition_collisions: np.ndarray
    transition_min_clearance: np.ndarray
    max_joint_step: np.ndarray
    transition_steps: np.ndarray
    option: tuple
    unreachable: tuple
    stopped_at: object
    method: str
    detector: str
    selection: str
    avoid: bool
    link_radius: float
    tolerance_mm: float
    sweep_tol_mm: float
    organ_names: tuple = field(default=())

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

    def collision_pairs(self) -> dict:
        """``{"P3": [(link, organ), ...], "P1-P2": [...]}`` for every flagged via-point/transition (1-based P)."""
        out = {}
        for i, flags in enumerate(self.collisions):
            pairs = [(int(l) + 1, self.organ_names[int(k)]) for l, k in zip(*np.nonzero(flags))]
            if pairs:
                out[f"P{i + 1}"] = pairs
        for i, flags in enumerate(self.transition_collisions):
            pairs = [(int(l) + 1, self.organ_names[int(k)]) for l, k in zip(*np.nonzero(flags))]
            if pairs:
                out[f"P{i + 1}-P{i + 2}"] = pairs
        return out

    def to_dict(self) -> dict:
        """Plain-Python summary (lists), e.g. for JSON."""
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
            "min_clearance_mm": self.min_clearance.tolist(),
            "transition_min_clearance_mm": self.transition_min_clearance.tolist(),
            "max_joint_step_rad": self.max_joint_step.tolist(),
            "transition_steps": self.transition_steps.tolist(),
            "option": list(self.option),
            "unreachable": list(self.unreachable),
            "stopped_at": self.stopped_at,
            "collision_free": self.collision_free,
            "n_via_collisions": self.n_via_collisions,
            "n_transition_collisions": self.n_transition_collisions,
            "collisions": {k: [[l, o] for l, o in v] for k, v in self.collision_pairs().items()},
        }

    def summary(self) -> str:
        """One line: method, collisions, worst clearance, largest joint step."""
        step = float(self.max_joint_step.max()) if self.max_joint_step.size else 0.0
        worst = float(np.min(self.min_clearance)) if self.min_clearance.size else math.inf
        return (
            f"{self.method} ({'avoid' if self.avoid else 'plain'}, {self.detector}): "
            f"{len(self.q)}/{len(self.targets)} via-points, {self.n_via_collisions} colliding via-points, "
            f"{self.n_transition_collisions} colliding transitions, min clearance {worst:.2f} mm, "
            f"max joint step {step:.3f} rad, unreachable {list(self.unreachable)}"
        )


# --------------------------------------------------------------------------- candidates
def _plain_candidate(robot, target, method, q_prev, tol_mm, samples):
    from snakeik.ik.registry import solve

    if method == "paper":
        res = solve(robot, target, method="paper", tol_mm=tol_mm)
    else:
        # the same preference as with avoidance, without the collision filter
        c = exact_candidates(robot, target, samples=samples)
        if len(c):
            i = int(_order(c, np.zeros(len(c)), q_prev, "closest")[0])
            return Candidates(
                q=c.q[i : i + 1],
                error_mm=c.error_mm[i : i + 1],
                labels=("plain",),
                tolerance_mm=c.tolerance_mm,
            )
        res = solve(robot, target, method="exact")
    q = np.asarray(res.q, float).reshape(1, -1)
    return Candidates(
        q=q,
        error_mm=np.atleast_1d(np.asarray(res.error_mm, float)),
        labels=("plain",),
        tolerance_mm=float(res.tolerance_mm),
    )


def _avoid_candidates(robot, target, method, tol_mm, fractions, samples):
    if method == "paper":
        return paper_candidates(robot, target, fractions=fractions, tol_mm=tol_mm)
    c = exact_candidates(robot, target, samples=samples)
    if len(c):
        return c
    from snakeik.ik.registry import solve  # family empty on the grid: let the exact solver decide

    res = solve(robot, target, method="exact")
    return Candidates(
        q=np.asarray(res.q, float).reshape(1, -1),
        error_mm=np.atleast_1d(np.asarray(res.error_mm, float)),
        labels=("exact-solver",),
        tolerance_mm=EXACT_TOL_MM,
    )


def _order(cands, clearance, q_prev, selection):
    idx = np.arange(len(cands))
    if selection == "paper":
        return idx
    if selection == "safest":
        return idx[np.argsort(-clearance, kind="stable")]
    d_inf = np.abs(cands.q - q_prev).max(axis=-1)
    d_two = np.linalg.norm(cands.q - q_prev, axis=-1)
    return np.lexsort((d_inf, d_two))


# --------------------------------------------------------------------------- follow
def follow_path(
    robot: Robot,
    via_points,
    obstacles=None,
    *,
    method: str = "exact",
    avoid: bool = True,
    detector: str = "capsule",
    link_radius: float = LINK_RADIUS_MM,
    margin_mm: float = 0.0,
    selection: str = None,
    on_unreachable: str = "continue",
    q_start=None,
    sweep_tol_mm: float = SWEEP_TOL_MM,
    tol_mm: float = None,
    fractions=BISECTOR_FRACTIONS,
    samples: int = FAMILY_SAMPLES,
) -> PathResult:
    """Solve a path of via-points one after the other, with collision checks.

    Parameters
    ----------
    robot : Robot
    via_points : array_like, shape (k, 3)
        Tip targets in order, mm (world frame).
    obstacles : Spheres or (centers (m, 3), radii (m,)) or Scene, optional
        Organs, mm (none by default).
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
        ``q_start``.  ``"paper"`` applies the paper's order at every via-point.
    on_unreachable : {"continue", "stop"}
        What to do at a via-point not reached within tolerance: keep going from the
        nearest configuration found, or stop there.  Either way it is listed in
        ``unreachable``.
    q_start : array_like, shape (n,), optional
        Configuration before the first via-point (default all zeros, the paper's
        default pose); used for continuity only, no transition is checked from it.
    sweep_tol_mm : float
        Transition sampling resolution, mm (module docstring).
    tol_mm : float, optional
        Reach tolerance, mm (default ``PAPER_TOL_MM`` for paper, ``EXACT_TOL_MM`` for exact).
    fractions : sequence of float
        Bisector-height fractions for the paper method's avoidance.
    samples : int
        theta1 samples of the exact family.

    Returns
    -------
    PathResult
    """
    robot = _check_robot(robot)
    check_choice(method, PATH_METHODS, "method")
    check_choice(detector, DETECTORS, "detector")
    check_choice(on_unreachable, _STOP_CHOICES, "on_unreachable")
    if selection is None:
        selection = "closest"
    check_choice(selection, SELECTIONS, "selection")
    if not isinstance(avoid, (bool, np.bool_)):
        raise TypeError(f"avoid must be True or False, got {avoid!r}")
    check_positive(link_radius, "link_radius", allow_zero=True)
    check_positive(margin_mm, "margin_mm", allow_zero=True)
    check_positive(sweep_tol_mm, "sweep_tol_mm")
    check_int(samples, "samples", minimum=1)
    tol = check_positive(
        tol_mm if tol_mm is not None else (PAPER_TOL_MM if method == "paper" else EXACT_TOL_MM), "tol_mm"
    )
    pts = as_points(via_points, "via_points")
    if pts.ndim != 2 or pts.shape[0] == 0:
        raise ValueError(f"via_points must have shape (k, 3) with k >= 1, got shape {pts.shape}")
    organs = Spheres.coerce(obstacles) if obstacles is not None else Spheres(np.zeros((0, 3)), np.zeros(0))
    q_prev = np.zeros(robot.n) if q_start is None else as_joints(q_start, robot.n, "q_start").reshape(robot.n)
    kw = dict(link_radius=link_radius, margin_mm=margin_mm)

    qs, status, options, unreachable = [], [], [], []
    trans = []  # (collides (n, m), min clearance, steps)
    stopped = None
    for i, p in enumerate(pts):
        if avoid:
            cands = _avoid_candidates(robot, p, method, tol, fractions, samples)
        else:
            cands = _plain_candidate(robot, p, method, q_prev, tol, samples)
        cap = check_collisions(robot, cands.q, organs, detector="capsule", **kw)
        hit = (
            cap.any
            if detector == "capsule"
            else check_collisions(robot, cands.q, organs, detector="paper", margin_mm=margin_mm).any
        )
        clr = cap.min_clearance
        reached = cands.reached
        # admissible: reaches within tol; for the paper method, which misses some
        # reachable targets by several mm, also any alternative no worse than the
        # ordinary (Eq. 4) solution by more than tol (docs/safety.md)
        admissible = paper_admissible(cands) if (method == "paper" and avoid) else reached
        # the paper method's first via-point follows the paper's order (Eq. 4 first)
        first_paper = i == 0 and method == "paper" and selection == "closest"
        order = _order(cands, clr, q_prev, "paper" if first_paper else selection)
        clean = [j for j in order if admissible[j] and not hit[j]]
        pick = None
        if clean:
            pick = clean[0]
            if i > 0:  # prefer a candidate whose transition is collision-free too
                for j in clean[:_TRANSITION_TRIES]:
                    t = check_transition(
                        robot, q_prev, cands.q[j], organs, detector=detector, sweep_tol_mm=sweep_tol_mm, **kw
                    )
                    if not t[0].any():
                        pick = j
                        break
        else:
            ok = [j for j in order if admissible[j]]
            if ok:  # every admissible candidate collides: the least-penetrating one
                pick = max(ok, key=lambda j: clr[j])
            else:
                pick = int(np.argmin(cands.error_mm))
        if reached[pick]:
            st = Status.REACHED if pick in clean else Status.COLLISION
        else:
            st = Status.UNREACHABLE if method == "exact" else Status.APPROXIMATE
            unreachable.append(i)
        q = cands.q[pick]
        if i > 0:
            trans.append(
                check_transition(robot, q_prev, q, organs, detector=detector, sweep_tol_mm=sweep_tol_mm, **kw)
            )
        qs.append(q)
        status.append(int(st))
        options.append(cands.labels[pick] if avoid else "plain")
        q_prev = q
        if st in (Status.UNREACHABLE, Status.APPROXIMATE) and on_unreachable == "stop":
            stopped = i
            break

    q = np.array(qs)
    tip = fk(robot, q)
    err = np.linalg.norm(tip - pts[: len(q)], axis=-1)
    cap = check_collisions(robot, q, organs, detector="capsule", **kw)
    flags = (
        cap.collides
        if detector == "capsule"
        else check_collisions(robot, q, organs, detector="paper", margin_mm=margin_mm).collides
    )
    status = np.array(status, dtype=np.int8)
    status[(status == Status.REACHED) & flags.any(axis=(-2, -1))] = Status.COLLISION
    n, m = robot.n, len(organs)
    tc = np.array([t[0] for t in trans], bool).reshape(-1, n, m)
    return PathResult(
        targets=_ro(pts),
        q=_ro(q),
        tip=_ro(tip),
        error_mm=_ro(err),
        status=_ro(status),
        min_clearance=_ro(cap.min_clearance),
        collisions=_ro(flags),
        transition_collisions=_ro(tc),
        transition_min_clearance=_ro(np.array([t[1] for t in trans], float)),
        max_joint_step=_ro(np.abs(np.diff(q, axis=0)).max(axis=-1) if len(q) > 1 else np.zeros(0)),
        transition_steps=_ro(np.array([t[2] for t in trans], int)),
        option=tuple(options),
        unreachable=tuple(unreachable),
        stopped_at=stopped,
        method=method,
        detector=detector,
        selection=selection,
        avoid=bool(avoid),
        link_radius=float(link_radius),
        tolerance_mm=float(tol),
        sweep_tol_mm=float(sweep_tol_mm),
        organ_names=organs.names,
    )


def follow_scene(scene, *, method: str = "exact", avoid: bool = True, **options) -> PathResult:
    """:func:`follow_path` on a :class:`snakeik.safety.scene.Scene` (its robot, via-points, organs, link radius)."""
    options.setdefault("link_radius", scene.link_radius)
    return follow_path(
        scene.make_robot(), scene.via_points(), scene.organs, method=method, avoid=avoid, **options
    )


def paper_fig9_experiment(*, detector: str = "capsule", scene=None) -> dict:
    """The paper's path-with-obstacles experiment (Fig. 9), plain and with avoidance, both methods.

    Parameters
    ----------
    detector : {"capsule", "paper"}
        Test deciding what collides.
    scene : Scene, optional
        Default: the built-in ``paper_fig9`` scene.

    Returns
    -------
    dict
        ``"scene"`` (its dict), ``"path"`` (the 100 samples, list), ``"via_indices"``,
        and ``"runs"``: for each of ``"paper_plain"``, ``"paper_avoid"``,
        ``"exact_plain"``, ``"exact_avoid"`` the :meth:`PathResult.to_dict` and the
        :class:`PathResult` itself under ``"result"``.
    """
    from snakeik.safety.scene import builtin_scene

    scene = builtin_scene("paper_fig9") if scene is None else scene
    runs = {}
    for method in ("paper", "exact"):
        for avoid in (False, True):
            res = follow_scene(scene, method=method, avoid=avoid, detector=detector)
            d = res.to_dict()
            d["result"] = res
            runs[f"{method}_{'avoid' if avoid else 'plain'}"] = d
    return {
        "scene": scene.to_dict(),
        "path": scene.path.dense().tolist(),
        "via_indices": scene.path.via_indices().tolist(),
        "runs": runs,
    }
