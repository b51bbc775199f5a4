"""Export a :class:`~snakeik.model.robot.Robot` to URDF (ROS), SI units.

The tree, the names and the frames are those of :mod:`snakeik.model.interop`: a root link
``world`` (snakeik's world frame), the prismatic joint ``insertion`` (origin ``robot.base``,
axis X) to ``base_link`` (DH frame 0), revolute ``joint1`` ... ``jointN`` (axis z of each
link frame; a full-turn joint is ``revolute`` with limits ``[-pi, pi]``, never ``continuous``)
to ``link1`` ... ``linkN``, and the fixed joint ``tip_joint`` to the link ``tip`` (DH frame N).
Each link collides and looks like the safety code's capsule: a cylinder of the link radius
along the segment between consecutive joint origins plus a sphere at each end.  Inertials come
from :func:`snakeik.model.mass.link_inertials`.  Standard library and numpy only.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from snakeik.model.files import atomic_write
from snakeik.model.interop import (
    INSERTION_EFFORT_N,
    INSERTION_VELOCITY_M_S,
    ExportChain,
    check_masses,
    export_chain,
    header,
    is_zero_length,
    num,
    nums,
    rpy_of,
    segment_of,
    xml_text,
)
from snakeik.model.mass import MassModel
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LINK_RADIUS_MM

__all__ = ["to_urdf"]

_IDENTITY = np.eye(4)


def _origin(parent: ET.Element, pose: np.ndarray) -> None:
    ET.SubElement(parent, "origin", xyz=nums(pose[:3, 3]), rpy=nums(rpy_of(pose[:3, :3])))


def _z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation whose z column is the unit vector ``direction`` (URDF cylinders lie along z)."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _shapes(link: ET.Element, tag: str, end: np.ndarray, length: float, radius: float) -> None:
    """Cylinder along the segment ``0 -> end`` and a sphere at each end (one sphere if zero length)."""
    centres = [np.zeros(3)] if is_zero_length(length) else [np.zeros(3), end]
    if not is_zero_length(length):
        el = ET.SubElement(link, tag, name=f"{link.get('name')}_tube")
        pose = np.eye(4)
        pose[:3, :3] = _z_to(end)
        pose[:3, 3] = 0.5 * end
        _origin(el, pose)
        ET.SubElement(ET.SubElement(el, "geometry"), "cylinder", radius=num(radius), length=num(length))
        if tag == "visual":
            ET.SubElement(el, "material", name="snakeik_link")
    for k, centre in enumerate(centres):
        el = ET.SubElement(link, tag, name=f"{link.get('name')}_cap{k}")
        ET.SubElement(el, "origin", xyz=nums(centre), rpy="0 0 0")
        ET.SubElement(ET.SubElement(el, "geometry"), "sphere", radius=num(radius))
        if tag == "visual":
            ET.SubElement(el, "material", name="snakeik_link")


def _inertial(link: ET.Element, mass_kg: float, com_m: np.ndarray, inertia: np.ndarray) -> None:
    el = ET.SubElement(link, "inertial")
    ET.SubElement(el, "origin", xyz=nums(com_m), rpy="0 0 0")
    ET.SubElement(el, "mass", value=num(mass_kg))
    ET.SubElement(
        el,
        "inertia",
        ixx=num(inertia[0, 0]),
        ixy=num(inertia[0, 1]),
        ixz=num(inertia[0, 2]),
        iyy=num(inertia[1, 1]),
        iyz=num(inertia[1, 2]),
        izz=num(inertia[2, 2]),
    )


def _joint(root: ET.Element, name: str, kind: str, parent: str, child: str, pose: np.ndarray) -> ET.Element:
    el = ET.SubElement(root, "joint", name=name, type=kind)
    ET.SubElement(el, "parent", link=parent)
    ET.SubElement(el, "child", link=child)
    _origin(el, pose)
    return el


def urdf_element(robot: Robot, chain: ExportChain) -> ET.Element:
    """The ``<robot>`` element of :func:`to_urdf` (for callers that edit the tree)."""
    root = ET.Element("robot", name=xml_text(robot.name))
    mat = ET.SubElement(root, "material", name="snakeik_link")
    ET.SubElement(mat, "color", rgba="0.75 0.75 0.8 1")
    ET.SubElement(root, "link", name="world")
    ins = _joint(root, "insertion", "prismatic", "world", "base_link", chain.base)
    ET.SubElement(ins, "axis", xyz="1 0 0")
    ET.SubElement(
        ins,
        "limit",
        lower=num(chain.travel_m[0]),
        upper=num(chain.travel_m[1]),
        effort=num(INSERTION_EFFORT_N),
        velocity=num(INSERTION_VELOCITY_M_S),
    )
    base = ET.SubElement(root, "link", name="base_link")
    # the carriage: a small solid sphere of the link radius at the stage frame's origin
    r = chain.link_radius_m
    _inertial(base, chain.carriage_kg, np.zeros(3), np.eye(3) * 0.4 * chain.carriage_kg * r * r)
    parent, pose = "base_link", _IDENTITY
    drive = chain.drive
    for i in range(chain.n):
        name = f"link{i + 1}"
        el = _joint(root, f"joint{i + 1}", "revolute", parent, name, pose)
        ET.SubElement(el, "axis", xyz="0 0 1")
        ET.SubElement(
            el,
            "limit",
            lower=num(chain.limits[i, 0]),
            upper=num(chain.limits[i, 1]),
            effort=num(drive.effort_nm),
            velocity=num(drive.velocity_rad_s),
        )
        link = ET.SubElement(root, "link", name=name)
        _inertial(link, float(chain.inertials.mass_kg[i]), chain.com_m[i], chain.inertia_kg_m2[i])
        end, length = segment_of(chain.offsets[i])
        _shapes(link, "visual", end, length, r)
        _shapes(link, "collision", end, length, r)
        parent, pose = name, chain.offsets[i]
    _joint(root, "tip_joint", "fixed", parent, "tip", pose)
    ET.SubElement(root, "link", name="tip")
    return root


def to_urdf(
    robot: Robot,
    path: str | Path | None = None,
    *,
    mass: MassModel | None = None,
    actuator: object | None = None,
    link_radius: float = LINK_RADIUS_MM,
) -> str:
    """The robot as a URDF document (SI units); written to ``path`` (atomically) when given.

    Parameters
    ----------
    robot : Robot
        Any snakeik robot: presets, :meth:`Robot.from_modules`, custom DH with ``d``,
        ``theta_offset``, ``limits``, ``base`` and an insertion stage.
    path : str or Path, optional
        File to write (the text is returned either way).
    mass : MassModel, optional
        Mass parameters of the inertials (default :class:`~snakeik.model.mass.MassModel`).
    actuator : ActuatorLike, optional
        Gives each revolute joint's ``effort`` (``effort_limit_nm``) and ``velocity``
        (``velocity_limit_rad_s``) limits, e.g.
        :class:`snakeik.model.actuator.ActuatorModel`.  Without one the documented generic
        servo of :mod:`snakeik.model.interop` is written (10 N·m, 10 rad/s).
    link_radius : float
        Radius of each link's cylinder and end spheres, mm (default the collision checker's
        :data:`~snakeik.model.tolerances.LINK_RADIUS_MM`).

    Returns
    -------
    str
        The URDF document.

    Raises
    ------
    TypeError, ValueError
        Naming the argument (not a Robot, a bad actuator figure, a massless link).
    OSError
        If writing ``path`` fails (an existing file is left as it was).

    Examples
    --------
    >>> import snakeik
    >>> text = snakeik.preset("paper-2link").to_urdf()
    >>> '<joint name="joint2" type="revolute">' in text
    True
    """
    chain = export_chain(robot, mass=mass, actuator=actuator, link_radius=link_radius)
    check_masses(chain)
    root = urdf_element(robot, chain)
    ET.indent(root, space="  ")
    text = '<?xml version="1.0"?>\n' + header(robot, "URDF") + ET.tostring(root, encoding="unicode") + "\n"
    if path is not None:
        atomic_write(path, text)
    return text
