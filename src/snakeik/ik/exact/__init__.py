"""The exact, complete IK solver for 2- and 4-link lead modules (``method="exact"``).

:func:`solve_exact` picks one solution per target; :func:`self_motion` returns the
whole solution family and :func:`feasible_theta1_intervals` its exact feasible
theta1 intervals.  The solver runs in the compiled core :mod:`snakeik._core`, one target at
a time and a batch as a loop over it: 2 and 4 links every criterion, samples and joint limits
(``cpp/src/exact_short.cpp``, ``exact_search.cpp``), 2n links criterion ``"closest"`` on
full-turn ranges (``exact_long.cpp``; its other options are numpy, ``long.py``); numpy serves
the self-motion family, the Newton polish of typed twists (2, 4 links) and the clearances of
obstacles reported with an answer.

Modules: ``solver`` (the API; ``solve_exact_single`` for one target), ``options`` (the
options, parsed once), ``native`` and ``core_call`` (the calls into the core;
``core_call.CoreCall`` with the options fixed), ``branch`` (the branch geometry for numpy
arrays), ``batch`` (the array pieces), ``family`` (the self-motion family), ``model`` (the
supported form and its constants), ``long*`` (modules of 2n >= 6 links).  Derivation:
``docs/exact_solver.md``, ``docs/long_modules.md``.
"""

from snakeik.ik.exact.family import SelfMotion, feasible_theta1_intervals, self_motion
from snakeik.ik.exact.solver import solve_exact

__all__ = ["SelfMotion", "feasible_theta1_intervals", "self_motion", "solve_exact"]
