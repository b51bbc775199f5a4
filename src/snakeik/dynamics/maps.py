"""The largest joint torques over a set of configurations (a "torque map"), and joint grids."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.dynamics.rnea import STANDARD_GRAVITY_MM_S2, gravity_torques
from snakeik.model.mass import MassModel
from snakeik.model.robot import Robot
from snakeik.model.validate import as_joints, check_int

__all__ = ["MAX_GRID_CONFIGS", "TorqueMap", "joint_grid", "torque_map"]

Array = NDArray[np.float64]

#: Most configurations of one :func:`joint_grid` (``per_joint ** n``).
MAX_GRID_CONFIGS = 5_000_000

#: Configurations per vectorised gravity call of :func:`torque_map`.
_CHUNK = 50_000


@dataclass(frozen=True)
class TorqueMap:
    """Static gravity torques over a set of configurations.

    Attributes
    ----------
    max_abs_nm : ndarray, shape (n,)
        Largest ``|tau_j|`` per joint, N·m.
    argmax : ndarray, shape (n,)
        Index (into the configurations) where each joint's maximum occurs.
    q_at_max : ndarray, shape (n, n)
        Row ``j``: the configuration where joint ``j``'s maximum occurs, rad.
    rms_nm : ndarray, shape (n,)
        Root mean square of ``tau_j`` over the configurations, N·m.
    count : int
        Number of configurations.
    """

    max_abs_nm: Array
    argmax: NDArray[np.intp]
    q_at_max: Array
    rms_nm: Array
    count: int


def joint_grid(robot: Robot, per_joint: int) -> Array:
    """Every combination of ``per_joint`` evenly spaced values inside each joint's limits.

    Parameters
    ----------
    robot : Robot
        The chain (``robot.limits``, rad; a full turn ``[-pi, pi]`` is sampled without its
        duplicate end point).
    per_joint : int
        Values per joint (``per_joint ** n <=`` :data:`MAX_GRID_CONFIGS`).

    Returns
    -------
    q : ndarray, shape (per_joint ** n, n)
        Last joint fastest, rad.
    """
    k = check_int(per_joint, "per_joint", minimum=1)
    if float(k) ** robot.n > MAX_GRID_CONFIGS:
        raise ValueError(
            f"per_joint={k} gives {k}^{robot.n} configurations, more than {MAX_GRID_CONFIGS:,} "
            "(snakeik.dynamics.maps.MAX_GRID_CONFIGS)"
        )
    axes = []
    for lo, hi in robot.limits:
        full = hi - lo >= 2.0 * np.pi - 1e-12
        axes.append(np.linspace(lo, hi, k, endpoint=not full) if k > 1 else np.array([0.5 * (lo + hi)]))
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=-1)


def torque_map(
    robot: Robot,
    q: ArrayLike,
    *,
    mass: MassModel | None = None,
    gravity_mm_s2: ArrayLike = STANDARD_GRAVITY_MM_S2,
) -> TorqueMap:
    """Largest static gravity torque per joint over the configurations ``q``.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (m, n)
        Configurations, rad (e.g. :func:`joint_grid`); computed in chunks, so millions fit.
    mass : MassModel, optional
        Mass model (default ``MassModel()``).
    gravity_mm_s2 : array_like, shape (3,)
        Gravity, mm/s² (default -Z).

    Returns
    -------
    TorqueMap
    """
    qa = as_joints(q, robot.n, "q").reshape(-1, robot.n)
    if qa.shape[0] == 0:
        raise ValueError("q must hold at least one configuration")
    best = np.full(robot.n, -1.0)
    where = np.zeros(robot.n, dtype=np.intp)
    sq = np.zeros(robot.n)
    for start in range(0, qa.shape[0], _CHUNK):
        tau = np.abs(
            gravity_torques(robot, qa[start : start + _CHUNK], mass=mass, gravity_mm_s2=gravity_mm_s2)
        )
        sq += (tau * tau).sum(axis=0)
        i = tau.argmax(axis=0)
        m = tau[i, np.arange(robot.n)]
        better = m > best
        best[better] = m[better]
        where[better] = start + i[better]
    return TorqueMap(
        max_abs_nm=best,
        argmax=where,
        q_at_max=qa[where].copy(),
        rms_nm=np.sqrt(sq / qa.shape[0]),
        count=int(qa.shape[0]),
    )
