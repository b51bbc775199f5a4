"""The Fig. 10 experiment's outcome, shared by the experiment (:mod:`snakeik.paper.experiments.fig10`)
and its figure (:mod:`snakeik.paper.experiments.fig10_plot`), so neither imports the other."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from snakeik.model.actuator import ActuatorModel
from snakeik.sim.budget import BudgetResult
from snakeik.sim.tracker import TrackerModel

__all__ = ["Fig10Result"]


@dataclass(frozen=True)
class Fig10Result:
    """The experiment's outcome.

    Attributes
    ----------
    method : str
        IK method (``"paper"`` or ``"exact"``).
    labels : tuple of str
        ``"default"``, ``"row 13"``, ``"row 14"``, ``"row 15"``.
    budget : BudgetResult
        Every trial's points and error vectors (mm).
    ik_error_mm : ndarray, shape (4,)
        The IK's own error per posture, mm.
    seconds : float
        Wall time of the Monte Carlo (twin + tracker), s.
    actuator : ActuatorModel
    tracker : TrackerModel
    """

    method: str
    labels: tuple[str, ...]
    budget: BudgetResult
    ik_error_mm: NDArray[np.float64]
    seconds: float
    actuator: ActuatorModel
    tracker: TrackerModel
