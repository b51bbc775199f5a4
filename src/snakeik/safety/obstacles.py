"""Obstacles: spheres (``centers (m, 3)`` + ``radii (m,)``) and, with them, triangle meshes.

:class:`Spheres` are the paper's organs (Eq. 16); :class:`Obstacles` holds spheres and
:class:`~snakeik.safety.meshes.MeshObstacle` meshes together, as a scene file gives them.  Parts of
snakeik that take spheres only refuse a set with meshes, naming the meshes
(:class:`MeshesNotSupported`), rather than ignore them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.validate import as_float_array, check_finite

if TYPE_CHECKING:
    from snakeik.safety.meshes import MeshObstacle

__all__ = ["MeshesNotSupported", "Obstacles", "ObstaclesLike", "Spheres"]


class MeshesNotSupported(ValueError):
    """Mesh obstacles were given to a part of snakeik that takes spheres only (a ``ValueError``)."""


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
        meshes = getattr(value, "meshes", ())
        if meshes:
            raise MeshesNotSupported(
                f"{name} include mesh obstacles ({', '.join(repr(m.name) for m in meshes)}); this function "
                "takes spheres only so far (docs/anatomy.md lists the parts that accept meshes)"
            )
        if isinstance(value, (tuple, list)):
            if len(value) == 2:
                return cls(value[0], value[1])
        elif hasattr(value, "centers") and hasattr(value, "radii"):
            return cls(value.centers, value.radii, getattr(value, "names", None))
        raise TypeError(
            f"{name} must be snakeik.Spheres or (centers (m, 3), radii (m,)), got {type(value).__name__}"
        )


@dataclass(frozen=True, eq=False)
class Obstacles:
    """Spheres and meshes together (a scene's ``[[obstacles]]``).

    Parameters
    ----------
    spheres : Spheres
        The spherical obstacles, mm.
    meshes : tuple of MeshObstacle
        The mesh obstacles, in the robot's world frame, mm.
    mesh_frame : ndarray, shape (4, 4), optional
        When the points handed to the meshes are in another frame than the meshes (a solver's base
        frame): the pose of that frame in the meshes' frame, ``x_mesh = F x``, mm.  ``None``: the same
        frame.  The spheres are always in the points' frame.

    Notes
    -----
    Reports over obstacles (``CollisionReport.clearance_mm``, ``names``) list the spheres first,
    then the meshes.  ``centers`` and ``radii`` exist for the parts that take spheres only: they
    raise :class:`MeshesNotSupported` when meshes are present, so no mesh is ignored silently.
    """

    spheres: Spheres
    meshes: tuple[MeshObstacle, ...] = ()
    mesh_frame: NDArray[np.float64] | None = None

    def mesh_points(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points ``(..., 3)`` in the points' frame, expressed in the meshes' frame, mm."""
        if self.mesh_frame is None:
            return points
        F = self.mesh_frame
        out: NDArray[np.float64] = points @ F[:3, :3].T + F[:3, 3]
        return out

    def __len__(self) -> int:
        return len(self.spheres) + len(self.meshes)

    @property
    def names(self) -> tuple[str, ...]:
        """Obstacle names: the spheres', then the meshes'."""
        return self.spheres.names + tuple(m.name for m in self.meshes)

    def _spheres_only(self) -> Spheres:
        if self.meshes:
            return Spheres.coerce(self)  # raises MeshesNotSupported naming the meshes
        return self.spheres

    @property
    def centers(self) -> NDArray[np.float64]:
        """Sphere centers, shape (m, 3), mm (an error when meshes are present)."""
        return self._spheres_only().centers

    @property
    def radii(self) -> NDArray[np.float64]:
        """Sphere radii, shape (m,), mm (an error when meshes are present)."""
        return self._spheres_only().radii

    @classmethod
    def coerce(cls, value: object, name: str = "obstacles") -> Obstacles:
        """Accept spheres, meshes or both and return :class:`Obstacles`.

        Parameters
        ----------
        value : Obstacles, Spheres, MeshObstacle, a scene, (centers, radii), or a list of MeshObstacle
            The obstacles, mm.
        name : str
            Argument name for the error message.

        Returns
        -------
        Obstacles
        """
        from snakeik.safety.meshes import MeshObstacle

        if isinstance(value, cls):
            return value
        if isinstance(value, MeshObstacle):
            return cls(Spheres(np.zeros((0, 3)), np.zeros(0)), (value,))
        inner = getattr(value, "obstacles", None)
        if isinstance(inner, cls):  # a scene
            return inner
        if isinstance(value, (list, tuple)) and value and all(isinstance(v, MeshObstacle) for v in value):
            return cls(Spheres(np.zeros((0, 3)), np.zeros(0)), tuple(value))
        return cls(Spheres.coerce(value, name))  # type: ignore[arg-type]
