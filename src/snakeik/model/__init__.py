"""The robot model: the :class:`Robot` dataclass, presets, DH kinematics, validation, tolerances.

Submodules: :mod:`~snakeik.model.robot`, :mod:`~snakeik.model.presets`,
:mod:`~snakeik.model.kinematics` (FK, frames, Jacobian), :mod:`~snakeik.model.angles`,
:mod:`~snakeik.model.geometry` (distance geometry), :mod:`~snakeik.model.validate`,
:mod:`~snakeik.model.tolerances`, :mod:`~snakeik.model.files`.  numpy only.
"""

from snakeik._lazy import lazy_submodules
from snakeik.model.kinematics import fk, fk_frames, fk_joints, jacobian, link_transforms
from snakeik.model.presets import preset, presets
from snakeik.model.robot import Robot

__all__ = ["Robot", "fk", "fk_frames", "fk_joints", "jacobian", "link_transforms", "preset", "presets"]

__getattr__, __dir__ = lazy_submodules(
    __name__, ("robot", "presets", "kinematics", "angles", "geometry", "validate", "tolerances", "files")
)
