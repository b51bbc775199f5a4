"""Hypothesis strategies and invariant checks shared by ``tests/test_fuzz.py`` (issue #18).

The checks encode what ``docs/reliability.md`` guarantees:

* every call either returns a result that passes the invariants, or raises a
  ``ValueError``/``TypeError`` whose message names the offending argument;
* no other exception type, no warning (each call runs with warnings as errors);
* results are finite, ``error_mm == |fk(q) - target|`` (within ``ERR_ATOL_MM`` +
  ``ERR_RTOL`` x scale), ``success`` implies ``error_mm <= tolerance_mm`` and
  ``q`` inside ``robot.limits`` (within ``LIMIT_SLACK_RAD``).
"""

from __future__ import annotations

import math
import os
import re
import warnings
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from hypothesis import strategies as st

import snakeik
from snakeik import Robot

# --------------------------------------------------------------------------- sizes

#: Hypothesis profile for this suite: "ci" (default, quick), "long" or "soak" (see docs/reliability.md).
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
_SCALE = {"ci": 1, "dev": 4, "long": 20, "soak": 200}.get(PROFILE, 1)
#: Multiplier for the ``slow`` variants (run with SNAKEIK_SLOW=1).
SLOW_FACTOR = 10


def examples(n: int) -> int:
    """Examples for a test whose quick CI budget is ``n``."""
    return n * _SCALE


# ----------------------------------------------------------------- stated tolerances

#: |error_mm - |fk(q) - target|| <= ERR_ATOL_MM + ERR_RTOL * max(|target|, reach).
ERR_ATOL_MM = 1e-9
ERR_RTOL = 1e-12
#: q may exceed robot.limits by at most this much on a success (rounding), rad.
LIMIT_SLACK_RAD = 1e-12
#: ``res.tip`` vs ``fk(robot, res.q)``, mm (absolute + relative to the robot's reach).
TIP_ATOL_MM = 1e-9

# ---------------------------------------------------------------------- strategies

ADVERSARIAL_FLOATS = [
    math.nan,
    math.inf,
    -math.inf,
    1e154,
    -1e154,
    1e200,
    1e300,
    1e308,
    -1e308,
    5e-324,
    1e-300,
    -0.0,
    0.0,
]

#: Floats that are odd but finite (must give results, never errors about finiteness).
odd_finite = st.one_of(
    st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1e154, -1e154, 1e300, 1e308, -1e308]),
    st.floats(-1e6, 1e6, allow_nan=False),
    st.floats(allow_nan=False, allow_infinity=False),
)
any_float = st.one_of(st.sampled_from(ADVERSARIAL_FLOATS), st.floats())
#: Ordinary coordinates near a paper-4link robot's workspace, mm.
coord = st.floats(-200.0, 200.0, allow_nan=False)
point = st.tuples(coord, coord, coord).map(list)

junk = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=4),
    st.just([]),
    st.just([[]]),
    st.just([[1.0, 2.0], [3.0]]),
    st.just({"x": 1.0}),
    st.just(object()),
    st.just([[[1.0, 2.0, 3.0]]] * 2),
    st.just(10**400),
    st.just("1,2,3"),
)


@st.composite
def paper_like_robot(draw: st.DrawFn) -> Robot:
    """A robot the exact solver supports: 2 or 4 links, d = 0, twists alternating +-pi/2."""
    n = draw(st.sampled_from([2, 4]))
    sign = draw(st.sampled_from([1.0, -1.0]))
    alpha = [sign * (-1) ** (i + 1) * math.pi / 2 for i in range(n)]
    a = draw(st.lists(st.floats(1.0, 80.0), min_size=n, max_size=n))
    if n == 4 and abs(a[1] - a[2]) < 1e-3:
        a[2] += 1.0
    kw: dict[str, Any] = {}
    if draw(st.booleans()):
        lim = []
        for _ in range(n):
            lo = draw(st.floats(-math.pi, 0.5))
            hi = draw(st.floats(lo + 0.1, lo + 2 * math.pi))
            lim.append([lo, hi])
        kw["limits"] = lim
    if draw(st.booleans()):
        kw["base"] = _pose(draw)
    if draw(st.booleans()):
        kw["insertion"] = draw(st.floats(0.0, 50.0))
    return Robot(a, alpha, **kw)


@st.composite
def random_dh_robot(draw: st.DrawFn) -> Robot:
    """Any valid DH robot (2-6 links), with or without limits, base and insertion."""
    n = draw(st.integers(2, 6))
    a = draw(st.lists(st.floats(0.5, 80.0), min_size=n, max_size=n))
    alpha = draw(st.lists(st.floats(-math.pi, math.pi), min_size=n, max_size=n))
    kw: dict[str, Any] = {}
    if draw(st.booleans()):
        kw["d"] = draw(st.lists(st.floats(-20.0, 20.0), min_size=n, max_size=n))
    if draw(st.booleans()):
        kw["theta_offset"] = draw(st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n))
    if draw(st.booleans()):
        w = draw(st.floats(0.2, math.pi))
        kw["limits"] = [[-w, w]] * n
    if draw(st.booleans()):
        kw["base"] = _pose(draw)
    if draw(st.booleans()):
        kw["insertion"] = draw(st.floats(0.0, 30.0))
    return Robot(a, alpha, **kw)


def _pose(draw: st.DrawFn) -> np.ndarray:
    ang = draw(st.floats(-math.pi, math.pi))
    axis = draw(st.sampled_from([0, 1, 2]))
    c, s = math.cos(ang), math.sin(ang)
    rot = np.eye(3)
    i, j = [k for k in range(3) if k != axis]
    rot[i, i], rot[i, j], rot[j, i], rot[j, j] = c, -s, s, c
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = draw(st.tuples(coord, coord, coord))
    return pose


robots = st.one_of(
    st.sampled_from(["paper-4link", "paper-2link", "table1-1module", "snake-3module"]).map(snakeik.preset),
    paper_like_robot(),
    random_dh_robot(),
)

# ------------------------------------------------------------------------ checking


class CleanError(Exception):
    """Internal marker (never raised by the library)."""


def _names(msg: str, names: Iterable[str]) -> bool:
    low = msg.lower()
    return any(
        re.search(r"(?<![A-Za-z0-9_])" + re.escape(n.lower()) + r"(?![A-Za-z0-9_])", low) for n in names
    )


def guarded(fn: Callable[[], Any], names: Iterable[str]) -> tuple[bool, Any]:
    """Run ``fn`` with warnings as errors.

    Returns ``(True, value)``, or ``(False, exc)`` for a ValueError/TypeError whose
    message names one of ``names``.  Anything else fails the test.
    """
    names = list(names)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return True, fn()
        except (ValueError, TypeError) as exc:
            assert not isinstance(exc, np.linalg.LinAlgError), f"internal LinAlgError leaked: {exc!r}"
            assert type(exc).__module__.startswith(("snakeik", "builtins")), f"foreign error type {exc!r}"
            msg = str(exc)
            assert _names(msg, names), f"error message {msg!r} names none of {names}"
            return False, exc


def safe_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| along the last axis without overflow for huge finite inputs."""
    d = np.asarray(a, float) - np.asarray(b, float)
    with np.errstate(over="ignore", invalid="ignore"):
        s = np.max(np.abs(d), axis=-1, keepdims=True)
        s = np.where(s > 0, s, 1.0)
        return np.asarray(s[..., 0] * np.linalg.norm(d / s, axis=-1))


def check_ik(robot: Robot, targets: Any, res: Any) -> None:
    """The invariants of an IKResult for ``targets`` (docs/reliability.md)."""
    t = np.asarray(targets, dtype=float)
    shape = t.shape[:-1]
    assert res.q.shape == (*shape, robot.n), (res.q.shape, shape)
    assert res.error_mm.shape == shape and res.success.shape == shape and res.status.shape == shape
    for name in ("q", "tip", "error_mm"):
        arr = getattr(res, name)
        assert np.all(np.isfinite(arr)), f"non-finite {name}: {arr}"
    assert math.isfinite(res.tolerance_mm) and res.tolerance_mm >= 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tip = snakeik.fk(robot, res.q)
    reach = float(robot.reach) + float(np.abs(robot.base_pose[:3, 3]).max(initial=0.0))
    np.testing.assert_allclose(res.tip, tip, rtol=0, atol=TIP_ATOL_MM + 1e-12 * reach)
    want = safe_dist(tip, t)
    scale = np.maximum(np.abs(t).max(axis=-1, initial=0.0), reach)
    bad = np.abs(res.error_mm - want) > ERR_ATOL_MM + ERR_RTOL * scale
    assert not bad.any(), f"error_mm {res.error_mm[bad]} != |fk(q) - target| {want[bad]}"
    ok = np.asarray(res.success, bool)
    assert np.all(res.error_mm[ok] <= res.tolerance_mm), "success with error above tolerance"
    lim = np.asarray(robot.limits, float)
    qs = res.q[ok]
    inside = (qs >= lim[:, 0] - LIMIT_SLACK_RAD) & (qs <= lim[:, 1] + LIMIT_SLACK_RAD)
    assert inside.all(), f"success with q outside robot.limits: {qs[~inside.all(axis=-1)]}"
