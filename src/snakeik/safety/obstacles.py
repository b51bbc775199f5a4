"""Spherical obstacles (organs).  Spheres are data: ``centers (m, 3)`` + ``radii (m,)``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snakeik.model.validate import as_float_array, check_finite

__all__ = ["Spheres"]


@dataclass(frozen=True, eq=False)
class Spheres:
    """A set of spherical organs.

    Parameters
    ----------
    centers : array_like, shape (m, 3)
        Sphere centres, mm.
    radii : array_like, shape (m,)
        Sphere radii, mm (>= 0).
    names : tuple of str, optional
        One name per sphere (default ``organ1``, ``organ2``, ...).
    """

    centers: np.ndarray
    radii: np.ndarray
    names: tuple = None

    def __post_init__(self):
        c = as_float_array(self.centers, "centers")
        if c.size == 0:
            c = c.reshape(0, 3)
        if c.ndim != 2 or c.shape[1] != 3:
            raise ValueError(f"centers must have shape (m, 3) (x, y, z in mm), got shape {c.shape}")
        check_finite(c, "centers")
        r = as_float_array(self.radii, "radii").reshape(-1)
        if r.shape != (c.shape[0],):
            raise ValueError(f"radii must have shape ({c.shape[0]},) (one per centre), got shape {r.shape}")
        check_finite(r, "radii", last_axis=False)
        if (r < 0).any():
            i = int(np.argmax(r < 0))
            raise ValueError(f"radii must be >= 0 mm; sphere {i} has radius {r[i]}")
        names = tuple(self.names) if self.names is not None else tuple(f"organ{i + 1}" for i in range(r.size))
        if len(names) != r.size:
            raise ValueError(f"names must have one entry per sphere ({r.size}), got {len(names)}")
        for key, val in (("centers", c), ("radii", r)):
            val = np.array(val, dtype=np.float64)
            val.setflags(write=False)
            object.__setattr__(self, key, val)
        object.__setattr__(self, "names", tuple(str(n) for n in names))

    def __len__(self) -> int:
        return int(self.radii.size)

    @classmethod
    def coerce(cls, value, name: str = "obstacles") -> Spheres:
        """Accept a :class:`Spheres`, a ``(centers, radii)`` pair, or an object with
        ``.centers`` and ``.radii`` (e.g. a scene)."""
        if isinstance(value, cls):
            return value
        if hasattr(value, "centers") and hasattr(value, "radii"):
            return cls(value.centers, value.radii, getattr(value, "names", None))
        if isinstance(value, (tuple, list)) and len(value) == 2:
            return cls(*value)
        raise TypeError(
            f"{name} must be snakeik.Spheres or (centers (m, 3), radii (m,)), got {type(value).__name__}"
        )
