"""Checks on every value that comes from the browser, before it reaches a solver.

The browser is outside the process: a value from it may be a string, a NaN, an
infinity, a number far outside the scene, a boolean, a list of the wrong length.
Each check here returns the clean value or raises :class:`RefusedValue`, whose
message the page shows (never a traceback).  Lengths in mm, angles in rad.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MAX_TARGET_MM",
    "RefusedValue",
    "check_choice",
    "check_number",
    "check_target",
    "target_bound_mm",
]

#: Largest absolute coordinate of a target the viewer accepts, mm, whatever the robot
#: (a bound of its own on top of :func:`target_bound_mm`).
MAX_TARGET_MM = 1.0e6


class RefusedValue(ValueError):
    """A value from the browser that the viewer refuses; the message is shown in the page."""


def check_number(value: object, name: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    """A finite real number in ``[lo, hi]``.

    Parameters
    ----------
    value : object
        What the browser sent (an int or float; bools, strings and None are refused).
    name : str
        The field, for the message.
    lo, hi : float
        Closed range of accepted values.

    Returns
    -------
    float

    Raises
    ------
    RefusedValue
        Naming ``name``, for anything else.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise RefusedValue(f"{name} must be a number, got {type(value).__name__}: {value!r:.40}")
    try:
        v = float(value)
    except OverflowError:
        raise RefusedValue(f"{name} must be a finite number, got a value too large for a float") from None
    if not math.isfinite(v):
        raise RefusedValue(f"{name} must be a finite number, got {v}")
    if not lo <= v <= hi:
        raise RefusedValue(f"{name} must be in [{lo:g}, {hi:g}], got {v:g}")
    return v


def target_bound_mm(reach_mm: float, base_point_mm: Sequence[float]) -> float:
    """Largest absolute coordinate accepted for a target: base point + 10 reaches (at least 1 m), mm.

    Parameters
    ----------
    reach_mm : float
        Sum of the robot's link lengths, mm.
    base_point_mm : sequence of 3 float
        World position of the robot's first joint, mm.
    """
    far = float(np.max(np.abs(np.asarray(base_point_mm, dtype=float)))) + 10.0 * float(reach_mm)
    return float(min(max(far, 1000.0), MAX_TARGET_MM))


def check_target(value: object, bound_mm: float = MAX_TARGET_MM) -> NDArray[np.float64]:
    """A target point ``(x, y, z)`` in mm, every coordinate finite and within ``bound_mm``.

    Parameters
    ----------
    value : sequence of 3 numbers
        What the browser sent.
    bound_mm : float
        Largest accepted absolute coordinate, mm (:func:`target_bound_mm`).

    Returns
    -------
    ndarray, shape (3,)
        mm.

    Raises
    ------
    RefusedValue
        For anything that is not three finite numbers in range.
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise RefusedValue(f"target must be three numbers (x, y, z in mm), got {type(value).__name__}")
    if len(value) != 3:
        raise RefusedValue(f"target must be three numbers (x, y, z in mm), got {len(value)}")
    b = min(float(bound_mm), MAX_TARGET_MM)
    return np.array(
        [check_number(v, f"target {axis} (mm)", -b, b) for v, axis in zip(value, "xyz", strict=True)]
    )


def check_choice(value: object, choices: Sequence[str], name: str) -> str:
    """One of ``choices`` (exact string match).

    Raises
    ------
    RefusedValue
        Naming ``name`` and the valid choices.
    """
    if not isinstance(value, str) or value not in choices:
        raise RefusedValue(f"{name} must be one of {list(choices)}, got {value!r:.40}")
    return value


def check_direction(value: object) -> NDArray[np.float64]:
    """A tool direction: three finite numbers, not all zero, returned as a unit vector.

    Parameters
    ----------
    value : sequence of 3 numbers
        What the browser (or a script) sent.

    Returns
    -------
    ndarray, shape (3,)

    Raises
    ------
    RefusedValue
        For anything else (bools included) or the zero vector.
    """
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        raise RefusedValue(f"direction must be three numbers (dx, dy, dz), got {value!r:.60}")
    d = np.array([check_number(v, "direction component") for v in value], dtype=float)
    norm = float(np.linalg.norm(d))
    if not norm > 0.0 or not math.isfinite(norm):
        raise RefusedValue("direction must not be the zero vector")
    return np.asarray(d / norm, dtype=float)
