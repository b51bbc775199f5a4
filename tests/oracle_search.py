"""The numpy candidate search of the exact solver (:func:`solve_batch`): the oracle of the compiled search.

Until 0.3 this was ``snakeik.ik.exact.search``, the batch path of criteria "limits" and "clearance",
samples and binding limits; ``cpp/src/exact_search.cpp`` is the same search for one target and replaced it
(``tests/test_core_search.py`` compares the two).  What follows is the module's description as it was.

For each target: stage 1 (criterion "closest", 4 links: theta1 of the reference and
one Gauss-Newton step along theta1, eq. 9; refined next to a fold), then the
extended candidates (the end points of the feasible theta1 set, eq. 7, and
``samples`` more theta1 values; with binding joint limits the limit crossings,
eq. 10), ranked by the criterion; the nearest reachable point for unreachable
targets (eq. 8); and a recheck by true tip errors.  Each step is a named function
that returns an array or a small frozen dataclass.  The branch formulas are those of
:mod:`snakeik.ik.exact.branch` through :mod:`snakeik.ik.exact.batch`.  Criterion
"closest" on full-turn ranges without samples is solved by the compiled core instead
(:mod:`snakeik.ik.exact.native`, ``cpp/src/exact_short.cpp``: the same steps for one
target, plus the nearest member of the self-motion, ``docs/tracking.md``); this search
serves the other criteria, samples and binding limits.  Lengths mm, angles rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import oracle_batch as xo
import oracle_limits as xl
from numpy.typing import NDArray

from snakeik.ik.exact import batch as xb
from snakeik.ik.exact import native
from snakeik.ik.exact.model import ExactModel
from snakeik.ik.exact.options import DEFAULT_SAMPLES, Options
from snakeik.ik.redundancy import criterion_cost, limit_violation, min_clearance
from snakeik.ik.result import Status
from snakeik.model.angles import TWO_PI, wrap_angle
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_CANDIDATE_MM

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

#: Largest theta1 step (rad) of the "closest" refinement (eq. 9).
REFINE_MAX_RAD = 0.5
#: |dq/dtheta1|^2 above which the one step is not trusted (the branch turns fast: u ~ 0 or a fold) ...
GAIN_MAX = 1000.0
#: ... unless the choice is already this near to the reference (squared joint distance, rad^2).
REFINE_MIN_SQ = 1e-12
#: theta1 offsets (rad) tried on both sides of the choice when one step is not trusted (next to an
#: end point the branches move like a square root of the offset), then up to FOLD_STEPS Gauss-Newton
#: steps (the compiled core's kFoldOffsets / kFoldSteps, cpp/src/exact_short.cpp, are the same).
_OFFS = [0.2 * 4.0**-k for k in range(12)]
FOLD_OFFSETS = tuple([-v for v in _OFFS] + _OFFS[::-1])
FOLD_STEPS = 3

#: Offsets (in sample spacings) of the zoom grid around the best sampled theta1.
_ZOOM = np.array([-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0])
_ZOOM_LEVELS = 2
#: Rows per chunk when many candidates per target are scored (bounds memory).
_CHUNK = 4096
#: Slack (rad) when testing joint limits, for angles computed at a limit.
_LIMIT_SLACK_RAD = xb.LIMIT_SLACK_RAD
#: Targets farther than this many reaches from joint 1 are answered without the quadratics
#: (whose squares would overflow): UNREACHABLE, the straight pose aimed at the target.
FAR_REACHES = 1e6


# ----------------------------------------------------------------------------- batch path


def _to_joint(m: ExactModel, theta: Array) -> Array:
    return xb.to_joint(m, theta)


@dataclass(frozen=True)
class _Rows:
    """The targets of one batch core call, split into what the steps use (rad, mm)."""

    x: Array  # (N,) target, mm
    y: Array
    z: Array
    ref: Array  # (N, n) reference, joint space
    t1_ref: Array  # (N,) DH theta1 of the reference
    t3_ref: Array | None  # (N,) DH theta3 of the reference (4 links), used where theta3 is free

    @classmethod
    def of(cls, m: ExactModel, targets: Array, reference: Array) -> _Rows:
        ref = np.asarray(reference)
        t3 = ref[:, 2] + m.offset[2] if m.n == 4 else None
        return cls(targets[:, 0], targets[:, 1], targets[:, 2], ref, ref[:, 0] + m.offset[0], t3)

    def take(self, idx: IntArray) -> _Rows:
        """The rows ``idx``."""
        t3 = None if self.t3_ref is None else self.t3_ref[idx]
        return _Rows(self.x[idx], self.y[idx], self.z[idx], self.ref[idx], self.t1_ref[idx], t3)

    @property
    def targets(self) -> Array:
        """The targets (N, 3), mm (built when asked: the chunk loop does not need them)."""
        return np.stack([self.x, self.y, self.z], axis=-1)


@dataclass(frozen=True)
class _Candidates:
    """DH candidates per target and their error measure (mm): the violation measure of the
    branch, or with ``fk_errors`` the true tip error (see :func:`_branches_with_error`)."""

    theta: Array  # (N, K, n)
    err: Array  # (N, K)

    def prepend(self, theta: Array, err: Array) -> _Candidates:
        """With one more candidate per row, ``theta (N, n)``, in column 0."""
        return _Candidates(
            np.concatenate([theta[:, None], self.theta], axis=1),
            np.concatenate([err[:, None], self.err], axis=1),
        )


@dataclass(frozen=True)
class _Selection:
    """The best candidate per row by the criterion (:func:`_select`)."""

    j: IntArray  # (N,) index of the chosen candidate
    ok: BoolArray  # (N,) it is valid (within tol_mm and the limits)
    q: Array  # (N, n) its joint angles
    kin: BoolArray  # (N, K) candidates within tol_mm, limits ignored


@dataclass(frozen=True)
class Solution:
    """Joint solutions (N, n) and whether an exact candidate was found per row (N,)."""

    q: Array
    found: BoolArray


@dataclass(frozen=True)
class _Search:
    """What the candidate search found (:func:`_search`)."""

    q: Array  # (N, n); rows neither found nor reached kinematically are undefined
    found: BoolArray  # (N,) a valid exact candidate was chosen
    unreached: BoolArray  # (N,) no candidate within tol_mm at all (limits ignored): unreachable


@dataclass(frozen=True)
class _FeasiblePoints:
    """Where the feasible theta1 set of each target may end (eq. 7), :func:`_feasible_points`."""

    c: Array  # (N, 15) c = cos(theta1 - phi): the sorted breakpoints and the segment midpoints
    viol: Array  # (N, 15) violation measure at each, mm (0: feasible)
    phi: Array  # (N,) atan2(y, x), rad


def _feasible_points(m: ExactModel, x: Array, y: Array, z: Array) -> _FeasiblePoints:
    """The breakpoints and segment midpoints of the feasible set in c (eq. 7) and their feasibility."""
    r = np.hypot(x, y)
    P2 = x * x + y * y + z * z
    bp = xb.c_breakpoints(m, r, P2)
    cs = np.concatenate([bp, 0.5 * (bp[:, 1:] + bp[:, :-1])], axis=1)
    return _FeasiblePoints(cs, xb.violation_at_c(m, cs, r[:, None], P2[:, None]), np.arctan2(y, x))


def _branches_with_error(
    m: ExactModel, t1: Array, rows: _Rows, fk_errors: bool, t3_ref: Array | None
) -> _Candidates:
    """4-link candidates at ``t1 (N, S)``: theta (N, 4 S, 4) and error measures (N, 4 S), mm.

    The error is the branch's violation measure (u outside its range, miss of
    complex roots; 0 for an interior exact solution), or with ``fk_errors`` the
    true tip error of the forward chain (used to recheck the rare targets whose
    chosen configuration misses the tolerance).  ``t3_ref (N,)``: DH theta3 used
    where theta3 is free (u = 0).
    """
    N = rows.x.size
    x, y, z = rows.x[:, None], rows.y[:, None], rows.z[:, None]
    th, viol = xb.branches4(m, t1, x, y, z, None if t3_ref is None else t3_ref[:, None])
    th, viol = th.reshape(N, -1, 4), viol.reshape(N, -1)
    if fk_errors:
        viol = _fk_error(m, th, rows)
    return _Candidates(th, viol)


def _fk_error(m: ExactModel, th: Array, rows: _Rows) -> Array:
    """|fk(th) - target| (mm) for candidates ``th (N, K, 4)`` of the targets of ``rows``."""
    tip = xb.fk_theta(m, th)
    return np.sqrt(
        (tip[..., 0] - rows.x[:, None]) ** 2
        + (tip[..., 1] - rows.y[:, None]) ** 2
        + (tip[..., 2] - rows.z[:, None]) ** 2
    )


def _extended_theta1(m: ExactModel, rows: _Rows, samples: int, nearest_only: bool, thr: float) -> Array:
    """theta1 candidates (N, S), DH, rad: the end points of the feasible set and ``samples`` more.

    Both signs of arccos of every breakpoint and mid-segment point of the feasible set
    in c (eq. 7), and ``samples`` evenly spaced theta1 from the reference's; with
    binding joint limits, also the theta1 values where a branch meets a limit and the
    midpoints between all of them (eq. 10, :mod:`snakeik.ik.exact.limits`).
    ``nearest_only``: instead of all breakpoints, only the feasible theta1 nearest to
    the reference's (the projection onto the feasible set, which lies at a breakpoint).
    """
    pts = _feasible_points(m, rows.x, rows.y, rows.z)
    phi, viol_c = pts.phi, pts.viol
    psi = np.arccos(np.clip(pts.c, -1.0, 1.0))
    if nearest_only:
        psi_ref = wrap_angle(rows.t1_ref - phi)
        gap = np.abs(psi - np.abs(psi_ref)[:, None])
        # exact points first (a point merely within thr only when there is no exact one)
        exact = viol_c <= min(EXACT_CANDIDATE_MM, thr)
        gap = np.where(exact, gap, np.where(viol_c <= thr, gap + 10.0, np.inf))
        best = psi[np.arange(rows.x.size), np.argmin(gap, axis=1)]
        cols = [(phi + np.where(psi_ref < 0, -best, best))[:, None]]
    else:
        cols = [rows.t1_ref[:, None], phi[:, None] + psi, phi[:, None] - psi]
    if samples > 0:
        cols.append(rows.t1_ref[:, None] + (TWO_PI / (samples + 1)) * np.arange(1, samples + 1))
    t1 = np.concatenate(cols, axis=1)
    if m.binding:
        t3 = rows.t1_ref * 0.0 if rows.t3_ref is None else rows.t3_ref
        t1 = xl.limited_theta1(m, rows.x, rows.y, rows.z, t1, t3, thr)
    return t1


def _candidates_at_reference(m: ExactModel, rows: _Rows, fk_errors: bool) -> _Candidates:
    """Stage 1: the branches at theta1 of the reference (4 links)."""
    return _branches_with_error(m, rows.t1_ref[:, None], rows, fk_errors, rows.t3_ref)


def _candidates(
    m: ExactModel, rows: _Rows, samples: int, fk_errors: bool, nearest_only: bool, thr: float
) -> _Candidates:
    """DH candidates (N, K, n) and their error measures (N, K), mm (see :func:`_branches_with_error`).

    2 links: theta1 = phi, phi + pi and the reference's.  4 links: the branches at
    :func:`_extended_theta1`.
    """
    if m.n == 2:
        phi = np.arctan2(rows.y, rows.x)
        t1 = np.stack([phi, phi + math.pi, rows.t1_ref], axis=-1)
        th, d = xb.branches2(m, t1, rows.x[:, None], rows.y[:, None], rows.z[:, None])
        return _Candidates(th.reshape(rows.x.size, -1, 2), d.reshape(rows.x.size, -1))
    t1 = _extended_theta1(m, rows, samples, nearest_only, thr)
    return _branches_with_error(m, t1, rows, fk_errors, rows.t3_ref)


def _select(m: ExactModel, robot: Robot, cand: _Candidates, ref: Array, opts: Options) -> _Selection:
    """Best candidate per row by the criterion.

    Candidates within ``EXACT_CANDIDATE_MM`` come first; the others within
    ``tol_mm`` only when no exact one exists (e.g. theta1 of the reference for a
    target a hair off the base axis).  Outside the joint limits: not valid.
    """
    th, err = cand.theta, cand.err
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
    return _Selection(j, valid[r, j], _to_joint(m, th[r, j]), kin)


@dataclass(frozen=True)
class _Stage1:
    """Criterion "closest", 4 links: the choice at theta1 of the reference plus one step."""

    theta: Array  # (N, 4) DH angles of the choice
    err: Array  # (N,) its error measure, mm
    ok: BoolArray  # (N,) it is valid
    past_end: BoolArray  # (N,) a branch not exact at theta1_ref is nearer: it ends just past it
    fast_turn: BoolArray  # (N,) the branch moves fast along theta1 (|q'|^2 > GAIN_MAX), choice not at ref
    step_rejected: BoolArray  # (N,) the step lands where its branch does not reach (a fold within a step)


def _stage1_closest(m: ExactModel, robot: Robot, rows: _Rows, opts: Options, fk_errors: bool) -> _Stage1:
    """Criterion "closest", 4 links: theta1 of the reference plus one Gauss-Newton step along theta1.

    For the best exact branch j at theta1_ref, ``d = wrap(q - reference)`` and the
    derivative ``q'`` of branch j along theta1 (implicit differentiation of the
    closed form) give the step ``delta = -(d . q') / |q'|^2`` (eq. 9); branch j is
    evaluated again at ``theta1_ref + delta`` (``|delta| <= REFINE_MAX_RAD``).  The
    five candidates are ranked together, so the step never makes the answer
    worse; it is a fixed amount of work, not a loop.  Where the one step is not to
    be trusted (:attr:`_Stage1.past_end`, :attr:`_Stage1.fast_turn`), the caller
    refines (:func:`_refine_near_end`).
    """
    N = rows.x.size
    r = np.arange(N)
    shift = np.asarray(m.offset) + rows.ref
    exact_mm = min(EXACT_CANDIDATE_MM, opts.tol_mm)
    c0 = _candidates_at_reference(m, rows, fk_errors)
    d_branches = _sq_dist(c0.theta, shift[:, None, :])  # (N, 4) squared joint distances
    d_exact = np.where(c0.err <= exact_mm, d_branches, np.inf)
    j_exact = np.argmin(d_exact, axis=1)  # the best exact branch, whose step is taken
    delta, gain = xo.gn_step(m, rows.t1_ref, rows.x, rows.y, rows.z, j_exact, shift)
    delta = np.clip(delta, -REFINE_MAX_RAD, REFINE_MAX_RAD)
    # no exact branch at theta1_ref: no step (the caller projects onto the feasible set)
    delta = np.where(np.isfinite(d_exact[r, j_exact]), delta, 0.0)
    th1, e1 = xo.branch4_one(m, rows.t1_ref + delta, rows.x, rows.y, rows.z, j_exact, t3_ref=rows.t3_ref)
    if fk_errors:
        e1 = _fk_error(m, th1[:, None], rows)[:, 0]
    cand = _Candidates(
        np.concatenate([c0.theta, th1[:, None]], axis=1), np.concatenate([c0.err, e1[:, None]], axis=1)
    )
    d_all = np.concatenate([d_branches, _sq_dist(th1[:, None], shift[:, None, :])], axis=1)  # (N, 5)
    near = np.min(np.where(c0.err > exact_mm, d_branches, np.inf), axis=1)  # nearest non-exact branch
    if not m.full_turn:
        sel = _select(m, robot, cand, rows.ref, opts)
        chosen, ok = sel.j, sel.ok
    else:
        cost = np.where(cand.err <= exact_mm, d_all, d_all + 1e24)  # exact candidates first (as _select)
        cost = np.where(cand.err <= opts.tol_mm, cost, np.inf)
        chosen = np.argmin(cost, axis=1)
        ok = np.isfinite(cost[r, chosen])
    d_chosen = d_all[r, chosen]
    fast_turn = (gain > GAIN_MAX) & (d_chosen > REFINE_MIN_SQ)
    step_rejected = (delta != 0.0) & ~(e1 <= opts.tol_mm)
    return _Stage1(cand.theta[r, chosen], cand.err[r, chosen], ok, near < d_chosen, fast_turn, step_rejected)


#: theta1 offsets (rad) tried on both sides of the choice when one step is not trusted (next to an
#: end point the branches move like a square root of the offset), then up to FOLD_STEPS Gauss-Newton
#: steps (the same tuple as the single-target path's, so both shapes rank the same candidates).
_FOLD_OFFSETS = np.array(FOLD_OFFSETS)


def _fold_refine(
    m: ExactModel, robot: Robot, rows: _Rows, th_best: Array, err_best: Array, opts: Options, fk_errors: bool
) -> Array:
    """Improve a "closest" choice where one Gauss-Newton step is not trusted (fixed work).

    Either the branch that the reference follows ends at a fold of the family
    (s4 = 0) just past theta1 of the reference -- its nearest member is near that
    end point -- or the branch turns fast along theta1 (u ~ 0).  The branches at
    ``_FOLD_OFFSETS`` from the chosen theta1 are candidates, then ``FOLD_STEPS``
    Gauss-Newton steps (eq. 9) along the best one; all are ranked together
    (the compiled core's fold refinement, ``kFoldOffsets`` in ``cpp/src/exact_short.cpp``, is the
    same for one target).
    Returns DH angles (N, 4).
    """
    r = np.arange(rows.x.size)
    shift = np.asarray(m.offset) + rows.ref
    cand = _branches_with_error(m, th_best[:, 0:1] + _FOLD_OFFSETS, rows, fk_errors, rows.t3_ref)
    cand = cand.prepend(th_best, err_best)
    j = _select(m, robot, cand, rows.ref, opts).j
    cur_th, cur_err = cand.theta[r, j], cand.err[r, j]
    bj = np.maximum(j - 1, 0) % 4  # branch of the choice (column 0, the given choice: no step)
    for _ in range(FOLD_STEPS):
        step = xo.gn_step(m, cur_th[:, 0], rows.x, rows.y, rows.z, bj, shift)[0]
        delta = np.clip(step, -REFINE_MAX_RAD, REFINE_MAX_RAD)
        thn, en = xo.branch4_one(m, cur_th[:, 0] + delta, rows.x, rows.y, rows.z, bj, t3_ref=rows.t3_ref)
        if fk_errors:
            en = _fk_error(m, thn[:, None], rows)[:, 0]
        en = np.where(j > 0, en, np.inf)
        pair = _Candidates(np.stack([cur_th, thn], axis=1), np.stack([cur_err, en], axis=1))
        jj = _select(m, robot, pair, rows.ref, opts).j
        cur_th, cur_err = pair.theta[r, jj], pair.err[r, jj]
    return cur_th


def _sq_dist(theta: Array, shift: Array) -> Array:
    """Squared wrapped distance ``sum wrap(theta - shift)^2`` over the last axis (in place, few passes).

    The formula of :func:`snakeik.model.angles.wrap_angle` with ``rint`` instead of
    ``floor`` (the same squares; fewer passes over the (N, K, n) candidates).
    """
    d = np.subtract(theta, shift)
    k = np.multiply(d, 1.0 / TWO_PI)
    np.rint(k, out=k)
    k *= TWO_PI
    d -= k
    d *= d
    return d.sum(axis=-1)


def _aimed(m: ExactModel, x: Array, y: Array, z: Array) -> Array:
    """Joint angles (N, n) of the straight pose (theta_k = 0 for k >= 3) aimed at far targets."""
    r = np.hypot(x, y)
    th = np.zeros((x.size, m.n))
    th[:, 0] = np.arctan2(y, x)
    th[:, 1] = np.arctan2(m.eps[0] * z, r)
    return _to_joint(m, th)


# ----------------------------------------------------------------------------- the steps of the batch core
def solve_batch(m: ExactModel, targets: Array, opts: Options, robot: Robot) -> Solution:
    """Joint solutions (N, n) and whether an exact candidate was found (N,).

    Parameters
    ----------
    m : ExactModel
        The chain.
    targets : ndarray, shape (N, 3)
        Targets, mm, base frame.
    opts : Options
        The options, ``reference`` of shape (N, n).
    robot : Robot
        The robot (for clearances and the limits search).

    Returns
    -------
    Solution
        ``q`` (N, n) rad and ``found`` (N,).

    Notes
    -----
    Targets beyond ``FAR_REACHES`` reaches (the squares in eqs. 4-8 would overflow)
    get the straight pose aimed at them; the others go through :func:`_solve_rows`.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        beyond = ~(np.abs(targets).max(axis=1) <= FAR_REACHES * max(m.scale, 1.0))
    if not beyond.any():
        return _solve_rows(m, robot, _Rows.of(m, targets, opts.reference), opts)
    q = np.empty((targets.shape[0], m.n))
    found = np.zeros(targets.shape[0], dtype=bool)
    q[beyond] = _aimed(m, targets[beyond, 0], targets[beyond, 1], targets[beyond, 2])
    if m.binding:
        q[beyond] = np.clip(q[beyond], m.limits[:, 0], m.limits[:, 1])
    inside = np.flatnonzero(~beyond)
    if inside.size:
        sol = _solve_rows(m, robot, _Rows.of(m, targets[inside], opts.reference[inside]), opts)
        q[inside], found[inside] = sol.q, sol.found
    return Solution(q, found)


def _solve_rows(m: ExactModel, robot: Robot, rows: _Rows, opts: Options) -> Solution:
    """The candidate search; then the nearest reachable point for unreachable rows (boundary tori
    for 4 links, closed form for 2; with binding limits the nearest point found inside them), and
    a recheck by true tip errors (:func:`_recheck`)."""
    search = _search(m, robot, rows, opts, fk_errors=False)
    q = search.q  # filled in place: the search's arrays are this call's own
    unreached = np.flatnonzero(search.unreached)
    if unreached.size:
        q[unreached] = _nearest_reachable(m, rows.take(unreached))
    if m.binding:
        # no solution inside the limits: the nearest point found inside them (grid + projected LM)
        outside = np.flatnonzero(~search.found)
        if outside.size:
            q[outside] = _nearest_inside_limits(m, robot, rows.take(outside), q[outside])
    if not m.full_turn:
        q = np.clip(q, m.limits[:, 0], m.limits[:, 1])
    return _recheck(m, robot, rows, opts, Solution(q, search.found), search.unreached)


def _solve_reachable(m: ExactModel, robot: Robot, rows: _Rows, opts: Options, fk_errors: bool) -> Solution:
    """:func:`_solve_rows` without the nearest-point search: rows found unreachable are undefined."""
    search = _search(m, robot, rows, opts, fk_errors)
    q = search.q if m.full_turn else np.clip(search.q, m.limits[:, 0], m.limits[:, 1])
    if fk_errors:
        return Solution(q, search.found)
    return _recheck(m, robot, rows, opts, Solution(q, search.found), search.unreached)


def _recheck(
    m: ExactModel, robot: Robot, rows: _Rows, opts: Options, sol: Solution, unreached: BoolArray
) -> Solution:
    """Rows whose configuration misses ``tol_mm`` by the forward chain, solved again with true tip
    errors for every candidate: a safety net for rounding near singular configurations (4 links).

    Unreachable rows keep their nearest point unless the recheck finds them reachable
    (with binding limits: only a recheck that finds them is taken).
    """
    if m.n != 4:
        return sol
    tip = xb.fk_theta(m, sol.q + np.asarray(m.offset))
    missed = np.flatnonzero(np.linalg.norm(tip - rows.targets, axis=-1) > opts.tol_mm)
    if not missed.size:
        return sol
    sub = rows.take(missed)
    again = _solve_reachable(m, robot, sub, replace(opts, reference=sub.ref), fk_errors=True)
    take = again.found if m.binding else again.found | ~unreached[missed]
    q, found = sol.q.copy(), sol.found.copy()
    q[missed[take]], found[missed[take]] = again.q[take], again.found[take]
    return Solution(q, found)


def _nearest_reachable(m: ExactModel, rows: _Rows) -> Array:
    """Joint angles (N, n) of the nearest reachable point (eq. 8 for 4 links, closed form for 2)."""
    if m.n == 4:
        th, _ = xo.nearest4_closed(m, rows.x, rows.y, rows.z, rows.t1_ref)
        return _to_joint(m, th)
    th, d = xo.nearest2(m, rows.x, rows.y, rows.z, rows.t1_ref)
    q = _to_joint(m, th)
    cost = d + 1e-9 * criterion_cost("closest", q, rows.ref[:, None, :], m.limits)
    return q[np.arange(rows.x.size), np.argmin(cost, axis=1)]


def _nearest_inside_limits(m: ExactModel, robot: Robot, rows: _Rows, q: Array) -> Array:
    """The nearest point found inside the joint limits, from ``q (N, n)`` (and for 2 links the
    closed-form nearest points) as starts (:func:`snakeik.ik.exact.limits.nearest_in_limits`)."""
    starts = q[:, None, :]
    if m.n == 2:
        th, _ = xo.nearest2(m, rows.x, rows.y, rows.z, rows.t1_ref)
        starts = np.concatenate([starts, _to_joint(m, th)], axis=1)
    return xl.nearest_in_limits(m, robot, rows.targets, starts).q


@dataclass(frozen=True)
class _Stage1Pick:
    """Stage 1 of criterion "closest" (4 links), before the extended candidates."""

    theta: Array  # (N, 4) DH angles of the stage-1 choice (a candidate of every later ranking)
    err: Array  # (N,) its error measure, mm (inf: none)
    found: BoolArray  # (N,) it is a valid exact candidate
    q: Array  # (N, 4) the answer where found (other rows undefined)
    todo: IntArray  # rows that still go through the extended candidates


def _search(m: ExactModel, robot: Robot, rows: _Rows, opts: Options, fk_errors: bool) -> _Search:
    """Stage 1 ("closest", 4 links: :func:`_stage1`), then the extended candidates of the rows
    stage 1 leaves (:func:`_extended_search`)."""
    pick = _stage1(m, robot, rows, opts, fk_errors) if opts.criterion == "closest" and m.n == 4 else None
    return _extended_search(m, robot, rows, opts, fk_errors, pick)


def _stage1(m: ExactModel, robot: Robot, rows: _Rows, opts: Options, fk_errors: bool) -> _Stage1Pick:
    """Criterion "closest", 4 links: the choice that the extended candidates must beat.

    With ``samples > 0`` (and no binding limits): the answer without samples, so that
    samples never make "closest" farther.  Otherwise :func:`_stage1_closest`, and where
    its one step is not to be trusted, :func:`_refine_near_end`.
    """
    exact_mm = min(EXACT_CANDIDATE_MM, opts.tol_mm)
    all_rows = np.arange(rows.x.size)
    if opts.samples > 0 and not m.binding:
        if m.full_turn:  # criterion "closest" without samples: the compiled core's answer
            q0, _, _, status = native.solve_closest(robot, rows.targets, rows.ref, opts.tol_mm, opts.tracking)
            plain = Solution(q0, status == Status.REACHED)
        else:
            plain = _solve_reachable(m, robot, rows, replace(opts, samples=0), fk_errors)
        theta = np.where(plain.found[:, None], plain.q, 0.0) + np.asarray(m.offset)
        err = np.where(plain.found, _fk_error(m, theta[:, None], rows)[:, 0], np.inf)
        return _Stage1Pick(theta, err, plain.found & (err <= exact_mm), plain.q, all_rows)
    s1 = _stage1_closest(m, robot, rows, opts, fk_errors)
    found = s1.ok & (s1.err <= exact_mm)
    q = np.empty((rows.x.size, 4))
    q[found] = _to_joint(m, s1.theta[found])
    refine = np.flatnonzero(found & (s1.past_end | s1.fast_turn))
    if refine.size and opts.samples == 0 and not m.binding:
        q[refine] = _to_joint(m, _refine_near_end(m, robot, rows.take(refine), s1, refine, opts, fk_errors))
    todo = all_rows if opts.samples > 0 else np.flatnonzero(~found)
    return _Stage1Pick(s1.theta, s1.err, found, q, todo)


def _refine_near_end(
    m: ExactModel, robot: Robot, rows: _Rows, s1: _Stage1, idx: IntArray, opts: Options, fk_errors: bool
) -> Array:
    """DH angles (len(idx), 4) where the one step of stage 1 is not to be trusted (rows ``idx`` of
    ``s1``): every exact end point of the feasible set where a branch ends just past theta1 of the
    reference (a fold next to the reference), then a local search (:func:`_fold_refine`)."""
    ends = _candidates(m, rows, 0, fk_errors, nearest_only=False, thr=opts.tol_mm)
    ends = _Candidates(ends.theta, np.where(s1.past_end[idx, None], ends.err, np.inf))
    cand = ends.prepend(s1.theta[idx], s1.err[idx])
    j = _select(m, robot, cand, rows.ref, opts).j
    r = np.arange(idx.size)
    return _fold_refine(m, robot, rows, cand.theta[r, j], cand.err[r, j], opts, fk_errors)


def _extended_search(
    m: ExactModel, robot: Robot, rows: _Rows, opts: Options, fk_errors: bool, pick: _Stage1Pick | None
) -> _Search:
    """Every extended candidate (:func:`_candidates`) of the rows stage 1 leaves, in chunks, ranked
    with the stage-1 choice; with samples, two zooms around the best (:func:`_zoom`)."""
    N = rows.x.size
    # filled in place (stage 1's arrays are this call's own, and it is done with them)
    q = np.empty((N, m.n)) if pick is None else pick.q
    found = np.zeros(N, dtype=bool) if pick is None else pick.found.copy()
    kin_any = np.zeros(N, dtype=bool)
    todo = np.arange(N) if pick is None else pick.todo
    samples = opts.samples if not m.binding else max(opts.samples, DEFAULT_SAMPLES)
    chunk = _CHUNK if not m.binding else _CHUNK // 8
    chunk = max(
        1, chunk * DEFAULT_SAMPLES // max(samples, DEFAULT_SAMPLES)
    )  # bounded memory for many samples
    nearest_only = pick is not None and samples == 0 and not m.binding
    for start in range(0, todo.size, chunk):
        idx = todo[start : start + chunk]
        sub = rows.take(idx)
        cand = _candidates(m, sub, samples, fk_errors, nearest_only, opts.tol_mm)
        if pick is not None:  # the stage-1 choice stays a candidate
            cand = cand.prepend(pick.theta[idx], pick.err[idx])
        first = _select(m, robot, cand, sub.ref, opts)
        sel = (
            _zoom(m, robot, sub, cand, first, samples, opts, fk_errors) if samples > 0 and m.n == 4 else first
        )
        q[idx], found[idx] = sel.q, sel.ok
        kin = first.kin
        # reachable kinematically but not within the limits: least violation as a start of the search
        lim_only = ~sel.ok & kin.any(axis=1)
        if lim_only.any():
            qk = _to_joint(m, cand.theta)
            lv = np.where(kin, limit_violation(qk, m.limits), np.inf)
            q[idx[lim_only]] = qk[np.arange(idx.size), np.argmin(lv, axis=1)][lim_only]
        kin_any[idx] = kin.any(axis=1)
    return _Search(q, found, ~found & ~kin_any)


def _zoom(
    m: ExactModel,
    robot: Robot,
    rows: _Rows,
    cand: _Candidates,
    sel: _Selection,
    samples: int,
    opts: Options,
    fk_errors: bool,
) -> _Selection:
    """Two 4x finer theta1 grids, each one sample spacing either side of the best so far."""
    r = np.arange(rows.x.size)
    th, err, j = cand.theta, cand.err, sel.j
    for level in range(_ZOOM_LEVELS):
        t1z = th[r, j, 0][:, None] + (TWO_PI / (samples + 1)) * _ZOOM / 4**level
        zoom = _branches_with_error(m, t1z, rows, fk_errors, rows.t3_ref).prepend(th[r, j], err[r, j])
        sel = _select(m, robot, zoom, rows.ref, opts)
        th, err, j = zoom.theta, zoom.err, sel.j
    return sel
