"""Inverse kinematics: the method registry, :class:`IKResult`, one subpackage per family.

* :mod:`~snakeik.ik.registry` -- :func:`solve`, :func:`methods`, :func:`register_method`;
* :mod:`~snakeik.ik.result` -- :class:`IKResult` and :class:`Status`;
* :mod:`~snakeik.ik.exact` -- the exact, complete solver for 2- and 4-link modules;
* :mod:`~snakeik.ik.virtual_points` -- the paper's virtual-point method (``method="paper"``);
* :mod:`~snakeik.ik.iterative` -- J-transpose, DLS, SVD-DLS, CCD, FABRIK;
* :mod:`~snakeik.ik.redundancy` -- criteria that pick one member of a self-motion family.
"""

from snakeik._lazy import lazy_submodules
from snakeik.ik.registry import methods, register_method, solve
from snakeik.ik.result import IKResult, Status

__all__ = ["IKResult", "Status", "methods", "register_method", "solve"]

__getattr__, __dir__ = lazy_submodules(
    __name__, ("registry", "result", "exact", "virtual_points", "iterative", "redundancy")
)
