"""The exact, complete IK solver for 2- and 4-link lead modules (``method="exact"``).

:func:`solve_exact` picks one solution per target; :func:`self_motion` returns the
whole solution family and :func:`feasible_theta1_intervals` its exact feasible
theta1 intervals.  Criterion ``"closest"`` on full-turn joint ranges without samples
(2-, 4- and 2n-link modules) is solved by the compiled core :mod:`snakeik._core`
(``cpp/src/exact_short.cpp``, ``exact_long.cpp``), one target at a time and a batch as a
loop over it; numpy serves the other criteria, samples, binding joint limits, the
Newton polish of typed twists (2, 4 links) and the clearances of obstacles.

Modules: ``solver`` (the API; ``solve_exact_single`` for one target), ``options`` (the
options, parsed once), ``native`` and ``core_call`` (the calls into the core;
``core_call.CoreCall`` with the options fixed), ``search`` (the numpy candidate search),
``branch`` (the branch geometry for numpy arrays), ``batch`` (the array pieces),
``family`` (the self-motion family), ``limits`` (joint limits), ``model`` (the supported
form and its constants), ``long*`` (modules of 2n >= 6 links).  Derivation:
``docs/exact_solver.md``, ``docs/long_modules.md``.
"""

from snakeik.ik.exact.family import SelfMotion, feasible_theta1_intervals, self_motion
from snakeik.ik.exact.solver import solve_exact

__all__ = ["SelfMotion", "feasible_theta1_intervals", "self_motion", "solve_exact"]
