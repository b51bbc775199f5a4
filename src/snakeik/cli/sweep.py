"""``snakeik sweep``: evaluate a design-space sweep, serially or on Dask, into a Parquet directory."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from snakeik.cli._common import number_arg


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--workers must be an integer >= 0, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"--workers must be an integer >= 0, got {text!r}")
    return n


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "sweep",
        help="evaluate a design-space sweep (link lengths, links, limits, radius) on Dask",
        description="Evaluate every design of a sweep spec (TOML/JSON; see docs/sweeps.md) with the exact "
        "solver: reachable fraction of the task region, reach with clearance from the scene's organs, "
        "dexterity, manipulability, max static gravity torque, solve time. Rows are appended to a Parquet "
        "dataset directory as tasks finish; rerunning the same command skips the designs already there. "
        "Without --scheduler a LocalCluster of --workers processes is started on 127.0.0.1.",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="sweep spec file (.toml or .json)")
    p.add_argument("--out", required=True, metavar="RESULTS.parquet", help="result directory (Parquet parts)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="address of an existing Dask scheduler")
    p.add_argument(
        "--workers",
        type=_workers,
        default=None,
        metavar="N",
        help="local cluster worker processes (default: the CPU count); 0 runs serially in this process",
    )
    p.add_argument(
        "--timeout",
        type=number_arg,
        default=30.0,
        metavar="S",
        help="seconds to wait for --scheduler and its first worker (default 30)",
    )
    p.add_argument("--check", action="store_true", help="validate the spec, print what would run, and exit")
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress on stderr: a bar on a terminal, else a line every 5 s (default on)",
    )
    p.set_defaults(run=run, interrupt_note=_interrupt_note)
    return p


def _interrupt_note(args: argparse.Namespace) -> str | None:
    """After Ctrl-C: finished rows stay in the result directory, and a rerun resumes."""
    if args.check:
        return None
    return f"finished rows are in {args.out}: rerun the same command to resume"


def run(args: argparse.Namespace) -> int:
    from snakeik.sweep.execute import run_sweep
    from snakeik.sweep.spec import load_spec

    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--workers sizes the local cluster; with --scheduler the cluster's workers are used")
    spec = load_spec(args.spec)
    if args.check:
        spec.validate_runnable()
        n = len(spec.designs())
        bad = len(spec.unsupported())
        print(
            f"{spec.source}: {n} designs ({len(spec.scenes) or 'no'} scenes), {len(spec.targets.targets())} "
            f"targets each, {bad} unsupported by the exact solver ({spec.on_unsupported})"
        )
        return 0
    try:
        result = run_sweep(
            spec,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            show_progress=args.progress,
            connect_timeout_s=args.timeout,
        )
    except RuntimeError as exc:  # another sweep holds the result directory's lock
        print(f"snakeik sweep: error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a Dask failure (a task that kept failing, workers that kept dying)
        if not type(exc).__module__.startswith(("distributed", "dask")):
            raise
        print(
            f"snakeik sweep: error: {type(exc).__name__}: {' '.join(str(exc).split())}; finished rows are in "
            f"{args.out}: rerun the same command to resume",
            file=sys.stderr,
        )
        return 1
    print(result.summary())
    return 0
