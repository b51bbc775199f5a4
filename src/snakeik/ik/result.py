"""Result types shared by every solver."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from types import MappingProxyType

import numpy as np

__all__ = ["IKResult", "Status"]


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

    CONVERGED = 0  # alias of REACHED for the iterative methods

    def __str__(self) -> str:
        return self.name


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

        For single-target fast paths, where the frozen-dataclass ``__init__`` costs
        more than the solve.  ``extras`` must already be read-only (a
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
