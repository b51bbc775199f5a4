"""Timed joint trajectories through way-points: quintic rest-to-rest segments.

Each segment between consecutive way-points follows ``q(s) = q0 + (q1 - q0)(10 s^3 - 15 s^4 +
6 s^5)``, ``s = t / T``, which starts and ends at rest with zero acceleration, so ``qd`` and
``qdd`` are analytic (no finite differences) and continuous.  A segment's duration ``T`` is the
shortest that keeps every joint within a velocity and an acceleration limit: the peak speed of
the quintic is ``15/8 |dq| / T`` and its peak acceleration ``10 / sqrt(3) |dq| / T²``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.validate import as_float_array, check_finite, check_int, check_positive

__all__ = ["Trajectory", "quintic_trajectory"]

Array = NDArray[np.float64]

_PEAK_VEL = 15.0 / 8.0
_PEAK_ACC = 10.0 / math.sqrt(3.0)


@dataclass(frozen=True)
class Trajectory:
    """A sampled joint trajectory.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Time stamps, s.
    q, qd, qdd : ndarray, shape (m, n)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s²).
    segment : ndarray, shape (m,)
        Index of the way-point segment each sample belongs to.
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array
    segment: NDArray[np.intp]


def quintic_trajectory(
    waypoints: ArrayLike,
    *,
    velocity_limit_rad_s: float,
    acceleration_limit_rad_s2: float,
    samples_per_segment: int = 50,
) -> Trajectory:
    """Rest-to-rest quintic segments through ``waypoints``, as fast as the limits allow.

    Parameters
    ----------
    waypoints : array_like, shape (k, n)
        Joint way-points, rad (``k >= 2``).
    velocity_limit_rad_s : float
        Per-joint speed limit, rad/s (e.g. ``ActuatorModel.velocity_limit_rad_s``).
    acceleration_limit_rad_s2 : float
        Per-joint acceleration limit, rad/s².
    samples_per_segment : int
        Samples per segment (the end point of the last one is included).

    Returns
    -------
    Trajectory
    """
    w = as_float_array(waypoints, "waypoints")
    if w.ndim != 2 or w.shape[0] < 2:
        raise ValueError(f"waypoints must have shape (k >= 2, n), got {w.shape}")
    check_finite(w, "waypoints")
    v = check_positive(velocity_limit_rad_s, "velocity_limit_rad_s")
    a = check_positive(acceleration_limit_rad_s2, "acceleration_limit_rad_s2")
    k = check_int(samples_per_segment, "samples_per_segment", minimum=2, maximum=1_000_000)
    ts, qs, qds, qdds, segs = [], [], [], [], []
    t0 = 0.0
    last = w.shape[0] - 2
    for i in range(w.shape[0] - 1):
        dq = w[i + 1] - w[i]
        span = float(np.abs(dq).max())
        T = max(_PEAK_VEL * span / v, math.sqrt(_PEAK_ACC * span / a), 1e-9)
        s = np.linspace(0.0, 1.0, k, endpoint=i == last)
        blend = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
        dblend = 30.0 * s**2 * (1.0 - s) ** 2 / T
        ddblend = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (T * T)
        ts.append(t0 + s * T)
        qs.append(w[i] + blend[:, None] * dq)
        qds.append(dblend[:, None] * dq)
        qdds.append(ddblend[:, None] * dq)
        segs.append(np.full(k, i, dtype=np.intp))
        t0 += T
    return Trajectory(
        t=np.concatenate(ts),
        q=np.concatenate(qs),
        qd=np.concatenate(qds),
        qdd=np.concatenate(qdds),
        segment=np.concatenate(segs),
    )
