"""The chain steps every virtual-point construction shares: Eq. 13 angles, Eq. 14 links, Eq. 15.

The two- and four-link modules (:mod:`snakeik.ik.virtual_points.solver`) and the lead modules of
``2m`` links (:mod:`snakeik.ik.virtual_points.modules`) place their virtual points differently
(:mod:`snakeik.ik.virtual_points.construction`), then turn them into joint angles the same way:
each angle by Eq. 13 (:func:`signed_angle`), each link appended by forward kinematics (Eq. 14,
:func:`dh_link`), theta_1 corrected by Eq. 15 (:func:`eq15_gamma`).  All arrays carry ``N``
targets on the first axis; lengths in mm, angles in rad.

References
----------
Omisore et al. (2017), Eqs. 13-15.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.virtual_points import construction as vp
from snakeik.model.kinematics import fk
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LENGTH_EPS_MM

__all__ = ["ModuleSolution", "dh_link", "eq15_gamma", "signed_angle"]


@dataclass(frozen=True)
class ModuleSolution:
    """Joint angles from one module's construction, with the virtual points behind them.

    Attributes
    ----------
    q : ndarray, shape (N, n)
        Joint angles, rad.
    extras : dict of str to ndarray
        Virtual points (mm) and angles (rad), each with leading shape (N,); the keys
        are listed under ``Returns`` in :func:`snakeik.ik.virtual_points.solver.solve_paper`.
    """

    q: NDArray[np.float64]
    extras: dict[str, NDArray[np.float64]]


def dh_link(
    R: NDArray[np.float64], o: NDArray[np.float64], theta: NDArray[np.float64], a: float, alpha: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Append one standard-DH link (Eq. 14, ``d = 0``) to the frames ``(R, o)``.

    Parameters
    ----------
    R : ndarray, shape (N, 3, 3)
        Orientations of the link's base frames.
    o : ndarray, shape (N, 3)
        Origins of the link's base frames, mm.
    theta : ndarray, shape (N,)
        Joint angles, rad.
    a : float
        Link length, mm.
    alpha : float
        Link twist, rad.

    Returns
    -------
    R_new : ndarray, shape (N, 3, 3)
    o_new : ndarray, shape (N, 3)
        The frames at the link's end, mm.
    """
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    # Rz(theta) Rx(alpha) (d = 0), and the link vector a * (cos, sin, 0) in the previous frame.
    local = np.zeros((*theta.shape, 3, 3))
    local[:, 0, 0], local[:, 0, 1], local[:, 0, 2] = ct, -st * ca, st * sa
    local[:, 1, 0], local[:, 1, 1], local[:, 1, 2] = st, ct * ca, -ct * sa
    local[:, 2, 1], local[:, 2, 2] = sa, ca
    o_new = o + a * (R[:, :, 0] * ct[:, None] + R[:, :, 1] * st[:, None])
    return R @ local, o_new


def signed_angle(
    initial: NDArray[np.float64],
    final: NDArray[np.float64],
    axis: NDArray[np.float64],
    projected: bool = False,
) -> NDArray[np.float64]:
    """Eq. 13: ``atan2(|L x L'|, L . L')``, signed by ``(L x L') . axis``.

    The magnitude is the full 3-D angle between the link's initial (default) and
    final directions, not the angle after projecting onto the joint's plane: the
    paper's Table 3 angles are reproduced only this way.  ``projected=True`` gives
    the projected angle ``atan2((L x L') . axis, L . L')`` (kept to document that).

    Parameters
    ----------
    initial, final : ndarray, shape (N, 3)
        The link's default and wanted directions (any length, mm).
    axis : ndarray, shape (N, 3)
        The joint axis.
    projected : bool
        The projected reading instead (not the paper's).

    Returns
    -------
    ndarray, shape (N,)
        Joint angles, rad.
    """
    c = np.cross(initial, final)
    if projected:
        return np.arctan2(np.einsum("ni,ni->n", c, axis), np.einsum("ni,ni->n", initial, final))
    mag = np.arctan2(vp.norm(c), np.einsum("ni,ni->n", initial, final))
    return np.where(np.einsum("ni,ni->n", c, axis) >= 0.0, mag, -mag)


def eq15_gamma(
    robot: Robot, q0: NDArray[np.float64], tp: NDArray[np.float64], lc: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The Eq. 15 change of theta_1: +-gamma where it brings the tip closer, else 0.

    ``theta_1' = theta_1 +- gamma``, ``gamma = asin(e / |TP - BP|)``.  Joint 1 turns the
    whole chain about the base z axis, so the candidate tips are the tip rotated by +-gamma.

    Parameters
    ----------
    robot : Robot
        The module.
    q0 : ndarray, shape (N, n)
        Joint angles before the correction, rad.
    tp : ndarray, shape (N, 3)
        Targets, mm, base frame.
    lc : ndarray, shape (N,)
        ``|TP - BP|``, mm.

    Returns
    -------
    ndarray, shape (N,)
        The change of theta_1, rad.
    """
    tip0 = fk(robot, q0)
    e0 = vp.norm(tip0 - tp)
    ok = lc > LENGTH_EPS_MM
    g = np.arcsin(np.clip(np.where(ok, e0 / np.where(ok, lc, 1.0), 0.0), 0.0, 1.0))
    e_plus = vp.norm(vp.rotate_z(tip0, g) - tp)
    e_minus = vp.norm(vp.rotate_z(tip0, -g) - tp)
    best = np.where(e_plus <= e_minus, g, -g)
    # "only applicable when [it] is closer to the actual target point" than theta_1.
    return np.where(np.minimum(e_plus, e_minus) < e0, best, 0.0)
