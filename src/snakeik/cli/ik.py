"""``snakeik ik``: inverse kinematics of one target or a CSV file of targets, with any method."""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path

import numpy as np

from snakeik.cli._common import add_robot_argument, dump_json, fmt_vec, load_robot
from snakeik.ik.registry import methods, resolve_method, solve
from snakeik.ik.result import Status

#: Rows solved per call in batch mode (one progress-bar step each).
CHUNK_ROWS = 10_000


def add_parser(sub):
    p = sub.add_parser(
        "ik",
        help="inverse kinematics: joint angles (rad) for tip targets (mm)",
        description="Solve position IK for one target (X Y Z) or for a CSV file of targets "
        "(--input, columns x,y,z; writes q1..qn,error_mm,success,status). "
        "Exit status: 0 when every target is reached, 1 when any is not, 2 on bad input.",
    )
    add_robot_argument(p)
    p.add_argument(
        "--method", default="exact", help=f"IK method (default exact); one of {', '.join(methods())}"
    )
    p.add_argument("xyz", nargs="*", type=float, metavar="X Y Z", help="one target in mm (world frame)")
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
        "--obstacles",
        metavar="SCENE",
        help="spherical organs from a scene .toml/.json or a built-in scene name, passed as the "
        "method's obstacles option (e.g. with -O criterion=clearance)",
    )
    p.add_argument(
        "--json", action="store_true", help="print the result (one target) or a summary (file) as JSON"
    )
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar in batch mode")
    p.set_defaults(run=run)
    return p


def parse_value(text: str):
    """Option value from text: bool, int, float, comma-separated floats, else the string."""
    low = text.strip().lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if low in ("none", "null"):
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    if "," in text:
        try:
            return [float(v) for v in text.split(",")]
        except ValueError:
            pass
    return text


def parse_options(items) -> dict:
    """``["key=value", ...]`` -> ``{key: parsed value}``, with a clear error for a bad item."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise ValueError(f"--option must look like KEY=VALUE, got {item!r}")
        out[key] = parse_value(value)
    return out


def read_targets(path) -> np.ndarray:
    """Targets (N, 3) from a CSV file with columns x,y,z (any order, case-insensitive) or no header."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"--input file not found: {path}")
    rows = [
        r
        for r in csv.reader(io.StringIO(path.read_text(encoding="utf-8-sig")))
        if r and any(c.strip() for c in r)
    ]
    if not rows:
        raise ValueError(f"--input {path} has no targets (empty file)")
    head = [c.strip().lower() for c in rows[0]]
    cols = (0, 1, 2)
    if {"x", "y", "z"} <= set(head):
        cols = tuple(head.index(k) for k in ("x", "y", "z"))
        rows = rows[1:]
        if not rows:
            raise ValueError(f"--input {path} has no targets (only the header {head})")
    else:
        try:
            [float(c) for c in rows[0][:3]]
        except ValueError:
            raise ValueError(f"--input {path}: header must name columns x, y, z, got {rows[0]}") from None
    out = np.empty((len(rows), 3))
    for i, r in enumerate(rows):
        try:
            out[i] = [float(r[c]) for c in cols]
        except (ValueError, IndexError):
            raise ValueError(f"--input {path}: data row {i + 1} is not three numbers x, y, z: {r}") from None
    return out


def _solve_file(robot, method, targets, options, show):
    from snakeik._progress import progress

    n = targets.shape[0]
    q = np.empty((n, robot.n))
    err = np.empty(n)
    ok = np.empty(n, dtype=bool)
    status = np.empty(n, dtype=np.int8)
    bar = progress(total=n, desc=f"ik {method}", disable=None if show else True)
    for start in range(0, n, CHUNK_ROWS):
        sl = slice(start, min(n, start + CHUNK_ROWS))
        res = solve(robot, targets[sl], method=method, **options)
        q[sl], err[sl], ok[sl], status[sl] = res.q, res.error_mm, res.success, res.status
        bar.update(sl.stop - sl.start)
    bar.close()
    return q, err, ok, status


def _write_csv(stream, q, err, ok, status):
    w = csv.writer(stream, lineterminator="\n")
    w.writerow([f"q{i + 1}" for i in range(q.shape[1])] + ["error_mm", "success", "status"])
    for qi, e, s, st in zip(q.tolist(), err.tolist(), ok.tolist(), status.tolist()):
        w.writerow([repr(v) for v in qi] + [repr(e), "true" if s else "false", Status(st).name])


def run(args) -> int:
    robot = load_robot(args.robot)
    method = resolve_method(args.method)
    options = parse_options(args.option)
    if args.obstacles:
        from snakeik.safety.scene import load_scene

        if "obstacles" in options:
            raise ValueError("give obstacles either with --obstacles or with --option, not both")
        options["obstacles"] = load_scene(args.obstacles)
    if args.input:
        if args.xyz:
            raise ValueError("give either X Y Z or --input, not both")
        targets = read_targets(args.input)
        q, err, ok, status = _solve_file(robot, method, targets, options, not args.no_progress)
        if args.output:
            with open(args.output, "w", newline="") as fh:
                _write_csv(fh, q, err, ok, status)
        else:
            _write_csv(sys.stdout, q, err, ok, status)
        summary = {
            "robot": robot.name,
            "method": method,
            "targets": int(targets.shape[0]),
            "reached": int(ok.sum()),
            "status": {
                s.name: int((status == s).sum())
                for s in Status
                if s.name != "CONVERGED" and (status == s).any()
            },
            "max_error_mm": float(err.max()) if err.size else 0.0,
        }
        if args.output:
            if args.json:
                print(dump_json(summary))
            else:
                print(
                    f"{summary['reached']}/{summary['targets']} reached ({method}, robot {robot.name}); "
                    f"max error {summary['max_error_mm']:.3g} mm; wrote {args.output}"
                )
        return 0 if bool(ok.all()) else 1
    if args.output:
        raise ValueError("--output needs --input (a CSV of targets)")
    if len(args.xyz) != 3:
        raise ValueError(f"give one target as X Y Z (mm) or --input CSV; got {len(args.xyz)} numbers")
    res = solve(robot, np.array(args.xyz, dtype=float), method=method, **options)
    status = Status(int(res.status))
    if args.json:
        print(
            dump_json(
                {
                    "robot": robot.name,
                    "method": method,
                    "target": list(args.xyz),
                    "q": res.q,
                    "tip": res.tip,
                    "error_mm": res.error_mm,
                    "success": res.success,
                    "status": status.name,
                    "extras": {k: v for k, v in res.extras.items()},
                }
            )
        )
        return 0 if bool(res.success) else 1
    print(f"robot {robot.name}, method {method}, target {fmt_vec(args.xyz)} mm")
    print(f"  q      = {fmt_vec(res.q, 6)} rad")
    print(f"  tip    = {fmt_vec(res.tip, 6)} mm")
    print(f"  error  = {float(res.error_mm):.3g} mm  ({status.name})")
    return 0 if bool(res.success) else 1
