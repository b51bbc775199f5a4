"""Spherical obstacles.  Spheres are data: ``centers (m, 3)`` + ``radii (m,)``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.validate import as_float_array, check_finite

__all__ = ["ObstaclesLike", "Spheres"]


class _HasSpheres(Protocol):
    """Anything with ``centers`` and ``radii`` (a :class:`Spheres`, a scene)."""

    @property
    def centers(self) -> ArrayLike: ...

    @property
    def radii(self) -> ArrayLike: ...


#: What an ``obstacles`` argument accepts: :class:`Spheres`, an object with
#: ``.centers`` and ``.radii`` (e.g. a scene), or a ``(centers, radii)`` pair.
ObstaclesLike = Union["Spheres", _HasSpheres, tuple[ArrayLike, ArrayLike], list[ArrayLike]]


@dataclass(frozen=True, eq=False, init=False)
class Spheres:
    """A set of spherical obstacles (in the paper's scenes: organs).

    Parameters
    ----------
    centers : array_like, shape (m, 3)
        Sphere centers, mm.
    radii : array_like, shape (m,)
        Sphere radii, mm (>= 0).
    names : tuple of str, optional
        One name per sphere (default ``obstacle1``, ``obstacle2``, ...).

    Raises
    ------
    ValueError
        For a wrong shape, a non-finite value, a negative radius or a wrong
        number of names.

    Examples
    --------
    >>> from snakeik import Spheres
    >>> s = Spheres([[0.0, 0.0, 50.0]], [10.0], ("liver",))
    >>> len(s), s.names
    (1, ('liver',))
    """

    centers: NDArray[np.float64]
    radii: NDArray[np.float64]
    names: tuple[str, ...]

    def __init__(self, centers: ArrayLike, radii: ArrayLike, names: Sequence[str] | None = None) -> None:
        c = as_float_array(centers, "centers")
        if c.size == 0:
            c = c.reshape(0, 3)
        if c.ndim != 2 or c.shape[1] != 3:
            raise ValueError(f"centers must have shape (m, 3) (x, y, z in mm), got shape {c.shape}")
        check_finite(c, "centers")
        r = as_float_array(radii, "radii").reshape(-1)
        if r.shape != (c.shape[0],):
            raise ValueError(f"radii must have shape ({c.shape[0]},) (one per center), got shape {r.shape}")
        check_finite(r, "radii", last_axis=False)
        if (r < 0).any():
            i = int(np.argmax(r < 0))
            raise ValueError(f"radii must be >= 0 mm; sphere {i} has radius {r[i]}")
        labels = tuple(names) if names is not None else tuple(f"obstacle{i + 1}" for i in range(r.size))
        if len(labels) != r.size:
            raise ValueError(f"names must have one entry per sphere ({r.size}), got {len(labels)}")
        for key, val in (("centers", c), ("radii", r)):
            val = np.array(val, dtype=np.float64)
            val.setflags(write=False)
            object.__setattr__(self, key, val)
        object.__setattr__(self, "names", tuple(str(n) for n in labels))

    def __len__(self) -> int:
        return int(self.radii.size)

    @classmethod
    def coerce(cls, value: ObstaclesLike, name: str = "obstacles") -> Spheres:
        """Accept any form of obstacles and return :class:`Spheres`.

        Parameters
        ----------
        value : Spheres, object with ``centers`` and ``radii``, or (centers, radii)
            The obstacles (e.g. a scene), mm.
        name : str
            Argument name for the error message.

        Returns
        -------
        Spheres

        Raises
        ------
        TypeError
            If ``value`` has none of these forms.
        """
        if isinstance(value, cls):
            return value
        if isinstance(value, (tuple, list)):
            if len(value) == 2:
                return cls(value[0], value[1])
        elif hasattr(value, "centers") and hasattr(value, "radii"):
            return cls(value.centers, value.radii, getattr(value, "names", None))
        raise TypeError(
            f"{name} must be snakeik.Spheres or (centers (m, 3), radii (m,)), got {type(value).__name__}"
        )
