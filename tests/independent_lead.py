"""Independent closed form of a 1-module (2-link) lead's IK (a second formulation for tests).

It was ``snakeik.motion.follow``'s ``method="analytic"`` before the planner used the exact solver
only; ``tests/test_follow.py`` checks the planner's lead angles against it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik
from snakeik.model.angles import wrap_angle
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LENGTH_EPS_MM


def analytic_lead(module: Robot, T_base: ArrayLike, target: ArrayLike) -> NDArray[np.float64]:
    """Joint angles (2,) rad of one paper-like module reaching ``target`` on its outer sheet.

    For links ``Rz(q1) Tx(a1) Rx(+-pi/2)``, ``Rz(q2) Tx(a2) ...`` with ``d = 0`` the tip
    in the module's base frame ``T_base`` is ``Rz(q1) (a1 + a2 cos q2, 0, +-a2 sin q2)``:
    ``q1 = atan2(y, x)``, ``q2 = atan2(+-z, rho - a1)`` (mm, world-frame ``target``).
    """
    T = np.asarray(T_base, float)
    local = T[:3, :3].T @ (np.asarray(target, float) - T[:3, 3])
    rho = math.hypot(local[0], local[1])
    q1 = math.atan2(local[1], local[0]) if rho > LENGTH_EPS_MM else 0.0
    sgn = math.copysign(1.0, math.sin(module.alpha[0]))
    q2 = math.atan2(sgn * local[2], rho - module.a[0])
    return wrap_angle(np.array([q1, q2]) - module.theta_offset)


def lead_error_mm(module: Robot, T_base: ArrayLike, target: ArrayLike, q: ArrayLike) -> float:
    """``|fk(module on T_base, q) - target|``, mm."""
    return float(np.linalg.norm(snakeik.fk(module.with_base(T_base), q) - np.asarray(target, float)))
