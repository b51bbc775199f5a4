"""Argument checks shared by every public entry point.

Messages name the argument, what was expected, what came, and for a batch the
first offending index (the style of scipy's rigid-transform errors).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Collection, Iterable
from typing import SupportsFloat, SupportsIndex

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _first_bad_index(mask: NDArray[np.bool_]) -> tuple[int, ...]:
    idx = np.argwhere(mask)[0]
    return tuple(int(i) for i in idx)


def as_float_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """Convert ``value`` to a float64 array, raising a clear error if non-numeric.

    Parameters
    ----------
    value : array_like
        Anything numeric.
    name : str
        Argument name used in error messages.

    Returns
    -------
    ndarray
        ``value`` itself when it already is a float64 array.

    Raises
    ------
    TypeError
        If ``value`` is not numeric.
    """
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        return value
    what = f"{name} must be numeric (array_like of float)"
    if isinstance(value, (bool, np.bool_, str, bytes)) or value is None:
        raise TypeError(f"{what}, got {type(value).__name__}: {value!r}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise TypeError(f"{what}, got {type(value).__name__}: {exc}") from None
    # booleans, complex numbers and strings are not lengths or angles (true is not 1)
    if raw.dtype.kind in "bcUSV" or (raw.dtype.kind == "O" and _has_non_real(raw)):
        raise TypeError(f"{what}, got {raw.dtype} values: {value!r:.80}")
    if isinstance(value, (list, tuple)) and raw.dtype.kind in "iuf" and _has_bool(value):
        # numpy makes [True, 0, 50] an int array and [1.5, True] a float one: True would be 1
        raise TypeError(f"{what}, got a bool in {type(value).__name__} {value!r:.80}")
    try:
        return np.asarray(raw, dtype=np.float64)
    except OverflowError:  # a Python int beyond the float range (10**400)
        raise ValueError(f"{name} must be finite (no NaN or inf): a value is too large for a float") from None
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what}, got {type(value).__name__}: {exc}") from None


def _has_bool(value: list[object] | tuple[object, ...]) -> bool:
    """Whether a (nested) list or tuple holds a bool or a bool array anywhere.

    One nesting level at a time, by the set of element types (C loops): a 100,000 x 3 list of
    floats takes a fraction of what ``np.asarray`` takes to convert it.
    """
    level: Iterable[object] = value
    while True:
        items = list(level)
        types = set(map(type, items))
        if bool in types or np.bool_ in types:
            return True
        if any(issubclass(t, np.ndarray) for t in types) and any(
            isinstance(v, np.ndarray) and v.dtype.kind == "b" for v in items
        ):
            return True
        nested = [t for t in types if issubclass(t, (list, tuple))]
        if not nested:
            return False
        if len(nested) == len(types):  # every element a list or tuple (rows of points)
            level = itertools.chain.from_iterable(items)  # type: ignore[arg-type]
        else:
            level = itertools.chain.from_iterable(v for v in items if isinstance(v, (list, tuple)))


def _has_non_real(raw: NDArray[np.object_]) -> bool:
    # an object array (mixed input, huge Python ints): a bool, complex or str in it is not a number
    return any(isinstance(v, (bool, np.bool_, str, bytes, complex, np.complexfloating)) for v in raw.flat)


def check_finite(arr: NDArray[np.float64], name: str, last_axis: bool = True) -> None:
    """Raise ``ValueError`` naming the first non-finite entry of ``arr``.

    Parameters
    ----------
    arr : ndarray
        Values to check.
    name : str
        Argument name used in error messages.
    last_axis : bool
        The last axis is one vector (``(..., k)``): name the batch index of the
        first bad vector rather than the whole array.

    Raises
    ------
    ValueError
        If any entry is NaN or infinite.
    """
    if not np.isfinite(arr).all():
        bad = ~np.isfinite(arr)
        if last_axis and arr.ndim >= 1:
            row: NDArray[np.bool_] = np.asarray(bad.any(axis=-1))
            if row.ndim == 0:
                raise ValueError(f"{name} must be finite (no NaN or inf), got {arr.tolist()}")
            i = _first_bad_index(row)
            raise ValueError(
                f"{name} must be finite (no NaN or inf); first bad entry at batch index "
                f"{i if len(i) > 1 else i[0]}: {arr[i].tolist()}"
            )
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr!r}")


def as_vectors(value: ArrayLike, size: int, name: str, what: str) -> NDArray[np.float64]:
    """Return ``value`` as a finite float64 array of shape ``(..., size)``.

    Parameters
    ----------
    value : array_like, shape (..., size)
    size : int
        Required length of the last axis.
    name : str
        Argument name used in error messages.
    what : str
        Human description of the last axis, e.g. ``"x, y, z in mm"``.

    Returns
    -------
    ndarray, shape (..., size)

    Raises
    ------
    ValueError
        For a wrong last axis or a non-finite entry (naming the first bad batch index).
    """
    arr = as_float_array(value, name)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(f"{name} must have shape (..., {size}) ({what}), got shape {arr.shape}")
    check_finite(arr, name)
    return arr


def as_points(value: ArrayLike, name: str = "targets") -> NDArray[np.float64]:
    """Finite float64 points of shape ``(..., 3)`` in mm.

    Parameters
    ----------
    value : array_like, shape (..., 3)
        Points, mm.
    name : str
        Argument name used in error messages.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    if type(value) is np.ndarray and value.shape == (3,) and value.dtype == np.float64:
        # one point: plain floats are much cheaper to check than a numpy reduction
        x, y, z = value.tolist()
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            return value
    return as_vectors(value, 3, name, "x, y, z in mm")


def as_joints(value: ArrayLike, n: int, name: str = "q") -> NDArray[np.float64]:
    """Finite float64 joint vectors of shape ``(..., n)`` in rad.

    Parameters
    ----------
    value : array_like, shape (..., n)
        Joint angles, rad.
    n : int
        Number of joints.
    name : str
        Argument name used in error messages.

    Returns
    -------
    ndarray, shape (..., n)
    """
    return as_vectors(value, n, name, f"{n} joint angles in rad")


def as_per_target_joints(value: ArrayLike, n: int, count: int, name: str) -> NDArray[np.float64]:
    """Joint vectors for ``count`` targets: one configuration, or one row per target.

    For options such as ``reference``: shape ``(n,)`` (or any shape of ``n`` values with leading
    ones, e.g. ``(1, n)``) is one configuration for every target; ``(count, n)`` is one per
    target.  Any other shape is refused, even of the right size: ``(2, 3, n)`` for 6 targets
    would otherwise be paired row by row with targets it was not laid out for (issue #26).

    Parameters
    ----------
    value : array_like, shape (n,) or (count, n)
        Joint angles, rad.
    n : int
        Number of joints.
    count : int
        Number of targets (the targets flattened to ``(count, 3)``).
    name : str
        Argument name used in error messages.

    Returns
    -------
    ndarray, shape (1, n) or (count, n)

    Raises
    ------
    ValueError
        One line naming ``name``, the shapes accepted and the shape given.
    """
    arr = as_joints(value, n, name)
    if arr.size == n:
        return arr.reshape(1, n)
    if arr.shape == (count, n):
        return arr
    raise ValueError(
        f"{name} must have shape ({n},) or one row per target ({count}, {n}), got shape {arr.shape} "
        "(another shape of that size is not paired with the targets row by row)"
    )


def check_choice(value: str, choices: Collection[str], name: str) -> str:
    """Raise ``ValueError`` unless ``value`` is one of ``choices``.

    Parameters
    ----------
    value : str
        The option given.
    choices : collection of str
        Accepted values.
    name : str
        Option name used in error messages.

    Returns
    -------
    str
        ``value``.
    """
    if value not in choices:
        raise ValueError(f"{name} must be one of {sorted(choices)}, got {value!r}")
    return value


def check_positive(value: SupportsFloat | SupportsIndex | str, name: str, allow_zero: bool = False) -> float:
    """Return ``value`` as float, raising unless it is finite and > 0 (or >= 0).

    Parameters
    ----------
    value : float
        The number given.
    name : str
        Argument name used in error messages.
    allow_zero : bool
        Accept 0.

    Returns
    -------
    float
    """
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except OverflowError:
        raise ValueError(f"{name} must be finite, got an integer too large for a float") from None
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return v


def check_bool(value: object, name: str) -> bool:
    """Return ``value`` as bool, raising unless it is a bool (or numpy bool).

    Parameters
    ----------
    value : bool
        The flag given (``0``/``1`` and strings are rejected: a typo must not switch an option).
    name : str
        Argument name used in error messages.

    Returns
    -------
    bool
    """
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_int(value: object, name: str, minimum: int = 0, maximum: int | None = None) -> int:
    """Return ``value`` as int, raising unless it is an integer >= ``minimum``.

    Parameters
    ----------
    value : int
        The number given (``bool`` is rejected).
    name : str
        Argument name used in error messages.
    minimum : int
        Smallest accepted value.
    maximum : int, optional
        Largest accepted value (a size bound from :mod:`snakeik.model.bounds`).

    Returns
    -------
    int
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name} must be <= {maximum} (a size bound, snakeik.model.bounds), got {value!r}")
    return int(value)
