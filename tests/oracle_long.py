"""The numpy 2n-link exact solver (``snakeik.ik.exact.long`` before the compiled core's
``cpp/src/exact_long.cpp``): the chain geometry, the 4-link tail's candidates and the search of every
criterion, written on whole arrays (one row per target).  An independent second formulation of the same
algorithm for ``tests/test_exact_long.py``: the same starts, candidates, rankings and refinement; the
quasi-random samples of the limits search and the clearance search's perturbations are the core's
(``_r_sequence``, ``_SplitMix``), so both answer alike.

``solve(robot, targets, criterion=..., reference=..., ...)`` returns ``(q, tip, error_mm, status)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.exact.batch import branches4, c_breakpoints, fk_theta, violation_at_c
from snakeik.ik.exact.long_model import long_unsupported_reason
from snakeik.ik.exact.model import ExactModel, exact_model
from snakeik.ik.redundancy import fit_into_limits, min_clearance
from snakeik.ik.result import Status, safe_norm
from snakeik.model.angles import TWO_PI, wrap_angle
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_CANDIDATE_MM, EXACT_TOL_MM, LENGTH_EPS_MM, LINK_RADIUS_MM
from snakeik.safety.obstacles import Obstacles

Array = NDArray[np.float64]

SEGMENT_POINTS = 8
MAX_STEP_RAD = 0.5
CONVERGED_RAD = 1e-10
PULL_STEPS = 2
POLISH_STEPS = 4
DEFAULT_STEPS = {"closest": 3, "limits": 6, "clearance": 0, "bending": 6}
CLEARANCE_SAMPLES = 24
LIMITED_SAMPLES = 32
_CLEARANCE_TIE_WEIGHT = 1e-6
_FULL_TURN_SLACK_RAD = 1e-12


@dataclass(frozen=True)
class LongModel:
    """Constants of a supported 2n-link chain (lengths mm, angles rad), built by :func:`long_model`."""

    #: number of links (even, >= 6)
    n: int
    #: outer joints, ``n - 4``
    k: int
    #: link lengths (n,), mm
    a: NDArray[np.float64]
    #: nominal twists (n,), exactly +-pi/2, rad
    alpha: NDArray[np.float64]
    #: the robot's own twists (n,), rad (differ from ``alpha`` by at most TWIST_TOL_RAD)
    alpha_actual: NDArray[np.float64]
    #: the twists differ from +-pi/2 (answers are polished on the actual robot)
    typed: bool
    #: theta offsets (n,), rad
    offset: NDArray[np.float64]
    #: joint ranges (n, 2), rad
    limits: NDArray[np.float64]
    #: every range holds [-pi, pi]
    full_turn: bool
    #: the 4-link tail as a robot (nominal twists, its own offsets and limits)
    tail: Robot
    #: the robot itself at its origin (no base pose, no insertion): clearances in the base frame
    origin: Robot
    #: sin(alpha_1) = +-1
    e1: float
    #: a_1, mm
    a1: float
    #: reach beyond O_1, ``sum(a[1:])``, mm
    reach1: float
    #: planar segment lengths (n/2,), mm: a2 + a3, a4 + a5, ..., a_{n-2} + a_{n-1}, a_n
    seg: NDArray[np.float64]
    #: planar rotation sense of each segment's joint (joint 2m about +-z_1), +-1
    sense: NDArray[np.float64]
    #: segment -> group (0, 1, 2) of the planar anchor's contiguous 3-partition
    group: NDArray[np.intp]
    #: group lengths (3,), mm (a group may be empty: length 0)
    glen: tuple[float, float, float]
    #: sum of |a|, mm
    scale: float


def _segments(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Planar segment lengths: ``a2 + a3, a4 + a5, ..., a_{n-2} + a_{n-1}, a_n`` (mm)."""
    n = a.size
    seg = [a[2 * m - 1] + a[2 * m] for m in range(1, n // 2)]
    seg.append(a[n - 1])
    return np.array(seg, dtype=float)


def _partition(seg: NDArray[np.float64]) -> NDArray[np.intp]:
    """A contiguous 3-partition of the segments with every group at most half the total.

    The longest prefix with sum <= S/2, then the next segment alone, then the rest:
    each is <= S/2 (the prefix by construction, the single segment by foldability, the rest
    because prefix + next > S/2).  ``docs/long_modules.md``, "The planar anchor".
    """
    half = 0.5 * float(seg.sum())
    group = np.zeros(seg.size, dtype=np.intp)
    acc, i = 0.0, 0
    while i < seg.size and acc + seg[i] <= half * (1.0 + 1e-12):
        acc += seg[i]
        i += 1
    if i < seg.size:
        group[i] = 1
        group[i + 1 :] = 2
    return group


def long_model(robot: Robot) -> LongModel:
    """The numpy solver's constants of ``robot`` (``snakeik.ik.exact.long_model`` before the core)."""
    reason = long_unsupported_reason(robot)
    if reason is not None:
        raise ValueError(reason)
    n = robot.n
    a = np.array(robot.a, dtype=float)
    alpha_actual = np.array(robot.alpha, dtype=float)
    alpha = alpha_actual.copy()
    alpha[: n - 1] = np.where(np.sin(alpha_actual[: n - 1]) > 0, math.pi / 2, -math.pi / 2)
    typed = bool(np.any(alpha[: n - 1] != alpha_actual[: n - 1]))
    e = np.where(np.sin(alpha) > 0, 1.0, -1.0)
    seg = _segments(a)
    # joint 2m turns segment m about z_{2m-1} = sense_m z_1 (docs/long_modules.md):
    # with theta_{2m+1} = 0, z_{2m+1} = -e_{2m} e_{2m+1} z_{2m-1}
    sense = np.ones(n // 2)
    for m in range(1, n // 2):
        sense[m] = sense[m - 1] * (-e[2 * m - 1] * e[2 * m])
    group = _partition(seg)
    glen = tuple(float(seg[group == g].sum()) for g in range(3))
    lim = np.array(robot.limits, dtype=float)
    full = bool(
        np.all((lim[:, 0] <= -math.pi + _FULL_TURN_SLACK_RAD) & (lim[:, 1] >= math.pi - _FULL_TURN_SLACK_RAD))
    )
    tail = Robot(
        a=a[n - 4 :],
        alpha=alpha[n - 4 :],
        theta_offset=np.asarray(robot.theta_offset)[n - 4 :],
        limits=lim[n - 4 :],
        name=f"{robot.name}:tail",
    )
    model = LongModel(
        n=n,
        k=n - 4,
        a=a,
        alpha=alpha,
        alpha_actual=alpha_actual,
        typed=typed,
        offset=np.array(robot.theta_offset, dtype=float),
        limits=lim,
        full_turn=full,
        tail=tail,
        origin=Robot(a=a, alpha=alpha_actual, theta_offset=robot.theta_offset, limits=lim, name=robot.name),
        e1=float(e[0]),
        a1=float(a[0]),
        reach1=float(a[1:].sum()),
        seg=seg,
        sense=sense,
        group=group,
        glen=(glen[0], glen[1], glen[2]),
        scale=float(np.abs(a).sum()),
    )
    return model


@dataclass(frozen=True)
class LongOptions:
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
    meshes: tuple = ()
    mesh_frame: Array | None = None


def options(
    m,
    N,
    criterion="closest",
    reference=None,
    steps=None,
    samples=None,
    obstacles=None,
    link_radius=LINK_RADIUS_MM,
    tol_mm=EXACT_TOL_MM,
):
    """The old parse_options (no validation: the tests pass valid options)."""
    tol = max(tol_mm, 32 * 2.0**-52 * max(m.scale, 1.0))
    if reference is None:
        ref = np.zeros((N, m.n))
    else:
        ref = np.broadcast_to(np.asarray(reference, dtype=float).reshape(-1, m.n), (N, m.n))
        ref = wrap_angle(ref) if m.full_turn else fit_into_limits(ref, m.limits)
    nsteps = DEFAULT_STEPS[criterion] if steps is None else int(steps)
    if obstacles is None:
        centers, radii, has, meshes, frame = np.empty((0, 3)), np.empty(0), False, (), None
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
        centre = np.broadcast_to(wrap_angle(-m.offset), (N, m.n))
        weight = np.ones(m.n)
    else:
        centre, weight = ref, np.ones(m.n)
    return LongOptions(
        criterion,
        ref,
        centre,
        weight,
        nsteps,
        samples,
        centers,
        radii,
        float(link_radius),
        has,
        tol,
        meshes,
        frame,
    )


def solve(robot, targets, **kw):
    """The numpy solve of ``targets (N, 3)``: ``(q, tip, error_mm, status)``."""
    m = long_model(robot)
    p = np.asarray(targets, dtype=float).reshape(-1, 3)
    opts = options(m, p.shape[0], **kw)
    return _result(m, p, _solve_rows(m, p, opts), opts)


def _step(
    X: Array, Y: Array, Z: Array, o: Array, theta: Array, a: float, alpha: float
) -> tuple[Array, Array, Array, Array]:
    """One link: the new frame's axes (x, y, z) and origin from the previous ones (columns (N, 3))."""
    c = np.cos(theta)[:, None]
    s = np.sin(theta)[:, None]
    ca, sa = math.cos(alpha), math.sin(alpha)
    x = c * X + s * Y
    yp = c * Y - s * X
    y = ca * yp + sa * Z
    z = ca * Z - sa * yp
    return x, y, z, o + a * x


def outer_frame(m: LongModel, theta_outer: Array, alpha: Array | None = None) -> tuple[Array, Array]:
    """Frame ``k = n - 4`` reached by the outer DH angles ``(N, k)``: rotation (N, 3, 3) and origin (N, 3)."""
    N = theta_outer.shape[0]
    al = m.alpha if alpha is None else alpha
    X = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (N, 3))
    Y = np.broadcast_to(np.array([0.0, 1.0, 0.0]), (N, 3))
    Z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (N, 3))
    o = np.zeros((N, 3))
    for i in range(theta_outer.shape[1]):
        X, Y, Z, o = _step(X, Y, Z, o, theta_outer[:, i], float(m.a[i]), float(al[i]))
    return np.stack([X, Y, Z], axis=-1), o


def chain(m: LongModel, theta: Array, alpha: Array | None = None) -> tuple[Array, Array]:
    """Joint origins ``(N, n + 1, 3)`` and joint axes ``z_0 .. z_{n-1}`` ``(N, n, 3)`` (mm, unit)."""
    N = theta.shape[0]
    al = m.alpha if alpha is None else alpha
    X = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (N, 3))
    Y = np.broadcast_to(np.array([0.0, 1.0, 0.0]), (N, 3))
    Z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (N, 3))
    o = np.zeros((N, 3))
    pts = np.empty((N, m.n + 1, 3))
    axes = np.empty((N, m.n, 3))
    pts[:, 0] = o
    for i in range(m.n):
        axes[:, i] = Z
        X, Y, Z, o = _step(X, Y, Z, o, theta[:, i], float(m.a[i]), float(al[i]))
        pts[:, i + 1] = o
    return pts, axes


def jacobian_from_chain(pts: Array, axes: Array) -> Array:
    """Position Jacobian ``(N, 3, n)``: column i is ``z_{i} x (tip - o_{i})`` (mm/rad)."""
    tip = pts[:, -1:, :]
    return np.swapaxes(np.cross(axes, tip - pts[:, :-1, :]), -1, -2)


def workspace_gap(m: LongModel, p: Array) -> Array:
    """Signed distance (mm) of targets ``(N, 3)`` to the workspace: ``hypot(r - a1, z) - sum(a[1:])``.

    Positive outside: for full-turn joints this *is* the distance from the target to the
    workspace (the set of points within ``sum(a[1:])`` of joint 2's circle; ``docs/long_modules.md``).
    """
    r = np.hypot(p[:, 0], p[:, 1])
    return np.hypot(r - m.a1, p[:, 2]) - m.reach1


def anchor_theta(m: LongModel, p: Array, theta1: Array) -> Array:
    """DH angles ``(N, n)`` of the planar anchor at ``theta1`` (N,) (``docs/long_modules.md``).

    Odd joints beyond the first are straight (DH angle 0), so the chain lies in the plane
    normal to ``z_1``; its ``n/2`` segments, grouped into three straight groups, close a
    triangle on the target's in-plane coordinates.  With ``theta1 = atan2(y, x)`` the anchor
    reaches every target within ``sum(a[1:])`` of ``O_1`` exactly, and is the straight pose
    aimed at the target for one beyond (its tip is then the nearest workspace point).
    """
    N = p.shape[0]
    c1, s1 = np.cos(theta1), np.sin(theta1)
    rho = p[:, 0] * c1 + p[:, 1] * s1
    X = rho - m.a1  # eq. 2 of docs/exact_solver.md: the target in frame 1
    Y = m.e1 * p[:, 2]
    d = np.hypot(X, Y)
    g1, g2, g3 = m.glen
    dc = np.minimum(d, g1 + g2 + g3)
    lo = np.maximum(abs(g1 - g2), np.abs(dc - g3))
    hi = np.minimum(g1 + g2, dc + g3)
    w = np.where(lo <= hi, 0.5 * (lo + hi), hi)  # |G1 + G2|: mid of its feasible range
    ang_t = np.where(d > LENGTH_EPS_MM, np.arctan2(Y, X), 0.0)
    den = 2.0 * w * dc
    cb = np.where(den > LENGTH_EPS_MM**2, (w * w + dc * dc - g3 * g3) / np.where(den > 0, den, 1.0), 1.0)
    ang_w = ang_t + np.arccos(np.clip(cb, -1.0, 1.0))
    den = 2.0 * g1 * w
    cg = np.where(den > LENGTH_EPS_MM**2, (g1 * g1 + w * w - g2 * g2) / np.where(den > 0, den, 1.0), 1.0)
    ang_1 = ang_w - np.arccos(np.clip(cg, -1.0, 1.0))
    wx, wy = w * np.cos(ang_w), w * np.sin(ang_w)
    ang_2 = np.arctan2(wy - g1 * np.sin(ang_1), wx - g1 * np.cos(ang_1))
    ang_3 = np.arctan2(dc * np.sin(ang_t) - wy, dc * np.cos(ang_t) - wx)
    if g2 <= LENGTH_EPS_MM:
        ang_2 = ang_1
    if g3 <= LENGTH_EPS_MM:
        ang_3 = ang_2
    groups = np.stack([ang_1, ang_2, ang_3], axis=-1)  # (N, 3) direction of each group in frame 1
    psi = groups[:, m.group]  # (N, n/2) direction of each segment
    theta = np.zeros((N, m.n))
    theta[:, 0] = theta1
    prev = np.concatenate([np.zeros((N, 1)), psi[:, :-1]], axis=1)
    theta[:, 1::2] = m.sense * (psi - prev)  # joint 2m turns segment m about sense_m z_1
    return theta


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


def _r_sequence(k, j):
    """The core's quasi-random point j >= 1 in [0, 1)^k (exact_long.cpp: r_sequence, Roberts' R sequence)."""
    g = 2.0
    for _ in range(64):
        g = math.pow(1.0 + g, 1.0 / (k + 1))
    out = np.empty(k)
    a = 1.0
    for i in range(k):
        a /= g
        v = 0.5 + j * a
        out[i] = v - math.floor(v)
    return out


class _SplitMix:
    """The core's generator of the clearance search's perturbations (exact_long.cpp: SplitMix)."""

    MASK = (1 << 64) - 1

    def __init__(self, seed):
        self.s = seed

    def uniform(self):
        self.s = (self.s + 0x9E3779B97F4A7C15) & self.MASK
        z = self.s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & self.MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & self.MASK
        z ^= z >> 31
        return (z >> 11) * 2.0**-53

    def normal(self):
        u1 = 1.0 - self.uniform()
        u2 = self.uniform()
        return math.sqrt(-2.0 * math.log(u1)) * math.cos(TWO_PI * u2)


CLEARANCE_SEED = 0x5EED0CEA2A5CE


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
    for j in range(LIMITED_SAMPLES + 1):
        act = rows[~ok[rows]]
        if act.size == 0:
            return
        if j == 0:
            out = _clip_outer(m, np.array(opts.centre[act, : m.k]))
        else:
            u = _r_sequence(m.k, j)[None, :]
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
    rng = _SplitMix(CLEARANCE_SEED)
    q, cost = q.copy(), cost.copy()
    rows = np.arange(q.shape[0])
    for j in range(CLEARANCE_SAMPLES):
        amp = 0.25 if j < CLEARANCE_SAMPLES // 2 else 0.75
        dirs = np.array([[rng.normal() for _ in range(m.k)]]) * amp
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


def _result(m: LongModel, p: Array, q: Array, opts: LongOptions):
    N = p.shape[0]
    if not m.full_turn:  # never moved inside binding limits: clipped to them (as the core does)
        q = np.clip(q, m.limits[:, 0], m.limits[:, 1])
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
    return q, tip, err, status
