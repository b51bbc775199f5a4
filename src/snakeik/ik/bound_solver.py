"""A solver bound to one robot, method and options, for loops: :class:`Solver`.

``snakeik.solve(robot, targets, method, **options)`` checks the robot against the method and parses
the options on every call; in a loop (a teleoperation tick, a path, a sweep) that is the same work each
time.  ``Solver(robot, method, **options)`` does it once; calling it with targets returns what
``snakeik.solve`` returns for the same input.  For the exact solver with criterion ``"closest"`` (the
default) on full-turn joint ranges -- 2-, 4- and 2n-link modules -- a call goes straight to the compiled
core: the targets (and a per-call reference) are validated, nothing else.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.frames import points_to_base, points_to_world
from snakeik.ik.registry import solve
from snakeik.ik.result import SCALAR_ONE, IKResult, Status, squeeze_one
from snakeik.model.angles import wrap_angle
from snakeik.model.bounds import MAX_THREADS
from snakeik.model.robot import Robot, check_robot
from snakeik.model.validate import as_joints, as_points, check_int

__all__ = ["Solver"]

Array = NDArray[np.float64]

_REACHED = int(Status.REACHED)


class Solver:
    """``snakeik.solve`` with the robot, the method and the options fixed.

    Parameters
    ----------
    robot : Robot
        The chain (base pose and insertion honoured, as by :func:`snakeik.solve`).
    method : str
        A registered method (:func:`snakeik.methods`), default ``"exact"``.
    **options
        The method's options (:func:`snakeik.ik.method_info`), checked here once; ``reference``
        may also be given per call.

    Raises
    ------
    TypeError, ValueError
        As :func:`snakeik.solve` for an unknown method or option, a bad option value, or a robot
        the method cannot solve -- at construction, not at the first call.

    Examples
    --------
    >>> import snakeik
    >>> robot = snakeik.preset("paper-4link")
    >>> ik = snakeik.ik.Solver(robot)
    >>> res = ik([95.978, 20.201, -7.583])
    >>> bool(res.success)
    True
    """

    def __init__(self, robot: Robot, method: str = "exact", **options: Any) -> None:
        self.robot = check_robot(robot)
        self.method = method
        self.options = dict(options)
        # one solve of a reachable target validates robot, method and options exactly as snakeik.solve does
        probe = solve(self.robot, _probe_target(self.robot), method, **options)
        self.method_name = probe.method
        self._native = _native_setup(self.robot, probe.method, self.options)

    def __call__(self, targets: ArrayLike, *, reference: ArrayLike | None = None) -> IKResult:
        """Solve ``targets (..., 3)`` mm (world frame); ``reference (n,)`` or ``(..., n)`` rad overrides the
        bound one.  Returns what ``snakeik.solve(robot, targets, method, **options)`` returns."""
        native = self._native
        if native is None:
            opts = self.options if reference is None else {**self.options, "reference": reference}
            return solve(self.robot, targets, self.method, **opts)
        pts = as_points(targets, "targets")
        lead = pts.shape[:-1]
        rows = pts.reshape(-1, 3)
        robot = self.robot
        if not robot._base_is_identity:
            rows = points_to_base(rows, robot.base_pose)
        if reference is None:
            ref, tracking = native.reference, native.tracking
        else:
            ref = _reference_rows(native, reference, lead, rows.shape[0])
            tracking = True
        if native.long:
            return _long_result(native, robot, rows, ref, lead)
        from snakeik.ik.exact.native import solve_closest

        q, tip, err, status = solve_closest(robot, rows, ref, native.tol_mm, tracking, native.threads)
        if not robot._base_is_identity:
            tip = points_to_world(tip, robot.base_pose)
        if not lead:  # one target: 0-d fields, built directly (the fields are this call's own arrays)
            return IKResult.trusted(
                q[0],
                tip[0],
                err.reshape(()),
                status.reshape(()) == _REACHED,
                status.reshape(()),
                SCALAR_ONE,
                "exact",
                native.tol_mm,
                MappingProxyType({"nearest_point": tip[0].copy()}),
            )
        res = IKResult(
            q=q,
            tip=tip,
            error_mm=err,
            success=status == _REACHED,
            status=status,
            iterations=np.ones(q.shape[0], dtype=np.int64),
            method="exact",
            tolerance_mm=native.tol_mm,
            extras={"nearest_point": tip.copy()},
        )
        return res if res.shape == lead else res.reshape(lead)

    def __repr__(self) -> str:
        opts = "".join(f", {k}={v!r}" for k, v in self.options.items())
        return f"Solver({self.robot.name!r}, method={self.method_name!r}{opts})"


class _Native:
    """What a call into the compiled core needs, fixed at construction."""

    __slots__ = ("long", "m", "n", "reference", "steps", "threads", "tol_mm", "tracking")

    def __init__(
        self,
        m: Any,
        n: int,
        reference: Array,
        tol_mm: float,
        tracking: bool,
        threads: int,
        long: bool = False,
        steps: int = 0,
    ) -> None:
        self.m = m  # ExactModel (2, 4 links) or LongModel (2n links)
        self.n = n
        self.reference = reference
        self.tol_mm = tol_mm
        self.tracking = tracking
        self.long = long
        self.steps = steps
        self.threads = threads


def _long_result(native: _Native, robot: Robot, rows: Array, ref: Array, lead: tuple[int, ...]) -> IKResult:
    """The 2n-link core's answer as ``snakeik.solve`` gives it (extras workspace_gap_mm, polished)."""
    from snakeik.ik.exact.native import solve_long_closest

    q, tip, err, status, gap, polished = solve_long_closest(
        robot, rows, ref, native.tol_mm, native.steps, native.threads
    )
    if not robot._base_is_identity:
        tip = points_to_world(tip, robot.base_pose)
    res = IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=status == _REACHED,
        status=status,
        iterations=np.ones(q.shape[0], dtype=np.int64),
        method="exact",
        tolerance_mm=native.tol_mm,
        extras={"nearest_point": tip.copy(), "workspace_gap_mm": gap, "polished": polished},
    )
    if not lead:
        return squeeze_one(res)
    return res if res.shape == lead else res.reshape(lead)


def _probe_target(robot: Robot) -> Array:
    """The tip of the zero configuration (reachable for every method's supported robots)."""
    from snakeik.model.kinematics import fk

    return fk(robot, np.zeros(robot.n))


def _native_setup(robot: Robot, method: str, options: dict[str, Any]) -> _Native | None:
    """The core's fixed inputs when it answers these options (see snakeik.ik.exact.native.handles):
    method "exact", criterion "closest", full-turn ranges, no samples, no obstacles."""
    if method != "exact":
        return None
    if robot.n in (2, 4):
        from snakeik.ik.exact.model import exact_model
        from snakeik.ik.exact.native import handles
        from snakeik.ik.exact.solver import parse_options

        m = exact_model(robot)
        if options.get("steps") is not None:
            return None
        opts = parse_options(m, 1, **{k: v for k, v in options.items() if k != "steps"})
        if not (handles(m, opts.criterion, opts.samples) and m.nominal and not m.wide) or opts.has_obstacles:
            return None
        return _Native(
            m, m.n, np.ascontiguousarray(opts.reference[:1]), opts.tol_mm, opts.tracking, opts.threads
        )
    from snakeik.ik.exact.model import is_long

    if not is_long(robot):
        return None
    from snakeik.ik.exact import long as lg
    from snakeik.ik.exact import native
    from snakeik.ik.exact.long_model import long_model

    lm = long_model(robot)
    lopts = lg.parse_options(lm, 1, **{k: v for k, v in options.items() if k != "threads"})
    if (
        lopts.criterion != "closest"
        or lopts.samples
        or lopts.has_obstacles
        or not native.long_model(robot).full_turn
    ):
        return None
    ref = np.ascontiguousarray(lopts.reference[:1])
    threads = check_int(options.get("threads", 1), "threads", minimum=0, maximum=MAX_THREADS)
    return _Native(lm, lm.n, ref, lopts.tol_mm, True, threads, long=True, steps=lopts.steps)


def _reference_rows(native: _Native, reference: ArrayLike, lead: tuple[int, ...], count: int) -> Array:
    """A per-call reference as reduced rows ``(1, n)`` or ``(count, n)``, its shape checked."""
    n = native.n
    ref = as_joints(reference, n, "reference")
    if ref.ndim == 1:
        rows = ref.reshape(1, n)
    elif ref.shape[:-1] == lead:
        rows = ref.reshape(count, n)
    else:
        raise ValueError(
            f"reference must have shape ({n},) or the targets' leading shape {lead} + ({n},), "
            f"got shape {ref.shape}"
        )
    if native.long:
        return wrap_angle(rows)
    from snakeik.ik.exact.solver import reduce_reference

    return reduce_reference(native.m, rows)
