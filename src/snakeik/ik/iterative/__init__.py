"""Iterative IK baselines on one batched driver: J-transpose, DLS, SVD-DLS, CCD, FABRIK."""

from snakeik.ik.iterative.ccd import solve_ccd
from snakeik.ik.iterative.fabrik import solve_fabrik
from snakeik.ik.iterative.jacobian import solve_dls, solve_jacobian_transpose, solve_svd_dls

__all__ = ["solve_ccd", "solve_dls", "solve_fabrik", "solve_jacobian_transpose", "solve_svd_dls"]
