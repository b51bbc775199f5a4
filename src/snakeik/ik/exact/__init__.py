"""The exact, complete IK solver for 2- and 4-link lead modules (``method="exact"``).

:func:`solve_exact` picks one solution per target; :func:`self_motion` returns the
whole solution family and :func:`feasible_theta1_intervals` its exact feasible
theta1 intervals.  Derivation: ``docs/exact_solver.md``.
"""

from snakeik.ik.exact.family import SelfMotion, feasible_theta1_intervals, self_motion
from snakeik.ik.exact.solver import solve_exact

__all__ = ["SelfMotion", "feasible_theta1_intervals", "self_motion", "solve_exact"]
