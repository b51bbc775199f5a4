"""snakeik.dynamics: gravity torques and inverse dynamics against pinocchio (URDF) and MuJoCo (MJCF)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

import snakeik
from snakeik.dynamics import gravity_torques, inverse_dynamics, joint_loads, quintic_trajectory
from snakeik.model.actuator import ActuatorModel
from snakeik.model.mass import MassModel

G = (0.0, 0.0, -9806.65)
#: Relative agreement with pinocchio / MuJoCo (the issue's 1e-9), of the largest joint torque.
REL = 1e-9


def _custom() -> snakeik.Robot:
    """d != 0, offsets, a rotated and shifted base, an insertion stage, non-orthogonal twists."""
    c, s = math.cos(0.4), math.sin(0.4)
    base = [[c, 0, s, 12.0], [0, 1, 0, -7.0], [-s, 0, c, 30.0], [0, 0, 0, 1]]
    return snakeik.Robot(
        a=[11.0, 40.0, 9.0, 30.0, 5.0],
        alpha=[-math.pi / 2, 0.7, math.pi / 2, -1.1, 0.3],
        d=[2.0, -3.0, 4.5, 0.0, 6.0],
        theta_offset=[0.1, -0.2, 0.3, 0.0, 1.0],
        base=base,
        insertion=15.0,
        insertion_limits=[0.0, 100.0],
        name="custom",
    )


ROBOTS = {
    "paper-2link": snakeik.preset("paper-2link"),
    "paper-4link": snakeik.preset("paper-4link"),
    "snake-3module": snakeik.preset("snake-3module").with_insertion(20.0),
    "custom": _custom(),
}


def _pin_model(robot, mass=None):
    from snakeik.model.urdf import to_urdf

    model = pin.buildModelFromXML(to_urdf(robot, mass=mass))
    model.gravity.linear = np.array(G) / 1000.0
    idx = [model.idx_qs[model.getJointId(f"joint{k}")] for k in range(1, robot.n + 1)]
    ins = model.idx_qs[model.getJointId("insertion")]
    return model, model.createData(), np.array(idx), ins


def _pin_rnea(robot, q, qd, qdd, mass=None):
    model, data, idx, ins = _pin_model(robot, mass)
    out = np.empty_like(q)
    for i in range(q.shape[0]):
        qq = pin.neutral(model)
        qq[ins] = robot.insertion / 1000.0
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        qq[idx], v[idx], a[idx] = q[i], qd[i], qdd[i]
        out[i] = pin.rnea(model, data, qq, v, a)[idx]
    return out


def _close(ours, ref):
    scale = np.maximum(np.abs(ref).max(axis=-1, keepdims=True), 1e-12)
    return float((np.abs(ours - ref) / scale).max())


@pytest.mark.parametrize("name", ROBOTS)
def test_gravity_torques_match_pinocchio_rnea_on_the_urdf_at_1000_configs(name):
    robot = ROBOTS[name]
    q = np.random.default_rng(1).uniform(-math.pi, math.pi, (1000, robot.n))
    zero = np.zeros_like(q)
    ours = gravity_torques(robot, q, gravity_mm_s2=G)
    ref = _pin_rnea(robot, q, zero, zero)
    assert np.abs(ref).max() > 1e-4  # the check is not 0 == 0
    assert _close(ours, ref) < REL


@pytest.mark.parametrize("name", ["paper-4link", "custom"])
def test_inverse_dynamics_matches_pinocchio_along_a_trajectory(name):
    robot = ROBOTS[name]
    rng = np.random.default_rng(2)
    way = rng.uniform(-2.5, 2.5, (5, robot.n))
    traj = quintic_trajectory(
        way, velocity_limit_rad_s=2.0, acceleration_limit_rad_s2=20.0, samples_per_segment=40
    )
    ours = inverse_dynamics(robot, traj.q, traj.qd, traj.qdd, gravity_mm_s2=G)
    ref = _pin_rnea(robot, traj.q, traj.qd, traj.qdd)
    assert _close(ours, ref) < REL
    # random states, velocities and accelerations far from rest too
    q, qd, qdd = (rng.uniform(-3, 3, (300, robot.n)) for _ in range(3))
    assert _close(inverse_dynamics(robot, q, qd, qdd), _pin_rnea(robot, q, qd, qdd)) < REL


def _mj(robot, gravity=True):
    from snakeik.model.mjcf import to_mjcf

    m = mujoco.MjModel.from_xml_string(to_mjcf(robot, gravity=gravity))
    d = mujoco.MjData(m)
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"joint{k}") for k in range(1, robot.n + 1)]
    return m, d, np.array([m.jnt_qposadr[i] for i in ids]), np.array([m.jnt_dofadr[i] for i in ids])


@pytest.mark.parametrize("name", ROBOTS)
def test_gravity_torques_match_mujoco_bias_forces_on_the_mjcf(name):
    robot = ROBOTS[name]
    m, d, iq, iv = _mj(robot)
    q = np.random.default_rng(3).uniform(-math.pi, math.pi, (1000, robot.n))
    ref = np.empty_like(q)
    for i, row in enumerate(q):
        d.qpos[:] = m.qpos0
        d.qpos[iq] = row
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        ref[i] = d.qfrc_bias[iv]
    assert _close(gravity_torques(robot, q), ref) < REL


@pytest.mark.parametrize("name", ["paper-4link", "custom"])
def test_inverse_dynamics_matches_mujoco_rne(name):
    robot = ROBOTS[name]
    m, d, iq, iv = _mj(robot)
    rng = np.random.default_rng(4)
    q, qd, qdd = (rng.uniform(-3, 3, (300, robot.n)) for _ in range(3))
    ref = np.empty_like(q)
    res = np.zeros(m.nv)
    for i in range(q.shape[0]):
        d.qpos[:] = m.qpos0
        d.qpos[iq], d.qvel[:] = q[i], 0.0
        d.qvel[iv] = qd[i]
        mujoco.mj_forward(m, d)  # positions and velocities (it overwrites qacc: set it after)
        d.qacc[:] = 0.0
        d.qacc[iv] = qdd[i]
        mujoco.mj_rne(m, d, 1, res)
        ref[i] = res[iv]
    assert _close(inverse_dynamics(robot, q, qd, qdd), ref) < REL


def test_gravity_is_inverse_dynamics_at_rest_and_scales_with_mass_and_gravity():
    robot = ROBOTS["custom"]
    q = np.random.default_rng(5).uniform(-3, 3, (50, robot.n))
    g = gravity_torques(robot, q)
    assert np.allclose(inverse_dynamics(robot, q), g, rtol=0, atol=1e-15)
    assert np.allclose(
        gravity_torques(robot, q, gravity_mm_s2=[0, 0, -2 * 9806.65]), 2 * g, rtol=1e-12, atol=0
    )
    assert np.all(gravity_torques(robot, q, gravity_mm_s2=[0, 0, 0]) == 0)
    heavy = MassModel(tube_density_kg_m3=5400.0, actuator_kg=0.016, tip_kg=0.004)
    assert np.allclose(gravity_torques(robot, q, mass=heavy), 2 * g, rtol=1e-12, atol=1e-18)


def test_gravity_torque_is_the_gradient_of_potential_energy():
    # tau = dV/dq with V = -sum m_i g . c_i: central differences of an independent potential
    from snakeik.model.mass import link_inertials

    robot = ROBOTS["custom"]
    inert = link_inertials(robot)

    def potential(q):
        frames = snakeik.fk_frames(robot, q)
        com = np.einsum("...ij,...j->...i", frames[..., 1:, :3, :3], inert.com_mm) + frames[..., 1:, :3, 3]
        return -np.sum(inert.mass_kg * (com @ (np.array(G) * 1e-3))) * 1e-3

    q = np.array([0.3, -1.2, 0.5, 2.0, -0.7])
    h = 1e-6
    grad = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(robot.n)]
    assert np.allclose(gravity_torques(robot, q), grad, rtol=1e-6, atol=1e-12)


def test_reflected_rotor_inertia_adds_armature_times_acceleration():
    robot = ROBOTS["paper-4link"]
    act = ActuatorModel.default()
    rng = np.random.default_rng(6)
    q, qd, qdd = (rng.uniform(-2, 2, (20, 4)) for _ in range(3))
    diff = inverse_dynamics(robot, q, qd, qdd, actuator=act) - inverse_dynamics(robot, q, qd, qdd)
    assert np.allclose(diff, act.reflected_inertia_kg_m2 * qdd, rtol=1e-12, atol=1e-15)


@given(
    shape=st.sampled_from([(), (1,), (3,), (2, 3), (2, 1, 2)]),
    seed=st.integers(0, 2**31 - 1),
)
def test_batch_equals_loop(shape, seed):
    robot = ROBOTS["custom"]
    rng = np.random.default_rng(seed)
    q, qd, qdd = (rng.uniform(-3, 3, (*shape, robot.n)) for _ in range(3))
    batch = inverse_dynamics(robot, q, qd, qdd)
    grav = gravity_torques(robot, q)
    assert batch.shape == grav.shape == (*shape, robot.n)
    flat = [
        inverse_dynamics(robot, a, b, c)
        for a, b, c in zip(
            q.reshape(-1, robot.n), qd.reshape(-1, robot.n), qdd.reshape(-1, robot.n), strict=True
        )
    ]
    assert np.allclose(batch.reshape(-1, robot.n), flat, rtol=1e-12, atol=1e-15)
    assert np.allclose(
        grav.reshape(-1, robot.n),
        [gravity_torques(robot, a) for a in q.reshape(-1, robot.n)],
        rtol=1e-12,
        atol=1e-15,
    )


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda r: gravity_torques(r, [0.0, 0.0]), "q"),
        (lambda r: gravity_torques(r, [0.0, np.nan, 0, 0]), "q"),
        (lambda r: gravity_torques(r, [0.0] * 4, gravity_mm_s2=[0, 0]), "gravity_mm_s2"),
        (lambda r: gravity_torques(r, [0.0] * 4, gravity_mm_s2=[0, 0, np.inf]), "gravity_mm_s2"),
        (lambda r: inverse_dynamics(r, [0.0] * 4, qd=[0.0] * 3), "qd"),
        (lambda r: inverse_dynamics(r, [0.0] * 4, qdd=[[0.0] * 4, [np.nan] * 4]), "qdd"),
        (lambda r: joint_loads([np.inf]), "output_torque_nm"),
    ],
)
def test_bad_input_names_the_argument(call, match):
    with pytest.raises(ValueError, match=match):
        call(ROBOTS["paper-4link"])


def test_not_a_robot_is_a_type_error():
    with pytest.raises(TypeError, match="robot"):
        gravity_torques("paper-4link", [0.0] * 4)  # type: ignore[arg-type]
