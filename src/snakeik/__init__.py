"""snakeik: kinematics of modular snake-like surgical robots.

Start with::

    import snakeik
    robot = snakeik.preset("paper-4link")
    tip = snakeik.fk(robot, [0.3, -0.2, 0.5, 0.1])          # (3,) mm
    res = snakeik.solve(robot, tip, method="exact")        # IKResult

Units: millimetres and radians throughout.

The library is laid out by what each part holds (see ``docs/architecture.md``):
:mod:`snakeik.model` (robot, presets, kinematics), :mod:`snakeik.safety` (obstacles,
scenes, collisions), :mod:`snakeik.ik` (registry, results, one subpackage per method
family, collision avoidance), :mod:`snakeik.motion` (paths, follow-the-lead) and
:mod:`snakeik.paper` (the reproduction of Omisore et al. 2017, which the library
never imports).  Every subpackage is an attribute of ``snakeik``, imported on
first access.
"""

from typing import TYPE_CHECKING

from snakeik._lazy import lazy_submodules
from snakeik._version import __version__
from snakeik.ik.registry import methods, register_method, solve
from snakeik.ik.result import IKResult, Status
from snakeik.model.kinematics import fk, fk_frames, fk_joints, jacobian, link_transforms
from snakeik.model.presets import preset, presets
from snakeik.model.robot import Robot
from snakeik.safety.obstacles import Spheres

if TYPE_CHECKING:  # imported on first access (see __getattr__ below)
    from snakeik.ik.tracking import PathSolution, solve_path

__all__ = [
    "IKResult",
    "PathSolution",
    "Robot",
    "Spheres",
    "Status",
    "__version__",
    "fk",
    "fk_frames",
    "fk_joints",
    "jacobian",
    "link_transforms",
    "methods",
    "preset",
    "presets",
    "register_method",
    "solve",
    "solve_path",
]

#: Subpackages reachable as ``snakeik.<name>`` without an explicit import.
SUBPACKAGES = (
    "model",
    "ik",
    "safety",
    "motion",
    "dynamics",
    "sim",
    "viewer",
    "sweep",
    "paper",
    "cli",
    "plotting",
)

__getattr__, __dir__ = lazy_submodules(
    __name__, SUBPACKAGES, {"PathSolution": "ik.tracking", "solve_path": "ik.tracking"}
)
