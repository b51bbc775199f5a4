"""The exact solvers in the compiled core with the robot and options fixed: :class:`CoreCall`.

The exact solver's keyword options are parsed once (:func:`snakeik.ik.exact.options.parse_options`,
:func:`snakeik.ik.exact.long.parse_options`) into what a call of the core needs -- its model of the chain,
the tolerance, the default reference row, threads and steps -- so that a call validates only its targets
(and a per-call reference).  :class:`snakeik.ik.Solver` keeps one per solver; ``snakeik.solve`` on one target
with default options keeps one per robot.  Targets and answers are in the robot's base frame.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.ik.exact import native
from snakeik.ik.exact.model import exact_model, is_long
from snakeik.ik.result import SCALAR_FALSE, SCALAR_ONE, SCALAR_STATUS, SCALAR_TRUE, IKResult, Status
from snakeik.model.robot import Robot
from snakeik.model.validate import as_joints, as_per_target_joints

_NO_CENTERS = np.empty((0, 3))
_NO_RADII = np.empty(0)

__all__ = ["CoreCall"]

Array = NDArray[np.float64]

_REACHED = int(Status.REACHED)


class CoreCall:
    """One robot's exact solver in the core, options fixed (see :meth:`setup`).

    Attributes
    ----------
    n : int
        Joints.
    long : bool
        The 2n-link solver (else the 2-/4-link one).
    criterion : str or None
        2/4 links: the criterion of the core's search (``solve_short_search``: criteria, samples, joint
        limits), or None for criterion "closest" on full-turn ranges without samples
        (``solve_short_closest``).
    samples : int
        theta1 samples of the search.
    reference : ndarray, shape (1, n)
        The bound reference row, rad (reduced or wrapped as the solver does).
    tracking : bool
        A reference was bound (the 2-/4-link solver then looks for the nearest member).
    tol_mm : float
        Reached at or below this tip error, mm.
    """

    __slots__ = (
        "_m",
        "_model",
        "bounded",
        "criterion",
        "long",
        "n",
        "reference",
        "robot",
        "samples",
        "steps",
        "threads",
        "tol_mm",
        "tracking",
    )

    def __init__(
        self,
        m: Any,
        model: Any,
        reference: Array,
        tol_mm: float,
        tracking: bool,
        threads: int,
        long: bool,
        steps: int,
        robot: Robot | None = None,
        criterion: str | None = None,
        samples: int = 0,
    ) -> None:
        self._m = m  # ExactModel (2, 4 links) or LongModel (2n links): how a reference is reduced
        self._model = model  # the core's ShortModel or LongModel
        self.n = int(m.n)
        self.reference = reference
        self.tol_mm = float(tol_mm)
        self.tracking = bool(tracking)
        self.threads = int(threads)
        self.long = long
        self.steps = int(steps)
        self.robot = robot  # the robot at its origin (the search's cached limits)
        self.criterion = criterion
        self.samples = int(samples)
        #: option ``bounded``: a tracking loop's bounded work with binding limits
        #: (``SearchOptions::bounded`` / ``LongOptions::bounded`` of the core)
        self.bounded = False

    @classmethod
    def setup(cls, robot: Robot, method: str, options: dict[str, Any]) -> CoreCall | None:
        """The core's fixed inputs when it answers ``method`` with ``options`` on ``robot``, else None.

        The core answers method "exact" without obstacles: 2/4 links criteria "closest" and "limits" with any
        samples and joint ranges (nominal twists, ranges no wider than a full turn); 2n links every criterion
        and samples (any joint ranges and twists).  The options are validated as the solver
        validates them (its one-line errors).
        """
        if method != "exact":
            return None
        if robot.n in (2, 4):
            from snakeik.ik.exact.options import parse_options

            m = exact_model(robot)
            if options.get("steps") is not None:
                return None
            opts = parse_options(m, 1, **options)
            if opts.has_obstacles or not m.nominal or m.wide:
                return None
            ref = np.ascontiguousarray(opts.reference[:1])
            if native.handles(m, opts.criterion, opts.samples):
                short = native.short_model(robot)
                return cls(m, short, ref, opts.tol_mm, opts.tracking, opts.threads, False, 0)
            if not native.handles_search(opts.criterion):
                return None
            call = cls(
                m,
                native.short_model(robot),
                ref,
                opts.tol_mm,
                opts.tracking,
                opts.threads,
                False,
                0,
                robot,
                opts.criterion,
                opts.samples,
            )
            call.bounded = opts.bounded
            return call
        if not is_long(robot):
            return None
        from snakeik.ik.exact import long as lg
        from snakeik.ik.exact.long_model import long_model
        from snakeik.model.bounds import MAX_THREADS
        from snakeik.model.validate import check_int

        lm = long_model(robot)
        lopts = lg.parse_options(lm, 1, **{k: v for k, v in options.items() if k != "threads"})
        threads = check_int(options.get("threads", 1), "threads", minimum=0, maximum=MAX_THREADS)
        if lopts.has_obstacles:
            return None
        model = native.long_model(robot)
        ref = np.ascontiguousarray(lopts.reference[:1])
        criterion = None if lopts.criterion == "closest" and not lopts.samples else lopts.criterion
        call = cls(
            lm, model, ref, lopts.tol_mm, True, threads, True, lopts.steps, None, criterion, lopts.samples
        )
        call.bounded = lopts.bounded
        return call

    def reference_rows(self, reference: ArrayLike, lead: tuple[int, ...], count: int) -> Array:
        """A per-call reference ``(n,)`` or ``lead + (n,)`` as rows ``(1, n)`` or ``(count, n)``, reduced."""
        n = self.n
        ref = as_joints(reference, n, "reference")
        if ref.shape[:-1] == lead and lead:
            rows = ref.reshape(count, n)
        else:
            rows = as_per_target_joints(ref, n, count, "reference")
        if self.long:  # the core wraps a 2n-link reference (or moves it into binding limits)
            return np.ascontiguousarray(rows, dtype=np.float64)
        from snakeik.ik.exact.options import reduce_reference

        return np.ascontiguousarray(reduce_reference(self._m, rows))

    def solve(self, rows: Array, reference: Array, tracking: bool) -> tuple[Array, Array, Array, Any, dict]:
        """``rows (N, 3)`` mm (base frame) with reference rows ``(1, n)`` or ``(N, n)``.

        Returns ``q (N, n)``, ``tip (N, 3)``, ``error_mm (N,)``, ``status (N,)`` int8 and the extras
        (``workspace_gap_mm``, ``polished`` for 2n links; the caller adds ``nearest_point``).
        """
        targets = np.ascontiguousarray(rows, dtype=np.float64)
        if self.long:
            q, tip, err, status, gap, polished = _core.solve_long(
                self._model,
                targets,
                reference,
                native.long_criterion(self.criterion or "closest"),
                self.steps,
                self.samples,
                self.tol_mm,
                _NO_CENTERS,
                _NO_RADII,
                0.0,
                self.threads,
                bounded=self.bounded,
            )
            return q, tip, err, status, {"workspace_gap_mm": gap, "polished": polished.view(np.bool_)}
        if self.criterion is not None:
            assert self.robot is not None
            q, tip, err, status = native.solve_search(
                self.robot,
                targets,
                reference,
                self.criterion,
                self.samples,
                self.tol_mm,
                tracking,
                self.threads,
                bounded=self.bounded,
            )
            return q, tip, err, status, {}
        q, tip, err, status = _core.solve_short_closest(
            self._model, targets, reference, self.tol_mm, tracking, self.threads
        )
        return q, tip, err, status, {}

    def one(self, point: Array, reference: Array | None) -> IKResult:
        """One target ``point (3,)`` mm (base frame, finite float64): the 0-d result ``snakeik.solve`` gives.

        ``reference``: rows from :meth:`reference_rows` (one row), or None for the bound one.  The core's
        one-target function -- the one every row of a batch calls -- with fewer arrays crossing into and out
        of the extension than a batch of one (``q``, ``tip`` and ``error_mm`` are views of one array).
        """
        if reference is None:
            ref, tracking = self.reference, self.tracking
        else:
            ref, tracking = reference, True
        n = self.n
        row = ref[0]  # (n,): a row of a C-contiguous (1, n) array
        if not point.flags.c_contiguous:  # e.g. a strided view: the core reads 3 consecutive doubles
            point = np.ascontiguousarray(point)
        if self.long and self.criterion is not None:  # another criterion or samples: a batch of one
            q, tip2, err, status_arr, more = self.solve(point.reshape(1, 3), ref, tracking)
            values = np.concatenate([q[0], tip2[0], err, more["workspace_gap_mm"]])
            status, polished = int(status_arr[0]), bool(more["polished"][0])
            tip = values[n : n + 3]
            extras = {
                "nearest_point": tip.copy(),
                "workspace_gap_mm": values[n + 4, ...],
                "polished": SCALAR_TRUE if polished else SCALAR_FALSE,
            }
        elif self.long:
            values, status, polished = _core.solve_long_one(
                self._model, point, row, self.tol_mm, self.steps, self.bounded
            )
            tip = values[n : n + 3]
            extras = {
                "nearest_point": tip.copy(),
                "workspace_gap_mm": values[n + 4, ...],
                "polished": SCALAR_TRUE if polished else SCALAR_FALSE,
            }
        elif self.criterion is not None:  # the search: a batch of one (the function every row calls)
            q, tip2, err, status_arr, _ = self.solve(point.reshape(1, 3), ref, tracking)
            values = np.concatenate([q[0], tip2[0], err])
            status = int(status_arr[0])
            tip = values[n : n + 3]
            extras = {"nearest_point": tip.copy()}
        else:
            values, status = _core.solve_short_one(self._model, point, row, self.tol_mm, tracking)
            tip = values[n : n + 3]
            extras = {"nearest_point": tip.copy()}
        reached = status == _REACHED  # shared read-only 0-d fields where they can be
        return IKResult.trusted(
            values[:n],
            tip,
            values[n + 3, ...],
            SCALAR_TRUE if reached else SCALAR_FALSE,
            SCALAR_STATUS[status],
            SCALAR_ONE,
            "exact",
            self.tol_mm,
            MappingProxyType(extras),
        )
