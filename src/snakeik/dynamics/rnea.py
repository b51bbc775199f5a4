"""Recursive Newton-Euler inverse dynamics of a DH chain, vectorised over configurations.

The chain is walked in world coordinates: joint ``j`` turns about the z axis of DH frame
``j - 1`` (``fk_frames(robot, q)[..., j - 1]``, the paper's Eq. 14), link ``j`` is rigid in
frame ``j`` and carries the inertials of :func:`snakeik.model.mass.link_inertials`.  Gravity
enters as an upward acceleration of the base (Luh, Walker & Paul 1980), so one backward pass
gives ``tau = M(q) qdd + C(q, qd) qd + g(q)``, the torque each joint must exert.  The
insertion stage is held (it does not move here); its force is not part of the result.

Units: q in rad, lengths mm, masses kg, gravity mm/s², torques N·m.  Internally everything is
converted to SI once (mm -> m), so the result is what pinocchio's ``rnea`` and MuJoCo's
``qfrc_bias`` give on the URDF/MJCF exports.

References
----------
J. Y. S. Luh, M. W. Walker, R. P. C. Paul, "On-line computational scheme for mechanical
manipulators", ASME J. Dyn. Syst. Meas. Control 102 (1980) 69-76.
R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008, ch. 5.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.actuator import ActuatorModel
from snakeik.model.kinematics import fk_frames
from snakeik.model.mass import MassModel, link_inertials
from snakeik.model.robot import Robot
from snakeik.model.validate import as_float_array, as_joints, check_finite

__all__ = ["STANDARD_GRAVITY_MM_S2", "gravity_torques", "inverse_dynamics"]

Array = NDArray[np.float64]

#: Standard gravity along world -Z (the stage axis X horizontal), mm/s².
STANDARD_GRAVITY_MM_S2 = (0.0, 0.0, -9806.65)

_M_PER_MM = 1e-3


def _gravity(gravity_mm_s2: ArrayLike) -> Array:
    g = as_float_array(gravity_mm_s2, "gravity_mm_s2")
    if g.shape != (3,):
        raise ValueError(f"gravity_mm_s2 must be a 3-vector (mm/s²), got shape {g.shape}")
    check_finite(g, "gravity_mm_s2", last_axis=False)
    return g * _M_PER_MM


def _cross(a: Array, b: Array) -> Array:
    # np.cross on (..., 3): written out, it is faster for small trailing axes
    return np.stack(
        (
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ),
        axis=-1,
    )


def _matvec(m: Array, v: Array) -> Array:
    return np.einsum("...ij,...j->...i", m, v)


def inverse_dynamics(
    robot: Robot,
    q: ArrayLike,
    qd: ArrayLike | None = None,
    qdd: ArrayLike | None = None,
    *,
    mass: MassModel | None = None,
    gravity_mm_s2: ArrayLike = STANDARD_GRAVITY_MM_S2,
    actuator: ActuatorModel | None = None,
) -> Array:
    """Joint torques that produce accelerations ``qdd`` at ``(q, qd)`` under gravity (RNEA).

    Parameters
    ----------
    robot : Robot
        The chain (its ``base`` pose and ``insertion`` place it in the world).
    q : array_like, shape (..., n)
        Joint angles, rad.
    qd : array_like, shape (..., n), optional
        Joint velocities, rad/s (default 0); broadcast against ``q``.
    qdd : array_like, shape (..., n), optional
        Joint accelerations, rad/s² (default 0).
    mass : MassModel, optional
        Mass model (default ``MassModel()``).
    gravity_mm_s2 : array_like, shape (3,)
        Gravity in world coordinates, mm/s² (default -Z, standard gravity; zeros for none).
    actuator : ActuatorModel, optional
        When given, the rotor inertia reflected through the reduction
        (:attr:`~snakeik.model.actuator.ActuatorModel.reflected_inertia_kg_m2`, MJCF
        ``armature``) is added: ``tau += J_reflected * qdd``.

    Returns
    -------
    tau : ndarray, shape (..., n)
        Joint torques, N·m (positive about each joint's z axis).

    Raises
    ------
    ValueError
        For a wrong shape or a non-finite value, naming the argument.

    Examples
    --------
    >>> import snakeik
    >>> from snakeik.dynamics import inverse_dynamics
    >>> robot = snakeik.preset("paper-2link")
    >>> inverse_dynamics(robot, [0.0, 0.0], gravity_mm_s2=[0, 0, 0]).tolist()
    [0.0, 0.0]
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakeik.Robot, got {type(robot).__name__}")
    n = robot.n
    qa = as_joints(q, n, "q")
    zeros = np.zeros(n)
    qda = zeros if qd is None else as_joints(qd, n, "qd")
    qdda = zeros if qdd is None else as_joints(qdd, n, "qdd")
    try:
        shape = np.broadcast_shapes(qa.shape, qda.shape, qdda.shape)
    except ValueError:
        raise ValueError(
            f"q, qd and qdd must broadcast together, got shapes {qa.shape}, {qda.shape}, {qdda.shape}"
        ) from None
    qa, qda, qdda = (np.broadcast_to(x, shape) for x in (qa, qda, qdda))
    g = _gravity(gravity_mm_s2)
    inert = link_inertials(robot, mass)
    # huge but finite qd/qdd/gravity overflow: refused below instead of warning (python -W error)
    with np.errstate(over="ignore", invalid="ignore"):
        frames = fk_frames(robot, qa)  # (..., n + 1, 4, 4), mm
        rot = frames[..., :3, :3]
        origin = frames[..., :3, 3] * _M_PER_MM  # m
        axis = rot[..., :n, :, 2]  # joint j turns about z of frame j - 1: (..., n, 3)
        com = _matvec(rot[..., 1:, :, :], inert.com_mm * _M_PER_MM) + origin[..., 1:, :]  # (..., n, 3)
        inertia_si = inert.inertia_kg_mm2 * (_M_PER_MM * _M_PER_MM)  # kg m², about the COM, frame j
        world_inertia = rot[..., 1:, :, :] @ inertia_si @ np.swapaxes(rot[..., 1:, :, :], -1, -2)

        lead = shape[:-1]
        omega = np.zeros((*lead, 3))
        alpha = np.zeros((*lead, 3))
        acc = np.broadcast_to(-g, (*lead, 3)).copy()  # acceleration of joint j's origin (gravity trick)
        forces = np.empty((*lead, n, 3))
        moments = np.empty((*lead, n, 3))
        for j in range(n):  # forward pass: velocities and accelerations of link j
            z = axis[..., j, :]
            w_dot = qda[..., j, None] * z
            alpha = alpha + qdda[..., j, None] * z + _cross(omega, w_dot)
            omega = omega + w_dot
            r_c = com[..., j, :] - origin[..., j, :]
            a_c = acc + _cross(alpha, r_c) + _cross(omega, _cross(omega, r_c))
            r_next = origin[..., j + 1, :] - origin[..., j, :]
            acc = acc + _cross(alpha, r_next) + _cross(omega, _cross(omega, r_next))
            i_w = world_inertia[..., j, :, :]
            forces[..., j, :] = inert.mass_kg[j] * a_c
            moments[..., j, :] = _matvec(i_w, alpha) + _cross(omega, _matvec(i_w, omega))

        tau = np.empty(shape)
        f = np.zeros((*lead, 3))
        m = np.zeros((*lead, 3))  # moment about the origin of the joint below, of links j.. n-1
        for j in range(n - 1, -1, -1):  # backward pass: wrench transmitted through joint j
            r_next = origin[..., j + 1, :] - origin[..., j, :]
            r_c = com[..., j, :] - origin[..., j, :]
            m = moments[..., j, :] + _cross(r_c, forces[..., j, :]) + m + _cross(r_next, f)
            f = forces[..., j, :] + f
            tau[..., j] = np.einsum("...i,...i->...", axis[..., j, :], m)
    if actuator is not None:
        if not isinstance(actuator, ActuatorModel):
            raise TypeError(f"actuator must be an ActuatorModel or None, got {type(actuator).__name__}")
        tau = tau + actuator.reflected_inertia_kg_m2 * qdda
    _check_result(tau, "qd, qdd and gravity_mm_s2")
    return tau


def gravity_torques(
    robot: Robot,
    q: ArrayLike,
    *,
    mass: MassModel | None = None,
    gravity_mm_s2: ArrayLike = STANDARD_GRAVITY_MM_S2,
) -> Array:
    """Static torques that hold ``q`` against gravity, ``g(q) = dV/dq``.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles, rad.
    mass : MassModel, optional
        Mass model (default ``MassModel()``).
    gravity_mm_s2 : array_like, shape (3,)
        Gravity in world coordinates, mm/s² (default -Z, standard gravity).

    Returns
    -------
    tau : ndarray, shape (..., n)
        Holding torque per joint, N·m (what MuJoCo's ``qfrc_bias`` and pinocchio's
        ``computeGeneralizedGravity`` give at zero velocity).

    Notes
    -----
    ``tau_j = -sum_{i >= j} m_i g . (z_j x (c_i - o_j))``, with ``z_j`` / ``o_j`` the axis and
    origin of joint ``j`` and ``c_i`` the centre of mass of link ``i``: the RNEA with zero
    velocity and acceleration, computed here directly (one pass, no inertia).

    Examples
    --------
    >>> import snakeik
    >>> from snakeik.dynamics import gravity_torques
    >>> gravity_torques(snakeik.preset("paper-4link"), [[0, 0, 0, 0], [0, 0.5, 0, 0]]).shape
    (2, 4)
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakeik.Robot, got {type(robot).__name__}")
    n = robot.n
    qa = as_joints(q, n, "q")
    g = _gravity(gravity_mm_s2)
    inert = link_inertials(robot, mass)
    frames = fk_frames(robot, qa)
    origin = frames[..., :3, 3] * _M_PER_MM
    com = _matvec(frames[..., 1:, :3, :3], inert.com_mm * _M_PER_MM) + origin[..., 1:, :]
    # first moment of the links j.. n-1 about each origin: sum_i m_i c_i and sum_i m_i
    mc = np.cumsum((inert.mass_kg[:, None] * com)[..., ::-1, :], axis=-2)[..., ::-1, :]
    m_tail = np.cumsum(inert.mass_kg[::-1])[::-1]
    lever = mc - m_tail[:, None] * origin[..., :n, :]  # sum_i m_i (c_i - o_j)
    z = frames[..., :n, :3, 2]
    # tau_j = -g . (z_j x lever_j) = -lever_j . (g x z_j)
    with np.errstate(over="ignore", invalid="ignore"):
        tau: Array = -np.einsum("...i,...i->...", lever, _cross(np.broadcast_to(g, z.shape), z))
    _check_result(tau, "gravity_mm_s2")
    return tau


def _check_result(tau: Array, what: str) -> None:
    """``ValueError`` naming ``what`` when finite but huge inputs overflowed the torques."""
    if not np.all(np.isfinite(tau)):
        raise ValueError(f"torques overflow (not finite): {what} too large")
