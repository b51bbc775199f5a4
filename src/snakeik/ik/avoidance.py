"""Collision avoidance: alternative IK solutions that keep the links off the obstacles.

Two strategies, one per IK method:

Paper method (the paper's "Collision avoidance" paragraph)
    When Eq. 16 (or the capsule test) flags a collision for the default virtual
    points, recompute the mid virtual point with the alternative base angle of
    Eq. 17 (``base_angle="eq17"``), then vary the height of the bisector of the
    chord BP-TP (``bisector_height``, Eq. 7) over :data:`BISECTOR_FRACTIONS` of
    its default value, with both base angles, until a collision-free set of VPs
    is found.  If none is, the target is reported ``Status.COLLISION``.

Exact method (redundancy resolution)
    The 4-link module has a one-parameter self-motion family (theta1 free).  We
    sample it (:data:`FAMILY_SAMPLES` theta1 values over the exact feasible
    intervals, up to 4 closed-form branches each) and keep the member of largest minimum
    clearance; every member reaches the target to machine precision.  If every
    member collides, the target is reported ``Status.COLLISION``.

Both, and the via-point path of :mod:`snakeik.motion.path`, make their choice with
the same three steps: :func:`score_candidates` (capsule clearance and the detector's
verdict), :func:`order_candidates` (the preference: ``"paper"`` order, ``"safest"``
first, or ``"closest"`` to a reference configuration) and :func:`choose_candidate`
(the first admissible collision-free candidate in that order, else the
least-penetrating admissible one).

References
----------
Omisore et al. (2017), Eqs. 4, 7, 16, 17 and "Safety mechanism of the proposed IK method".
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.exact import self_motion
from snakeik.ik.exact.model import is_long
from snakeik.ik.registry import solve
from snakeik.ik.result import IKResult, Status
from snakeik.model.bounds import MAX_THETA1_SAMPLES
from snakeik.model.geometry import norm_last
from snakeik.model.kinematics import fk
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import EXACT_TOL_MM, LENGTH_EPS_MM, LINK_RADIUS_MM, PAPER_TOL_MM
from snakeik.model.validate import as_points, check_choice, check_int, check_positive
from snakeik.safety.collision import DETECTORS, check_collisions
from snakeik.safety.obstacles import Obstacles, ObstaclesLike, Spheres

__all__ = [
    "BISECTOR_FRACTIONS",
    "FAMILY_SAMPLES",
    "SELECTIONS",
    "CandidateScores",
    "Candidates",
    "Choice",
    "avoid_exact",
    "avoid_paper",
    "candidate_status",
    "choose_candidate",
    "exact_candidates",
    "order_candidates",
    "paper_admissible",
    "paper_candidates",
    "score_candidates",
]

#: Fractions of the default bisector height (Eq. 7 with L_V = a1 + a2 = 64.12 mm, the paper method's default)
#: tried, after Eq. 17, by the paper-method avoidance; each with Eq. 4 and Eq. 17.
BISECTOR_FRACTIONS = (0.9, 0.8, 0.7, 0.6, 0.5)

#: theta1 samples of the exact self-motion family (over its feasible intervals).
FAMILY_SAMPLES = 720

#: Candidate orderings (:func:`order_candidates`): ``closest`` to a reference
#: configuration, the ``paper``'s order (Eq. 4, Eq. 17, bisector heights), or
#: ``safest`` (largest clearance first).
SELECTIONS = ("closest", "paper", "safest")


@dataclass(frozen=True, eq=False)
class Candidates:
    """Alternative IK solutions of one target.

    Attributes
    ----------
    q : ndarray, shape (c, n)
        Joint angles, rad.
    error_mm : ndarray, shape (c,)
        ``|fk(q) - target|``, mm.
    labels : tuple of str
        How each candidate was made (e.g. ``"eq4"``, ``"eq17 h=0.8"``, ``"theta1=0.52"``).
    tolerance_mm : float
        Tip error up to which a candidate counts as reaching the target, mm.
    """

    q: NDArray[np.float64]
    error_mm: NDArray[np.float64]
    labels: tuple[str, ...]
    tolerance_mm: float

    def __len__(self) -> int:
        return int(self.error_mm.size)

    @property
    def reached(self) -> NDArray[np.bool_]:
        """``error_mm <= tolerance_mm``, shape (c,)."""
        return self.error_mm <= self.tolerance_mm


@dataclass(frozen=True, eq=False)
class CandidateScores:
    """Collision verdicts of a set of candidates (:func:`score_candidates`).

    Attributes
    ----------
    clearance_mm : ndarray, shape (c,)
        Smallest capsule clearance of each candidate, mm (``inf`` without obstacles).
    collides : ndarray of bool, shape (c,)
        Whether the chosen detector flags any link-obstacle pair.
    """

    clearance_mm: NDArray[np.float64]
    collides: NDArray[np.bool_]


@dataclass(frozen=True)
class Choice:
    """The candidate :func:`choose_candidate` picked.

    Attributes
    ----------
    index : int
        Index into the candidates.
    clean : bool
        The candidate is admissible and collision-free (else: every admissible
        candidate collides and this is the least-penetrating one).
    """

    index: int
    clean: bool


# --------------------------------------------------------------------------- exact candidates
#: Seeded references (spread over the joint ranges) whose exact answers sample a 2n-link self-motion.
LONG_MEMBERS = 64


def exact_candidates(
    robot: Robot, target: ArrayLike, *, samples: int = FAMILY_SAMPLES, reference: ArrayLike | None = None
) -> Candidates:
    """The sampled self-motion family of one target.

    2 and 4 links: the exact solver's :func:`snakeik.ik.exact.self_motion` (samples spread over the exact
    feasible theta1 intervals, their end points included).  2n >= 6 links (a self-motion of 2n - 3
    dimensions): the exact 2n-link solver's answers closest to ``reference`` and to ``LONG_MEMBERS``
    seeded references spread over the joint ranges, repeats removed.

    Parameters
    ----------
    robot : Robot
        A lead module the exact solver supports (2, 4 or 2n >= 6 links).
    target : array_like, shape (3,)
        mm, world frame.
    samples : int
        theta1 samples (2 and 4 links).
    reference : array_like, shape (n,), optional
        2n links: the answer closest to it is the first member (e.g. the previous configuration).

    Returns
    -------
    Candidates
        Empty when the target is unreachable.
    """
    samples = check_int(samples, "samples", minimum=1, maximum=MAX_THETA1_SAMPLES)
    tgt = as_points(target, "target").reshape(3)
    if float(norm_last(tgt - robot.base_pose[:3, 3])) > 2.0 * robot.reach + 1.0:
        # far beyond reach (reach bounds the tip's distance from joint 1): no family, and no
        # huge numbers into the solver's arithmetic
        empty = np.zeros((0, robot.n))
        return Candidates(q=empty, error_mm=np.zeros(0), labels=(), tolerance_mm=EXACT_TOL_MM)
    if is_long(robot):
        return _long_candidates(robot, tgt, reference)
    fam = self_motion(robot, tgt, samples=samples)
    s_idx, b_idx = np.nonzero(fam.valid)
    q = fam.q[s_idx, b_idx].reshape(-1, robot.n)
    t1 = fam.theta1[s_idx]
    err = norm_last(fk(robot, q) - tgt) if q.size else np.zeros(0)
    labels = tuple(f"theta1={t:.4f}" for t in t1)
    return Candidates(q=q.reshape(-1, robot.n), error_mm=err, labels=labels, tolerance_mm=EXACT_TOL_MM)


def _long_candidates(robot: Robot, tgt: NDArray[np.float64], reference: ArrayLike | None) -> Candidates:
    """:func:`exact_candidates` for 2n >= 6 links: answers closest to seeded references and ``reference``."""
    lim = np.clip(np.asarray(robot.limits, dtype=float), -math.pi, math.pi)
    refs = np.random.default_rng(0).uniform(lim[:, 0], lim[:, 1], (LONG_MEMBERS, robot.n))
    if reference is not None:
        refs = np.vstack([np.asarray(reference, dtype=float).reshape(1, robot.n), refs])
    res = solve(robot, np.tile(tgt, (len(refs), 1)), method="exact", reference=refs)
    keep = np.flatnonzero(np.asarray(res.success))
    q = np.asarray(res.q)[keep]
    if len(q):
        _, first = np.unique(np.round(q, 9), axis=0, return_index=True)
        keep, q = keep[np.sort(first)], q[np.sort(first)]
    err = np.asarray(res.error_mm)[keep]
    labels = tuple(f"member {k}" for k in keep)
    return Candidates(q=q.reshape(-1, robot.n), error_mm=err, labels=labels, tolerance_mm=EXACT_TOL_MM)


# --------------------------------------------------------------------------- paper candidates
def _to_base(robot: Robot, target: NDArray[np.float64]) -> NDArray[np.float64]:
    T = robot.base_pose
    return np.asarray((target - T[:3, 3]) @ T[:3, :3], dtype=np.float64)


def _paper_default_height(robot: Robot, target: NDArray[np.float64], lv: float) -> float:
    lc = float(norm_last(_to_base(robot, target)))
    if lc >= 2.0 * lv:  # the clamp below, without squaring a huge lc
        return 0.0
    return math.sqrt(max((2.0 * lv) ** 2 - lc**2, 0.0) / 4.0)  # Eq. 7


def paper_candidates(
    robot: Robot,
    target: ArrayLike,
    *,
    fractions: Sequence[float] = BISECTOR_FRACTIONS,
    tol_mm: float = PAPER_TOL_MM,
    lv: float | None = None,
) -> Candidates:
    """The paper method's alternative solutions of one target, in the paper's order.

    Order: Eq. 4 (the default), Eq. 17 (alternative base angle), then for each
    fraction ``f`` of the default bisector height ``h0`` (Eq. 7 with ``L_V = lv``),
    ``bisector_height = f h0`` with Eq. 4 and with Eq. 17.  The two-link module has a single
    VP_1 per target (the paper's "Collision avoidance"): one candidate, the method's solution.
    Modules of 2m >= 6 links place their module-end virtual points by Eqs. 8-9: the two base
    angles only (no bisector heights).

    Parameters
    ----------
    robot : Robot
    target : array_like, shape (3,)
        mm, world frame.
    fractions : sequence of float
        Bisector-height fractions (each > 0).
    tol_mm : float
        Tip error (mm) up to which a candidate counts as reaching the target.
    lv : float, optional
        L_V1 = L_V2 (mm) defining the default height (default ``a1 + a2``, 64.12 mm
        for the paper's module: the paper method's own default).

    Returns
    -------
    Candidates
    """
    tgt = as_points(target, "target").reshape(3)
    fr = [check_positive(f, "fractions") for f in fractions]
    tol = check_positive(tol_mm, "tol_mm")
    lv = float(robot.a[0] + robot.a[1]) if lv is None else check_positive(lv, "lv")
    opts: list[tuple[str, dict[str, object]]]
    if robot.n == 2:  # one VP_1 per target: no alternatives, and no four-link options to pass
        opts = [("eq4", {})]
    else:
        opts = [("eq4", {"base_angle": "eq4", "lv": lv}), ("eq17", {"base_angle": "eq17", "lv": lv})]
    if robot.n == 4:
        h0 = _paper_default_height(robot, tgt, lv)
        for f in fr:
            if h0 * f > LENGTH_EPS_MM:
                for ba in ("eq4", "eq17"):
                    opts.append((f"{ba} h={f:g}", {"base_angle": ba, "bisector_height": h0 * f, "lv": lv}))
    qs, errs, labels = [], [], []
    for label, o in opts:
        res = solve(robot, tgt, method="paper", tol_mm=tol, **o)
        qs.append(np.asarray(res.q, float))
        errs.append(float(res.error_mm))
        labels.append(label)
    return Candidates(q=np.array(qs), error_mm=np.array(errs), labels=tuple(labels), tolerance_mm=tol)


def paper_admissible(cands: Candidates) -> NDArray[np.bool_]:
    """Paper-method candidates usable for avoidance, shape (c,).

    A candidate within ``tolerance_mm`` of the target, or -- because the faithful
    method misses some reachable targets by several mm -- no worse than the
    ordinary (Eq. 4, first) candidate by more than ``tolerance_mm``.
    """
    if len(cands) == 0:
        return np.zeros(0, bool)
    return cands.reached | (cands.error_mm <= cands.error_mm[0] + cands.tolerance_mm)


# --------------------------------------------------------------------------- the choice
def score_candidates(
    robot: Robot,
    q: ArrayLike,
    obstacles: Obstacles | Spheres,
    *,
    detector: str = "capsule",
    link_radius: float = LINK_RADIUS_MM,
    margin_mm: float = 0.0,
) -> CandidateScores:
    """Capsule clearance and the detector's collision verdict of each candidate.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (c, n)
        Candidate joint angles, rad.
    obstacles : Spheres or Obstacles
        Obstacles (spheres and meshes), mm.
    detector : {"capsule", "paper"}
        Which test decides "collides" (the clearance is always the capsule's).
    link_radius : float
        Capsule radius, mm.
    margin_mm : float
        Required clearance, mm (>= 0).

    Returns
    -------
    CandidateScores
    """
    q = np.asarray(q, dtype=float)
    if len(q) == 0:
        return CandidateScores(clearance_mm=np.zeros(0), collides=np.zeros(0, bool))
    cap = check_collisions(
        robot, q, obstacles, detector="capsule", link_radius=link_radius, margin_mm=margin_mm
    )
    if detector == "capsule":
        hit = cap.any
    else:
        hit = check_collisions(robot, q, obstacles, detector="paper", margin_mm=margin_mm).any
    return CandidateScores(clearance_mm=cap.min_clearance_mm, collides=hit)


def order_candidates(
    cands: Candidates,
    clearance_mm: NDArray[np.float64],
    reference: NDArray[np.float64] | None,
    selection: str,
) -> NDArray[np.intp]:
    """Candidate indices, most preferred first.

    Parameters
    ----------
    cands : Candidates
    clearance_mm : ndarray, shape (c,)
        Clearance of each candidate, mm (read by ``"safest"``).
    reference : ndarray, shape (n,), optional
        Configuration to stay close to, rad (read by ``"closest"``).
    selection : {"closest", "paper", "safest"}
        ``"paper"``: the candidates' own order; ``"safest"``: largest clearance
        first (stable); ``"closest"``: smallest 2-norm of ``q - reference``, ties
        broken by the max-norm.

    Returns
    -------
    ndarray of int, shape (c,)
    """
    idx = np.arange(len(cands))
    if selection == "paper":
        return idx
    if selection == "safest":
        return idx[np.argsort(-clearance_mm, kind="stable")]
    if reference is None:
        raise ValueError('selection="closest" needs a reference configuration')
    d_inf = np.abs(cands.q - reference).max(axis=-1)
    d_two = norm_last(cands.q - reference)
    return np.lexsort((d_inf, d_two))


def choose_candidate(
    scores: CandidateScores,
    admissible: NDArray[np.bool_],
    order: NDArray[np.intp],
    *,
    accept: Callable[[int], bool] | None = None,
    tries: int = 1,
) -> Choice | None:
    """The first admissible collision-free candidate in ``order``, else the least-penetrating admissible one.

    Parameters
    ----------
    scores : CandidateScores
    admissible : ndarray of bool, shape (c,)
        Candidates that may be used (e.g. ``Candidates.reached`` or :func:`paper_admissible`).
    order : ndarray of int, shape (c,)
        Preference (:func:`order_candidates`).
    accept : callable, optional
        ``accept(index) -> bool``, a further test (e.g. a collision-free transition):
        among the first ``tries`` clean candidates the first accepted one wins, else
        the first clean one.
    tries : int
        How many clean candidates ``accept`` may test.

    Returns
    -------
    Choice or None
        None when no candidate is admissible.
    """
    clean = [int(j) for j in order if admissible[j] and not scores.collides[j]]
    if clean:
        pick = clean[0]
        if accept is not None:
            pick = next((j for j in clean[:tries] if accept(j)), pick)
        return Choice(index=pick, clean=True)
    ok = [int(j) for j in order if admissible[j]]
    if not ok:
        return None
    clr = scores.clearance_mm
    return Choice(index=max(ok, key=lambda j: clr[j]), clean=False)


def candidate_status(reached: bool, clean: bool, method: str) -> Status:
    """Status of a chosen candidate.

    Not reached: ``UNREACHABLE`` (exact method) or ``APPROXIMATE`` (paper method),
    whatever its collisions; reached: ``REACHED`` if collision-free, else ``COLLISION``.
    """
    if not reached:
        return Status.UNREACHABLE if method == "exact" else Status.APPROXIMATE
    return Status.REACHED if clean else Status.COLLISION


# --------------------------------------------------------------------------- per-target avoidance
@dataclass(frozen=True)
class _Pick:
    q: NDArray[np.float64]
    status: int
    clearance_mm: float
    label: str


def _per_target(
    robot: Robot,
    targets: ArrayLike,
    obstacles: ObstaclesLike,
    detector: str,
    pick: Callable[[Robot, NDArray[np.float64], Obstacles], _Pick],
    method: str,
    tol: float,
) -> IKResult:
    """Validate, call ``pick(robot, target (3,), obstacles)`` for each target and pack
    the picks as one IKResult (0-d for one target (3,))."""
    robot = check_robot(robot)
    check_choice(detector, DETECTORS, "detector")
    spheres = Obstacles.coerce(obstacles)
    pts = as_points(targets, "targets")
    single = pts.ndim == 1
    pts = pts.reshape(-1, 3)
    rows = [pick(robot, p, spheres) for p in pts]
    q = np.array([r.q for r in rows]).reshape(-1, robot.n)
    tip = fk(robot, q)
    err = norm_last(tip - pts)
    status = np.array([r.status for r in rows], dtype=np.int8)
    out = IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=status == Status.REACHED,
        status=status,
        iterations=np.ones(len(rows), int),
        method=method,
        tolerance_mm=float(tol),
        extras={
            "min_clearance_mm": np.array([r.clearance_mm for r in rows], float),
            "avoid_option": np.array([r.label for r in rows], dtype=object),
        },
    )
    return out.reshape(()) if single else out


def _pick_from(
    robot: Robot,
    cands: Candidates,
    obstacles: Obstacles | Spheres,
    admissible: NDArray[np.bool_],
    selection: str,
    method: str,
    *,
    detector: str,
    link_radius: float,
    margin_mm: float,
) -> _Pick | None:
    scores = score_candidates(
        robot, cands.q, obstacles, detector=detector, link_radius=link_radius, margin_mm=margin_mm
    )
    order = order_candidates(cands, scores.clearance_mm, None, selection)
    choice = choose_candidate(scores, admissible, order)
    if choice is None:
        return None
    i = choice.index
    st = candidate_status(bool(cands.reached[i]), choice.clean, method)
    return _Pick(cands.q[i], int(st), float(scores.clearance_mm[i]), cands.labels[i])


def avoid_exact(
    robot: Robot,
    targets: ArrayLike,
    obstacles: ObstaclesLike,
    *,
    link_radius: float = LINK_RADIUS_MM,
    detector: str = "capsule",
    margin_mm: float = 0.0,
    samples: int = FAMILY_SAMPLES,
) -> IKResult:
    """Exact IK that maximises the minimum link-obstacle clearance over the self-motion family.

    Parameters
    ----------
    robot : Robot
        4-link chain with d = 0, twists +-pi/2.
    targets : array_like, shape (k, 3) or (3,)
        Tip targets, mm (world frame).
    obstacles : Spheres, Obstacles (spheres and meshes), a scene, or (centers (m, 3), radii (m,))
        Obstacles, mm.
    link_radius : float
        Capsule radius, mm.
    detector : {"capsule", "paper"}
        Which test decides "collision-free" (clearance is always the capsule's).
    margin_mm : float
        Required clearance, mm (>= 0).
    samples : int
        theta1 samples of the family.

    Returns
    -------
    IKResult
        ``status`` REACHED (collision-free), COLLISION (every member collides; q is
        the least-penetrating one) or UNREACHABLE (no family member: the exact
        solver's nearest configuration is returned).  ``extras["min_clearance_mm"]``
        (capsule clearance, mm) and ``extras["avoid_option"]`` (theta1 label).
    """

    def pick(robot: Robot, p: NDArray[np.float64], obstacles: Obstacles) -> _Pick:
        c = exact_candidates(robot, p, samples=samples)
        chosen = _pick_from(
            robot,
            c,
            obstacles,
            c.reached,
            "safest",
            "exact",
            detector=detector,
            link_radius=link_radius,
            margin_mm=margin_mm,
        )
        if chosen is not None:
            return chosen
        res = solve(robot, p, method="exact")
        q = np.asarray(res.q, float)
        sc = score_candidates(
            robot, q[None], obstacles, detector=detector, link_radius=link_radius, margin_mm=margin_mm
        )
        st = int(res.status)
        if st == Status.REACHED and sc.collides[0]:
            st = int(Status.COLLISION)
        return _Pick(q, st, float(sc.clearance_mm[0]), "exact-solver")

    return _per_target(robot, targets, obstacles, detector, pick, "exact", EXACT_TOL_MM)


def avoid_paper(
    robot: Robot,
    targets: ArrayLike,
    obstacles: ObstaclesLike,
    *,
    link_radius: float = LINK_RADIUS_MM,
    detector: str = "capsule",
    margin_mm: float = 0.0,
    fractions: Sequence[float] = BISECTOR_FRACTIONS,
    tol_mm: float = PAPER_TOL_MM,
) -> IKResult:
    """The paper's avoidance: Eq. 4, then Eq. 17, then bisector heights, first collision-free wins.

    Parameters
    ----------
    robot : Robot
    targets : array_like, shape (k, 3) or (3,)
        Tip targets, mm (world frame).
    obstacles : Spheres, Obstacles (spheres and meshes), a scene, or (centers (m, 3), radii (m,))
        Obstacles, mm.
    link_radius : float
        Capsule radius, mm.
    detector : {"capsule", "paper"}
        ``"paper"`` = Eq. 16 decides; ``"capsule"`` = the exact test decides.
    margin_mm : float
        Required clearance, mm.
    fractions : sequence of float
        Bisector-height fractions of Eq. 7's default height.
    tol_mm : float
        Tip error (mm) up to which a candidate reaches the target.

    Returns
    -------
    IKResult
        ``status`` REACHED, COLLISION (options ran out; q is the least-penetrating
        admissible candidate) or APPROXIMATE (the chosen candidate misses the target
        by more than ``tol_mm``; see :func:`paper_admissible`).
    """

    def pick(robot: Robot, p: NDArray[np.float64], obstacles: Obstacles) -> _Pick:
        c = paper_candidates(robot, p, fractions=fractions, tol_mm=tol_mm)
        chosen = _pick_from(
            robot,
            c,
            obstacles,
            paper_admissible(c),
            "paper",
            "paper",
            detector=detector,
            link_radius=link_radius,
            margin_mm=margin_mm,
        )
        if chosen is not None:
            return chosen
        sc = score_candidates(
            robot, c.q[:1], obstacles, detector=detector, link_radius=link_radius, margin_mm=margin_mm
        )
        return _Pick(c.q[0], int(Status.APPROXIMATE), float(sc.clearance_mm[0]), c.labels[0])

    return _per_target(robot, targets, obstacles, detector, pick, "paper", tol_mm)
