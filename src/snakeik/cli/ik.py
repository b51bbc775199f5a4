"""``snakeik ik``: inverse kinematics of one target or a CSV file of targets, with any method."""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from snakeik.cli._common import (
    _INTEGER,
    _NUMERAL,
    add_robot_argument,
    check_output_file,
    dump_json,
    fmt_vec,
    load_robot,
    number_arg,
    parse_number,
)
from snakeik.ik.registry import describe_methods, methods, resolve_method, solve
from snakeik.ik.result import Status
from snakeik.model.files import atomic_output
from snakeik.model.robot import Robot

#: Rows solved per call in batch mode (one progress-bar step each).
CHUNK_ROWS = 10_000


def add_parser(sub: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "ik",
        help="inverse kinematics: joint angles (rad) for tip targets (mm)",
        description="Solve position IK for one target (X Y Z) or for a CSV file of targets\n"
        "(--input, columns x,y,z; writes q1..qn,error_mm,success,status).\n"
        "Exit status: 0 when every target is reached, 1 when any is not, 2 on bad input or a file\n"
        "that cannot be read or written (--output is written atomically: a failed write leaves\n"
        "an existing file as it was), 130 after Ctrl-C (nothing written).",
        epilog=methods_text(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_robot_argument(p)
    p.add_argument(
        "--method", default="exact", help=f"IK method (default exact); one of {', '.join(methods())}"
    )
    p.add_argument(
        "--list-methods",
        action="store_true",
        help="list every method with its summary, robots and options (name, type, default, doc), then exit "
        "(as JSON with --json)",
    )
    p.add_argument("xyz", nargs="*", type=number_arg, metavar="X Y Z", help="one target in mm (world frame)")
    p.add_argument("--input", metavar="CSV", help="targets file with columns x,y,z (mm); header optional")
    p.add_argument("--output", metavar="CSV", help="solutions file (default: standard output)")
    p.add_argument(
        "--option",
        "-O",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="method option, repeatable (e.g. -O criterion=limits -O samples=32 "
        "-O reference=0,0.1,0,0); values parse as bool, int, float, "
        "comma-separated floats, else str",
    )
    p.add_argument(
        "--direction",
        nargs=3,
        type=number_arg,
        metavar=("DX", "DY", "DZ"),
        help="aim the tool too: its axis (the tip frame's x axis) along this direction (world frame); "
        "with --insertion the stage position is solved as the fifth joint (docs/aiming.md)",
    )
    p.add_argument(
        "--aim",
        action="store_true",
        help="with --input: the CSV has columns dx, dy, dz too (a tool direction per row); writes "
        "q1..qn,insertion_mm,error_mm,error_rad,success,status",
    )
    p.add_argument(
        "--insertion",
        action="store_true",
        help="with --direction: solve the insertion stage position too (mm, within the robot's "
        "insertion_limits)",
    )
    p.add_argument(
        "--obstacles",
        metavar="SCENE",
        help="spherical obstacles from a scene .toml/.json or a built-in scene name, passed as the "
        "method's obstacles option (e.g. with -O criterion=clearance)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the result as JSON: one target's; with --input, every target's (summary + results), "
        "or only the summary when --output gets the CSV",
    )
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress on stderr in batch mode (default: a bar on a terminal, else a line every 5 s)",
    )
    p.set_defaults(run=run, interrupt_note=_interrupt_note)
    return p


def _interrupt_note(args: argparse.Namespace) -> str | None:
    """After Ctrl-C: ``--output`` is written only when every target is solved."""
    return f"nothing written to {args.output}" if args.input and args.output else None


def methods_text() -> str:
    """Every registered method (summary, robots, tolerance, options), as ``--help`` lists them."""
    return "methods (-O NAME=VALUE sets an option):\n\n" + describe_methods()


def methods_json() -> list[dict[str, Any]]:
    """Every registered method as ``--list-methods --json`` prints it (a default JSON cannot hold: repr)."""
    from snakeik.ik.registry import specs

    def value(v: object) -> object:
        try:
            json.dumps(v, allow_nan=False)
        except (TypeError, ValueError):
            return repr(v)
        return v

    return [
        {
            "name": s.name,
            "aliases": list(s.aliases),
            "summary": s.summary,
            "robots": s.robots,
            "tol_mm": s.tol_mm,
            "options": [
                {"name": o.name, "kind": o.kind, "default": value(o.default), "doc": o.doc} for o in s.options
            ],
        }
        for s in specs()
    ]


def parse_value(text: str) -> bool | int | float | list[float] | str | None:
    """Option value from text: bool, int, float, comma-separated floats, else the string.

    Numbers are plain decimal numerals (``1_000`` and ``0x10`` stay strings, so the method's
    own check names the option); ``inf``/``nan`` parse as floats for the method to reject.
    """
    s = text.strip()
    low = s.lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if low in ("none", "null"):
        return None
    if _INTEGER.fullmatch(s):
        return int(s)
    if _NUMERAL.fullmatch(s) or _is_special_float(low):
        return float(s)
    if "," in s:
        parts = [v.strip() for v in s.split(",")]
        if all(_NUMERAL.fullmatch(v) or _is_special_float(v.lower()) for v in parts):
            return [float(v) for v in parts]
    return text


def _is_special_float(low: str) -> bool:
    return low.lstrip("+-") in ("inf", "infinity", "nan")


def parse_options(items: Iterable[str]) -> dict[str, Any]:
    """``["key=value", ...]`` -> ``{key: parsed value}``, with a clear error for a bad item."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise ValueError(f"--option must look like KEY=VALUE, got {item!r}")
        out[key] = parse_value(value)
    return out


def _csv_rows(path: str | Path, noun: str) -> tuple[Path, list[list[str]]]:
    """The non-blank rows of the ``--input`` CSV file (``noun``: what its rows hold, for the messages)."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"--input {path}: is a directory, not a CSV file")
    if not path.is_file():
        raise FileNotFoundError(f"--input file not found: {path}")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"--input {path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)]
    except csv.Error as exc:
        raise ValueError(f"--input {path}: cannot parse CSV: {exc}") from None
    if not rows:
        raise ValueError(f"--input {path} has no {noun} (empty file)")
    return path, rows


def _named_columns(path: Path, row: list[str], names: tuple[str, ...]) -> tuple[int, ...]:
    """The indices of ``names`` in the header ``row`` (compared stripped and lower-cased), refusing duplicate
    column names."""
    header = [c.strip().lower() for c in row]
    named = [c for c in header if c]
    dups = sorted({c for c in named if named.count(c) > 1})
    if dups:
        raise ValueError(f"--input {path}: duplicate column(s) {', '.join(dups)} in the header {row}")
    return tuple(header.index(k) for k in names)


def _numbers(path: Path, rows: list[list[str]], cols: tuple[int, ...], what: str) -> NDArray[np.float64]:
    """The cells ``cols`` of every data row as finite floats (``what``: the columns, for the message)."""
    out = np.empty((len(rows), len(cols)))
    for i, r in enumerate(rows):
        try:
            out[i] = [parse_number(r[c], "cell") for c in cols]
        except (ValueError, IndexError):
            raise ValueError(f"--input {path}: data row {i + 1} is not {what}: {r}") from None
    return out


def read_targets(path: str | Path) -> NDArray[np.float64]:
    """Targets (N, 3) from a CSV file with columns x,y,z (any order, case-insensitive) or no header."""
    path, rows = _csv_rows(path, "targets")
    head = [c.strip().lower() for c in rows[0]]
    cols: tuple[int, ...] = (0, 1, 2)
    if {"x", "y", "z"} <= set(head):
        cols = _named_columns(path, rows[0], ("x", "y", "z"))
        rows = rows[1:]
        if not rows:
            raise ValueError(f"--input {path} has no targets (only the header {head})")
    elif not all(_NUMERAL.fullmatch(c.strip()) for c in rows[0][:3]):
        raise ValueError(f"--input {path}: header must name columns x, y, z, got {rows[0]}")
    return _numbers(path, rows, cols, "three finite decimal numbers x, y, z")


@dataclass(frozen=True)
class FileSolution:
    """Solutions of a file of N targets, solved in chunks of :data:`CHUNK_ROWS`."""

    q: NDArray[np.float64]  # (N, n) rad
    error_mm: NDArray[np.float64]  # (N,)
    success: NDArray[np.bool_]  # (N,)
    status: NDArray[np.int8]  # (N,) Status codes


def _solve_file(
    robot: Robot, method: str, targets: NDArray[np.float64], options: dict[str, Any], show: bool
) -> FileSolution:
    """Solve ``targets`` (N, 3) mm in chunks of :data:`CHUNK_ROWS`, with a progress bar where ``show``."""
    from snakeik._progress import progress

    n = targets.shape[0]
    out = FileSolution(
        q=np.empty((n, robot.n)),
        error_mm=np.empty(n),
        success=np.empty(n, dtype=bool),
        status=np.empty(n, dtype=np.int8),
    )
    bar = progress(total=n, desc=f"ik {method}", disable=None if show else True)
    for start in range(0, n, CHUNK_ROWS):
        sl = slice(start, min(n, start + CHUNK_ROWS))
        res = solve(robot, targets[sl], method=method, **options)
        out.q[sl] = res.q
        out.error_mm[sl] = res.error_mm
        out.success[sl] = res.success
        out.status[sl] = res.status
        bar.update(sl.stop - sl.start)
    bar.close()
    return out


def _file_summary(sol: FileSolution, robot: Robot, method: str) -> dict[str, Any]:
    """The summary printed after ``--output``: counts per status (CONVERGED folded away), largest error."""
    return {
        "robot": robot.name,
        "method": method,
        "targets": int(sol.q.shape[0]),
        "reached": int(sol.success.sum()),
        "status": {
            s.name: int((sol.status == s).sum())
            for s in Status
            if s.name != "CONVERGED" and (sol.status == s).any()
        },
        "max_error_mm": float(sol.error_mm.max()) if sol.error_mm.size else 0.0,
    }


def _write_csv(stream: IO[str], sol: FileSolution) -> None:
    """Write ``q1..qn,error_mm,success,status``, one row per target, floats as ``repr``."""
    w = csv.writer(stream, lineterminator="\n")
    w.writerow([f"q{i + 1}" for i in range(sol.q.shape[1])] + ["error_mm", "success", "status"])
    rows = zip(sol.q.tolist(), sol.error_mm.tolist(), sol.success.tolist(), sol.status.tolist(), strict=True)
    for qi, e, s, st in rows:
        w.writerow([repr(v) for v in qi] + [repr(e), "true" if s else "false", Status(st).name])


def _method_options(args: argparse.Namespace) -> dict[str, Any]:
    """``-O KEY=VALUE`` items, plus ``--obstacles`` as the ``obstacles`` option."""
    options = parse_options(args.option)
    if args.obstacles:
        from snakeik.safety.scene import load_scene

        if "obstacles" in options:
            raise ValueError("give obstacles either with --obstacles or with --option, not both")
        options["obstacles"] = load_scene(args.obstacles)
    return options


def _batch_json(sol: FileSolution, targets: NDArray[np.float64], robot: Robot, method: str) -> dict[str, Any]:
    """``--input CSV --json`` without ``--output``: the summary and one record per target."""
    names = [Status(int(s)).name for s in sol.status.tolist()]
    rows = zip(
        targets.tolist(), sol.q.tolist(), sol.error_mm.tolist(), sol.success.tolist(), names, strict=True
    )
    return {
        **_file_summary(sol, robot, method),
        "results": [
            {"target": t, "q": q, "error_mm": e, "success": s, "status": st} for t, q, e, s, st in rows
        ],
    }


def _run_file(args: argparse.Namespace, robot: Robot, method: str, options: dict[str, Any]) -> int:
    """``--input CSV``: solve every row, write the CSV, print a summary where the CSV went to a file.

    With ``--json``: the summary as JSON after ``--output``, else the whole batch as JSON on stdout.
    """
    if args.xyz:
        raise ValueError("give either X Y Z or --input, not both")
    check_output_file(args.output, "--output")  # refused before the (possibly long) solve
    targets = read_targets(args.input)
    sol = _solve_file(robot, method, targets, options, not args.no_progress)
    if args.json and not args.output:
        print(dump_json(_batch_json(sol, targets, robot, method)))
    elif args.output:
        with atomic_output(args.output, "w") as fh:  # a failed write leaves an old file untouched
            _write_csv(fh, sol)
        summary = _file_summary(sol, robot, method)
        if args.json:
            print(dump_json(summary))
        else:
            print(
                f"{summary['reached']}/{summary['targets']} reached ({method}, robot {robot.name}); "
                f"max error {summary['max_error_mm']:.3g} mm; wrote {args.output}"
            )
    else:
        _write_csv(sys.stdout, sol)
    return 0 if bool(sol.success.all()) else 1


def _run_one(args: argparse.Namespace, robot: Robot, method: str, options: dict[str, Any]) -> int:
    """One target ``X Y Z``: print the result as text or JSON."""
    if args.output:
        raise ValueError("--output needs --input (a CSV of targets)")
    if len(args.xyz) != 3:
        raise ValueError(f"give one target as X Y Z (mm) or --input CSV; got {len(args.xyz)} numbers")
    if args.direction is not None:
        return _run_aim(args, robot, method, options)
    if args.insertion:
        raise ValueError("--insertion solves the stage together with --direction DX DY DZ: give both")
    res = solve(robot, np.array(args.xyz, dtype=float), method=method, **options)
    status = Status(int(res.status))
    if args.json:
        record = {
            "robot": robot.name,
            "method": method,
            "target": list(args.xyz),
            "q": res.q,
            "tip": res.tip,
            "error_mm": res.error_mm,
            "success": res.success,
            "status": status.name,
            "extras": dict(res.extras),
        }
        print(dump_json(record))
    else:
        print(f"robot {robot.name}, method {method}, target {fmt_vec(args.xyz)} mm")
        print(f"  q      = {fmt_vec(res.q, 6)} rad")
        print(f"  tip    = {fmt_vec(res.tip, 6)} mm")
        print(f"  error  = {float(res.error_mm):.3g} mm  ({status.name})")
    return 0 if bool(res.success) else 1


def _run_aim(args: argparse.Namespace, robot: Robot, method: str, options: dict[str, Any]) -> int:
    """One target ``X Y Z --direction DX DY DZ [--insertion]``: position and tool axis."""
    from snakeik.ik.aim import AimResult

    options = {**options, "direction": np.array(args.direction, dtype=float), "insertion": args.insertion}
    res = solve(robot, np.array(args.xyz, dtype=float), method=method, **options)
    assert isinstance(res, AimResult)
    status = Status(int(res.status))
    if args.json:
        record = {
            "robot": robot.name,
            "method": method,
            "target": list(args.xyz),
            "direction": list(args.direction),
            "q": res.q,
            "insertion_mm": res.insertion,
            "tip": res.tip,
            "axis": res.axis,
            "error_mm": res.error_mm,
            "error_rad": res.error_rad,
            "solutions": res.solutions,
            "success": res.success,
            "status": status.name,
        }
        print(dump_json(record))
    else:
        print(
            f"robot {robot.name}, method {method}, target {fmt_vec(args.xyz)} mm, "
            f"direction {fmt_vec(args.direction)}"
        )
        print(f"  q         = {fmt_vec(res.q, 6)} rad")
        print(f"  insertion = {float(res.insertion):.6f} mm")
        print(f"  tip       = {fmt_vec(res.tip, 6)} mm")
        print(f"  axis      = {fmt_vec(res.axis, 6)}")
        print(
            f"  error     = {float(res.error_mm):.3g} mm, {float(res.error_rad):.3g} rad  ({status.name}; "
            f"{int(res.solutions)} exact solutions inside the limits)"
        )
    return 0 if bool(res.success) else 1


def read_poses(path: str | Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Targets (N, 3) and directions (N, 3) from a CSV file with the named columns x,y,z,dx,dy,dz."""
    path, rows = _csv_rows(path, "poses")
    names = ("x", "y", "z", "dx", "dy", "dz")
    head = [c.strip().lower() for c in rows[0]]
    if not set(names) <= set(head):
        raise ValueError(
            f"--input {path} with --aim: the header must name columns {', '.join(names)}, got {head}"
        )
    cols = _named_columns(path, rows[0], names)
    if len(rows) == 1:
        raise ValueError(f"--input {path} has no poses (only the header)")
    out = _numbers(path, rows[1:], cols, "six finite decimal numbers x, y, z, dx, dy, dz")
    return out[:, :3], out[:, 3:]


def _run_aim_file(args: argparse.Namespace, robot: Robot, method: str, options: dict[str, Any]) -> int:
    """``--input CSV --aim``: a position and a tool direction per row; the CSV of poses out."""
    from snakeik.ik.aim import AimResult

    if args.xyz:
        raise ValueError("give either X Y Z or --input, not both")
    check_output_file(args.output, "--output")
    targets, dirs = read_poses(args.input)
    res = solve(robot, targets, method=method, **{**options, "direction": dirs, "insertion": args.insertion})
    assert isinstance(res, AimResult)
    names = [Status(int(v)).name for v in res.status.tolist()]
    header = [f"q{i + 1}" for i in range(robot.n)] + [
        "insertion_mm",
        "error_mm",
        "error_rad",
        "success",
        "status",
    ]

    # per pose: q, insertion, error_mm, error_rad, success, status (the CSV's and the JSON's columns)
    rows = list(
        zip(
            res.q.tolist(),
            res.insertion.tolist(),
            res.error_mm.tolist(),
            res.error_rad.tolist(),
            res.success.tolist(),
            names,
            strict=True,
        )
    )

    def write(stream: IO[str]) -> None:
        w = csv.writer(stream, lineterminator="\n")
        w.writerow(header)
        for q, s, e, a, ok, st in rows:
            w.writerow([repr(v) for v in q] + [repr(s), repr(e), repr(a), "true" if ok else "false", st])

    reached = int(res.success.sum())
    if args.output:
        with atomic_output(args.output, "w") as fh:
            write(fh)
        summary = {
            "robot": robot.name,
            "method": method,
            "poses": int(targets.shape[0]),
            "reached": reached,
            "max_error_mm": float(res.error_mm.max()),
            "max_error_rad": float(res.error_rad.max()),
        }
        if args.json:
            print(dump_json(summary))
        else:
            print(
                f"{reached}/{targets.shape[0]} poses reached ({method} aim, robot {robot.name}); max error "
                f"{summary['max_error_mm']:.3g} mm, {summary['max_error_rad']:.3g} rad; wrote {args.output}"
            )
    elif args.json:
        print(
            dump_json(
                {
                    "robot": robot.name,
                    "method": method,
                    "poses": int(targets.shape[0]),
                    "reached": reached,
                    "results": [
                        {
                            "target": t,
                            "direction": d,
                            "q": q,
                            "insertion_mm": s,
                            "error_mm": e,
                            "error_rad": a,
                            "success": ok,
                            "status": st,
                        }
                        for t, d, (q, s, e, a, ok, st) in zip(
                            targets.tolist(), dirs.tolist(), rows, strict=True
                        )
                    ],
                }
            )
        )
    else:
        write(sys.stdout)
    return 0 if reached == targets.shape[0] else 1


def run(args: argparse.Namespace) -> int:
    """Run ``snakeik ik``; exit status 0 when every target is reached, else 1."""
    if args.list_methods:
        if args.xyz or args.input or args.output:
            raise ValueError("--list-methods lists the methods and exits: give it without targets")
        print(dump_json(methods_json()) if args.json else methods_text())
        return 0
    robot = load_robot(args.robot)
    method = resolve_method(args.method)
    options = _method_options(args)
    if args.input:
        if args.direction is not None:
            raise ValueError(
                "--direction aims one target X Y Z; for a CSV give columns dx, dy, dz with --aim"
            )
        if args.aim:
            return _run_aim_file(args, robot, method, options)
        if args.insertion:
            raise ValueError("--insertion solves the stage with --aim (CSV) or --direction (one target)")
        return _run_file(args, robot, method, options)
    if args.aim:
        raise ValueError(
            "--aim reads directions from --input CSV columns dx, dy, dz; for one target: --direction"
        )
    return _run_one(args, robot, method, options)
