"""The compiled teleoperation tick (``cpp/src/teleop.cpp``, ``snakeik._core.Teleop``) against the Python tick
it replaced (``Teleop.step`` with the tick left in Python): the same commands, goals and statuses on streams
that move smoothly, jump, leave the workspace, press against narrow joint limits and against obstacles, with a
base pose, both references and 2-, 4- and 8-link modules.

The two run the same operations: the IK is the same compiled solver, the clamp is a few IEEE float operations
per joint (sqrt, min, max, products) in the same order on both sides, and the guard's chain uses the C
library's cos/sin on both sides; 1e-12 rad leaves room for a different compiler's contraction and is far below
anything a robot can see.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import snakeik
from snakeik.motion.teleop import Teleop, TeleopStatus

Q_RAD = 1e-12


def _stream(robot: snakeik.Robot, n: int, seed: int, excursions: bool = True) -> np.ndarray:
    """A smooth stream of reachable targets with jumps and (optionally) excursions beyond reach, mm."""
    rng = np.random.default_rng(seed)
    lim = np.asarray(robot.limits)
    lo, hi = np.maximum(lim[:, 0], -2.5), np.minimum(lim[:, 1], 2.5)
    knots = rng.uniform(lo, hi, (8, robot.n))
    s = np.linspace(0, 7, n)
    q = np.stack([np.interp(s, np.arange(8), knots[:, j]) for j in range(robot.n)], axis=1)
    p = np.asarray(snakeik.fk(robot, q))
    if excursions:
        p[n // 3 : n // 3 + 40] *= 1.6  # beyond reach for 40 ticks
        p[2 * n // 3 :] += rng.normal(0.0, 8.0, 3)  # a jump
    return p


def _both(robot: snakeik.Robot, **kw: object) -> tuple[Teleop, Teleop]:
    core = Teleop(robot, **kw)  # type: ignore[arg-type]
    py = Teleop(robot, **kw)  # type: ignore[arg-type]
    assert core._tick is not None, "the compiled tick should serve this robot"
    py._tick = None  # the tick in Python: the oracle
    return core, py


def _run(core: Teleop, py: Teleop, targets: np.ndarray) -> dict[TeleopStatus, int]:
    seen: dict[TeleopStatus, int] = {}
    for k, p in enumerate(targets):
        qc, qp = core.step(p), py.step(p)
        np.testing.assert_allclose(qc, qp, rtol=0, atol=Q_RAD, err_msg=f"tick {k}")
        assert core.status == py.status, f"tick {k}: {core.status!r} != {py.status!r}"
        assert core.reachable == py.reachable
        assert math.isclose(core.error_mm, py.error_mm, rel_tol=0, abs_tol=1e-9)
        np.testing.assert_allclose(core.qd, py.qd, rtol=0, atol=1e-9)
        np.testing.assert_allclose(core.last.goal, py.last.goal, rtol=0, atol=Q_RAD)
        seen[core.status] = seen.get(core.status, 0) + 1
    assert core.ticks == py.ticks == len(targets)
    return seen


@pytest.mark.parametrize("preset", ["paper-2link", "paper-4link", "snake-4module"])
@pytest.mark.parametrize("reference", ["goal", "command"])
def test_compiled_tick_equals_the_python_tick(preset: str, reference: str) -> None:
    robot = snakeik.preset(preset)
    core, py = _both(robot, reference=reference)
    seen = _run(core, py, _stream(robot, 600, seed=len(preset)))
    assert seen.get(TeleopStatus.UNREACHABLE, 0) > 0 and seen.get(TeleopStatus.MOVING, 0) > 0


@pytest.mark.parametrize("half", [0.3, 1.0])
def test_bounded_4_link_tick_reaches_what_the_full_search_reaches(half: float) -> None:
    # 4 links with binding limits: the tick's IK (SearchOptions::bounded: the first stage, the candidates
    # without the sample floor, projected LM steps from the reference) reaches every target of the stream
    # the full sampled search reaches from the same reference (where the target has a solution inside the
    # limits, a limit crossing of eq. 10 or a midpoint between two is one), inside the limits
    import snakeik._core as _core
    from snakeik.ik.exact import native

    base = snakeik.preset("paper-4link")
    robot = snakeik.Robot(a=base.a, alpha=base.alpha, limits=np.tile([-half, half], (4, 1)), name="limited")
    sm, sl = native.short_model(robot), native.short_limits(robot)
    e3, e1 = np.empty((0, 3)), np.empty(0)
    ref, hits = np.zeros((1, 4)), 0
    for p in _stream(robot, 500, seed=5):
        t = np.ascontiguousarray(p[None])
        args = (sm, sl, t, ref, _core.Criterion.CLOSEST, 0, 1e-6, True, e3, e1, 0.0, 1)
        qb, _, _, sb = _core.solve_short_search(*args, bounded=True)
        _, _, _, sf = _core.solve_short_search(*args, bounded=False)
        assert sb[0] == 0 or sf[0] != 0, "the bounded mode missed a target the full search reaches"
        assert np.all(np.abs(qb) <= half)
        hits += sb[0] == 0
        ref = qb.copy()
    assert hits > 100


@pytest.mark.parametrize("half", [0.3, 2.0])
def test_compiled_tick_with_narrow_limits(half: float) -> None:
    base = snakeik.preset("paper-4link")
    robot = snakeik.Robot(a=base.a, alpha=base.alpha, limits=np.tile([-half, half], (4, 1)), name="limited")
    core, py = _both(robot)
    _run(core, py, _stream(robot, 400, seed=7))
    assert np.all(np.abs(core.q) <= half)  # never past a limit, not even by an ulp


def test_compiled_tick_with_a_base_pose_and_the_obstacle_guard() -> None:
    base = snakeik.preset("paper-4link")
    T = np.eye(4)
    c, s = math.cos(0.4), math.sin(0.4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [10.0, -5.0, 3.0]
    robot = snakeik.Robot(a=base.a, alpha=base.alpha, base=T, name="posed")
    targets = _stream(robot, 500, seed=3, excursions=False)
    # a sphere on the path the command's tip takes without obstacles (the start is clear of it)
    free = Teleop(robot)
    tips = []
    for p in targets:
        free.step(p)
        tips.append(free.tip)
    spheres = snakeik.Spheres(tips[300][None], np.array([4.0]))
    core, py = _both(robot, obstacles=spheres, link_radius=2.0, clearance_mm=1.0)
    seen = _run(core, py, targets)
    assert seen.get(TeleopStatus.BLOCKED, 0) > 0  # the guard acted, the same way on both
    q = core.q
    assert core._tick.clearance_mm(q) == pytest.approx(py.clearance_mm(q.tolist()), abs=1e-9)


def test_compiled_tick_reset_and_state() -> None:
    robot = snakeik.preset("paper-4link")
    tele = Teleop(robot)
    assert tele._tick is not None
    for p in _stream(robot, 50, seed=1, excursions=False):
        tele.step(p)
    assert tele.ticks == 50 and tele.q.shape == (4,) and tele.last.q.shape == (4,)
    tele.reset(np.full(4, 0.1))
    assert (
        tele.ticks == 0 and np.array_equal(tele.q, np.full(4, 0.1)) and np.array_equal(tele.qd, np.zeros(4))
    )
    assert tele.status == TeleopStatus.TRACKING and tele.reachable


def _braking_distance(v: float, adt: float, dt: float) -> float:
    """How far the clamp travels from speed v braking by adt per tick: v dt + (v - adt) dt + ..."""
    d = 0.0
    while v > 0.0:
        d += v * dt
        v -= adt
    return d


@pytest.mark.parametrize("seed", range(5))
def test_limit_speed_is_the_exact_discrete_stopping_speed(seed: int) -> None:
    from snakeik.motion.teleop import limit_speed

    rng = np.random.default_rng(seed)
    for _ in range(200):
        dt = 1.0 / rng.choice([250.0, 1000.0, 4000.0])
        adt = rng.uniform(1.0, 100.0) * dt
        room = rng.choice([0.0, rng.uniform(0, 1e-5), rng.uniform(0, 0.05), rng.uniform(0, 2.0)])
        v = limit_speed(room, adt, dt)
        assert _braking_distance(v, adt, dt) == pytest.approx(room, rel=1e-9, abs=1e-15)
        # the largest such speed: a little faster travels farther than the room
        if room > 0:
            assert _braking_distance(v * (1 + 1e-6), adt, dt) > room
    # continuous in the room (at the whole-tick boundaries m (m + 1) / 2 too)
    adt, dt = 0.04, 0.001
    for m in range(1, 6):
        room = m * (m + 1) / 2 * adt * dt
        assert limit_speed(room * (1 - 1e-12), adt, dt) == pytest.approx(
            limit_speed(room * (1 + 1e-12), adt, dt)
        )


@pytest.mark.parametrize("python_tick", [False, True])
def test_a_smooth_reachable_stream_is_tracked_without_a_lag(python_tick: bool) -> None:
    # velocity feed-forward: a 20 mm circle at 20 mm/s around a reachable tip, from rest on it; after the
    # start the command's tip stays on the target (issue #23: within 0.01 mm), and when the stream stops
    # the command comes back to the goal within the limits
    robot = snakeik.preset("paper-4link")
    ref = np.array([0.3, -0.4, 0.5, 0.6])
    centre = np.asarray(snakeik.fk(robot, ref))
    t = np.arange(4000) / 1000.0
    targets = centre + 20.0 * np.stack([np.cos(t) - 1.0, np.sin(t), 0.0 * t], axis=1)
    tele = Teleop(robot, q0=snakeik.solve(robot, targets[0], reference=ref).q)
    if python_tick:
        tele._tick = None
    qs, err = [tele.q], []
    for p in targets:
        qs.append(tele.step(p))
        err.append(tele.tip_error_mm)
    assert max(err[500:]) <= 0.01
    for _ in range(1500):  # the target holds still: the joints brake, overshoot by at most v^2/2a, return
        qs.append(tele.step(targets[-1]))
    assert tele.status == TeleopStatus.TRACKING and tele.tip_error_mm <= 1e-6
    q = np.asarray(qs)
    v, a = np.diff(q, axis=0) * 1000.0, np.diff(q, 2, axis=0) * 1e6
    assert np.all(np.abs(v) <= tele.limits.velocity * (1 + 1e-9))
    assert np.all(np.abs(a) <= tele.limits.acceleration * (1 + 1e-9))


@pytest.mark.parametrize("half", [0.3, 1.0])
def test_compiled_tick_of_a_2n_link_module_with_narrow_limits_does_bounded_work(half: float) -> None:
    # 8 links with binding limits: the tick's IK is the 2n-link solver's bounded mode (projected
    # Levenberg-Marquardt steps from the reference where the Newton start misses, the tail's near
    # candidates only); along the stream it reaches every target the full search reaches from the same
    # reference, each answer an exact solution inside the limits
    import snakeik._core as _core
    from snakeik.ik.exact import native

    robot = snakeik.Robot.from_modules(4, limits=np.tile([-half, half], (8, 1)), name=f"limited-8-{half}")
    tele = Teleop(robot)
    assert tele._tick is not None, "the compiled tick should serve this robot"
    stream = _stream(robot, 600, seed=11)
    model = native.long_model(robot)
    ref, full_hits, bounded_hits = np.zeros(8), 0, 0
    for p in stream:
        row = np.ascontiguousarray(p)
        vb, sb, _ = _core.solve_long_one(model, row, ref, 1e-6, 3, True)
        _, sf, _ = _core.solve_long_one(model, row, ref, 1e-6, 3, False)
        assert sb == 0 or sf != 0, "the bounded mode missed a target the full search reaches"
        assert np.all(np.abs(vb[:8]) <= half + 1e-12)
        if sb == 0:
            assert np.linalg.norm(snakeik.fk(robot, vb[:8]) - p) <= 1e-6
        full_hits, bounded_hits = full_hits + (sf == 0), bounded_hits + (sb == 0)
        ref = vb[:8].copy()
        q = tele.step(p)
        assert np.all(np.abs(q) <= half)
    assert bounded_hits >= full_hits > 300
    core, py = _both(robot)  # and the compiled tick equals the Python tick, which asks the same bounded IK
    _run(core, py, stream[:300])
