"""What an experiment receives (:class:`Settings`) and returns (:class:`Report`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from snakeik.paper.workspace import QUICK_SEED, subsample_indices

__all__ = [
    "FULL_TIMING_SAMPLES",
    "QUICK_TARGETS",
    "QUICK_TIMING_SAMPLES",
    "WORKSPACE_SIZE",
    "Report",
    "Settings",
]

#: Points in each of the paper's complete workspaces (441^2 = 21^4).
WORKSPACE_SIZE = 194_481
#: Workspace targets per experiment in a ``--quick`` run (seeded subsample).
QUICK_TARGETS = 2_000
#: Single-call timings per method in a ``--quick`` run.
QUICK_TIMING_SAMPLES = 25
#: Single-call timings per method in a full run.
FULL_TIMING_SAMPLES = 500


@dataclass(frozen=True)
class Settings:
    """Run-wide settings shared by every experiment.

    Attributes
    ----------
    out : Path
        Output folder (created).
    quick : bool
        A ``--quick`` run (seeded subsample) rather than the full workspaces.
    targets : int or None
        Workspace targets per experiment; ``None`` means all 194,481.
    timing_samples : int
        Targets per method timed one call at a time.
    seed : int
        Seed of every subsample.
    figures : bool
        Write PNG figures (needs matplotlib).
    show_progress : bool or None
        Progress bars: ``None`` shows them on a terminal only.
    """

    out: Path
    quick: bool = False
    targets: int | None = None
    timing_samples: int = FULL_TIMING_SAMPLES
    seed: int = QUICK_SEED
    figures: bool = True
    show_progress: bool | None = None
    #: Results shared between experiments of one run (e.g. the 4-link workspace solved by the
    #: paper method serves both Table 4 and Table 5).
    cache: dict = field(default_factory=dict, compare=False, repr=False)

    def workspace_indices(self) -> np.ndarray:
        """Indices into a 194,481-point workspace that this run evaluates (sorted)."""
        if self.targets is None or self.targets >= WORKSPACE_SIZE:
            return np.arange(WORKSPACE_SIZE)
        return subsample_indices(WORKSPACE_SIZE, self.targets, self.seed)

    def timing_indices(self, total: int) -> np.ndarray:
        """Indices (into ``total`` evaluated targets) timed one call at a time."""
        return subsample_indices(total, self.timing_samples, self.seed + 1)

    @property
    def scope(self) -> str:
        n = WORKSPACE_SIZE if self.targets is None else min(self.targets, WORKSPACE_SIZE)
        kind = "quick" if self.quick else "full"
        return f"{kind}: {n:,} of {WORKSPACE_SIZE:,} workspace targets (seed {self.seed})"


@dataclass(frozen=True)
class Report:
    """What one experiment produced.

    Attributes
    ----------
    tables : tuple of Table
        Written by the runner as Markdown + CSV.
    figures : tuple of Path
        PNGs the experiment wrote into ``settings.out``.
    summary : tuple of str
        Markdown lines for ``README.md`` (the headline numbers, paper vs ours).
    """

    tables: tuple = ()
    figures: tuple = ()
    summary: tuple = ()
