"""What an experiment receives (:class:`Settings`) and returns (:class:`Report`).

:class:`WorkspaceCache` makes sure each (method, workspace) pair is solved once
per run: Table 4, Table 5 and Figs. 11-13 read the same :class:`WorkspaceRun`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.registry import resolve_method
from snakeik.paper.reproduce.tables import Table
from snakeik.paper.workspace import (
    QUICK_SEED,
    WORKSPACE_SIZE,
    WorkspaceRun,
    solve_workspace,
    subsample_indices,
    workspace_indices,
)

__all__ = [
    "FULL_TIMING_SAMPLES",
    "QUICK_TARGETS",
    "QUICK_TIMING_SAMPLES",
    "WORKSPACE_SIZE",
    "Report",
    "Settings",
    "WorkspaceCache",
]

#: Workspace targets per experiment in a ``--quick`` run (seeded subsample).
QUICK_TARGETS = 2_000
#: Single-call timings per method in a ``--quick`` run.
QUICK_TIMING_SAMPLES = 25
#: Single-call timings per method in a full run.
FULL_TIMING_SAMPLES = 500


#: Cache key of one workspace solve: (n_links, canonical method, sorted options).
CacheKey = tuple[int, str, tuple[tuple[str, Any], ...]]


class WorkspaceCache:
    """The workspace solves of one run, each computed on first use.

    Attributes
    ----------
    solves : Counter
        Per key ``(n_links, method, options)``, how many times it was solved (1 at most,
        unless the cache is broken); ``hits`` counts the reuses.
    """

    def __init__(self) -> None:
        self._runs: dict[CacheKey, WorkspaceRun] = {}
        self.solves: Counter[CacheKey] = Counter()
        self.hits: Counter[CacheKey] = Counter()

    def get(
        self,
        settings: Settings,
        n_links: int,
        method: str,
        options: Mapping[str, Any] | None = None,
    ) -> WorkspaceRun:
        """``method`` over this run's share of the ``n_links`` workspace (solved on first use)."""
        opts = dict(options or {})
        key: CacheKey = (n_links, resolve_method(method), tuple(sorted(opts.items())))
        if key in self._runs:
            self.hits[key] += 1
            return self._runs[key]
        self.solves[key] += 1
        run = self._runs[key] = solve_workspace(
            key[1],
            n_links,
            settings.targets,
            settings.seed,
            options=opts,
            show_progress=settings.show_progress,
        )
        return run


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
    #: Workspace solves shared between experiments of one run (e.g. the 4-link workspace
    #: solved by the paper method serves Table 4, Table 5 and Figs. 11-13).
    cache: WorkspaceCache = field(default_factory=WorkspaceCache, compare=False, repr=False)

    def workspace(self, n_links: int, method: str, options: Mapping[str, Any] | None = None) -> WorkspaceRun:
        """``method`` over this run's share of the ``n_links`` workspace, solved once per run."""
        return self.cache.get(self, n_links, method, options)

    def workspace_indices(self) -> NDArray[np.intp]:
        """Indices into a 194,481-point workspace that this run evaluates (sorted)."""
        return workspace_indices(self.targets, self.seed)

    def timing_indices(self, total: int) -> NDArray[np.intp]:
        """Indices (into ``total`` evaluated targets) timed one call at a time."""
        return subsample_indices(total, self.timing_samples, self.seed + 1)

    @property
    def scope(self) -> str:
        """``"quick: 2,000 of 194,481 workspace targets (seed ...)"``, for README.md."""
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

    tables: tuple[Table, ...] = ()
    figures: tuple[Path, ...] = ()
    summary: tuple[str, ...] = ()
