"""Pareto fronts of sweep results: which designs no other design beats on every objective."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["pareto_mask"]

#: Rows compared at once (bounds the (block, N, k) comparison array).
_BLOCK = 512


def pareto_mask(values: ArrayLike, maximize: Sequence[bool]) -> NDArray[np.bool_]:
    """Which rows are Pareto-optimal (non-dominated).

    Row ``a`` dominates row ``b`` when it is at least as good on every objective and better
    on one.  Rows with a NaN objective are never on the front (and dominate nothing); rows
    that tie on every objective are all on it.

    Parameters
    ----------
    values : array_like, shape (N, k)
        Objective values, one column per objective.
    maximize : sequence of bool, length k
        Per objective: larger is better (True) or smaller is better (False).

    Returns
    -------
    ndarray of bool, shape (N,)

    Examples
    --------
    >>> pareto_mask([[1.0, 5.0], [2.0, 6.0], [3.0, 9.0]], [True, False]).tolist()
    [True, True, True]
    >>> pareto_mask([[1.0, 5.0], [2.0, 4.0]], [True, False]).tolist()
    [False, True]
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError(f"values must have shape (N, k), got {v.shape}")
    if len(maximize) != v.shape[1]:
        raise ValueError(f"maximize must have one entry per objective ({v.shape[1]}), got {len(maximize)}")
    sign = np.where(np.asarray(maximize, dtype=bool), 1.0, -1.0)
    g = v * sign  # larger is better on every column
    ok = ~np.isnan(g).any(axis=1)
    front = ok.copy()
    cand = g[ok]
    idx = np.flatnonzero(ok)
    for s in range(0, len(idx), _BLOCK):
        b = cand[s : s + _BLOCK]
        ge = (cand[None, :, :] >= b[:, None, :]).all(axis=2)  # (block, M): other >= this everywhere
        gt = (cand[None, :, :] > b[:, None, :]).any(axis=2)
        dominated = (ge & gt).any(axis=1)
        front[idx[s : s + _BLOCK]] = ~dominated
    return front
