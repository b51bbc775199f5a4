"""The paper's virtual-point IK (Omisore et al. 2017, Eqs. 1-15, 17): ``method="paper"``.

Named for the method, not the paper, so that it is not confused with
:mod:`snakeik.paper` (the reproduction of the paper's experiments).
"""

from snakeik.ik.virtual_points.solver import solve_paper

__all__ = ["solve_paper"]
