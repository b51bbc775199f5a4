"""``snakeik experiment``: run one of the paper's experiments with its own options (today: fig10)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any


def _trials(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of trials, got {text!r}") from None
    if not 1 <= value <= 100_000:
        raise argparse.ArgumentTypeError(f"--trials must be between 1 and 100000, got {value}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"--seed must be >= 0, got {value}")
    return value


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "experiment",
        help="run one experiment with its own options (fig10: the prototype on the MuJoCo twin)",
        description="fig10: the paper's prototype experiment (default posture + Table 2 rows 13-15) on the "
        "MuJoCo digital twin: gravity, backlash, encoder quantisation, Polaris-class tracker noise and a "
        "fiducial registration, over N Monte Carlo trials; writes the error budget (Markdown + CSV) and a "
        "figure into --out.",
    )
    p.add_argument("name", choices=("fig10",), help="experiment")
    p.add_argument("--method", choices=("paper", "exact"), default="paper", help="IK method (default paper)")
    p.add_argument("--trials", type=_trials, default=200, help="Monte Carlo trials per posture (default 200)")
    p.add_argument(
        "--seed", type=_seed, help="seed (default 20170101, the seed of `snakeik reproduce`: same numbers)"
    )
    p.add_argument(
        "--ablation",
        action="store_true",
        help="also run each error source switched off alone (7 runs, same seed) and write fig10_ablation",
    )
    p.add_argument("--no-figure", action="store_true", help="tables only")
    p.add_argument(
        "--save-runs",
        action="store_true",
        help="record the first trial of each posture (every 5 ms of simulated time) and write "
        "run_<posture>.csv (+ .json sidecar) into --out; play one with `snakeik view OUT/run_row_13.csv`",
    )
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress on stderr (default: a bar on a terminal, else a line every 5 s)",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from snakeik.paper.experiments.fig10 import (
        budget_table,
        fig10_experiment,
        fig10_figure,
        run_ablation,
        write_tables,
    )
    from snakeik.paper.reproduce.tables import to_markdown

    out = Path(args.out)
    show = False if args.no_progress else None
    t0 = time.perf_counter()
    res = fig10_experiment(
        method=args.method,
        trials=args.trials,
        seed=args.seed,
        show_progress=show,
        record_runs=args.save_runs,
    )
    ablation = (
        run_ablation(method=args.method, trials=args.trials, seed=args.seed, show_progress=show)
        if (args.ablation)
        else None
    )
    paths = write_tables(res, out, ablation)
    if args.save_runs:
        from snakeik.paper.experiments.fig10 import write_runs

        paths += write_runs(res, out)
    if not args.no_figure:
        fig, note = fig10_figure(res, out / "fig10_twin.png")
        paths.append(fig)
        print(f"figure: {note}")
    print(to_markdown(budget_table(res)))
    if ablation:
        from snakeik.paper.experiments.fig10 import ablation_table

        print(to_markdown(ablation_table(ablation)))
    print(
        f"Monte Carlo: {args.trials} trials x {len(res.labels)} postures in {res.seconds:.1f} s "
        f"(total {time.perf_counter() - t0:.1f} s)"
    )
    for p in paths:
        print(f"wrote {p}")
    return 0
