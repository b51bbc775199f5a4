"""How the paper's Eq. 16 detector disagrees with the exact capsule test.

Used by ``benchmarks/bench_safety.py`` (the detector table of ``docs/safety.md``);
the detectors themselves live in :mod:`snakeik.safety.collision`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.robot import Robot
from snakeik.model.tolerances import LINK_RADIUS_MM
from snakeik.safety.collision import check_collisions
from snakeik.safety.obstacles import ObstaclesLike

__all__ = ["detector_confusion"]


def _counts(truth: NDArray[np.bool_], flag: NDArray[np.bool_]) -> dict[str, Any]:
    truth, flag = np.asarray(truth).ravel(), np.asarray(flag).ravel()
    tp = int(np.count_nonzero(truth & flag))
    fp = int(np.count_nonzero(~truth & flag))
    fn = int(np.count_nonzero(truth & ~flag))
    tn = int(np.count_nonzero(~truth & ~flag))
    return {
        "total": int(truth.size),
        "tp": tp,
        "fp": fp,
        "fn": fn,
        "tn": tn,
        "false_positive_rate": fp / (fp + tn) if fp + tn else float("nan"),
        "false_negative_rate": fn / (fn + tp) if fn + tp else float("nan"),
        "exact_flag_rate": (tp + fn) / truth.size if truth.size else float("nan"),
        "paper_flag_rate": (tp + fp) / truth.size if truth.size else float("nan"),
    }


def detector_confusion(
    robot: Robot,
    q: ArrayLike,
    obstacles: ObstaclesLike,
    *,
    link_radius: float = LINK_RADIUS_MM,
    center: str = "joint",
) -> dict[str, Any]:
    """How Eq. 16 disagrees with the exact capsule test on the same configurations.

    Parameters
    ----------
    robot : Robot
        The chain.
    q : array_like, shape (..., n)
        Joint angles, rad.
    obstacles : Spheres or (centers (m, 3), radii (m,))
        Obstacles, mm.
    link_radius : float
        Capsule radius for the exact test, mm.
    center : {"joint", "midpoint"}
        Eq. 16's circle center.

    Returns
    -------
    dict
        ``"link_radius_mm"``, ``"center"``, and for ``"pairs"`` (every link-obstacle
        pair of every configuration) and ``"configurations"`` (any pair flagged):
        counts ``tp, fp, fn, tn`` with the exact test as truth,
        ``false_positive_rate = fp / (fp + tn)`` (Eq. 16 flags a pair the exact test
        finds clear), ``false_negative_rate = fn / (fn + tp)`` (Eq. 16 misses a real
        collision), and ``flag_rate`` of each detector.

    References
    ----------
    Omisore et al. (2017), Eq. 16.
    """
    exact = check_collisions(robot, q, obstacles, detector="capsule", link_radius=link_radius)
    paper = check_collisions(robot, q, obstacles, detector="paper", center=center)
    return {
        "link_radius_mm": float(link_radius),
        "center": center,
        "pairs": _counts(exact.collides, paper.collides),
        "configurations": _counts(exact.any, paper.any),
    }
