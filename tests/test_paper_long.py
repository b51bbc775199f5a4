"""The paper's virtual-point method extended to 2m-link lead modules (snakeik.ik.virtual_points.modules).

The extension must reduce to the printed 4-link method for m = 2 (checked to rounding, 1e-12 rad, against
the four-link code, which tests/test_paper_method.py pins to the paper's Tables 2-3), use
n - 1 virtual points for n links, and report its error honestly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from agreement import Q_RAD, TIP_MM, angle_gap

import snakeik
from snakeik.ik.virtual_points import construction as vp
from snakeik.ik.virtual_points.modules import solve_modules
from snakeik.ik.virtual_points.solver import _solve_four_link, unsupported_reason

LONG = ("snake-3module", "snake-4module", "snake-6module")


@pytest.mark.parametrize("base_angle", ["eq4", "eq17"])
@pytest.mark.parametrize("correction", [True, False])
def test_two_modules_reduce_to_the_printed_four_link_method(base_angle: str, correction: bool) -> None:
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(0)
    p = snakeik.fk(robot, rng.uniform(-3.0, 3.0, (3000, 4)))
    four = _solve_four_link(
        robot, p, lv=64.12, vp_m="eq8-9", base_angle=base_angle, bisector_height=None, correction=correction
    )
    gen = solve_modules(robot, p, lv=64.12, base_angle=base_angle, correction=correction)
    assert np.abs(four.q - gen.q).max() <= 1e-12
    assert np.abs(four.extras["vp_m"] - gen.extras["vp_module"][:, 0]).max() <= 1e-9
    assert np.abs(four.extras["vp_m_geometric"] - gen.extras["vp_module_geometric"][:, 0]).max() <= 1e-9
    assert np.abs(four.extras["vp_c1"] - gen.extras["vp_connecting"][:, 0]).max() <= 1e-9
    assert np.abs(four.extras["vp_c2"] - gen.extras["vp_connecting"][:, 1]).max() <= 1e-9


def test_equal_chord_arc_closes_on_the_target() -> None:
    rng = np.random.default_rng(1)
    for m in (2, 3, 4, 6):
        lv = 64.12
        tp = rng.normal(size=(500, 3))
        tp *= rng.uniform(1.0, m * lv - 1.0, 500)[:, None] / np.linalg.norm(tp, axis=1, keepdims=True)
        beta = vp.equal_chord_angle(np.linalg.norm(tp, axis=1), lv, m)
        ratio = np.sin(m * beta / 2) / np.sin(beta / 2)
        np.testing.assert_allclose(ratio * lv, np.linalg.norm(tp, axis=1), rtol=1e-9)
        # horizontal targets: Eqs. 8-9 are then a plain rotation, so the chords are exact
        flat = tp.copy()
        flat[:, 2] = 0.0
        beta = vp.equal_chord_angle(np.linalg.norm(flat, axis=1), lv, m)
        pts = np.concatenate(
            [np.zeros((500, 1, 3)), vp.module_end_vps(flat, beta, lv, m), flat[:, None]], axis=1
        )
        chords = np.linalg.norm(np.diff(pts, axis=1), axis=-1)
        np.testing.assert_allclose(chords, lv, rtol=1e-9)


@pytest.mark.parametrize("name", LONG)
def test_n_minus_one_virtual_points_and_honest_errors(name: str) -> None:
    robot = snakeik.preset(name)
    m = robot.n // 2
    rng = np.random.default_rng(2)
    q = rng.uniform(-math.pi, math.pi, (1500, robot.n))
    p = snakeik.fk(robot, q)
    res = snakeik.solve(robot, p, method="paper")
    vc, vm = res.extras["vp_connecting"], res.extras["vp_module"]
    assert vc.shape == (1500, m, 3) and vm.shape == (1500, m - 1, 3)  # m + (m - 1) = n - 1 points
    joints = snakeik.fk_joints(robot, res.extras["q_uncorrected"])
    np.testing.assert_allclose(vm, joints[:, 2:-1:2], atol=1e-9)  # module ends: Eq. 14 by FK
    np.testing.assert_allclose(vc[:, 0], joints[:, 1], atol=1e-9)  # VP_C1 is joint 2's origin
    err = np.linalg.norm(snakeik.fk(robot, res.q) - p, axis=-1)
    np.testing.assert_allclose(res.error_mm, err, atol=1e-9)
    ok = res.status == snakeik.Status.REACHED
    assert np.array_equal(ok, err <= 1.0)
    assert ((res.status == snakeik.Status.APPROXIMATE) == ~ok).all()


@pytest.mark.parametrize("name", LONG)
def test_horizontal_planar_postures_are_exact(name: str) -> None:
    # As for four links: all even joints 0 keeps the snake in the horizontal plane, where
    # every virtual point lies in its link's plane and the construction is exact.
    robot = snakeik.preset(name)
    q = np.random.default_rng(3).uniform(-3.0, 3.0, (1000, robot.n))
    q[:, 1::2] = 0.0
    res = snakeik.solve(robot, snakeik.fk(robot, q), method="paper")
    assert res.error_mm.max() <= 1e-9


def test_degenerate_targets_never_nan() -> None:
    robot = snakeik.preset("snake-4module")
    targets = [[0, 0, 0], [0, 0, 50], [1e9, 0, 0], [11, 0, 0], [0, 0, -300], [1e300, 1e300, 0]]
    res = snakeik.solve(robot, targets, method="paper")
    assert np.isfinite(res.q).all() and np.isfinite(res.error_mm).all()


def test_refusals_and_four_link_only_options() -> None:
    assert unsupported_reason(snakeik.preset("snake-3module")) is None
    assert unsupported_reason(snakeik.preset("table1-3module")) is None
    odd = snakeik.Robot(a=[11, 53.12, 11], alpha=[-math.pi / 2, math.pi / 2, -math.pi / 2])
    assert "2m links" in str(unsupported_reason(odd))
    mixed = snakeik.Robot(a=[11, 53.12, 11, 53.12, 11, 40.0], alpha=[-math.pi / 2, math.pi / 2] * 3)
    assert "identical modules" in str(unsupported_reason(mixed))
    robot = snakeik.preset("snake-3module")
    with pytest.raises(ValueError, match="four-link module only"):
        snakeik.solve(robot, [100.0, 0, 0], method="paper", vp_m="eq5-7")
    with pytest.raises(ValueError, match="four-link module only"):
        snakeik.solve(robot, [100.0, 0, 0], method="paper", bisector_height=10.0)
    res = snakeik.solve(robot, [100.0, 20.0, 5.0], method="paper", base_angle="eq17", lv=70.0)
    assert np.isfinite(res.q).all()


def test_batch_equals_loop() -> None:
    robot = snakeik.preset("snake-3module")
    p = snakeik.fk(robot, np.random.default_rng(4).uniform(-3, 3, (50, 6)))
    batch = snakeik.solve(robot, p, method="paper")
    for i in range(50):
        one = snakeik.solve(robot, p[i], method="paper")
        # one target and a batch run the same numpy code on arrays of other lengths, which
        # numpy may give to other SIMD kernels: equal to rounding (tests/agreement.py)
        assert angle_gap(one.q, batch.q[i]) <= Q_RAD
        assert abs(float(one.error_mm) - float(batch.error_mm[i])) <= TIP_MM
