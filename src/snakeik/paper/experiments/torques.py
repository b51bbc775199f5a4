"""Joint torques of the paper's four-link module: over the Table 4 workspace and along Fig. 9's path.

The paper's future work asks for "analysis of torque and force acting at each joint".  Under the
mass model :class:`snakeik.model.mass.MassModel` (assumed: the paper gives no masses) and the
drive :class:`snakeik.model.actuator.ActuatorModel` (assumed), this module gives

* :func:`workspace_torque_map` - the largest static gravity torque per joint over the 21^4
  configurations of the paper's four-link workspace grid (Table 4), gravity -Z;
* :func:`fig9_torque_profile` - the exact IK with avoidance along the Fig. 9 path (built-in
  scene ``paper_fig9``), timed as rest-to-rest quintic moves at the drive's limits, with the
  inverse-dynamics torque, the static torque, and the motor torque and current.

Run ``python -m snakeik.paper.experiments.torques`` to print both.  Torques in N·m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from snakeik.dynamics.drive import JointLoads, joint_loads
from snakeik.dynamics.maps import TorqueMap, torque_map
from snakeik.dynamics.rnea import gravity_torques, inverse_dynamics
from snakeik.dynamics.trajectory import Trajectory, quintic_trajectory
from snakeik.model.actuator import ActuatorModel
from snakeik.model.mass import MassModel
from snakeik.paper.workspace import paper_robot, paper_workspace_joints

__all__ = ["PathTorques", "fig9_torque_profile", "main", "path_torques", "workspace_torque_map"]

Array = NDArray[np.float64]


def workspace_torque_map(mass: MassModel | None = None) -> TorqueMap:
    """Largest static gravity torque per joint over the paper's 4-link workspace grid (21^4)."""
    return torque_map(paper_robot(4), paper_workspace_joints(4), mass=mass)


@dataclass(frozen=True)
class PathTorques:
    """Torques along a timed joint trajectory.

    Attributes
    ----------
    trajectory : Trajectory
    static_nm : ndarray, shape (m, n)
        Gravity torque at each sample, N·m.
    dynamic_nm : ndarray, shape (m, n)
        Inverse dynamics of the links (gravity + inertia + Coriolis), N·m.
    loads : JointLoads
        Motor torque (links through the train + the rotor's own inertia), current, utilisation.
    """

    trajectory: Trajectory
    static_nm: Array
    dynamic_nm: Array
    loads: JointLoads


#: Fraction of the drive's acceleration limit the timed moves use (at 1 the rotor alone would
#: take the motor's whole rated torque).
ACCEL_FRACTION = 0.5


def path_torques(
    q_via: Array, *, actuator: ActuatorModel | None = None, mass: MassModel | None = None, n_links: int = 4
) -> PathTorques:
    """Quintic moves through ``q_via`` at the drive's velocity limit and half its acceleration limit."""
    act = ActuatorModel.default() if actuator is None else actuator
    robot = paper_robot(n_links)
    traj = quintic_trajectory(
        q_via,
        velocity_limit_rad_s=act.velocity_limit_rad_s,
        acceleration_limit_rad_s2=ACCEL_FRACTION * act.acceleration_limit_rad_s2,
    )
    static = gravity_torques(robot, traj.q, mass=mass)
    dynamic = inverse_dynamics(robot, traj.q, traj.qd, traj.qdd, mass=mass)
    return PathTorques(traj, static, dynamic, joint_loads(dynamic, act, qdd=traj.qdd))


def fig9_torque_profile(actuator: ActuatorModel | None = None, mass: MassModel | None = None) -> PathTorques:
    """Torques along the Fig. 9 path (exact IK with collision avoidance, default posture first)."""
    from snakeik.motion.path import follow_scene
    from snakeik.safety.scene import builtin_scene

    scene = builtin_scene("paper_fig9")
    res = follow_scene(scene, method="exact", avoid=True)
    q_via = np.vstack([np.zeros(scene.make_robot().n), np.asarray(res.q)])
    return path_torques(q_via, actuator=actuator, mass=mass, n_links=q_via.shape[1])


def main() -> int:
    """Print the workspace map and the Fig. 9 profile's peaks."""
    act = ActuatorModel.default()
    m = workspace_torque_map()
    print(f"4-link workspace ({m.count:,} configurations), max |static torque| per joint (N·m):")
    print("  " + "  ".join(f"{x:.5f}" for x in m.max_abs_nm))
    p = fig9_torque_profile(act)
    peak = np.abs(p.dynamic_nm).max(axis=0)
    motor = np.abs(p.loads.motor_torque_nm).max(axis=0)
    print(f"Fig. 9 path ({p.trajectory.t[-1]:.2f} s), max |torque| per joint (N·m):")
    print("  " + "  ".join(f"{x:.5f}" for x in peak))
    print("max |motor torque| per joint (mN·m), rotor inertia included:")
    print("  " + "  ".join(f"{x * 1e3:.4f}" for x in motor))
    print(
        f"  peak motor current {np.abs(p.loads.motor_current_a).max() * 1e3:.2f} mA, "
        f"peak utilisation {p.loads.utilisation.max():.4f} of the {act.rated_torque_nm * 1e3:g} mN·m rating"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
