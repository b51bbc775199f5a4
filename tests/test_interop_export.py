"""URDF/MJCF export (issue #12): three outside loaders agree with snakeik's FK.

yourdfpy, pinocchio and MuJoCo (``mj_kinematics``, site ``tip``) each load the exported
file; at random configurations (joint angles *and* stage position) the tip and every joint
origin, converted back from metres, equal ``snakeik.fk`` / ``fk_joints`` within 1e-9 mm.
CI runs 1,000 configurations per robot and loader; the ``slow`` variant (SNAKEIK_SLOW=1)
runs the issue's 10,000.
"""

from __future__ import annotations

import io
import logging
import math
import warnings
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import snakeik
from snakeik import Robot
from snakeik.cli import main as cli_main
from snakeik.model.actuator import ActuatorModel
from snakeik.model.interop import DEFAULT_EFFORT_NM, DEFAULT_POSITION_GAIN_NM_PER_RAD, UNBOUNDED_TRAVEL_M
from snakeik.model.mass import MassModel, link_inertials

TOL_MM = 1e-9
QUICK, FULL = 1_000, 10_000


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def custom_robot(seed: int = 12) -> Robot:
    """A random custom DH robot: d != 0, offsets, limits, non-identity base, a bounded stage."""
    rng = np.random.default_rng(seed)
    n = 5
    base = np.eye(4)
    base[:3, :3] = _rotation(rng)
    base[:3, 3] = rng.uniform(-40, 40, 3)
    lo = rng.uniform(-3.0, -0.5, n)
    return Robot(
        a=rng.uniform(5, 60, n),
        alpha=rng.uniform(-math.pi, math.pi, n),
        d=rng.uniform(-20, 20, n),
        theta_offset=rng.uniform(-math.pi, math.pi, n),
        limits=np.column_stack([lo, lo + rng.uniform(1.0, 3.0, n)]),
        base=base,
        insertion=15.0,
        insertion_limits=[-10.0, 120.0],
        name="custom-dh",
    )


#: The issue's robots: the paper's 2- and 4-link presets, the 4- and 6-module snakes with an
#: insertion, a random custom DH robot.  Stage positions are sampled in ``travel`` (mm).
ROBOTS = {
    "paper-2link": (snakeik.preset("paper-2link"), (-50.0, 50.0)),
    "paper-4link": (snakeik.preset("paper-4link"), (-50.0, 50.0)),
    "snake-4module": (snakeik.preset("snake-4module").with_insertion(40.0), (0.0, 300.0)),
    "snake-6module": (snakeik.preset("snake-6module").with_insertion(80.0), (0.0, 300.0)),
    "custom-dh": (custom_robot(), (-10.0, 120.0)),
}


def samples(
    robot: Robot, travel: tuple[float, float], count: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lim = robot.limits
    q = rng.uniform(lim[:, 0], lim[:, 1], (count, robot.n))
    s = rng.uniform(*travel, count)
    return q, s


def snakeik_points(robot: Robot, q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint origins (count, n + 1, 3) and tip frames (count, 4, 4) from snakeik, stage at ``s``."""
    pts = np.empty((len(s), robot.n + 1, 3))
    tips = np.empty((len(s), 4, 4))
    for k, (qk, sk) in enumerate(zip(q, s, strict=True)):
        r = robot.with_insertion(float(sk))
        pts[k] = snakeik.fk_joints(r, qk)
        tips[k] = snakeik.fk_frames(r, qk)[-1]
        assert np.allclose(tips[k][:3, 3], snakeik.fk(r, qk), rtol=0, atol=1e-12)
    return pts, tips


def _yourdfpy(
    text: str, robot: Robot, q: np.ndarray, s: np.ndarray, joints_every: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    u = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)
    assert u.actuated_joint_names == ["insertion"] + [f"joint{i + 1}" for i in range(robot.n)]
    pts = np.full((len(s), robot.n + 1, 3), np.nan)
    tips = np.empty((len(s), 4, 4))
    for k in range(len(s)):
        u.update_cfg(np.r_[s[k] / 1000.0, q[k]])
        tips[k] = u.get_transform("tip", "world")
        if k % joints_every:
            continue
        for i in range(robot.n):  # link i + 1's frame sits on joint i + 1: fk_joints[..., i, :]
            pts[k, i] = u.get_transform(f"link{i + 1}", "world")[:3, 3]
        pts[k, -1] = tips[k][:3, 3]
        # base_link (DH frame 0) is where joint 1 is
        assert np.abs(u.get_transform("base_link", "world")[:3, 3] - pts[k, 0]).max() < 1e-15
    return pts, tips


def _pinocchio(text: str, robot: Robot, q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    model = pin.buildModelFromXML(text)
    data = model.createData()
    assert model.nq == robot.n + 1
    ids = [model.getJointId(f"joint{i + 1}") for i in range(robot.n)]
    tip = model.getFrameId("tip")
    pts = np.empty((len(s), robot.n + 1, 3))
    tips = np.empty((len(s), 4, 4))
    for k in range(len(s)):
        pin.framesForwardKinematics(model, data, np.r_[s[k] / 1000.0, q[k]])
        tips[k] = data.oMf[tip].homogeneous
        for i, jid in enumerate(ids):
            pts[k, i] = data.oMi[jid].translation
        pts[k, -1] = tips[k][:3, 3]
    return pts, tips


def _mujoco(text: str, robot: Robot, q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = mujoco.MjModel.from_xml_string(text)
    d = mujoco.MjData(m)
    assert m.nq == robot.n + 1 and m.nu == robot.n + 1
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link{i + 1}") for i in range(robot.n)]
    assert site >= 0 and min(bodies) >= 0
    pts = np.empty((len(s), robot.n + 1, 3))
    tips = np.zeros((len(s), 4, 4))
    for k in range(len(s)):
        d.qpos[0] = s[k] / 1000.0
        d.qpos[1:] = q[k]
        mujoco.mj_kinematics(m, d)
        tips[k, :3, 3] = d.site_xpos[site]
        tips[k, :3, :3] = d.site_xmat[site].reshape(3, 3)
        tips[k, 3, 3] = 1.0
        pts[k, :-1] = d.xpos[bodies]
        pts[k, -1] = d.site_xpos[site]
    return pts, tips


LOADERS = {"yourdfpy": ("urdf", _yourdfpy), "pinocchio": ("urdf", _pinocchio), "mujoco": ("mjcf", _mujoco)}


def _check_loader(loader: str, name: str, count: int, joints_every: int = 1) -> None:
    """Tip at ``count`` configurations; joint origins at every ``joints_every``-th (yourdfpy is slow)."""
    robot, travel = ROBOTS[name]
    fmt, run = LOADERS[loader]
    text = robot.to_urdf() if fmt == "urdf" else robot.to_mjcf()
    q, s = samples(robot, travel, count, seed=zlib.crc32(f"{loader}/{name}".encode()))
    want_pts, want_tips = snakeik_points(robot, q, s)
    if loader == "yourdfpy":
        got_pts, got_tips = _yourdfpy(text, robot, q, s, joints_every)
    else:
        got_pts, got_tips = run(text, robot, q, s)
    checked = ~np.isnan(got_pts).any(axis=(1, 2))
    assert checked.sum() >= count // joints_every
    tip_err = np.abs(got_tips[:, :3, 3] * 1000.0 - want_tips[:, :3, 3]).max()
    joint_err = np.abs(got_pts[checked] * 1000.0 - want_pts[checked]).max()
    rot_err = np.abs(got_tips[:, :3, :3] - want_tips[:, :3, :3]).max()
    assert tip_err <= TOL_MM, f"{loader} {name}: tip off by {tip_err:.3g} mm"
    assert joint_err <= TOL_MM, f"{loader} {name}: joint origins off by {joint_err:.3g} mm"
    assert rot_err <= 1e-12, f"{loader} {name}: tip orientation off by {rot_err:.3g}"


@pytest.mark.parametrize("name", list(ROBOTS))
@pytest.mark.parametrize("loader", list(LOADERS))
def test_loader_fk_matches_snakeik(loader: str, name: str) -> None:
    # quick: 1,000 tips, joint origins at every 10th configuration through yourdfpy, all through the others
    _check_loader(loader, name, QUICK, joints_every=10 if loader == "yourdfpy" else 1)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ROBOTS))
@pytest.mark.parametrize("loader", list(LOADERS))
def test_loader_fk_matches_snakeik_10k(loader: str, name: str) -> None:
    _check_loader(loader, name, FULL)


# ------------------------------------------------------------------ file conventions
def test_urdf_names_units_and_header() -> None:
    robot = snakeik.preset("paper-4link")
    text = robot.to_urdf()
    assert "millimetres / 1000" in text.split("<robot", 1)[0]
    root = ET.fromstring(text)
    assert root.tag == "robot" and root.get("name") == "paper-4link"
    links = [el.get("name") for el in root.findall("link")]
    assert links == ["world", "base_link", "link1", "link2", "link3", "link4", "tip"]
    joints = {el.get("name"): el for el in root.findall("joint")}
    assert list(joints) == ["insertion", "joint1", "joint2", "joint3", "joint4", "tip_joint"]
    assert joints["insertion"].get("type") == "prismatic"
    assert joints["insertion"].find("axis").get("xyz") == "1 0 0"
    assert joints["tip_joint"].get("type") == "fixed"
    for i in range(1, 5):
        j = joints[f"joint{i}"]
        assert j.get("type") == "revolute"  # full turn: still revolute, never continuous
        lim = j.find("limit")
        assert float(lim.get("lower")) == -math.pi and float(lim.get("upper")) == math.pi
        assert float(lim.get("effort")) == DEFAULT_EFFORT_NM
    # metres: the 53.12 mm link is 0.05312 m to the next joint
    assert joints["joint3"].find("origin").get("xyz") == "0.05312 0 0"
    # unbounded stage travel is written as +-UNBOUNDED_TRAVEL_M
    lim = joints["insertion"].find("limit")
    assert (float(lim.get("lower")), float(lim.get("upper"))) == (-UNBOUNDED_TRAVEL_M, UNBOUNDED_TRAVEL_M)


def test_geometry_matches_safety_capsules() -> None:
    robot = snakeik.preset("paper-2link")
    root = ET.fromstring(robot.to_urdf())
    link2 = next(el for el in root.findall("link") if el.get("name") == "link2")
    cyl = link2.find("collision/geometry/cylinder")
    assert float(cyl.get("radius")) == 0.003 and float(cyl.get("length")) == pytest.approx(0.05312, abs=1e-15)
    assert len(link2.findall("collision/geometry/sphere")) == 2
    m = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "link2")
    assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
    assert m.geom_size[g][0] == pytest.approx(0.003, abs=1e-15)
    assert m.geom_size[g][1] * 2 == pytest.approx(0.05312, abs=1e-12)  # half length


def test_inertials_come_from_the_mass_model() -> None:
    robot = custom_robot()
    mass = MassModel(actuator_kg=0.02, tip_kg=0.005, carriage_kg=0.3)
    li = link_inertials(robot, mass)
    model = pin.buildModelFromXML(robot.to_urdf(mass=mass))
    masses = [model.inertias[model.getJointId(f"joint{i + 1}")].mass for i in range(robot.n)]
    assert np.allclose(masses, li.mass_kg, rtol=1e-14, atol=0)
    assert model.inertias[model.getJointId("insertion")].mass == pytest.approx(0.3, rel=1e-14)
    # the COM of each link, put in the world by snakeik's DH frame i, equals pinocchio's
    q = np.random.default_rng(1).uniform(-1, 1, robot.n)
    data = model.createData()
    pin.forwardKinematics(model, data, np.r_[robot.insertion / 1000.0, q])
    frames = snakeik.fk_frames(robot, q)
    for i in range(robot.n):
        jid = model.getJointId(f"joint{i + 1}")
        got = data.oMi[jid].act(model.inertias[jid].lever) * 1000.0
        want = frames[i + 1, :3, :3] @ li.com_mm[i] + frames[i + 1, :3, 3]
        assert np.abs(got - want).max() < 1e-9
        # inertia about the COM, world axes
        r_pin = data.oMi[jid].rotation
        got_i = r_pin @ model.inertias[jid].inertia @ r_pin.T * 1e6
        want_i = frames[i + 1, :3, :3] @ li.inertia_kg_mm2[i] @ frames[i + 1, :3, :3].T
        assert np.abs(got_i - want_i).max() < 1e-12 * max(1.0, np.abs(want_i).max())
    mj = mujoco.MjModel.from_xml_string(robot.to_mjcf(mass=mass))
    assert mj.body_mass[1:].sum() == pytest.approx(li.total_kg, rel=1e-12)


def test_actuator_figures_are_written() -> None:
    robot = snakeik.preset("paper-4link")
    act = ActuatorModel.default()
    root = ET.fromstring(robot.to_urdf(actuator=act))
    lim = root.find("joint[@name='joint2']/limit")
    assert float(lim.get("effort")) == act.effort_limit_nm
    assert float(lim.get("velocity")) == act.velocity_limit_rad_s
    m = mujoco.MjModel.from_xml_string(robot.to_mjcf(actuator=act))
    a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "joint2")
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "joint2")
    assert m.actuator_gainprm[a, 0] == pytest.approx(act.position_gain_nm_per_rad)
    assert m.actuator_biasprm[a, 2] == pytest.approx(-act.damping_nm_s_per_rad)
    assert m.actuator_forcerange[a].tolist() == [-act.effort_limit_nm, act.effort_limit_nm]
    assert m.dof_armature[m.jnt_dofadr[j]] == pytest.approx(act.reflected_inertia_kg_m2)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # default: the documented generic servo
    m0 = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    assert m0.actuator_gainprm[a, 0] == DEFAULT_POSITION_GAIN_NM_PER_RAD


def test_mjcf_world_is_snakeik_world_and_floor_is_below() -> None:
    robot = custom_robot()
    m = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)  # qpos0: insertion = robot.insertion (joint ref), q = 0
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    assert np.abs(d.site_xpos[site] * 1000 - snakeik.fk(robot, np.zeros(robot.n))).max() < TOL_MM
    assert d.qpos[0] == pytest.approx(robot.insertion / 1000.0)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    zmin = robot.base[2, 3] - robot.reach - 130.0 * abs(robot.base[2, 0])  # stage travel -10..120 mm
    assert d.geom_xpos[floor][2] * 1000 < zmin


def _hold(robot: Robot, actuator: object | None, seed: int) -> float:
    m = mujoco.MjModel.from_xml_string(robot.to_mjcf(gravity=False, actuator=actuator))
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    rng = np.random.default_rng(seed)
    lim = robot.limits
    q = rng.uniform(lim[:, 0] + 0.1 * (lim[:, 1] - lim[:, 0]), lim[:, 1] - 0.1 * (lim[:, 1] - lim[:, 0]))
    s = float(np.clip(robot.insertion + 10.0, *robot.insertion_limits))
    d.ctrl[0] = s / 1000.0
    d.ctrl[1:] = q
    for _ in range(round(3.0 / m.opt.timestep)):  # 3 s
        mujoco.mj_step(m, d)
    assert not any(w.number for w in d.warning), "MuJoCo warned while settling"
    mujoco.mj_kinematics(m, d)
    return float(np.linalg.norm(d.site_xpos[site] * 1000.0 - snakeik.fk(robot.with_insertion(s), q)))


@pytest.mark.parametrize("name", ["paper-4link", "snake-6module", "custom-dh"])
@pytest.mark.parametrize("with_actuator", [False, True])
def test_mjcf_holds_commanded_angles_without_gravity(name: str, with_actuator: bool) -> None:
    robot = ROBOTS[name][0]
    err = _hold(robot, ActuatorModel.default() if with_actuator else None, seed=3)
    assert err <= 1e-3, f"tip settled {err:.3g} mm from fk(q)"


# ------------------------------------------------------------------ the CLI checks
def _quiet(caplog: pytest.LogCaptureFixture) -> None:
    bad = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert bad == [], [r.getMessage() for r in bad]


def test_cli_export_urdf_loads_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    assert cli_main(["export", "paper-4link", "--format", "urdf"]) == 0
    text = capsys.readouterr().out
    ET.fromstring(text)  # well-formed
    out = tmp_path / "p4.urdf"
    out.write_text(text)
    caplog.set_level(logging.DEBUG)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        u = yourdfpy.URDF.load(str(out), build_scene_graph=True, load_meshes=False)
        assert u.validate() is True
    assert u._errors == []
    _quiet(caplog)
    assert pin.buildModelFromUrdf(str(out)).nq == 5


def test_cli_export_mjcf_loads_cleanly(tmp_path: Path) -> None:
    out = tmp_path / "p4.xml"
    assert cli_main(["export", "paper-4link", "--format", "mjcf", "--output", str(out)]) == 0
    ET.parse(out)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = mujoco.MjModel.from_xml_path(str(out))
    d = mujoco.MjData(m)
    d.ctrl[:] = 0.0
    for _ in range(500):
        mujoco.mj_step(m, d)
    assert not any(w.number for w in d.warning)
    assert m.opt.gravity[2] == pytest.approx(-9.80665)


def test_cli_export_options_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "snake.xml"  # .xml -> mjcf without --format
    code = cli_main(
        [
            "export",
            "snake-3module",
            "-o",
            str(out),
            "--no-gravity",
            "--actuator",
            "prototype",
            "--insertion",
            "25",
        ]
    )
    assert code == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.opt.gravity.tolist() == [0.0, 0.0, 0.0] and m.qpos0[0] == pytest.approx(0.025)
    act, mass = tmp_path / "act.toml", tmp_path / "mass.toml"
    act.write_text("rated_torque_nm = 0.01\n")
    mass.write_text("[mass]\nactuator_kg = 0.02\n")
    out = tmp_path / "p2.urdf"
    assert (
        cli_main(["export", "paper-2link", "-o", str(out), "--actuator", str(act), "--mass", str(mass)]) == 0
    )
    model = pin.buildModelFromUrdf(str(out))
    assert model.effortLimit[1] == pytest.approx(ActuatorModel(rated_torque_nm=0.01).effort_limit_nm)
    want = link_inertials(snakeik.preset("paper-2link"), MassModel(actuator_kg=0.02)).mass_kg[0]
    assert model.inertias[model.getJointId("joint1")].mass == pytest.approx(want, rel=1e-14)
    assert cli_main(["export", "nope"]) == 2
    assert "unknown robot preset" in capsys.readouterr().err
    assert cli_main(["export", "paper-2link", "--no-gravity"]) == 2
    assert "--no-gravity" in capsys.readouterr().err


def test_to_urdf_path_writes_atomically(tmp_path: Path) -> None:
    robot = snakeik.preset("paper-2link")
    p = tmp_path / "r.urdf"
    text = robot.to_urdf(p)
    assert p.read_text() == text
    with pytest.raises(OSError):
        robot.to_mjcf(tmp_path)  # a directory
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r.urdf"]


def test_bad_arguments_name_themselves() -> None:
    robot = snakeik.preset("paper-2link")
    with pytest.raises(TypeError, match="effort_limit_nm"):
        robot.to_urdf(actuator=object())
    with pytest.raises(TypeError, match="mass"):
        robot.to_urdf(mass={"actuator_kg": 1})
    with pytest.raises(ValueError, match="timestep"):
        robot.to_mjcf(timestep=-1.0)
    with pytest.raises(TypeError, match="gravity"):
        robot.to_mjcf(gravity="yes")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="link1 no mass"):
        Robot(a=[0.0, 10.0], alpha=[0.0, 0.0]).to_urdf(mass=MassModel(actuator_kg=0.0))


def test_any_robot_name_gives_well_formed_files(tmp_path: Path) -> None:
    robot = Robot(a=[10.0, 20.0], alpha=[0.5, -0.5], name="snake--\x00<&>\ud800-")
    for text in (robot.to_urdf(tmp_path / "r.urdf"), robot.to_mjcf(tmp_path / "r.xml")):
        ET.fromstring(text)
    assert ET.parse(tmp_path / "r.urdf").getroot().get("name") == "snake--?<&>?-"
    mujoco.MjModel.from_xml_path(str(tmp_path / "r.xml"))


@pytest.mark.parametrize("name", ["paper-4link", "snake-4module", "custom-dh"])
def test_mjcf_gravity_torques_match_snakeik_dynamics(name: str) -> None:
    # MuJoCo's bias force at rest on the exported model = snakeik.dynamics' gravity torques (the
    # same mass model, two implementations): the inertials are written in the right frames
    from snakeik.dynamics import gravity_torques

    robot = ROBOTS[name][0]
    mass = MassModel(actuator_kg=0.012, tip_kg=0.003)
    m = mujoco.MjModel.from_xml_string(robot.to_mjcf(mass=mass))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    for _ in range(50):
        q = rng.uniform(robot.limits[:, 0], robot.limits[:, 1])
        d.qpos[:] = np.r_[robot.insertion / 1000.0, q]
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        want = gravity_torques(robot, q, mass=mass)
        assert np.abs(d.qfrc_bias[1:] - want).max() <= 1e-12 * max(1.0, np.abs(want).max())
