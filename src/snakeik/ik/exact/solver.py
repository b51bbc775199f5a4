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

import weakref
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.exact import batch as xb
from snakeik.ik.exact import native
from snakeik.ik.exact.core_call import CoreCall
from snakeik.ik.exact.family import SelfMotion, feasible_theta1_intervals, self_motion
from snakeik.ik.exact.model import (
    POLISH_STEPS,
    ExactModel,
    exact_model,
    is_long,
    supports_reason,
)
from snakeik.ik.exact.options import DEFAULT_SAMPLES, Options, parse_options, reduce_reference
from snakeik.ik.redundancy import CRITERIA, fit_into_limits, min_clearance
from snakeik.ik.result import (
    IKResult,
    Status,
    squeeze_one,
)
from snakeik.model.angles import TWO_PI, wrap_angle
from snakeik.model.bounds import MAX_THREADS
from snakeik.model.robot import Robot
from snakeik.model.tolerances import EXACT_CANDIDATE_MM, EXACT_TOL_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_points, check_int
from snakeik.safety.obstacles import Spheres

__all__ = [
    "DEFAULT_SAMPLES",
    "SelfMotion",
    "feasible_theta1_intervals",
    "parse_options",
    "reduce_reference",
    "self_motion",
    "solve_exact",
    "solve_exact_single",
]

Array = NDArray[np.float64]

#: Per robot, the core's call with the default options (None: the core does not answer them).
_DEFAULT_CALLS: weakref.WeakKeyDictionary[Robot, CoreCall | None] = weakref.WeakKeyDictionary()
_UNSET = object()


def solve_exact(
    robot: Robot,
    targets: ArrayLike,
    *,
    criterion: str = "closest",
    reference: ArrayLike | None = None,
    samples: int | None = None,
    obstacles: Spheres | tuple[ArrayLike, ArrayLike] | None = None,
    link_radius: float = LINK_RADIUS_MM,
    tol_mm: float = EXACT_TOL_MM,
    steps: int | None = None,
    threads: int = 1,
    bounded: bool = False,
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
        An angle beyond its joint's limits by more than pi is first reduced by whole
        turns (:func:`reduce_reference`: same angle, no precision lost to 1e12 rad).
    samples : int, optional
        Extra theta1 values per target scored by the criterion, evenly spaced
        from the reference's theta1 (default 0 for ``"closest"``, 64 otherwise;
        two 4x finer zooms follow around the best).  With ``samples > 0``, and
        whenever the reference's theta1 reaches no exact solution, the exact end
        points of the feasible theta1 set (eq. 7) are candidates too.  At most
        ``snakeik.model.bounds.MAX_THETA1_SAMPLES`` (else ``ValueError``).
    obstacles : Spheres or (centers (m, 3), radii (m,)), optional
        Spherical obstacles, mm (base frame here; :func:`snakeik.solve` maps
        world-frame obstacles).  Required for ``"clearance"``; when given, the
        result's ``extras["min_clearance_mm"]`` holds the chosen solution's clearance.
    link_radius : float
        Capsule radius of every link for clearances, mm.
    tol_mm : float
        Tip error (mm) at or below which a target counts as reached; at least the
        robot's float64 floor ``TOL_FLOOR_ULPS * 2**-52 * max(sum |a|, 1 mm)``
        (~9e-13 mm for "paper-4link"), else ``ValueError`` (the default is lifted to it).
    steps : int, optional
        Lead modules of 6 or more links only (``ValueError`` here).
    threads : int
        Threads the compiled core splits a batch over (1, the default: the calling thread; 0: one per
        hardware thread; at most ``snakeik.model.bounds.MAX_THREADS``).  Each target is solved alone, so
        the answers do not depend on it.
    bounded : bool
        A tracking loop's bounded work with joint ranges narrower than a full turn (criterion
        ``"closest"``, no samples; what :class:`snakeik.motion.Teleop` asks for): the first stage, then
        the theta1 candidates without the 64-sample floor (the feasible set's end points, the limit
        crossings and the midpoints between: a target with a solution inside the limits gets one), and
        where none is inside the limits projected Levenberg-Marquardt steps from the reference instead of
        the nearest-point grid.  The answer may be a farther member of the self-motion than the default
        search's, and an unreached target's point a local nearest one (``docs/motion_in_time.md``).  No
        effect on full-turn ranges.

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
    robot = robot.at_origin()  # targets, obstacles and answers are in the base frame
    if is_long(robot):
        return _solve_long(
            robot,
            targets,
            criterion=criterion,
            reference=reference,
            samples=samples,
            obstacles=obstacles,
            link_radius=link_radius,
            tol_mm=tol_mm,
            steps=steps,
            threads=threads,
            bounded=bounded,
        )
    _check_short_options(robot, criterion, steps)
    m = exact_model(robot)
    targets = as_points(targets, "targets").reshape(-1, 3)
    N = targets.shape[0]
    opts = parse_options(
        m,
        N,
        criterion=criterion,
        reference=reference,
        samples=samples,
        obstacles=obstacles,
        link_radius=link_radius,
        tol_mm=tol_mm,
        threads=threads,
        bounded=bounded,
    )
    if N == 0:
        q = np.empty((0, m.n))
    else:  # the compiled core: one target at a time, the batch a loop over it
        if native.handles(m, opts.criterion, opts.samples):  # "closest", full turns, no samples
            q, tip, err, status = native.solve_closest(
                robot, targets, opts.reference, opts.tol_mm, opts.tracking, opts.threads
            )
        else:  # the search: every criterion, samples, joint limits
            q, tip, err, status = native.solve_search(
                robot,
                targets,
                opts.reference,
                opts.criterion,
                opts.samples,
                opts.tol_mm,
                opts.tracking,
                opts.threads,
                opts.centers,
                opts.radii,
                opts.link_radius,
                opts.meshes,
                opts.mesh_frame,
                opts.bounded,
            )
        if m.nominal and not m.wide:
            return _native_result(robot, q, tip, err, status, opts)
    if opts.criterion == "closest" and m.wide and N:
        # ranges wider than a full turn: the representative nearest to the reference
        wide = (m.limits[:, 1] - m.limits[:, 0]) > TWO_PI + 1e-9
        q = np.where(wide, fit_into_limits(q, m.limits, reference=opts.reference), q)
    if not m.nominal and N:
        return _polished_result(m, robot, targets, q, opts)
    return _result(m, robot, targets, q, opts)


#: Defaults of the options of :func:`solve_exact` (an option left at its default is not passed on).
_LONG_DEFAULTS: dict[str, object] = {
    "criterion": "closest",
    "reference": None,
    "samples": None,
    "obstacles": None,
    "link_radius": LINK_RADIUS_MM,
    "tol_mm": EXACT_TOL_MM,
    "steps": None,
    "threads": 1,
    "bounded": False,
}

#: Criteria and options only the 2n-link solver (6 or more links) has.
_LONG_ONLY_CRITERIA = frozenset({"bending"})


def _check_short_options(robot: Robot, criterion: object, steps: object) -> None:
    """Refuse, for a 2- or 4-link robot, what only the 2n-link solver takes (named in the message)."""
    if isinstance(criterion, str) and criterion in _LONG_ONLY_CRITERIA:
        raise ValueError(
            f"criterion {criterion!r} is for lead modules of 6 or more links (snakeik.ik.exact.long); "
            f"robot {robot.name!r} has {robot.n} links: use one of {sorted(CRITERIA)}"
        )
    if steps is not None:
        raise ValueError(
            f"option 'steps' is for lead modules of 6 or more links (snakeik.ik.exact.long); "
            f"robot {robot.name!r} has {robot.n} links, whose closed form needs no steps"
        )


def _solve_long(robot: Robot, targets: ArrayLike, **options: object) -> IKResult:
    """``method="exact"`` for an even number >= 6 of links: ``snakeik.ik.exact.long.solve_long``.

    The module is imported here, on first use; without it (or for a robot it refuses) the
    ``ValueError`` of :func:`snakeik.ik.exact.model.supports_reason`.  Options left at their
    defaults are not passed on; a set option that ``solve_long`` does not take is a ``TypeError``.
    """
    reason = supports_reason(robot)
    if reason is not None:
        raise ValueError(reason)
    import inspect

    from snakeik.ik.exact import long  # type: ignore[attr-defined,unused-ignore]

    func = long.solve_long
    params = inspect.signature(func).parameters
    takes_all = any(v.kind is inspect.Parameter.VAR_KEYWORD for v in params.values())
    passed: dict[str, Any] = {}
    for key, val in options.items():
        if key == "threads" and not (takes_all or key in params):
            check_int(val, "threads", minimum=0, maximum=MAX_THREADS)  # a batch of one thread's work there
            continue
        if takes_all or key in params:
            if val is not _LONG_DEFAULTS[key]:
                passed[key] = val
        elif val is not _LONG_DEFAULTS[key]:
            raise TypeError(
                f"option {key!r} is not supported by the 2n-link exact solver (robot {robot.name!r})"
            )
    result: IKResult = func(robot, np.asarray(targets, dtype=float).reshape(-1, 3), **passed)
    return result


def _polish(m: ExactModel, robot: Robot, targets: Array, q: Array) -> tuple[Array, NDArray[np.int64]]:
    """Newton steps on the actual robot from the nominal closed-form ``q (N, n)``: :func:`_newton_steps`.

    With binding limits a row still off the target whose answer has a joint at (within 1e-6 rad of)
    a limit is polished again from a start 1e-3 rad inside that limit (at most a quarter of the
    range): the nominal answer sits on the limit (a limit crossing of eq. 10), and the actual robot's
    solution next to it may lie just outside, while its solutions a little along the self-motion lie
    inside.
    The nearer of the two answers to the target is kept.  Returns ``q`` and the steps kept per target.
    """
    q, steps, err = _newton_steps(m, robot, targets, q)
    if m.full_turn or q.shape[0] == 0:
        return q, steps
    lo, hi = m.limits[:, 0], m.limits[:, 1]
    low, high = q <= lo + 1e-6, q >= hi - 1e-6  # at (or next to) a limit
    rest = np.flatnonzero((err > EXACT_CANDIDATE_MM) & (low | high).any(axis=1))
    if rest.size == 0:
        return q, steps
    step = np.minimum(1e-3, 0.25 * (hi - lo))
    qs = np.clip(q[rest] + np.where(low[rest], step, 0.0) - np.where(high[rest], step, 0.0), lo, hi)
    qs, st, es = _newton_steps(m, robot, targets[rest], qs)
    win = es < err[rest]
    q = q.copy()  # (it may be the caller's array where no step was kept)
    q[rest[win]], steps[rest[win]] = qs[win], steps[rest[win]] + st[win]
    return q, steps


def _newton_steps(
    m: ExactModel, robot: Robot, targets: Array, q: Array
) -> tuple[Array, NDArray[np.int64], Array]:
    """Newton steps on the actual robot from ``q (N, n)`` (the rule of :func:`_polish`).

    The closed form solves the nominal geometry (twists exactly +-pi/2); a robot with typed
    twists (within ``TYPED_TWIST_TOL_RAD``) misses by about the twist error times its reach.
    Each of ``POLISH_STEPS`` steps is the minimum-norm Gauss-Newton step
    ``dq = J^T (J J^T + lambda I)^-1 (p - fk(q))`` (``lambda`` = 1e-12 of the trace: a
    singular Jacobian stays finite), kept only where it lowers the tip error, so unreachable
    targets move to the nearest point of the actual robot nearby.  With joint ranges narrower than
    a full turn a joint at (within 1e-6 rad of) a limit that the step would carry through it is held
    (its column left out of ``J``) and the others move: the closed form's answer often has a joint at
    a limit.  Returns ``q``, the number of steps kept per target and the tip errors of ``q`` (mm).
    """
    from snakeik.model.kinematics import fk, jacobian

    steps = np.zeros(q.shape[0], dtype=np.int64)
    err = _distance(fk(robot, q), targets)
    eye = np.eye(3)
    floor = m.tol_floor_mm / 32.0
    lo, hi = m.limits[:, 0], m.limits[:, 1]
    for _ in range(POLISH_STEPS):
        if not (err > floor).any():
            break
        e = targets - fk(robot, q)
        J = jacobian(robot, q)
        held = np.zeros(q.shape, dtype=bool)  # joints at a limit the step would carry through it
        for _ in range(1 if m.full_turn else 3):
            Jf = np.where(held[:, None, :], 0.0, J) if held.any() else J
            JJt = Jf @ np.swapaxes(Jf, -1, -2)
            lam = 1e-12 * np.trace(JJt, axis1=-2, axis2=-1)[:, None, None] + 1e-300
            with np.errstate(all="ignore"):
                dq = np.einsum("nij,ni->nj", Jf, np.linalg.solve(JJt + lam * eye, e[..., None])[..., 0])
            if m.full_turn:
                break
            v = q + dq
            # the step would carry a joint at (within 1e-6 rad of) its limit through it; one farther inside
            # is clipped to the limit and held from the next step on
            push = ~held & (((v < lo) & (q <= lo + 1e-6)) | ((v > hi) & (q >= hi - 1e-6)))
            if not push.any():
                break
            held |= push
        dq = np.where(np.isfinite(dq), dq, 0.0)
        qn = q + dq
        if not m.full_turn:
            qn = np.clip(qn, lo, hi)
        elif not m.wide:
            qn = wrap_angle(qn)
        errn = _distance(fk(robot, qn), targets)
        if not m.full_turn:  # a held joint leaves the others exactly determined: halve a step that overshoots
            for f in (0.5, 0.25, 0.125):
                worse = np.flatnonzero(~(errn < err) & (err > floor))
                if worse.size == 0:
                    break
                qh = np.clip(q[worse] + f * dq[worse], lo, hi)
                eh = _distance(fk(robot, qh), targets[worse])
                win = eh < errn[worse]
                qn[worse[win]], errn[worse[win]] = qh[win], eh[win]
        better = (errn < err) & (err > floor)
        if not better.any():
            break
        q = np.where(better[:, None], qn, q)
        err = np.where(better, errn, err)
        steps += better
    return q, steps, err


def _polished_result(m: ExactModel, robot: Robot, targets: Array, q: Array, opts: Options) -> IKResult:
    """:func:`_result` for a robot with typed twists: Newton steps on it (:func:`_polish`), tip and
    error by its own forward kinematics; ``iterations`` = 1 + the steps kept and
    ``extras["polish_steps"]`` the steps (the closed form ran on the nominal geometry)."""
    from snakeik.model.kinematics import fk

    q, steps = _polish(m, robot, targets, q)
    tip = fk(robot, q)
    err = _distance(tip, targets)
    success = err <= opts.tol_mm
    status = np.where(success, Status.REACHED, Status.UNREACHABLE).astype(np.int8)
    extras = {"nearest_point": tip.copy(), "polish_steps": steps.copy()}
    if opts.has_obstacles:
        extras["min_clearance_mm"] = min_clearance(
            robot, q, opts.centers, opts.radii, opts.link_radius, opts.meshes, opts.mesh_frame
        )
    return IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=success,
        status=status,
        iterations=1 + steps,
        method="exact",
        tolerance_mm=opts.tol_mm,
        extras=extras,
    )


def _distance(a: Array, b: Array) -> Array:
    """|a - b| over the last axis, without overflow for huge coordinates (rows of (N, 3))."""
    d = a - b
    with np.errstate(over="ignore", invalid="ignore"):
        err = np.sqrt(np.einsum("...i,...i->...", d, d))
    bad = ~np.isfinite(err)
    if bad.any():
        s = np.abs(d[bad]).max(axis=-1, keepdims=True)
        err[bad] = s[:, 0] * np.linalg.norm(d[bad] / s, axis=-1)
    return err


def _native_result(
    robot: Robot, q: Array, tip: Array, err: Array, status: NDArray[np.int8], opts: Options
) -> IKResult:
    """The core's answer as an :class:`IKResult` (its arrays are this call's own: nothing is copied)."""
    extras = {"nearest_point": tip.copy()}
    if opts.has_obstacles:
        extras["min_clearance_mm"] = min_clearance(
            robot, q, opts.centers, opts.radii, opts.link_radius, opts.meshes, opts.mesh_frame
        )
    return IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=status == Status.REACHED,
        status=status,
        iterations=np.ones(q.shape[0], dtype=np.int64),
        method="exact",
        tolerance_mm=opts.tol_mm,
        extras=extras,
    )


def _result(m: ExactModel, robot: Robot, targets: Array, q: Array, opts: Options) -> IKResult:
    tip = xb.fk_theta(m, q + np.asarray(m.offset))
    err = _distance(tip, targets)
    success = err <= opts.tol_mm
    status = np.where(success, Status.REACHED, Status.UNREACHABLE).astype(np.int8)
    extras = {"nearest_point": tip.copy()}  # its own array: mutating one leaves the other
    if opts.has_obstacles:
        extras["min_clearance_mm"] = min_clearance(
            robot, q, opts.centers, opts.radii, opts.link_radius, opts.meshes, opts.mesh_frame
        )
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


# ----------------------------------------------------------------------------- one target
def solve_exact_single(
    robot: Robot,
    target: ArrayLike,
    *,
    criterion: str = "closest",
    reference: ArrayLike | None = None,
    samples: int | None = None,
    obstacles: Spheres | tuple[ArrayLike, ArrayLike] | None = None,
    link_radius: float = LINK_RADIUS_MM,
    tol_mm: float = EXACT_TOL_MM,
    steps: int | None = None,
    threads: int = 1,
    bounded: bool = False,
) -> IKResult:
    """:func:`solve_exact` for one target, returning 0-d arrays.

    Parameters
    ----------
    robot : Robot
        As for :func:`solve_exact`.
    target : array_like, shape (3,)
        Tip target, mm, robot base frame (:func:`snakeik.solve` maps a world-frame
        target in and the result out).
    criterion : {"closest", "limits", "clearance"}
        As for :func:`solve_exact`.
    reference : array_like, shape (n,), optional
        Reference configuration, rad (default zeros).
    samples : int, optional
        As for :func:`solve_exact`.
    obstacles : Spheres or (centers (m, 3), radii (m,)), optional
        Spherical obstacles, mm, base frame.
    link_radius : float
        Capsule radius of every link for clearances, mm.
    tol_mm : float
        Tip error (mm) at or below which the target counts as reached.
    steps, threads, bounded
        As for :func:`solve_exact`.

    Returns
    -------
    IKResult
        ``q`` (n,), ``tip`` (3,), 0-d ``error_mm``, ``success``, ``status``,
        ``iterations``; the same answer as ``solve_exact(robot, target[None])``.

    Notes
    -----
    One target is a batch of one: :func:`solve_exact` on ``target[None]``, squeezed, so a single
    call equals its row of a batch (2, 4 and 2n links alike).
    """
    point = as_points(target, "target")
    if point.shape != (3,):
        raise ValueError(f"target must have shape (3,) (x, y, z in mm), got shape {point.shape}")
    if (
        type(criterion) is str
        and criterion == "closest"
        and samples is None
        and obstacles is None
        and link_radius is LINK_RADIUS_MM
        and tol_mm is EXACT_TOL_MM
        and steps is None
        and type(threads) is int
        and threads == 1
        and bounded is False
    ):  # the default options (a reference aside): parsed once per robot
        core = _DEFAULT_CALLS.get(robot, _UNSET)
        if core is _UNSET:
            core = _DEFAULT_CALLS[robot] = CoreCall.setup(robot.at_origin(), "exact", {})
        if core is not None:
            assert isinstance(core, CoreCall)
            return core.one(point, None if reference is None else core.reference_rows(reference, (), 1))
    return squeeze_one(
        solve_exact(
            robot,
            point.reshape(1, 3),
            criterion=criterion,
            reference=reference,
            samples=samples,
            obstacles=obstacles,
            link_radius=link_radius,
            tol_mm=tol_mm,
            steps=steps,
            threads=threads,
            bounded=bounded,
        )
    )
