"""Inverse kinematics: the method registry, :class:`IKResult`, one subpackage per family.

* :mod:`~snakeik.ik.registry` -- :func:`solve`, :func:`methods`, :func:`register_method`;
* :mod:`~snakeik.ik.bound_solver` -- :class:`Solver`: ``solve`` bound to one robot, method and options;
* :mod:`~snakeik.ik.result` -- :class:`IKResult` and :class:`Status`;
* :mod:`~snakeik.ik.exact` -- the exact, complete solver for 2- and 4-link modules;
* :mod:`~snakeik.ik.virtual_points` -- the paper's virtual-point method (``method="paper"``);
* :mod:`~snakeik.ik.iterative` -- J-transpose, DLS, SVD-DLS, CCD, FABRIK;
* :mod:`~snakeik.ik.redundancy` -- criteria that pick one member of a self-motion family;
* :mod:`~snakeik.ik.avoidance` -- collision avoidance: the solutions that keep the links off obstacles.
"""

from snakeik._lazy import lazy_submodules
from snakeik.ik.bound_solver import Solver
from snakeik.ik.registry import describe_methods, method_info, methods, register_method, solve, specs
from snakeik.ik.result import IKResult, Status
from snakeik.ik.spec import MethodSpec, OptionSpec

__all__ = [
    "IKResult",
    "MethodSpec",
    "OptionSpec",
    "Solver",
    "Status",
    "describe_methods",
    "method_info",
    "methods",
    "register_method",
    "solve",
    "specs",
]

__getattr__, __dir__ = lazy_submodules(
    __name__,
    (
        "registry",
        "bound_solver",
        "result",
        "spec",
        "catalogue",
        "frames",
        "exact",
        "virtual_points",
        "iterative",
        "redundancy",
        "avoidance",
    ),
)
