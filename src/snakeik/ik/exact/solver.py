"""Exact, complete position IK of the paper's 2-link and 4-link lead modules.

Closed form plus the roots of quadratics -- no iteration, no tolerance-driven
loop.  The 4-link module is redundant: theta1 parametrises its self-motion and
a redundancy criterion (:mod:`snakeik.ik.redundancy`) picks one member of the
family.  The derivation, with equation numbers used in the comments below, is
in ``docs/exact_solver.md``.

References
----------
Omisore et al. (2017), Eq. 14 (DH transforms), Table 1 (the module), Table 4
(the complete workspaces this solver reaches to 1e-6 mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from snakeik.ik.exact import batch as xb
from snakeik.ik.exact import limits as xl
from snakeik.ik.exact.family import SelfMotion, feasible_theta1_intervals, self_motion
from snakeik.ik.exact.model import ExactModel, exact_model
from snakeik.ik.exact.scalar import (
    FOLD_OFFSETS,
    FOLD_STEPS,
    GAIN_MAX,
    REFINE_MAX_RAD,
    REFINE_MIN_SQ,
    solve_one,
)
from snakeik.ik.redundancy import CRITERIA, criterion_cost, fit_into_limits, limit_violation, min_clearance
from snakeik.ik.result import IKResult, Status
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_CANDIDATE_MM, EXACT_TOL_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_joints, check_choice, check_int, check_positive
from snakeik.safety.obstacles import Spheres

__all__ = [
    "DEFAULT_SAMPLES",
    "SelfMotion",
    "feasible_theta1_intervals",
    "self_motion",
    "solve_exact",
]

#: theta1 samples used by the "limits" and "clearance" criteria when ``samples`` is not given.
DEFAULT_SAMPLES = 64
#: Largest step (rad) of the "closest" refinement along theta1.
_REFINE_MAX_RAD = REFINE_MAX_RAD
#: Offsets (in sample spacings) of the zoom grid around the best sampled theta1.
_ZOOM = np.array([-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0])
_ZOOM_LEVELS = 2
#: Targets per call of the batch core (bounds memory: a few hundred bytes per target and candidate).
_BATCH_ROWS = 65536
#: Rows per chunk when many candidates per target are scored (bounds memory).
_CHUNK = 4096
#: Slack (rad) when testing joint limits, for angles computed at a limit.
_LIMIT_SLACK_RAD = xb.LIMIT_SLACK_RAD

_EMPTY = np.empty((0, 3))
#: Targets farther than this many reaches from joint 1 are answered without the quadratics
#: (whose squares would overflow): UNREACHABLE, the straight pose aimed at the target.
FAR_REACHES = 1e6


@dataclass(frozen=True)
class _Options:
    criterion: str
    reference: np.ndarray  # (N, n) joint space
    samples: int
    centers: np.ndarray  # (m, 3)
    radii: np.ndarray  # (m,)
    link_radius: float
    tol_mm: float
    has_obstacles: bool


def _parse_options(
    m: ExactModel, N: int, criterion, reference, samples, obstacles, link_radius, tol_mm
) -> _Options:
    check_choice(criterion, CRITERIA, "criterion")
    tol = check_positive(tol_mm, "tol_mm")
    if reference is None:
        ref = np.zeros((N, m.n))
    else:
        ref = as_joints(reference, m.n, "reference")
        ref = ref.reshape(-1, m.n)
        if ref.shape[0] == 1:
            ref = np.broadcast_to(ref, (N, m.n))
        elif ref.shape[0] != N:
            raise ValueError(
                f"reference must have shape ({m.n},) or one row per target ({N}, {m.n}), "
                f"got shape {np.shape(reference)}"
            )
    if samples is None:
        samples = 0 if criterion == "closest" else DEFAULT_SAMPLES
    samples = check_int(samples, "samples", minimum=0)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)
    if obstacles is None:
        if criterion == "clearance":
            raise ValueError(
                "criterion 'clearance' needs obstacles (snakeik.Spheres or (centers (m, 3), radii (m,)))"
            )
        centers, radii, has = _EMPTY, np.empty(0), False
    else:
        sp = Spheres.coerce(obstacles, "obstacles")
        centers, radii, has = sp.centers, sp.radii, True
    return _Options(criterion, ref, samples, centers, radii, rho, tol, has)


def solve_exact(
    robot: Robot,
    targets,
    *,
    criterion: str = "closest",
    reference=None,
    samples: int | None = None,
    obstacles=None,
    link_radius: float = LINK_RADIUS_MM,
    tol_mm: float = EXACT_TOL_MM,
) -> IKResult:
    """Exact position IK for the paper's 2- and 4-link lead modules.

    Parameters
    ----------
    robot : Robot
        A 2- or 4-link chain with ``d = 0`` and twists ``+-pi/2`` (the paper's
        modules, any link lengths with ``a_2 != a_3``); otherwise ``ValueError``.
    targets : array_like, shape (N, 3)
        Tip targets in mm, robot base frame (via :func:`snakeik.solve`: any batch shape, world frame).
    criterion : {"closest", "limits", "clearance"}
        Redundancy resolution (:mod:`snakeik.ik.redundancy`).  ``"closest"``: the
        branch nearest to ``reference`` at theta1 of ``reference``, improved by one
        Gauss-Newton step along the self-motion (or, where that theta1 reaches no
        exact solution, at the nearest feasible theta1); ``"limits"``: inside the
        limits, nearest the middle of each joint range; ``"clearance"``: the largest
        minimum clearance to ``obstacles``.
    reference : array_like, shape (n,) or (N, n), optional
        Reference configuration(s), rad (default zeros); per target when (N, n).
    samples : int, optional
        Extra theta1 values per target scored by the criterion, evenly spaced
        from the reference's theta1 (default 0 for ``"closest"``, 64 otherwise;
        two 4x finer zooms follow around the best).  With ``samples > 0``, and
        whenever the reference's theta1 reaches no exact solution, the exact end
        points of the feasible theta1 set (eq. 7) are candidates too.
    obstacles : Spheres or (centers (m, 3), radii (m,)), optional
        Spherical obstacles, mm (base frame here; :func:`snakeik.solve` maps
        world-frame obstacles).  Required for ``"clearance"``; when given, the
        result's ``extras["min_clearance_mm"]`` holds the chosen solution's clearance.
    link_radius : float
        Capsule radius of every link for clearances, mm.
    tol_mm : float
        Tip error (mm) at or below which a target counts as reached.

    Returns
    -------
    IKResult
        ``status`` is ``Status.REACHED`` or ``Status.UNREACHABLE``; always
        ``error_mm = |fk(q) - target|``.  For an unreachable target ``q`` is the
        nearest reachable configuration found and ``error_mm`` its distance: the
        true distance for 2 links on full-turn ranges, the minimum over a fixed
        theta1 grid of the boundary-tori distance for 4 links (true distance to the
        grid's resolution when a2 > a3, an upper bound otherwise), and with
        binding joint limits the nearest point found inside them (an upper bound).
        Targets beyond ``FAR_REACHES`` reaches get the straight pose aimed at them.
        ``extras["nearest_point"]`` (N, 3) is the tip of ``q`` (the nearest
        reachable point found for unreachable targets).

    Notes
    -----
    Joint angles are wrapped into [-pi, pi) when every range holds [-pi, pi],
    otherwise mapped to their representative inside ``robot.limits`` (for ranges
    wider than a full turn and criterion "closest": the one nearest the
    reference).  ``q`` is always inside the limits; with binding limits the
    limit crossings of every branch are exact candidates (``docs/exact_solver.md``,
    "Joint limits").

    References
    ----------
    ``docs/exact_solver.md``; Omisore et al. (2017), Eq. 14 and Table 4.
    """
    m = exact_model(robot)
    targets = np.asarray(targets, dtype=float).reshape(-1, 3)
    N = targets.shape[0]
    opts = _parse_options(m, N, criterion, reference, samples, obstacles, link_radius, tol_mm)
    if N == 0:
        q = np.empty((0, m.n))
    elif N <= _BATCH_ROWS:
        q, _ = _solve_batch(m, targets, opts, robot)
    else:  # bounded memory for huge batches
        q = np.empty((N, m.n))
        for start in range(0, N, _BATCH_ROWS):
            sl = slice(start, start + _BATCH_ROWS)
            q[sl], _ = _solve_batch(m, targets[sl], replace(opts, reference=opts.reference[sl]), robot)
    if opts.criterion == "closest" and m.wide and N:
        # ranges wider than a full turn: the representative nearest to the reference
        wide = (m.limits[:, 1] - m.limits[:, 0]) > 2 * math.pi + 1e-9
        q = np.where(wide, fit_into_limits(q, m.limits, reference=opts.reference), q)
    return _result(m, robot, targets, q, opts)


def _distance(a, b):
    """|a - b| over the last axis, without overflow for huge coordinates (rows of (N, 3))."""
    d = a - b
    with np.errstate(over="ignore", invalid="ignore"):
        err = np.sqrt(np.einsum("...i,...i->...", d, d))
    bad = ~np.isfinite(err)
    if bad.any():
        s = np.abs(d[bad]).max(axis=-1, keepdims=True)
        err[bad] = s[:, 0] * np.linalg.norm(d[bad] / s, axis=-1)
    return err


def _result(m: ExactModel, robot: Robot, targets, q, opts: _Options) -> IKResult:
    tip = xb.fk_theta(m, q + np.asarray(m.offset))
    err = _distance(tip, targets)
    success = err <= opts.tol_mm
    status = np.where(success, Status.REACHED, Status.UNREACHABLE).astype(np.int8)
    extras = {"nearest_point": tip}
    if opts.has_obstacles:
        extras["min_clearance_mm"] = min_clearance(robot, q, opts.centers, opts.radii, opts.link_radius)
    return IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=success,
        status=status,
        iterations=np.ones(q.shape[0], dtype=np.int64),
        method="exact",
        tolerance_mm=opts.tol_mm,
        extras=extras,
    )


# ----------------------------------------------------------------------------- single-target path
def _const(value, dtype):
    arr = np.array(value, dtype=dtype)
    arr.setflags(write=False)
    return arr


_TRUE, _FALSE = _const(True, bool), _const(False, bool)
_REACHED, _UNREACHABLE = _const(Status.REACHED, np.int8), _const(Status.UNREACHABLE, np.int8)
_ONE = _const(1, np.int64)


def _squeeze(res: IKResult) -> IKResult:
    """A one-target (1,) result as 0-d arrays."""
    return IKResult(
        q=res.q[0],
        tip=res.tip[0],
        error_mm=res.error_mm.reshape(()),
        success=res.success.reshape(()),
        status=res.status.reshape(()),
        iterations=res.iterations.reshape(()),
        method=res.method,
        tolerance_mm=res.tolerance_mm,
        extras={k: v.reshape(v.shape[1:]) for k, v in res.extras.items()},
    )


def _single_target(
    robot: Robot,
    target,
    *,
    criterion: str = "closest",
    reference=None,
    samples: int | None = None,
    obstacles=None,
    link_radius: float = LINK_RADIUS_MM,
    tol_mm: float = EXACT_TOL_MM,
) -> IKResult:
    """:func:`solve_exact` for one target (3,), returning 0-d arrays.

    Called by :func:`snakeik.solve` for a single target (moved into the robot's
    base frame, robot at its origin).
    The common case (criterion "closest", no samples, no obstacles, full-turn
    joint ranges) runs in plain ``math`` (:mod:`._exact_scalar`); everything else
    goes through the batch path.
    """
    m = exact_model(robot)
    fast = (
        criterion == "closest"
        and not samples
        and obstacles is None
        and m.full_turn
        and not m.wide
        and type(tol_mm) is float
        and tol_mm > 0.0
        and math.isfinite(tol_mm)
        and (link_radius is LINK_RADIUS_MM or (type(link_radius) in (float, int) and link_radius >= 0))
        and (samples is None or (type(samples) is int and samples == 0))
    )
    if fast:
        if reference is None:
            ref = _ZEROS[m.n]
        elif type(reference) is np.ndarray and reference.shape == (m.n,) and reference.dtype == np.float64:
            ref = reference.tolist()
            fast = math.isfinite(sum(ref))
        elif (
            type(reference) in (list, tuple)
            and len(reference) == m.n
            and all(type(v) in (float, int) for v in reference)
        ):
            ref = [float(v) for v in reference]
            fast = math.isfinite(sum(ref))
        else:
            fast = False
    if fast:
        x, y, z = target.tolist()
        far = FAR_REACHES * max(m.scale, 1.0)
        fast = -far <= x <= far and -far <= y <= far and -far <= z <= far
    if fast:
        hit = solve_one(m, x, y, z, ref, min(EXACT_CANDIDATE_MM, tol_mm), tol_mm)
        if hit is not None:
            q, tip, err = hit
            tip = np.array(tip)
            ok = err <= tol_mm
            # the fields IKResult.__init__ would set (its frozen-dataclass __init__ costs more than the solve)
            res = object.__new__(IKResult)
            res.__dict__.update(
                q=np.array(q),
                tip=tip,
                error_mm=np.array(err),
                success=_TRUE if ok else _FALSE,
                status=_REACHED if ok else _UNREACHABLE,
                iterations=_ONE,
                method="exact",
                tolerance_mm=tol_mm,
                extras=MappingProxyType({"nearest_point": tip}),
            )
            return res
    return _squeeze(
        solve_exact(
            robot,
            target.reshape(1, 3),
            criterion=criterion,
            reference=reference,
            samples=samples,
            obstacles=obstacles,
            link_radius=link_radius,
            tol_mm=tol_mm,
        )
    )


_ZEROS = {2: (0.0, 0.0), 4: (0.0, 0.0, 0.0, 0.0)}
#: The dispatcher calls this for one target (see snakeik.solve).
solve_exact.single_target = _single_target


# ----------------------------------------------------------------------------- batch path
def _to_joint(m: ExactModel, theta):
    return xb.to_joint(m, theta)


def _feasible_points(m: ExactModel, x, y, z):
    """Candidate c = cos(theta1 - phi) values (N, 15): breakpoints and segment midpoints (eq. 7),
    their feasibility (N, 15) and phi (N,)."""
    r = np.hypot(x, y)
    P2 = x * x + y * y + z * z
    bp = xb.c_breakpoints(m, r, P2)
    cs = np.concatenate([bp, 0.5 * (bp[:, 1:] + bp[:, :-1])], axis=1)
    return cs, xb.violation_at_c(m, cs, r[:, None], P2[:, None]), np.arctan2(y, x)


def _branches_with_error(m: ExactModel, t1, x, y, z, fk_errors: bool = False, t3_ref=None):
    """4-link candidates at ``t1 (N, S)``: theta (N, 4 S, 4) and tip errors (N, 4 S), mm.

    The error is the branch's violation measure (u outside its range, miss of
    complex roots; 0 for an interior exact solution), or with ``fk_errors`` the
    true tip error of the forward chain (used to recheck the rare targets whose
    chosen configuration misses the tolerance).  ``t3_ref (N,)``: DH theta3 used
    where theta3 is free (u = 0).
    """
    N = x.size
    x, y, z = x[:, None], y[:, None], z[:, None]
    th, viol = xb.branches4(m, t1, x, y, z, None if t3_ref is None else t3_ref[:, None])
    th, viol = th.reshape(N, -1, 4), viol.reshape(N, -1)
    if fk_errors:
        viol = _fk_error(m, th, x[:, 0], y[:, 0], z[:, 0])
    return th, viol


def _fk_error(m: ExactModel, th, x, y, z):
    """|fk(th) - target| (mm) for candidates ``th (N, K, 4)`` and targets (N,)."""
    tip = xb.fk_theta(m, th)
    return np.sqrt(
        (tip[..., 0] - x[:, None]) ** 2 + (tip[..., 1] - y[:, None]) ** 2 + (tip[..., 2] - z[:, None]) ** 2
    )


def _candidate_theta(
    m: ExactModel,
    x,
    y,
    z,
    t1_ref,
    samples: int,
    extended: bool,
    nearest_only: bool = False,
    thr: float = 0.0,
    fk_errors: bool = False,
    t3_ref=None,
):
    """DH candidates (N, K, n) and their error measures (N, K), mm (see _branches_with_error).

    Stage 1 (``extended=False``): theta1 = the reference's.  Extended: also both
    signs of arccos of every breakpoint and mid-segment point of the feasible set
    in c (eq. 7) and ``samples`` evenly spaced theta1; with binding joint limits,
    also the theta1 values where a branch meets a limit and the midpoints between
    all of them (eq. 10, :mod:`._exact_limits`).  ``nearest_only``: instead of all
    breakpoints, only the feasible theta1 nearest to the reference's (the
    projection onto the feasible set, which lies at a breakpoint).
    """
    if m.n == 2:
        phi = np.arctan2(y, x)
        t1 = np.stack([phi, phi + math.pi, t1_ref], axis=-1)
        th, d = xb.branches2(m, t1, x[:, None], y[:, None], z[:, None])
        return th.reshape(x.size, -1, 2), d.reshape(x.size, -1)
    if not extended:
        return _branches_with_error(m, t1_ref[:, None], x, y, z, fk_errors, t3_ref)
    cs, viol_c, phi = _feasible_points(m, x, y, z)
    psi = np.arccos(np.clip(cs, -1.0, 1.0))
    if nearest_only:
        psi_ref = xb.wrap(t1_ref - phi)
        gap = np.abs(psi - np.abs(psi_ref)[:, None])
        # exact points first (a point merely within thr only when there is no exact one)
        gap = np.where(
            viol_c <= min(EXACT_CANDIDATE_MM, thr), gap, np.where(viol_c <= thr, gap + 10.0, np.inf)
        )
        k = np.argmin(gap, axis=1)
        best = psi[np.arange(x.size), k]
        cols = [(phi + np.where(psi_ref < 0, -best, best))[:, None]]
    else:
        cols = [t1_ref[:, None], phi[:, None] + psi, phi[:, None] - psi]
    if samples > 0:
        cols.append(t1_ref[:, None] + (2 * math.pi / (samples + 1)) * np.arange(1, samples + 1))
    t1 = np.concatenate(cols, axis=1)
    if m.binding:
        t3 = t1_ref * 0.0 if t3_ref is None else t3_ref
        t1 = xl.limited_theta1(m, x, y, z, t1, t3, thr)
    return _branches_with_error(m, t1, x, y, z, fk_errors, t3_ref)


def _select(m: ExactModel, robot: Robot, th, err, ref, opts: _Options):
    """Best candidate per row by the criterion.

    Candidates within ``EXACT_CANDIDATE_MM`` come first; the others within
    ``tol_mm`` only when no exact one exists (e.g. theta1 of the reference for a
    target a hair off the base axis).  Outside the joint limits: not valid.

    Returns
    -------
    j : ndarray of int, shape (N,)
        Index of the chosen candidate.
    ok : ndarray of bool, shape (N,)
        The chosen candidate is valid (within tol_mm and the limits).
    q : ndarray, shape (N, n)
        Its joint angles.
    kin : ndarray of bool, shape (N, K)
        Candidates within tol_mm, limits ignored.
    """
    kin = err <= opts.tol_mm
    valid = kin
    if opts.criterion == "closest" and m.full_turn:
        cost = np.sqrt(_sq_dist(th, (np.asarray(m.offset) + ref)[:, None, :]))
    else:
        q = _to_joint(m, th)
        if not m.full_turn:
            valid = kin & (limit_violation(q, m.limits) <= _LIMIT_SLACK_RAD)
        clr = None
        if opts.criterion == "clearance":
            clr = min_clearance(robot, q, opts.centers, opts.radii, opts.link_radius)
        cost = criterion_cost(opts.criterion, q, ref[:, None, :], m.limits, clr)
    cost = np.where(err <= min(EXACT_CANDIDATE_MM, opts.tol_mm), cost, cost + 1e12)
    cost = np.where(valid, cost, np.inf)
    j = np.argmin(cost, axis=1)
    r = np.arange(th.shape[0])
    return j, valid[r, j], _to_joint(m, th[r, j]), kin


def _stage1_closest(m: ExactModel, robot: Robot, x, y, z, t1_ref, ref, opts: _Options, fk_errors: bool):
    """Criterion "closest", 4 links: theta1 of the reference plus one Gauss-Newton step along theta1.

    For the best exact branch j at theta1_ref, ``d = wrap(q - reference)`` and the
    derivative ``q'`` of branch j along theta1 (implicit differentiation of the
    closed form) give the step ``delta = -(d . q') / |q'|^2`` (eq. 9); branch j is
    evaluated again at ``theta1_ref + delta`` (``|delta| <= _REFINE_MAX_RAD``).  The
    five candidates are ranked together, so the step never makes the answer
    worse; it is a fixed amount of work, not a loop.

    Returns the chosen DH angles (N, 4), their error measure (N,), validity (N,),
    a flag (N,) ``refine`` and the part (N,) of it due to the first reason, ``refine``: a branch that does not exist at theta1_ref (u
    clamped into its range) is nearer to the reference than the choice -- the
    reference sits just past the end of that branch's interval, so the exact end
    points must be candidates too (no branch jump at a fold of the family) -- or
    the branch moves fast along theta1 (``|q'|^2 > _GAIN_MAX``: u ~ 0 or a fold),
    where one linear step is not to be trusted; see :func:`_fold_refine`.
    """
    N = x.size
    rows = np.arange(N)
    off = np.asarray(m.offset)
    shift = off + ref
    t3_ref = shift[:, 2]
    exact_mm = min(EXACT_CANDIDATE_MM, opts.tol_mm)
    th0, e0 = _candidate_theta(m, x, y, z, t1_ref, 0, False, fk_errors=fk_errors, t3_ref=t3_ref)
    D = _sq_dist(th0, shift[:, None, :])
    d2 = np.where(e0 <= exact_mm, D, np.inf)
    j = np.argmin(d2, axis=1)
    D0 = d2[rows, j]
    delta, gain = xb.gn_step(m, t1_ref, x, y, z, j, shift, with_gain=True)
    delta = np.clip(delta, -_REFINE_MAX_RAD, _REFINE_MAX_RAD)
    delta = np.where(np.isfinite(D0), delta, 0.0)  # no exact branch at theta1_ref: projection instead
    th1, e1 = xb.branch4_one(m, t1_ref + delta, x, y, z, j, viol=True, t3_ref=t3_ref)
    th1, e1 = th1[:, None, :], e1[:, None]
    if fk_errors:
        e1 = _fk_error(m, th1, x, y, z)
    th = np.concatenate([th0, th1], axis=1)
    err = np.concatenate([e0, e1], axis=1)
    D = np.concatenate([D, _sq_dist(th1, shift[:, None, :])], axis=1)
    near = np.min(np.where(e0 > exact_mm, D[:, :4], np.inf), axis=1)
    if not m.full_turn:
        j, ok, _, _ = _select(m, robot, th, err, ref, opts)
    else:
        cost = np.where(err <= exact_mm, D, D + 1e24)  # exact candidates first (as _select)
        cost = np.where(err <= opts.tol_mm, cost, np.inf)
        j = np.argmin(cost, axis=1)
        ok = np.isfinite(cost[rows, j])
    # refine where the one step is not to be trusted: a branch past its end is nearer, or the
    # branch moves fast along theta1 (next to u = 0 or a fold), |theta'|^2 > _GAIN_MAX
    Dj = D[rows, j]
    at_end = near < Dj
    return th[rows, j], err[rows, j], ok, at_end | ((gain > _GAIN_MAX) & (Dj > REFINE_MIN_SQ)), at_end


#: |dq/dtheta1|^2 above which the "closest" step is refined (the branch turns fast: u ~ 0 or a fold).
_GAIN_MAX = GAIN_MAX
#: theta1 offsets (rad) tried on both sides of the choice when one step is not trusted (next to an
#: end point the branches move like a square root of the offset), then up to _FOLD_STEPS Gauss-Newton
#: steps (the same tuple as the single-target path's, so both shapes rank the same candidates).
_FOLD_OFFSETS = np.array(FOLD_OFFSETS)
_FOLD_STEPS = FOLD_STEPS


def _fold_refine(
    m: ExactModel, robot: Robot, x, y, z, th_best, err_best, ref, opts: _Options, fk_errors: bool
):
    """Improve a "closest" choice where one Gauss-Newton step is not trusted (fixed work).

    Either the branch that the reference follows ends at a fold of the family
    (s4 = 0) just past theta1 of the reference -- its nearest member is near that
    end point -- or the branch turns fast along theta1 (u ~ 0).  The branches at
    ``_FOLD_OFFSETS`` from the chosen theta1 are candidates, then ``_FOLD_STEPS``
    Gauss-Newton steps (eq. 9) along the best one; all are ranked together
    (``_exact_scalar._fold_refine`` is the same for one target).
    Returns DH angles (N, 4) and their error measure (N,).
    """
    N = x.size
    r = np.arange(N)
    shift = np.asarray(m.offset) + ref
    t3 = shift[:, 2]
    thc, ec = _branches_with_error(m, th_best[:, 0:1] + _FOLD_OFFSETS, x, y, z, fk_errors, t3)
    th = np.concatenate([th_best[:, None], thc], axis=1)
    err = np.concatenate([err_best[:, None], ec], axis=1)
    j, _, _, _ = _select(m, robot, th, err, ref, opts)
    cur_th, cur_err = th[r, j], err[r, j]
    bj = np.maximum(j - 1, 0) % 4  # branch of the choice (column 0, the given choice: no step)
    for _ in range(_FOLD_STEPS):
        delta = np.clip(xb.gn_step(m, cur_th[:, 0], x, y, z, bj, shift), -_REFINE_MAX_RAD, _REFINE_MAX_RAD)
        thn, en = xb.branch4_one(m, cur_th[:, 0] + delta, x, y, z, bj, viol=True, t3_ref=t3)
        if fk_errors:
            en = _fk_error(m, thn[:, None], x, y, z)[:, 0]
        en = np.where(j > 0, en, np.inf)
        th2 = np.stack([cur_th, thn], axis=1)
        err2 = np.stack([cur_err, en], axis=1)
        jj, _, _, _ = _select(m, robot, th2, err2, ref, opts)
        cur_th, cur_err = th2[r, jj], err2[r, jj]
    return cur_th, cur_err


def _sq_dist(theta, shift):
    """Squared wrapped distance ``sum wrap(theta - shift)^2`` over the last axis (in place, few passes)."""
    d = np.subtract(theta, shift)
    k = np.multiply(d, 1.0 / (2.0 * math.pi))
    np.rint(k, out=k)
    k *= 2.0 * math.pi
    d -= k
    d *= d
    return d.sum(axis=-1)


def _aimed(m: ExactModel, x, y, z):
    """Joint angles (N, n) of the straight pose (theta_k = 0 for k >= 3) aimed at far targets."""
    r = np.hypot(x, y)
    th = np.zeros((x.size, m.n))
    th[:, 0] = np.arctan2(y, x)
    th[:, 1] = np.arctan2(m.eps[0] * z, r)
    return _to_joint(m, th)


def _solve_batch(
    m: ExactModel, targets, opts: _Options, robot: Robot, fk_errors: bool = False, nearest: bool = True
):
    """Joint solutions (N, n) and a flag (N,) telling whether an exact candidate was found.

    Candidates are ranked by their violation measure; targets whose final
    configuration misses ``tol_mm`` by the forward chain are solved again with
    true tip errors for every candidate (``fk_errors``), a safety net for
    rounding near singular configurations.  ``nearest=False`` skips the
    nearest-point search for targets found unreachable (their rows of q are then
    undefined and their flag False).
    """
    N = targets.shape[0]
    q_out = np.empty((N, m.n))
    found = np.zeros(N, dtype=bool)
    # far targets (the squares in eqs. 4-8 would overflow): the straight pose aimed at them
    with np.errstate(over="ignore", invalid="ignore"):
        far_out = ~(np.abs(targets).max(axis=1) <= FAR_REACHES * max(m.scale, 1.0))
    if far_out.any():
        q_out[far_out] = _aimed(m, targets[far_out, 0], targets[far_out, 1], targets[far_out, 2])
        if m.binding:
            q_out[far_out] = np.clip(q_out[far_out], m.limits[:, 0], m.limits[:, 1])
        near = np.flatnonzero(~far_out)
        if near.size:
            q2, f2 = _solve_batch(
                m, targets[near], replace(opts, reference=opts.reference[near]), robot, fk_errors, nearest
            )
            q_out[near], found[near] = q2, f2
        return q_out, found
    x, y, z = targets[:, 0], targets[:, 1], targets[:, 2]
    ref = np.asarray(opts.reference)
    t1_ref = ref[:, 0] + m.offset[0]
    t3_ref = ref[:, 2] + m.offset[2] if m.n == 4 else None
    rows = np.arange(N)
    # stage 1 ("closest"): theta1 of the reference plus one refinement step along theta1
    stage1 = opts.criterion == "closest" and m.n == 4
    exact_mm = min(EXACT_CANDIDATE_MM, opts.tol_mm)
    near_end = np.zeros(N, dtype=bool)
    if stage1 and opts.samples > 0 and not m.binding:
        # the answer without samples is a candidate: samples never make "closest" farther
        q_plain, f_plain = _solve_batch(m, targets, replace(opts, samples=0), robot, fk_errors, nearest=False)
        th1_best = np.where(f_plain[:, None], q_plain, 0.0) + np.asarray(m.offset)
        err1_best = np.where(f_plain, _fk_error(m, th1_best[:, None], x, y, z)[:, 0], np.inf)
        found = f_plain & (err1_best <= exact_mm)
        todo = rows
    elif stage1:
        th1_best, err1_best, ok, near_end, at_end = _stage1_closest(
            m, robot, x, y, z, t1_ref, ref, opts, fk_errors
        )
        found = ok & (err1_best <= exact_mm)
        near_end &= found
        q_out[found] = _to_joint(m, th1_best[found])
        todo = rows if opts.samples > 0 else np.flatnonzero(~found)
        ne = np.flatnonzero(near_end)
        if ne.size and opts.samples == 0 and not m.binding:
            # the one step is not to be trusted here: every exact end point of the feasible set
            # (a fold next to the reference), then a local search (_fold_refine)
            th_e, err_e = _candidate_theta(
                m,
                x[ne],
                y[ne],
                z[ne],
                t1_ref[ne],
                0,
                True,
                thr=opts.tol_mm,
                fk_errors=fk_errors,
                t3_ref=t3_ref[ne],
            )
            err_e = np.where(at_end[ne, None], err_e, np.inf)  # end points only for a branch past its end
            th_e = np.concatenate([th1_best[ne, None], th_e], axis=1)
            err_e = np.concatenate([err1_best[ne, None], err_e], axis=1)
            j, _, _, _ = _select(m, robot, th_e, err_e, ref[ne], opts)
            r = np.arange(ne.size)
            th_n, _ = _fold_refine(
                m, robot, x[ne], y[ne], z[ne], th_e[r, j], err_e[r, j], ref[ne], opts, fk_errors
            )
            q_out[ne] = _to_joint(m, th_n)
    else:
        todo = rows
    # extended candidate set, in chunks
    samples = opts.samples if not m.binding else max(opts.samples, DEFAULT_SAMPLES)
    chunk = _CHUNK if not m.binding else _CHUNK // 8
    kin_any = np.zeros(N, dtype=bool)
    for start in range(0, todo.size, chunk):
        idx = todo[start : start + chunk]
        xi, yi, zi, ri = x[idx], y[idx], z[idx], ref[idx]
        t3i = None if t3_ref is None else t3_ref[idx]
        th, err = _candidate_theta(
            m,
            xi,
            yi,
            zi,
            t1_ref[idx],
            samples,
            True,
            nearest_only=stage1 and samples == 0 and not m.binding,
            thr=opts.tol_mm,
            fk_errors=fk_errors,
            t3_ref=t3i,
        )
        if stage1:  # the stage-1 choice stays a candidate
            th = np.concatenate([th1_best[idx, None], th], axis=1)
            err = np.concatenate([err1_best[idx, None], err], axis=1)
        r = np.arange(idx.size)
        j, ok, q, kin = _select(m, robot, th, err, ri, opts)
        kin_first = kin.any(axis=1)
        th_kin = th
        for level in range(_ZOOM_LEVELS if samples > 0 and m.n == 4 else 0):
            # zoom: a 4x finer theta1 grid, one spacing either side of the best candidate
            t1z = th[r, j, 0][:, None] + (2 * math.pi / (samples + 1)) * _ZOOM / 4**level
            thz, errz = _branches_with_error(m, t1z, xi, yi, zi, fk_errors, t3i)
            th = np.concatenate([th[r, j][:, None], thz], axis=1)
            err = np.concatenate([err[r, j][:, None], errz], axis=1)
            j, ok, q, _ = _select(m, robot, th, err, ri, opts)
        q_out[idx] = q
        found[idx] = ok
        # reachable kinematically but not within the limits: least violation as a start of the search below
        lim_only = ~ok & kin_first
        if lim_only.any():
            qk = _to_joint(m, th_kin)
            lv = np.where(kin, limit_violation(qk, m.limits), np.inf)
            jj = np.argmin(lv, axis=1)
            q_out[idx[lim_only]] = qk[r, jj][lim_only]
        kin_any[idx] = kin_first
    # unreachable: nearest reachable point (boundary tori for 4 links, closed form for 2)
    far = np.flatnonzero(~found & ~kin_any)
    if far.size and nearest:
        xf, yf, zf = x[far], y[far], z[far]
        if m.n == 4:
            th, _ = xb.nearest4(m, xf, yf, zf)
            q_out[far] = _to_joint(m, th)
        else:
            th, d = xb.nearest2(m, xf, yf, zf, t1_ref[far])
            q = _to_joint(m, th)
            cost = d + 1e-9 * criterion_cost("closest", q, ref[far][:, None, :], m.limits)
            j = np.argmin(cost, axis=1)
            q_out[far] = q[np.arange(far.size), j]
    if m.binding and nearest:
        # no solution inside the limits: the nearest point found inside them (grid + projected LM)
        miss = np.flatnonzero(~found)
        if miss.size:
            starts = q_out[miss][:, None, :]
            if m.n == 2:
                th, _ = xb.nearest2(m, x[miss], y[miss], z[miss], t1_ref[miss])
                starts = np.concatenate([starts, _to_joint(m, th)], axis=1)
            q_out[miss], _ = xl.nearest_in_limits(m, robot, targets[miss], starts)
    if not m.full_turn:
        q_out = np.clip(q_out, m.limits[:, 0], m.limits[:, 1])
    if not fk_errors and m.n == 4:
        tip = xb.fk_theta(m, q_out + np.asarray(m.offset))
        miss = np.flatnonzero(np.linalg.norm(tip - targets, axis=-1) > opts.tol_mm)
        if miss.size:
            # unreachable rows keep their nearest point unless the recheck finds them reachable
            sub = replace(opts, reference=ref[miss])
            q2, f2 = _solve_batch(m, targets[miss], sub, robot, fk_errors=True, nearest=False)
            take = f2 | np.isin(miss, far, invert=True)
            if m.binding:
                take = f2
            q_out[miss[take]], found[miss[take]] = q2[take], f2[take]
    return q_out, found
