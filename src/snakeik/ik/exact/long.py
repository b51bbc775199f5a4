"""Exact, complete position IK for lead modules of 2n >= 6 links (``solve_long``).

The chain is split into its outer ``2n - 4`` joints and a 4-link tail.  The outer
joints are chosen by the redundancy criterion; the tail is then solved exactly, in
closed form, on the 4-link solver's branch formulas (:mod:`snakeik.ik.exact.long_tail`) in
the frame the outer joints produce (two starts: the outer joints of one minimum-norm Newton
step from the criterion's centre, and the centre's own).  Where both leave the target
outside the tail's workspace, the *planar anchor* (:func:`~snakeik.ik.exact.long_chain.anchor_theta`),
an exact closed-form solution that exists for every target of the workspace, bounds the
search: outer joints on the segment from the criterion's choice to the anchor's are
tried, the anchor itself last.  So every reachable target is found, and a target is
reported unreachable only outside the workspace ``hypot(r - a1, z) <= sum(a[1:])``,
whose distance is exact.  A few projected Gauss-Newton steps along the self-motion then
improve the criterion, each landing exactly on the solution set again (the tail
re-solved in closed form).  Derivation: ``docs/long_modules.md``.

References
----------
Omisore et al. (2017), Table 1 (2n links per module, twists +-pi/2), Eq. 14 (DH),
and its conclusion (n-link modules); ``docs/exact_solver.md`` (the 4-link tail).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.exact import native
from snakeik.ik.exact.long_chain import anchor_theta, chain, jacobian_from_chain, outer_frame, workspace_gap
from snakeik.ik.exact.long_model import LongModel, long_model, long_unsupported_reason
from snakeik.ik.exact.long_tail import tail_reachable, tail_select
from snakeik.ik.exact.model import exact_model
from snakeik.ik.redundancy import fit_into_limits, min_clearance
from snakeik.ik.result import IKResult, Status, safe_norm
from snakeik.model.angles import wrap_angle
from snakeik.model.bounds import MAX_THETA1_SAMPLES, MAX_THREADS
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_CANDIDATE_MM, EXACT_TOL_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_per_target_joints, as_points, check_choice, check_int, check_positive
from snakeik.safety.meshes import MeshObstacle
from snakeik.safety.obstacles import Obstacles, Spheres

__all__ = ["LONG_CRITERIA", "LongOptions", "long_unsupported_reason", "parse_options", "solve_long"]

Array = NDArray[np.float64]

#: Redundancy criteria of :func:`solve_long`: the 4-link solver's three plus ``"bending"``
#: (least total bending, ``sum theta_i^2``: the snake as straight as the target allows).
LONG_CRITERIA = ("closest", "limits", "clearance", "bending")
#: Points on the segment from the criterion's outer joints to the anchor's tried when the
#: former miss (t = 1/T .. 1, the anchor's own outer joints last).
SEGMENT_POINTS = 8
#: Largest joint change (rad, max norm) of one refinement step.
MAX_STEP_RAD = 0.5
#: A refinement step below this (rad, max norm) ends the row's refinement: converged.
CONVERGED_RAD = 1e-10
#: Minimum-norm Newton steps of the first start (:func:`_pull`): two land next to the solution
#: set, on the branch of the tail the reference's family continues on.
PULL_STEPS = 2
#: Newton polish steps on the actual robot (typed twists, rounding).
POLISH_STEPS = 4
#: Default refinement steps per criterion.
DEFAULT_STEPS = {"closest": 3, "limits": 6, "clearance": 0, "bending": 6}
#: Outer-joint samples scored by ``"clearance"`` (besides the reference and the anchor).
CLEARANCE_SAMPLES = 24
#: Seeded outer-joint samples inside binding limits for targets the segment and anchor miss.
LIMITED_SAMPLES = 32
_TOL_FLOOR_ULPS = 32
_CLEARANCE_TIE_WEIGHT = 1e-6
_MAX_ROWS = 65536


@dataclass(frozen=True)
class LongOptions:
    """The options of :func:`solve_long`, validated once (:func:`parse_options`)."""

    criterion: str
    reference: Array  # (N, n) rad
    centre: Array  # (N, n) rad: the quadratic criterion's centre
    weight: Array  # (n,) its weights
    steps: int
    samples: int | None
    centers: Array
    radii: Array
    link_radius: float
    has_obstacles: bool
    tol_mm: float
    meshes: tuple[MeshObstacle, ...] = ()  # compared by their fields' lower bounds, reported exactly
    mesh_frame: Array | None = None  # the base frame's pose in the meshes' frame (None: the same)


def parse_options(
    m: LongModel,
    N: int,
    criterion: object = "closest",
    reference: ArrayLike | None = None,
    steps: object = None,
    samples: object = None,
    obstacles: object = None,
    link_radius: object = LINK_RADIUS_MM,
    tol_mm: object = EXACT_TOL_MM,
) -> LongOptions:
    """The options of :func:`solve_long` for ``N`` targets, validated (one-line errors naming each).

    Parameters
    ----------
    m : LongModel
        The chain's constants (:func:`snakeik.ik.exact.long_model.long_model`).
    N : int
        Number of targets (a per-target reference must have N rows).
    criterion, reference, steps, samples, obstacles, link_radius, tol_mm
        As for :func:`solve_long`.

    Returns
    -------
    LongOptions
        ``reference`` and ``centre`` (N, n) rad (wrapped), ``tol_mm`` lifted to the float64 floor
        where left at its default.
    """
    if not isinstance(criterion, str):
        raise TypeError(
            f"criterion must be a str, one of {list(LONG_CRITERIA)}, got {type(criterion).__name__}"
        )
    check_choice(criterion, LONG_CRITERIA, "criterion")
    floor = _TOL_FLOOR_ULPS * 2.0**-52 * max(m.scale, 1.0)
    if tol_mm is EXACT_TOL_MM:
        tol = max(EXACT_TOL_MM, floor)
    else:
        tol = check_positive(tol_mm, "tol_mm")  # type: ignore[arg-type]
        if tol < floor:
            raise ValueError(f"tol_mm must be >= {floor:.3g} mm for this robot (float64 floor), got {tol!r}")
    if reference is None:
        ref = np.zeros((N, m.n))
    else:
        ref = as_per_target_joints(reference, m.n, N, "reference")
        if ref.shape[0] == 1:
            ref = np.broadcast_to(ref, (N, m.n))
        ref = wrap_angle(ref) if m.full_turn else fit_into_limits(ref, m.limits)
    if steps is None:
        steps = DEFAULT_STEPS[criterion]
    nsteps = check_int(steps, "steps", minimum=0, maximum=1000)
    if samples is not None:
        samples = check_int(samples, "samples", minimum=0, maximum=MAX_THETA1_SAMPLES)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)  # type: ignore[arg-type]
    if obstacles is None:
        if criterion == "clearance":
            raise ValueError(
                "criterion 'clearance' needs obstacles (snakeik.Spheres or (centers (m, 3), radii (m,)))"
            )
        centers, radii, has = np.empty((0, 3)), np.empty(0), False
        meshes: tuple[MeshObstacle, ...] = ()
        frame = None
    else:
        obs = Obstacles.coerce(obstacles, "obstacles")
        centers, radii, has = obs.spheres.centers, obs.spheres.radii, True
        meshes, frame = obs.meshes, obs.mesh_frame
    lim = m.limits
    half = np.maximum(0.5 * (lim[:, 1] - lim[:, 0]), 1e-6)
    if criterion == "limits":
        centre = np.broadcast_to(wrap_angle(lim.mean(axis=1)), (N, m.n))
        weight = 1.0 / half**2
    elif criterion == "bending":
        centre = np.broadcast_to(wrap_angle(-m.offset), (N, m.n))  # DH angle 0: straight
        weight = np.ones(m.n)
    else:
        centre, weight = ref, np.ones(m.n)
    return LongOptions(
        criterion, ref, centre, weight, nsteps, samples, centers, radii, rho, has, tol, meshes, frame
    )


def _to_joint(m: LongModel, q: Array) -> Array:
    """Joint angles wrapped into [-pi, pi) (full turn) or moved into the limits."""
    return wrap_angle(q) if m.full_turn else fit_into_limits(q, m.limits)


def _cost(m: LongModel, opts: LongOptions, q: Array, rows: NDArray[np.intp]) -> Array:
    """The criterion's cost of configurations ``q (R, n)`` for target rows ``rows``."""
    d = wrap_angle(q - opts.centre[rows])
    quad = np.einsum("ij,j,ij->i", d, opts.weight, d)
    if opts.criterion == "clearance":
        clr = min_clearance(
            m.origin, q, opts.centers, opts.radii, opts.link_radius, opts.meshes, opts.mesh_frame, bound=True
        )
        dr = wrap_angle(q - opts.reference[rows])
        return -clr + _CLEARANCE_TIE_WEIGHT * np.sqrt(np.einsum("ij,ij->i", dr, dr))
    if opts.criterion == "limits":
        dr = wrap_angle(q - opts.reference[rows])
        return quad + 1e-9 * np.sqrt(np.einsum("ij,ij->i", dr, dr))
    return quad


def _tip(m: LongModel, q: Array, actual: bool = True) -> Array:
    pts, _ = chain(m, q + m.offset, m.alpha_actual if actual else None)
    return pts[:, -1]


def _err(tip: Array, p: Array) -> Array:
    """``|tip - p|`` per row, mm, finite for any finite input (:func:`snakeik.ik.result.safe_norm`)."""
    return safe_norm(tip - p)


def _solve_tail(
    m: LongModel,
    q_outer: Array,
    p: Array,
    tail_ref: Array,
    criterion: str,
    opts: LongOptions,
) -> tuple[Array, Array]:
    """Full configurations ``(R, n)`` with the given outer joints and the exact tail, and their tip errors."""
    local = _tail_local(m, q_outer, p)  # R^T (p - o): the target in frame k
    qt, err = tail_select(exact_model(m.tail), local, np.asarray(tail_ref, dtype=float), opts.samples or 0)
    return np.concatenate([q_outer, qt], axis=1), err


def _tail_local(m: LongModel, q_outer: Array, p: Array) -> Array:
    """The targets ``p (R, 3)`` in the frame of the outer joints ``q_outer (R, k)`` (mm)."""
    R, o = outer_frame(m, q_outer + m.offset[: m.k])
    return np.einsum("nji,nj->ni", R, p - o)


def _tail_feasible(m: LongModel, local: Array) -> NDArray[np.bool_]:
    """Exact test: the 4-link tail reaches ``local (..., 3)`` (eq. 7 of ``docs/exact_solver.md``).

    The feasible set in ``c = cos(theta1 - phi)`` is a union of segments between the roots
    of three quadratics; a target is reachable iff one of those end points or segment
    midpoints has zero violation.
    """
    tm = exact_model(m.tail)
    shp = local.shape[:-1]
    x, y, z = (local[..., i].reshape(-1) for i in range(3))
    r = np.hypot(x, y)
    a = m.tail.a
    # the tail's own planar family (theta1 = phi or phi + pi, theta3 = 0) reaches every point
    # at distance [|a2 + a3 - a4|, a2 + a3 + a4] from joint 2's circle: sufficient;
    # the distance from that circle at most a2 + a3 + a4: necessary (docs/long_modules.md)
    lo, hi = abs(a[1] + a[2] - a[3]), a[1] + a[2] + a[3]
    d_near = np.hypot(r - a[0], z)
    d_far = np.hypot(r + a[0], z)
    slack = 1e-9 * max(m.scale, 1.0)
    sure = ((d_near >= lo + slack) & (d_near <= hi - slack)) | ((d_far >= lo + slack) & (d_far <= hi - slack))
    maybe = ~sure & (d_near <= hi + slack)
    out = sure
    idx = np.flatnonzero(maybe)
    if idx.size:
        out[idx] = tail_reachable(tm, np.stack([x[idx], y[idx], z[idx]], axis=-1))
    return out.reshape(shp)


def _outer_start(m: LongModel, opts: LongOptions) -> Array:
    return np.array(opts.centre[:, : m.k], dtype=float)


def _clip_outer(m: LongModel, q_outer: Array) -> Array:
    if m.full_turn:
        return wrap_angle(q_outer)
    lim = m.limits[: m.k]
    return np.clip(fit_into_limits(q_outer, lim), lim[:, 0], lim[:, 1])


def _refine(m: LongModel, opts: LongOptions, p: Array, q: Array, cost: Array, ok: NDArray[np.bool_]) -> Array:
    """Projected Gauss-Newton steps on the quadratic criterion along the self-motion (in place on a copy).

    Each step ``dq = -(I - W^-1 J^T (J W^-1 J^T)^-1 J) (q - c)`` (first-order on the solution
    set), then the tail re-solved exactly at the moved outer joints, accepted only where the
    cost drops; a rejected row halves its step.
    """
    q = q.copy()
    scale = np.ones(q.shape[0])
    winv = 1.0 / opts.weight
    rows_all = np.arange(q.shape[0])
    for _ in range(opts.steps):
        act = np.flatnonzero(ok & (scale > 1e-3))
        if act.size == 0:
            break
        qa = q[act]
        pts, axes = chain(m, qa + m.offset)
        J = jacobian_from_chain(pts, axes)  # (R, 3, n)
        d = wrap_angle(qa - opts.centre[act])
        JW = J * winv  # J W^-1
        M = np.einsum("rin,rjn->rij", JW, J)
        M = M + (1e-12 * np.trace(M, axis1=1, axis2=2) + 1e-300)[:, None, None] * np.eye(3)
        y = np.linalg.solve(M, np.einsum("rin,rn->ri", J, d)[..., None])[..., 0]
        dq = -(d - winv * np.einsum("rin,ri->rn", J, y))
        big = np.abs(dq).max(axis=1)
        live = big > CONVERGED_RAD  # a converged row stops (the same test as the single path)
        scale[act[~live]] = 0.0
        act, qa, dq, big = act[live], qa[live], dq[live], big[live]
        if act.size == 0:
            break
        f = scale[act] * np.minimum(1.0, MAX_STEP_RAD / np.maximum(big, 1e-300))
        dq = dq * f[:, None]
        new_outer = _clip_outer(m, qa[:, : m.k] + dq[:, : m.k])
        fe = _tail_feasible(m, _tail_local(m, new_outer, p[act]))
        win = np.zeros(act.size, dtype=bool)
        if fe.any():
            sub = act[fe]
            qn, err = _solve_tail(m, new_outer[fe], p[sub], qa[fe, m.k :] + dq[fe, m.k :], "closest", opts)
            cn = _cost(m, opts, qn, rows_all[sub])
            w = (err <= EXACT_CANDIDATE_MM) & (cn < cost[sub])
            q[sub[w]], cost[sub[w]] = qn[w], cn[w]
            win[np.flatnonzero(fe)[w]] = True
        scale[act[~win]] *= 0.5
    return q


def _pull(
    m: LongModel, opts: LongOptions, p: Array, q: Array, err: Array, ok: NDArray[np.bool_], cost: Array
) -> None:
    """The first start: :data:`PULL_STEPS` minimum-norm Newton steps from the criterion's centre.

    ``dq = J^T (J J^T)^-1 (p - fk(q))`` (each limited to :data:`MAX_STEP_RAD`) spreads the motion
    over the whole chain; its outer joints, with the tail re-solved exactly near ``c + dq``,
    are the first start (in place, where the tail solution is exact).  Along a path (the
    reference = the previous solution) this spreads the motion and keeps the tail inside its
    workspace.
    """
    qp = np.array(opts.centre, dtype=float)
    for _ in range(PULL_STEPS):
        pts, axes = chain(m, qp + m.offset)
        J = jacobian_from_chain(pts, axes)
        e = p - pts[:, -1]
        M = np.einsum("rin,rjn->rij", J, J)
        M = M + (1e-12 * np.trace(M, axis1=1, axis2=2) + 1e-300)[:, None, None] * np.eye(3)
        with np.errstate(all="ignore"):
            dq = np.einsum("rin,ri->rn", J, np.linalg.solve(M, e[..., None])[..., 0])
        dq = np.where(np.isfinite(dq), dq, 0.0)
        big = np.abs(dq).max(axis=1)
        qp = qp + dq * np.minimum(1.0, MAX_STEP_RAD / np.maximum(big, 1e-300))[:, None]
    out = _clip_outer(m, qp[:, : m.k])
    fe = np.flatnonzero(_tail_feasible(m, _tail_local(m, out, p)))
    if fe.size == 0:
        return
    qc, ec = _solve_tail(m, out[fe], p[fe], qp[fe, m.k :], opts.criterion, opts)
    okc = ec <= EXACT_CANDIDATE_MM
    idx = fe[okc]
    q[idx], err[idx], ok[idx] = qc[okc], ec[okc], True


def _take(opts: LongOptions, idx: NDArray[np.intp] | slice) -> LongOptions:
    """``opts`` for the target rows ``idx``."""
    return replace(opts, reference=opts.reference[idx], centre=opts.centre[idx])


def _anchor_rows(m: LongModel, p: Array, opts: LongOptions) -> Array:
    """The planar anchor (R, n) for targets ``p (R, 3)``: theta1 = phi, or the reference's on the axis."""
    r = np.hypot(p[:, 0], p[:, 1])
    t1 = np.where(
        r > 1e-9 * max(m.scale, 1.0), np.arctan2(p[:, 1], p[:, 0]), opts.reference[:, 0] + m.offset[0]
    )
    return _to_joint(m, anchor_theta(m, p, t1) - m.offset)


def _solve_rows(m: LongModel, p: Array, opts: LongOptions) -> Array:
    """Configurations ``(N, n)`` for targets ``p (N, 3)`` in the base frame.

    A target outside the workspace (closed form) gets the anchor, the straight pose aimed at
    it, which is the nearest workspace point for full-turn joints; with binding limits the
    search also runs on its proxy on the boundary and the nearer of the two to the target is
    kept.  The others go through :func:`_solve_inside`.
    """
    gap = workspace_gap(m, p)
    outside = gap > opts.tol_mm
    if not outside.any():
        return _solve_inside(m, p, opts)
    q = np.empty((p.shape[0], m.n))
    inner = np.flatnonzero(~outside)
    if inner.size:
        q[inner] = _solve_inside(m, p[inner], _take(opts, inner))
    far = np.flatnonzero(outside)
    po = p[far]
    anc = _anchor_rows(m, po, _take(opts, far))
    if m.full_turn:
        q[far] = anc
        return q
    # binding limits: solve for the boundary point on the target's ray from joint 2's circle
    t1 = np.arctan2(po[:, 1], po[:, 0])
    c = np.stack([m.a1 * np.cos(t1), m.a1 * np.sin(t1), np.zeros(far.size)], axis=-1)
    u = (po - c) / np.maximum(safe_norm(po - c), 1e-300)[:, None]
    proxy = c + (m.reach1 - 1e-9 * max(m.scale, 1.0)) * u
    qs = _solve_inside(m, proxy, _take(opts, far))
    es = _err(_tip(m, qs), po)
    ea = np.where(_inside(m, anc), _err(_tip(m, anc), po), np.inf)
    q[far] = np.where((ea < es)[:, None], anc, qs)
    return q


def _solve_inside(m: LongModel, p: Array, opts: LongOptions) -> Array:
    """Configurations ``(N, n)`` for targets ``p (N, 3)`` inside (or on) the workspace."""
    N = p.shape[0]
    rows = np.arange(N)
    q_out0 = _clip_outer(m, _outer_start(m, opts))
    tail_ref = np.array(opts.centre[:, m.k :], dtype=float)
    q = np.concatenate([q_out0, tail_ref], axis=1)
    err = np.full(N, np.inf)
    ok = np.zeros(N, dtype=bool)
    cost = np.full(N, np.inf)
    _pull(m, opts, p, q, err, ok, cost)  # first start: the Newton step from the centre
    rest = np.flatnonzero(~ok)  # second start: the centre's own outer joints
    if rest.size:
        feas = rest[_tail_feasible(m, _tail_local(m, q_out0[rest], p[rest]))]
        if feas.size:
            qc, ec = _solve_tail(m, q_out0[feas], p[feas], tail_ref[feas], opts.criterion, opts)
            hit = ec <= EXACT_CANDIDATE_MM
            q[feas[hit]], err[feas[hit]], ok[feas[hit]] = qc[hit], ec[hit], True
    cost = _cost(m, opts, q, rows)
    miss = np.flatnonzero(~ok)
    if miss.size:
        # the planar anchor: exact wherever the workspace test passes (full-turn joints)
        anchor = _anchor_rows(m, p[miss], _take(opts, miss))
        start = q_out0[miss]
        delta = wrap_angle(anchor[:, : m.k] - start)
        act = np.arange(miss.size)  # positions in miss still without an exact candidate
        for j in range(1, SEGMENT_POINTS):
            if act.size == 0:
                break
            out = _clip_outer(m, start[act] + (j / SEGMENT_POINTS) * delta[act])
            rows_j = miss[act]
            fe = _tail_feasible(m, _tail_local(m, out, p[rows_j]))
            if fe.any():
                # the first exact point of the segment: nearest the criterion's choice
                qc, ec = _solve_tail(m, out[fe], p[rows_j[fe]], tail_ref[rows_j[fe]], opts.criterion, opts)
                okc = ec <= EXACT_CANDIDATE_MM
                good = rows_j[fe][okc]
                q[good], err[good], ok[good] = qc[okc], ec[okc], True
            act = act[~ok[rows_j]]
        left = ~ok[miss]  # t = 1: the anchor itself, exact by construction inside the workspace
        if left.any():
            rows_j = miss[left]
            anc = anchor[left]
            ea = _err(_tip(m, anc, actual=False), p[rows_j])
            better = (ea < err[rows_j]) & _inside(m, anc)  # never a configuration outside the limits
            q[rows_j[better]], err[rows_j[better]] = anc[better], ea[better]
            ok[rows_j] = err[rows_j] <= EXACT_CANDIDATE_MM
        if not m.full_turn and not ok[miss].all():
            _limited_search(m, opts, p, q, err, ok, miss[~ok[miss]], tail_ref)
        cost[miss] = _cost(m, opts, q[miss], miss)
    if opts.criterion == "clearance":
        q, cost = _clearance_search(m, opts, p, q, cost, ok)
    if opts.steps:
        q = _refine(m, opts, p, q, cost, ok)
    return _to_joint(m, q)


def _inside(m: LongModel, q: Array) -> NDArray[np.bool_]:
    """Rows of ``q (R, n)`` inside the joint limits (to 1e-12 rad)."""
    bad = (q < m.limits[:, 0] - 1e-12) | (q > m.limits[:, 1] + 1e-12)
    return np.asarray(~bad.any(axis=1), dtype=bool)


def _limited_search(
    m: LongModel,
    opts: LongOptions,
    p: Array,
    q: Array,
    err: Array,
    ok: NDArray[np.bool_],
    rows: NDArray[np.intp],
    tail_ref: Array,
) -> None:
    """Binding limits: seeded outer joints inside the limits for ``rows`` still unsolved (in place).

    The anchor may leave the limits, so completeness is not guaranteed here; the tail's
    nearest point (inside its limits) is kept for a row that stays unreached.
    """
    lim = m.limits[: m.k]
    rng = np.random.default_rng(12345)
    for j in range(LIMITED_SAMPLES + 1):
        act = rows[~ok[rows]]
        if act.size == 0:
            return
        if j == 0:
            out = _clip_outer(m, np.array(opts.centre[act, : m.k]))
        else:
            u = rng.random((1, m.k))
            out = np.broadcast_to(lim[:, 0] + u * (lim[:, 1] - lim[:, 0]), (act.size, m.k)).copy()
        fe = _tail_feasible(m, _tail_local(m, out, p[act]))
        sub = act if j == 0 else act[fe]
        if sub.size == 0:
            continue
        qc, ec = _solve_tail(m, out if j == 0 else out[fe], p[sub], tail_ref[sub], "closest", opts)
        better = (ec < err[sub]) & _inside(m, qc)
        q[sub[better]], err[sub[better]] = qc[better], ec[better]
        ok[sub] = err[sub] <= EXACT_CANDIDATE_MM


def _clearance_search(
    m: LongModel, opts: LongOptions, p: Array, q: Array, cost: Array, ok: NDArray[np.bool_]
) -> tuple[Array, Array]:
    """Score ``CLEARANCE_SAMPLES`` seeded perturbations of the outer joints (near-optimal, sampled)."""
    rng = np.random.default_rng(0)
    q, cost = q.copy(), cost.copy()
    rows = np.arange(q.shape[0])
    for j in range(CLEARANCE_SAMPLES):
        amp = 0.25 if j < CLEARANCE_SAMPLES // 2 else 0.75
        dirs = rng.normal(size=(1, m.k)) * amp
        cand_out = _clip_outer(m, q[:, : m.k] + dirs)
        qc, ec = _solve_tail(m, cand_out, p, q[:, m.k :], "closest", opts)
        okc = ec <= EXACT_CANDIDATE_MM
        cc = _cost(m, opts, qc, rows)
        win = okc & (cc < cost)
        q[win], cost[win] = qc[win], cc[win]
    return q, cost


def _polish(m: LongModel, p: Array, q: Array) -> Array:
    """Newton steps ``q += J^+ (p - fk(q))`` on the actual robot where the tip misses by > 1e-9 mm."""
    q = q.copy()
    for _ in range(POLISH_STEPS):
        pts, axes = chain(m, q + m.offset, m.alpha_actual)
        e = p - pts[:, -1]
        bad = np.flatnonzero(np.einsum("ij,ij->i", e, e) > EXACT_CANDIDATE_MM**2)
        if bad.size == 0:
            break
        J = jacobian_from_chain(pts[bad], axes[bad])
        JJ = np.einsum("rin,rjn->rij", J, J)
        JJ = JJ + (1e-12 * np.trace(JJ, axis1=1, axis2=2) + 1e-300)[:, None, None] * np.eye(3)
        y = np.linalg.solve(JJ, e[bad][..., None])[..., 0]
        q[bad] = q[bad] + np.einsum("rin,ri->rn", J, y)
    return q


def solve_long(
    robot: Robot,
    targets: ArrayLike,
    *,
    criterion: str = "closest",
    reference: ArrayLike | None = None,
    steps: int | None = None,
    samples: int | None = None,
    obstacles: Spheres | tuple[ArrayLike, ArrayLike] | None = None,
    link_radius: float = LINK_RADIUS_MM,
    tol_mm: float = EXACT_TOL_MM,
    threads: int = 1,
) -> IKResult:
    """Exact position IK for a lead module of ``2n >= 6`` links (6, 8, 10, 12, ... links).

    Parameters
    ----------
    robot : Robot
        An even number ``>= 6`` of links of the paper's joint structure (``d = 0``, twists
        ``+-pi/2``, any lengths with foldable planar segments;
        :func:`long_unsupported_reason` says what fails otherwise); base pose and
        insertion are ignored here (:func:`snakeik.solve` maps them).
    targets : array_like, shape (N, 3)
        Tip targets, mm, robot base frame.
    criterion : {"closest", "limits", "clearance", "bending"}
        Redundancy resolution: nearest ``reference`` (wrapped joint distance); nearest the
        middle of each joint range (normalised); the largest minimum clearance to
        ``obstacles`` (sampled, near-optimal); least total bending ``sum theta_i^2``.
    reference : array_like, shape (n,) or (N, n), optional
        Reference configuration(s), rad (default zeros).
    steps : int, optional
        Projected Gauss-Newton steps along the self-motion that improve the criterion
        (default 3 for "closest", 6 for "limits" and "bending", 0 for "clearance"); each
        lands exactly on the solution set again, a converged row stops early.
    samples : int, optional
        Extra evenly spaced theta1 candidates of the 4-link tail where its reference's
        theta1 and the offsets around it reach no exact branch (default 0).
    obstacles : Spheres or (centers (m, 3), radii (m,)), optional
        Spheres, mm, base frame; needed by "clearance"; when given the result's
        ``extras["min_clearance_mm"]`` holds each solution's clearance.
    link_radius : float
        Capsule radius of every link for clearances, mm.
    tol_mm : float
        Tip error (mm) at or below which a target is reached (default 1e-6 mm).
    threads : int
        Threads the compiled core splits a batch over (1, the default: the calling thread; 0: one per
        hardware thread; at most ``snakeik.model.bounds.MAX_THREADS``); the answers do not depend on it.

    Returns
    -------
    IKResult
        ``method="exact"``; ``status`` REACHED or UNREACHABLE; ``error_mm = |fk(q) - target|``
        (every reached target to 1e-9 mm by design).  For a target outside the workspace
        ``q`` is the straight pose aimed at it and ``error_mm`` the exact distance to the
        workspace, ``hypot(r - a1, z) - sum(a[1:])``, for full-turn joints (with binding
        limits the nearest point found, an upper bound).  ``extras``: ``nearest_point``
        (N, 3) mm, ``workspace_gap_mm`` (N,) (the signed closed-form distance, negative
        inside), ``polished`` (N,) bool (Newton steps on the actual robot were taken: typed
        twists or rounding), ``min_clearance_mm`` with obstacles.

    References
    ----------
    ``docs/long_modules.md``; Omisore et al. (2017), Table 1 and the conclusion.
    """
    m = long_model(robot)
    p = as_points(targets, "targets").reshape(-1, 3)
    N = p.shape[0]
    opts = parse_options(m, N, criterion, reference, steps, samples, obstacles, link_radius, tol_mm)
    nthreads = check_int(threads, "threads", minimum=0, maximum=MAX_THREADS)
    if N and opts.criterion == "closest" and not opts.samples and native.long_model(robot).full_turn:
        return _native_result(m, robot, p, opts, nthreads)  # the compiled core: one target at a time
    if N == 0:
        q = np.empty((0, m.n))
    else:
        q = np.empty((N, m.n))
        for s in range(0, N, _MAX_ROWS):
            sl = slice(s, s + _MAX_ROWS)
            sub = LongOptions(
                opts.criterion,
                opts.reference[sl],
                opts.centre[sl],
                opts.weight,
                opts.steps,
                opts.samples,
                opts.centers,
                opts.radii,
                opts.link_radius,
                opts.has_obstacles,
                opts.tol_mm,
                opts.meshes,
                opts.mesh_frame,
            )
            q[sl] = _solve_rows(m, p[sl], sub)
    return _result(m, p, q, opts)


def _native_result(m: LongModel, robot: Robot, p: Array, opts: LongOptions, threads: int) -> IKResult:
    """Criterion "closest" on full-turn ranges from the compiled core (``cpp/src/exact_long.cpp``): the
    steps of :func:`_solve_rows` and :func:`_result` for one target at a time (obstacles do not change
    the answer of "closest": their clearances are computed here)."""
    q, tip, err, status, gap, polished = native.solve_long_closest(
        robot, p, opts.reference, opts.tol_mm, opts.steps, threads
    )
    extras: dict[str, np.ndarray] = {
        "nearest_point": tip.copy(),
        "workspace_gap_mm": gap,
        "polished": polished,
    }
    if opts.has_obstacles:
        extras["min_clearance_mm"] = min_clearance(
            m.origin, q, opts.centers, opts.radii, opts.link_radius, opts.meshes, opts.mesh_frame
        )
    return IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=status == Status.REACHED,
        status=status,
        iterations=np.ones(p.shape[0], dtype=np.int64),
        method="exact",
        tolerance_mm=opts.tol_mm,
        extras=extras,
    )


def _result(m: LongModel, p: Array, q: Array, opts: LongOptions) -> IKResult:
    N = p.shape[0]
    polished = np.zeros(N, dtype=bool)
    if N:
        tip = _tip(m, q)
        err = _err(tip, p)
        bad = np.flatnonzero((err > EXACT_CANDIDATE_MM) & (workspace_gap(m, p) <= opts.tol_mm))
        if bad.size:
            qb = _polish(m, p[bad], q[bad])
            tb = _tip(m, qb)
            eb = _err(tb, p[bad])
            keep = eb < err[bad]
            qb = _to_joint(m, qb)
            inside = ~((qb < m.limits[:, 0] - 1e-12) | (qb > m.limits[:, 1] + 1e-12)).any(axis=1)
            keep &= inside
            idx = bad[keep]
            q[idx], polished[idx] = qb[keep], True
            tip = _tip(m, q)
            err = _err(tip, p)
    else:
        tip = np.empty((0, 3))
        err = np.empty(0)
    success = err <= opts.tol_mm
    status = np.where(success, Status.REACHED, Status.UNREACHABLE).astype(np.int8)
    extras = {
        "nearest_point": tip.copy(),
        "workspace_gap_mm": workspace_gap(m, p) if N else np.empty(0),
        "polished": polished,
    }
    if opts.has_obstacles:
        extras["min_clearance_mm"] = min_clearance(
            m.origin, q, opts.centers, opts.radii, opts.link_radius, opts.meshes, opts.mesh_frame
        )
    return IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=success,
        status=status,
        iterations=np.ones(N, dtype=np.int64),
        method="exact",
        tolerance_mm=opts.tol_mm,
        extras=extras,
    )
