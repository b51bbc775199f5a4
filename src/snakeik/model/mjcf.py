"""Export a :class:`~snakeik.model.robot.Robot` to MJCF (MuJoCo), SI units.

Same tree, names and frames as the URDF (:mod:`snakeik.model.interop`), as nested bodies:
``base_link`` (placed at ``robot.base @ Tx(insertion)``, with the slide joint ``insertion``
whose ``ref`` is ``robot.insertion``, so the file's initial pose is the robot as given), then
``link1`` ... ``linkN`` with hinge joints ``joint1`` ... ``jointN`` about their z axes, and the
site ``tip`` (DH frame N) in ``linkN``.  The MJCF world frame is snakeik's world frame: the
base transform is written into the bodies; the floor is placed *below* everything the robot
can reach, never under a shifted robot.

Each link is a capsule of the collision checker's radius between consecutive joint origins
(a sphere for a zero-length link).  Links do not collide with each other (snakeik's checker
tests links against obstacles only) but do collide with world geoms: robot geoms have
``contype=2 conaffinity=1``, scenery ``contype=1 conaffinity=2``.

Drives: one MuJoCo ``position`` actuator per joint (named like the joint), gain ``kp``,
damping ``kv``, force range the effort limit, and joint ``armature`` the rotor inertia
reflected through the gearbox (``rotor inertia x 1250²`` for the paper's train): a 1250:1
train makes the armature dominate the links' own inertia, so the joints are stiff and the
time step must resolve the position loop.  Integrator ``implicitfast`` (the actuator damping is
integrated implicitly); time step ``min(1 ms, T_min / 50)`` with ``T_min = 2 pi / max_i
sqrt(kp_i / I_i)`` over the joints, ``I_i`` = armature + the link's own inertia about its axis
(a lower bound of what the joint moves).  Standard library and numpy only.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from snakeik.model.files import atomic_write
from snakeik.model.interop import (
    INSERTION_DAMPING_N_S_PER_M,
    INSERTION_EFFORT_N,
    INSERTION_GAIN_N_PER_M,
    ExportChain,
    check_masses,
    export_chain,
    header,
    is_zero_length,
    num,
    nums,
    quat_of,
    segment_of,
    xml_text,
)
from snakeik.model.mass import MassModel
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LINK_RADIUS_MM

__all__ = ["GRAVITY_M_S2", "MAX_TIMESTEP_S", "STEPS_PER_PERIOD", "auto_timestep", "to_mjcf"]

#: Standard gravity written with ``gravity=True``, m/s² (along world -z).
GRAVITY_M_S2 = 9.80665
#: Largest time step :func:`auto_timestep` picks, s.
MAX_TIMESTEP_S = 1e-3
#: Time steps per period of the fastest joint position loop.
STEPS_PER_PERIOD = 50

_ROBOT_CONTACT = {"contype": "2", "conaffinity": "1"}
_SCENE_CONTACT = {"contype": "1", "conaffinity": "2"}


def _sub(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    """``ET.SubElement`` with attributes as keywords; ``class_`` is written ``class``."""
    return ET.SubElement(parent, tag, {k.rstrip("_"): v for k, v in attrs.items()})


def _nice_floor(dt: float) -> float:
    """The largest of 1, 2, 5 x 10^k not above ``dt``."""
    exp = math.floor(math.log10(dt))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**exp <= dt:
            return m * 10.0**exp
    return 10.0**exp  # pragma: no cover


def auto_timestep(chain: ExportChain) -> float:
    """Time step for the exported model, s (module docstring: ``min(1 ms, T_min / 50)``).

    Parameters
    ----------
    chain : ExportChain
        The exported chain.

    Returns
    -------
    float
        A value of the form 1, 2 or 5 x 10^k s.
    """
    drive = chain.drive
    omega = 0.0
    for i in range(chain.n):
        inertia = drive.armature_kg_m2 + float(chain.inertia_kg_m2[i, 2, 2])
        com = chain.com_m[i]
        inertia += float(chain.inertials.mass_kg[i]) * float(com[0] ** 2 + com[1] ** 2)
        omega = max(omega, math.sqrt(drive.kp_nm_per_rad / inertia))
    moving = chain.carriage_kg + float(chain.inertials.mass_kg.sum())
    omega = max(omega, math.sqrt(INSERTION_GAIN_N_PER_M / moving))
    return _nice_floor(min(MAX_TIMESTEP_S, 2.0 * math.pi / omega / STEPS_PER_PERIOD))


def _pos_quat(el: ET.Element, pose: np.ndarray) -> None:
    el.set("pos", nums(pose[:3, 3]))
    el.set("quat", nums(quat_of(pose[:3, :3])))


def _inertial(body: ET.Element, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    ET.SubElement(
        body,
        "inertial",
        pos=nums(com),
        mass=num(mass),
        fullinertia=nums(
            [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        ),
    )


def _floor_z(robot: Robot, chain: ExportChain) -> tuple[float, np.ndarray, float]:
    """Height (m) of a floor below all the robot can reach, its centre and its half size (m)."""
    base = chain.base
    reach = robot.reach / 1000.0 + 2.0 * chain.link_radius_m
    ends = np.array([base[:3, 3] + s * base[:3, 0] for s in chain.travel_m])
    z = float(ends[:, 2].min()) - reach - 0.01
    centre = ends.mean(axis=0)
    half = float(np.abs(ends[1] - ends[0]).max()) / 2.0 + reach + 0.05
    return z, centre, half


def mjcf_element(
    robot: Robot, chain: ExportChain, *, gravity: bool, timestep: float, floor: bool
) -> ET.Element:
    """The ``<mujoco>`` element of :func:`to_mjcf` (for callers that edit the tree)."""
    root = ET.Element("mujoco", model=xml_text(robot.name))
    _sub(root, "compiler", angle="radian", autolimits="true")
    g = f"0 0 {num(-GRAVITY_M_S2)}" if gravity else "0 0 0"
    _sub(root, "option", timestep=num(timestep), integrator="implicitfast", gravity=g)
    drive = chain.drive
    default = _sub(root, "default")
    link_cls = _sub(default, "default", class_="snakeik_link")
    _sub(link_cls, "geom", rgba="0.75 0.75 0.8 1", **_ROBOT_CONTACT)
    joint_cls = _sub(default, "default", class_="snakeik_joint")
    _sub(joint_cls, "joint", type="hinge", axis="0 0 1", armature=num(drive.armature_kg_m2))
    _sub(
        joint_cls,
        "position",
        kp=num(drive.kp_nm_per_rad),
        kv=num(drive.kv_nm_s_per_rad),
        forcerange=f"{num(-drive.effort_nm)} {num(drive.effort_nm)}",
    )
    world = _sub(root, "worldbody")
    _sub(world, "light", name="top", pos="0 0 1", dir="0 0 -1", directional="true")
    if floor:
        z, centre, half = _floor_z(robot, chain)
        _sub(
            world,
            "geom",
            name="floor",
            type="plane",
            pos=nums([centre[0], centre[1], z]),
            size=nums([half, half, 0.01]),
            rgba="0.9 0.9 0.9 1",
            **_SCENE_CONTACT,
        )
    body = _sub(world, "body", name="base_link")
    start = np.array(chain.base)
    start[:3, 3] += chain.insertion_m * start[:3, 0]  # the body at robot.insertion; ref says so
    _pos_quat(body, start)
    slide = _sub(body, "joint", name="insertion", type="slide", axis="1 0 0", ref=num(chain.insertion_m))
    if all(chain.travel_bounded):
        slide.set("range", nums(chain.travel_m))
    r = chain.link_radius_m
    _inertial(body, chain.carriage_kg, np.zeros(3), np.eye(3) * 0.4 * chain.carriage_kg * r * r)
    pose = np.eye(4)
    for i in range(chain.n):
        body = _sub(body, "body", name=f"link{i + 1}")
        _pos_quat(body, pose)
        _sub(body, "joint", name=f"joint{i + 1}", range=nums(chain.limits[i]), class_="snakeik_joint")
        _inertial(body, float(chain.inertials.mass_kg[i]), chain.com_m[i], chain.inertia_kg_m2[i])
        end, length = segment_of(chain.offsets[i])
        if is_zero_length(length):
            _sub(
                body, "geom", name=f"link{i + 1}", type="sphere", size=num(r), mass="0", class_="snakeik_link"
            )
        else:
            _sub(
                body,
                "geom",
                name=f"link{i + 1}",
                type="capsule",
                size=num(r),
                fromto=nums(np.r_[np.zeros(3), end]),
                mass="0",
                class_="snakeik_link",
            )
        pose = chain.offsets[i]
    tip = _sub(body, "site", name="tip", size=num(r / 2))
    _pos_quat(tip, pose)
    act = _sub(root, "actuator")
    ins = _sub(
        act,
        "position",
        name="insertion",
        joint="insertion",
        kp=num(INSERTION_GAIN_N_PER_M),
        kv=num(INSERTION_DAMPING_N_S_PER_M),
        forcerange=f"{num(-INSERTION_EFFORT_N)} {num(INSERTION_EFFORT_N)}",
    )
    if all(chain.travel_bounded):
        ins.set("ctrlrange", nums(chain.travel_m))
    for i in range(chain.n):
        _sub(
            act,
            "position",
            name=f"joint{i + 1}",
            joint=f"joint{i + 1}",
            ctrlrange=nums(chain.limits[i]),
            class_="snakeik_joint",
        )
    return root


def to_mjcf(
    robot: Robot,
    path: str | Path | None = None,
    *,
    mass: MassModel | None = None,
    actuator: object | None = None,
    gravity: bool = True,
    timestep: float | None = None,
    floor: bool = True,
    link_radius: float = LINK_RADIUS_MM,
) -> str:
    """The robot as an MJCF document (SI units); written to ``path`` (atomically) when given.

    Parameters
    ----------
    robot : Robot
        Any snakeik robot.
    path : str or Path, optional
        File to write (the text is returned either way).
    mass : MassModel, optional
        Mass parameters of the inertials (default :class:`~snakeik.model.mass.MassModel`).
    actuator : ActuatorLike, optional
        Per revolute joint: ``position_gain_nm_per_rad`` (``kp``), ``damping_nm_s_per_rad``
        (``kv``), ``effort_limit_nm`` (force range), and ``reflected_inertia_kg_m2`` (joint
        ``armature``, 0 if absent); e.g. :class:`snakeik.model.actuator.ActuatorModel`.
        Without one, the documented generic servo of :mod:`snakeik.model.interop`
        (kp 100 N·m/rad, armature 0.01 kg·m², critically damped, ±10 N·m).
    gravity : bool
        ``True``: standard gravity along world -z; ``False``: none.
    timestep : float, optional
        Simulation time step, s (default :func:`auto_timestep`).
    floor : bool
        Add a floor plane below everything the robot can reach (default True).
    link_radius : float
        Capsule radius of each link, mm (default the collision checker's).

    Returns
    -------
    str
        The MJCF document.

    Raises
    ------
    TypeError, ValueError
        Naming the argument.
    OSError
        If writing ``path`` fails (an existing file is left as it was).

    Notes
    -----
    MJCF has no joint velocity limit; ``velocity_limit_rad_s`` is written to the URDF only.

    Examples
    --------
    >>> import snakeik
    >>> text = snakeik.preset("paper-2link").to_mjcf(gravity=False)
    >>> '<site name="tip"' in text
    True
    """
    if not isinstance(gravity, (bool, np.bool_)):
        raise TypeError(f"gravity must be True or False, got {gravity!r}")
    if not isinstance(floor, (bool, np.bool_)):
        raise TypeError(f"floor must be True or False, got {floor!r}")
    chain = export_chain(robot, mass=mass, actuator=actuator, link_radius=link_radius)
    check_masses(chain)
    if timestep is None:
        dt = auto_timestep(chain)
    else:
        if isinstance(timestep, (bool, np.bool_)) or not isinstance(timestep, (int, float, np.number)):
            raise TypeError(f"timestep must be a number (s), got {timestep!r}")
        dt = float(timestep)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"timestep must be finite and > 0 s, got {timestep!r}")
    root = mjcf_element(robot, chain, gravity=bool(gravity), timestep=dt, floor=bool(floor))
    ET.indent(root, space="  ")
    extra = (
        f"     MuJoCo: integrator implicitfast, timestep {num(dt)} s, gravity {'on' if gravity else 'off'};\n"
        "     position actuators named like their joints (ctrl = joint value); site 'tip' = snakeik.fk.\n"
    )
    text = (
        '<?xml version="1.0"?>\n'
        + header(robot, "MJCF", extra)
        + ET.tostring(root, encoding="unicode")
        + "\n"
    )
    if path is not None:
        atomic_write(path, text)
    return text
