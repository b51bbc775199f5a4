"""An optical tracker (Polaris-class) looking at the robot from a frame the robot does not know.

The paper measured the tip with an NDI passive marker tracked by a Polaris Spectra.  Model:

* each reported marker position carries independent isotropic Gaussian noise with a 3-D RMS
  of :attr:`TrackerModel.noise_rms_mm` (default 0.25 mm, NDI's published volumetric accuracy of
  the Polaris Spectra for a single marker, "0.25 mm RMS"); per axis that is
  ``noise_rms_mm / sqrt(3)``;
* frames come at :attr:`TrackerModel.rate_hz` (default 60 Hz, the Spectra's standard rate); a
  measurement averages :attr:`TrackerModel.frames` frames.  Averaging reduces the noise only by
  ``sqrt(frames)`` if it is frame-to-frame jitter: NDI's 0.25 mm is an accuracy figure, mostly
  not jitter, so the default is one frame (no averaging credit);
* the tracker's frame is unknown to the robot: fiducials at known positions on the robot's base
  (:func:`default_fiducials`) are measured and registered by a least-squares rigid fit
  (:mod:`snakeik.sim.registration`).

Lengths in mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.validate import as_float_array, check_int, check_positive
from snakeik.sim.registration import RigidTransform

__all__ = ["TrackerModel", "default_fiducials", "random_tracker_pose"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrackerModel:
    """Noise and rate of an optical tracker.

    Parameters
    ----------
    noise_rms_mm : float
        3-D RMS error of one reported marker position, mm (default 0.25; 0 = perfect).
    rate_hz : float
        Frame rate, Hz (default 60).
    frames : int
        Frames averaged per measurement (default 1).
    """

    noise_rms_mm: float = 0.25
    rate_hz: float = 60.0
    frames: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_rms_mm", check_positive(self.noise_rms_mm, "noise_rms_mm", True))
        object.__setattr__(self, "rate_hz", check_positive(self.rate_hz, "rate_hz"))
        object.__setattr__(self, "frames", check_int(self.frames, "frames", minimum=1, maximum=1_000_000))

    @property
    def measurement_rms_mm(self) -> float:
        """3-D RMS error of one averaged measurement, mm."""
        return self.noise_rms_mm / math.sqrt(self.frames)

    @property
    def measurement_s(self) -> float:
        """Time one measurement takes, s."""
        return self.frames / self.rate_hz

    def measure(self, points_tracker_mm: ArrayLike, rng: np.random.Generator) -> Array:
        """Noisy reports of marker positions given in the tracker's frame.

        Parameters
        ----------
        points_tracker_mm : array_like, shape (..., 3)
            True marker positions in the tracker frame, mm.
        rng : numpy.random.Generator
            Noise source.

        Returns
        -------
        ndarray, shape (..., 3)
            Reported positions, mm.
        """
        p = as_float_array(points_tracker_mm, "points_tracker_mm")
        sigma = self.measurement_rms_mm / math.sqrt(3.0)
        if sigma == 0.0:
            return p.copy()
        return p + rng.normal(0.0, sigma, p.shape)


def default_fiducials() -> Array:
    """Six fiducial divots on a base plate around the 4-link module, robot (world) frame, mm.

    A 240 x 240 mm plate under the module's reach (tips lie within ±130 mm of the base), with
    two fiducials raised 60 mm so the configuration is not planar.  The layout is an assumption
    (the paper describes none).

    Returns
    -------
    ndarray, shape (6, 3)
    """
    return np.array(
        [
            [-20.0, -120.0, -60.0],
            [160.0, -120.0, -60.0],
            [160.0, 120.0, -60.0],
            [-20.0, 120.0, -60.0],
            [70.0, -120.0, 0.0],
            [70.0, 120.0, 0.0],
        ]
    )


def random_tracker_pose(rng: np.random.Generator, distance_mm: float = 1500.0) -> RigidTransform:
    """A random pose of the robot's frame seen from the tracker (robot -> tracker), ``distance_mm`` away.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the random rotation (uniform on SO(3)) and direction.
    distance_mm : float
        Distance of the robot base from the tracker, mm (default 1.5 m, inside the Spectra's
        measurement volume).

    Returns
    -------
    RigidTransform
        Maps robot-frame points to tracker-frame points.
    """
    quat = rng.normal(size=4)
    w, x, y, z = quat / np.linalg.norm(quat)
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    return RigidTransform(rot, distance_mm * direction)
