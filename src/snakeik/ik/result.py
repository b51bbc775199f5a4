"""Result types shared by every solver."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from types import MappingProxyType

import numpy as np

from snakeik.model.angles import TWO_PI

__all__ = ["IKResult", "Status", "flag_outside_limits", "safe_norm", "squeeze_one"]


class Status(IntEnum):
    """Why a solver stopped for one target.

    ``result.status`` is an int8 array of these codes, so
    ``result.status == Status.REACHED`` works element-wise.
    """

    #: Tip within the method's tolerance (``CONVERGED`` is the same code).
    REACHED = 0
    #: The target lies outside the workspace (proved by the exact solver); the
    #: result holds the nearest reachable configuration found.
    UNREACHABLE = 1
    #: An iterative method used all its iterations without reaching the tolerance.
    MAX_ITERATIONS = 2
    #: An iterative method stopped improving before reaching the tolerance.
    STALLED = 3
    #: A non-iterative approximate method (the paper's) finished with error above tolerance.
    APPROXIMATE = 4
    #: Reachable, but no collision-free configuration was found.
    COLLISION = 5
    #: The method's configuration puts the tip within tolerance but some joint angle
    #: lies outside ``robot.limits`` (no equivalent angle ``q + 2 pi k`` lies inside):
    #: ``success`` is False and ``q`` is that configuration, for inspection.  Only the
    #: methods that do not enforce limits themselves (``paper`` and the iterative
    #: ones with ``clamp_limits=False``) can return it.
    OUTSIDE_LIMITS = 6

    CONVERGED = 0  # alias of REACHED for the iterative methods

    def __str__(self) -> str:
        return self.name


#: Differences whose largest component exceeds this (mm) get the scaled norm of
#: :func:`safe_norm`; below it the plain ``sqrt(x^2 + y^2 + z^2)`` cannot overflow.
_SAFE_NORM_ABOVE_MM = 1e150


_FLOAT_MAX = float(np.finfo(np.float64).max)


def _plain_norm(v: np.ndarray) -> np.ndarray:
    return np.linalg.norm(v, axis=-1)


def safe_norm(v: np.ndarray, plain: Callable[[np.ndarray], np.ndarray] = _plain_norm) -> np.ndarray:
    """Euclidean norm along the last axis, without overflow or warnings for huge entries.

    Rows whose largest ``|component|`` is at most ``1e150`` use ``plain`` (default
    ``np.linalg.norm(v, axis=-1)``; a method passes its own norm so that ordinary
    results stay bit for bit what they were); larger rows
    are scaled by their largest component first, ``m * sqrt(sum((v / m)^2))``,
    so every finite row gives a finite norm; a norm beyond the largest float64
    (a row of three components near 1.8e308) saturates at ``1.797e308``.
    """
    v = np.asarray(v, dtype=np.float64)
    big = np.abs(v).max(axis=-1) > _SAFE_NORM_ABOVE_MM
    if not big.any():
        return plain(v)
    out = np.empty(v.shape[:-1])
    out[~big] = plain(v[~big])
    vb = v[big]
    m = np.abs(vb).max(axis=-1, keepdims=True)
    with np.errstate(over="ignore"):
        out[big] = np.minimum(m[..., 0] * np.sqrt(np.sum((vb / m) ** 2, axis=-1)), _FLOAT_MAX)
    return out


#: A successful angle at most this far outside its range (rad) is a rounding
#: artefact of wrapping (e.g. ``-pi - 4e-16`` for limits ``[-pi, pi]``) and is moved
#: onto the bound; farther ones are moved by whole turns where that fits.
LIMIT_ROUNDING_RAD = 1e-9


def flag_outside_limits(
    q: np.ndarray,
    limits: np.ndarray,
    success: np.ndarray,
    status: np.ndarray,
    refresh: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    tip: np.ndarray,
    error_mm: np.ndarray,
    tol_mm: float,
    miss: Status,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Enforce "a result outside ``robot.limits`` is never a success".

    The policy of every method that does not enforce joint limits itself
    (``paper``; the iterative methods with ``clamp_limits=False``).  Only the
    successful targets are touched (a failure keeps its ``q`` as is, bit for bit):

    * an angle at most :data:`LIMIT_ROUNDING_RAD` outside its range goes onto the bound;
    * a farther one is replaced by its equivalent ``q + 2 pi k`` inside the range
      where one exists (the same joint position);
    * a target still outside its limits gets ``success=False`` and
      ``Status.OUTSIDE_LIMITS``;
    * the moved targets' ``tip`` and ``error_mm`` are recomputed, and one that no
      longer meets ``tol_mm`` (a rounding-level change) becomes ``miss``.

    Parameters
    ----------
    q : ndarray, shape (N, n)
        Joint angles, rad (finite).
    limits : ndarray, shape (n, 2)
        ``robot.limits`` (lower, upper), rad.
    success, status : ndarray, shape (N,)
        The method's verdict before the limit check (not modified).
    refresh : callable
        ``refresh(rows, q_rows) -> (tip_rows, error_rows)`` for the moved targets.
    tip, error_mm : ndarray, shape (N, 3) and (N,)
        The method's tip and error (not modified).
    tol_mm : float
        The success tolerance, mm.
    miss : Status
        The method's status for a target not within ``tol_mm``.

    Returns
    -------
    q, tip, error_mm, success, status
        The inputs themselves (the same objects) where no successful target is
        outside its limits, always the case for limits containing [-pi, pi) and
        angles wrapped into it exactly; otherwise updated copies.
    """
    lo, hi = limits[:, 0], limits[:, 1]
    out = ((q < lo) | (q > hi)) & success[:, None]
    if not out.any():
        return q, tip, error_mm, success, status
    rows, cols = np.nonzero(out)
    v = q[rows, cols]
    lo_c, hi_c = lo[cols], hi[cols]
    below = v < lo_c
    near = np.where(below, lo_c - v, v - hi_c) <= LIMIT_ROUNDING_RAD
    new = np.where(near, np.where(below, lo_c, hi_c), v)
    turn = np.flatnonzero(~near & np.isfinite(lo_c) & np.isfinite(hi_c))
    if turn.size:
        shifted = lo_c[turn] + np.mod(v[turn] - lo_c[turn], TWO_PI)
        fits = shifted <= hi_c[turn]
        new[turn[fits]] = shifted[fits]
    q = q.copy()
    q[rows, cols] = new
    moved = np.unique(rows)
    tip, error_mm = tip.copy(), error_mm.copy()
    tip[moved], error_mm[moved] = refresh(moved, q[moved])
    bad = np.zeros(success.shape, dtype=bool)
    bad[moved] = ((q[moved] < lo) | (q[moved] > hi)).any(axis=-1)
    status = status.copy()
    status[bad] = int(Status.OUTSIDE_LIMITS)
    lost = np.zeros(success.shape, dtype=bool)
    lost[moved] = ~bad[moved] & (error_mm[moved] > tol_mm)
    status[lost] = int(miss)
    return q, tip, error_mm, success & ~bad & ~lost, status


@dataclass(frozen=True, eq=False)
class IKResult:
    """Outcome of :func:`snakeik.solve` for a batch of targets.

    Attributes
    ----------
    q : ndarray, shape (..., n)
        Joint angles, rad.  Always finite: for a target not reached it is the best
        configuration the method found.
    tip : ndarray, shape (..., 3)
        ``fk(robot, q)``, mm (world frame).
    error_mm : ndarray, shape (...)
        ``|tip - target|`` in mm.
    success : ndarray of bool, shape (...)
        ``error_mm <= tolerance_mm`` (and no other failure).
    status : ndarray of int8, shape (...)
        :class:`Status` codes.
    iterations : ndarray of int, shape (...)
        Iterations used (1 for non-iterative methods).
    method : str
        Canonical method name.
    tolerance_mm : float
        Success threshold used, mm.
    extras : Mapping[str, ndarray]
        Method-specific arrays with the same leading shape (e.g. the paper
        method's virtual points ``"vp_m"`` of shape (..., 3)).
    """

    q: np.ndarray
    tip: np.ndarray
    error_mm: np.ndarray
    success: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    method: str
    tolerance_mm: float
    extras: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "extras", MappingProxyType(dict(self.extras)))

    @classmethod
    def trusted(
        cls,
        q: np.ndarray,
        tip: np.ndarray,
        error_mm: np.ndarray,
        success: np.ndarray,
        status: np.ndarray,
        iterations: np.ndarray,
        method: str,
        tolerance_mm: float,
        extras: Mapping[str, np.ndarray],
    ) -> IKResult:
        """Build a result from fields a solver has already checked, skipping ``__init__``.

        For one-target results of the compiled core (``snakeik.ik.exact.core_call.CoreCall.one``,
        :class:`snakeik.ik.Solver`), where the frozen-dataclass ``__init__`` and its copy of
        ``extras`` are a sizeable part of the call.  ``extras`` must already be read-only (a
        ``MappingProxyType``); nothing is copied or validated.
        """
        res = object.__new__(cls)
        res.__dict__.update(
            q=q,
            tip=tip,
            error_mm=error_mm,
            success=success,
            status=status,
            iterations=iterations,
            method=method,
            tolerance_mm=tolerance_mm,
            extras=extras,
        )
        return res

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape (the targets' leading shape)."""
        return self.error_mm.shape

    @property
    def statuses(self) -> Status | list[object]:
        """Status as Enum members: one member for a single target, else a nested list."""
        if self.status.ndim == 0:
            return Status(int(self.status))
        return np.vectorize(lambda s: Status(int(s)), otypes=[object])(self.status).tolist()

    def reshape(self, shape: tuple[int, ...]) -> IKResult:
        """Same result with batch shape ``shape`` (used by the dispatcher)."""
        shape = tuple(shape)

        def r(arr: np.ndarray, tail: tuple[int, ...]) -> np.ndarray:
            return np.reshape(arr, shape + tail)

        return IKResult(
            q=r(self.q, self.q.shape[-1:]),
            tip=r(self.tip, (3,)),
            error_mm=r(self.error_mm, ()),
            success=r(self.success, ()),
            status=r(self.status, ()),
            iterations=r(self.iterations, ()),
            method=self.method,
            tolerance_mm=self.tolerance_mm,
            extras={k: np.reshape(v, shape + np.shape(v)[1:]) for k, v in self.extras.items()},
        )

    def summary(self) -> str:
        """One-paragraph text summary (counts per status, error statistics)."""
        n = self.error_mm.size
        counts = {
            s.name: int(np.count_nonzero(self.status == s))
            for s in Status
            if s.name != "CONVERGED" and np.any(self.status == s)
        }
        err = self.error_mm.ravel()
        return (
            f"{self.method}: {int(np.count_nonzero(self.success))}/{n} within {self.tolerance_mm:g} mm; "
            f"status {counts}; error mm max {err.max():.3g}, median {np.median(err):.3g}"
        )


def squeeze_one(res: IKResult) -> IKResult:
    """A one-target result (arrays of leading shape ``(1,)``) as 0-d arrays: ``q`` (n,), ``tip`` (3,)."""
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


def _frozen(value: object, dtype: type) -> np.ndarray:
    arr: np.ndarray = np.array(value, dtype=dtype)
    arr.setflags(write=False)
    return arr


#: Read-only 0-d fields that one-target results hand to :meth:`IKResult.trusted` (shared, never copied).
SCALAR_TRUE, SCALAR_FALSE = _frozen(True, bool), _frozen(False, bool)
SCALAR_REACHED = _frozen(Status.REACHED, np.int8)
SCALAR_ONE = _frozen(1, np.int64)
#: The read-only 0-d status of each :class:`Status` code (an unreachable target costs no more than a
#: reached one).
SCALAR_STATUS = {int(s): _frozen(s, np.int8) for s in Status}
