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
from snakeik.ik.result import IKResult, Status
from snakeik.model.robot import Robot, check_robot
from snakeik.model.validate import as_points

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
        from snakeik.ik.exact.core_call import CoreCall  # the solver modules load on first use

        self._core = CoreCall.setup(self.robot.at_origin(), probe.method, self.options)

    def __call__(self, targets: ArrayLike, *, reference: ArrayLike | None = None) -> IKResult:
        """Solve ``targets (..., 3)`` mm (world frame); ``reference (n,)`` or ``(..., n)`` rad overrides the
        bound one.  Returns what ``snakeik.solve(robot, targets, method, **options)`` returns."""
        core = self._core
        if core is None:
            opts = self.options if reference is None else {**self.options, "reference": reference}
            return solve(self.robot, targets, self.method, **opts)
        pts = as_points(targets, "targets")
        robot = self.robot
        identity = robot._base_is_identity
        if pts.ndim == 1:  # one target: the 0-d result, built directly
            local = pts if identity else points_to_base(pts, robot.base_pose)
            ref = None if reference is None else core.reference_rows(reference, (), 1)
            one = core.one(local, ref)
            return one if identity else _to_world(one, robot)
        lead = pts.shape[:-1]
        rows = pts.reshape(-1, 3)
        if not identity:
            rows = points_to_base(rows, robot.base_pose)
        if reference is None:
            ref, tracking = core.reference, core.tracking
        else:
            ref, tracking = core.reference_rows(reference, lead, rows.shape[0]), True
        q, tip, err, status, extras = core.solve(rows, ref, tracking)
        if not identity:
            tip = points_to_world(tip, robot.base_pose)
        res = IKResult(
            q=q,
            tip=tip,
            error_mm=err,
            success=status == _REACHED,
            status=status,
            iterations=np.ones(q.shape[0], dtype=np.int64),
            method="exact",
            tolerance_mm=core.tol_mm,
            extras={"nearest_point": tip.copy(), **extras},
        )
        return res if res.shape == lead else res.reshape(lead)

    def __repr__(self) -> str:
        opts = "".join(f", {k}={v!r}" for k, v in self.options.items())
        return f"Solver({self.robot.name!r}, method={self.method_name!r}{opts})"


def _to_world(res: IKResult, robot: Robot) -> IKResult:
    """A base-frame one-target result with ``tip`` and ``nearest_point`` in the world frame."""
    tip = points_to_world(res.tip, robot.base_pose)
    extras = dict(res.extras)
    extras["nearest_point"] = tip.copy()
    return IKResult.trusted(
        res.q,
        tip,
        res.error_mm,
        res.success,
        res.status,
        res.iterations,
        res.method,
        res.tolerance_mm,
        MappingProxyType(extras),
    )


def _probe_target(robot: Robot) -> Array:
    """The tip of the zero configuration (reachable for every method's supported robots)."""
    from snakeik.model.kinematics import fk

    return fk(robot, np.zeros(robot.n))
