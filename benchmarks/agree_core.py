"""Same answers from the compiled core (issue #22): reach on the workspaces, agreement with the old solver.

Run from the repository root::

    python benchmarks/agree_core.py            # the evidence: full grids, 20,000 FK targets per robot,
                                               # >= 200,000 targets against the old solver (a few minutes)
    python benchmarks/agree_core.py --quick    # a smoke run: 500 targets per cell, grids subsampled

Writes ``benchmarks/results/core_agreement.json`` and ``core_agreement.md`` (``core_agreement_quick.*``
with ``--quick``).

(a) Reach, this checkout only.  Both workspace grids of the paper (Table 4, 194,481 targets each,
``snakeik.paper.workspace.paper_workspace``) and 20,000 FK targets of uniform random configurations
per robot of the catalogue with 2, 4, 6, 8 and 12 links (``paper-2link``, ``paper-4link``,
``snake-3module``, ``snake-4module``, ``snake-6module``, and the ``table1-<n>module`` chain with the
long link first), one ``snakeik.solve(robot, targets, method="exact")`` batch each.  Every target is
reachable by construction, so a target counts as reached when the tip of the answer, computed by
an independent standard-DH product in numpy written below (not ``snakeik.fk``, which is now the
compiled core), lies within 1e-6 mm of it; a status other than ``REACHED`` is a false
``UNREACHABLE``.  Also: 500 targets per robot solved one at a time through ``snakeik.ik.Solver``
equal their rows of the batch bit for bit.

(b) Agreement with the old numpy solver: main before the core, commit 18157be, run in a subprocess
with ``PYTHONPATH`` set to its worktree (``git worktree add ../snakeik-old 18157be``; ``--old-src``;
``snakeik.__file__`` is checked).  Cells of robot x kind of target x reference, both sides on the
same arrays with default options (criterion ``"closest"``) unless the cell says otherwise: random FK
targets with the default (zero) reference, a random reference per target, the true configuration
as reference, the true one perturbed (tracking); near-singular configurations; near the edge of
reach; unreachable targets far out and a hair outside reach; uniform points of the reach ball
(reachable or not); points on and near the base axis; and +-1 rad joint limits with ``"closest"``
and ``"limits"``.  Compared: the status of every target, and the wrapped joint difference
|dq| = max_j |wrap(q_new - q_old)|.  Each target with |dq| > 1e-9 rad is classified:

* **tie (reached)**: both answers reach the target (tip within 1e-6 mm) and are equally near the
  reference, | |wrap(q_new - ref)| - |wrap(q_old - ref)| | <= 1e-9 rad (``"limits"``: the reference is
  the middle of the ranges, which is what it ranks by);
* **tie (unreachable)**: both say UNREACHABLE, their nearest distances agree within 1e-9 mm and they
  are equally near the reference as above;
* **real difference**: anything else, split by which answer is nearer the reference (both reached)
  or nearer the target (not both reached); up to ``--examples`` are printed and saved.
"""

from __future__ import annotations

import sys

from _core_common import use_src_from_env

_WORKER_SRC = use_src_from_env()  # before snakeik is imported: the worker imports the old code
# ruff: noqa: E402

import argparse
import json
import math
import os
import subprocess
import tempfile
import time
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from _core_common import (
    OLD_COMMIT,
    REPO,
    SRC_ENV,
    check_imported_from,
    git_head,
    load_average,
    machine,
    old_src_or_reason,
)

import snakeik

OUT = Path(__file__).resolve().parent / "results"
TOL_MM = 1e-6
DQ_TOL = 1e-9
#: Robots of (a) and (b), by links: the paper's modules and whole snakes, and Table 1 as printed.
REACH_ROBOTS = [
    "paper-2link", "paper-4link", "snake-3module", "snake-4module", "snake-6module",
    "table1-1module", "table1-2module", "table1-3module", "table1-4module", "table1-6module",
]  # fmt: skip
AGREE_ROBOTS = [
    "paper-2link",
    "paper-4link",
    "snake-3module",
    "snake-4module",
    "snake-6module",
    "table1-2module",
    "table1-4module",
]
KINDS = {
    "random": "FK of uniform configurations, default (zero) reference",
    "random_ref": "FK of uniform configurations, a uniform random reference per target",
    "truth_ref": "FK of uniform configurations, the true configuration as reference",
    "tracking": "FK of uniform configurations, the true one + N(0, 0.05 rad) as reference",
    "near_singular": "configurations in {0, +-pi/2, pi} + N(0, 1e-9 rad), random reference",
    "edge_of_reach": "nearly straight (theta1 uniform, others N(0, 1e-3 rad)), zero reference",
    "unreachable_far": "1.001-3 reaches out, random directions, random reference",
    "unreachable_near": "(1 + U(1e-10, 1e-4)) reaches out, zero reference",
    "ball": "uniform in the reach ball (reachable or not), zero reference",
    "axis": "on and within 1e-9 mm of the base axis (origin included), random reference",
}
LIMIT_CELLS = {
    "limits_closest": "paper-4link, limits +-1 rad, criterion 'closest': 80 % FK inside the limits, "
    "20 % random in the ball; random reference inside",
    "limits_limits": "paper-4link, limits +-1 rad, criterion 'limits': same targets",
}


# ----------------------------------------------------------------------------- independent FK
def dh_tip(robot, q: np.ndarray) -> np.ndarray:
    """Tip positions (N, 3) mm: the product of standard-DH transforms Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    if not np.allclose(np.asarray(robot.base), np.eye(4)) or float(robot.insertion) != 0.0:
        raise ValueError(f"dh_tip handles a robot at the origin with no insertion; {robot.name} is not")
    q = np.atleast_2d(np.asarray(q, dtype=float)) + np.asarray(robot.theta_offset, dtype=float)
    n = q.shape[0]
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    p = np.zeros((n, 3))
    for i in range(robot.n):
        c, s = np.cos(q[:, i]), np.sin(q[:, i])
        ca, sa = math.cos(robot.alpha[i]), math.sin(robot.alpha[i])
        a, d = float(robot.a[i]), float(robot.d[i])
        A = np.zeros((n, 3, 3))
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2] = c, -s * ca, s * sa
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2] = s, c * ca, -c * sa
        A[:, 2, 1], A[:, 2, 2] = sa, ca
        t = np.stack([a * c, a * s, np.full(n, d)], axis=-1)
        p = p + np.einsum("nij,nj->ni", R, t)
        R = np.einsum("nij,njk->nik", R, A)
    return p


def wrap(x: np.ndarray) -> np.ndarray:
    """Angles into [-pi, pi)."""
    return (np.asarray(x) + math.pi) % (2 * math.pi) - math.pi


# ----------------------------------------------------------------------------- (a) reach
def reach_part(quick: bool, n_random: int) -> dict:
    """Both grids and random FK targets per robot: reach and false UNREACHABLE; single call == batch row."""
    from snakeik.paper.workspace import paper_workspace, subsample_indices

    out: dict[str, Any] = {"grids": {}, "random_fk": {}, "single_vs_batch": {}}
    check = snakeik.preset("snake-6module")
    qs = np.random.default_rng(5).uniform(-math.pi, math.pi, (1000, check.n))
    out["independent_fk_vs_snakeik_fk_max_mm"] = float(
        np.abs(dh_tip(check, qs) - snakeik.fk(check, qs)).max()
    )
    for name in ("paper-2link", "paper-4link"):
        robot = snakeik.preset(name)
        _, targets = paper_workspace(robot)
        if quick:
            targets = targets[subsample_indices(len(targets), 20_000)]
        out["grids"][name] = _reach_one(robot, targets)
        print(f"  grid {name}: {out['grids'][name]}", flush=True)
    for name in REACH_ROBOTS:
        robot = snakeik.preset(name)
        rng = np.random.default_rng(zlib.crc32(f"{name}/reach".encode()))
        targets = dh_tip(robot, rng.uniform(-math.pi, math.pi, (n_random, robot.n)))
        out["random_fk"][name] = _reach_one(robot, targets) | {"links": robot.n}
        print(f"  random FK {name}: {out['random_fk'][name]}", flush=True)
        k = min(500 if not quick else 100, len(targets))
        batch = snakeik.solve(robot, targets[:k], method="exact")
        solver = snakeik.ik.Solver(robot, method="exact")
        same = 0
        for i in range(k):
            r = solver(np.array(targets[i]))
            same += bool(
                np.array_equal(np.asarray(r.q), np.asarray(batch.q)[i])
                and int(r.status) == int(batch.status[i])
            )
        out["single_vs_batch"][name] = {"targets": k, "bit_identical": same}
    return out


def _reach_one(robot, targets: np.ndarray) -> dict:
    t0 = time.perf_counter()
    res = snakeik.solve(robot, targets, method="exact")
    dt = time.perf_counter() - t0
    err = np.linalg.norm(dh_tip(robot, np.asarray(res.q)) - targets, axis=-1)
    status = np.asarray(res.status)
    n = len(targets)
    reached = int(np.count_nonzero(err <= TOL_MM))
    return {
        "targets": n,
        "reached_1e-6mm": reached,
        "reached_percent": 100.0 * reached / n,
        "false_unreachable": int(np.count_nonzero(status != int(snakeik.Status.REACHED))),
        "reached_flag_but_error_over_tol": int(
            np.count_nonzero((status == int(snakeik.Status.REACHED)) & (err > TOL_MM))
        ),
        "max_error_mm": float(err.max()),
        "seconds": dt,
    }


# ----------------------------------------------------------------------------- (b) cells
def _dirs(rng: np.random.Generator, n: int) -> np.ndarray:
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def make_cell(robot_name: str, kind: str, n: int) -> dict:
    """Targets (n, 3) and reference (n, links) or None of one cell, seeded by its name."""
    rng = np.random.default_rng(zlib.crc32(f"{robot_name}/{kind}".encode()))
    base = snakeik.preset(robot_name if not kind.startswith("limits") else "paper-4link")
    L, R = base.n, base.reach
    ref: np.ndarray | None = rng.uniform(-math.pi, math.pi, (n, L))
    spec: dict[str, Any] = {"robot": base.name, "kind": kind, "criterion": "closest", "limits": None}
    if kind in ("random", "random_ref", "truth_ref", "tracking"):
        q = rng.uniform(-math.pi, math.pi, (n, L))
        targets = dh_tip(base, q)
        ref = {
            "random": None,
            "random_ref": ref,
            "truth_ref": q,
            "tracking": wrap(q + rng.normal(0, 0.05, q.shape)),
        }[kind]
    elif kind == "near_singular":
        q = rng.choice([0.0, math.pi / 2, -math.pi / 2, math.pi], (n, L)) + rng.normal(0, 1e-9, (n, L))
        targets = dh_tip(base, q)
    elif kind == "edge_of_reach":
        q = rng.normal(0, 1e-3, (n, L))
        q[:, 0] = rng.uniform(-math.pi, math.pi, n)
        q[: n // 10, 1:] = 0.0  # a tenth exactly straight: on the reach sphere
        targets, ref = dh_tip(base, q), None
    elif kind == "unreachable_far":
        targets = _dirs(rng, n) * rng.uniform(1.001, 3.0, (n, 1)) * R
    elif kind == "unreachable_near":
        targets, ref = _dirs(rng, n) * (1 + rng.uniform(1e-10, 1e-4, (n, 1))) * R, None
    elif kind == "ball":
        targets, ref = _dirs(rng, n) * (rng.uniform(0, 1, (n, 1)) ** (1 / 3)) * R, None
    elif kind == "axis":
        targets = np.column_stack([rng.normal(0, 1e-9, n), rng.normal(0, 1e-9, n), rng.uniform(-R, R, n)])
        targets[: n // 4, :2] = 0.0  # a quarter exactly on the axis
        targets[0] = 0.0  # the origin
    elif kind.startswith("limits"):
        spec["limits"] = [-1.0, 1.0]
        spec["criterion"] = kind.split("_")[1]
        k = (4 * n) // 5
        q = rng.uniform(-1.0, 1.0, (n, L))
        targets = np.concatenate([dh_tip(base, q[:k]), _dirs(rng, n - k) * rng.uniform(0, 1, (n - k, 1)) * R])
        ref = rng.uniform(-1.0, 1.0, (n, L)) if spec["criterion"] == "closest" else None
    else:
        raise ValueError(f"unknown kind {kind!r}")
    return {"spec": spec, "targets": np.ascontiguousarray(targets, dtype=float), "reference": ref}


def cell_robot(spec: dict):
    base = snakeik.preset(spec["robot"])
    if spec["limits"] is None:
        return base
    lo, hi = spec["limits"]
    return snakeik.Robot(
        a=base.a,
        alpha=base.alpha,
        d=base.d,
        limits=np.tile([lo, hi], (base.n, 1)),
        name=f"{base.name}{lo:+g}{hi:+g}",
    )


def solve_cell(spec: dict, targets: np.ndarray, reference: np.ndarray | None) -> dict:
    """Solve one cell on the imported ``snakeik``: q, status, error_mm and the time."""
    robot = cell_robot(spec)
    opts: dict[str, Any] = {"criterion": spec["criterion"]}
    if reference is not None:
        opts["reference"] = reference
    t0 = time.perf_counter()
    res = snakeik.solve(robot, targets, method="exact", **opts)
    dt = time.perf_counter() - t0
    return {
        "q": np.asarray(res.q, dtype=float),
        "status": np.asarray(res.status).astype(int),
        "error_mm": np.asarray(res.error_mm, dtype=float),
        "seconds": dt,
    }


def old_worker_main(inp: str, out: str) -> int:
    """In the old-code subprocess: solve every cell of ``inp`` (npz), write q/status/error_mm to ``out``."""
    src = check_imported_from(_WORKER_SRC) if _WORKER_SRC else "?"
    data = np.load(inp, allow_pickle=False)
    specs = json.loads(str(data["specs"]))
    res: dict[str, np.ndarray] = {}
    times = []
    for i, spec in enumerate(specs):
        ref = data[f"ref{i}"] if f"ref{i}" in data.files else None
        r = solve_cell(spec, data[f"targets{i}"], ref)
        res[f"q{i}"], res[f"status{i}"], res[f"err{i}"] = r["q"], r["status"], r["error_mm"]
        times.append(r["seconds"])
        print(
            f"    old {spec['robot']:>15} {spec['kind']:<16} {len(r['q']):>7} targets {r['seconds']:7.2f} s",
            file=sys.stderr,
            flush=True,
        )
    np.savez(out, times=np.array(times), src=np.array(src), **res)
    return 0


def classify(spec: dict, targets, ref, new: dict, old: dict, robot) -> dict:
    """Status agreement, |dq| and the classes of the targets with |dq| > 1e-9 rad."""
    n = len(targets)
    if ref is None:  # the solver's default reference (zeros) or, for 'limits', the middle of the ranges
        ref = np.zeros((n, robot.n))
    if spec["criterion"] == "limits":
        lim = np.asarray(robot.limits)
        ref = np.broadcast_to(lim.mean(axis=1), (n, robot.n))
    qn, qo = new["q"], old["q"]
    dq = np.abs(wrap(qn - qo)).max(axis=1)
    en = np.linalg.norm(dh_tip(robot, qn) - targets, axis=1)
    eo = np.linalg.norm(dh_tip(robot, qo) - targets, axis=1)
    dn = np.linalg.norm(wrap(qn - ref), axis=1)
    do = np.linalg.norm(wrap(qo - ref), axis=1)
    same_status = new["status"] == old["status"]
    big = dq > DQ_TOL
    both_reach = (en <= TOL_MM) & (eo <= TOL_MM)
    eq_ref = np.abs(dn - do) <= DQ_TOL
    unreach = int(snakeik.Status.UNREACHABLE)
    both_unreach = (new["status"] == unreach) & (old["status"] == unreach)
    tie_r = big & both_reach & eq_ref
    tie_u = big & ~both_reach & both_unreach & (np.abs(new["error_mm"] - old["error_mm"]) <= 1e-9) & eq_ref
    real = big & ~tie_r & ~tie_u
    same_dist = ~both_reach & both_unreach & (np.abs(new["error_mm"] - old["error_mm"]) <= 1e-9)
    other = real & ~both_reach & ~same_dist
    classes = {
        "tie_reached": int(tie_r.sum()),
        "tie_unreachable": int(tie_u.sum()),
        "real_both_reached_new_nearer_reference": int((real & both_reach & (dn < do)).sum()),
        "real_both_reached_old_nearer_reference": int((real & both_reach & (dn >= do)).sum()),
        "real_unreachable_same_distance_new_nearer_reference": int((real & same_dist & (dn < do)).sum()),
        "real_unreachable_same_distance_old_nearer_reference": int((real & same_dist & (dn >= do)).sum()),
        "real_new_nearer_target": int((other & (en < eo)).sum()),
        "real_old_nearer_target": int((other & (en >= eo)).sum()),
    }
    real_stats = {
        "max_dq_rad": float(dq[real].max()) if real.any() else 0.0,
        "max_ref_distance_diff_rad": float(np.abs(dn - do)[real].max()) if real.any() else 0.0,
        "max_tip_error_diff_mm": float(np.abs(en - eo)[real].max()) if real.any() else 0.0,
    }
    examples = []
    for i in np.flatnonzero(real | ~same_status)[:50]:
        examples.append(
            {
                "robot": robot.name, "kind": spec["kind"], "criterion": spec["criterion"], "index": int(i),
                "target": targets[i].tolist(), "reference": np.asarray(ref[i]).tolist(),
                "q_new": qn[i].tolist(), "q_old": qo[i].tolist(), "dq_max_rad": float(dq[i]),
                "status_new": int(new["status"][i]), "status_old": int(old["status"][i]),
                "error_new_mm": float(en[i]), "error_old_mm": float(eo[i]),
                "ref_distance_new_rad": float(dn[i]), "ref_distance_old_rad": float(do[i]),
            }
        )  # fmt: skip
    hist_edges = [0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3, np.inf]
    hist = np.histogram(dq, bins=hist_edges)[0]
    return {
        "robot": robot.name,
        "links": robot.n,
        "kind": spec["kind"],
        "criterion": spec["criterion"],
        "targets": n,
        "status_new": {str(s): int((new["status"] == s).sum()) for s in np.unique(new["status"])},
        "status_mismatches": int((~same_status).sum()),
        "max_dq_rad": float(dq.max()),
        "dq_over_1e-9": int(big.sum()),
        "dq_bit_identical": int((dq == 0).sum()),
        "dq_histogram": {f"<= {hist_edges[k + 1]:g}": int(hist[k]) for k in range(len(hist))},
        "classes": classes,
        "real_difference_sizes": real_stats,
        "max_error_diff_unreachable_mm": float(np.abs(new["error_mm"] - old["error_mm"])[both_unreach].max())
        if both_unreach.any()
        else 0.0,
        "new_reached_1e-6mm_while_old_not": int(((en <= TOL_MM) & (eo > TOL_MM)).sum()),
        "old_reached_1e-6mm_while_new_not": int(((eo <= TOL_MM) & (en > TOL_MM)).sum()),
        "seconds_new": new["seconds"],
        "seconds_old": old.get("seconds"),
        "examples": examples,
    }


def agreement_part(old_src: Path, per_cell: int) -> dict:
    """Every cell solved here and by the old code in a subprocess; compared target by target."""
    cells = [make_cell(r, k, per_cell) for r in AGREE_ROBOTS for k in KINDS]
    cells += [make_cell("paper-4link", k, max(per_cell // 2, 100)) for k in LIMIT_CELLS]
    with tempfile.TemporaryDirectory() as tmpdir:
        inp, out = Path(tmpdir) / "in.npz", Path(tmpdir) / "out.npz"
        arrays: dict[str, Any] = {"specs": np.array(json.dumps([c["spec"] for c in cells]))}
        for i, c in enumerate(cells):
            arrays[f"targets{i}"] = c["targets"]
            if c["reference"] is not None:
                arrays[f"ref{i}"] = np.ascontiguousarray(c["reference"], dtype=float)
        np.savez(inp, **arrays)
        total = sum(len(c["targets"]) for c in cells)
        print(f"  old solver ({old_src}): {len(cells)} cells, {total} targets ...", flush=True)
        t0 = time.perf_counter()
        env = dict(os.environ, **{SRC_ENV: str(old_src)})
        cmd = [sys.executable, str(Path(__file__).resolve()), "--old-worker", str(inp), str(out)]
        subprocess.run(cmd, env=env, cwd=str(REPO), check=True)
        old_s = time.perf_counter() - t0
        got = np.load(out)
        old_imported = str(got["src"])
        results = []
        t0 = time.perf_counter()
        for i, c in enumerate(cells):
            new = solve_cell(c["spec"], c["targets"], c["reference"])
            old = {
                "q": got[f"q{i}"],
                "status": got[f"status{i}"],
                "error_mm": got[f"err{i}"],
                "seconds": float(got["times"][i]),
            }
            r = classify(c["spec"], c["targets"], c["reference"], new, old, cell_robot(c["spec"]))
            results.append(r)
            print(
                f"  {r['robot']:>15} {r['kind']:<16} {r['targets']:>6}: "
                f"status mismatches {r['status_mismatches']}, "
                f"max |dq| {r['max_dq_rad']:.2e}, > 1e-9: {r['dq_over_1e-9']} {_short(r['classes'])}",
                flush=True,
            )
        new_s = time.perf_counter() - t0
    totals: dict[str, int] = {"targets": 0, "status_mismatches": 0, "dq_over_1e-9": 0, "dq_bit_identical": 0}
    classes: dict[str, int] = {}
    for r in results:
        for k in totals:
            totals[k] += r[k]
        for k, v in r["classes"].items():
            classes[k] = classes.get(k, 0) + v
    examples = [e for r in results for e in r["examples"]]
    hist: dict[str, int] = {}
    for r in results:
        for k, v in r["dq_histogram"].items():
            hist[k] = hist.get(k, 0) + v
    return {
        "dq_histogram": hist,
        "real_difference_sizes": {
            k: max(r["real_difference_sizes"][k] for r in results)
            for k in results[0]["real_difference_sizes"]
        },
        "old_src": old_imported,
        "cells": results,
        "totals": totals,
        "classes": classes,
        "real_differences": sum(v for k, v in classes.items() if k.startswith("real")),
        "max_dq_rad": max(r["max_dq_rad"] for r in results),
        "examples": examples,
        "old_seconds": old_s,
        "new_seconds": new_s,
    }


def _short(classes: dict) -> str:
    parts = [f"{k.replace('real_', 'real:').replace('_', ' ')} {v}" for k, v in classes.items() if v]
    return f"({'; '.join(parts)})" if parts else ""


# ----------------------------------------------------------------------------- report
def _row(*cells: object) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def markdown(rep: dict, command: str, n_examples: int) -> str:
    m = rep["machine"]
    a = rep["reach"]
    old_src = rep.get("agreement", {}).get("old_src", "-")
    md = [
        f"# Compiled core: same answers ({'quick' if rep['quick'] else 'evidence'} run), issue #22",
        "",
        f"Command: `{command}`  ",
        f"Machine: {m['platform']}, {m['processor']}, {m['cpus']} CPUs, Python {m['python']}, "
        f"numpy {m['numpy']} (SIMD: {', '.join(m['numpy_simd']) or '?'}); "
        f"load average at start {m['load_average_at_start']}.  ",
        f"new = this checkout at {rep['new_commit']}; old = `{old_src}` (commit {OLD_COMMIT}).",
        "",
        "## (a) Reach (tip by an independent numpy DH product; every target reachable by construction)",
        "",
        "Independent FK vs `snakeik.fk` on 1,000 random snake-6module configurations: "
        f"max {a['independent_fk_vs_snakeik_fk_max_mm']:.1e} mm.",
        "",
        "| targets | robot | links | reached <= 1e-6 mm | % | false UNREACHABLE | max error (mm) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    rows = [("workspace grid (Table 4)", k, snakeik.preset(k).n, r) for k, r in a["grids"].items()]
    rows += [("random FK", k, r["links"], r) for k, r in a["random_fk"].items()]
    for what, name, links, r in rows:
        md.append(
            _row(
                what,
                name,
                links,
                f"{r['reached_1e-6mm']}/{r['targets']}",
                f"{r['reached_percent']:.4f}",
                r["false_unreachable"],
                f"{r['max_error_mm']:.2e}",
            )
        )
    sv = a["single_vs_batch"]
    md += [
        "",
        "One target at a time through `snakeik.ik.Solver` vs its row of the batch "
        "(q and status bit for bit): "
        + ", ".join(f"{k} {v['bit_identical']}/{v['targets']}" for k, v in sv.items())
        + ".",
    ]
    ag = rep.get("agreement")
    md += ["", f"## (b) Against the old numpy solver (commit {OLD_COMMIT})", ""]
    if ag is None:
        md += [f"Skipped: {rep['skipped'].get('old', '?')}", ""]
        return "\n".join(md)
    t, cl = ag["totals"], ag["classes"]
    sizes = ag["real_difference_sizes"]
    md += [
        f"{t['targets']:,} targets in {len(ag['cells'])} cells: "
        f"status mismatches **{t['status_mismatches']}**; "
        f"max |dq| (wrapped) {ag['max_dq_rad']:.2e} rad; bit-identical q: {t['dq_bit_identical']:,}; "
        f"|dq| > 1e-9 rad: **{t['dq_over_1e-9']}**, of which exact ties {cl['tie_reached']} (reached) + "
        f"{cl['tie_unreachable']} (unreachable) and real differences **{ag['real_differences']}**.",
        f"Old solver {ag['old_seconds']:.0f} s (subprocess, with start-up), "
        f"new {ag['new_seconds']:.0f} s (with the comparison).",
        "",
        "max |dq| over all targets, by size: "
        + ", ".join(f"{k} rad: {v:,}" for k, v in ag["dq_histogram"].items())
        + ".",
        f"Real differences, largest: |dq| {sizes['max_dq_rad']:.2e} rad, difference of the distances to the "
        f"reference {sizes['max_ref_distance_diff_rad']:.2e} rad, difference of the tip errors "
        f"{sizes['max_tip_error_diff_mm']:.2e} mm.",
        "",
        "Columns of real differences: (R) both reached, new / old nearer the reference; (U) both "
        "UNREACHABLE at the same distance (1e-9 mm), new / old nearer the reference; (T) otherwise, "
        "new / old nearer the target.",
        "",
        _row(
            "robot",
            "kind",
            "criterion",
            "targets",
            "status mismatches",
            "max abs dq (rad)",
            "dq > 1e-9",
            "ties (reached / unreachable)",
            "real (R)",
            "real (U)",
            "real (T)",
        ),
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in ag["cells"]:
        c = r["classes"]
        md.append(
            _row(
                r["robot"],
                r["kind"],
                r["criterion"],
                r["targets"],
                r["status_mismatches"],
                f"{r['max_dq_rad']:.1e}",
                r["dq_over_1e-9"],
                f"{c['tie_reached']} / {c['tie_unreachable']}",
                f"{c['real_both_reached_new_nearer_reference']} / "
                f"{c['real_both_reached_old_nearer_reference']}",
                f"{c['real_unreachable_same_distance_new_nearer_reference']} / "
                f"{c['real_unreachable_same_distance_old_nearer_reference']}",
                f"{c['real_new_nearer_target']} / {c['real_old_nearer_target']}",
            )
        )
    md += ["", "Kinds of target:", ""] + [f"- `{k}`: {v}" for k, v in (KINDS | LIMIT_CELLS).items()]
    if ag["examples"]:
        md += [
            "",
            f"Examples of real differences and status mismatches (first {n_examples}; "
            "all in the JSON, up to 50 per cell):",
            "",
        ]
        md += [_example_line(e) for e in ag["examples"][:n_examples]]
    md.append("")
    return "\n".join(md)


def _example_line(e: dict) -> str:
    def f(v: list[float]) -> str:
        return "[" + ", ".join(f"{x:.9f}" for x in v) + "]"

    return (
        f"- {e['robot']} {e['kind']} #{e['index']} ({e['criterion']}): target {f(e['target'])} mm, "
        f"reference {f(e['reference'])}; "
        f"new q {f(e['q_new'])} (status {e['status_new']}, error {e['error_new_mm']:.2e} mm, "
        f"|q-ref| {e['ref_distance_new_rad']:.9f}); "
        f"old q {f(e['q_old'])} (status {e['status_old']}, error {e['error_old_mm']:.2e} mm, "
        f"|q-ref| {e['ref_distance_old_rad']:.9f}); max |dq| {e['dq_max_rad']:.2e} rad"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="smoke run: 500 targets per cell, grids subsampled to 20,000"
    )
    ap.add_argument(
        "--per-cell",
        type=int,
        help="targets per cell of (b) (default 3,000: 7 robots x 10 kinds + 2 limit cells; 500 with --quick)",
    )
    ap.add_argument(
        "--random", type=int, help="random FK targets per robot in (a) (default 20,000; 2,000 with --quick)"
    )
    ap.add_argument(
        "--old-src",
        type=Path,
        help=f"src of the old snakeik (commit {OLD_COMMIT}; default ../snakeik-old/src, $SNAKEIK_OLD_SRC)",
    )
    ap.add_argument(
        "--examples", type=int, default=12, help="examples of real differences in the markdown (default 12)"
    )
    ap.add_argument("--old-worker", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.old_worker:
        return old_worker_main(*args.old_worker)
    per_cell = args.per_cell or (500 if args.quick else 3000)
    n_random = args.random or (2000 if args.quick else 20_000)
    rep: dict[str, Any] = {
        "machine": machine(),
        "quick": args.quick,
        "new_commit": git_head(REPO),
        "skipped": {},
        "tolerance_mm": TOL_MM,
        "dq_tolerance_rad": DQ_TOL,
    }
    print(f"agree_core ({'quick' if args.quick else 'evidence'}): machine {rep['machine']}", flush=True)
    print("(a) reach:", flush=True)
    rep["reach"] = reach_part(args.quick, n_random)
    old, why = old_src_or_reason(args.old_src)
    if old is None:
        rep["skipped"]["old"] = why
        print("skipped (b):", why)
    else:
        print("(b) against the old numpy solver:", flush=True)
        rep["agreement"] = agreement_part(old, per_cell)
    rep["load_average_at_end"] = load_average()
    command = "python benchmarks/agree_core.py" + (" --quick" if args.quick else "")
    for flag, v in (("--per-cell", args.per_cell), ("--random", args.random), ("--old-src", args.old_src)):
        if v is not None:
            command += f" {flag} {v}"
    # numpy's SIMD kernels decide the old (numpy) solver's last bits: a run with some switched off says so
    simd_off = os.environ.get("NPY_DISABLE_CPU_FEATURES", "").strip()
    if simd_off:
        command = f'NPY_DISABLE_CPU_FEATURES="{simd_off}" ' + command
    text = markdown(rep, command, args.examples)
    print(text)
    OUT.mkdir(parents=True, exist_ok=True)
    stem = "core_agreement_quick" if args.quick else "core_agreement"
    if simd_off:
        stem += "_simd_off"
    (OUT / f"{stem}.json").write_text(json.dumps(rep, indent=2) + "\n")
    (OUT / f"{stem}.md").write_text(text)
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
