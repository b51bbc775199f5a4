"""Running a sweep: serially, on a local Dask cluster, or on an existing one.

:func:`run_sweep` enumerates the spec's designs, skips those whose key the result
directory already holds (a rerun resumes), records the designs the exact solver cannot
solve (when the spec asks for it), sizes tasks from a few designs evaluated and timed on
the client after one warm-up design (about ``execution.task_seconds`` each, unless
``execution.designs_per_task`` fixes the size; Dask's guidance is 0.1-1 s and more per task, see
https://docs.dask.org/en/stable/best-practices.html), runs them and hands each finished
task's rows to the client-side :class:`~snakeik.sweep.store.ResultStore`, which writes
each key once.  Without ``scheduler`` it starts a ``LocalCluster`` on 127.0.0.1 (worker
processes with one thread each, no dashboard) and shuts it down afterwards.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from snakeik._progress import progress
from snakeik.sweep.designs import Design
from snakeik.sweep.evaluate import Evaluation, Row, evaluate_designs, unsupported_row
from snakeik.sweep.spec import SweepSpec
from snakeik.sweep.store import ResultStore

__all__ = ["LOCAL_WORKER_CONFIG", "SweepRun", "chunk_designs", "run_sweep", "tasks_size"]

#: Tasks per worker at least, so that the last tasks do not leave workers idle.
TASKS_PER_WORKER = 4
#: Designs timed on the client (after one untimed warm-up design) to size the tasks, at most ...
CALIBRATION_DESIGNS = 4
#: ... or until this much work was timed, s.
CALIBRATION_S = 0.3
#: Dask settings of the LocalCluster's workers.  Dask's nannies start workers with
#: ``MALLOC_TRIM_THRESHOLD_=65536`` (return freed memory to the OS early); with it, glibc
#: maps and unmaps the solver's medium-sized numpy temporaries on every call and the metric
#: code ran 1.7x slower (1.75 s vs 1.02 s for 28 designs, 3 runs each, measured in this
#: project); the sweep's tasks hold little memory, so its local workers keep glibc's default.
LOCAL_WORKER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
_TRIM = "MALLOC_TRIM_THRESHOLD_"
#: Seconds to wait for an existing scheduler (and for its first worker).
CONNECT_TIMEOUT_S = 30.0


@dataclass(frozen=True)
class SweepRun:
    """What one :func:`run_sweep` call did.

    Attributes
    ----------
    out : Path
        The result directory.
    designs : int
        Designs of the spec (parameter combinations times scenes).
    skipped : int
        Already in ``out`` before this run (resumed).
    evaluated : int
        Rows computed and written by this run (unsupported rows included).
    unsupported : int
        Designs the exact solver cannot solve (recorded with status ``"unsupported"``).
    duplicates : int
        Rows computed twice (retries, recomputed tasks) and not written again.
    tasks : int
        Tasks run (the timed first design included).
    designs_per_task : int
    workers : int
        Dask workers (0: serial, in this process).
    wall_s : float
        Wall time of the run, s (timing).
    """

    out: Path
    designs: int
    skipped: int
    evaluated: int
    unsupported: int
    duplicates: int
    tasks: int
    designs_per_task: int
    workers: int
    wall_s: float

    def summary(self) -> str:
        """One line for the CLI."""
        where = "serially" if self.workers == 0 else f"on {self.workers} Dask worker(s)"
        rate = self.evaluated / self.wall_s if self.wall_s > 0 else float("nan")
        return (
            f"{self.designs} designs: {self.skipped} already in {self.out}, {self.evaluated} evaluated "
            f"{where} in {self.wall_s:.1f} s ({rate:.1f} designs/s, {self.tasks} tasks of "
            f"{self.designs_per_task} designs), {self.unsupported} unsupported by the exact solver, "
            f"{self.duplicates} duplicate results dropped"
        )


def chunk_designs(designs: Sequence[Design], size: int) -> list[tuple[Design, ...]]:
    """``designs`` cut into consecutive tasks of ``size`` designs (the last may be shorter)."""
    if size < 1:
        raise ValueError(f"size must be >= 1, got {size}")
    return [tuple(designs[i : i + size]) for i in range(0, len(designs), size)]


def tasks_size(seconds_per_design: float, task_seconds: float, remaining: int, workers: int) -> int:
    """Designs per task: about ``task_seconds`` of work, yet at least TASKS_PER_WORKER tasks per worker.

    Parameters
    ----------
    seconds_per_design : float
        Measured time of one design, s.
    task_seconds : float
        Aimed task duration, s.
    remaining : int
        Designs still to run.
    workers : int
        Workers (>= 1).

    Returns
    -------
    int
        >= 1.
    """
    by_time = max(1, round(task_seconds / max(seconds_per_design, 1e-6)))
    spread = max(1, math.ceil(remaining / (TASKS_PER_WORKER * max(workers, 1))))
    return int(min(by_time, spread))


def _local_cluster(workers: int) -> tuple[Any, Any]:
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "sweeps on Dask need dask.distributed: pip install 'snakeik[sweep]'"
        ) from None
    # a default LocalCluster made earlier in this process left Dask's value in os.environ
    # (nannies export their pre-spawn environment), which new and restarted workers would inherit
    if os.environ.get(_TRIM) == "65536":
        del os.environ[_TRIM]
    with dask.config.set(LOCAL_WORKER_CONFIG):
        cluster = _start_local(LocalCluster, workers)
    try:
        client = Client(cluster)
    except BaseException:
        cluster.close()
        raise
    return client, cluster


def _start_local(cluster_class: Any, workers: int) -> Any:
    return cluster_class(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        scheduler_port=0,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )


def _remote_client(address: str, timeout_s: float) -> Any:
    try:
        from dask.distributed import Client
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "sweeps on Dask need dask.distributed: pip install 'snakeik[sweep]'"
        ) from None
    try:
        client = Client(address, timeout=f"{timeout_s}s")
    except OSError as exc:
        raise OSError(f"cannot connect to the Dask scheduler at {address!r}: {exc}") from None
    try:
        client.wait_for_workers(1, timeout=timeout_s)
    except TimeoutError:
        client.close()
        raise OSError(f"the Dask scheduler at {address!r} has no worker (waited {timeout_s:g} s)") from None
    return client


def _dask_results(
    client: Any, evaluation: Evaluation, chunks: Sequence[tuple[Design, ...]], retries: int
) -> Iterator[list[Row]]:
    """Submit every chunk and yield each one's rows as it finishes."""
    from dask.distributed import as_completed

    futures = [
        client.submit(evaluate_designs, evaluation, chunk, pure=False, retries=retries) for chunk in chunks
    ]
    try:
        for fut in as_completed(futures):
            rows: list[Row] = fut.result()
            fut.release()
            yield rows
    finally:
        client.cancel([f for f in futures if not f.done()])


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    client: Any = None,
    show_progress: bool | None = None,
    on_rows: Callable[[int], None] | None = None,
    connect_timeout_s: float = CONNECT_TIMEOUT_S,
) -> SweepRun:
    """Evaluate every design of ``spec`` not yet in ``out`` and append the rows to ``out``.

    Parameters
    ----------
    spec : SweepSpec
        A validated spec (:func:`~snakeik.sweep.spec.load_spec`).
    out : str or Path
        Result directory (Parquet parts); created when missing, resumed when it holds rows of
        the same evaluation.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``).
    workers : int, optional
        Without ``scheduler``: 0 runs serially in this process; N >= 1 starts a
        ``LocalCluster`` of N worker processes on 127.0.0.1 (default: the CPU count).
    client : dask.distributed.Client, optional
        Use this client (and its cluster) instead; it is left open.
    show_progress : bool or None
        Progress bar on stderr (``None``: when stderr is a terminal).
    on_rows : callable, optional
        Called with the number of rows after each finished task (tests use it to kill a worker).
    connect_timeout_s : float
        How long to wait for ``scheduler`` and for its first worker, s.

    Returns
    -------
    SweepRun

    Raises
    ------
    SpecError
        From :meth:`SweepSpec.validate_runnable` (no torque model, unsupported designs).
    ValueError
        ``out`` is not a result directory of this evaluation, or bad ``workers``.
    OSError
        The scheduler cannot be reached.
    """
    t0 = time.perf_counter()
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise ValueError(f"workers must be an integer >= 0, got {workers!r}")
    spec.validate_runnable()
    evaluation = Evaluation.from_spec(spec)
    designs = spec.designs()
    info = {"metrics": evaluation.describe(), "n_targets": evaluation.n_targets}
    store = ResultStore(
        out, evaluation.fingerprint, name=spec.name, info=info, flush_seconds=spec.execution.flush_seconds
    )
    try:
        how = _How(scheduler, workers, client, show_progress, on_rows, connect_timeout_s)
        run = _run(spec, evaluation, designs, store, how)
    finally:
        store.close()
    return SweepRun(
        out=Path(out),
        designs=len(designs),
        skipped=run["skipped"],
        evaluated=store.written,
        unsupported=run["unsupported"],
        duplicates=store.duplicates,
        tasks=run["tasks"],
        designs_per_task=run["per_task"],
        workers=run["workers"],
        wall_s=time.perf_counter() - t0,
    )


@dataclass(frozen=True)
class _How:
    """Where and how :func:`run_sweep` runs its tasks."""

    scheduler: str | None
    workers: int | None
    client: Any
    show_progress: bool | None
    on_rows: Callable[[int], None] | None
    connect_timeout_s: float


def _run(
    spec: SweepSpec, evaluation: Evaluation, designs: list[Design], store: ResultStore, how: _How
) -> dict[str, int]:
    todo = [d for d in designs if d.key not in store.keys]
    info = {"skipped": len(designs) - len(todo), "unsupported": 0, "tasks": 0, "per_task": 0, "workers": 0}
    bad = spec.unsupported() if todo else {}
    store.add(unsupported_row(d, bad[d.key], evaluation) for d in todo if d.key in bad)
    info["unsupported"] = sum(1 for d in todo if d.key in bad)
    todo = [d for d in todo if d.key not in bad]
    bar = progress(
        total=len(todo),
        desc=f"sweep {spec.name}",
        disable=None if how.show_progress is None else not how.show_progress,
    )

    def take(rows: list[Row]) -> None:
        store.add(rows)
        bar.update(len(rows))
        info["tasks"] += 1
        if how.on_rows is not None:
            how.on_rows(len(rows))

    serial = how.client is None and how.scheduler is None and how.workers == 0
    client = owned = None
    try:
        if not todo:
            return info
        if not serial:  # connect (or start the cluster) first: a wrong address fails before any work
            client = how.client
            if client is None and how.scheduler is not None:
                client = owned = _remote_client(how.scheduler, how.connect_timeout_s)
            elif client is None:
                client, owned = _local_cluster(how.workers or os.cpu_count() or 1)
            info["workers"] = max(1, len(client.scheduler_info().get("workers", {})))
        fixed = spec.execution.designs_per_task
        rest, per_design = (todo, 0.0) if fixed else _calibrate(evaluation, todo, take)
        info["per_task"] = 1
        if not rest:
            return info
        if client is None:
            size = fixed or tasks_size(per_design, spec.execution.task_seconds, len(rest), 1)
            info["per_task"] = size
            for chunk in chunk_designs(rest, size):
                take(evaluate_designs(evaluation, chunk))
            return info
        size = fixed or tasks_size(per_design, spec.execution.task_seconds, len(rest), info["workers"])
        info["per_task"] = size
        for rows in _dask_results(client, evaluation, chunk_designs(rest, size), spec.execution.retries):
            take(rows)
        return info
    finally:
        bar.close()
        if owned is not None:
            _shutdown(client, owned)


def _calibrate(
    evaluation: Evaluation, todo: list[Design], take: Callable[[list[Row]], None]
) -> tuple[list[Design], float]:
    """Evaluate a few designs on the client (rows kept) and return the rest and the seconds per design.

    The first design warms the process up (imports, the solver's first-call set-up) and is not
    timed; the next ones are, until CALIBRATION_S of work or CALIBRATION_DESIGNS designs.
    """
    take(evaluate_designs(evaluation, todo[:1]))
    timed, count = 0.0, 0
    for d in todo[1 : 1 + CALIBRATION_DESIGNS]:
        t = time.perf_counter()
        take(evaluate_designs(evaluation, [d]))
        timed += time.perf_counter() - t
        count += 1
        if timed >= CALIBRATION_S:
            break
    return todo[1 + count :], (timed / count if count else 0.0)


def _shutdown(client: Any, owned: Any) -> None:
    """Close what :func:`run_sweep` opened: the client, and the LocalCluster it started."""
    cluster = owned if owned is not client else None
    client.close()
    if cluster is not None:
        cluster.close()
