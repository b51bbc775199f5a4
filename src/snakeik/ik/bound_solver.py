"""A solver bound to one robot, method and options, for loops: :class:`Solver`.

``snakeik.solve(robot, targets, method, **options)`` checks the robot against the method and parses
the options on every call; in a loop (a teleoperation tick, a path, a sweep) that is the same work each
time.  ``Solver(robot, method, **options)`` does it once; calling it with targets returns what
``snakeik.solve`` returns for the same input.  For the exact solver with criterion ``"closest"`` (the
default) on a 2- or 4-link module, a call goes straight to the compiled core: the targets (and a
per-call reference) are validated, nothing else.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.frames import points_to_base, points_to_world
from snakeik.ik.registry import solve
from snakeik.ik.result import SCALAR_ONE, IKResult, Status
from snakeik.model.robot import Robot, check_robot
from snakeik.model.validate import as_joints, as_points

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
        from snakeik.ik.exact.native import solve_closest

        q, tip, err, status = solve_closest(robot, rows, ref, native.tol_mm, tracking)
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

    __slots__ = ("m", "reference", "tol_mm", "tracking")

    def __init__(self, m: Any, reference: Array, tol_mm: float, tracking: bool) -> None:
        self.m = m
        self.reference = reference
        self.tol_mm = tol_mm
        self.tracking = tracking


def _probe_target(robot: Robot) -> Array:
    """The tip of the zero configuration (reachable for every method's supported robots)."""
    from snakeik.model.kinematics import fk

    return fk(robot, np.zeros(robot.n))


def _native_setup(robot: Robot, method: str, options: dict[str, Any]) -> _Native | None:
    """The core's fixed inputs when it answers these options (see snakeik.ik.exact.native.handles)."""
    if method != "exact" or robot.n not in (2, 4):
        return None
    from snakeik.ik.exact.model import exact_model
    from snakeik.ik.exact.native import handles
    from snakeik.ik.exact.solver import parse_options

    m = exact_model(robot)
    if options.get("steps") is not None:
        return None
    opts = parse_options(m, 1, **{k: v for k, v in options.items() if k != "steps"})
    if not (handles(m, opts) and m.nominal and not m.wide):
        return None
    ref = np.ascontiguousarray(opts.reference[:1])
    return _Native(m, ref, opts.tol_mm, opts.tracking)


def _reference_rows(native: _Native, reference: ArrayLike, lead: tuple[int, ...], count: int) -> Array:
    """A per-call reference as reduced rows ``(1, n)`` or ``(count, n)``, its shape checked."""
    from snakeik.ik.exact.solver import reduce_reference

    m = native.m
    ref = as_joints(reference, m.n, "reference")
    if ref.ndim == 1:
        rows = ref.reshape(1, m.n)
    elif ref.shape[:-1] == lead:
        rows = ref.reshape(count, m.n)
    else:
        raise ValueError(
            f"reference must have shape ({m.n},) or the targets' leading shape {lead} + ({m.n},), "
            f"got shape {ref.shape}"
        )
    return reduce_reference(m, rows)
