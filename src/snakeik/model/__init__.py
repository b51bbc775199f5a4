"""The robot model: the :class:`Robot` dataclass, presets, DH kinematics, validation, tolerances.

Submodules: :mod:`~snakeik.model.robot`, :mod:`~snakeik.model.presets`,
:mod:`~snakeik.model.kinematics` (FK, frames, Jacobian), :mod:`~snakeik.model.angles`,
:mod:`~snakeik.model.geometry` (distance geometry), :mod:`~snakeik.model.validate`,
:mod:`~snakeik.model.tolerances`, :mod:`~snakeik.model.files`, :mod:`~snakeik.model.mass`
(the documented mass model), and the interop files: :mod:`~snakeik.model.urdf`,
:mod:`~snakeik.model.mjcf` (export), :mod:`~snakeik.model.urdf_import` (:func:`from_urdf`),
:mod:`~snakeik.model.interop` (what they share).  numpy and the standard library only.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from snakeik._lazy import lazy_submodules
from snakeik.model.kinematics import fk, fk_frames, fk_joints, jacobian, link_transforms
from snakeik.model.presets import preset, presets
from snakeik.model.robot import Robot, register_writer

if TYPE_CHECKING:  # imported on first access (see __getattr__ below)
    from snakeik.model.mass import LinkInertials, MassModel, link_inertials

__all__ = [
    "LinkInertials",
    "MassModel",
    "Robot",
    "fk",
    "fk_frames",
    "fk_joints",
    "from_urdf",
    "jacobian",
    "link_inertials",
    "link_transforms",
    "preset",
    "presets",
]


def from_urdf(
    source: str | bytes | Path, base_link: str | None = None, tip_link: str | None = None, **options: Any
) -> Robot:
    """A :class:`Robot` from the serial chain ``base_link -> tip_link`` of a URDF (file or text).

    The full reference is :func:`snakeik.model.urdf_import.from_urdf` (``options``:
    ``insertion``, ``links_per_module``, ``name``); the XML parser is imported on first use.

    Parameters
    ----------
    source : str, bytes or Path
        A URDF file path, or the URDF text (holding ``<`` or a newline).
    base_link, tip_link : str, optional
        Ends of the chain (default the root link and the end of an unbranched chain).
    **options
        Passed on.

    Returns
    -------
    Robot
    """
    from snakeik.model.urdf_import import from_urdf as _from_urdf

    return _from_urdf(source, base_link, tip_link, **options)


# The writers behind Robot.to_urdf / Robot.to_mjcf.  They are wired here, in the package that stands
# above robot.py and the writers, because the writers import robot.py: robot.py names none of them,
# and the XML code is imported on the first export.
def _to_urdf(robot: Robot, path: str | Path | None = None, **options: Any) -> str:
    from snakeik.model.urdf import to_urdf

    return to_urdf(robot, path, **options)


def _to_mjcf(robot: Robot, path: str | Path | None = None, **options: Any) -> str:
    from snakeik.model.mjcf import to_mjcf

    return to_mjcf(robot, path, **options)


register_writer("urdf", _to_urdf)
register_writer("mjcf", _to_mjcf)


__getattr__, __dir__ = lazy_submodules(
    __name__,
    (
        "robot",
        "presets",
        "kinematics",
        "angles",
        "geometry",
        "validate",
        "tolerances",
        "files",
        "mass",
        "actuator",
        "interop",
        "urdf",
        "mjcf",
        "urdf_import",
    ),
    {"LinkInertials": "mass", "MassModel": "mass", "link_inertials": "mass"},
)
