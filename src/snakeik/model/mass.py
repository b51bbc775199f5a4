"""A documented mass model of the snake's links, for dynamics and the URDF/MJCF exports.

The paper (Omisore et al. 2017) gives **no masses**: it is a kinematics paper.  The
numbers below are assumptions, chosen to be plausible for a millimetre-scale modular
snake (a thin aluminium tube per link, a miniature BLDC motor with its gearhead at each
joint) and stated in one place so that every consumer (``snakeik.dynamics``, the URDF
and MJCF exporters) uses the same ones.  Change them with :class:`MassModel`'s fields
or a ``[mass]`` table read by :meth:`MassModel.from_dict`.

What one link ``i`` (``i = 1 .. n``) carries:

* its **tube**: a thick-walled cylinder along the segment from joint origin ``O_{i-1}``
  to ``O_i`` (the same segment the collision capsule of :mod:`snakeik.safety.collision`
  uses), outer radius :attr:`MassModel.tube_outer_radius_mm` (default the safety code's
  :data:`~snakeik.model.tolerances.LINK_RADIUS_MM`), wall :attr:`MassModel.tube_wall_mm`,
  density :attr:`MassModel.tube_density_kg_m3`;
* at its **distal cap** ``O_i``: the actuator of joint ``i + 1`` (motor + gearhead + bevel
  stage, housed on link ``i`` and driving link ``i + 1``), a solid sphere of mass
  :attr:`MassModel.actuator_kg` and radius :attr:`MassModel.actuator_radius_mm`; the
  last link carries the instrument instead (:attr:`MassModel.tip_kg`, same radius).

The actuator of joint 1 sits on the insertion carriage, :attr:`MassModel.carriage_kg`
(reported as :attr:`LinkInertials.carriage_kg`).  Rotor inertia reflected through the
gearbox is *not* part of the link inertia: it belongs to the actuator model (MJCF
``armature``).

Everything is expressed in the DH frame ``i`` (the frame reached after joint ``i``,
``fk_frames(robot, q)[..., i + 1, :, :]`` for link index ``i`` counted from 0), in which
a link is rigid: ``O_i`` is the frame's origin and ``O_{i-1}`` sits at
``(-a_i, -d_i sin alpha_i, -d_i cos alpha_i)`` whatever the joint angle.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.model.robot import Robot
from snakeik.model.tolerances import LENGTH_EPS_MM, LINK_RADIUS_MM

__all__ = ["LinkInertials", "MassModel", "link_inertials"]

Array = NDArray[np.float64]

_MM3_PER_M3 = 1e9


@dataclass(frozen=True)
class MassModel:
    """Mass parameters of a snake (kg, mm, kg/m³).  The paper gives none: all are assumptions.

    Parameters
    ----------
    tube_outer_radius_mm : float
        Outer radius of each link tube, mm.  Default 3.0, the collision checker's
        :data:`~snakeik.model.tolerances.LINK_RADIUS_MM` (a 6 mm tube).
    tube_wall_mm : float
        Wall thickness, mm (``0 < wall <= outer radius``; equal means a solid rod).
        Default 0.5 mm.
    tube_density_kg_m3 : float
        Tube material density, kg/m³.  Default 2700 (aluminium 6061).
    actuator_kg : float
        Mass of one joint actuator (miniature BLDC motor, 625:1 planetary gearhead,
        2:1 bevel stage, housing), kg, at the distal cap of the link that houses it.
        Default 0.008 kg: a 6 mm BLDC with a three-stage gearhead weighs 3-5 g
        (catalogue values), the bevel stage and housing a few more.
    actuator_radius_mm : float
        Radius of the solid sphere that stands for an actuator (and the instrument)
        in the inertia, mm.  Default 3.0 (it fits the tube).
    tip_kg : float
        Instrument at the tip of the last link, kg.  Default 0.002 kg.
    carriage_kg : float
        Insertion-stage carriage with joint 1's actuator, kg.  Default 0.150 kg.

    Raises
    ------
    ValueError
        Naming the field, for a non-finite or negative value, a zero radius, or a wall
        thicker than the tube's radius.

    Examples
    --------
    >>> from snakeik.model.mass import MassModel
    >>> MassModel().actuator_kg
    0.008
    """

    tube_outer_radius_mm: float = LINK_RADIUS_MM
    tube_wall_mm: float = 0.5
    tube_density_kg_m3: float = 2700.0
    actuator_kg: float = 0.008
    actuator_radius_mm: float = 3.0
    tip_kg: float = 0.002
    carriage_kg: float = 0.150

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
                raise TypeError(f"MassModel.{f.name} must be a number, got {value!r}")
            value = float(value)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"MassModel.{f.name} must be finite and >= 0, got {value!r}")
            object.__setattr__(self, f.name, value)
        for name in ("tube_outer_radius_mm", "actuator_radius_mm"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"MassModel.{name} must be > 0 mm, got {getattr(self, name)!r}")
        if not 0.0 < self.tube_wall_mm <= self.tube_outer_radius_mm:
            raise ValueError(
                "MassModel.tube_wall_mm must be in (0, tube_outer_radius_mm = "
                f"{self.tube_outer_radius_mm}] mm, got {self.tube_wall_mm!r}"
            )

    @property
    def tube_kg_per_mm(self) -> float:
        """Tube mass per mm of length, kg/mm."""
        ro = self.tube_outer_radius_mm
        ri = ro - self.tube_wall_mm
        return math.pi * (ro * ro - ri * ri) * self.tube_density_kg_m3 / _MM3_PER_M3

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> MassModel:
        """Build from a mapping of field names (a ``[mass]`` TOML table); missing fields keep defaults.

        Parameters
        ----------
        data : dict
            Field name to number.

        Returns
        -------
        MassModel

        Raises
        ------
        TypeError
            If ``data`` is not a mapping.
        ValueError
            For an unknown key (the message lists the allowed ones) or a bad value.
        """
        if not isinstance(data, Mapping):
            raise TypeError(f"mass model must be a mapping, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"unknown mass model keys {sorted(unknown)}; allowed: {sorted(names)}")
        return cls(**dict(data))

    def to_dict(self) -> dict[str, float]:
        """Field name to value, what :meth:`from_dict` reads back.

        Returns
        -------
        dict of str to float
        """
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LinkInertials:
    """Mass, centre of mass and inertia of every link, in its own DH frame.

    Attributes
    ----------
    mass_kg : ndarray, shape (n,)
        Link masses, kg.
    com_mm : ndarray, shape (n, 3)
        Centre of mass of link ``i`` in DH frame ``i`` (the frame after joint ``i``,
        ``fk_frames(robot, q)[..., i + 1, :, :]``), mm.
    inertia_kg_mm2 : ndarray, shape (n, 3, 3)
        Inertia tensor about the centre of mass, axes of frame ``i``, kg·mm²
        (symmetric positive definite).
    carriage_kg : float
        Mass of the insertion carriage (moves with the stage, does not rotate), kg.
    """

    mass_kg: Array
    com_mm: Array
    inertia_kg_mm2: Array
    carriage_kg: float

    @property
    def total_kg(self) -> float:
        """Mass of the links and the carriage, kg."""
        return float(self.mass_kg.sum()) + self.carriage_kg


def _sphere_inertia(mass: float, radius: float) -> Array:
    return np.eye(3) * (0.4 * mass * radius * radius)


def link_inertials(robot: Robot, mass: MassModel | None = None) -> LinkInertials:
    """Inertial parameters of every link of ``robot`` under ``mass`` (default :class:`MassModel`).

    Parameters
    ----------
    robot : Robot
        The chain (only ``a``, ``d`` and ``alpha`` matter: a link is rigid in its frame).
    mass : MassModel, optional
        The mass parameters (default ``MassModel()``).

    Returns
    -------
    LinkInertials
        ``mass_kg (n,)``, ``com_mm (n, 3)``, ``inertia_kg_mm2 (n, 3, 3)`` in DH frame ``i``,
        and ``carriage_kg``.

    Raises
    ------
    TypeError
        If ``robot`` is not a :class:`~snakeik.model.robot.Robot` or ``mass`` not a
        :class:`MassModel`.

    Notes
    -----
    Tube of length ``L`` (segment ``O_{i-1} O_i``, unit direction ``u``), outer/inner radius
    ``r_o``/``r_i``: ``I = m (r_o² + r_i²)/2`` about ``u`` and ``m (3 (r_o² + r_i²) + L²)/12``
    across it, about its midpoint; a cap sphere ``2/5 m r²``; the two are combined about the
    common centre of mass with the parallel-axis theorem.  A link of zero length (``a = d = 0``)
    has no tube, only its cap.

    Examples
    --------
    >>> import snakeik
    >>> from snakeik.model.mass import link_inertials
    >>> li = link_inertials(snakeik.preset("paper-2link"))
    >>> li.mass_kg.shape, li.com_mm.shape, li.inertia_kg_mm2.shape
    ((2,), (2, 3), (2, 3, 3))
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakeik.Robot, got {type(robot).__name__}")
    if mass is None:
        mass = MassModel()
    elif not isinstance(mass, MassModel):
        raise TypeError(f"mass must be a snakeik.model.mass.MassModel or None, got {type(mass).__name__}")
    n = robot.n
    ro = mass.tube_outer_radius_mm
    ri = ro - mass.tube_wall_mm
    r2 = ro * ro + ri * ri
    masses = np.empty(n)
    coms = np.empty((n, 3))
    inertias = np.empty((n, 3, 3))
    for i in range(n):
        a, d, al = float(robot.a[i]), float(robot.d[i]), float(robot.alpha[i])
        start = np.array([-a, -d * math.sin(al), -d * math.cos(al)])  # O_{i-1} in frame i
        length = math.hypot(a, d)
        cap_kg = mass.tip_kg if i == n - 1 else mass.actuator_kg
        parts: list[tuple[float, Array, Array]] = [
            (cap_kg, np.zeros(3), _sphere_inertia(cap_kg, mass.actuator_radius_mm))
        ]
        if length > LENGTH_EPS_MM:
            m_tube = mass.tube_kg_per_mm * length
            u = -start / length
            uu = np.outer(u, u)
            i_axis = 0.5 * m_tube * r2
            i_cross = m_tube * (3.0 * r2 + length * length) / 12.0
            parts.append((m_tube, 0.5 * start, i_cross * (np.eye(3) - uu) + i_axis * uu))
        total = sum(p[0] for p in parts)
        com = sum((p[0] * p[1] for p in parts), np.zeros(3)) / total if total > 0.0 else np.zeros(3)
        inertia = np.zeros((3, 3))
        for m_p, c_p, i_p in parts:
            r = c_p - com
            inertia += i_p + m_p * (float(r @ r) * np.eye(3) - np.outer(r, r))
        masses[i] = total
        coms[i] = com
        inertias[i] = 0.5 * (inertia + inertia.T)
    for arr in (masses, coms, inertias):
        arr.setflags(write=False)
    return LinkInertials(mass_kg=masses, com_mm=coms, inertia_kg_mm2=inertias, carriage_kg=mass.carriage_kg)
