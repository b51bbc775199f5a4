"""Motion: via-point paths (:mod:`~snakeik.motion.path`), follow-the-lead (:mod:`~snakeik.motion.follow`:
plan, lead, metrics, scenes), curves (:mod:`~snakeik.motion.curves`), and motion in time: time
parametrisation (:mod:`~snakeik.motion.timing`), collision-free planning (:mod:`~snakeik.motion.planning`,
:mod:`~snakeik.motion.cspace`, :mod:`~snakeik.motion.planner_snakeik`, :mod:`~snakeik.motion.planner_ompl`)
and streaming IK for teleoperation (:mod:`~snakeik.motion.teleop`; keeping the tool aimed:
:mod:`~snakeik.motion.aim_teleop`).

``snakeik.motion.plan``, ``Teleop``, ``time_parametrize`` and their result types are attributes of this
package, imported on first access (so ``import snakeik.motion`` stays cheap).
"""

from __future__ import annotations

from snakeik._lazy import lazy_submodules

_SUBMODULES = (
    "path",
    "follow",
    "curves",
    "timing",
    "planning",
    "cspace",
    "planner_snakeik",
    "planner_ompl",
    "teleop",
    "aim_teleop",
    "aim_path",
)
#: Names re-exported from the submodules, imported on first access.
_EXPORTS = {
    "plan": "planning",
    "PlanResult": "planning",
    "Tip": "planning",
    "shortcut": "planning",
    "time_parametrize": "timing",
    "JointLimits": "timing",
    "TimedTrajectory": "timing",
    "Teleop": "teleop",
    "TeleopStatus": "teleop",
    "TeleopStep": "teleop",
    "AimTeleop": "aim_teleop",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_submodules(__name__, _SUBMODULES, _EXPORTS)
