"""Independent closed form of the 4-link self-motion family (a second formulation for tests).

Written from the DH model alone, without the exact solver's code
(:mod:`snakeik.ik.exact.family`, :mod:`snakeik.ik.exact.branch`, :mod:`snakeik.ik.exact.batch`);
it was the avoidance module's fallback before the exact solver existed.  Used by
``tests/test_path.py`` to check :func:`snakeik.ik.exact.self_motion`.  Only the forward
kinematics and the one angle wrap (:func:`snakeik.model.angles.wrap_angle`) are shared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik
from snakeik.model.angles import wrap_angle
from snakeik.model.robot import Robot
from snakeik.model.tolerances import ANGLE_EPS_RAD, EXACT_TOL_MM, LENGTH_EPS_MM


def _check_family_robot(robot: Robot) -> None:
    ok = (
        robot.n == 4
        and np.all(np.abs(robot.d) <= LENGTH_EPS_MM)
        and np.all(np.abs(np.cos(robot.alpha[:3])) <= 1e3 * ANGLE_EPS_RAD)
        and robot.a[1] > LENGTH_EPS_MM
        and abs(robot.a[1] - robot.a[2]) > 1e-9 * (robot.a[1] + robot.a[2])
    )
    if not ok:
        raise ValueError(
            "the exact self-motion family needs a 4-link chain with d = 0 and twists "
            f"alpha_1..3 = +-pi/2 and a_2 != a_3 (the paper's lead module); robot {robot.name!r} is not one"
        )


def exact_family(
    robot: Robot, target: ArrayLike, theta1: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Every exact 4-link solution with the given first joint angles.

    With theta1 fixed, write the target relative to O1 in frame 1 as ``p``.  For
    d = 0 and twists of +-pi/2, ``|p|^2 = a2^2 + a3^2 + a4^2 + 2 a3 a4 c4 + 2 a2 A c3``
    and ``e2 p_z = A s3`` with ``A = a3 + a4 c4`` (``e2 = sin alpha2``).  Eliminating
    theta3 (``(A c3)^2 + (A s3)^2 = A^2``) leaves a quadratic in ``c4``; each root gives
    ``s4 = +-sqrt(1 - c4^2)``, theta3 from atan2, theta2 from the xy components.
    So up to 4 solutions per theta1.

    Parameters
    ----------
    robot : Robot
        A 4-link chain with d = 0 and twists +-pi/2 (base pose honoured).
    target : array_like, shape (3,)
        Tip target, mm (world frame).
    theta1 : array_like, shape (s,)
        First joint angles, rad.

    Returns
    -------
    q : ndarray, shape (k, 4)
        Solutions (joint angles wrapped to [-pi, pi), rad) whose FK is within
        ``EXACT_TOL_MM`` of the target and which respect the joint limits.
    theta1_index : ndarray of int, shape (k,)
        Index into ``theta1`` of each solution.
    """
    _check_family_robot(robot)
    world = np.asarray(target, dtype=float).reshape(3)
    T = robot.base_pose
    f = _in_frame1(robot, (world - T[:3, 3]) @ T[:3, :3], np.asarray(theta1, dtype=float).reshape(-1))
    a, off = robot.a, robot.theta_offset
    e2, e3 = math.copysign(1.0, math.sin(robot.alpha[1])), math.copysign(1.0, math.sin(robot.alpha[2]))
    zz = e2 * f.z  # A s3
    K = (f.x * f.x + f.y * f.y + f.z * f.z - a[1] ** 2 - a[2] ** 2 - a[3] ** 2) / (2.0 * a[1])
    kk = a[2] * a[3] / a[1]  # A c3 = K - kk c4
    # (a3 + a4 c4)^2 = (K - kk c4)^2 + zz^2  ->  qa c4^2 + qb c4 + qc = 0
    qa = a[3] ** 2 - kk**2
    qb = 2.0 * a[2] * a[3] + 2.0 * K * kk
    qc = a[2] ** 2 - K**2 - zz**2
    disc = qb * qb - 4.0 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    qs, idx = [], []
    for sg in (1.0, -1.0):
        c4 = (-qb + sg * root) / (2.0 * qa)  # qa = a4^2 (1 - a3^2 / a2^2) != 0 (a2 != a3 checked)
        ok = (disc >= 0.0) & (np.abs(c4) <= 1.0 + 1e-12)
        c4 = np.clip(c4, -1.0, 1.0)
        A = a[2] + a[3] * c4
        X = K - kk * c4
        sA = np.where(A >= 0.0, 1.0, -1.0)
        th3 = np.arctan2(zz * sA, X * sA)
        for ss in (1.0, -1.0):
            s4 = ss * np.sqrt(1.0 - c4 * c4)
            th2 = np.arctan2(f.y, f.x) - np.arctan2(-e2 * e3 * a[3] * s4, a[1] + X)
            th4 = np.arctan2(s4, c4)
            q = np.stack([f.theta1_dh, th2, th3, th4], axis=-1) - off
            qs.append(wrap_angle(q)[ok])
            idx.append(np.nonzero(ok)[0])
    return _keep_exact(robot, world, np.concatenate(qs, axis=0), np.concatenate(idx))


@dataclass(frozen=True)
class _Frame1:
    """The target relative to O1 in frame 1, one row per theta1 (mm), and the DH theta1 (rad)."""

    theta1_dh: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]


def _in_frame1(robot: Robot, tgt: NDArray[np.float64], t1: NDArray[np.float64]) -> _Frame1:
    """``p = R1^T (target - O1)``, ``R1 = Rz(th1) Rx(alpha1)``, for a base-frame target ``tgt`` (mm)."""
    a = robot.a
    th1 = t1 + robot.theta_offset[0]
    c1, s1 = np.cos(th1), np.sin(th1)
    ca, sa = math.cos(robot.alpha[0]), math.sin(robot.alpha[0])
    dx, dy, dz = tgt[0] - a[0] * c1, tgt[1] - a[0] * s1, np.full_like(c1, tgt[2])
    x = c1 * dx + s1 * dy
    yv = -s1 * dx + c1 * dy
    return _Frame1(theta1_dh=th1, x=x, y=yv * ca + dz * sa, z=-yv * sa + dz * ca)


def _keep_exact(
    robot: Robot, world: NDArray[np.float64], q: NDArray[np.float64], index: NDArray[np.intp]
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """The solutions ``q (k, 4)`` whose FK is within tolerance of ``world`` (mm) and inside the limits."""
    if not q.size:
        return q, index
    err = np.linalg.norm(snakeik.fk(robot, q) - world, axis=-1)
    lim = robot.limits
    keep = (err <= max(EXACT_TOL_MM, 1e-9 * float(np.sum(robot.a)))) & np.all(
        (q >= lim[:, 0] - ANGLE_EPS_RAD) & (q <= lim[:, 1] + ANGLE_EPS_RAD), axis=-1
    )
    return q[keep], index[keep]
