"""The batched iteration driver shared by the five iterative baselines.

Every baseline (Jacobian transpose, DLS, SVD-DLS, CCD, FABRIK) is one *step*
``q_k -> q_{k+1}`` applied to all unconverged targets at once.  :func:`iterate`
owns everything else, so the five methods differ only in their step:

* the active set: only targets that have not finished are stepped, so the work
  per iteration shrinks as targets converge;
* convergence is checked BEFORE each step (a solver started at the answer returns
  it with 0 iterations; RTB issue #664);
* the stop reason per target: ``Status.CONVERGED`` (tip error <= ``tol_mm``),
  ``Status.STALLED`` (the best error improved by less than ``stall_tol_mm`` in the
  last ``stall_iterations`` iterations; off by default, as in the paper), or
  ``Status.MAX_ITERATIONS``;
* the iteration count (number of steps taken) and an amortized per-target time;
* joint limits: with ``clamp_limits=True`` every iterate is clipped to
  ``robot.limits``; otherwise (the default, the paper's setting) iterates are
  wrapped into [-pi, pi) and a converged final ``q`` is checked: an angle outside
  its range is moved onto the bound (a rounding-level excess) or by whole turns
  into it where possible, and a target still outside the limits is never a
  success (``Status.OUTSIDE_LIMITS``).  On robots whose limits contain [-pi, pi)
  nothing changes;
* scale safety: targets beyond :data:`snakeik.ik.frames.FAR_TARGET_FACTOR` times
  the robot's size are iterated towards a proxy on the same ray and ``error_mm`` uses an
  overflow-free norm, so even targets near 1e308 mm give finite results and no
  floating-point warnings;
* targets are processed in blocks of :data:`BLOCK` (cache-sized work arrays).

It also holds a lean forward-kinematics recurrence (:func:`chain_frames`) that
returns every joint frame's origin and axes as component-major ``(n+1, 3, m)``
arrays (batch on the last axis, contiguous for the hot loop), the form the steps
need; it is the paper's Eq. 14 written column by column and agrees with
:func:`snakeik.fk_frames` to rounding.

The defaults are the paper's settings (:mod:`snakeik.ik.iterative.profile`):
gain alpha = 1, damping lambda = 1, at most 500 iterations, starting from the
default pose q = 0.  The paper gives no stopping tolerance; we use
``tolerances.ITERATIVE_TOL_MM`` (see ``docs/baselines.md``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.frames import pull_in_far_targets
from snakeik.ik.result import IKResult, Status, flag_outside_limits, safe_norm
from snakeik.model.angles import wrap_angle
from snakeik.model.kinematics import fk
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LENGTH_EPS_MM
from snakeik.model.validate import as_float_array, check_finite, check_int, check_positive

__all__ = [
    "MAX_ITERATIONS_BOUND",
    "Chain",
    "Frames",
    "IterationOptions",
    "chain_frames",
    "check_flag",
    "check_options",
    "iterate",
    "next_frame",
]

#: One iteration of a method: ``step(chain, frames, q (n, m), targets (3, m))`` -> ``q_new``
#: or ``(q_new, frames_new)`` (see :func:`iterate`).
StepFunction = Callable[["Chain", "Frames", np.ndarray, np.ndarray], "np.ndarray | tuple[np.ndarray, Frames]"]

#: Targets processed together by the iteration loop (cache-sized work arrays).
BLOCK = 8192

#: Most iterations one target may be given (``max_iterations``; the paper uses 500).
#: An unconverged target runs them all, 30-100 us each here: 100,000 take seconds.
MAX_ITERATIONS_BOUND = 100_000


@dataclass(frozen=True)
class Frames:
    """Joint frames of a batch of m configurations (world frame, mm), component-major.

    The batch sits on the LAST axis so that every vector operation in the hot loop
    runs over contiguous memory (several times faster than ``(m, n+1, 3)`` here).

    Attributes
    ----------
    o, x, y, z : ndarray, shape (n + 1, 3, m)
        Origin and unit axes of frame ``i`` (``i = 0`` is the base, ``i = n`` the
        tip).  Joint ``i + 1`` rotates about ``z[i]`` through ``o[i]``.
    """

    o: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray

    @property
    def tip(self) -> np.ndarray:
        """Tip positions, shape (3, m)."""
        return self.o[-1]

    def take(self, keep: np.ndarray) -> Frames:
        """Frames of the batch entries selected by the boolean mask ``keep`` (m,)."""
        return Frames(self.o[..., keep], self.x[..., keep], self.y[..., keep], self.z[..., keep])


class Chain:
    """DH columns of a robot, cached as plain numbers for the hot loop."""

    def __init__(self, robot: Robot) -> None:
        self.n = robot.n
        self.a = robot.a.tolist()
        self.d = robot.d.tolist()
        self.ca = np.cos(robot.alpha).tolist()
        self.sa = np.sin(robot.alpha).tolist()
        self.offset = np.asarray(robot.theta_offset)[:, None]
        base = robot.base_pose
        self.R0 = base[:3, :3]
        self.p0 = base[:3, 3]


def next_frame(
    chain: Chain, i: int, o: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray, th: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Frame ``i + 1`` from frame ``i`` (each (3, m)) and joint angle ``th`` (m,), Eq. 14.

    ``T = Rz(th) Tz(d) Tx(a) Rx(alpha)`` applied to the columns of frame ``i``:
    ``x' = x cos(th) + y sin(th)``, ``y' = y cos(th) - x sin(th)``,
    ``o' = o + d z + a x'``, ``y'' = y' cos(alpha) + z sin(alpha)``,
    ``z' = z cos(alpha) - y' sin(alpha)``.
    """
    c, s = np.cos(th), np.sin(th)
    xn = x * c + y * s
    yp = y * c - x * s
    on = o + chain.a[i] * xn
    if chain.d[i]:
        on = on + chain.d[i] * z
    return on, xn, yp * chain.ca[i] + z * chain.sa[i], z * chain.ca[i] - yp * chain.sa[i]


def chain_frames(chain: Chain, q: np.ndarray) -> Frames:
    """Frames of every joint for joint angles ``q`` of shape (n, m) (rad), Eq. 14."""
    m = q.shape[1]
    n = chain.n
    th = q + chain.offset
    P = np.empty((n + 1, 3, m))
    X = np.empty_like(P)
    Y = np.empty_like(P)
    Z = np.empty_like(P)
    P[0] = chain.p0[:, None]
    X[0] = chain.R0[:, 0, None]
    Y[0] = chain.R0[:, 1, None]
    Z[0] = chain.R0[:, 2, None]
    for i in range(n):
        P[i + 1], X[i + 1], Y[i + 1], Z[i + 1] = next_frame(chain, i, P[i], X[i], Y[i], Z[i], th[i])
    return Frames(P, X, Y, Z)


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross product along axis -2 of component-major vectors (..., 3, m)."""
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    out[..., 0, :] = u[..., 1, :] * v[..., 2, :] - u[..., 2, :] * v[..., 1, :]
    out[..., 1, :] = u[..., 2, :] * v[..., 0, :] - u[..., 0, :] * v[..., 2, :]
    out[..., 2, :] = u[..., 0, :] * v[..., 1, :] - u[..., 1, :] * v[..., 0, :]
    return out


def dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot product along axis -2 of component-major vectors (..., 3, m) -> (..., m)."""
    return u[..., 0, :] * v[..., 0, :] + u[..., 1, :] * v[..., 1, :] + u[..., 2, :] * v[..., 2, :]


@dataclass(frozen=True)
class IterationOptions:
    """Validated options common to every iterative baseline (see :func:`check_options`)."""

    q0: np.ndarray
    max_iterations: int
    tol_mm: float
    stall_iterations: int | None
    stall_tol_mm: float
    clamp_limits: bool


def check_flag(value: object, name: str) -> bool:
    """``value`` as a bool; ``TypeError`` naming ``name`` unless it is True or False (numpy bools too)."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _as_q0(q0: ArrayLike | None, robot: Robot, n_targets: int) -> np.ndarray:
    n = robot.n
    if q0 is None:
        return np.zeros((n_targets, n))
    try:
        arr = as_float_array(q0, "q0")
    except OverflowError as exc:  # a Python int beyond float64
        raise ValueError(f"q0 must be finite joint angles in rad; a value overflows float64: {exc}") from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape[-1] != n:
        raise ValueError(
            f"q0 must have shape (..., {n}) ({n} joint angles in rad) or be a scalar, got shape {arr.shape}"
        )
    check_finite(arr, "q0")
    # one configuration (n,) (or n values with leading ones) or one row per target (N, n); another shape
    # of that size, e.g. (2, 3, n) for 6 targets, is refused rather than paired row by row
    # (snakeik.solve has already flattened a q0 of the targets' own leading shape to (N, n))
    if arr.size != n and arr.shape != (n_targets, n):
        raise ValueError(
            f"q0 must hold one configuration ({n},) or one per target ({n_targets}, {n}), "
            f"got shape {arr.shape} (another shape of that size is not paired with the targets row by row)"
        )
    flat = arr.reshape(-1, n)
    return np.array(np.broadcast_to(flat, (n_targets, n)), dtype=np.float64)


def check_options(
    robot: Robot,
    n_targets: int,
    *,
    q0: ArrayLike | None,
    max_iterations: int,
    tol_mm: float,
    stall_iterations: int | None,
    stall_tol_mm: float,
    clamp_limits: bool,
) -> IterationOptions:
    """Validate the options shared by every iterative baseline.

    Parameters
    ----------
    robot : Robot
    n_targets : int
        Number of targets N.
    q0 : None, float or array_like, shape (..., n)
        Initial configuration(s), rad: one for all targets or one per target
        (leading size N); ``None`` or a scalar fills every joint.
    max_iterations : int
        Steps allowed per target, 0 to :data:`MAX_ITERATIONS_BOUND`.
    tol_mm : float
        Convergence tolerance on the tip error, mm (> 0).
    stall_iterations : int or None
        Declare ``STALLED`` after this many iterations without the best error
        improving by ``stall_tol_mm``; ``None`` disables stall detection.
    stall_tol_mm : float
        Minimum improvement (mm, >= 0) that resets the stall counter.
    clamp_limits : bool
        Clip every iterate to ``robot.limits`` (otherwise angles are only wrapped
        into [-pi, pi)).
        With ``clamp_limits=False`` a final ``q`` outside ``robot.limits`` (after
        moving angles by whole turns into their ranges where possible) is never a
        success: ``Status.OUTSIDE_LIMITS``, ``success=False``.
    """
    max_iterations = check_int(max_iterations, "max_iterations", minimum=0)
    if max_iterations > MAX_ITERATIONS_BOUND:
        raise ValueError(
            f"max_iterations must be <= {MAX_ITERATIONS_BOUND} (a size bound, "
            f"snakeik.ik.iterative.driver.MAX_ITERATIONS_BOUND), got {max_iterations}"
        )
    tol_mm = check_positive(tol_mm, "tol_mm")
    if stall_iterations is not None:
        stall_iterations = check_int(stall_iterations, "stall_iterations", minimum=1)
    stall_tol_mm = check_positive(stall_tol_mm, "stall_tol_mm", allow_zero=True)
    clamp_limits = check_flag(clamp_limits, "clamp_limits")
    q = _as_q0(q0, robot, n_targets)
    if clamp_limits:
        q = np.clip(q, robot.limits[:, 0], robot.limits[:, 1])
    return IterationOptions(q, max_iterations, tol_mm, stall_iterations, stall_tol_mm, clamp_limits)


@dataclass(frozen=True)
class _Outputs:
    """Per-target result arrays that the iteration writes into (leading size N, or a block's views)."""

    q: NDArray[np.float64]  # (n, N), rad
    iterations: NDArray[np.int64]  # (N,)
    status: NDArray[np.int8]  # (N,)
    time_s: NDArray[np.float64]  # (N,)
    finished_s: NDArray[np.float64]  # (N,)

    @classmethod
    def start(cls, q0: NDArray[np.float64]) -> _Outputs:
        """Outputs for start configurations ``q0`` (N, n), before any iteration."""
        N = q0.shape[0]
        return cls(
            q=q0.T.copy(),
            iterations=np.zeros(N, dtype=np.int64),
            status=np.full(N, int(Status.MAX_ITERATIONS), dtype=np.int8),
            time_s=np.zeros(N),
            finished_s=np.zeros(N),
        )

    def block(self, sl: slice) -> _Outputs:
        """Views of the targets ``sl`` (writes go through to ``self``)."""
        return _Outputs(
            self.q[:, sl], self.iterations[sl], self.status[sl], self.time_s[sl], self.finished_s[sl]
        )


@dataclass(frozen=True)
class _Active:
    """The targets of a block that are still iterating, component-major (see :class:`Frames`)."""

    idx: NDArray[np.intp]  # (m,) positions in the block
    q: NDArray[np.float64]  # (n, m), rad
    targets: NDArray[np.float64]  # (3, m), mm
    best: NDArray[np.float64]  # (m,) best tip error so far, mm (stall detection)
    since: NDArray[np.int64]  # (m,) iterations since ``best`` last improved
    frames: Frames | None  # frames of ``q``, or None where they must be recomputed

    def select(self, keep: NDArray[np.bool_], frames: Frames) -> _Active:
        """The entries where ``keep`` (m,) is True; ``frames`` are those of ``self.q``."""
        return _Active(
            self.idx[keep],
            self.q[:, keep],
            self.targets[:, keep],
            self.best[keep],
            self.since[keep],
            frames.take(keep) if keep.any() else None,
        )


@dataclass(frozen=True)
class _StopCheck:
    """Which active targets stop before this iteration's step, and with which status."""

    finish: NDArray[np.bool_]  # (m,)
    code: NDArray[np.int8]  # (m,) Status per target (meaningful where ``finish``)
    best: NDArray[np.float64]  # (m,) updated best error, mm
    since: NDArray[np.int64]  # (m,) updated stall counter


def _check_stop(frames: Frames, active: _Active, options: IterationOptions, *, last: bool) -> _StopCheck:
    """Convergence (checked BEFORE the step, RTB #664), stall and iteration-limit test."""
    diff = frames.tip - active.targets
    err = np.sqrt(dot(diff, diff))
    done = err <= options.tol_mm
    finish = done.copy()
    code = np.where(done, int(Status.CONVERGED), int(Status.MAX_ITERATIONS)).astype(np.int8)
    best, since = active.best, active.since
    if options.stall_iterations is not None:
        improved = err < best - options.stall_tol_mm
        best = np.minimum(best, err)
        since = np.where(improved, 0, since + 1)
        stalled = ~done & (since >= options.stall_iterations)
        code[stalled] = int(Status.STALLED)
        finish |= stalled
    if last:
        finish[:] = True
    return _StopCheck(finish, code, best, since)


def _retire(
    active: _Active, frames: Frames, check: _StopCheck, k: int, out: _Outputs, start: float
) -> _Active:
    """Write the finishing targets' results into ``out``; the targets that go on."""
    active = replace(active, best=check.best, since=check.since)
    if not check.finish.any():
        return replace(active, frames=frames)
    gi = active.idx[check.finish]
    out.q[:, gi] = active.q[:, check.finish]
    out.iterations[gi] = k
    out.status[gi] = check.code[check.finish]
    out.finished_s[gi] = time.perf_counter() - start
    return active.select(~check.finish, frames)


def _advance(
    chain: Chain, step: StepFunction, active: _Active, options: IterationOptions, robot: Robot
) -> _Active:
    """One step of the method for every active target, then clip to limits or wrap angles."""
    assert active.frames is not None  # _retire keeps the frames of every target that goes on
    stepped = step(chain, active.frames, active.q, active.targets)
    q, frames = stepped if isinstance(stepped, tuple) else (stepped, None)
    if not np.isfinite(q).all():
        # A step overflowed (e.g. a huge gain): those targets keep their last iterate,
        # which is finite, and finish unconverged.
        q = np.where(np.isfinite(q), q, active.q)
        frames = None
    if options.clamp_limits:
        q = np.clip(q, robot.limits[:, 0, None], robot.limits[:, 1, None])
        frames = None  # the step's frames are of the unclipped angles
    else:
        q = wrap_angle(q)  # FK unchanged: the step's frames stay valid
    return replace(active, q=q, frames=frames)


def _iterate_block(
    chain: Chain,
    robot: Robot,
    targets: NDArray[np.float64],
    step: StepFunction,
    options: IterationOptions,
    out: _Outputs,
    start: float,
) -> None:
    """The loop of :func:`iterate` for one block of targets (N, 3); writes into ``out``."""
    N = targets.shape[0]
    active = _Active(
        idx=np.arange(N),
        q=out.q.copy(),
        targets=np.ascontiguousarray(targets.T),
        best=np.full(N, np.inf),
        since=np.zeros(N, dtype=np.int64),
        frames=None,
    )
    for k in range(options.max_iterations + 1):
        t0 = time.perf_counter()
        charged = active.idx
        frames = active.frames if active.frames is not None else chain_frames(chain, active.q)
        check = _check_stop(frames, active, options, last=k == options.max_iterations)
        active = _retire(active, frames, check, k, out, start)
        if active.idx.size:
            active = _advance(chain, step, active, options, robot)
        out.time_s[charged] += (time.perf_counter() - t0) / charged.size
        if not active.idx.size:
            break


def iterate(
    robot: Robot,
    targets: np.ndarray,
    step: StepFunction,
    options: IterationOptions,
    *,
    method: str,
    extras: dict[str, np.ndarray] | None = None,
) -> IKResult:
    """Run ``step`` on every target until it converges, stalls or runs out of iterations.

    Parameters
    ----------
    robot : Robot
    targets : ndarray, shape (N, 3)
        Finite targets in mm (the robot's own frame).
    step : callable
        ``step(chain, frames, q, targets) -> q_new``: one iteration of the method for
        the m active targets, component-major: ``frames`` is :class:`Frames` of
        ``q`` (n, m), ``targets`` is (3, m); returns (n, m), or ``(q_new, frames_new)``
        when the step has computed the frames of ``q_new`` anyway (saves one FK pass).
    options : IterationOptions
    method : str
        Canonical method name stored in the result.
    extras : dict, optional
        Extra per-target arrays (leading shape (N,)) to store in the result.

    Returns
    -------
    IKResult
        ``q`` is the last iterate (the configuration at which the target stopped);
        ``iterations`` the number of steps taken; ``extras["time_s"]`` (N,) the
        amortized wall time per target: each iteration's wall time (check plus
        step) divided equally among the targets active in it; ``extras["finished_s"]``
        (N,) the batch's elapsed wall time when the target stopped.
    """
    chain = Chain(robot)
    N = targets.shape[0]
    work = pull_in_far_targets(robot, targets)  # huge targets: a proxy on the same ray
    out = _Outputs.start(options.q0)
    start = time.perf_counter()
    # Blocks of BLOCK targets keep the (3, m) work arrays cache-sized (about 2x faster
    # than one block of 194,481 here); targets are independent, so results do not change.
    for b0 in range(0, N, BLOCK):
        sl = slice(b0, min(b0 + BLOCK, N))
        _iterate_block(chain, robot, work[sl], step, options, out.block(sl), start)
    return _final_result(robot, targets, out, options, method=method, extras=extras)


def _final_result(
    robot: Robot,
    targets: NDArray[np.float64],
    out: _Outputs,
    options: IterationOptions,
    *,
    method: str,
    extras: dict[str, NDArray[np.float64]] | None,
) -> IKResult:
    """The :class:`IKResult` of the last iterates in ``out``, tip and error from :func:`snakeik.fk`."""
    q = np.ascontiguousarray(out.q.T)
    tip = fk(robot, q)
    error = safe_norm(tip - targets)
    success = error <= options.tol_mm
    status = out.status
    # The final tip comes from snakeik.fk; reconcile the (rounding-level) edge cases.
    status[success] = int(Status.CONVERGED)
    status[~success & (status == int(Status.CONVERGED))] = int(Status.MAX_ITERATIONS)
    if not options.clamp_limits:  # clamped iterates are inside the limits by construction

        def refresh(rows: NDArray[np.intp], q_rows: NDArray[np.float64]) -> tuple[np.ndarray, np.ndarray]:
            t = fk(robot, q_rows)
            return t, safe_norm(t - targets[rows])

        q, tip, error, success, status = flag_outside_limits(
            q, robot.limits, success, status, refresh, tip, error, options.tol_mm, Status.MAX_ITERATIONS
        )
    all_extras = {"time_s": out.time_s, "finished_s": out.finished_s}
    all_extras.update(extras or {})
    return IKResult(
        q=q,
        tip=tip,
        error_mm=error,
        success=success,
        status=status,
        iterations=out.iterations,
        method=method,
        tolerance_mm=options.tol_mm,
        extras=all_extras,
    )


def normalize(v: np.ndarray, eps: float = LENGTH_EPS_MM) -> tuple[np.ndarray, np.ndarray]:
    """``(v / |v|, |v|)`` for component-major vectors (..., 3, m); rows with |v| <= eps give 0."""
    norm = np.sqrt(dot(v, v))
    safe = np.where(norm > eps, norm, np.inf)
    return v / safe[..., None, :], norm
