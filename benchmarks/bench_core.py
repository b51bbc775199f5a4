"""Benchmark of the compiled core (issue #22): timings and callgrind counts against the old solver and peers.

Run from the repository root::

    python benchmarks/bench_core.py --quick     # a few minutes: fewer calls, smaller batches
    python benchmarks/bench_core.py             # the full run (longer timings, peers under callgrind)

Writes ``benchmarks/results/core.json`` and ``core.md`` (``core_quick.*`` with ``--quick``; a ``--cases``
subset adds the cases to the name).

What is measured, each case on every "side" that can run it:

* ``new``: this checkout (``snakeik`` with the compiled core ``snakeik._core``);
* ``old``: the pure-Python/numpy solver of main before the core (commit 18157be), from a worktree
  made with ``git worktree add ../snakeik-old 18157be`` (``--old-src``; see ``_core_common.py``
  for why ``PYTHONPATH`` alone is not enough with an editable install);
* peers: roboticstoolbox-python ``ETS.ik_LM`` and pybullet ``calculateInverseKinematics``, both
  loaded from the same URDF written by ``Robot.to_urdf`` (insertion stage made a fixed joint), on
  the same targets, one call per target from Python; their settings are those of
  ``bench_peers.py`` (rtb: 30 iterations, 100 restarts, position mask, stop at |e| <= 1e-3 mm;
  pybullet: 100 iterations, residual threshold 1e-6 mm, joint damping 1e-6 -- see
  ``peer_pybullet`` for why not its default).  A peer that is not installed is
  skipped with the reason (``pip install roboticstoolbox-python pybullet``).

Cases: one 4-link target (``paper-4link``, FK of uniform random configurations) through
``snakeik.solve(robot, p, method="exact")`` and through ``snakeik.ik.Solver(robot, method="exact")``;
the same for one 8-link target (``snake-4module``); unreachable single targets (1.02-1.5 reaches
out, random directions) beside the reachable ones; batches of 4- and 8-link targets on 1 and 2
threads (option ``threads=``; the old code has one); joint limits of +-1 rad on every joint of the
4-link module with ``criterion="closest"`` and ``"limits"`` (FK of configurations inside them).

Timings: each side in its own worker subprocess, the sides alternating case by case (``--rounds``
rounds, order swapped every round; the best round is kept), so a change of the load of the
shared machine hits all alike.  Single calls: median and p99 of every call, each a
``time.perf_counter`` pair around one call in a Python loop (garbage collector on, as for a user).
Batches: targets/s of the best of ``repeat`` calls.  The load average is recorded at the start
and the end.

Instruction counts (callgrind, noise-free): each side runs once under ``valgrind --tool=callgrind``;
a tiny C helper (compiled here from ``valgrind/callgrind.h``) zeroes the counters, the case runs
N1 calls (or one batch of B1 targets), the counters are dumped; again with N2 (B2);
instructions per call = (I(N2) - I(N1)) / (N2 - N1), which removes everything that does not
grow with the calls (start-up, imports, the loop's set-up, the marker calls).  The counts are those
of all threads of the process (``threads=2`` costs what ``threads=1`` does, plus the hand-off);
OpenBLAS runs with one thread in these processes so that no idle pool is counted.  ``--cg-check``
(default on, off with ``--quick``) also measures ``single4/solve`` as the issue first did -- a whole
``valgrind`` process per N, totals subtracted; the two agree within a few per cent (the Python
allocator and garbage collector do not cost the same in every run).  The ``threads=2`` batches are
also run as whole processes with ``--separate-threads=yes``: the extra targets' instructions per
thread show that both threads work (``split`` in the table).  Under valgrind numpy sees no AVX-512
(valgrind hides it), so the old code's counts are those of its AVX2 kernels.

The C++ core is a moving target while issue #22 is open: the report records the commit (and
whether the tree had uncommitted changes) it measured.
"""

from __future__ import annotations

import sys

from _core_common import use_src_from_env

_WORKER_SRC = use_src_from_env()  # before snakeik is imported: a worker may import the old code
# ruff: noqa: E402

import argparse
import ctypes
import json
import math
import os
import re
import shutil
import subprocess
import tempfile
import time
import warnings
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _core_common import (
    NEW_SRC,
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
ROBOTS = {4: "paper-4link", 8: "snake-4module"}

#: Every case, in the order of the report: name -> what it is.
CASES: dict[str, str] = {
    "single4/solve": "one 4-link target, snakeik.solve(robot, p, method='exact')",
    "single4/solver": "one 4-link target, snakeik.ik.Solver(robot, method='exact')(p)",
    "unreach4/solve": "one unreachable 4-link target, snakeik.solve",
    "unreach4/solver": "one unreachable 4-link target, Solver",
    "single8/solve": "one 8-link target, snakeik.solve",
    "single8/solver": "one 8-link target, Solver",
    "unreach8/solve": "one unreachable 8-link target, snakeik.solve",
    "unreach8/solver": "one unreachable 8-link target, Solver",
    "batch4/t1": "4-link batch, snakeik.solve(robot, targets, threads=1)",
    "batch4/t2": "4-link batch, threads=2",
    "batch8/t1": "8-link batch, threads=1",
    "batch8/t2": "8-link batch, threads=2",
    "limits4/closest": "4-link, limits +-1 rad, criterion='closest', batch",
    "limits4/limits": "4-link, limits +-1 rad, criterion='limits', batch",
    "peer4/rtb": "one 4-link target, roboticstoolbox ETS.ik_LM",
    "peer4/pybullet": "one 4-link target, pybullet calculateInverseKinematics",
    "peer8/rtb": "one 8-link target, roboticstoolbox ETS.ik_LM",
    "peer8/pybullet": "one 8-link target, pybullet calculateInverseKinematics",
}
PEER_LABELS = {"rtb": "roboticstoolbox-python ETS.ik_LM", "pybullet": "pybullet calculateInverseKinematics"}


def sizes(quick: bool) -> dict[str, Any]:
    """Targets, passes and batch sizes of each group of cases (timings; ``cg_*``: callgrind's N1, N2)."""
    return {
        "single4": {"targets": 1000 if quick else 4000, "passes": 3 if quick else 5, "cg": (20, 220)},
        "single8": {
            "targets": 300 if quick else 1500,
            "passes": 2 if quick else 4,
            "cg": (4, 24 if quick else 44),
        },
        "batch4": {
            "targets": 100_000 if quick else 194_481,
            "repeat": 3 if quick else 5,
            "cg": (1000, 11_000),
            "split": (1000, 11_000),  # thread-split runs: the core gives a thread >= 2048 targets
        },
        "batch8": {
            "targets": 20_000 if quick else 100_000,
            "repeat": 2 if quick else 3,
            "cg": (100, 600 if quick else 1100),
            "split": (100, 5100),
        },
        "limits4": {
            "targets": 2000 if quick else 10_000,
            "repeat": 1 if quick else 2,
            "cg": (10, 40 if quick else 110),
        },
        "peer4": {"targets": 1000 if quick else 4000, "passes": 1, "cg": (5, 55)},
        "peer8": {"targets": 300 if quick else 1500, "passes": 1, "cg": (5, 35)},
    }


def group_of(case: str) -> str:
    g = case.split("/")[0]
    return {"unreach4": "single4", "unreach8": "single8"}.get(g, g)


# ----------------------------------------------------------------------------- targets
def _rng(tag: str) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(tag.encode()))


def reachable_targets(robot, n: int) -> np.ndarray:
    """FK of ``n`` uniform random configurations in [-pi, pi) (seeded by the robot's name), mm."""
    return np.asarray(
        snakeik.fk(robot, _rng(f"{robot.name}/reachable").uniform(-math.pi, math.pi, (n, robot.n)))
    )


def unreachable_targets(robot, n: int) -> np.ndarray:
    """``n`` points 1.02-1.5 reaches from the base in random directions (seeded), mm."""
    rng = _rng(f"{robot.name}/unreachable")
    d = rng.normal(size=(n, 3))
    return d * (rng.uniform(1.02, 1.5, (n, 1)) * robot.reach / np.linalg.norm(d, axis=1, keepdims=True))


def limited_robot():
    base = snakeik.preset("paper-4link")
    return snakeik.Robot(
        a=base.a, alpha=base.alpha, limits=np.tile([-1.0, 1.0], (4, 1)), name="paper-4link+-1"
    )


def limited_targets(robot, n: int) -> np.ndarray:
    """FK of configurations inside the +-1 rad limits (seeded), mm."""
    return np.asarray(snakeik.fk(robot, _rng("limits/+-1").uniform(-1.0, 1.0, (n, 4))))


# ----------------------------------------------------------------------------- peers
def peer_urdf(robot, folder: Path) -> Path:
    """``Robot.to_urdf`` with the insertion stage fixed (the peers must not move it): the file's path."""
    text = robot.to_urdf()
    fixed, k = re.subn(r'(<joint name="insertion" type=)"prismatic"', r'\1"fixed"', text)
    if k != 1:
        raise RuntimeError("Robot.to_urdf: no prismatic 'insertion' joint found to fix")
    path = folder / f"{robot.name}.urdf"
    path.write_text(fixed)
    return path


def peer_rtb(robot, urdf: Path) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """rtb ``ETS.ik_LM`` on the URDF (metres); settings of bench_peers.py.  Returns (solve, FK check mm)."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Robot.URDF is deprecated in rtb 1.5 but is its URDF loader
        model = rtb.Robot.URDF(str(urdf))
    ets = model.ets(end="tip")
    if ets.n != robot.n:
        raise RuntimeError(f"rtb found {ets.n} joints in the URDF, expected {robot.n}")
    mask = np.array([1.0, 1, 1, 0, 0, 0])
    qs = _rng("fkcheck").uniform(-math.pi, math.pi, (20, robot.n))
    fk_err = max(float(np.linalg.norm(ets.fkine(q).t * 1e3 - snakeik.fk(robot, q))) for q in qs)

    def solve(p: np.ndarray) -> np.ndarray:
        # tol is on 0.5 |e|^2 in m^2: 5e-13 <=> |e| <= 1e-6 m = 1e-3 mm (bench_peers' 5e-7 mm^2)
        sol = ets.ik_LM(SE3(*(p * 1e-3)).A, ilimit=30, slimit=100, tol=5e-13, mask=mask, joint_limits=False)
        return np.asarray(sol.q if hasattr(sol, "q") else sol[0], dtype=float)

    return solve, fk_err


def peer_pybullet(robot, urdf: Path) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """pybullet ``calculateInverseKinematics`` on the URDF (metres).  Returns (solve, FK check mm)."""
    import pybullet as pb

    cid = pb.connect(pb.DIRECT)
    body = pb.loadURDF(str(urdf), useFixedBase=True, physicsClientId=cid)
    names = [
        pb.getJointInfo(body, j, physicsClientId=cid)[1].decode()
        for j in range(pb.getNumJoints(body, physicsClientId=cid))
    ]
    tip = names.index("tip_joint")  # link index of "tip" = index of its parent joint
    revolute = [names.index(f"joint{i + 1}") for i in range(robot.n)]
    fk_err = 0.0
    for q in _rng("fkcheck").uniform(-math.pi, math.pi, (20, robot.n)):
        for j, v in zip(revolute, q, strict=True):
            pb.resetJointState(body, j, float(v), physicsClientId=cid)
        pos = pb.getLinkState(body, tip, computeForwardKinematics=1, physicsClientId=cid)[4]
        fk_err = max(fk_err, float(np.linalg.norm(np.array(pos) * 1e3 - snakeik.fk(robot, q))))
    for j in revolute:  # every solve starts from the straight snake, as after loading
        pb.resetJointState(body, j, 0.0, physicsClientId=cid)
    # pybullet's default joint damping (0.1) is sized for a Jacobian in m per rad of a robot a metre
    # long: on this 0.13-0.26 m chain in metres it stalls every solve (0 of 200 targets within 1 mm).
    # 1e-6 per joint (0.1 scaled by the mm -> m factor of J^T J, as bench_peers' chain in mm) reaches
    # 98.5 % (4 links) and 100 % (8 links) within 1e-6 mm.
    damping = [1e-6] * robot.n

    def solve(p: np.ndarray) -> np.ndarray:
        q = pb.calculateInverseKinematics(
            body,
            tip,
            list(map(float, p * 1e-3)),
            jointDamping=damping,
            maxNumIterations=100,
            residualThreshold=1e-9,
            physicsClientId=cid,
        )
        return np.asarray(q, dtype=float)

    return solve, fk_err


# ----------------------------------------------------------------------------- one case
class Case:
    """One case on the imported ``snakeik``: ``one(i)`` (single calls) or ``batch(k)`` (batch calls)."""

    def __init__(self, name: str, quick: bool, tmp: Path) -> None:
        self.name = name
        group, _, variant = name.partition("/")
        s = sizes(quick)[group_of(name)]
        self.size = s
        self.is_batch = group.startswith(("batch", "limits"))
        self.extra: dict[str, Any] = {}
        n = 8 if "8" in group else 4
        robot = limited_robot() if group == "limits4" else snakeik.preset(ROBOTS[n])
        self.robot = robot
        if group.startswith("unreach"):
            targets = unreachable_targets(robot, s["targets"])
        elif group == "limits4":
            targets = limited_targets(robot, s["targets"])
        else:
            targets = reachable_targets(robot, s["targets"])
        self.targets = targets
        self.rows = [np.array(p) for p in targets]  # one contiguous (3,) array per call
        self.one: Callable[[int], Any] | None = None
        self.batch: Callable[[int], Any] | None = None
        rows = self.rows
        if group.startswith("peer"):
            make = peer_rtb if variant == "rtb" else peer_pybullet
            solve, fk_err = make(robot, peer_urdf(robot, tmp))
            self.extra["urdf_fk_check_max_mm"] = fk_err
            self.one = lambda i: solve(rows[i])
        elif self.is_batch:
            opts: dict[str, Any] = {}
            if group == "limits4":
                opts["criterion"] = variant
            elif variant == "t2":
                opts["threads"] = 2
            self.batch = lambda k: snakeik.solve(robot, targets[:k], method="exact", **opts)
        elif variant == "solve":
            self.one = lambda i: snakeik.solve(robot, rows[i], method="exact")
        else:
            solver = snakeik.ik.Solver(robot, method="exact")
            self.one = lambda i: solver(rows[i])

    # -- answers (checked once, outside the timed loops)
    def check(self) -> dict:
        if self.batch is not None:
            res = self.batch(len(self.targets))
            q, status = np.asarray(res.q), np.asarray(res.status)
        else:
            assert self.one is not None
            out = [self.one(i) for i in range(len(self.rows))]
            if isinstance(out[0], np.ndarray):  # a peer: joint angles only
                q, status = np.array(out), None
            else:
                q = np.array([np.asarray(r.q) for r in out])
                status = np.array([int(r.status) for r in out])
        err = np.linalg.norm(np.asarray(snakeik.fk(self.robot, q)) - self.targets, axis=-1)
        got: dict[str, Any] = {"targets": len(self.targets)}
        if self.name.startswith("unreach"):
            got["flagged_unreachable"] = int(np.count_nonzero(status == int(snakeik.Status.UNREACHABLE)))
        else:
            got["reached_1e-6mm"] = int(np.count_nonzero(err <= TOL_MM))
            got["reached_1e-3mm"] = int(np.count_nonzero(err <= 1e-3))
        got["max_error_mm"] = float(err.max())
        return got | self.extra

    # -- timings
    def time_it(self) -> dict:
        if self.batch is not None:
            k = len(self.targets)
            self.batch(min(k, 64))  # warm up
            best, share = math.inf, math.nan
            for _ in range(self.size["repeat"]):
                c0, t0 = time.process_time(), time.perf_counter()
                self.batch(k)
                dt, dc = time.perf_counter() - t0, time.process_time() - c0
                if dt < best:
                    best, share = dt, dc / dt
            return {"targets": k, "seconds": best, "targets_per_s": k / best, "cpu_per_wall": share}
        assert self.one is not None
        k, passes = len(self.rows), self.size["passes"]
        for i in range(min(k, 50)):
            self.one(i)  # warm up
        ts = np.empty((passes, k))
        c0, t0 = time.process_time(), time.perf_counter()
        for p in range(passes):
            for i in range(k):
                t0 = time.perf_counter()
                self.one(i)
                ts[p, i] = time.perf_counter() - t0
        share = (time.process_time() - c0) / (time.perf_counter() - t0)
        us = ts * 1e6
        best = us.min(axis=0)
        return {
            "cpu_per_wall": share,
            "calls": int(us.size),
            "median_us": float(np.median(us)),
            "p90_us": float(np.percentile(us, 90)),
            "p99_us": float(np.percentile(us, 99)),
            "mean_us": float(us.mean()),
            "max_us": float(us.max()),
            "best_of_passes_median_us": float(np.median(best)),
            "best_of_passes_p99_us": float(np.percentile(best, 99)),
            "loop_targets_per_s": float(1e6 / us.mean()),
        }

    # -- callgrind regions
    def regions(self, marker: ctypes.CDLL) -> list[str]:
        """Zero, run N1 (B1), dump; zero, run N2 (B2), dump.  The dump labels, in order."""
        n1, n2 = self.size["cg"]
        labels = []
        if self.batch is not None:
            self.batch(min(n1, 16))  # warm up
            for b in (n1, n2):
                label = f"{self.name}|{b}"
                marker.cg_zero()
                self.batch(b)
                marker.cg_dump(label.encode())
                labels.append(label)
            return labels
        assert self.one is not None
        one, k = self.one, len(self.rows)
        for i in range(min(k, 10)):
            one(i)  # warm up
        for n in (n1, n2):
            label = f"{self.name}|{n}"
            marker.cg_zero()
            for i in range(n):
                one(i % k)
            marker.cg_dump(label.encode())
            labels.append(label)
        return labels


def side_supports(side: str, case: str, has_solver: bool) -> bool:
    group, _, variant = case.partition("/")
    if group.startswith("peer"):
        return side == "peers"
    if side == "peers":
        return False
    # the old code has no threads= option and no snakeik.ik.Solver
    return not (side == "old" and (variant == "t2" or (variant == "solver" and not has_solver)))


# ----------------------------------------------------------------------------- workers
def worker_main(args: argparse.Namespace) -> int:
    """Serve ``Case.time_it``/``check``: a case name per line on stdin, a JSON line per case on stdout."""
    src = (
        check_imported_from(_WORKER_SRC) if _WORKER_SRC else str(Path(snakeik.__file__).resolve().parents[1])
    )
    has_solver = hasattr(snakeik, "ik") and hasattr(snakeik.ik, "Solver")
    # the protocol on a copy of stdout; fd 1 goes to stderr (pybullet's C code prints on stdout)
    proto = os.fdopen(os.dup(1), "w")
    sys.stdout.flush()
    os.dup2(2, 1)

    def send(obj: dict) -> None:
        proto.write(json.dumps(obj) + "\n")
        proto.flush()

    send({"snakeik": src, "has_solver": has_solver, "version": getattr(snakeik, "__version__", "?")})
    cache: dict[str, Case] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for line in sys.stdin:
            cmd, _, name = line.strip().partition(" ")
            try:
                if name not in cache:
                    cache[name] = Case(name, args.quick, Path(tmp))
                case = cache[name]
                out = case.check() if cmd == "check" else case.time_it()
            except Exception as exc:
                out = {"error": f"{type(exc).__name__}: {exc}"}
            send(out)
    return 0


class Worker:
    """A subprocess running :func:`worker_main` with ``snakeik`` from ``src``."""

    def __init__(self, side: str, src: Path, quick: bool) -> None:
        self.side = side
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker"] + (["--quick"] if quick else [])
        env = dict(os.environ, **{SRC_ENV: str(src)})
        self.proc = subprocess.Popen(
            cmd, env=env, cwd=str(REPO), stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        self.info = self._read()

    def _read(self) -> dict:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"benchmark worker {self.side} exited ({self.proc.wait()})")
        return json.loads(line)

    def ask(self, cmd: str, case: str) -> dict:
        assert self.proc.stdin is not None
        self.proc.stdin.write(f"{cmd} {case}\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait()


def _better(a: dict | None, b: dict) -> dict:
    if a is None or "error" in a:
        return b
    if "error" in b:
        return a
    key = "seconds" if "seconds" in b else "median_us"
    return a if a[key] <= b[key] else b


def run_timings(
    sides: dict[str, Path], cases: list[str], args: argparse.Namespace
) -> tuple[dict, dict, dict]:
    """Timings and answer checks of every case on every side; the workers' info."""
    workers = {side: Worker(side, src, args.quick) for side, src in sides.items()}
    timing: dict[str, dict[str, dict]] = {s: {} for s in sides}
    checks: dict[str, dict[str, dict]] = {s: {} for s in sides}
    try:
        for side, w in workers.items():
            for case in cases:
                if side_supports(side, case, w.info["has_solver"]):
                    checks[side][case] = w.ask("check", case)
                    print(f"  checked {side:5s} {case}: {checks[side][case]}", flush=True)
        for r in range(args.rounds):
            for case in cases:
                order = list(workers.items())
                for side, w in order if r % 2 == 0 else order[::-1]:
                    if side_supports(side, case, w.info["has_solver"]):
                        timing[side][case] = _better(timing[side].get(case), w.ask("time", case))
                        t = timing[side][case]
                        shown = t.get("error") or (
                            f"{t['targets_per_s']:.0f} targets/s"
                            if "seconds" in t
                            else f"median {t['median_us']:.1f} us, p99 {t['p99_us']:.1f} us"
                        )
                        print(f"  round {r + 1} {side:5s} {case:16s} {shown}", flush=True)
    finally:
        for w in workers.values():
            w.close()
    return timing, checks, {s: w.info for s, w in workers.items()}


# ----------------------------------------------------------------------------- callgrind
MARKER_C = r"""
#include <valgrind/callgrind.h>
void cg_zero(void) { CALLGRIND_ZERO_STATS; }
void cg_dump(const char *label) { CALLGRIND_DUMP_STATS_AT(label); }
"""


def build_marker(folder: Path) -> Path:
    """Compile the callgrind marker helper (``cg_zero``, ``cg_dump``) into ``folder``."""
    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        raise RuntimeError("no C compiler (cc/gcc/clang) to build the callgrind marker")
    (folder / "cgmark.c").write_text(MARKER_C)
    lib = folder / "cgmark.so"
    out = subprocess.run(
        [cc, "-O1", "-shared", "-fPIC", "-o", str(lib), str(folder / "cgmark.c")],
        capture_output=True,
        text=True,
    )
    if out.returncode:
        raise RuntimeError(f"could not build the callgrind marker ({cc}): {out.stderr.strip()[:300]}")
    return lib


def cg_child_main(args: argparse.Namespace) -> int:
    """Run under callgrind: set up each case, then its marked regions (or, with --count, N plain calls)."""
    if _WORKER_SRC:
        check_imported_from(_WORKER_SRC)
    with tempfile.TemporaryDirectory() as tmp:
        if args.count is not None:  # the whole-process way: set-up, warm-up and N calls, no markers
            case = Case(args.cases, args.quick, Path(tmp))
            if case.batch is not None:
                case.batch(min(case.size["cg"][0], 16))
                case.batch(args.count)
            else:
                assert case.one is not None
                for i in range(min(len(case.rows), 10)):
                    case.one(i)
                for i in range(args.count):
                    case.one(i % len(case.rows))
            return 0
        marker = ctypes.CDLL(args.marker)
        labels: list[str] = []
        errors: dict[str, str] = {}
        for name in args.cases.split(","):
            try:
                labels += Case(name, args.quick, Path(tmp)).regions(marker)
            except Exception as exc:
                errors[name] = f"{type(exc).__name__}: {exc}"
        print("\nCGCHILD " + json.dumps({"labels": labels, "errors": errors}), flush=True)
    return 0


def _summaries(folder: Path, stem: str) -> dict[str, dict[int, int]]:
    """Trigger label -> {thread: instructions} (``summary:``) of every callgrind dump ``stem*`` in ``folder``.

    Without ``--separate-threads`` every dump holds all threads (one entry, thread 1); with it, a
    client-request dump holds only the calling thread, and the end-of-program dump one file per thread.
    """
    out: dict[str, dict[int, int]] = {}
    for f in folder.glob(stem + "*"):
        text = f.read_text(errors="replace")
        trig = re.search(r"^desc: Trigger: Client Request: (.*)$", text, re.M)
        summ = re.search(r"^summary: (\d+)", text, re.M) or re.search(r"^totals: (\d+)", text, re.M)
        thread = re.search(r"^thread: (\d+)", text, re.M)
        if summ:
            label = trig.group(1).strip() if trig else "<end>"
            tid = int(thread.group(1)) if thread else 1
            out.setdefault(label, {})[tid] = out.get(label, {}).get(tid, 0) + int(summ.group(1))
    return out


def _valgrind(
    side: str, src: Path, child_args: list[str], folder: Path, stem: str, separate_threads: bool = False
) -> subprocess.Popen:
    """Start ``bench_core.py --cg-child ...`` under callgrind (one OpenBLAS thread: no idle pool counted)."""
    cmd = [
        "valgrind", "--tool=callgrind", f"--callgrind-out-file={folder / stem}",
        f"--separate-threads={'yes' if separate_threads else 'no'}",
        "--dump-instr=no", "--dump-line=no", "--compress-strings=no", "--compress-pos=no",
        sys.executable, str(Path(__file__).resolve()), "--cg-child", *child_args,
    ]  # fmt: skip
    env = dict(os.environ, **{SRC_ENV: str(src), "OPENBLAS_NUM_THREADS": "1"})
    return subprocess.Popen(
        cmd, env=env, cwd=str(REPO), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def run_callgrind(
    sides: dict[str, Path], cases_by_side: dict[str, list[str]], quick: bool, cg_check: bool
) -> dict:
    """Instructions per call (per target for batches) of every case on every side; the sides in parallel.

    Alongside: with ``cg_check``, ``single4/solve`` (new) as two whole processes (the cross-check);
    and ``batch4/t2``/``batch8/t2`` (new) as two whole processes with ``--separate-threads=yes``, whose
    per-thread differences show how the extra targets fall on the threads (``thread_split``).
    """
    if shutil.which("valgrind") is None:
        return {"skipped": "valgrind not found"}
    result: dict[str, Any] = {"per_side": {}, "raw": {}, "errors": {}}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        try:
            lib = build_marker(tmp)
        except RuntimeError as exc:
            return {"skipped": str(exc)}
        procs = {}
        for side, cases in cases_by_side.items():
            if cases:
                args = ["--cases", ",".join(cases), "--marker", str(lib)] + (["--quick"] if quick else [])
                procs[side] = _valgrind(side, sides[side], args, tmp, f"cg.{side}")
        checks: dict[str, tuple[list[subprocess.Popen], bool]] = {}
        new_cases = cases_by_side.get("new", [])
        if cg_check and "single4/solve" in new_cases:
            checks["single4/solve"] = (_process_runs(sides["new"], "single4/solve", quick, False, tmp), False)
        for case in ("batch4/t2", "batch8/t2"):
            if case in new_cases:
                checks[case] = (_process_runs(sides["new"], case, quick, True, tmp), True)
        t0 = time.perf_counter()
        for side, p in procs.items():
            stdout, stderr = p.communicate()
            found = re.search(r"CGCHILD (\{.*\})", stdout)  # pybullet prints on stdout without a newline
            if p.returncode or found is None:
                result["errors"][side] = (
                    f"valgrind exited {p.returncode}, no result line: {stderr.strip()[-500:]}"
                )
                continue
            info = json.loads(found.group(1))
            result["errors"].update({f"{side}/{k}": v for k, v in info["errors"].items()})
            counts = _summaries(tmp, f"cg.{side}")
            per: dict[str, dict] = {}
            for case in cases_by_side[side]:
                n1, n2 = sizes(quick)[group_of(case)]["cg"]
                ta, tb = counts.get(f"{case}|{n1}"), counts.get(f"{case}|{n2}")
                if ta is None or tb is None:
                    continue
                a, b = sum(ta.values()), sum(tb.values())
                unit = "target" if case.startswith(("batch", "limits")) else "call"
                per[case] = {
                    "instructions_per_" + unit: (b - a) / (n2 - n1),
                    "n1": n1,
                    "n2": n2,
                    "I_n1": a,
                    "I_n2": b,
                }
            result["per_side"][side] = per
        split: dict[str, dict] = {}
        for case, (runs, separate) in checks.items():
            got = _process_totals(runs, case, quick, separate, tmp)
            if not separate:
                result["process_check"] = got
            elif "error" in got:
                split[case] = got
            else:
                extra = got["per_thread_extra"]
                total = sum(extra.values())
                busy = {t: v for t, v in extra.items() if v > 0.01 * total}
                split[case] = {
                    "batch_sizes": [got["n1"], got["n2"]],
                    "per_thread_extra_instructions": extra,
                    "threads_doing_the_extra_targets": len(busy),
                    "shares": ", ".join(f"{v / total:.0%}" for v in sorted(busy.values(), reverse=True)),
                }
        if split:
            result["thread_split"] = split
        result["wall_s"] = time.perf_counter() - t0
    return result


def _process_sizes(case: str, quick: bool, separate_threads: bool) -> tuple[int, int]:
    """N1, N2 of a whole-process run: the thread split needs batches the core splits (``split`` sizes)."""
    s = sizes(quick)[group_of(case)]
    return s["split"] if separate_threads else s["cg"]


def _process_runs(
    src: Path, case: str, quick: bool, separate_threads: bool, tmp: Path
) -> list[subprocess.Popen]:
    """Start two whole-process callgrind runs of ``case`` with N1 and N2 calls (or batch sizes)."""
    n1, n2 = _process_sizes(case, quick, separate_threads)
    tag = case.replace("/", "_")
    return [
        _valgrind(
            "check",
            src,
            ["--cases", case, "--count", str(n)] + (["--quick"] if quick else []),
            tmp,
            f"proc.{tag}.{n}",
            separate_threads=separate_threads,
        )
        for n in (n1, n2)
    ]


def _process_totals(
    procs: list[subprocess.Popen], case: str, quick: bool, separate_threads: bool, tmp: Path
) -> dict:
    """Per-thread totals of the two runs of :func:`_process_runs`, and their difference per call."""
    n1, n2 = _process_sizes(case, quick, separate_threads)
    tag = case.replace("/", "_")
    ends = []
    for n, p in zip((n1, n2), procs, strict=True):
        _, err = p.communicate()
        if p.returncode:
            return {"error": f"valgrind exited {p.returncode}: {err.strip()[-300:]}"}
        end = _summaries(tmp, f"proc.{tag}.{n}").get("<end>")
        if end is None:
            return {"error": "no callgrind totals"}
        ends.append(end)
    a, b = sum(ends[0].values()), sum(ends[1].values())
    extra = {t: ends[1].get(t, 0) - ends[0].get(t, 0) for t in ends[1]}
    return {
        "case": case,
        "n1": n1,
        "n2": n2,
        "I_n1": a,
        "I_n2": b,
        "per_call": (b - a) / (n2 - n1),
        "per_thread_extra": extra,
    }


# ----------------------------------------------------------------------------- report
GOALS = [
    # (key, text): evaluated by goal_results
    ("single4_solve_instr", "one 4-link target through snakeik.solve: <= 35,000 instructions"),
    ("single4_solve_median", "one 4-link target through snakeik.solve: median <= 4 us"),
    ("single4_solve_p99", "one 4-link target through snakeik.solve: p99 <= 3x median"),
    ("single4_solver_instr", "one 4-link target through Solver: <= 20,000 instructions"),
    ("single4_solver_median", "one 4-link target through Solver: median <= 2 us"),
    ("single8_instr", "one 8-link target (snakeik.solve): <= 250,000 instructions"),
    ("single8_vs_peers", "one 8-link target (snakeik.solve) faster (median) than pybullet and rtb ik_LM"),
    (
        "unreach_instr",
        "an unreachable target costs no more instructions than a reachable one (4 and 8 links, solve)",
    ),
    ("batch4_instr", "4-link batch: <= 8,000 instructions per target"),
    ("batch4_rate", "4-link batch: >= 1.5 million targets/s on one thread"),
    ("batch4_threads", "4-link batch: 2 threads >= 1.8x one thread"),
    ("batch8_rate", "8-link batch: >= 100,000 targets/s per thread (1 and 2 threads)"),
    ("limits_rate", "limits +-1 rad, 'closest' and 'limits': >= 100,000 targets/s"),
]


def goal_results(rep: dict) -> list[dict]:
    """Each goal of issue #22 with the figure it is judged on and met True/False (None: not measured)."""
    t, c = rep["timing"].get("new", {}), rep["callgrind"].get("per_side", {}).get("new", {})

    def get(d: dict, case: str, key: str):
        v = d.get(case, {}).get(key)
        return None if v is None else float(v)

    out = []

    def add(key, text, value, met):
        out.append({"goal": key, "text": text, "measured": value, "met": met})

    texts = dict(GOALS)
    i = get(c, "single4/solve", "instructions_per_call")
    add("single4_solve_instr", texts["single4_solve_instr"], i, None if i is None else i <= 35_000)
    m = get(t, "single4/solve", "median_us")
    add("single4_solve_median", texts["single4_solve_median"], m, None if m is None else m <= 4)
    p = get(t, "single4/solve", "p99_us")
    add(
        "single4_solve_p99",
        texts["single4_solve_p99"],
        None if p is None or m is None else p / m,
        None if p is None or m is None else p <= 3 * m,
    )
    i = get(c, "single4/solver", "instructions_per_call")
    add("single4_solver_instr", texts["single4_solver_instr"], i, None if i is None else i <= 20_000)
    m = get(t, "single4/solver", "median_us")
    add("single4_solver_median", texts["single4_solver_median"], m, None if m is None else m <= 2)
    i = get(c, "single8/solve", "instructions_per_call")
    add("single8_instr", texts["single8_instr"], i, None if i is None else i <= 250_000)
    m8 = get(t, "single8/solve", "median_us")
    peers = [get(rep["timing"].get("peers", {}), f"peer8/{k}", "median_us") for k in ("rtb", "pybullet")]
    peers_ok = [v for v in peers if v is not None]
    add(
        "single8_vs_peers",
        texts["single8_vs_peers"],
        None if m8 is None or not peers_ok else m8 / min(peers_ok),
        None if m8 is None or len(peers_ok) < 2 else m8 < min(peers_ok),
    )
    ratios = []
    for n in (4, 8):
        a, b = (
            get(c, f"unreach{n}/solve", "instructions_per_call"),
            get(c, f"single{n}/solve", "instructions_per_call"),
        )
        if a is not None and b is not None:
            ratios.append(a / b)
    add(
        "unreach_instr",
        texts["unreach_instr"],
        max(ratios) if ratios else None,
        None if len(ratios) < 2 else max(ratios) <= 1.0,
    )
    i = get(c, "batch4/t1", "instructions_per_target")
    add("batch4_instr", texts["batch4_instr"], i, None if i is None else i <= 8_000)
    r1, r2 = get(t, "batch4/t1", "targets_per_s"), get(t, "batch4/t2", "targets_per_s")
    add("batch4_rate", texts["batch4_rate"], r1, None if r1 is None else r1 >= 1.5e6)
    share2 = get(t, "batch4/t2", "cpu_per_wall")
    judged = r1 is not None and r2 is not None and share2 is not None and share2 >= 1.8
    add(
        "batch4_threads",
        texts["batch4_threads"]
        + ("" if judged or share2 is None else f" (not judged: the 2-thread call got {share2:.2f} CPUs)"),
        None if r1 is None or r2 is None else r2 / r1,
        None if not judged or r1 is None or r2 is None else r2 >= 1.8 * r1,
    )
    e1, e2 = get(t, "batch8/t1", "targets_per_s"), get(t, "batch8/t2", "targets_per_s")
    share8 = get(t, "batch8/t2", "cpu_per_wall")
    use2 = e2 is not None and share8 is not None and share8 >= 1.8  # else the per-thread rate means nothing
    per = [v for v in (e1, e2 / 2 if use2 and e2 is not None else None) if v is not None]
    note = "" if use2 or share8 is None else f" (2 threads not judged: that call got {share8:.2f} CPUs)"
    add(
        "batch8_rate",
        texts["batch8_rate"] + note,
        min(per) if per else None,
        None if not per else min(per) >= 1e5,
    )
    lr = [get(t, f"limits4/{k}", "targets_per_s") for k in ("closest", "limits")]
    lr_ok = [v for v in lr if v is not None]
    add(
        "limits_rate",
        texts["limits_rate"],
        min(lr_ok) if lr_ok else None,
        None if len(lr_ok) < 2 else min(lr_ok) >= 1e5,
    )
    return out


def _fmt(v, kind: str = "") -> str:
    if v is None:
        return "-"
    if kind == "us":
        return f"{v:.2f}" if v < 10 else f"{v:.1f}"
    if kind == "int":
        return f"{v:,.0f}"
    if kind == "x":
        return f"{v:.2f}x"
    return f"{v:.3g}"


def table_rows(rep: dict) -> list[list[str]]:
    """One row per (case, side): timing, instructions, answers."""
    rows = []
    cg = rep["callgrind"].get("per_side", {})
    for case, what in CASES.items():
        for side in ("new", "old", "peers"):
            t = rep["timing"].get(side, {}).get(case)
            if t is None:
                continue
            ck = rep["checks"].get(side, {}).get(case, {})
            c = cg.get(side, {}).get(case, {})
            instr = c.get("instructions_per_call", c.get("instructions_per_target"))
            sp = rep["callgrind"].get("thread_split", {}).get(case, {}) if side == "new" else {}
            split = f" (split {sp['shares']})" if "shares" in sp else ""
            label = PEER_LABELS.get(case.split("/")[1], side) if side == "peers" else side
            if "error" in t:
                rows.append([case, label, "error: " + t["error"], "", "", "", ""])
                continue
            if "seconds" in t:
                speed = f"{t['targets_per_s']:,.0f} targets/s"
                if "cpu_per_wall" in t:
                    speed += f", CPU {t['cpu_per_wall']:.2f}x wall"
                if case.endswith("/t2"):
                    speed += f" ({t['targets_per_s'] / 2:,.0f}/thread)"
                lat = "-"
            else:
                speed = f"{t['loop_targets_per_s']:,.0f} calls/s"
                lat = f"{_fmt(t['median_us'], 'us')} / {_fmt(t['p99_us'], 'us')}"
            if "flagged_unreachable" in ck:
                ans = f"{ck['flagged_unreachable']}/{ck['targets']} UNREACHABLE"
            elif "reached_1e-6mm" in ck:
                ans = f"{ck['reached_1e-6mm']}/{ck['targets']} <= 1e-6 mm ({ck['reached_1e-3mm']} <= 1e-3 mm)"
            else:
                ans = ck.get("error", "-")
            rows.append([case, label, lat, speed, _fmt(instr, "int") + split, ans, what])
    return rows


def ratio_rows(rep: dict) -> list[list[str]]:
    """new / old and new / peer ratios of median time, rate and instructions."""
    t, cg = rep["timing"], rep["callgrind"].get("per_side", {})
    rows = []
    for case in CASES:
        new_t, old_t = t.get("new", {}).get(case), t.get("old", {}).get(case)
        if case.endswith("/solver"):  # the old code has no Solver: compare with its snakeik.solve
            old_t = old_t or t.get("old", {}).get(case.replace("solver", "solve"))
        if case.endswith("/t2"):
            old_t = t.get("old", {}).get(case.replace("t2", "t1"))
        if not new_t or not old_t or "error" in new_t or "error" in old_t:
            continue
        speed = (
            new_t["targets_per_s"] / old_t["targets_per_s"]
            if "seconds" in new_t
            else old_t["median_us"] / new_t["median_us"]
        )
        cn = cg.get("new", {}).get(case, {})
        ocase = (
            case.replace("solver", "solve")
            if case.endswith("solver") and case not in cg.get("old", {})
            else case
        )
        ocase = ocase.replace("t2", "t1")
        co = cg.get("old", {}).get(ocase, {})
        ki = "instructions_per_target" if "seconds" in new_t else "instructions_per_call"
        instr = co[ki] / cn[ki] if ki in cn and ki in co else None
        rows.append([case, ocase if ocase != case else "", f"{speed:.1f}x", _fmt(instr, "x")])
    return rows


def peer_rows(rep: dict) -> list[list[str]]:
    t = rep["timing"]
    rows = []
    for n in (4, 8):
        ours = t.get("new", {}).get(f"single{n}/solve")
        ours_s = t.get("new", {}).get(f"single{n}/solver")
        batch = t.get("new", {}).get(f"batch{n}/t1")
        for k, label in PEER_LABELS.items():
            p = t.get("peers", {}).get(f"peer{n}/{k}")
            if not p or "error" in p or not ours or "error" in ours:
                continue
            rows.append(
                [
                    f"{n}-link",
                    label,
                    f"{p['median_us'] / ours['median_us']:.2f}x",
                    f"{p['median_us'] / ours_s['median_us']:.2f}x"
                    if ours_s and "error" not in ours_s
                    else "-",
                    f"{batch['targets_per_s'] / p['loop_targets_per_s']:.1f}x"
                    if batch and "error" not in batch
                    else "-",
                ]
            )
    return rows


def markdown(rep: dict, command: str) -> str:
    m = rep["machine"]
    md = [
        f"# Compiled core benchmark ({'quick' if rep['quick'] else 'full'}), issue #22",
        "",
        f"Command: `{command}`  ",
        f"Machine: {m['platform']}, {m['processor']}, {m['cpus']} CPUs, Python {m['python']}, "
        f"numpy {m['numpy']}; load average (1/5/15 min) at start {m['load_average_at_start']}, "
        f"at the end {rep['load_average_at_end']}. "
        "Shared machine (2 cores, other jobs running): absolute times are noisy, ratios inside this run "
        "and instruction counts are the figures to compare.  ",
        f"new = `{rep['sides'].get('new', {}).get('snakeik', '?')}` at {rep['new_commit']}; "
        f"old = `{rep['sides'].get('old', {}).get('snakeik', '?')}` (commit {OLD_COMMIT}, pure Python/numpy)"
        + (f" -- skipped: {rep['skipped']['old']}" if "old" in rep["skipped"] else "")
        + ".",
        "",
        "Time: median / p99 of every single call in a Python loop (us), or the best of the batch calls; "
        "'CPU x wall' is the process's CPU time over the wall time of that batch call (1 = one core all the "
        "time, 2 = two; below that the process waited for a core the other jobs held). "
        "Instructions: callgrind, per call or per target (batches), (I(N2) - I(N1)) / (N2 - N1).",
        "",
        "| case | side | median / p99 (us) | rate | instructions | answers | what |",
        "|---|---|---:|---:|---:|---|---|",
    ]
    md += ["| " + " | ".join(r) + " |" for r in table_rows(rep)]
    rr = ratio_rows(rep)
    if rr:
        md += [
            "",
            "Against the old numpy solver (same run; speed = old time / new time, or new rate / old rate; "
            "instructions = old / new; `Solver` and `threads=2` rows are compared with the old "
            "`snakeik.solve` on one thread):",
            "",
            "| case | old case | speed-up | fewer instructions |",
            "|---|---|---:|---:|",
        ]
        md += ["| " + " | ".join(r) + " |" for r in rr]
    pr = peer_rows(rep)
    if pr:
        md += [
            "",
            "Against the peers on the same targets (peer median / snakeik median; the snakeik batch on one "
            "thread "
            "against the peer looped):",
            "",
            "| robot | peer | vs snakeik.solve | vs Solver | batch vs peer loop |",
            "|---|---|---:|---:|---:|",
        ]
        md += ["| " + " | ".join(r) + " |" for r in pr]
    md += [
        "",
        "Goals of issue #22 (measured on this run; timings on the shared 2-core machine):",
        "",
        "| goal | measured | met |",
        "|---|---:|---|",
    ]
    for g in rep["goals"]:
        v = g["measured"]
        met = {True: "yes", False: "**no**", None: "not measured"}[g["met"]]
        md.append(f"| {g['text']} | {_fmt(v)} | {met} |")
    cg = rep["callgrind"]
    md += [""]
    if "skipped" in cg:
        md.append(f"Callgrind skipped: {cg['skipped']}.")
    else:
        md.append(f"Callgrind: all sides in {cg.get('wall_s', 0):.0f} s wall.")
        for k, v in cg.get("errors", {}).items():
            md.append(f"- callgrind error {k}: {v}")
        md += [f"- {v}" for v in cg.get("notes", [])]
        for case, sp in cg.get("thread_split", {}).items():
            if "shares" in sp:
                md.append(
                    f"- Thread split, `{case}` (new), whole processes with `--separate-threads=yes`, "
                    "batches of "
                    f"{sp['batch_sizes'][0]} and {sp['batch_sizes'][1]} targets: the extra targets' "
                    f"instructions fall {sp['shares']} on {sp['threads_doing_the_extra_targets']} thread(s) "
                    "(the core gives a thread at least 2048 targets: a smaller batch stays on one)."
                )
        chk = cg.get("process_check")
        if chk and "error" not in chk:
            marked = cg["per_side"].get("new", {}).get(chk["case"], {}).get("instructions_per_call")
            md.append(
                f"- Cross-check, `{chk['case']}` (new) as whole `valgrind` processes with "
                f"N = {chk['n1']} and "
                f"{chk['n2']} calls: {chk['per_call']:,.0f} instructions per call"
                + (f" (marked regions: {marked:,.0f})." if marked else ".")
            )
        elif chk:
            md.append(f"- Cross-check failed: {chk['error']}")
    for side, why in rep["skipped"].items():
        md.append(f"- skipped {side}: {why}")
    for cases in rep["checks"].values():
        for case, ck in cases.items():
            if "urdf_fk_check_max_mm" in ck:
                md.append(
                    f"- {case}: the peer's model of the URDF matches snakeik.fk within "
                    f"{ck['urdf_fk_check_max_mm']:.1e} mm (20 random configurations)."
                )
    md.append("")
    return "\n".join(md)


def print_summary(rep: dict) -> None:
    print()
    w = [16, 36, 18, 30, 14]
    print(
        f"{'case':<{w[0]}} {'side':<{w[1]}} {'median/p99 us':>{w[2]}} {'rate':>{w[3]}} "
        f"{'instr':>{w[4]}}  answers"
    )
    for r in table_rows(rep):
        print(f"{r[0]:<{w[0]}} {r[1]:<{w[1]}} {r[2]:>{w[2]}} {r[3]:>{w[3]}} {r[4]:>{w[4]}}  {r[5]}")
    for r in ratio_rows(rep):
        print(f"vs old  {r[0]:<16} speed-up {r[2]:>8}  fewer instructions {r[3]:>8}")
    for r in peer_rows(rep):
        print(
            f"vs peer {r[0]} {r[1]:<36} peer/solve {r[2]:>7}  peer/Solver {r[3]:>7}  "
            f"batch/peer-loop {r[4]:>7}"
        )
    for g in rep["goals"]:
        print(
            f"goal {'met' if g['met'] else ('NOT met' if g['met'] is False else 'not measured')}: "
            f"{g['text']} (measured {_fmt(g['measured'])})"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer calls and smaller batches (a few minutes)")
    ap.add_argument(
        "--old-src",
        type=Path,
        help=f"src of the old snakeik (commit {OLD_COMMIT}; default ../snakeik-old/src, $SNAKEIK_OLD_SRC)",
    )
    ap.add_argument("--rounds", type=int, help="alternating timing rounds (default 1 with --quick, else 2)")
    ap.add_argument("--cases", help="comma-separated subset of the cases (default all): " + ", ".join(CASES))
    ap.add_argument("--no-peers", action="store_true", help="skip rtb and pybullet")
    ap.add_argument("--no-callgrind", action="store_true", help="timings only")
    ap.add_argument(
        "--peer-callgrind",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="count the peers' instructions too (default: off with --quick; rtb imports slowly in valgrind)",
    )
    ap.add_argument(
        "--cg-check",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="cross-check one case with whole valgrind processes (default: on, off with --quick)",
    )
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--cg-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--marker", help=argparse.SUPPRESS)
    ap.add_argument("--count", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return worker_main(args)
    if args.cg_child:
        return cg_child_main(args)
    args.rounds = args.rounds or (1 if args.quick else 2)
    cases = list(CASES) if not args.cases else [c.strip() for c in args.cases.split(",")]
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        ap.error(f"--cases: unknown {', '.join(unknown)}")
    rep: dict[str, Any] = {
        "machine": machine(),
        "quick": args.quick,
        "new_commit": git_head(REPO),
        "skipped": {},
        "cases": CASES,
    }
    sides: dict[str, Path] = {"new": NEW_SRC}
    old, why = old_src_or_reason(args.old_src)
    if old is None:
        rep["skipped"]["old"] = why
        print("skipped old:", why)
    else:
        sides["old"] = old
    if args.no_peers:
        rep["skipped"]["peers"] = "--no-peers"
    else:
        missing = [m for m in ("roboticstoolbox", "pybullet") if _missing(m)]
        if missing:
            rep["skipped"]["peers"] = (
                f"not installed: {', '.join(missing)} (pip install roboticstoolbox-python pybullet)"
            )
        if len(missing) < 2:
            sides["peers"] = NEW_SRC
        if missing:
            cases = [
                c
                for c in cases
                if not any(
                    c == f"peer{n}/{k}"
                    for n in (4, 8)
                    for k in ("rtb", "pybullet")
                    if (k == "rtb" and "roboticstoolbox" in missing)
                    or (k == "pybullet" and "pybullet" in missing)
                )
            ]
    if args.no_peers:
        cases = [c for c in cases if not c.startswith("peer")]
    print(
        f"bench_core ({'quick' if args.quick else 'full'}): "
        f"sides {', '.join(f'{k}={v}' for k, v in sides.items())}; machine {rep['machine']}",
        flush=True,
    )
    t0 = time.perf_counter()
    rep["timing"], rep["checks"], rep["sides"] = run_timings(sides, cases, args)
    rep["timing_wall_s"] = time.perf_counter() - t0
    if args.no_callgrind:
        rep["callgrind"] = {"skipped": "--no-callgrind"}
    else:
        peer_cg = args.peer_callgrind if args.peer_callgrind is not None else not args.quick
        by_side = {
            s: [
                c
                for c in cases
                if side_supports(s, c, rep["sides"][s]["has_solver"]) and (s != "peers" or peer_cg)
            ]
            for s in sides
        }
        print(
            f"callgrind: {', '.join(f'{s}: {len(c)} cases' for s, c in by_side.items())} "
            "(sides in parallel) ...",
            flush=True,
        )
        cg_check = args.cg_check if args.cg_check is not None else not args.quick
        rep["callgrind"] = run_callgrind(sides, by_side, args.quick, cg_check)
        if not peer_cg and "peers" in sides:
            rep["callgrind"]["notes"] = ["peers not counted (--quick; --peer-callgrind counts them)"]
    rep["load_average_at_end"] = load_average()
    rep["goals"] = goal_results(rep)
    command = (
        "python benchmarks/bench_core.py"
        + (" --quick" if args.quick else "")
        + (f" --old-src {args.old_src}" if args.old_src else "")
    )
    if args.cases:
        command += f" --cases {args.cases}"
    print_summary(rep)
    OUT.mkdir(parents=True, exist_ok=True)
    stem = "core_quick" if args.quick else "core"
    if args.cases:  # a subset does not overwrite the full run's results
        stem += "_" + args.cases.replace("/", "-").replace(",", "_")
    (OUT / f"{stem}.json").write_text(json.dumps(rep, indent=2) + "\n")
    (OUT / f"{stem}.md").write_text(markdown(rep, command))
    print(f"wrote {OUT / (stem + '.json')} and {OUT / (stem + '.md')}")
    return 0


def _missing(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is None


if __name__ == "__main__":
    sys.exit(main())
