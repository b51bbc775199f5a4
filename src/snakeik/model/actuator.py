"""The joint actuator model: a brushless DC motor behind a 2:1 bevel pair and a 625:1 gearhead.

The paper's prototype (Omisore et al. 2017, section "Experimental results") drives each joint
with a brushless DC motor through 2:1 bevel gears and a 625:1 reduction, 1250:1 in all, under
position control from LabVIEW on a cRIO.  It gives no motor data, backlash, encoder or gains,
so every number here is a documented assumption (see ``docs/digital_twin.md``):

* **motor** -- a 13-16 mm brushless DC motor of the class a 10-20 mm diameter snake module can
  hold (maxon EC 13/EC 16, Faulhaber 1226..BXT class): continuous ("rated") torque 5 mN·m,
  rated speed 10,000 rpm, rotor inertia 1 g·cm², torque constant 10 mN·m/A.  Round values
  representative of that class, not one catalogue entry: put your motor's data sheet in.
* **reduction** -- 2 (bevel) x 625 (gearhead; 625 = 5^4, a four-stage 5:1 planetary) = 1250.
* **efficiency** -- 0.6 for the whole train: about 0.95 for a bevel pair times the 0.6-0.7 that
  gearhead catalogues (maxon GP, Faulhaber) list for four planetary stages.
* **backlash** -- 0.5 deg at the output, inside the 0.25-1 deg that small bevel and planetary
  trains show (catalogue "backlash, no load" of 13-16 mm gearheads is 1-2 deg at the
  gearhead's own output; a preloaded final stage is assumed).
* **encoder** -- 4096 counts per motor turn (a 1024-line incremental encoder, quadrature
  decoded), i.e. 2 pi / (4096 x 1250) = 1.2 µrad at the output.
* **controller** -- position PD on the motor side (encoder angle against commanded angle x
  reduction), gains chosen for a ~7 Hz, slightly over-critically damped output loop against
  the rotor inertia reflected through the reduction.

Output-side figures (what URDF/MJCF limits and MuJoCo position actuators take) are properties:
:attr:`ActuatorModel.effort_limit_nm`, :attr:`~ActuatorModel.velocity_limit_rad_s`,
:attr:`~ActuatorModel.acceleration_limit_rad_s2`, :attr:`~ActuatorModel.position_gain_nm_per_rad`,
:attr:`~ActuatorModel.damping_nm_s_per_rad`.  SI units (N·m, rad/s, kg·m²) throughout: these
are the units of the files they feed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.files import read_mapping
from snakeik.model.validate import as_float_array, check_positive

__all__ = ["ActuatorModel"]

#: Fields that may be zero (an ideal actuator: no backlash, no quantisation, no damping).
_MAY_BE_ZERO = frozenset({"backlash_deg", "encoder_counts_per_turn", "kd_motor_nm_s_per_rad"})


@dataclass(frozen=True)
class ActuatorModel:
    """One joint's drive: BLDC motor, 2 x 625 reduction, backlash, encoder, motor-side PD.

    Parameters
    ----------
    rated_torque_nm : float
        Motor continuous (rated) torque, N·m, motor side.  Default 5e-3.
    rated_speed_rpm : float
        Motor rated speed, rpm, motor side.  Default 10,000.
    rotor_inertia_kg_m2 : float
        Rotor inertia, kg·m², motor side.  Default 1e-7 (1 g·cm²).
    torque_constant_nm_per_a : float
        Motor torque constant k_t, N·m/A.  Default 0.01.
    bevel_ratio : float
        Bevel gear ratio (the paper's 2:1).
    gearhead_ratio : float
        Gearhead ratio (the paper's 625:1).
    efficiency : float
        Whole-train efficiency in (0, 1] (default 0.6): the output torque available is
        ``efficiency x reduction x motor torque``.
    backlash_deg : float
        Total backlash (lost motion) at the output, degrees (default 0.5; 0 = none).
    encoder_counts_per_turn : int
        Encoder counts per motor revolution after decoding (default 4096; 0 = ideal, no
        quantisation).
    kp_motor_nm_per_rad : float
        Proportional gain of the motor-side position loop, N·m per rad of motor angle error.
    kd_motor_nm_s_per_rad : float
        Derivative gain of the motor-side loop, N·m·s per rad of motor angle.

    Raises
    ------
    ValueError
        Naming the field, for a value that is not finite and positive (``backlash_deg``,
        ``encoder_counts_per_turn`` and ``kd_motor_nm_s_per_rad`` may be 0), or an efficiency
        above 1.
    TypeError
        For a non-numeric value, or a non-integer encoder count.

    Examples
    --------
    >>> from snakeik.model.actuator import ActuatorModel
    >>> act = ActuatorModel.default()
    >>> act.reduction, round(act.effort_limit_nm, 3), round(act.velocity_limit_rad_s, 3)
    (1250.0, 3.75, 0.838)
    """

    rated_torque_nm: float = 5.0e-3
    rated_speed_rpm: float = 10_000.0
    rotor_inertia_kg_m2: float = 1.0e-7
    torque_constant_nm_per_a: float = 0.01
    bevel_ratio: float = 2.0
    gearhead_ratio: float = 625.0
    efficiency: float = 0.6
    backlash_deg: float = 0.5
    encoder_counts_per_turn: int = 4096
    kp_motor_nm_per_rad: float = 2.0e-4
    kd_motor_nm_s_per_rad: float = 1.0e-5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "encoder_counts_per_turn":
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise TypeError(f"encoder_counts_per_turn must be an integer, got {value!r}")
                if value < 0:
                    raise ValueError(f"encoder_counts_per_turn must be >= 0, got {value!r}")
                object.__setattr__(self, f.name, int(value))
                continue
            if isinstance(value, (str, bytes)):  # a quoted number in a file is a mistake, not a value
                raise TypeError(f"{f.name} must be a number, got {value!r}")
            v = check_positive(value, f.name, allow_zero=f.name in _MAY_BE_ZERO)
            object.__setattr__(self, f.name, v)
        if self.efficiency > 1.0:
            raise ValueError(f"efficiency must be in (0, 1], got {self.efficiency!r}")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def default(cls) -> ActuatorModel:
        """The paper's prototype as assumed here (the defaults of every field)."""
        return cls()

    @classmethod
    def ideal(cls) -> ActuatorModel:
        """The default drive without backlash or encoder quantisation."""
        return cls(backlash_deg=0.0, encoder_counts_per_turn=0)

    @classmethod
    def from_mapping(cls, data: dict[str, Any]) -> ActuatorModel:
        """Build from a mapping of field names (unknown keys raise, naming them).

        Parameters
        ----------
        data : dict
            Field name -> value; missing fields keep their defaults.  A nested
            ``[actuator]`` table is accepted too.

        Returns
        -------
        ActuatorModel
        """
        if not isinstance(data, dict):
            raise TypeError(f"actuator data must be a mapping, got {type(data).__name__}")
        if set(data) == {"actuator"} and isinstance(data["actuator"], dict):
            data = data["actuator"]
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown actuator field(s) {unknown}; valid fields: {sorted(names)}")
        return cls(**data)

    @classmethod
    def load(cls, path: str | Path) -> ActuatorModel:
        """Read an actuator file (``.toml`` or ``.json``, keys = field names).

        Parameters
        ----------
        path : str or Path
            The file.

        Returns
        -------
        ActuatorModel
        """
        return cls.from_mapping(read_mapping(path, "actuator"))

    def to_mapping(self) -> dict[str, Any]:
        """The fields as a plain dict (what :meth:`from_mapping` reads back)."""
        return asdict(self)

    # ------------------------------------------------------------------ derived figures
    @property
    def reduction(self) -> float:
        """Total reduction ``bevel_ratio x gearhead_ratio`` (motor turns per output turn)."""
        return self.bevel_ratio * self.gearhead_ratio

    @property
    def effort_limit_nm(self) -> float:
        """Continuous output torque, N·m: ``efficiency x reduction x rated_torque_nm``."""
        return self.efficiency * self.reduction * self.rated_torque_nm

    @property
    def velocity_limit_rad_s(self) -> float:
        """Output speed at the motor's rated speed, rad/s."""
        return self.rated_speed_rpm * 2.0 * math.pi / 60.0 / self.reduction

    @property
    def reflected_inertia_kg_m2(self) -> float:
        """Rotor inertia seen at the output, ``rotor_inertia x reduction²``, kg·m² (MJCF armature)."""
        return self.rotor_inertia_kg_m2 * self.reduction**2

    @property
    def acceleration_limit_rad_s2(self) -> float:
        """Output acceleration the rated torque gives the rotor alone, rad/s².

        ``rated_torque / (rotor_inertia x reduction)``: an upper bound, the links' own inertia
        (see :func:`snakeik.dynamics.inverse_dynamics`) lowers it further.
        """
        return self.rated_torque_nm / (self.rotor_inertia_kg_m2 * self.reduction)

    @property
    def position_gain_nm_per_rad(self) -> float:
        """Output-side stiffness of the position loop, ``kp_motor x reduction²``, N·m/rad.

        The motor-side loop sees ``reduction`` rad of motor error per rad of output error and
        its torque is multiplied by ``reduction`` again at the output.  Reflected loss-free: in
        holding, the train's friction helps the motor rather than costing torque.
        """
        return self.kp_motor_nm_per_rad * self.reduction**2

    @property
    def damping_nm_s_per_rad(self) -> float:
        """Output-side damping of the position loop, ``kd_motor x reduction²``, N·m·s/rad."""
        return self.kd_motor_nm_s_per_rad * self.reduction**2

    @property
    def backlash_rad(self) -> float:
        """Total backlash at the output, rad."""
        return math.radians(self.backlash_deg)

    @property
    def output_resolution_rad(self) -> float:
        """One encoder count seen at the output, rad (0 for an ideal encoder)."""
        if self.encoder_counts_per_turn == 0:
            return 0.0
        return 2.0 * math.pi / (self.encoder_counts_per_turn * self.reduction)

    @property
    def natural_frequency_hz(self) -> float:
        """Output loop's natural frequency against the reflected rotor inertia alone, Hz."""
        return math.sqrt(self.position_gain_nm_per_rad / self.reflected_inertia_kg_m2) / (2.0 * math.pi)

    # ------------------------------------------------------------------ conversions
    def motor_torque_nm(self, output_torque_nm: ArrayLike) -> NDArray[np.float64]:
        """Motor torque needed for an output torque (forward drive), N·m.

        Parameters
        ----------
        output_torque_nm : array_like, shape (...)
            Joint (output) torque, N·m.

        Returns
        -------
        ndarray, shape (...)
            ``output_torque / (reduction x efficiency)``, N·m at the motor shaft.
        """
        tau = as_float_array(output_torque_nm, "output_torque_nm")
        return tau / (self.reduction * self.efficiency)

    def motor_current_a(self, output_torque_nm: ArrayLike) -> NDArray[np.float64]:
        """Motor current for an output torque, A (``motor torque / torque_constant``).

        Parameters
        ----------
        output_torque_nm : array_like, shape (...)
            Joint (output) torque, N·m.

        Returns
        -------
        ndarray, shape (...)
            Current, A (signed like the torque).
        """
        return self.motor_torque_nm(output_torque_nm) / self.torque_constant_nm_per_a

    def quantise(self, q_rad: ArrayLike) -> NDArray[np.float64]:
        """Output angles as the encoder reports them (rounded to whole motor counts).

        Parameters
        ----------
        q_rad : array_like, shape (...)
            Output angles, rad.

        Returns
        -------
        ndarray, shape (...)
            Angles rounded to multiples of :attr:`output_resolution_rad` (unchanged for an
            ideal encoder).
        """
        q = as_float_array(q_rad, "q_rad")
        step = self.output_resolution_rad
        if step == 0.0:
            return q.copy()
        return np.round(q / step) * step
