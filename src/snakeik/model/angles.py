"""Angles: the one ``TWO_PI`` and the one wrap function of snakeik (rad)."""

from __future__ import annotations

import math
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TWO_PI", "wrap_angle"]

#: A full turn, rad.
TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / TWO_PI
_PI = math.pi


@overload
def wrap_angle(angle: float) -> float: ...
@overload
def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]: ...
def wrap_angle(angle: float | ArrayLike) -> float | NDArray[np.float64]:
    """Angles wrapped into [-pi, pi), rad.

    Parameters
    ----------
    angle : float or array_like, shape (...)
        Angles, rad.  A Python ``float`` gives a ``float`` (for scalar callers); anything
        else gives a float64 array of the same shape.

    Returns
    -------
    float or ndarray, shape (...)
        ``angle - 2 pi k`` in [-pi, pi).
    """
    if type(angle) is float:
        return angle - TWO_PI * math.floor((angle + _PI) * _INV_TWO_PI)
    a = np.asarray(angle, dtype=float)
    # floor is several times faster than np.remainder on floats
    return a - TWO_PI * np.floor((a + _PI) * _INV_TWO_PI)
