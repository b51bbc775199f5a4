"""Follow-the-lead motion of a whole snake on the insertion stage (the paper's future work).

A snake of ``N`` identical modules (``2N`` links) sits on the translational stage, which moves
it along the base X axis; the *lead* is the distal module(s).  One module per job, in the order
of the pipeline:

* :mod:`~snakeik.motion.follow.shift` -- the modules: their length, the shift of angles one
  module towards the base, joint interpolation;
* :mod:`~snakeik.motion.follow.lead` -- the lead: its reachable set, its next via-point, its IK;
* :mod:`~snakeik.motion.follow.plan` -- :func:`plan_follow` -> :class:`FollowPlan`;
* :mod:`~snakeik.motion.follow.metrics` -- :func:`follow_metrics` -> :class:`FollowMetrics`;
* :mod:`~snakeik.motion.follow.scene` -- :func:`load_follow_scene` -> :class:`FollowScene` (a lumen).

The names below are the public ones; see ``docs/follow_the_lead.md``.  Lengths in mm, angles in rad.
"""

from snakeik.motion.follow.metrics import CollisionEvent, FollowMetrics, follow_metrics
from snakeik.motion.follow.plan import (
    INTERPOLATIONS,
    LEAD_CHORD_FRACTION,
    LEAD_METHODS,
    FollowPlan,
    plan_follow,
)
from snakeik.motion.follow.scene import FollowScene, load_follow_scene
from snakeik.motion.follow.shift import interpolate_states, module_length, shift_modules

__all__ = [
    "INTERPOLATIONS",
    "LEAD_CHORD_FRACTION",
    "LEAD_METHODS",
    "CollisionEvent",
    "FollowMetrics",
    "FollowPlan",
    "FollowScene",
    "follow_metrics",
    "interpolate_states",
    "load_follow_scene",
    "module_length",
    "plan_follow",
    "shift_modules",
]
