"""The actuator model, motor loads, torque maps and timed trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import snakeik
from snakeik.dynamics import gravity_torques, joint_grid, joint_loads, quintic_trajectory, torque_map
from snakeik.model.actuator import ActuatorModel


def test_default_actuator_is_the_papers_train_with_documented_figures():
    a = ActuatorModel.default()
    assert a.reduction == 1250.0  # 2:1 bevel x 625:1 (the paper)
    assert a.effort_limit_nm == pytest.approx(0.6 * 1250 * 5e-3)
    assert a.velocity_limit_rad_s == pytest.approx(10_000 * 2 * math.pi / 60 / 1250)
    assert a.reflected_inertia_kg_m2 == pytest.approx(1e-7 * 1250**2)
    assert a.position_gain_nm_per_rad == pytest.approx(2e-4 * 1250**2)
    assert a.damping_nm_s_per_rad == pytest.approx(1e-5 * 1250**2)
    assert a.acceleration_limit_rad_s2 == pytest.approx(5e-3 / (1e-7 * 1250))
    assert 0.25 <= a.backlash_deg <= 1.0  # the range for small bevel/planetary trains
    assert a.output_resolution_rad == pytest.approx(2 * math.pi / (4096 * 1250))
    ideal = ActuatorModel.ideal()
    assert ideal.backlash_rad == 0 and ideal.output_resolution_rad == 0
    q = np.array([0.1234567, -2.0])
    assert np.array_equal(ideal.quantise(q), q)
    step = a.output_resolution_rad
    assert np.allclose(a.quantise(q) / step, np.round(a.quantise(q) / step), atol=1e-6)
    assert np.abs(a.quantise(q) - q).max() <= step / 2 + 1e-15


def test_actuator_loads_from_toml_and_json(tmp_path):
    p = tmp_path / "drive.toml"
    p.write_text("backlash_deg = 0.25\nencoder_counts_per_turn = 2048\n[extra]\n", encoding="utf-8")
    with pytest.raises(ValueError, match="unknown actuator field"):
        ActuatorModel.load(p)
    p.write_text("backlash_deg = 0.25\nencoder_counts_per_turn = 2048\n", encoding="utf-8")
    a = ActuatorModel.load(p)
    assert a.backlash_deg == 0.25 and a.encoder_counts_per_turn == 2048 and a.reduction == 1250
    j = tmp_path / "drive.json"
    j.write_text('{"actuator": {"efficiency": 0.8}}', encoding="utf-8")
    assert ActuatorModel.load(j).efficiency == 0.8
    assert ActuatorModel.from_mapping(a.to_mapping()) == a


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"efficiency": 1.5}, ValueError, "efficiency"),
        ({"efficiency": 0.0}, ValueError, "efficiency"),
        ({"rated_torque_nm": -1.0}, ValueError, "rated_torque_nm"),
        ({"backlash_deg": float("nan")}, ValueError, "backlash_deg"),
        ({"encoder_counts_per_turn": 1.5}, TypeError, "encoder_counts_per_turn"),
        ({"encoder_counts_per_turn": -3}, ValueError, "encoder_counts_per_turn"),
        ({"gearhead_ratio": "x"}, TypeError, "gearhead_ratio"),
        ({"kp_motor_nm_per_rad": True}, TypeError, "kp_motor_nm_per_rad"),
    ],
)
def test_bad_actuator_fields_are_named(kwargs, error, match):
    with pytest.raises(error, match=match):
        ActuatorModel(**kwargs)


def test_joint_loads_go_through_the_reduction_and_the_rotor():
    a = ActuatorModel.default()
    tau = np.array([[0.375, -0.75, 0.0]])
    loads = joint_loads(tau, a)
    assert np.allclose(loads.motor_torque_nm, tau / (1250 * 0.6))
    assert np.allclose(loads.motor_current_a, loads.motor_torque_nm / 0.01)
    assert np.allclose(loads.utilisation, np.abs(tau) / a.effort_limit_nm)
    assert loads.within_rating.all()
    qdd = np.array([[1.0, 0.0, -2.0]])
    with_rotor = joint_loads(tau, a, qdd=qdd)
    assert np.allclose(with_rotor.motor_torque_nm - loads.motor_torque_nm, 1e-7 * 1250 * qdd)


def test_torque_map_is_the_brute_force_maximum():
    robot = snakeik.preset("paper-4link")
    q = joint_grid(robot, 7)
    assert q.shape == (7**4, 4)
    assert np.all(q >= -math.pi) and np.all(q < math.pi)  # a full turn without its duplicate end
    m = torque_map(robot, q)
    tau = np.abs(gravity_torques(robot, q))
    assert np.array_equal(m.max_abs_nm, tau.max(axis=0))
    assert np.allclose(m.rms_nm, np.sqrt((tau**2).mean(axis=0)))
    for j in range(4):
        # one configuration against a row of the 2,401: the same numpy code on arrays of other
        # lengths, which numpy may give to other SIMD kernels (tests/agreement.py), so equal to
        # rounding of the few dozen products and sums of the RNEA, not bit for bit
        one = np.abs(gravity_torques(robot, m.q_at_max[j]))[j]
        assert one == pytest.approx(m.max_abs_nm[j], rel=1e-12, abs=1e-15)
    assert m.max_abs_nm[0] == 0.0  # joint 1 turns about the vertical: gravity has no moment on it
    with pytest.raises(ValueError, match="per_joint"):
        joint_grid(robot, 10_000)


@given(
    k=st.integers(2, 5),
    n=st.integers(1, 4),
    seed=st.integers(0, 2**31 - 1),
    vel=st.floats(0.1, 5.0),
    acc=st.floats(0.5, 50.0),
)
def test_quintic_trajectory_respects_limits_and_its_derivatives(k, n, seed, vel, acc):
    way = np.random.default_rng(seed).uniform(-3, 3, (k, n))
    tr = quintic_trajectory(
        way, velocity_limit_rad_s=vel, acceleration_limit_rad_s2=acc, samples_per_segment=200
    )
    assert np.all(np.diff(tr.t) >= 0)
    assert np.allclose(tr.q[0], way[0]) and np.allclose(tr.q[-1], way[-1])
    assert np.abs(tr.qd).max() <= vel * (1 + 1e-9)
    assert np.abs(tr.qdd).max() <= acc * (1 + 1e-9)
    # qd is the time derivative of q (trapezoid rule within each segment)
    for s in range(k - 1):
        sel = tr.segment == s
        t, q, qd = tr.t[sel], tr.q[sel], tr.qd[sel]
        integral = np.concatenate(
            [np.zeros((1, n)), np.cumsum(0.5 * (qd[1:] + qd[:-1]) * np.diff(t)[:, None], axis=0)]
        )
        assert np.allclose(q - q[0], integral, atol=1e-3 * max(1.0, np.abs(way).max()))


_FIELDS = [f for f in ActuatorModel.__dataclass_fields__ if f != "encoder_counts_per_turn"]


@given(
    values=st.fixed_dictionaries(
        {},
        optional={f: st.floats(1e-6, 1e3) for f in _FIELDS if f != "efficiency"}
        | {"efficiency": st.floats(0.01, 1.0), "encoder_counts_per_turn": st.integers(0, 1 << 20)},
    )
)
def test_actuator_mapping_round_trip(values):
    a = ActuatorModel(**values)
    assert ActuatorModel.from_mapping(a.to_mapping()) == a
    assert a.effort_limit_nm == pytest.approx(a.efficiency * a.reduction * a.rated_torque_nm)


@given(
    field=st.sampled_from(_FIELDS), bad=st.sampled_from([float("nan"), float("inf"), -1.0, "1", None, True])
)
def test_actuator_rejects_bad_values_naming_the_field(field, bad):
    with pytest.raises((ValueError, TypeError), match=field):
        ActuatorModel(**{field: bad})
