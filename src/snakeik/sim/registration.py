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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.rigid import RigidTransform, apply, fit_rigid, fre
from snakeik.model.validate import as_float_array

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
