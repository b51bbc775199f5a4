"""Continuity-safe tracking (issue #16 item 3): "closest" returns the nearest member of the self-motion
family (at folds and next to u = 0), and snakeik.solve_path picks one continuous solution along a path.

The nearest member is checked against a brute-force scan of the family (``_brute_nearest``, the
sampled ``self_motion`` of ``snakeik.ik.exact.family``, not the "closest" search) and against a
member known by construction (the configuration the target was made from).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.ik.exact import self_motion
from snakeik.ik.exact.native import NEAREST_RADIUS
from snakeik.model.angles import wrap_angle

P4 = snakeik.preset("paper-4link")
P2 = snakeik.preset("paper-2link")

#: The issue's reproducers: (reference, target, what the issue saw).
CASES = {
    "fold-theta4-0": ([-1.037286, 0.477862, 0.985973, -0.020836], [90.690147, -51.330375, -40.367711]),
    "family-ends": ([2.103561, 2.756328, -0.098598, -0.0], [54.55451, -80.936782, -44.195844]),
    "u-near-0": ([-0.02331, 0.440352, 0.484612, -1.768448], [81.542912, -1.271181, 23.724282]),
}


def _dist(q, ref):
    return np.linalg.norm(wrap_angle(np.asarray(q) - np.asarray(ref)), axis=-1)


def _brute_nearest(robot, target, ref, samples=20001):
    """Joint distance from ``ref`` to the nearest of ``samples`` theta1 samples x every branch."""
    fam = self_motion(robot, target, samples=samples)
    return float(_dist(fam.q[fam.valid], ref).min())


@pytest.mark.parametrize("name", ["fold-theta4-0", "u-near-0"])
def test_issue_reproducers_return_the_nearest_member(name):
    ref, p = (np.array(v) for v in CASES[name])
    brute = _brute_nearest(P4, p, ref)
    single = snakeik.solve(P4, p, reference=ref)
    batch = snakeik.solve(P4, np.stack([p, p]), reference=np.stack([ref, ref]))
    assert bool(single.success) and single.error_mm <= 1e-9
    assert _dist(single.q, ref) <= brute + 1e-3  # the issue saw 0.25 (fold) and 0.85 rad (u ~ 0)
    np.testing.assert_allclose(batch.q, np.stack([single.q, single.q]), atol=1e-12)


def test_family_ends_beyond_the_radius_is_a_path_problem():
    """The third reproducer has no member within NEAREST_RADIUS (the reference's part of the family
    ended): "closest" then keeps its local answer; solve_path is the tool (see the path tests)."""
    ref, p = (np.array(v) for v in CASES["family-ends"])
    brute = _brute_nearest(P4, p, ref)
    assert brute > NEAREST_RADIUS
    res = snakeik.solve(P4, p, reference=ref)
    assert bool(res.success)
    assert _dist(res.q, ref) <= 3.5


def _fold_or_u0(draw_q, kind):
    q = np.array(draw_q, dtype=float)
    if kind == "fold":
        q[3] = 0.0 + 1e-3 * q[3]  # theta4 ~ 0: a fold of the family
    elif kind == "u0":
        q[3] = math.acos(-P4.a[2] / P4.a[3]) + 1e-3 * q[3]  # u ~ 0: tip near joint 3's axis
    return q


@settings(max_examples=60, deadline=None)
@given(
    q0=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
    dq=st.lists(st.floats(-0.03, 0.03), min_size=4, max_size=4),
    kind=st.sampled_from(["plain", "fold", "u0"]),
)
def test_closest_is_no_farther_than_a_known_member(q0, dq, kind):
    """Target = fk(q0 + dq): that configuration is a member at distance |dq|, so the nearest is no farther."""
    ref = _fold_or_u0(q0, kind)
    member = ref + np.array(dq)
    p = snakeik.fk(P4, member)
    res = snakeik.solve(P4, p, reference=ref)
    assert bool(res.success)
    # 1e-4: next to a fold (theta4 ~ 0) the family moves like the square root of theta1; the search
    # bisects down to chords of 0.002 rad there (and acos keeps about sqrt(eps) = 1.5e-8 rad)
    assert _dist(res.q, ref) <= np.linalg.norm(dq) + 1e-4
    batch = snakeik.solve(P4, p[None], reference=ref[None])
    np.testing.assert_allclose(wrap_angle(batch.q[0] - res.q), 0.0, atol=1e-9)


@pytest.mark.slow
def test_closest_matches_brute_force_on_many_tracking_steps():
    """Full-size (SNAKEIK_SLOW=1): 2,000 tracking-like steps near folds and u ~ 0, gap to a 20,001-sample
    brute force <= 1e-3 rad at >= 99.9 % of them."""
    rng = np.random.default_rng(16)
    gaps = []
    for k in range(2000):
        ref = _fold_or_u0(rng.uniform(-math.pi, math.pi, 4), ("plain", "fold", "u0")[k % 3])
        p = snakeik.fk(P4, ref + rng.uniform(-0.02, 0.02, 4))
        res = snakeik.solve(P4, p, reference=ref)
        gaps.append(_dist(res.q, ref) - _brute_nearest(P4, p, ref))
    assert np.mean(np.array(gaps) <= 1e-3) >= 0.999


# ----------------------------------------------------------------------------- solve_path
def _smooth_path(seed, T):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, T)[:, None]
    q0 = rng.uniform(-math.pi, math.pi, 4)
    A, f, ph = (
        rng.uniform(-1.5, 1.5, (3, 4)),
        rng.uniform(0.3, 2.0, (3, 4)),
        rng.uniform(0, 2 * math.pi, (3, 4)),
    )
    return q0 + sum(A[k] * np.sin(2 * math.pi * f[k] * t + ph[k]) - A[k] * np.sin(ph[k]) for k in range(3))


def test_solve_path_has_no_jump_where_greedy_tracking_jumps():
    qs = _smooth_path(8, 300)  # a path on which greedy "closest" tracking jumps by > 1 rad (5.4)
    P = snakeik.fk(P4, qs)
    prev, greedy = qs[0], []
    for p in P:
        r = snakeik.solve(P4, p, reference=prev)
        greedy.append(_dist(r.q, prev))
        prev = r.q
    assert max(greedy) > 1.0
    sol = snakeik.solve_path(P4, P, reference=qs[0])
    assert sol.planner == "dp"
    assert sol.result.success.all() and sol.result.error_mm.max() <= 1e-9
    assert sol.step_rad[1:].max() <= 0.2 and len(sol.jumps) == 0
    np.testing.assert_allclose(snakeik.fk(P4, sol.q), P, atol=1e-9)
    assert "0 jump(s)" in sol.summary()


def test_solve_path_reports_unreachable_jumps():
    qs = np.linspace([0.1, 0.2, 0.3, 0.4], [0.3, 0.0, 0.5, 0.2], 21)
    P = snakeik.fk(P4, qs)
    P[10] = [300.0, 0.0, 0.0]  # the hand leaves the workspace for one step
    sol = snakeik.solve_path(P4, P, reference=qs[0], max_step_rad=0.05)
    assert not sol.result.success[10] and sol.result.success[np.arange(21) != 10].all()
    assert sol.result.status[10] == snakeik.Status.UNREACHABLE
    assert set(sol.reasons) <= {"unreachable"}
    assert all(abs(j - 10) <= 1 for j in sol.jumps.tolist())


def test_solve_path_two_links_world_frame_and_empty():
    T = np.eye(4)
    T[:3, 3] = [5.0, -2.0, 1.0]
    robot = P2.with_base(T)
    qs = np.linspace([0.2, 0.3], [0.6, -0.4], 30)
    sol = snakeik.solve_path(robot, snakeik.fk(robot, qs), reference=qs[0])
    assert sol.result.success.all() and sol.step_rad.max() <= 0.1
    empty = snakeik.solve_path(P4, np.empty((0, 3)))
    assert empty.q.shape == (0, 4) and empty.jumps.size == 0


def test_solve_path_long_module_is_greedy():
    robot = snakeik.preset("snake-3module")
    if snakeik.ik.exact.model.supports_reason(robot) is not None:
        pytest.skip("packaging: the 2n-link exact solver (snakeik.ik.exact.long) is not installed")
    qs = np.linspace(np.full(6, 0.1), np.full(6, 0.3), 10)
    sol = snakeik.solve_path(robot, snakeik.fk(robot, qs), reference=qs[0])
    assert sol.planner == "greedy" and np.isnan(sol.dp_step_rad).all()
    assert sol.result.success.all()


@pytest.mark.parametrize(
    "kwargs, exc, msg",
    [
        ({"targets": np.zeros(3)}, ValueError, r"targets must have shape \(T, 3\)"),
        ({"targets": np.zeros((2, 2))}, ValueError, "targets"),
        ({"samples": 0}, ValueError, "samples must be >= 1"),
        ({"max_step_rad": -1.0}, ValueError, "max_step_rad"),
        ({"reference": [0.0, 0.0]}, ValueError, "reference"),
    ],
)
def test_solve_path_bad_input(kwargs, exc, msg):
    args = {"targets": snakeik.fk(P4, np.zeros((2, 4)))} | kwargs
    targets = args.pop("targets")
    with pytest.raises(exc, match=msg):
        snakeik.solve_path(P4, targets, **args)


def test_solve_path_refuses_robots_exact_cannot_solve():
    robot = snakeik.Robot(a=[11.0, 53.12, 11.0], alpha=[-1.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="use method='dls'"):
        snakeik.solve_path(robot, np.zeros((2, 3)))


def test_via_point_path_can_be_planned_with_solve_path():
    from snakeik.motion.path import follow_path

    qs = _smooth_path(8, 40)
    P = snakeik.fk(P4, qs)
    planned = follow_path(P4, P, avoid=False, plan="path", reference=qs[0])
    sol = snakeik.solve_path(P4, P, reference=qs[0])
    np.testing.assert_allclose(planned.q, sol.q)
    assert set(planned.option) == {"path"} and (planned.status == snakeik.Status.REACHED).all()
    with pytest.raises(ValueError, match="plan='path' needs method='exact' and avoid=False"):
        follow_path(P4, P, avoid=True, plan="path")
    with pytest.raises(ValueError, match="plan must be one of"):
        follow_path(P4, P, plan="dp")


@settings(max_examples=8, deadline=None)
@given(
    q0=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
    q1=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
)
def test_solve_path_result_is_consistent(q0, q1):
    qs = np.linspace(q0, q1, 12)
    P = snakeik.fk(P4, qs)
    sol = snakeik.solve_path(P4, P, reference=qs[0])
    assert sol.result.success.all()
    np.testing.assert_allclose(snakeik.fk(P4, sol.q), P, atol=1e-9)
    steps = np.r_[_dist(sol.q[0], qs[0]), _dist(sol.q[1:], sol.q[:-1])]
    np.testing.assert_allclose(sol.step_rad, steps, atol=1e-12)
    np.testing.assert_array_equal(sol.jumps, np.flatnonzero(steps > sol.max_step_rad))
    assert set(sol.reasons) <= {"unavoidable", "refinement"}
    # never worse than the path the targets came from by more than the DP's resolution at a jump
    own = _dist(qs[1:], qs[:-1]).max()
    assert sol.step_rad[1:].max() <= max(own, sol.dp_step_rad[1:].max()) + 0.05
