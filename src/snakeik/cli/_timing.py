"""Shared ``--timed`` options of ``snakeik path``, ``follow`` and ``plan``: time parametrisation flags."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from snakeik.cli._common import dump_json, number_arg

if TYPE_CHECKING:
    from snakeik.motion.timing import JointLimits, TimedTrajectory


def add_timing_arguments(p: argparse.ArgumentParser, *, always: bool = False) -> None:
    """Add ``--timed --rate --vmax --amax --jmax --timing --blend-tol --output`` to ``p``."""
    if not always:
        p.add_argument(
            "--timed",
            action="store_true",
            help="time-parametrise the joint path under velocity/acceleration(/jerk) limits "
            "(implied by --output)",
        )
    p.add_argument(
        "--rate", type=number_arg, default=1000.0, metavar="HZ", help="samples per second (default 1000)"
    )
    for flag, unit, what in (
        ("--vmax", "rad/s", "velocity"),
        ("--amax", "rad/s^2", "acceleration"),
        ("--jmax", "rad/s^3", "jerk (selects the ruckig generator)"),
    ):
        p.add_argument(
            flag,
            type=number_arg,
            nargs="+",
            default=None,
            metavar="X",
            help=f"joint {what} limit, {unit}: one value for all joints or one per joint "
            "(default: the actuator model's)"
            if flag != "--jmax"
            else f"joint {what} limit, {unit}: one value or one per joint (default none)",
        )
    p.add_argument(
        "--timing",
        choices=("auto", "toppra", "ruckig"),
        default="auto",
        help="generator: toppra (time-optimal along the blended path), ruckig (jerk-limited, rest at "
        "every via-point), auto (ruckig when --jmax is given; default)",
    )
    p.add_argument(
        "--blend-tol",
        type=number_arg,
        default=None,
        metavar="MM",
        help="corner blend tolerance of toppra, mm (default 0.25): no point leaves the path's sweep by more",
    )
    p.add_argument(
        "--output", metavar="TRAJ.csv", help="write the samples: t, q1..qn, qd1..qdn, qdd1..qddn, x, y, z"
    )


def wants_timing(args: argparse.Namespace) -> bool:
    """``--timed`` or ``--output`` given."""
    return bool(getattr(args, "timed", True) or args.output)


def limits_from(args: argparse.Namespace, n: int) -> JointLimits:
    """The joint limits of the flags (defaults: the actuator model's)."""
    from snakeik.motion.timing import resolve_limits

    return resolve_limits(n, None, vmax=args.vmax, amax=args.amax, jmax=args.jmax)


def timing_options(args: argparse.Namespace) -> dict[str, object]:
    """Keyword options of :func:`snakeik.motion.timing.time_parametrize` from the flags."""
    ruckig = args.timing == "ruckig" or (args.timing == "auto" and args.jmax is not None)
    if args.timing == "toppra" and args.jmax is not None:
        raise ValueError("--jmax is honoured by the ruckig generator only: drop it or use --timing ruckig")
    if ruckig and args.blend_tol is not None:
        raise ValueError("--blend-tol is toppra's corner blend: ruckig (--jmax) stops at every via-point")
    opts: dict[str, object] = {"rate": args.rate, "method": args.timing}
    if args.blend_tol is not None:
        opts["tol_mm"] = args.blend_tol
    return opts


def emit(
    args: argparse.Namespace,
    traj: TimedTrajectory | None,
    as_dict: Callable[[], dict[str, Any]],
    print_text: Callable[[], None],
    rows_note: str,
) -> None:
    """The output of ``snakeik path`` / ``snakeik follow``, with their timed trajectory when there is one.

    ``--json`` prints ``as_dict()`` with the trajectory under ``"trajectory"``, else ``print_text()``
    and the trajectory's summary line; ``--output`` then gets the CSV, and the text output names it
    (``rows_note``: ``{output}`` and ``{rows}`` are filled in).
    """
    if args.json:
        d = as_dict()
        if traj is not None:
            d["trajectory"] = traj.as_dict()
            d["trajectory"]["output"] = args.output
        print(dump_json(json_nulls(d)))
    else:
        print_text()
        if traj is not None:
            print(traj.summary())
    if traj is not None and args.output:
        traj.to_csv(args.output)
        if not args.json:
            print(rows_note.format(output=args.output, rows=len(traj.t)))


def json_nulls(obj: object) -> object:
    """``obj`` with every non-finite float replaced by ``None`` (JSON ``null``), recursively.

    A scene without organs has an infinite clearance; JSON has no infinity, so it is written as
    ``null`` ("no obstacle") instead of refusing the whole document.
    """
    if isinstance(obj, dict):
        return {k: json_nulls(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_nulls(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_nulls(obj.tolist())
    if isinstance(obj, (float, np.floating)) and not math.isfinite(float(obj)):
        return None
    return obj
