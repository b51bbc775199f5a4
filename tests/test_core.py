"""The compiled core (snakeik._core) as bound: shapes guarded, batch == its rows, threads change nothing,
the committed type stub current, and forward kinematics against an independent formulation."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import snakeik
from snakeik import _core
from snakeik.model.native import core_chain

ROOT = Path(__file__).resolve().parents[1]


def _poe_tip(robot: snakeik.Robot, q: np.ndarray) -> np.ndarray:
    """Tip by the product of 4x4 DH matrices built one by one (an independent second formulation)."""
    T = np.array(robot.base_pose, dtype=float)
    for i in range(robot.n):
        th = q[i] + robot.theta_offset[i]
        ct, st = math.cos(th), math.sin(th)
        ca, sa = math.cos(robot.alpha[i]), math.sin(robot.alpha[i])
        A = np.array(
            [
                [ct, -st * ca, st * sa, robot.a[i] * ct],
                [st, ct * ca, -ct * sa, robot.a[i] * st],
                [0.0, sa, ca, robot.d[i]],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        T = T @ A
    return T[:3, 3]


ROBOTS = {
    "paper-4link": snakeik.preset("paper-4link"),
    "snake-4module": snakeik.preset("snake-4module"),
    "offsets+base": snakeik.Robot(
        a=[11.0, 53.12, 7.0],
        alpha=[-math.pi / 2, 0.3, 1.1],
        d=[0.5, -2.0, 3.0],
        theta_offset=[0.1, -0.2, 0.3],
        base=[[0, -1, 0, 5], [1, 0, 0, -2], [0, 0, 1, 7], [0, 0, 0, 1]],
        insertion=12.5,
        insertion_limits=[0.0, 100.0],
    ),
}


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_fk_matches_product_of_matrices(name: str) -> None:
    robot = ROBOTS[name]
    q = np.random.default_rng(1).uniform(-math.pi, math.pi, (200, robot.n))
    tips = snakeik.fk(robot, q)
    want = np.array([_poe_tip(robot, row) for row in q])
    # ~n rounding steps of |p| ~ 1e3 mm each: 1e-9 mm is ~1e4 ulps of margin
    np.testing.assert_allclose(tips, want, atol=1e-9, rtol=0)


@pytest.mark.parametrize("fn", ["fk_tip", "fk_points", "fk_frames", "jacobian"])
def test_batch_equals_rows_and_threads_change_nothing(fn: str) -> None:
    robot = ROBOTS["snake-4module"]
    chain = core_chain(robot)
    q = np.random.default_rng(2).uniform(-3, 3, (5000, robot.n))
    f = getattr(_core, fn)
    one = f(chain, q, threads=1)
    # the same compiled function on the same inputs: bit for bit, whatever the split over threads
    assert np.array_equal(one, f(chain, q, threads=2))
    assert np.array_equal(one, f(chain, q, threads=0))
    for i in (0, 1, 2499, 4999):
        assert np.array_equal(one[i], f(chain, q[i : i + 1])[0])


def test_shapes_are_guarded() -> None:
    chain = core_chain(ROBOTS["paper-4link"])
    with pytest.raises(ValueError, match="q must have 4 columns, got 3"):
        _core.fk_tip(chain, np.zeros((2, 3)))
    with pytest.raises(TypeError):
        _core.fk_tip(chain, np.zeros(4))  # 1-D: the Python layer reshapes, the core takes (N, n) only
    assert _core.fk_tip(chain, np.zeros((0, 4))).shape == (0, 3)


def test_python_api_reshapes_and_validates() -> None:
    robot = ROBOTS["paper-4link"]
    q = np.zeros((2, 3, 4))
    assert snakeik.fk(robot, q).shape == (2, 3, 3)
    assert snakeik.fk_joints(robot, q).shape == (2, 3, 5, 3)
    assert snakeik.fk_frames(robot, q).shape == (2, 3, 5, 4, 4)
    assert snakeik.jacobian(robot, q).shape == (2, 3, 3, 4)
    with pytest.raises(ValueError, match="q"):
        snakeik.fk(robot, [0.0, float("nan"), 0.0, 0.0])


def test_committed_stub_is_current(tmp_path: Path) -> None:
    pytest.importorskip("nanobind.stubgen")
    out = tmp_path / "_core.pyi"
    subprocess.run(
        [sys.executable, "-m", "nanobind.stubgen", "-q", "-m", "snakeik._core", "-o", str(out)],
        check=True,
        capture_output=True,
    )
    committed = (ROOT / "src" / "snakeik" / "_core.pyi").read_text(encoding="utf-8")
    assert out.read_text(encoding="utf-8") == committed, (
        "src/snakeik/_core.pyi is stale: python -m nanobind.stubgen -m snakeik._core -o src/snakeik/_core.pyi"
    )
