"""Collision avoidance: alternative IK solutions that keep the links off the organs.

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

References
----------
Omisore et al. (2017), Eqs. 4, 7, 16, 17 and "Safety mechanism of the proposed IK method".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from snakeik.ik.exact.solver import self_motion
from snakeik.ik.result import IKResult, Status
from snakeik.model.kinematics import _check_robot, fk
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_TOL_MM, LENGTH_EPS_MM, LINK_RADIUS_MM, PAPER_TOL_MM
from snakeik.model.validate import as_points, check_choice, check_int, check_positive
from snakeik.safety.collision import DETECTORS, check_collisions
from snakeik.safety.obstacles import Spheres

__all__ = [
    "BISECTOR_FRACTIONS",
    "FAMILY_SAMPLES",
    "Candidates",
    "avoid_exact",
    "avoid_paper",
    "exact_candidates",
    "paper_admissible",
    "paper_candidates",
]

#: Fractions of the default bisector height (Eq. 7 with L_V = a1 + a2 = 64.12 mm, the paper method's default)
#: tried, after Eq. 17, by the paper-method avoidance; each with Eq. 4 and Eq. 17.
BISECTOR_FRACTIONS = (0.9, 0.8, 0.7, 0.6, 0.5)

#: theta1 samples of the exact self-motion family (over its feasible intervals).
FAMILY_SAMPLES = 720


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

    q: np.ndarray
    error_mm: np.ndarray
    labels: tuple
    tolerance_mm: float

    def __len__(self) -> int:
        return int(self.error_mm.size)

    @property
    def reached(self) -> np.ndarray:
        """``error_mm <= tolerance_mm``, shape (c,)."""
        return self.error_mm <= self.tolerance_mm


# --------------------------------------------------------------------------- exact candidates
def exact_candidates(robot: Robot, target, *, samples: int = FAMILY_SAMPLES) -> Candidates:
    """The sampled self-motion family of one target.

    Uses the exact solver's :func:`snakeik.ik.exact.solver.self_motion` (samples spread
    over the exact feasible theta1 intervals, their end points included).

    Parameters
    ----------
    robot : Robot
        4-link chain with d = 0, twists +-pi/2.
    target : array_like, shape (3,)
        mm, world frame.
    samples : int
        theta1 samples.

    Returns
    -------
    Candidates
        Empty when the target is unreachable.
    """
    samples = check_int(samples, "samples", minimum=1)
    tgt = as_points(target, "target").reshape(3)
    fam = self_motion(robot, tgt, samples=samples)
    s_idx, b_idx = np.nonzero(fam.valid)
    q = fam.q[s_idx, b_idx].reshape(-1, robot.n)
    t1 = fam.theta1[s_idx]
    err = np.linalg.norm(fk(robot, q) - tgt, axis=-1) if q.size else np.zeros(0)
    labels = tuple(f"theta1={t:.4f}" for t in t1)
    return Candidates(q=q.reshape(-1, robot.n), error_mm=err, labels=labels, tolerance_mm=EXACT_TOL_MM)


# --------------------------------------------------------------------------- paper candidates
def _to_base(robot: Robot, target: np.ndarray) -> np.ndarray:
    T = robot.base_pose
    return (target - T[:3, 3]) @ T[:3, :3]


def _paper_default_height(robot: Robot, target: np.ndarray, lv: float) -> float:
    lc = float(np.linalg.norm(_to_base(robot, target)))
    return math.sqrt(max((2.0 * lv) ** 2 - lc**2, 0.0) / 4.0)  # Eq. 7


def paper_candidates(
    robot: Robot, target, *, fractions=BISECTOR_FRACTIONS, tol_mm: float = PAPER_TOL_MM, lv: float = None
) -> Candidates:
    """The paper method's alternative solutions of one target, in the paper's order.

    Order: Eq. 4 (the default), Eq. 17 (alternative base angle), then for each
    fraction ``f`` of the default bisector height ``h0`` (Eq. 7 with ``L_V = lv``),
    ``bisector_height = f h0`` with Eq. 4 and with Eq. 17.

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
    from snakeik.ik.registry import solve

    tgt = as_points(target, "target").reshape(3)
    fr = [check_positive(f, "fractions") for f in fractions]
    tol = check_positive(tol_mm, "tol_mm")
    lv = float(robot.a[0] + robot.a[1]) if lv is None else check_positive(lv, "lv")
    h0 = _paper_default_height(robot, tgt, lv)
    opts = [("eq4", {"base_angle": "eq4"}), ("eq17", {"base_angle": "eq17"})]
    for f in fr:
        if h0 * f > LENGTH_EPS_MM:
            for ba in ("eq4", "eq17"):
                opts.append((f"{ba} h={f:g}", {"base_angle": ba, "bisector_height": h0 * f}))
    qs, errs, labels = [], [], []
    for label, o in opts:
        res = solve(robot, tgt, method="paper", tol_mm=tol, lv=lv, **o)
        qs.append(np.asarray(res.q, float))
        errs.append(float(res.error_mm))
        labels.append(label)
    return Candidates(q=np.array(qs), error_mm=np.array(errs), labels=tuple(labels), tolerance_mm=tol)


# --------------------------------------------------------------------------- per-target avoidance
def _score(robot, q, organs, detector, link_radius, margin_mm):
    if len(q) == 0:
        return np.zeros(0), np.zeros(0, bool)
    cap = check_collisions(robot, q, organs, detector="capsule", link_radius=link_radius, margin_mm=margin_mm)
    if detector == "capsule":
        return cap.min_clearance, cap.any
    pap = check_collisions(robot, q, organs, detector="paper", margin_mm=margin_mm)
    return cap.min_clearance, pap.any


def _per_target(robot, targets, obstacles, detector, pick, method, tol) -> IKResult:
    """Validate, call ``pick(robot, target (3,), organs) -> (q, status, clearance, label)``
    for each target and pack the picks as one IKResult (0-d for one target (3,))."""
    robot = _check_robot(robot)
    check_choice(detector, DETECTORS, "detector")
    organs = Spheres.coerce(obstacles)
    pts = as_points(targets, "targets")
    single = pts.ndim == 1
    pts = pts.reshape(-1, 3)
    rows = [pick(robot, p, organs) for p in pts]
    q = np.array([r[0] for r in rows]).reshape(-1, robot.n)
    tip = fk(robot, q)
    err = np.linalg.norm(tip - pts, axis=-1)
    status = np.array([r[1] for r in rows], dtype=np.int8)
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
            "min_clearance_mm": np.array([r[2] for r in rows], float),
            "avoid_option": np.array([r[3] for r in rows], dtype=object),
        },
    )
    return out.reshape(()) if single else out


def paper_admissible(cands: Candidates) -> np.ndarray:
    """Paper-method candidates usable for avoidance, shape (c,).

    A candidate within ``tolerance_mm`` of the target, or -- because the faithful
    method misses some reachable targets by several mm -- no worse than the
    ordinary (Eq. 4, first) candidate by more than ``tolerance_mm``.
    """
    if len(cands) == 0:
        return np.zeros(0, bool)
    return cands.reached | (cands.error_mm <= cands.error_mm[0] + cands.tolerance_mm)


def _choose(robot, cands, organs, detector, link_radius, margin_mm, prefer, admissible):
    clr, hit = _score(robot, cands.q, organs, detector, link_radius, margin_mm)
    clean = np.nonzero(admissible & ~hit)[0]
    if clean.size:
        i = clean[0] if prefer == "first" else clean[np.argmax(clr[clean])]
    else:
        usable = np.nonzero(admissible)[0]
        if not usable.size:
            return None
        i = usable[np.argmax(clr[usable])]
    if not cands.reached[i]:
        st = Status.UNREACHABLE if prefer == "safest" else Status.APPROXIMATE
    else:
        st = Status.REACHED if clean.size else Status.COLLISION
    return cands.q[i], st, clr[i], cands.labels[i]


def avoid_exact(
    robot: Robot,
    targets,
    obstacles,
    *,
    link_radius: float = LINK_RADIUS_MM,
    detector: str = "capsule",
    margin_mm: float = 0.0,
    samples: int = FAMILY_SAMPLES,
) -> IKResult:
    """Exact IK that maximises the minimum link-organ clearance over the self-motion family.

    Parameters
    ----------
    robot : Robot
        4-link chain with d = 0, twists +-pi/2.
    targets : array_like, shape (k, 3) or (3,)
        Tip targets, mm (world frame).
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Organs, mm.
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

    def pick(robot, p, organs):
        c = exact_candidates(robot, p, samples=samples)
        chosen = _choose(robot, c, organs, detector, link_radius, margin_mm, "safest", c.reached)
        if chosen is None:
            from snakeik.ik.registry import solve

            res = solve(robot, p, method="exact")
            q = np.asarray(res.q, float)
            clr, hit = _score(robot, q[None], organs, detector, link_radius, margin_mm)
            st = int(res.status)
            if st == Status.REACHED and hit[0]:
                st = Status.COLLISION
            chosen = (q, st, clr[0], "exact-solver")
        return chosen

    return _per_target(robot, targets, obstacles, detector, pick, "exact", EXACT_TOL_MM)


def avoid_paper(
    robot: Robot,
    targets,
    obstacles,
    *,
    link_radius: float = LINK_RADIUS_MM,
    detector: str = "capsule",
    margin_mm: float = 0.0,
    fractions=BISECTOR_FRACTIONS,
    tol_mm: float = PAPER_TOL_MM,
) -> IKResult:
    """The paper's avoidance: Eq. 4, then Eq. 17, then bisector heights, first collision-free wins.

    Parameters
    ----------
    robot : Robot
    targets : array_like, shape (k, 3) or (3,)
        Tip targets, mm (world frame).
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Organs, mm.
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

    def pick(robot, p, organs):
        c = paper_candidates(robot, p, fractions=fractions, tol_mm=tol_mm)
        chosen = _choose(robot, c, organs, detector, link_radius, margin_mm, "first", paper_admissible(c))
        if chosen is None:
            clr, _ = _score(robot, c.q[:1], organs, detector, link_radius, margin_mm)
            chosen = (c.q[0], Status.APPROXIMATE, clr[0], c.labels[0])
        return chosen

    return _per_target(robot, targets, obstacles, detector, pick, "paper", tol_mm)
