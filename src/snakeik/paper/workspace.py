"""The paper's complete-workspace grids (Table 4) and seeded subsamples.

* two-link: each joint on 441 values over [-pi, pi) (step 2*pi/441 ~ 0.01425 rad),
  441^2 = 194,481 configurations;
* four-link: each joint in {-3.0, -2.7, ..., 3.0} (21 values, step 0.3 rad),
  21^4 = 194,481 configurations.

Targets are the FK of the grid, so every target is reachable by construction.
"""

from __future__ import annotations

import math

import numpy as np

from snakeik.model.kinematics import fk
from snakeik.model.robot import Robot

__all__ = ["paper_grid_values", "paper_workspace", "paper_workspace_joints", "subsample_indices"]

#: Seed of the fixed subsample used by quick runs and CI.
QUICK_SEED = 20170101


def paper_grid_values(n_links: int) -> np.ndarray:
    """Per-joint grid values of Table 4 for a 2- or 4-link module, rad."""
    if n_links == 2:
        return -math.pi + 2 * math.pi * np.arange(441) / 441
    if n_links == 4:
        return np.round(np.arange(-10, 11) * 0.3, 10)
    raise ValueError(f"the paper defines workspaces for 2 or 4 links, got n_links={n_links}")


def paper_workspace_joints(n_links: int) -> np.ndarray:
    """All grid configurations, shape (194481, n_links), rad (last joint fastest)."""
    g = paper_grid_values(n_links)
    mesh = np.meshgrid(*([g] * n_links), indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=-1)


def paper_workspace(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """``(q, targets)`` of the paper's workspace for a 2- or 4-link robot.

    Returns
    -------
    q : ndarray, shape (194481, n)
    targets : ndarray, shape (194481, 3)
        ``fk(robot, q)`` in mm.
    """
    q = paper_workspace_joints(robot.n)
    return q, fk(robot, q)


def subsample_indices(total: int, k: int, seed: int = QUICK_SEED) -> np.ndarray:
    """Sorted indices of a seeded random subsample of ``k`` out of ``total``."""
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(total, size=min(k, total), replace=False))
