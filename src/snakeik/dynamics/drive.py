"""From joint (output) torques to what each motor must give: torque, current, utilisation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.actuator import ActuatorModel
from snakeik.model.validate import as_float_array, check_finite

__all__ = ["JointLoads", "joint_loads"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class JointLoads:
    """Loads of the drives for joint torques ``(..., n)``.

    Attributes
    ----------
    output_torque_nm : ndarray, shape (..., n)
        Joint (output-side) torque, N·m.
    motor_torque_nm : ndarray, shape (..., n)
        Motor shaft torque, ``output / (reduction x efficiency)``, N·m.
    motor_current_a : ndarray, shape (..., n)
        Motor current, ``motor torque / torque constant``, A.
    utilisation : ndarray, shape (..., n)
        ``|motor torque| / rated_torque_nm`` (1 = the motor's rated, continuous torque; without
        rotor inertia this is ``|output| / effort_limit_nm``).
    actuator : ActuatorModel
        The drive the figures are for.
    """

    output_torque_nm: Array
    motor_torque_nm: Array
    motor_current_a: Array
    utilisation: Array
    actuator: ActuatorModel

    @property
    def within_rating(self) -> NDArray[np.bool_]:
        """``utilisation <= 1`` per entry."""
        return np.asarray(self.utilisation <= 1.0)


def joint_loads(
    output_torque_nm: ArrayLike, actuator: ActuatorModel | None = None, *, qdd: ArrayLike | None = None
) -> JointLoads:
    """Motor torque, current and utilisation for joint torques, through the reduction.

    ``motor = output / (reduction x efficiency) + rotor_inertia x reduction x qdd``: the links'
    torque passes the gear train (and its losses), the rotor's own inertia is accelerated
    before it.

    Parameters
    ----------
    output_torque_nm : array_like, shape (..., n)
        Joint torques of the links, N·m (e.g. :func:`snakeik.dynamics.gravity_torques`, or
        :func:`snakeik.dynamics.inverse_dynamics` *without* ``actuator``).
    actuator : ActuatorModel, optional
        The drive of every joint (default :meth:`ActuatorModel.default`).
    qdd : array_like, shape (..., n), optional
        Joint accelerations, rad/s², for the rotor-inertia term (default none).

    Returns
    -------
    JointLoads

    Examples
    --------
    >>> from snakeik.dynamics import joint_loads
    >>> loads = joint_loads([0.375, -0.75])
    >>> loads.utilisation.tolist()
    [0.1, 0.2]
    """
    act = ActuatorModel.default() if actuator is None else actuator
    if not isinstance(act, ActuatorModel):
        raise TypeError(f"actuator must be an ActuatorModel or None, got {type(act).__name__}")
    tau = as_float_array(output_torque_nm, "output_torque_nm")
    check_finite(tau, "output_torque_nm", last_axis=False)
    motor = act.motor_torque_nm(tau)
    if qdd is not None:
        acc = as_float_array(qdd, "qdd")
        check_finite(acc, "qdd", last_axis=False)
        motor = motor + act.rotor_inertia_kg_m2 * act.reduction * acc
    return JointLoads(
        output_torque_nm=tau,
        motor_torque_nm=motor,
        motor_current_a=motor / act.torque_constant_nm_per_a,
        utilisation=np.abs(motor) / act.rated_torque_nm,
        actuator=act,
    )
