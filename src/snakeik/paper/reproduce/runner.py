"""The experiment registry and :func:`reproduce`, which runs them and writes ``README.md``.

Each experiment is a module of this package with ``NAME``, ``TITLE`` and
``run(settings) -> Report``.  The runner writes each report's tables (Markdown +
CSV), collects its figures, and writes a summary ``README.md`` (with the machine,
versions, date and scope) and ``summary.json`` into the output folder.  An
experiment that raises is recorded as failed (with its traceback) and the others
still run.

A run of some experiments (``only``) into a folder that holds an earlier run of the
same scope (quick or full, targets, timed calls, seed) merges into it: the other
experiments' records are kept, and ``README.md`` lists every experiment, each with
the run it comes from.  A folder holding another scope is refused
(:class:`ScopeMismatch`), so quick and full results never mix.
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from snakeik.model.files import atomic_write
from snakeik.paper.reproduce.context import (
    FULL_TIMING_SAMPLES,
    QUICK_TARGETS,
    QUICK_TIMING_SAMPLES,
    WORKSPACE_SIZE,
    Report,
    Settings,
)
from snakeik.paper.reproduce.tables import write_table
from snakeik.paper.workspace import QUICK_SEED

__all__ = ["EXPERIMENTS", "Outcome", "ScopeMismatch", "machine_info", "parse_only", "reproduce"]

#: Experiment name -> module of this package, in run order.
EXPERIMENTS: dict[str, str] = {
    "table3": "exp_table3",
    "workspace": "exp_workspace",
    "comparison": "exp_comparison",
    "path": "exp_path",
    "follow": "exp_follow",
    "fig10": "exp_fig10",
}


@dataclass(frozen=True)
class Outcome:
    """One experiment's files and headline, as listed in ``README.md``.

    Attributes
    ----------
    name, title : str
    tables : tuple of Path
        Markdown and CSV files written.
    figures : tuple of Path
    summary : tuple of str
    seconds : float
        Wall time of the experiment (timing).
    error : str or None
        Traceback when the experiment raised.
    run : dict or None
        ``date``, ``source`` and ``cpu`` of the earlier run this outcome was kept from (a
        merged ``--only`` run); ``None`` for an experiment of this run.
    """

    name: str
    title: str
    tables: tuple[Path, ...]
    figures: tuple[Path, ...]
    summary: tuple[str, ...]
    seconds: float
    error: str | None = None
    run: dict[str, Any] | None = None


class ScopeMismatch(ValueError):
    """The output folder holds a reproduction of another scope than the one asked for."""


def parse_only(only: str | Iterable[str] | None) -> list[str]:
    """Experiment names from ``"a,b"`` or a sequence; ``None`` means all.  Unknown names raise."""
    if only is None:
        return list(EXPERIMENTS)
    names = [s.strip() for s in (only.split(",") if isinstance(only, str) else only)]
    names = [s for s in names if s]
    if not names:
        raise ValueError(f"only: no experiment named in {only!r}; known: {', '.join(EXPERIMENTS)}")
    unknown = [s for s in names if s not in EXPERIMENTS]
    if unknown:
        raise ValueError(f"only: unknown experiment(s) {unknown}; known: {', '.join(EXPERIMENTS)}")
    return [s for s in EXPERIMENTS if s in names]


def machine_info() -> dict[str, Any]:
    """Machine, versions and date of this run (for ``README.md``)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    usable: int | None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    import numpy

    from snakeik import __version__

    info = {
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "snakeik": __version__,
    }
    try:
        import matplotlib

        info["matplotlib"] = matplotlib.__version__
    except ModuleNotFoundError:
        info["matplotlib"] = "not installed (no figures)"
    info["source"] = _git_revision()
    return info


def _git_revision() -> str:
    """The snakeik source's git commit (and whether ``src/snakeik`` had local changes), in a checkout."""
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
        if rev.returncode != 0:
            return "installed package (no git checkout)"
        # only the package's own source counts (the results folder may sit in the same checkout)
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "../.."],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "installed package (no git checkout)"
    return f"git {rev.stdout.strip()}" + (" with uncommitted changes" if dirty else "")


def reproduce(
    out: str | os.PathLike[str] = "results",
    *,
    quick: bool = False,
    only: str | Iterable[str] | None = None,
    targets: int | None = None,
    timing_samples: int | None = None,
    seed: int | None = None,
    figures: bool = True,
    show_progress: bool | None = None,
    log: Callable[[str], object] | None = None,
) -> list[Outcome]:
    """Run the paper's experiments and write tables, figures and ``README.md`` into ``out``.

    Parameters
    ----------
    out : path-like
        Output folder (created).  When it holds an earlier run (its ``summary.json``) of the
        same scope, a run of some experiments replaces theirs and keeps the others; another
        scope raises :class:`ScopeMismatch`.
    quick : bool
        Seeded subsample of the workspaces (``QUICK_TARGETS`` targets) and few timed calls.
    only : str or sequence of str, optional
        Experiments to run (names of :data:`EXPERIMENTS`, comma-separated); default all.
    targets : int, optional
        Workspace targets per experiment (overrides the quick/full default; full = 194,481).
    timing_samples : int, optional
        Targets per method timed one call at a time.
    seed : int, optional
        Seed of the subsamples (default ``snakeik.paper.workspace.QUICK_SEED``).
    figures : bool
        Write PNG figures (needs matplotlib).
    show_progress : bool, optional
        Progress bars; default only on a terminal.
    log : callable, optional
        Called with one line per finished experiment (e.g. ``print``).

    Returns
    -------
    list of Outcome
        This run's experiments (not those kept from an earlier run).

    Raises
    ------
    ScopeMismatch
        ``out`` holds a run of another scope, or one this run cannot merge into.
    """
    names = parse_only(only)
    settings = _settings(Path(out), quick, targets, timing_samples, seed, figures, show_progress)
    kept = _kept_outcomes(settings, names)
    outcomes = []
    t_all = time.perf_counter()
    for name in names:
        outcome = _run_one(name, settings)
        outcomes.append(outcome)
        if log is not None:
            log(f"{name}: {'FAILED' if outcome.error else 'ok'} in {outcome.seconds:.1f} s")
            if outcome.error:
                log(outcome.error.rstrip().splitlines()[-1])
    listed = [*outcomes, *kept.values()]
    listed.sort(key=lambda o: list(EXPERIMENTS).index(o.name))
    _write_readme(settings.out, settings, listed, time.perf_counter() - t_all)
    return outcomes


def _scope(settings: Settings) -> dict[str, Any]:
    """What makes two runs' results comparable (``summary.json``'s ``settings``)."""
    return {
        "quick": settings.quick,
        "targets": settings.targets or WORKSPACE_SIZE,
        "timing_samples": settings.timing_samples,
        "seed": settings.seed,
    }


def _scope_text(scope: dict[str, Any]) -> str:
    """``quick, 2,000 targets, 25 timed calls, seed 20170101`` (for messages)."""
    try:
        return (
            f"{'quick' if scope['quick'] else 'full'}, {int(scope['targets']):,} targets, "
            f"{int(scope['timing_samples']):,} timed calls, seed {scope['seed']}"
        )
    except (KeyError, TypeError, ValueError):
        return repr(scope)


def _kept_outcomes(settings: Settings, names: Sequence[str]) -> dict[str, Outcome]:
    """The earlier run's outcomes in ``settings.out`` that this run keeps (the experiments it skips).

    Raises
    ------
    ScopeMismatch
        The folder's ``summary.json`` is unreadable, has another scope, or lacks what a merge needs.
    """
    path = settings.out / "summary.json"
    if not path.is_file():
        return {}
    how = f"use another --out, or delete {path} to start the folder afresh"
    try:
        prev = json.loads(path.read_text(encoding="utf-8"))
        found = prev["settings"]
        records = {str(r["name"]): r for r in prev["experiments"]}
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        raise ScopeMismatch(f"out: {path} is not a readable reproduce summary ({exc}); {how}") from None
    asked = _scope(settings)
    if found != asked:
        raise ScopeMismatch(
            f"out: {settings.out} holds a run of scope ({_scope_text(found)}), this run asks for "
            f"({_scope_text(asked)}); rerun with the folder's scope to update it, or {how}"
        )
    kept: dict[str, Outcome] = {}
    for name in EXPERIMENTS:
        if name in names or name not in records:
            continue
        r = records[name]
        if "summary" not in r or "run" not in r:
            raise ScopeMismatch(
                f"out: {path} comes from an older snakeik whose records cannot be merged (experiment "
                f"{name!r}); rerun every experiment into it (no --only), or {how}"
            )
        files = [settings.out / str(f) for f in (*r["tables"], *r["figures"])]
        missing = [f.name for f in files if not f.is_file()]
        if missing:
            raise ScopeMismatch(
                f"out: {settings.out} lacks {missing[0]} of experiment {name!r} listed in {path.name}; "
                f"add {name} to --only to rerun it, or {how}"
            )
        kept[name] = Outcome(
            name=name,
            title=str(r["title"]),
            tables=tuple(settings.out / str(f) for f in r["tables"]),
            figures=tuple(settings.out / str(f) for f in r["figures"]),
            summary=tuple(str(line) for line in r["summary"]),
            seconds=float(r["seconds"]),
            error=r.get("error"),
            run=dict(r["run"]),
        )
    return kept


def _settings(
    out: Path,
    quick: bool,
    targets: int | None,
    timing_samples: int | None,
    seed: int | None,
    figures: bool,
    show_progress: bool | None,
) -> Settings:
    """Validated run settings (quick / full defaults filled in); creates ``out``."""
    if targets is None:
        targets = QUICK_TARGETS if quick else None
    elif int(targets) < 1:
        raise ValueError(f"targets must be a positive integer, got {targets}")
    if timing_samples is None:
        timing_samples = QUICK_TIMING_SAMPLES if quick else FULL_TIMING_SAMPLES
    elif int(timing_samples) < 1:
        raise ValueError(f"timing_samples must be a positive integer, got {timing_samples}")
    if figures:
        from snakeik.plotting import _plt

        _plt()  # fail early with the install hint when matplotlib is missing
    out.mkdir(parents=True, exist_ok=True)
    return Settings(
        out=out,
        quick=bool(quick),
        targets=None if targets is None else int(targets),
        timing_samples=int(timing_samples),
        seed=QUICK_SEED if seed is None else int(seed),
        figures=bool(figures),
        show_progress=show_progress,
    )


def _run_one(name: str, settings: Settings) -> Outcome:
    """Run one experiment and write its tables; an exception becomes the outcome's ``error``."""
    module = importlib.import_module(f"{__package__}.{EXPERIMENTS[name]}")
    t0 = time.perf_counter()
    error: str | None = None
    try:
        report: Report = module.run(settings)
    except Exception:
        report, error = Report(), traceback.format_exc()
    paths: list[Path] = []
    for table in report.tables:
        paths += list(write_table(table, settings.out))
    return Outcome(
        name=name,
        title=module.TITLE,
        tables=tuple(paths),
        figures=tuple(Path(p) for p in report.figures),
        summary=tuple(report.summary),
        seconds=time.perf_counter() - t0,
        error=error,
    )


def _write_readme(out: Path, settings: Settings, outcomes: Sequence[Outcome], total_s: float) -> None:
    """Write ``README.md`` (machine, scope, one section per experiment) and ``summary.json``."""
    info = machine_info()
    lines = _readme_header(settings, outcomes, info, total_s)
    for o in outcomes:
        lines += _readme_section(o)
    atomic_write(out / "README.md", "\n".join(lines))
    summary = _summary(settings, outcomes, info, total_s)
    atomic_write(out / "summary.json", json.dumps(summary, indent=2) + "\n")


#: Rows of the machine table at the top of ``README.md``, in order (keys of :func:`machine_info`).
_README_MACHINE_KEYS = (
    "date",
    "cpu",
    "cores",
    "usable_cores",
    "platform",
    "python",
    "numpy",
    "matplotlib",
    "snakeik",
    "source",
)


def _readme_header(
    settings: Settings, outcomes: Sequence[Outcome], info: dict[str, Any], total_s: float
) -> list[str]:
    """``README.md`` lines before the experiments: title, scope, command, machine table, caveats."""
    lines = [
        "# snakeik reproduction of Omisore et al. (2017)",
        "",
        f"Scope: **{settings.scope}**; {settings.timing_samples:,} single-call timings per method.",
        f"Command: `{_command(settings, outcomes)}`",
        "",
        "| | |",
        "|---|---|",
    ]
    lines += [f"| {key} | {info[key]} |" for key in _README_MACHINE_KEYS]
    kept = [o for o in outcomes if o.run is not None]
    if kept:
        ran = [o.name for o in outcomes if o.run is None]
        total = total_s + sum(o.seconds for o in kept)
        lines.append(
            f"| total wall time | {total:.1f} s (this run: {', '.join(ran)}, {total_s:.1f} s; "
            f"{', '.join(o.name for o in kept)} kept from earlier runs of the same scope) |"
        )
    else:
        lines.append(f"| total wall time | {total_s:.1f} s |")
    lines += [
        "",
        "Every number except the timing columns is deterministic (seeded subsamples, "
        "non-random solvers). Timings are wall-clock on the machine above and vary between runs; "
        "the paper's times were Matlab R2014a on a 2013 Core i3-3420 desktop, so compare their "
        "shape, not their size. The paper's numbers come from `snakeik.paper.printed_tables` "
        "(its Tables 2–5, copied into the package as CSV).",
        "",
    ]
    return lines


def _readme_section(o: Outcome) -> list[str]:
    """``README.md`` lines of one experiment: headline, links, figures, its tables inline, any traceback."""
    state = "FAILED" if o.error else "ok"
    origin = ""
    if o.run is not None:
        origin = f" (kept from the run of {o.run.get('date')}, {o.run.get('source')}, {o.run.get('cpu')})"
    lines = [f"## {o.title}", "", f"`{o.name}` — {state}, {o.seconds:.1f} s{origin}.", ""]
    lines += list(o.summary)
    if o.summary:
        lines.append("")
    md = [p for p in o.tables if p.suffix == ".md"]
    if md:
        lines.append(
            "Tables: " + ", ".join(f"[{p.stem}]({p.name}) ([csv]({p.with_suffix('.csv').name}))" for p in md)
        )
    if o.figures:
        lines.append("")
        lines += [f"![{p.stem}]({p.name})" for p in o.figures]
    for p in md:  # the tables themselves, so a reader sees paper and ours without clicking
        lines += ["", p.read_text().rstrip()]
    if o.error:
        lines += ["", "```", o.error.rstrip(), "```"]
    lines.append("")
    return lines


def _summary(
    settings: Settings, outcomes: Sequence[Outcome], info: dict[str, Any], total_s: float
) -> dict[str, Any]:
    """The ``summary.json`` document: settings, machine, total time and one record per experiment."""
    this_run = {key: info[key] for key in ("date", "source", "cpu")}
    return {
        "settings": _scope(settings),
        "machine": info,
        "total_s": total_s + sum(o.seconds for o in outcomes if o.run is not None),
        "experiments": [
            {
                "name": o.name,
                "title": o.title,
                "ok": o.error is None,
                "seconds": o.seconds,
                "tables": [p.name for p in o.tables],
                "figures": [p.name for p in o.figures],
                "error": o.error,
                "summary": list(o.summary),
                "run": this_run if o.run is None else o.run,
            }
            for o in outcomes
        ],
    }


def _command(settings: Settings, outcomes: Sequence[Outcome]) -> str:
    """The CLI command that reproduces this run."""
    parts = ["snakeik reproduce"]
    if settings.quick:
        parts.append("--quick")
    default_targets = QUICK_TARGETS if settings.quick else None
    if settings.targets != default_targets:
        parts.append(f"--targets {settings.targets}")
    default_timing = QUICK_TIMING_SAMPLES if settings.quick else FULL_TIMING_SAMPLES
    if settings.timing_samples != default_timing:
        parts.append(f"--timing-samples {settings.timing_samples}")
    if settings.seed != QUICK_SEED:
        parts.append(f"--seed {settings.seed}")
    if not settings.figures:
        parts.append("--no-figures")
    names = [o.name for o in outcomes]
    if names != list(EXPERIMENTS):
        parts.append("--only " + ",".join(names))
    parts.append(f"--out {settings.out}")
    return " ".join(parts)
