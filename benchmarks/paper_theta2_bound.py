"""Upper bound on the reach of any method that keeps the paper's theta1/theta2 construction.

Eqs. 4, 8-9, 11 and 13 fix theta2 (Tables 2-3 pin that part down).  The tip's horizontal
distance and height do not depend on theta1, so the best any second half (theta3, theta4)
can do with that theta2 is the smallest (rho, z) error over a dense (theta3, theta4) grid,
with theta1 re-aimed.  Run:  python benchmarks/paper_theta2_bound.py [--targets 1000] [--grid 720]
(a 720^2 grid resolves ~0.3 mm; 1,000 targets take about a minute on 2 cores).
"""

import argparse
import sys
from pathlib import Path

import numpy as np

import snakeik
from snakeik.paper.workspace import paper_workspace, reach, subsample_indices

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import independent_vpik as vpik


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--grid", type=int, default=720)
    args = ap.parse_args(argv)
    robot = snakeik.preset("paper-4link")
    _, T = paper_workspace(robot)
    tp = T[subsample_indices(len(T), args.targets)]
    qb = vpik.solve(tp)
    n = args.grid
    g = np.linspace(-np.pi, np.pi, n, endpoint=False)
    c3, s3 = np.cos(g)[:, None], np.sin(g)[:, None]
    c4, s4 = np.cos(g)[None, :], np.sin(g)[None, :]
    rho = 11 + 53.12 * c4
    P = np.stack([(rho * c3).ravel(), (rho * s3).ravel(), np.broadcast_to(-53.12 * s4, (n, n)).ravel()], -1)
    R2, o2 = vpik.fk_all(np.column_stack([np.zeros(len(tp)), qb[:, 1]]))[2]
    rt, zt = np.hypot(tp[:, 0], tp[:, 1]), tp[:, 2]
    best = np.empty(len(tp))
    for i in range(len(tp)):
        w = o2[i] + P @ R2[i].T
        best[i] = np.sqrt((np.hypot(w[:, 0], w[:, 1]) - rt[i]) ** 2 + (w[:, 2] - zt[i]) ** 2).min()
    paper = snakeik.solve(robot, tp, method="paper").error_mm
    print(f"{len(tp)} targets (seeded subsample of the 4-link Table 4 workspace), grid {n}^2")
    for label, err in (("paper method as published ", paper), ("bound with the paper's th2", best)):
        r1, r3 = reach(err, (1.0, 3.0))
        print(f"{label}: 1 mm {r1.percent:.2f}%   3 mm {r3.percent:.2f}%")
    el = np.degrees(np.arcsin(np.abs(zt) / np.linalg.norm(tp, axis=1)))
    for lo, hi in [(0, 10), (10, 20), (20, 30), (30, 40), (40, 50), (50, 91)]:
        m = (el >= lo) & (el < hi)
        if m.any():
            print(
                f"  elevation {lo:>2}-{hi:<2} deg: n={m.sum():>4}  "
                f"bound 1 mm {reach(best[m], (1.0,))[0].percent:5.1f}%"
                f"  paper 1 mm {reach(paper[m], (1.0,))[0].percent:5.1f}%"
            )


if __name__ == "__main__":
    main()
