"""The paper's settings for the iterative baselines (Comparison section, p. 12).

"a unique value of 1 for both alpha and lambda", "500 as the maximum number of
iterations"; every baseline starts from the default (all-zero) pose, ``q0=None``.
Kept apart from the solvers so that :mod:`snakeik.ik.catalogue` can show the
defaults without importing them.
"""

from __future__ import annotations

__all__ = ["PAPER_DAMPING_MM", "PAPER_GAIN", "PAPER_MAX_ITERATIONS"]

#: Step gain alpha of the Jacobian methods.
PAPER_GAIN = 1.0
#: Damping lambda of DLS and SVD-DLS, mm.
PAPER_DAMPING_MM = 1.0
#: Iterations (steps, sweeps or passes) allowed per target.
PAPER_MAX_ITERATIONS = 500
