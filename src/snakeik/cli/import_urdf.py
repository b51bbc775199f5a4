"""``snakeik import``: a serial chain of a URDF as a snakeik robot file (DH, mm)."""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Any

from snakeik.cli._common import check_output_file, dump_json, number_arg


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    """Register ``snakeik import``."""
    p = sub.add_parser("import", help="read a serial chain from a URDF into a snakeik robot (DH, mm)")
    p.add_argument("urdf", metavar="FILE.urdf", help="the URDF file")
    p.add_argument("--base-link", metavar="B", help="first link of the chain (default: the root link)")
    p.add_argument("--tip-link", metavar="T", help="link whose origin is the tip (default: end of the chain)")
    p.add_argument("--insertion", type=number_arg, metavar="MM", help="stage position (prismatic joint), mm")
    p.add_argument(
        "--links-per-module", type=int, default=2, metavar="K", help="links per module (default 2)"
    )
    p.add_argument(
        "--tol-mm",
        type=number_arg,
        default=None,
        metavar="MM",
        help="largest FK mismatch accepted against the URDF (default 1e-6 mm); a larger one lets nearly "
        "parallel axes be taken as parallel (bounded d)",
    )
    p.add_argument(
        "--output",
        "-o",
        metavar="FILE",
        help="write the robot to a .toml/.json file (default: print it as JSON on stdout)",
    )
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Import the chain; save or print it (the import's warnings as one ``warning:`` line each)."""
    from snakeik.model.urdf_import import IMPORT_TOL_MM, URDFImportWarning, from_urdf

    check_output_file(args.output, "--output")
    if args.tol_mm is not None and not args.tol_mm > 0.0:
        raise ValueError(f"--tol-mm must be a positive length (mm), got {args.tol_mm:g}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", URDFImportWarning)
        robot = from_urdf(
            args.urdf,
            args.base_link,
            args.tip_link,
            insertion=args.insertion,
            links_per_module=args.links_per_module,
            tol_mm=IMPORT_TOL_MM if args.tol_mm is None else args.tol_mm,
        )
    for w in caught:
        if issubclass(w.category, URDFImportWarning):
            print(f"warning: {w.message}", file=sys.stderr)
        else:  # not ours: hand it on unchanged
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    if args.output:
        robot.save(args.output)
        print(f"wrote {args.output}: {robot.n} links", file=sys.stderr)
        print(robot.dh_table(), file=sys.stderr)
    else:
        print(dump_json(robot.to_dict()))
    return 0
