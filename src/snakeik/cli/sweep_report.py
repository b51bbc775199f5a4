"""``snakeik sweep-report``: Pareto-front figures and the best designs of a sweep's results."""

from __future__ import annotations

import argparse
from typing import Any


def _top(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--top must be an integer >= 1, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"--top must be an integer >= 1, got {text!r}")
    return n


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "sweep-report",
        help="Pareto fronts and best designs of `snakeik sweep` results",
        description="Read a sweep's result directory and write pareto.png (reach vs torque, reach vs "
        "clearance, dexterity vs torque; one figure per scene), best_designs.md and best_designs.csv "
        "(the Pareto-optimal designs, the paper's design marked) into DIR.",
    )
    p.add_argument("results", metavar="RESULTS.parquet", help="result directory of `snakeik sweep`")
    p.add_argument("--out", required=True, metavar="DIR", help="report directory (created)")
    p.add_argument(
        "--top", type=_top, default=20, help="Pareto-optimal designs listed per scene (default 20)"
    )
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from snakeik.sweep.report import write_report

    print(write_report(args.results, args.out, top=args.top).summary())
    return 0
