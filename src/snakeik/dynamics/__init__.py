"""Joint torques of a snake: gravity, inverse dynamics, the drive's motor torque and current.

numpy only.  Lengths in mm and angles in rad as everywhere in snakeik; masses in kg (from
:mod:`snakeik.model.mass`), torques in N·m, gravity in mm/s².

Submodules: :mod:`~snakeik.dynamics.rnea` (:func:`gravity_torques`, :func:`inverse_dynamics`,
vectorised over configurations), :mod:`~snakeik.dynamics.drive` (output torque -> motor torque
and current through an :class:`~snakeik.model.actuator.ActuatorModel`),
:mod:`~snakeik.dynamics.maps` (the largest torque per joint over a set of configurations, joint
grids), :mod:`~snakeik.dynamics.trajectory` (timed quintic joint trajectories through
way-points).
"""

from snakeik._lazy import lazy_submodules
from snakeik.dynamics.drive import JointLoads, joint_loads
from snakeik.dynamics.maps import TorqueMap, joint_grid, torque_map
from snakeik.dynamics.rnea import STANDARD_GRAVITY_MM_S2, gravity_torques, inverse_dynamics
from snakeik.dynamics.trajectory import Trajectory, quintic_trajectory

__all__ = [
    "STANDARD_GRAVITY_MM_S2",
    "JointLoads",
    "TorqueMap",
    "Trajectory",
    "gravity_torques",
    "inverse_dynamics",
    "joint_grid",
    "joint_loads",
    "quintic_trajectory",
    "torque_map",
]

__getattr__, __dir__ = lazy_submodules(__name__, ("rnea", "drive", "maps", "trajectory"))
