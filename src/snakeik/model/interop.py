"""What the URDF and MJCF exports share: the exported chain in SI units, joint drive figures, XML text.

The exported kinematic tree (both formats; see ``docs/interop.md``)::

    world --(insertion: prismatic along base X, origin = robot.base)--> base_link
    base_link --(joint1: revolute about z, origin identity)--> link1
    link{i-1} --(joint{i}: revolute about z, origin D_{i-1})--> link{i}
    link{n} --(tip: fixed, origin D_n)--> tip

with ``D_i = Rz(theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` the constant part of the
paper's Eq. 14.  ``base_link``'s frame is snakeik's DH frame 0 (``fk_frames(robot, q)[..., 0,
:, :]`` = ``robot.base @ Tx(insertion)``), the frame of ``link{i}`` is DH frame ``i - 1``
turned by ``q_i`` about its z axis (the joint's own frame, as URDF requires), and ``tip`` is
DH frame ``n``: the tip's position *and* orientation are snakeik's.  The ``insertion``
joint's value is ``robot.insertion`` (in metres), so snakeik's ``fk(robot.with_insertion(s),
q)`` is the file's tip at joint values ``(s / 1000, q)``.

Lengths are converted from mm to m (``/ 1000``), inertia from kg·mm² to kg·m² (``/ 1e6``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from decimal import Decimal
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from snakeik._version import __version__
from snakeik.model.mass import LinkInertials, MassModel, link_inertials
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LENGTH_EPS_MM, LINK_RADIUS_MM

__all__ = [
    "DEFAULT_ARMATURE_KG_M2",
    "DEFAULT_DAMPING_NM_S_PER_RAD",
    "DEFAULT_EFFORT_NM",
    "DEFAULT_POSITION_GAIN_NM_PER_RAD",
    "DEFAULT_VELOCITY_RAD_S",
    "INSERTION_DAMPING_N_S_PER_M",
    "INSERTION_EFFORT_N",
    "INSERTION_GAIN_N_PER_M",
    "INSERTION_VELOCITY_M_S",
    "MM_PER_M",
    "UNBOUNDED_TRAVEL_M",
    "ActuatorLike",
    "Drive",
    "ExportChain",
    "check_masses",
    "export_chain",
]

Array = NDArray[np.float64]

#: Millimetres per metre: every length in a URDF/MJCF file is snakeik's mm value / 1000.
MM_PER_M = 1000.0

# Written for every revolute joint when no actuator model is given: a generic stiff servo,
# NOT the paper's prototype (pass ``actuator=snakeik.model.actuator.ActuatorModel.default()``
# for that).  The values only have to make URDF's mandatory <limit> honest-looking and the
# MJCF model stable and stiff; docs/interop.md states them.

#: Effort limit of a revolute joint without an actuator model, N·m.
DEFAULT_EFFORT_NM = 10.0
#: Velocity limit of a revolute joint without an actuator model, rad/s.
DEFAULT_VELOCITY_RAD_S = 10.0
#: MuJoCo position-actuator gain ``kp`` without an actuator model, N·m/rad.
DEFAULT_POSITION_GAIN_NM_PER_RAD = 100.0
#: MJCF joint ``armature`` (reflected rotor inertia) without an actuator model, kg·m².
DEFAULT_ARMATURE_KG_M2 = 0.01
#: MuJoCo position-actuator damping ``kv`` without an actuator model, N·m·s/rad: critical
#: damping ``2 sqrt(kp * armature)`` of the default gain against the default armature.
DEFAULT_DAMPING_NM_S_PER_RAD = 2.0 * math.sqrt(DEFAULT_POSITION_GAIN_NM_PER_RAD * DEFAULT_ARMATURE_KG_M2)

#: The insertion stage's drive (the actuator model covers the revolute joints only).
#: Effort limit, N.
INSERTION_EFFORT_N = 50.0
#: Velocity limit, m/s.
INSERTION_VELOCITY_M_S = 0.05
#: Position-actuator gain, N/m.
INSERTION_GAIN_N_PER_M = 2000.0
#: Position-actuator damping, N·s/m.
INSERTION_DAMPING_N_S_PER_M = 60.0
#: Stage travel (m, each side of 0, widened to hold ``robot.insertion``) written for an
#: unbounded side of ``robot.insertion_limits``: URDF requires finite prismatic limits.
UNBOUNDED_TRAVEL_M = 1.0


@runtime_checkable
class ActuatorLike(Protocol):
    """What the exports read from an actuator model (duck-typed; output-side, SI units).

    :class:`snakeik.model.actuator.ActuatorModel` is one.  ``reflected_inertia_kg_m2``
    (the MJCF ``armature``) is optional: without it the armature is 0.
    """

    @property
    def effort_limit_nm(self) -> float: ...  # pragma: no cover

    @property
    def velocity_limit_rad_s(self) -> float: ...  # pragma: no cover

    @property
    def position_gain_nm_per_rad(self) -> float: ...  # pragma: no cover

    @property
    def damping_nm_s_per_rad(self) -> float: ...  # pragma: no cover


@dataclass(frozen=True)
class Drive:
    """Per-joint drive figures written into the files (SI, output side)."""

    effort_nm: float
    velocity_rad_s: float
    kp_nm_per_rad: float
    kv_nm_s_per_rad: float
    armature_kg_m2: float


def _positive(value: object, name: str, allow_zero: bool = False) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"actuator.{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ValueError(f"actuator.{name} must be finite and {'>= 0' if allow_zero else '> 0'}, got {v!r}")
    return v


def drive_of(actuator: object | None) -> Drive:
    """The drive figures of ``actuator`` (see :class:`ActuatorLike`), or the documented defaults.

    Parameters
    ----------
    actuator : ActuatorLike or None
        Output-side limits and gains.

    Returns
    -------
    Drive

    Raises
    ------
    TypeError
        If ``actuator`` lacks one of the attributes, naming it.
    ValueError
        For a non-finite or non-positive figure, naming it.
    """
    if actuator is None:
        return Drive(
            DEFAULT_EFFORT_NM,
            DEFAULT_VELOCITY_RAD_S,
            DEFAULT_POSITION_GAIN_NM_PER_RAD,
            DEFAULT_DAMPING_NM_S_PER_RAD,
            DEFAULT_ARMATURE_KG_M2,
        )
    needed = ("effort_limit_nm", "velocity_limit_rad_s", "position_gain_nm_per_rad", "damping_nm_s_per_rad")
    for name in needed:
        if not hasattr(actuator, name):
            raise TypeError(
                f"actuator must have {', '.join(needed)} (e.g. snakeik.model.actuator.ActuatorModel); "
                f"{type(actuator).__name__} has no {name!r}"
            )
    return Drive(
        effort_nm=_positive(getattr(actuator, "effort_limit_nm"), "effort_limit_nm"),  # noqa: B009
        velocity_rad_s=_positive(getattr(actuator, "velocity_limit_rad_s"), "velocity_limit_rad_s"),  # noqa: B009
        kp_nm_per_rad=_positive(getattr(actuator, "position_gain_nm_per_rad"), "position_gain_nm_per_rad"),  # noqa: B009
        kv_nm_s_per_rad=_positive(getattr(actuator, "damping_nm_s_per_rad"), "damping_nm_s_per_rad", True),  # noqa: B009
        armature_kg_m2=_positive(
            getattr(actuator, "reflected_inertia_kg_m2", 0.0), "reflected_inertia_kg_m2", True
        ),
    )


@dataclass(frozen=True)
class ExportChain:
    """The exported chain in SI units (metres, kg, kg·m²), one entry per revolute joint/link.

    Attributes
    ----------
    base : ndarray, shape (4, 4)
        ``robot.base`` with its translation in m: the ``insertion`` joint's origin in the world.
    insertion_m : float
        ``robot.insertion`` in m (the ``insertion`` joint's value of the robot as given).
    travel_m : ndarray, shape (2,)
        Stage travel written (finite; an unbounded side becomes :data:`UNBOUNDED_TRAVEL_M`).
    travel_bounded : tuple of bool
        Whether each side of ``travel_m`` is the robot's own limit.
    offsets : ndarray, shape (n, 4, 4)
        ``D_i`` in m: the pose of joint ``i + 1``'s frame (``i < n - 1``) or of ``tip``
        (``i = n - 1``) in link ``i + 1``'s frame.
    limits : ndarray, shape (n, 2)
        Revolute joint limits, rad.
    inertials : LinkInertials
        The mass model's figures (mm, kg·mm², DH frame ``i``).
    com_m : ndarray, shape (n, 3)
        Centre of mass of each link in its (joint) frame, m.
    inertia_kg_m2 : ndarray, shape (n, 3, 3)
        Inertia about the centre of mass, axes of the link's (joint) frame, kg·m².
    carriage_kg : float
        Mass written on ``base_link`` (the insertion carriage).
    link_radius_m : float
        Capsule radius of every link, m.
    drive : Drive
        Revolute joint drive figures.
    """

    base: Array
    insertion_m: float
    travel_m: Array
    travel_bounded: tuple[bool, bool]
    offsets: Array
    limits: Array
    inertials: LinkInertials
    com_m: Array
    inertia_kg_m2: Array
    carriage_kg: float
    link_radius_m: float
    drive: Drive

    @property
    def n(self) -> int:
        """Number of revolute joints."""
        return int(self.limits.shape[0])


def dh_offsets_mm(robot: Robot) -> Array:
    """``D_i = Rz(theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` per link, mm, shape (n, 4, 4)."""
    co, so = np.cos(robot.theta_offset), np.sin(robot.theta_offset)
    ca, sa = np.cos(robot.alpha), np.sin(robot.alpha)
    out = np.zeros((robot.n, 4, 4))
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = co, -so * ca, so * sa
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = so, co * ca, -co * sa
    out[:, 2, 1], out[:, 2, 2] = sa, ca
    out[:, 0, 3], out[:, 1, 3], out[:, 2, 3] = robot.a * co, robot.a * so, robot.d
    out[:, 3, 3] = 1.0
    return out


def _check_radius(link_radius: object) -> float:
    if isinstance(link_radius, (bool, np.bool_)) or not isinstance(link_radius, (int, float, np.number)):
        raise TypeError(f"link_radius must be a number (mm), got {link_radius!r}")
    r = float(link_radius)
    if not math.isfinite(r) or r <= 0.0:
        raise ValueError(f"link_radius must be finite and > 0 mm, got {link_radius!r}")
    return r


def _metres_holding(mm: float, side: float) -> float:
    """``mm / 1000`` moved outward (``side`` -1 or +1) by ulps until its text reads back (x 1000) past ``mm``.

    A stage limit then survives export and import (which shifts the decimal text) without
    excluding a stage position that sat exactly on it.
    """
    m = mm / MM_PER_M
    for _ in range(8):
        back = float(Decimal(num(m)).scaleb(3))
        if (back <= mm) if side < 0 else (back >= mm):
            break
        m = math.nextafter(m, side * math.inf)
    return m


def export_chain(
    robot: Robot,
    *,
    mass: MassModel | None = None,
    actuator: object | None = None,
    link_radius: float = LINK_RADIUS_MM,
) -> ExportChain:
    """The chain as both exporters write it, in SI units.

    Parameters
    ----------
    robot : Robot
        Any snakeik robot.
    mass : MassModel, optional
        Mass parameters (default :class:`~snakeik.model.mass.MassModel`).
    actuator : ActuatorLike, optional
        Joint limits and gains; default the documented generic servo (:data:`DEFAULT_EFFORT_NM`, ...).
    link_radius : float
        Capsule radius of every link, mm (default the collision checker's).

    Returns
    -------
    ExportChain

    Raises
    ------
    TypeError, ValueError
        Naming the argument.
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakeik.Robot, got {type(robot).__name__}")
    radius = _check_radius(link_radius)
    inertials = link_inertials(robot, mass)
    drive = drive_of(actuator)
    base = np.array(robot.base)
    base[:3, 3] /= MM_PER_M
    ins = robot.insertion / MM_PER_M
    lo_mm, hi_mm = (float(v) for v in robot.insertion_limits)
    bounded = (math.isfinite(lo_mm), math.isfinite(hi_mm))
    lo = _metres_holding(lo_mm, -1.0) if bounded[0] else -math.inf
    hi = _metres_holding(hi_mm, 1.0) if bounded[1] else math.inf
    travel = np.array(
        [
            lo if bounded[0] else min(-UNBOUNDED_TRAVEL_M, ins),
            hi if bounded[1] else max(UNBOUNDED_TRAVEL_M, ins),
        ]
    )
    offsets = dh_offsets_mm(robot)
    # mass model: DH frame i -> link frame (joint i's frame) through D_i
    rot, trans = offsets[:, :3, :3], offsets[:, :3, 3]
    com = np.einsum("nij,nj->ni", rot, inertials.com_mm) + trans
    inertia = np.einsum("nij,njk,nlk->nil", rot, inertials.inertia_kg_mm2, rot)
    offsets[:, :3, 3] /= MM_PER_M
    return ExportChain(
        base=base,
        insertion_m=ins,
        travel_m=travel,
        travel_bounded=bounded,
        offsets=offsets,
        limits=np.array(robot.limits),
        inertials=inertials,
        com_m=com / MM_PER_M,
        inertia_kg_m2=0.5 * (inertia + np.swapaxes(inertia, -1, -2)) / MM_PER_M**2,
        carriage_kg=inertials.carriage_kg,
        link_radius_m=radius / MM_PER_M,
        drive=drive,
    )


def check_masses(chain: ExportChain) -> None:
    """Refuse a massless moving body: loaders (MuJoCo, pinocchio's ABA) need every one to have mass.

    Parameters
    ----------
    chain : ExportChain
        The chain both writers export.

    Raises
    ------
    ValueError
        Naming the first massless link, or the insertion carriage.
    """
    bad = np.flatnonzero(~(chain.inertials.mass_kg > 0.0))
    if bad.size:
        raise ValueError(
            f"mass model gives link{int(bad[0]) + 1} no mass; simulators need every moving link to "
            "have mass (raise MassModel.actuator_kg / tip_kg)"
        )
    if not chain.carriage_kg > 0.0 or not math.isfinite(chain.carriage_kg):
        raise ValueError(
            "mass model gives the insertion carriage no mass (MassModel.carriage_kg must be > 0)"
        )


# ---------------------------------------------------------------------- numbers and rotations
def num(x: float) -> str:
    """Shortest text that reads back as exactly the same float (``repr``), ``-0`` as ``0``."""
    v = float(x)
    return "0" if v == 0.0 else repr(v)


def nums(values: Array | tuple[float, ...] | list[float]) -> str:
    """Space-separated :func:`num` of each value."""
    return " ".join(num(v) for v in np.asarray(values, dtype=float).ravel())


def rpy_of(rot: Array) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation matrix: ``R = Rz(yaw) Ry(pitch) Rx(roll)``, rad."""
    r = np.asarray(rot, dtype=float)
    cp = math.hypot(r[0, 0], r[1, 0])
    pitch = math.atan2(-r[2, 0], cp)
    if cp > 1e-9:
        return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])
    # gimbal lock: pitch = +-pi/2, only roll -+ yaw is defined; put it all in yaw
    return 0.0, pitch, math.atan2(-r[0, 1], r[1, 1])


def quat_of(rot: Array) -> tuple[float, float, float, float]:
    """Unit quaternion ``(w, x, y, z)`` (MuJoCo's order) of a rotation matrix (Shepperd's method)."""
    r = np.asarray(rot, dtype=float)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    k = int(np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]]))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s)
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = ((r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s)
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return q


def segment_of(offset: Array) -> tuple[Array, float]:
    """End point (m) of a link's segment in its own frame and its length (m)."""
    end = np.asarray(offset[:3, 3], dtype=float)
    return end, float(np.linalg.norm(end))


def is_zero_length(length_m: float) -> bool:
    """Whether a link segment is too short to have a direction (see ``LENGTH_EPS_MM``)."""
    return length_m * MM_PER_M <= LENGTH_EPS_MM


_XML_INVALID = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_text(text: str) -> str:
    """``text`` with the characters XML 1.0 cannot hold (control characters, lone surrogates) as ``?``."""
    return _XML_INVALID.sub("?", text)


def header(robot: Robot, fmt: str, extra: str = "") -> str:
    """The comment at the top of an exported file: origin, units and the conversion."""
    name = xml_text(re.sub(r"-{2,}", "-", robot.name).replace("\n", " "))
    text = (
        f" {fmt} of snakeik robot {name!r} ({robot.n} revolute joints + insertion stage), "
        f"written by snakeik {__version__}.\n"
        "     Units: SI. Lengths in metres (snakeik's millimetres / 1000), masses in kg, inertia in\n"
        "     kg m^2 (snakeik's kg mm^2 / 1e6), angles in rad, torques in N m, forces in N.\n"
        "     Joints: insertion (prismatic along base X; its value = robot.insertion in m), joint1..jointN\n"
        "     (revolute). Link frames: base_link = DH frame 0, tip = DH frame N (snakeik.fk_frames).\n"
        "     Masses: snakeik.model.mass.MassModel (assumed; the paper gives none). See docs/interop.md.\n"
    )
    if extra:
        text += extra
    return "<!--" + text.rstrip("-") + "-->\n"
