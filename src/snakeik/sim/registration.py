"""Point-based rigid registration (Arun / Kabsch-Umeyama) and its error measures FLE, FRE, TRE.

The vocabulary of image-guided surgery (Fitzpatrick, West & Maurer 1998):

* **FLE**, fiducial localisation error: the error in locating one fiducial (here: the tracker's
  noise on a fiducial marker);
* **FRE**, fiducial registration error: RMS distance between the registered measured
  fiducials and their true positions after the least-squares fit -- what a registration
  reports, and a poor predictor of what matters;
* **TRE**, target registration error: the distance between a target point mapped through the
  estimated transform and through the true one.

Lengths in mm.

References
----------
K. S. Arun, T. S. Huang, S. D. Blostein, "Least-squares fitting of two 3-D point sets",
IEEE Trans. PAMI 9 (1987) 698-700.
S. Umeyama, "Least-squares estimation of transformation parameters between two point
patterns", IEEE Trans. PAMI 13 (1991) 376-380.
J. M. Fitzpatrick, J. B. West, C. R. Maurer Jr., "Predicting error in rigid-body point-based
registration", IEEE Trans. Med. Imaging 17 (1998) 694-702, Eq. (46) (TRE) and Eq. (10) (FRE).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.validate import as_float_array, check_finite

__all__ = [
    "RigidTransform",
    "apply",
    "fit_rigid",
    "fre",
    "predicted_fre_rms",
    "predicted_tre_rms",
    "tre",
]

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


def tre(estimate: RigidTransform, truth: RigidTransform, targets: ArrayLike) -> Array:
    """Target registration error ``|T_est(p) - T_true(p)|`` for points ``(..., k, 3)``, mm, ``(..., k)``."""
    d = estimate.apply(targets) - truth.apply(targets)
    return np.sqrt(np.sum(d * d, axis=-1))


def predicted_fre_rms(fle_rms_mm: float, n_fiducials: int) -> float:
    """Expected RMS FRE for isotropic FLE: ``sqrt((1 - 2/N)) FLE_rms`` (Fitzpatrick et al. Eq. 10).

    Parameters
    ----------
    fle_rms_mm : float
        RMS fiducial localisation error (3-D), mm.
    n_fiducials : int
        Number of fiducials N.

    Returns
    -------
    float
        mm.
    """
    return math.sqrt(max(0.0, 1.0 - 2.0 / n_fiducials)) * float(fle_rms_mm)


def predicted_tre_rms(fiducials: ArrayLike, targets: ArrayLike, fle_rms_mm: float) -> Array:
    """Fitzpatrick's closed-form RMS TRE for isotropic, independent FLE.

    ``<TRE²(r)> = <FLE²>/N (1 + 1/3 sum_k d_k² / f_k²)`` (Fitzpatrick, West & Maurer 1998,
    Eq. 46): ``d_k`` is the distance of the target from the k-th principal axis of the fiducial
    configuration and ``f_k`` the RMS distance of the fiducials from that axis.

    Parameters
    ----------
    fiducials : array_like, shape (m, 3)
        Fiducial positions, mm.
    targets : array_like, shape (..., 3)
        Target positions, mm (same frame).
    fle_rms_mm : float
        RMS (3-D) fiducial localisation error, mm.

    Returns
    -------
    ndarray, shape (...)
        Predicted RMS TRE, mm (the prediction is first-order in FLE).
    """
    f = as_float_array(fiducials, "fiducials")
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] < 3:
        raise ValueError(f"fiducials must have shape (m >= 3, 3), got {f.shape}")
    p = as_float_array(targets, "targets")
    c = f.mean(axis=0)
    fc = f - c
    _, _, vt = np.linalg.svd(fc)  # principal axes of the configuration: rows of vt
    coords = fc @ vt.T  # (m, 3) in principal axes
    pc = (p - c) @ vt.T  # (..., 3)
    ratio = np.zeros(p.shape[:-1])
    for k in range(3):
        others = [i for i in range(3) if i != k]
        f2 = np.mean(np.sum(coords[:, others] ** 2, axis=1))
        d2 = np.sum(pc[..., others] ** 2, axis=-1)
        ratio = ratio + d2 / f2
    n = f.shape[0]
    return np.sqrt(float(fle_rms_mm) ** 2 / n * (1.0 + ratio / 3.0))
