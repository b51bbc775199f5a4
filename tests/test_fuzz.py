"""Fuzz suite (issue #18): hostile inputs to every public entry point.

Any input gives either a result that passes the invariants of ``docs/reliability.md``
(finite, ``error_mm == |fk(q) - target|``, success => within tolerance and limits,
batch == loop, deterministic) or a ``ValueError``/``TypeError`` whose message names the
argument -- never another exception, a NaN, a warning, or a CLI traceback.

Quick by default (the file runs in well under 30 s, derandomized so CI is stable);
every property also has a ``*_slow`` variant with ``SLOW_FACTOR`` x more examples, run
with ``SNAKEIK_SLOW=1``.  ``HYPOTHESIS_PROFILE=long`` (or ``soak``) scales every budget
and draws fresh random examples each run.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from agreement import ITERATIVE_Q_RAD, PROBE_RAD, TIP_MM, angle_gap, one_ulp_up
from fuzz_strategies import (
    ADVERSARIAL_FLOATS,
    PROFILE,
    SLOW_FACTOR,
    any_float,
    check_ik,
    coord,
    examples,
    guarded,
    junk,
    odd_finite,
    paper_like_robot,
    point,
    random_dh_robot,
    robots,
    safe_dist,
)
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import snakeik
from snakeik import Robot, Spheres
from snakeik.cli import main as cli_main
from snakeik.motion.follow import plan_follow
from snakeik.motion.path import follow_path
from snakeik.safety.collision import check_collisions
from snakeik.safety.scene import load_scene

R = snakeik.preset("paper-4link")
METHODS = tuple(snakeik.methods())
# The exact solver supports only the paper's lead modules; other robots must be refused by name.
ROBOT_NAMES = ("robot", "link", "links", "twist", "twists", "alpha", "d", "dh", "module", "modules")
TARGET_NAMES = ("target", "targets")


def fuzz(n: int, **strategies: Any) -> Callable[[Callable[..., None]], Any]:
    """``@given(**strategies)`` with the suite's budget; ``test.long_twin`` is the SNAKEIK_SLOW variant."""

    def build(body: Callable[..., None], k: int) -> Any:
        ci = PROFILE == "ci"
        return settings(
            max_examples=k,
            deadline=None,
            database=None,
            derandomize=ci,
            # CI: stop at the first bug and skip shrinking (quick, even for an xfail); other profiles shrink.
            report_multiple_bugs=not ci,
            phases=[Phase.explicit, Phase.reuse, Phase.generate] if ci else list(Phase),
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
        )(given(**strategies)(body))

    def deco(body: Callable[..., None]) -> Any:
        fast = build(body, examples(n))
        fast.long_twin = pytest.mark.slow(build(body, examples(n) * SLOW_FACTOR))
        return fast

    return deco


# ------------------------------------------------------------------ kinematics


def _q_input(n: int) -> st.SearchStrategy[Any]:
    return st.one_of(
        st.lists(st.floats(-10.0, 10.0), min_size=n, max_size=n),
        st.lists(odd_finite, min_size=n, max_size=n),
        st.lists(any_float, min_size=n, max_size=n),
        st.lists(st.floats(-3.0, 3.0), min_size=0, max_size=n + 2),
        st.lists(st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n), min_size=1, max_size=3),
        junk,
    )


@fuzz(60, robot=robots, data=st.data())
def test_fk_fk_joints_jacobian(robot: Robot, data: st.DataObject) -> None:
    q = data.draw(_q_input(robot.n))
    for fn, tail in (
        (snakeik.fk, (3,)),
        (snakeik.fk_joints, (robot.n + 1, 3)),
        (snakeik.jacobian, (3, robot.n)),
    ):
        ok, out = guarded(functools.partial(fn, robot, q), ["q", "joint", "joints", "angles"])
        if not ok:
            continue
        qa = np.asarray(q, dtype=float)
        assert np.all(np.isfinite(qa)), f"{fn.__name__} accepted non-finite q {q!r}"
        assert out.shape[-len(tail) :][1:] == tail[1:], (fn.__name__, out.shape)
        assert np.all(np.isfinite(out)), f"{fn.__name__}(q={q!r}) not finite: {out}"
        again = fn(robot, q)
        np.testing.assert_array_equal(out, again)


test_fk_fk_joints_jacobian_slow = test_fk_fk_joints_jacobian.long_twin


# ------------------------------------------------------------------------ solve


def _targets() -> st.SearchStrategy[Any]:
    return st.one_of(
        point,
        st.lists(point, min_size=1, max_size=4),
        st.lists(odd_finite, min_size=3, max_size=3),
        st.lists(any_float, min_size=3, max_size=3),
        st.lists(st.floats(-100.0, 100.0), min_size=0, max_size=5),
        junk,
    )


@fuzz(25, method=st.sampled_from(METHODS), robot=robots, targets=_targets())
def test_solve_any_target(method: str, robot: Robot, targets: Any) -> None:
    ok, res = guarded(lambda: snakeik.solve(robot, targets, method=method), TARGET_NAMES + ROBOT_NAMES)
    if ok:
        t = np.asarray(targets, dtype=float)
        assert np.all(np.isfinite(t)), f"solve accepted non-finite targets {targets!r}"
        check_ik(robot, t, res)


test_solve_any_target_slow = test_solve_any_target.long_twin

# Odd values for each option of each method (plus generic junk).
OPTION_VALUES: dict[str, st.SearchStrategy[Any]] = {
    "tol_mm": st.one_of(st.sampled_from([1e-15, 1e-14, 1e-300, 0.0, -1.0, 1e300]), any_float),
    "max_iterations": st.one_of(st.integers(-2, 50), st.sampled_from([10**9, 10**20, 2.5, True])),
    "samples": st.one_of(st.integers(-2, 200), st.sampled_from([10**8, 10**20, 3.5, True])),
    "reference": st.one_of(
        st.lists(st.floats(-10.0, 10.0), min_size=4, max_size=4),
        st.lists(st.sampled_from([1e9, 1e12, -1e15, 0.0]), min_size=4, max_size=4),
        st.lists(any_float, min_size=4, max_size=4),
    ),
    "q0": st.one_of(st.floats(-4.0, 4.0), st.lists(st.floats(-4.0, 4.0), min_size=4, max_size=4), any_float),
    "criterion": st.one_of(
        st.sampled_from(["closest", "limits", "clearance", "bogus", ""]), st.just(np.ones(4))
    ),
    "link_radius": st.one_of(st.floats(0.0, 10.0), any_float),
    "gain": st.one_of(st.floats(0.0, 3.0), st.just("buss"), any_float),
    "damping": st.one_of(st.floats(0.0, 10.0), any_float),
    "stall_iterations": st.one_of(st.none(), st.integers(-1, 20)),
    "stall_tol_mm": st.one_of(st.floats(0.0, 1.0), any_float),
    "clamp_limits": st.booleans(),
    "match_axes": st.booleans(),
    "lv": st.one_of(st.none(), st.floats(1.0, 200.0), any_float),
    "vp_m": st.sampled_from(["eq8-9", "eq5-7", "x"]),
    "base_angle": st.sampled_from(["eq4", "eq17", "x"]),
    "bisector_height": st.one_of(st.none(), st.floats(-50.0, 50.0), any_float),
    "correction": st.booleans(),
    "obstacles": st.just(Spheres([[30.0, 20.0, 10.0]], [5.0])),
    "bogus_option": st.integers(),
}


@st.composite
def _method_options(draw: st.DrawFn) -> tuple[str, dict[str, Any], str]:
    method = draw(st.sampled_from(METHODS))
    known = [o.name for o in snakeik.ik.registry.method_info(method).options]
    # mostly the method's own options, sometimes another method's (must be refused by name)
    names = known if draw(st.integers(0, 3)) else sorted(OPTION_VALUES)
    key = draw(st.sampled_from(names))
    value = draw(
        st.one_of(OPTION_VALUES.get(key, junk), junk) if draw(st.booleans()) else OPTION_VALUES.get(key, junk)
    )
    opts = {key: value}
    if key == "criterion" and isinstance(value, str) and value == "clearance" and draw(st.booleans()):
        opts["obstacles"] = Spheres([[30.0, 20.0, 10.0]], [5.0])
    return method, opts, key


@fuzz(80, mo=_method_options(), targets=st.one_of(point, st.lists(point, min_size=2, max_size=3)))
def test_solve_any_option(mo: tuple[str, dict[str, Any], str], targets: Any) -> None:
    method, opts, key = mo
    names = [key, *opts, "option", "options"]
    ok, res = guarded(lambda: snakeik.solve(R, targets, method=method, **opts), names)
    if ok:
        check_ik(R, targets, res)


test_solve_any_option_slow = test_solve_any_option.long_twin


def _option_one_vs_two(method: str, opts: dict[str, Any]) -> None:
    """The single-target fast path and the batch path validate options alike (item 10)."""
    p = [100.0, 50.0, 20.0]
    one, r1 = guarded(lambda: snakeik.solve(R, p, method=method, **opts), list(opts))
    two, r2 = guarded(lambda: snakeik.solve(R, [p, p], method=method, **opts), list(opts))
    assert one == two, f"{method} {opts}: single ok={one}, batch ok={two} ({r1 if not one else r2!r})"
    if one:
        check_ik(R, p, r1)
        check_ik(R, [p, p], r2)


@fuzz(
    40,
    method=st.sampled_from(METHODS),
    key=st.sampled_from(["tol_mm", "link_radius", "samples", "max_iterations", "gain", "damping", "lv"]),
    value=st.one_of(st.sampled_from(ADVERSARIAL_FLOATS), st.sampled_from([-1, 0, 1, 2.5, "x", None, True])),
)
def test_single_and_batch_validate_alike(method: str, key: str, value: Any) -> None:
    _option_one_vs_two(method, {key: value})


test_single_and_batch_validate_alike_slow = test_single_and_batch_validate_alike.long_twin


@st.composite
def _reachable_case(draw: st.DrawFn) -> tuple[Robot, str, np.ndarray]:
    method = draw(st.sampled_from(METHODS))
    robot = draw(paper_like_robot()) if draw(st.booleans()) else R
    k = draw(st.integers(1, 4))
    qs = np.array(
        draw(
            st.lists(
                st.lists(st.floats(-1.5, 1.5), min_size=robot.n, max_size=robot.n), min_size=k, max_size=k
            )
        )
    )
    targets = snakeik.fk(robot, qs)
    if draw(st.booleans()):  # add an unreachable one
        far = np.array(draw(st.tuples(coord, coord, coord))) * 10.0 + robot.reach * 3.0
        targets = np.vstack([targets, far])
    return robot, method, targets


@fuzz(8, case=_reachable_case())
def test_batch_equals_loop_and_deterministic(case: tuple[Robot, str, np.ndarray]) -> None:
    robot, method, targets = case
    ok, batch = guarded(lambda: snakeik.solve(robot, targets, method=method), ROBOT_NAMES)
    if not ok:
        return
    check_ik(robot, targets, batch)
    again = snakeik.solve(robot, targets, method=method)
    for name in ("q", "tip", "error_mm", "success", "status"):
        np.testing.assert_array_equal(getattr(batch, name), getattr(again, name), err_msg=f"{method} {name}")
    for i, t in enumerate(targets):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            one = snakeik.solve(robot, t, method=method)
        check_ik(robot, t, one)
        # One target is a batch of one, but not always the same arithmetic as its row: numpy
        # code on arrays of other lengths may get other SIMD kernels (tests/agreement.py), so
        # not bit for bit.  An answer can be chaotic or discontinuous (a target one ulp away
        # moves q by radians: an iterative method's, or the exact solver's at a jump between
        # members of the self-motion): there only the invariants (check_ik) hold, and the
        # answers are compared where the answer is well posed.
        probe = snakeik.solve(robot, one_ulp_up(t), method=method)
        moved_mm = abs(float(probe.error_mm) - float(one.error_mm))
        if angle_gap(probe.q, one.q) > PROBE_RAD or moved_mm > TIP_MM / 10 or probe.status != one.status:
            continue
        assert one.status == batch.status[i] and one.success == batch.success[i], (method, i)
        assert abs(float(one.error_mm) - float(batch.error_mm[i])) <= TIP_MM
        dq = angle_gap(one.q, batch.q[i])
        assert dq <= ITERATIVE_Q_RAD, f"{method} target {i}: batch q {batch.q[i]} != single q {one.q}"


test_batch_equals_loop_and_deterministic_slow = test_batch_equals_loop_and_deterministic.long_twin


@fuzz(
    30,
    method=st.sampled_from(METHODS),
    robot=st.one_of(paper_like_robot(), random_dh_robot()),
    data=st.data(),
)
def test_reachable_targets_on_odd_robots(method: str, robot: Robot, data: st.DataObject) -> None:
    lim = np.asarray(robot.limits)
    q = np.array([data.draw(st.floats(lo, hi)) for lo, hi in lim])
    t = snakeik.fk(robot, q)
    ok, res = guarded(lambda: snakeik.solve(robot, t, method=method), ROBOT_NAMES)
    if ok:
        check_ik(robot, t, res)
        if method == "exact":
            assert res.success, f"exact missed a reachable target {t.tolist()} (q={q.tolist()}) on {robot!r}"


test_reachable_targets_on_odd_robots_slow = test_reachable_targets_on_odd_robots.long_twin


# ----------------------------------------------------------------------- robots

ROBOT_ARGS = (
    "a",
    "alpha",
    "d",
    "theta_offset",
    "limits",
    "base",
    "insertion",
    "insertion_limits",
    "links_per_module",
)


def _bad_value(arg: str) -> st.SearchStrategy[Any]:
    n = 4
    lists = st.lists(any_float, min_size=0, max_size=n + 1)
    per_arg: dict[str, st.SearchStrategy[Any]] = {
        "limits": st.one_of(
            st.just([[-math.inf, -math.inf]] * n),
            st.just([[0.0, math.inf]] * n),
            st.just([[1.0, -1.0]] * n),
            st.just([[0.0, 0.0]] * n),
            st.lists(st.lists(any_float, min_size=2, max_size=2), min_size=n, max_size=n),
        ),
        "base": st.one_of(st.just(np.full((4, 4), np.nan)), st.just(np.zeros((4, 4))), st.just(np.eye(3))),
        "insertion": st.one_of(any_float, st.just("x"), st.just(None)),
        "insertion_limits": st.one_of(
            st.just([0.0, math.inf]), st.just([5.0, 1.0]), st.lists(any_float, max_size=3)
        ),
        "links_per_module": st.one_of(st.integers(-2, 6), st.just(2.5), st.just(True)),
    }
    return st.one_of(per_arg.get(arg, lists), junk)


def _check_robot(robot: Robot) -> None:
    lim = np.asarray(robot.limits, dtype=float)
    assert np.all(np.isfinite(lim)) and np.all(lim[:, 0] <= lim[:, 1]), f"robot accepted limits {lim}"
    d = robot.to_dict()
    text = json.dumps(d, allow_nan=False)  # never NaN/Infinity in saved files
    with tempfile.TemporaryDirectory() as tmp:
        for ext in ("json", "toml"):
            path = Path(tmp) / f"r.{ext}"
            try:
                robot.save(path)
            except (ValueError, TypeError):
                if ext == "toml":
                    continue
                raise
            if ext == "json":
                json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in saved robot"))
            back = Robot.load(path)
            assert json.dumps(back.to_dict(), allow_nan=False) == text, f"{ext} round trip changed the robot"
            q = np.linspace(-0.5, 0.5, robot.n)
            np.testing.assert_allclose(snakeik.fk(back, q), snakeik.fk(robot, q), atol=1e-9)


@fuzz(60, arg=st.sampled_from(ROBOT_ARGS), data=st.data())
def test_robot_construction(arg: str, data: st.DataObject) -> None:
    kw: dict[str, Any] = {"a": [11.0, 53.12, 11.0, 53.12], "alpha": [-math.pi / 2, math.pi / 2] * 2}
    kw[arg] = data.draw(_bad_value(arg))
    names = [arg, "link", "twist", "module"] if arg in ("a", "alpha", "links_per_module") else [arg]
    ok, robot = guarded(lambda: Robot(**kw), names)
    if ok:
        _check_robot(robot)


test_robot_construction_slow = test_robot_construction.long_twin


@fuzz(40, robot=robots)
def test_robot_save_load_round_trip(robot: Robot) -> None:
    _check_robot(robot)


test_robot_save_load_round_trip_slow = test_robot_save_load_round_trip.long_twin


@fuzz(
    40,
    n_modules=st.one_of(st.integers(-2, 8), st.sampled_from([10**8, 10**20, 2.5, True, "3", None])),
    link_lengths=st.one_of(st.just((11.0, 53.12)), st.lists(any_float, min_size=0, max_size=3), junk),
)
def test_robot_from_modules(n_modules: Any, link_lengths: Any) -> None:
    names = ["n_modules", "modules", "link_lengths", "link", "a"]
    ok, robot = guarded(lambda: Robot.from_modules(n_modules, link_lengths), names)
    if ok:
        assert robot.n >= 1
        _check_robot(robot)


test_robot_from_modules_slow = test_robot_from_modules.long_twin


@st.composite
def robot_file(draw: st.DrawFn) -> tuple[str, str]:
    """A robot file (JSON or TOML) with one field made odd, or a module file, or deep nesting."""
    d: dict[str, Any] = dict(R.to_dict())
    kind = draw(st.sampled_from(["field", "modules", "nested", "extra"]))
    if kind == "field":
        key = draw(
            st.sampled_from(
                ["a", "alpha", "d", "theta_offset", "limits", "links_per_module", "insertion", "name"]
            )
        )
        d[key] = draw(
            st.one_of(st.just(None), st.just([True, False, True, False]), any_float, junk, st.just(10**400))
        )
    elif kind == "modules":
        d = {"modules": draw(st.one_of(st.integers(-1, 6), st.sampled_from([10**8, 2.5, True, None, "3"])))}
    elif kind == "nested":
        depth = draw(st.sampled_from([10, 5000]))
        d["a"] = "__DEEP__"
        return "json", json.dumps(d).replace('"__DEEP__"', "[" * depth + "1.0" + "]" * depth)
    else:
        d[draw(st.sampled_from(["bogus", "insertion_limits", "base"]))] = draw(st.one_of(any_float, junk))
    fmt = "json" if kind == "nested" else draw(st.sampled_from(["json", "toml"]))
    if fmt == "json":
        return fmt, json.dumps(d, default=str)
    return fmt, "\n".join(f"{k} = {_toml_value(v)}" for k, v in d.items() if v is not None) + "\n"


@fuzz(40, spec=robot_file())
def test_robot_load_generated_files(spec: tuple[str, str]) -> None:
    fmt, text = spec
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"robot.{fmt}"
        path.write_text(text)
        ok, robot = guarded(lambda: Robot.load(path), [path.name, str(path)])
        if ok:
            _check_robot(robot)


test_robot_load_generated_files_slow = test_robot_load_generated_files.long_twin


# ------------------------------------------------------------- safety / motion


@fuzz(
    60,
    centers=st.one_of(st.lists(st.lists(any_float, min_size=3, max_size=3), max_size=3), junk),
    radii=st.one_of(st.lists(any_float, max_size=3), any_float, junk),
)
def test_spheres(centers: Any, radii: Any) -> None:
    ok, sph = guarded(lambda: Spheres(centers, radii), ["centers", "center", "radii", "radius"])
    if ok:
        c = np.asarray(sph.centers if hasattr(sph, "centers") else centers, dtype=float)
        r = np.asarray(sph.radii if hasattr(sph, "radii") else radii, dtype=float)
        assert np.all(np.isfinite(c)) and np.all(np.isfinite(r)) and np.all(r >= 0), (centers, radii)


test_spheres_slow = test_spheres.long_twin


@fuzz(
    30,
    q=_q_input(4),
    center=st.one_of(point, st.lists(odd_finite, min_size=3, max_size=3)),
    radius=st.one_of(st.floats(0.0, 50.0), st.sampled_from([1e300, 0.0])),
    link_radius=st.one_of(st.floats(0.0, 10.0), any_float, junk),
    margin=st.one_of(st.floats(-5.0, 5.0), any_float),
    detector=st.sampled_from(["capsule", "paper", "x"]),
)
def test_check_collisions(
    q: Any, center: Any, radius: float, link_radius: Any, margin: float, detector: str
) -> None:
    names = ["q", "obstacles", "center", "centers", "link_radius", "margin_mm", "detector", "radii"]
    ok, obs = guarded(lambda: Spheres([center], [radius]), names)
    if not ok:
        return
    ok, rep = guarded(
        lambda: check_collisions(R, q, obs, detector=detector, link_radius=link_radius, margin_mm=margin),
        names,
    )
    if ok:
        assert not np.any(np.isnan(rep.clearance_mm)), f"NaN clearance {rep.clearance_mm}"
        assert rep.collides.shape == rep.clearance_mm.shape


test_check_collisions_slow = test_check_collisions.long_twin


@fuzz(
    15,
    via=st.one_of(
        st.lists(point, min_size=1, max_size=3),
        st.lists(st.lists(odd_finite, min_size=3, max_size=3), min_size=1, max_size=2),
        st.lists(st.lists(any_float, min_size=3, max_size=3), min_size=1, max_size=2),
        junk,
    ),
    method=st.sampled_from(["exact", "paper"]),
    samples=st.one_of(st.just(720), st.integers(-1, 64), st.sampled_from([10**9, 10**20])),
    sweep=st.one_of(st.just(0.25), st.sampled_from([0.0, -1.0, math.nan, 1e-12, 1e300])),
)
def test_follow_path(via: Any, method: str, samples: int, sweep: float) -> None:
    obs = Spheres([[30.0, 20.0, 10.0]], [5.0])
    names = ["via_points", "via", "samples", "sweep_tol_mm", "method", "targets", "target"]
    ok, res = guarded(
        lambda: follow_path(R, via, obs, method=method, samples=samples, sweep_tol_mm=sweep), names
    )
    if ok:
        for name in ("q", "tip", "error_mm"):
            arr = np.asarray(getattr(res, name), dtype=float)
            assert np.all(np.isfinite(arr)), f"follow_path {name} not finite: {arr}"
        np.testing.assert_allclose(res.tip, snakeik.fk(R, res.q), atol=1e-9)
        v = np.asarray(via, dtype=float).reshape(-1, 3)
        np.testing.assert_allclose(res.error_mm, safe_dist(res.tip, v), atol=1e-9, rtol=1e-12)


test_follow_path_slow = test_follow_path.long_twin


@fuzz(
    10,
    path=st.one_of(
        st.just([[0.0, 0.0, 0.0], [60.0, 0.0, 0.0], [120.0, 20.0, 0.0]]),
        st.lists(point, min_size=0, max_size=3),
        st.lists(st.lists(any_float, min_size=3, max_size=3), min_size=2, max_size=3),
        junk,
    ),
    step=st.one_of(
        st.none(), st.floats(5.0, 80.0), st.sampled_from([1e-9, 0.0, -1.0, math.nan, math.inf, 1e300])
    ),
    lead=st.one_of(st.just(1), st.integers(-1, 4)),
    max_steps=st.one_of(st.none(), st.integers(-1, 50), st.just(10**12)),
)
def test_plan_follow(path: Any, step: Any, lead: int, max_steps: Any) -> None:
    robot = snakeik.preset("snake-3module")
    names = ["path", "step_mm", "lead_modules", "max_steps", "points"]
    ok, plan = guarded(
        lambda: plan_follow(robot, path, lead_modules=lead, step_mm=step, max_steps=max_steps), names
    )
    if ok:
        for name in ("q", "tip", "ik_error_mm"):
            arr = np.asarray(getattr(plan, name), dtype=float)
            assert np.all(np.isfinite(arr)), f"plan_follow {name} not finite"


test_plan_follow_slow = test_plan_follow.long_twin


# ------------------------------------------------------------------- scene files


def _num(draw: st.DrawFn) -> Any:
    return draw(st.one_of(st.floats(-100.0, 100.0), st.sampled_from(ADVERSARIAL_FLOATS), junk))


@st.composite
def scene_text(draw: st.DrawFn) -> tuple[str, str]:
    """A scene file (TOML or JSON) with one field made odd."""
    scene: dict[str, Any] = {
        "name": "fuzz",
        "robot": "paper-4link",
        "link_radius_mm": 3.0,
        "path": {"type": "points", "points": [[100.0, 60.0, 10.0], [90.0, 60.0, 20.0]]},
        "obstacles": [{"name": "A", "center": [30.0, 20.0, 10.0], "radius": 5.0}],
    }
    which = draw(
        st.sampled_from(["none", "link_radius_mm", "points", "center", "radius", "type", "robot", "n_points"])
    )
    if which == "link_radius_mm":
        scene["link_radius_mm"] = _num(draw)
    elif which == "points":
        scene["path"]["points"] = draw(
            st.one_of(st.lists(st.lists(any_float, min_size=3, max_size=3), max_size=3), junk)
        )
    elif which == "center":
        scene["obstacles"][0]["center"] = draw(st.lists(any_float, min_size=0, max_size=4))
    elif which == "radius":
        scene["obstacles"][0]["radius"] = _num(draw)
    elif which == "type":
        scene["path"]["type"] = draw(st.sampled_from(["sphere_circle", "bogus", ""]))
    elif which == "robot":
        scene["robot"] = draw(st.sampled_from(["nope", "", "snake-2module", "../x.json"]))
    elif which == "n_points":
        scene["path"] = {
            "type": "sphere_circle",
            "center": [30.0, 25.0, 55.0],
            "radius": 5.0,
            "n_points": draw(st.one_of(st.integers(-1, 200), st.sampled_from([10**11, 10**20, 1e11]))),
            "via_points": draw(st.integers(-1, 20)),
        }
    fmt = draw(st.sampled_from(["json", "toml"]))
    return fmt, _dump(scene, fmt)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return json.dumps(str(v))


def _dump(scene: dict[str, Any], fmt: str) -> str:
    if fmt == "json":
        return json.dumps(scene, default=str)
    lines = [f"{k} = {_toml_value(v)}" for k, v in scene.items() if k not in ("path", "obstacles")]
    lines.append("[path]")
    lines += [f"{k} = {_toml_value(v)}" for k, v in scene["path"].items()]
    for ob in scene["obstacles"]:
        lines.append("[[obstacles]]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in ob.items()]
    return "\n".join(lines) + "\n"


@fuzz(60, spec=scene_text())
def test_load_scene(spec: tuple[str, str]) -> None:
    fmt, text = spec
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"scene.{fmt}"
        path.write_text(text)
        ok, scene = guarded(lambda: load_scene(path), [path.name, str(path), "scene"])
        if ok:
            obs = scene.obstacles
            assert np.all(np.isfinite(np.asarray(obs.centers))) and np.all(np.isfinite(np.asarray(obs.radii)))
            assert math.isfinite(scene.link_radius) and scene.link_radius >= 0


test_load_scene_slow = test_load_scene.long_twin


# --------------------------------------------------------------------------- CLI

NUM_STRINGS = [
    "0",
    "0.3",
    "-0.2",
    "100",
    "-0",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "1e400",
    "1_000",
    "0x10",
    "",
    "x",
    "1e-320",
]


@st.composite
def cli_argv(draw: st.DrawFn) -> list[str]:
    num = st.sampled_from(NUM_STRINGS)
    cmd = draw(st.sampled_from(["fk", "ik", "ik-opt", "robots", "bogus", "path", "follow"]))
    tail = ["--json"] if draw(st.booleans()) else []
    if cmd == "fk":
        return ["fk", *draw(st.lists(num, min_size=0, max_size=5)), *tail]
    if cmd == "ik":
        return [
            "ik",
            *draw(st.lists(num, min_size=0, max_size=4)),
            "--method",
            draw(st.sampled_from(METHODS)),
            *tail,
        ]
    if cmd == "ik-opt":
        key = draw(
            st.sampled_from(["tol_mm", "samples", "reference", "max_iterations", "link_radius", "q0", "x"])
        )
        val = draw(st.one_of(num, st.sampled_from(["1e-15", "100000000", "1e9,0,0,0", "true", "0,0"])))
        return [
            "ik",
            "100",
            "50",
            "20",
            "-O",
            f"{key}={val}",
            "--method",
            draw(st.sampled_from(METHODS)),
            *tail,
        ]
    if cmd == "robots":
        return ["robots", *tail]
    if cmd == "follow":  # always one odd size parameter (a valid plan takes seconds)
        odd = draw(st.sampled_from(["--step", "--modules", "--lead-modules"]))
        val = draw(st.sampled_from(["nan", "-1", "0", "1e-9", "1e300", "inf", "x", "2.5", "100000000"]))
        return ["follow", "lumen_demo", odd, val, *tail]
    if cmd == "path":
        return ["path", draw(st.sampled_from(["paper_fig9", "nope", "/dev/null", "/"])), "--no-avoid", *tail]
    return [draw(st.sampled_from(["bogus", "--nope", ""]))]


def _run_cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        warnings.simplefilter("error")
        try:
            rc = cli_main(argv)
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    return int(rc), out.getvalue(), err.getvalue()


def _error_lines(err: str) -> list[str]:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if lines and lines[0].startswith("usage:"):  # argparse: the usage block, then one error line
        rest = [i for i, ln in enumerate(lines) if ": error:" in ln]
        lines = lines[rest[0] :] if rest else lines
    return lines


def _check_cli(argv: list[str], rc: int, out: str, err: str) -> None:
    assert rc in (0, 1, 2), f"{argv}: exit {rc}"
    assert "Traceback" not in err and "Traceback" not in out, f"{argv}: traceback\n{err}"
    lines = _error_lines(err)
    assert len(lines) <= 1, f"{argv}: stderr has {len(lines)} lines:\n{err}"
    if rc == 2:
        assert lines, f"{argv}: exit 2 without a message"
    if "--json" in argv and rc in (0, 1) and out.strip():
        json.loads(out, parse_constant=lambda c: pytest.fail(f"{argv}: {c} in JSON output"))


@fuzz(60, argv=cli_argv())
def test_cli_in_process(argv: list[str]) -> None:
    rc, out, err = _run_cli(argv)
    _check_cli(argv, rc, out, err)


test_cli_in_process_slow = test_cli_in_process.long_twin


@fuzz(
    25,
    rows=st.lists(
        st.lists(st.sampled_from([*NUM_STRINGS[:12], "100", "60", "10"]), min_size=0, max_size=4), max_size=4
    ),
    header=st.sampled_from(["x,y,z", "x,x,y,z", "", "a,b,c"]),
    method=st.sampled_from(METHODS),
)
def test_cli_ik_input_file(rows: list[list[str]], header: str, method: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in.csv"
        src.write_text("\n".join([header, *(",".join(r) for r in rows)]) + "\n")
        dst = Path(tmp) / "out.csv"
        dst.write_text("keep me\n")
        argv = ["ik", "--input", str(src), "--output", str(dst), "--method", method, "--no-progress"]
        rc, out, err = _run_cli(argv)
        _check_cli(argv, rc, out, err)
        if rc == 2:
            assert dst.read_text() == "keep me\n", f"{argv}: failed run changed the output file"
        else:
            assert "nan" not in dst.read_text().lower(), "NaN in the solutions file"


test_cli_ik_input_file_slow = test_cli_ik_input_file.long_twin


def test_cli_output_is_a_directory_leaves_it_and_exits_2() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in.csv"
        src.write_text("x,y,z\n100,60,10\n")
        argv = ["ik", "--input", str(src), "--output", tmp, "--no-progress"]
        rc, out, err = _run_cli(argv)
        _check_cli(argv, rc, out, err)
        assert rc == 2 and Path(tmp).is_dir()


# A few real processes: closed pipes, exit codes, one-line stderr.
SUBPROCESS_CASES = [
    ("robots | head -1", "{py} -m snakeik robots | head -1"),
    (
        "ik big input | head -1",
        "{py} -c \"print('x,y,z'); [print('100,60,10') for _ in range(20000)]\" > {tmp}/big.csv"
        " && {py} -m snakeik ik --input {tmp}/big.csv --no-progress | head -1",
    ),
    ("reproduce into /dev/null/x", "{py} -m snakeik reproduce --out /dev/null/x"),
    ("ik json unreachable", "{py} -m snakeik ik --json --method dls -- 1e308 -1e308 1e308"),
]


@pytest.mark.parametrize("cmd", [c for _, c in SUBPROCESS_CASES], ids=[i for i, _ in SUBPROCESS_CASES])
def test_cli_subprocess(cmd: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        shell = f"set -o pipefail; {cmd.format(py=sys.executable, tmp=tmp)}"
        # Warnings are errors, except numpy's own about a NPY_DISABLE_CPU_FEATURES name it does not
        # dispatch on (a setting of the test run, e.g. the AVX2 of issue #26 on numpy >= 2.4,
        # which calls it X86_V3; see docs/reliability.md), raised at numpy's import.
        warn = "error,ignore:During parsing environment variable:ImportWarning"
        env = {**os.environ, "PYTHONWARNINGS": warn}
        proc = subprocess.run(["bash", "-c", shell], capture_output=True, text=True, timeout=120, env=env)
        err = proc.stderr
        assert "Traceback" not in err, f"{cmd}: traceback\n{err}"
        assert len(_error_lines(err)) <= 1, f"{cmd}: stderr\n{err}"
        assert proc.returncode in (0, 1, 2, 141), f"{cmd}: exit {proc.returncode}\n{err}"
        if "--json" in cmd and proc.returncode in (0, 1):
            json.loads(proc.stdout, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))


# Complex numbers are numbers to numpy; every entry point must refuse them by name, not warn.
COMPLEX_CALLS: list[tuple[str, Callable[[], Any], list[str]]] = [
    ("fk", lambda: snakeik.fk(R, [1 + 2j, 0, 0, 0]), ["q"]),
    ("solve", lambda: snakeik.solve(R, [1 + 2j, 0, 0]), list(TARGET_NAMES)),
    ("Robot", lambda: Robot([11.0, 1 + 2j], [1.5, -1.5]), ["a"]),
    ("Spheres", lambda: Spheres([[1 + 2j, 0, 0]], [1.0]), ["centers", "center"]),
    ("tol_mm", lambda: snakeik.solve(R, [100.0, 50.0, 20.0], tol_mm=1e-3 + 1j), ["tol_mm"]),
]


@pytest.mark.parametrize("call", [c for _, c, _ in COMPLEX_CALLS], ids=[i for i, _, _ in COMPLEX_CALLS])
def test_complex_inputs_are_refused_by_name(call: Callable[[], Any]) -> None:
    names = dict((id(c), n) for _, c, n in COMPLEX_CALLS)[id(call)]
    ok, _ = guarded(call, names)
    assert not ok, "a complex input was accepted"


# ------------------------------------------------- fixed examples (issue #18 reproducers + fuzz finds)

_Q = [0.3, -0.2, 0.5, 0.1]
_LIM1 = [[-1.0, 1.0]] * 4


def _solve_ok(robot: Robot, targets: Any, names: list[str], **kw: Any) -> Any:
    ok, res = guarded(lambda: snakeik.solve(robot, targets, **kw), names)
    if ok:
        check_ik(robot, targets, res)
    return res if ok else None


def _item1() -> None:
    t = snakeik.fk(R, _Q)
    res = _solve_ok(R, t, ["tol_mm"], tol_mm=1e-15)
    if res is not None:
        assert res.status != snakeik.Status.UNREACHABLE, (
            f"reachable target flagged UNREACHABLE ({res.error_mm} mm)"
        )


def _item3(method: str) -> Callable[[], None]:
    def run() -> None:
        robot = Robot(R.a, R.alpha, limits=_LIM1)
        q = np.random.default_rng(3).uniform(-1.0, 1.0, (200, 4))
        _solve_ok(robot, snakeik.fk(robot, q), list(ROBOT_NAMES), method=method)

    return run


def _item4() -> None:
    guarded(lambda: Robot(R.a, R.alpha, limits=[[-math.inf, -math.inf]] * 4), ["limits"])
    ok, robot = guarded(lambda: Robot(R.a, R.alpha, insertion_limits=[0.0, math.inf]), ["insertion_limits"])
    if ok:
        _check_robot(robot)
        _solve_ok(robot, snakeik.fk(robot, _Q), [])


def _item5() -> None:
    t = snakeik.fk(R, _Q)
    for ref in (1e9, 1e12):
        res = _solve_ok(R, t, ["reference"], reference=[ref, 0.0, 0.0, 0.0])
        if res is not None:
            assert res.success, f"reference theta1={ref}: reachable target not reached ({res.error_mm} mm)"


def _item6(method: str) -> Callable[[], None]:
    def run() -> None:
        for t in ([1e200, 0.0, 0.0], [-1e308, 1e308, 1e308], [1e154, 1e154, -1e154]):
            _solve_ok(R, t, list(TARGET_NAMES), method=method)

    return run


def _item7() -> None:
    ok, _ = guarded(lambda: snakeik.solve(R, [60.0, 10.0, 5.0], samples=100_000_000), ["samples"])
    assert not ok, "samples=1e8 accepted (memory bomb)"
    ok, _ = guarded(lambda: Robot.from_modules(100_000_000), ["n_modules", "modules"])
    assert not ok, "100000000 modules accepted (memory bomb)"
    lumen = snakeik.motion.follow.load_follow_scene("lumen_demo")
    robot, path = lumen.scene.robot, lumen.centerline
    robot = snakeik.preset(robot) if isinstance(robot, str) else robot
    ok, _ = guarded(lambda: plan_follow(robot, path, step_mm=1e-9), ["step_mm", "max_steps"])
    assert not ok, "step_mm=1e-9 accepted (memory bomb)"


def _item9() -> None:
    big = Robot([1e150, 1e150, 1e150, 2e150], R.alpha)
    _solve_ok(big, [1e150, 0.0, 0.0], [*list(ROBOT_NAMES), "a"])
    guarded(lambda: snakeik.solve(R, [10**400, 0, 0]), list(TARGET_NAMES))
    guarded(lambda: snakeik.solve(R, [100.0, 50.0, 20.0], criterion=np.ones(4)), ["criterion"])
    guarded(lambda: snakeik.solve(R, [100.0, 50.0, 20.0], samples=10**20), ["samples"])
    ok, _ = guarded(lambda: Robot(R.a, R.alpha, insertion="x"), ["insertion"])  # type: ignore[arg-type]
    assert not ok
    for method in ("dls", "svd-dls"):
        _solve_ok(R, [0.0, 0.0, 0.0], ["damping"], method=method, damping=0.0)  # LinAlgError before


def _item10() -> None:
    _option_one_vs_two("exact", {"link_radius": math.inf})


def _item11() -> None:
    ok, robot = guarded(lambda: Robot(R.a, R.alpha, limits=[[0.0, math.inf]] * 4), ["limits"])
    if ok:
        _solve_ok(robot, snakeik.fk(R, _Q), [])
    far = Spheres([[1e300, 0.0, 0.0]], [1.0])
    _solve_ok(R, snakeik.fk(R, _Q), [], criterion="clearance", obstacles=far)


def _item13() -> None:
    res = snakeik.solve(R, snakeik.fk(R, _Q))
    near = res.extras.get("nearest_point")
    if near is not None:
        assert not np.shares_memory(near, res.tip) or not near.flags.writeable, "extras aliases res.tip"


def _item12() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in (("under.csv", "x,y,z\n1_000,0,0\n"), ("dup.csv", "x,x,y,z\n1,100,60,10\n")):
            src = Path(tmp) / name
            src.write_text(text)
            argv = ["ik", "--input", str(src), "--no-progress"]
            rc, out, err = _run_cli(argv)
            _check_cli(argv, rc, out, err)
            assert rc == 2 and name in err, f"{name}: exit {rc}, stderr {err!r}"
        bad = Path(tmp) / "r.json"
        bad.write_text(json.dumps({**R.to_dict(), "a": [True, False, True, False]}))
        ok, _ = guarded(lambda: Robot.load(bad), ["a", bad.name])
        assert not ok, "robot JSON with boolean link lengths accepted"


def _cli_case(argv: list[str], rc_want: int) -> Callable[[], None]:
    def run() -> None:
        rc, out, err = _run_cli(argv)
        _check_cli(argv, rc, out, err)
        assert rc == rc_want, f"{argv}: exit {rc}, stderr {err!r}"

    return run


def _found_cli_paper_1e308() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in.csv"
        src.write_text("x,y,z\n0,0,1e308\n")
        argv = ["ik", "--input", str(src), "--method", "paper", "--no-progress"]
        _check_cli(argv, *_run_cli(argv))


def _found_follow_path_far(method: str, via: list[float]) -> Callable[[], None]:
    def run() -> None:
        obs = Spheres([[30.0, 20.0, 10.0]], [5.0])
        ok, res = guarded(lambda: follow_path(R, [via], obs, method=method), ["via_points", "via"])
        if ok:
            assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.error_mm))
            np.testing.assert_allclose(res.error_mm, safe_dist(res.tip, np.array([via])), rtol=1e-12)

    return run


def _found_paper_lv_huge() -> None:
    _option_one_vs_two("paper", {"lv": 1e154})


def _found_jt_batch_vs_loop() -> None:
    """HYPOTHESIS_PROFILE=dev find (01:45): batch != loop for jacobian-transpose with a rotated base."""
    c, s = math.cos(1.0), math.sin(1.0)
    base = np.eye(4)
    base[1:3, 1:3] = [[c, -s], [s, c]]
    robot = Robot([1.0, 2.0], [-math.pi / 2, math.pi / 2], base=base)
    targets = np.array([[3.0, 0.0, 0.0], [2.08060461, 1.41614684, -0.90929743]])
    batch = snakeik.solve(robot, targets, method="jacobian-transpose")
    for i, t in enumerate(targets):
        one = snakeik.solve(robot, t, method="jacobian-transpose")
        diff = abs(float(one.error_mm) - float(batch.error_mm[i]))
        assert diff <= 1e-9, (i, one.error_mm, batch.error_mm[i])


def _found_huge_int_link_radius() -> None:
    guarded(
        lambda: check_collisions(R, _Q, Spheres([[0.0, 0.0, 0.0]], [1.0]), link_radius=10**400),
        ["link_radius"],
    )


def _found_huge_int_scene() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.json"
        path.write_text(
            '{"robot": "paper-4link", "link_radius_mm": 1' + "0" * 400 + ', "path": {"type": "points",'
            ' "points": [[100.0, 60.0, 10.0]]}, "obstacles": []}'
        )
        guarded(lambda: load_scene(path), [path.name])


# Still failing when this suite was written (01:50 UTC, issue #18): strict xfails, so CI passes and a fix
# shows up as an XPASS (which fails until the entry is removed).  Never add a case that passes.
KNOWN_XFAIL: dict[str, str] = {}


def _known(case: Callable[[], None], name: str) -> Any:
    marks = [pytest.mark.xfail(strict=True, reason=KNOWN_XFAIL[name])] if name in KNOWN_XFAIL else []
    return pytest.param(case, id=name, marks=marks)


KNOWN: list[Any] = [
    _known(_item1, "item1-tiny-tol"),
    *[_known(_item3(m), f"item3-limits-{m}") for m in METHODS],
    _known(_item4, "item4-infinite-limits"),
    _known(_item5, "item5-huge-reference"),
    *[_known(_item6(m), f"item6-huge-targets-{m}") for m in METHODS],
    _known(_item7, "item7-resource-bombs"),
    _known(_cli_case(["follow", "lumen_demo", "--step", "1e-9"], 2), "item7-cli-follow-step-1e-9"),
    _known(_cli_case(["follow", "lumen_demo", "--modules", "100000000"], 2), "item7-cli-follow-modules"),
    _known(_cli_case(["ik", "-O", "samples=100000000", "60", "10", "5"], 2), "item7-cli-samples"),
    _known(_cli_case(["ik", "--json", "-O", "tol_mm=1e-15", "104.67", "64.42", "16.49"], 2), "item1-cli"),
    _known(_item9, "item9-messages"),
    _known(_item10, "item10-one-validation"),
    _known(_item11, "item11-no-warnings"),
    _known(_item12, "item12-strict-files"),
    _known(_item13, "item13-extras-copy"),
    _known(_found_cli_paper_1e308, "found-cli-paper-1e308-warning"),
    _known(_found_follow_path_far("exact", [0.0, 1e154, 0.0]), "found-follow-path-exact-1e154"),
    _known(_found_follow_path_far("exact", [0.0, 0.0, 1e300]), "found-follow-path-exact-1e300"),
    _known(_found_follow_path_far("paper", [0.0, 0.0, 1e300]), "found-follow-path-paper-1e300"),
    _known(_found_paper_lv_huge, "found-paper-lv-1e154"),
    _known(_found_jt_batch_vs_loop, "found-jt-batch-vs-loop-base"),
    _known(_found_huge_int_link_radius, "found-int-10e400-link-radius"),
    _known(_found_huge_int_scene, "found-int-10e400-scene"),
]


@pytest.mark.parametrize("case", KNOWN)
def test_known_examples(case: Callable[[], None]) -> None:
    case()
