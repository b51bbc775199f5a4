"""``snakeik reproduce``: the paper's tables and figures next to ours, in one command."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    from snakeik.paper.reproduce.runner import EXPERIMENTS

    p = sub.add_parser(
        "reproduce",
        help="reproduce the paper's Tables 2-5 and Figs. 8-13 next to ours",
        description="Run the paper's experiments and write Markdown/CSV tables (paper column next to "
        "ours), PNG figures and a README.md summary into --out.",
    )
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="seeded subsample of the workspaces and few timed calls (well under a minute)",
    )
    p.add_argument(
        "--only", metavar="EXP[,EXP]", help=f"run only these experiments: {', '.join(EXPERIMENTS)}"
    )
    p.add_argument(
        "--targets",
        type=int,
        metavar="N",
        help="workspace targets per experiment (default: 2000 with --quick, else all 194,481)",
    )
    p.add_argument(
        "--timing-samples",
        type=int,
        metavar="K",
        help="targets per method timed one call at a time (default 25 with --quick, else 500)",
    )
    p.add_argument(
        "--seed", type=int, help="seed of the subsamples (default snakeik.paper.workspace.QUICK_SEED)"
    )
    p.add_argument("--no-figures", action="store_true", help="tables only (no matplotlib needed)")
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress on stderr (default: bars on a terminal, else a line every 5 s)",
    )
    p.set_defaults(run=run, interrupt_note=_interrupt_note)
    return p


def _interrupt_note(args: argparse.Namespace) -> str:
    """After Ctrl-C: the finished experiments' files stay; the index is not rewritten."""
    return f"the finished experiments' tables and figures are in {args.out} (README.md not updated)"


def run(args: argparse.Namespace) -> int:
    from snakeik.paper.reproduce import reproduce

    outcomes = reproduce(
        Path(args.out),
        quick=args.quick,
        only=args.only,
        targets=args.targets,
        timing_samples=args.timing_samples,
        seed=args.seed,
        figures=not args.no_figures,
        show_progress=False if args.no_progress else None,
        log=lambda line: print(line, flush=True),  # one line per experiment, also in a log
    )
    print(f"results: {Path(args.out) / 'README.md'}")
    return 1 if any(o.error for o in outcomes) else 0
