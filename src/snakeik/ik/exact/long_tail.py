"""The 4-link tail of the long-module solver: exact branches at chosen theta1, nearest the reference.

For a target ``w`` in the frame of the outer joints the tail is the paper's 4-link module,
solved in closed form by the 4-link solver's branch formulas (:func:`snakeik.ik.exact.batch.branches4`,
eqs. 2-5 of ``docs/exact_solver.md``) at a fixed set of theta1 candidates: the reference's
theta1 and six offsets around it (the branch nearest the reference along a path), the end
points and segment midpoints of the exact feasible theta1 set (eq. 7: every reachable target
has an exact candidate there), and ``samples`` evenly spaced values.  Of the up to four
branches at each, the exact ones (tip error <= 1e-9 mm, inside the tail's limits) are ranked
by the wrapped joint distance to the reference.  Fixed work per target, vectorized.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.exact.batch import branches4, c_breakpoints, fk_theta, violation_at_c
from snakeik.ik.exact.model import ExactModel
from snakeik.ik.redundancy import fit_into_limits
from snakeik.model.angles import TWO_PI, wrap_angle
from snakeik.model.tolerances import EXACT_CANDIDATE_MM

__all__ = ["NEAR_OFFSETS_RAD", "tail_far", "tail_reachable", "tail_select"]

Array = NDArray[np.float64]

#: theta1 offsets (rad) tried around the reference's theta1.
NEAR_OFFSETS_RAD = (-0.05, 0.05)
#: Feasible-set points (nearest the reference's theta1) tried by the last stage before all of them.
FAR_CANDIDATES = 4


def tail_select(tm: ExactModel, local: Array, ref: Array, samples: int = 0) -> tuple[Array, Array]:
    """Tail joint angles ``(R, 4)`` nearest ``ref (R, 4)`` reaching ``local (R, 3)``, and tip errors (R,).

    Three stages with the same ranking, each for the rows the previous one left without an
    exact candidate: the reference's theta1; :data:`NEAR_OFFSETS_RAD` around it; those and
    both signs of ``arccos`` of the end points and segment midpoints of the feasible set
    (eq. 7) and ``samples`` evenly spaced values.  A row with no exact candidate at all gets the
    candidate with the smallest violation (its error above 1e-9 mm tells the caller); the
    tail's joint limits are respected.
    """
    off = np.asarray(tm.offset)
    t1r = ref[:, :1] + off[0]
    q, err = _select(tm, local, ref, off, t1r)  # the reference's theta1 alone
    near = np.flatnonzero(~(err <= EXACT_CANDIDATE_MM))
    if near.size:  # then the offsets around it
        q[near], err[near] = _select(
            tm, local[near], ref[near], off, t1r[near] + np.asarray(NEAR_OFFSETS_RAD)
        )
    far = near[~(err[near] <= EXACT_CANDIDATE_MM)]
    if far.size:
        q[far], err[far] = tail_far(tm, local[far], ref[far], samples)
    return q, err


def tail_far(tm: ExactModel, local: Array, ref: Array, samples: int = 0) -> tuple[Array, Array]:
    """The last stage of :func:`tail_select` alone (near candidates, feasible-set points, samples).

    Of the theta1 values ``phi +- arccos(c)`` at the 15 end points and midpoints ``c`` of the
    feasible set (eq. 7), the :data:`FAR_CANDIDATES` feasible ones nearest the reference's
    theta1 are tried with the near candidates (and ``samples``); a row still without an exact
    branch then tries all 30.
    """
    off = np.asarray(tm.offset)
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    r = np.hypot(x, y)
    P2 = x * x + y * y + z * z
    bp = c_breakpoints(tm, r, P2)
    cs = np.concatenate([bp, 0.5 * (bp[:, 1:] + bp[:, :-1])], axis=1)  # (F, 15)
    feas = np.nan_to_num(violation_at_c(tm, cs, r[:, None], P2[:, None]), nan=np.inf) <= EXACT_CANDIDATE_MM
    phi = np.arctan2(y, x)[:, None]
    ac = np.arccos(np.clip(cs, -1.0, 1.0))
    t1f = ref[:, :1] + off[0]
    pts = np.concatenate([phi + ac, phi - ac], axis=1)  # (F, 30)
    gap = np.abs(wrap_angle(pts - t1f))
    gap = np.where(np.concatenate([feas, feas], axis=1), gap, np.inf)
    order = np.argsort(gap, axis=1, kind="stable")[:, :FAR_CANDIDATES]
    near = [t1f + np.asarray((0.0, *NEAR_OFFSETS_RAD))]
    if samples:
        near.append(t1f + TWO_PI * np.arange(1, samples + 1) / (samples + 1))
    q, err = _select(
        tm, local, ref, off, np.concatenate([*near, np.take_along_axis(pts, order, axis=1)], axis=1)
    )
    redo = np.flatnonzero(~(err <= EXACT_CANDIDATE_MM))
    if redo.size:  # rounding at a tangent end point: every feasible-set point
        q[redo], err[redo] = _select(
            tm, local[redo], ref[redo], off, np.concatenate([near[0][redo], pts[redo]], axis=1)
        )
    return q, err


def _select(tm: ExactModel, local: Array, ref: Array, off: Array, t1: Array) -> tuple[Array, Array]:
    """The best branch over the theta1 candidates ``t1 (R, S)`` (DH), ranked by :func:`_rank`."""
    R = local.shape[0]
    x, y, z = local[:, 0:1], local[:, 1:2], local[:, 2:3]
    th, viol = branches4(tm, t1, x, y, z, (ref[:, 2] + off[2])[:, None])
    th = th.reshape(R, -1, 4)  # (R, 4 S, 4) DH angles
    viol = np.nan_to_num(viol.reshape(R, -1), nan=np.inf)
    q, err = _rank(tm, th, viol, ref, off, local, use_fk=False)
    redo = np.flatnonzero(~(err <= EXACT_CANDIDATE_MM) & (viol.min(axis=1) <= EXACT_CANDIDATE_MM))
    if redo.size:  # rounding near a fold or u = 0: rank those rows by true tip errors
        q[redo], err[redo] = _rank(tm, th[redo], viol[redo], ref[redo], off, local[redo], use_fk=True)
    return q, err


def _rank(
    tm: ExactModel, th: Array, viol: Array, ref: Array, off: Array, local: Array, use_fk: bool
) -> tuple[Array, Array]:
    """The candidate nearest ``ref`` among the exact ones (violation, or with ``use_fk`` tip error)."""
    R = th.shape[0]
    rows = np.arange(R)
    q = th - off
    if not tm.full_turn:  # full turn: only the chosen candidate is wrapped (below)
        q = fit_into_limits(q, tm.limits)
    if use_fk:
        with np.errstate(invalid="ignore"):
            tip = fk_theta(tm, th)
            viol = np.sqrt(np.sum((tip - local[:, None, :]) ** 2, axis=-1))
        viol = np.where(np.isfinite(viol), viol, np.inf)
    if tm.binding:
        outside = ((q < tm.limits[:, 0] - 1e-12) | (q > tm.limits[:, 1] + 1e-12)).any(axis=-1)
        viol = np.where(outside, np.inf, viol)
    d = q - ref[:, None, :]
    d = d - TWO_PI * np.round(d / TWO_PI)  # wrapped difference (its square is all the cost needs)
    cost = np.einsum("rsj,rsj->rs", d, d)
    key = np.where(viol <= EXACT_CANDIDATE_MM, cost, 1e6 + viol)
    best = np.argmin(key, axis=1)
    qb = q[rows, best]
    if tm.full_turn:
        qb = wrap_angle(qb)
    tip = fk_theta(tm, th[rows, best])
    err = np.sqrt(np.sum((tip - local) ** 2, axis=-1))
    valid = np.isfinite(err) & np.isfinite(key[rows, best])  # inf: every candidate outside the limits
    return qb, np.where(valid, err, np.inf)


def tail_reachable(tm: ExactModel, local: Array) -> NDArray[np.bool_]:
    """Exact test of eq. 7: some theta1 reaches ``local (R, 3)`` (ignoring joint limits)."""
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    r = np.hypot(x, y)
    P2 = x * x + y * y + z * z
    bp = c_breakpoints(tm, r, P2)
    cs = np.concatenate([bp, 0.5 * (bp[:, 1:] + bp[:, :-1])], axis=1)
    viol = violation_at_c(tm, cs, r[:, None], P2[:, None])
    return np.asarray((np.nan_to_num(viol, nan=np.inf) <= EXACT_CANDIDATE_MM).any(axis=1), dtype=bool)
