"""The exact, complete IK solver for 2- and 4-link lead modules (``method="exact"``).

:func:`solve_exact` picks one solution per target; :func:`self_motion` returns the
whole solution family and :func:`feasible_theta1_intervals` its exact feasible
theta1 intervals.  Modules: ``solver`` (the API), ``search`` (the candidate search
of the batch path), ``branch`` (the branch geometry, written once as templates),
``specialize`` (compiles their float versions), ``batch`` and ``scalar`` (the array
and single-target shapes), ``family`` (the self-motion family), ``limits`` (joint
limits), ``model`` (the supported form and its constants).  Derivation:
``docs/exact_solver.md``.
"""

from snakeik.ik.exact.family import SelfMotion, feasible_theta1_intervals, self_motion
from snakeik.ik.exact.solver import solve_exact

__all__ = ["SelfMotion", "feasible_theta1_intervals", "self_motion", "solve_exact"]
