"""``snakeik robots``: list the presets with their DH tables."""

from __future__ import annotations

import argparse
from typing import Any

from snakeik.cli._common import dump_json
from snakeik.model.presets import preset, preset_descriptions, presets


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    """Register ``snakeik robots``."""
    p = sub.add_parser("robots", help="list robot presets with their DH tables")
    p.add_argument("--json", action="store_true", help="print the presets as JSON")
    p.add_argument(
        "--check-table3",
        action="store_true",
        help="FK of Table 3's printed angles on paper-* and table1-* robots vs its printed tips",
    )
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Print the presets (or the Table 3 FK check)."""
    if args.check_table3:
        from snakeik.paper.table3_fk import check_table3

        rows = check_table3()
        if args.json:
            print(dump_json(rows))
            return 0
        print("FK of Table 3's printed joint angles vs its printed 'actual tip' (mm)")
        print(f"{'row':>3} {'links':>5} {'paper-*':>9} {'table1-*':>9}")
        for r in rows:
            print(f"{r['id']:>3} {r['links']:>5} {r['paper']:>9.4f} {r['table1']:>9.3f}")
        print(
            f"max: paper-* {max(r['paper'] for r in rows):.4f} mm, "
            f"table1-* min {min(r['table1'] for r in rows):.3f} mm"
        )
        return 0
    names = [n for n in presets() if "<n>" not in n]
    if args.json:
        print(dump_json({n: preset(n).to_dict() for n in names}))
        return 0
    for pattern, text in preset_descriptions().items():
        print(f"{pattern:<18} {text}")
    for name in names:
        robot = preset(name)
        print(f"\n{name}  ({robot.n} links, reach {robot.reach:.2f} mm)")
        print(robot.dh_table())
    return 0
