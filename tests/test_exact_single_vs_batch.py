"""One target (solve_exact_single) against its row of a batch (solve_exact) on >= 100,000 targets.

Mixes reachable workspace targets, near-singular configurations (u ~ 0, theta4 ~ 0 folds, the
straight snake), targets on the base axis and unreachable ones, on several robots including one
with binding joint limits.  One target is a batch of one.  Criterion "closest" on full-turn
ranges runs in the compiled core, which solves each target alone: there the single call and the
batch row are the same arithmetic, and this checks that a row does not depend on the batch
around it.  With binding limits the numpy search answers, on arrays of other lengths, which numpy
may give to other SIMD kernels (chosen by CPU at run time): not the same arithmetic everywhere.
Nothing here is compared bit for bit: same status, reached targets within the tolerance and the
limits, and the same configuration to the tolerances of tests/agreement.py, scaled per row by
the answer's measured response to a one-ulp move of its target; a tie of the criterion (two
members equally near the reference) may be broken either way and is counted.

``python tests/test_exact_single_vs_batch.py`` prints, per robot and reference, how many rows are
identical, the ties, and the one-ulp responses (the numbers in docs/reliability.md).
"""

import math
import sys

import numpy as np
from agreement import TIP_MM, angle_gap, assert_same_configuration, one_ulp_down, one_ulp_up

import snakeik
from snakeik.ik.exact.solver import solve_exact, solve_exact_single
from snakeik.ik.redundancy import joint_distance
from snakeik.model.tolerances import EXACT_TOL_MM


def _targets(robot: snakeik.Robot, n: int, rng: np.random.Generator) -> np.ndarray:
    k = robot.n
    q = rng.uniform(-math.pi, math.pi, (n, k))
    parts = [q]
    special = rng.choice([0.0, math.pi / 2, -math.pi / 2, math.pi], (n // 10, k))
    parts.append(special + rng.normal(0, 1e-9, special.shape))  # near singular
    if k == 4:
        fold = rng.uniform(-math.pi, math.pi, (n // 10, 4))
        fold[:, 3] = rng.normal(0, 1e-7, n // 10)  # theta4 ~ 0: a fold of the family
        parts.append(fold)
        a3, a4 = robot.a[2], robot.a[3]
        if a4 >= a3:  # u = a3 + a4 cos(theta4) ~ 0: theta3 free
            uz = rng.uniform(-math.pi, math.pi, (n // 20, 4))
            uz[:, 3] = math.acos(-a3 / a4) + rng.normal(0, 1e-9, n // 20)
            parts.append(uz)
    pts = snakeik.fk(robot, np.concatenate(parts))
    axis = np.zeros((50, 3))
    axis[:, 2] = rng.uniform(-robot.reach, robot.reach, 50)  # on the base axis
    far = rng.normal(size=(20, 3))
    far *= (robot.reach * rng.uniform(1.01, 2.0, (20, 1))) / np.linalg.norm(far, axis=1, keepdims=True)
    return np.concatenate([pts, axis, far])


def _compare(robot: snakeik.Robot, targets: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """Assert that every single call equals its batch row; return what was measured."""
    batch = solve_exact(robot, targets, reference=ref)
    n = robot.n
    q = np.empty((len(targets), n))
    status = np.empty(len(targets), dtype=np.int8)
    err = np.empty(len(targets))
    for i, t in enumerate(targets):
        one = solve_exact_single(robot, t, reference=ref)
        q[i], status[i], err[i] = one.q, one.status, one.error_mm
    # A status could differ only where error_mm lies within rounding of tol_mm: none does here.
    np.testing.assert_array_equal(status, batch.status)
    ok = batch.success
    assert np.all(err[ok] <= EXACT_TOL_MM)
    # Each reached row's response to its last bits: the answers for its target moved by one ulp
    # up and down (as a batch: the response is the answer's, whichever path computes it).
    probes = tuple(
        solve_exact(robot, move(targets[ok]), reference=ref).q for move in (one_ulp_up, one_ulp_down)
    )
    ties = assert_same_configuration(
        robot, q[ok], batch.q[ok], targets[ok], reference=ref, tol_mm=EXACT_TOL_MM, probes=probes
    )
    # unreachable targets: the same nearest point's distance (values <= a few reaches)
    np.testing.assert_allclose(err[~ok], batch.error_mm[~ok], rtol=0, atol=TIP_MM)
    response = np.maximum(angle_gap(q[ok], probes[0]), angle_gap(q[ok], probes[1]))
    cost = joint_distance(q[ok], ref)
    cost_response = np.maximum(*(np.abs(cost - joint_distance(p, ref)) for p in probes))
    return {
        "targets": len(targets),
        "reached": int(ok.sum()),
        "identical": int(np.all(q == batch.q, axis=1).sum()),
        "ties": ties,
        "max |dq| single - batch": float(angle_gap(q[ok], batch.q[ok]).max(initial=0.0)),
        "1-ulp response > 1e-7 rad": int((response > 1e-7).sum()),
        "1-ulp response > 1e-3 rad (jumps)": int((response > 1e-3).sum()),
        "max 1-ulp response, jumps aside": float(response[response <= 1e-3].max(initial=0.0)),
        "max 1-ulp distance change": float(cost_response.max(initial=0.0)),
    }


_OFFSET = snakeik.Robot(
    a=snakeik.preset("paper-4link").a,
    alpha=[-math.pi / 2, math.pi / 2, -math.pi / 2, 0.0],
    theta_offset=[0.3, -0.2, 0.1, 0.5],
    name="4link-mirrored-offsets",
)
_LIMITED = snakeik.Robot(
    a=snakeik.preset("paper-4link").a,
    alpha=snakeik.preset("paper-4link").alpha,
    limits=np.tile([-1.5, 1.5], (4, 1)),
    name="4link+-1.5",
)


def _cases() -> list[tuple[snakeik.Robot, np.ndarray, np.ndarray]]:
    """(robot, targets, reference) of the 100,000-target test: on full-turn ranges (the core)."""
    rng = np.random.default_rng(2024)
    out = []
    for robot, n in [
        (snakeik.preset("paper-4link"), 40_000),
        (snakeik.preset("table1-2module"), 25_000),
        (_OFFSET, 20_000),
        (snakeik.preset("paper-2link"), 10_000),
    ]:
        targets = _targets(robot, n, rng)
        for ref in (np.zeros(robot.n), rng.uniform(-1, 1, robot.n)):
            half = targets[: len(targets) // 2] if ref.any() else targets[len(targets) // 2 :]
            out.append((robot, half, ref))
    return out


def _limited_targets() -> np.ndarray:
    """Targets of the binding-limits test: 150 inside the limits' workspace, and 50 of them turned
    about the base axis onto the mirror plane y = 0, where reference 0 has ties."""
    rng = np.random.default_rng(7)
    p = np.asarray(snakeik.fk(_LIMITED, rng.uniform(-1.5, 1.5, (150, 4))))
    on_plane = np.stack([np.hypot(p[:50, 0], p[:50, 1]), np.zeros(50), p[:50, 2]], axis=1)
    return np.concatenate([p, on_plane])


def test_single_equals_batch_on_100k_targets():
    assert sum(_compare(robot, t, ref)["targets"] for robot, t, ref in _cases()) >= 100_000


def test_single_equals_batch_with_binding_limits():
    _compare(_LIMITED, _limited_targets(), np.zeros(4))


if __name__ == "__main__":
    rows = [(r.name, "0" if not ref.any() else "random", _compare(r, t, ref)) for r, t, ref in _cases()]
    rows.append((_LIMITED.name, "0", _compare(_LIMITED, _limited_targets(), np.zeros(4))))
    for name, ref_kind, stats in rows:
        print(
            f"{name}, reference {ref_kind}:",
            ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in stats.items()),
        )
    sys.exit(0)
