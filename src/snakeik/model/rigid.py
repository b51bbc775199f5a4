"""Rigid transforms and their least-squares fit to point pairs (Arun / Kabsch-Umeyama), mm.

Geometry on the model: a scene's patient-to-robot registration (:mod:`snakeik.safety.anatomy`) and
the tracker experiment's registration (:mod:`snakeik.sim.registration`, which adds the error
measures FLE, TRE and their predictions) both fit with :func:`fit_rigid`.

References
----------
K. S. Arun, T. S. Huang, S. D. Blostein, "Least-squares fitting of two 3-D point sets",
IEEE Trans. PAMI 9 (1987) 698-700.
S. Umeyama, "Least-squares estimation of transformation parameters between two point
patterns", IEEE Trans. PAMI 13 (1991) 376-380.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.validate import as_float_array, check_finite

__all__ = ["RigidTransform", "apply", "fit_rigid", "fre"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RigidTransform:
    """``x -> R x + t``.

    Attributes
    ----------
    rotation : ndarray, shape (..., 3, 3)
        Proper rotations.
    translation : ndarray, shape (..., 3)
        Translations, mm.
    """

    rotation: Array
    translation: Array

    def apply(self, points: ArrayLike) -> Array:
        """Map points ``(..., m, 3)`` (mm) through the transform(s)."""
        p = as_float_array(points, "points")
        return np.einsum("...ij,...mj->...mi", self.rotation, p) + self.translation[..., None, :]

    def inverse(self) -> RigidTransform:
        """The inverse transform."""
        rt = np.swapaxes(self.rotation, -1, -2)
        return RigidTransform(rt, -np.einsum("...ij,...j->...i", rt, self.translation))

    def matrix(self) -> Array:
        """Homogeneous matrices ``(..., 4, 4)``."""
        out = np.zeros((*self.rotation.shape[:-2], 4, 4))
        out[..., :3, :3] = self.rotation
        out[..., :3, 3] = self.translation
        out[..., 3, 3] = 1.0
        return out


def apply(transform: RigidTransform, points: ArrayLike) -> Array:
    """``transform.apply(points)`` (a function, for symmetry with :func:`fit_rigid`)."""
    return transform.apply(points)


def _check_sets(source: ArrayLike, target: ArrayLike) -> tuple[Array, Array]:
    a = as_float_array(source, "source")
    b = as_float_array(target, "target")
    if a.ndim < 2 or a.shape[-1] != 3:
        raise ValueError(f"source must have shape (..., m, 3) in mm, got {a.shape}")
    if b.shape[-2:] != a.shape[-2:]:
        raise ValueError(f"target must have source's shape (..., {a.shape[-2]}, 3), got {b.shape}")
    if a.shape[-2] < 3:
        raise ValueError(f"a rigid fit needs at least 3 fiducials, got {a.shape[-2]}")
    check_finite(a, "source")
    check_finite(b, "target")
    return a, b


def fit_rigid(source: ArrayLike, target: ArrayLike) -> RigidTransform:
    """Least-squares rigid transform taking ``source`` points onto ``target`` (no scale).

    Minimises ``sum_k |R a_k + t - b_k|²`` over proper rotations (Arun et al. 1987 with
    Umeyama's 1991 sign correction, so a reflection is never returned).

    Parameters
    ----------
    source : array_like, shape (..., m, 3)
        Points in the source frame, mm (``m >= 3``, not collinear).
    target : array_like, shape (..., m, 3)
        Corresponding points in the target frame, mm.

    Returns
    -------
    RigidTransform
        With leading shape ``(...)``.

    Examples
    --------
    >>> import numpy as np
    >>> from snakeik.sim.registration import fit_rigid
    >>> a = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> fit = fit_rigid(a, a + [1.0, 2.0, 3.0])
    >>> fit.translation.round(12).tolist()
    [1.0, 2.0, 3.0]
    """
    a, b = _check_sets(source, target)
    ca = a.mean(axis=-2)
    cb = b.mean(axis=-2)
    h = np.einsum("...mi,...mj->...ij", a - ca[..., None, :], b - cb[..., None, :])  # covariance
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2)))
    d = np.where(d == 0.0, 1.0, d)
    s = np.ones((*h.shape[:-2], 3))
    s[..., 2] = d
    rot = np.swapaxes(vt, -1, -2) @ (s[..., :, None] * np.swapaxes(u, -1, -2))
    t = cb - np.einsum("...ij,...j->...i", rot, ca)
    return RigidTransform(rot, t)


def fre(transform: RigidTransform, source: ArrayLike, target: ArrayLike) -> Array:
    """Fiducial registration error: RMS of ``|T(a_k) - b_k|`` over the fiducials, mm, shape ``(...)``."""
    a, b = _check_sets(source, target)
    r = transform.apply(a) - b
    return np.sqrt(np.mean(np.sum(r * r, axis=-1), axis=-1))
