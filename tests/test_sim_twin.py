"""The MuJoCo twin: kinematics, ideal settling, gravity, backlash, quantisation, rendering."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import snakeik
from snakeik.dynamics import gravity_torques
from snakeik.model.actuator import ActuatorModel
from snakeik.paper.experiments.fig10 import fig10_postures
from snakeik.sim.render import render_postures
from snakeik.sim.twin import Twin

ROBOT = snakeik.preset("paper-4link")


def _custom() -> snakeik.Robot:
    c, s = math.cos(0.4), math.sin(0.4)
    return snakeik.Robot(
        a=[11.0, 40.0, 9.0, 30.0],
        alpha=[-math.pi / 2, 0.7, math.pi / 2, -1.1],
        d=[2.0, -3.0, 4.5, 0.0],
        theta_offset=[0.1, -0.2, 0.3, 0.0],
        base=[[c, 0, s, 12.0], [0, 1, 0, -7.0], [-s, 0, c, 30.0], [0, 0, 0, 1]],
        insertion=15.0,
        insertion_limits=[0.0, 100.0],
    )


@pytest.fixture(scope="module")
def twin():
    return Twin(ROBOT)


@pytest.mark.parametrize("robot", [ROBOT, _custom()], ids=["paper-4link", "custom"])
def test_tip_site_is_fk_at_10000_random_configurations(robot):
    tw = Twin(robot)  # with the backlash hinges (at 0) and the insertion stage held
    q = np.random.default_rng(0).uniform(-math.pi, math.pi, (10_000, robot.n))
    err = np.linalg.norm(tw.tips_mm(q) - snakeik.fk(robot, q), axis=-1)
    assert err.max() < 1e-9


@pytest.mark.parametrize("method", ["paper", "exact"])
def test_ideal_drive_settles_on_the_ik_answer_for_the_four_fig10_postures(method):
    labels, targets, q = fig10_postures(method)
    tw = Twin(ROBOT, actuator=ActuatorModel.ideal(), gravity_mm_s2=[0, 0, 0])
    for i in range(len(labels)):
        # from the default posture (straight), as on the prototype
        res = tw.settle(q[i], q_start=np.zeros(4), duration_s=3.0)
        assert np.linalg.norm(res.tip_mm - snakeik.fk(ROBOT, q[i])) < 1e-3, labels[i]
        if method == "exact":  # the exact IK's answer is the target itself
            assert np.linalg.norm(res.tip_mm - targets[i]) < 1e-3, labels[i]


def test_bias_forces_are_the_gravity_torques_for_any_gravity_direction():
    q = np.random.default_rng(1).uniform(-3, 3, (300, 4))
    for g in ([0, 0, -9806.65], [-9806.65, 0, 0], [1000.0, -2000.0, 3000.0]):
        tw = Twin(ROBOT, gravity_mm_s2=g)
        ref = gravity_torques(ROBOT, q, gravity_mm_s2=g)
        assert np.abs(tw.bias_torques(q) - ref).max() <= 1e-9 * np.abs(ref).max()


def test_inverse_torques_are_snakeiks_inverse_dynamics(twin):
    from snakeik.dynamics import inverse_dynamics

    rng = np.random.default_rng(2)
    q, qd, qdd = (rng.uniform(-2, 2, (50, 4)) for _ in range(3))
    ref = inverse_dynamics(ROBOT, q, qd, qdd)
    assert np.abs(twin.inverse_torques(q, qd, qdd) - ref).max() <= 1e-9 * np.abs(ref).max()


def test_gravity_pulls_each_link_onto_a_flank_and_the_drive_sags_by_tau_over_k():
    act = ActuatorModel(encoder_counts_per_turn=0)  # backlash, no quantisation
    tw = Twin(ROBOT, actuator=act)
    q = np.array([0.4, 0.9, -0.6, 0.8])
    phase = np.array([0.6, -0.3, 0.2, -0.9])
    res = tw.settle(q, backlash_phase=phase, duration_s=1.5)
    half = 0.5 * act.backlash_rad
    # joint 1 turns about the vertical: no gravity moment, the link stays where it was
    assert res.q_backlash[0] == pytest.approx(phase[0] * half, abs=1e-6)
    # the other links fall onto the flank gravity pushes them to (holding torque < 0: towards +q)
    tau = gravity_torques(ROBOT, res.q_link)
    for j in (1, 2, 3):
        assert res.q_backlash[j] == pytest.approx(-np.sign(tau[j]) * half, rel=1e-3)
    # and the drive itself deflects by tau / K (PD without integral action)
    assert np.allclose(res.q_motor - q, -tau / act.position_gain_nm_per_rad, rtol=0.02, atol=1e-8)
    assert res.speed_rad_s < 1e-4


def test_quantised_drive_stops_within_a_count_without_gravity():
    act = ActuatorModel(backlash_deg=0.0, encoder_counts_per_turn=16)  # coarse on purpose
    tw = Twin(ROBOT, actuator=act, gravity_mm_s2=[0, 0, 0])
    q = np.array([0.3, -0.2, 0.5, 0.1])
    res = tw.settle(q, q_start=q + 0.01, duration_s=1.0)
    err = np.abs(res.q_motor - q)
    assert np.all(err <= act.output_resolution_rad * 0.5 + 1e-9)
    assert err.max() > 0  # and it does not land exactly: quantisation is modelled


def test_rendering_falls_back_and_says_so(twin):
    bad = render_postures(twin.xml, np.zeros((1, twin.model.nq)), backends=("no-such-backend",), timeout_s=60)
    assert bad.images is None and bad.backend is None
    assert "matplotlib fallback" in bad.note and "no-such-backend" in bad.note
    good = render_postures(twin.xml, twin.qpos(np.zeros((2, 4))), width=64, height=48)
    if good.backend is not None:  # EGL or OSMesa present (both are on the development machine)
        assert good.images.shape == (2, 48, 64, 3) and good.images.std() > 0
    else:
        assert "fallback" in good.note


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"gravity_mm_s2": [0, 0]}, ValueError, "gravity_mm_s2"),
        ({"timestep_s": 0.0}, ValueError, "timestep_s"),
        ({"timestep_s": 3e-4, "control_period_s": 1e-3}, ValueError, "control_period_s"),
        ({"actuator": "x"}, TypeError, "actuator"),
    ],
)
def test_bad_twin_arguments_are_named(kwargs, error, match):
    with pytest.raises(error, match=match):
        Twin(ROBOT, **kwargs)


def test_bad_settle_arguments_are_named(twin):
    with pytest.raises(ValueError, match="backlash_phase"):
        twin.settle(np.zeros(4), backlash_phase=[2.0, 0, 0, 0])
    with pytest.raises(ValueError, match="q_cmd"):
        twin.settle(np.zeros(3))
    with pytest.raises(ValueError, match="duration_s"):
        twin.settle(np.zeros(4), duration_s=-1.0)


def test_qpos_places_the_joints_where_fk_says(twin):
    q = np.random.default_rng(9).uniform(-3, 3, (5, 4))
    full = twin.qpos(q)
    assert full.shape == (5, twin.model.nq)
    for row, qi in zip(full, q, strict=True):
        twin.data.qpos[:] = row
        mujoco.mj_kinematics(twin.model, twin.data)
        assert np.linalg.norm(twin.tip_mm() - snakeik.fk(ROBOT, qi)) < 1e-9
