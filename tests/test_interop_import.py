"""URDF import (issue #12): non-DH chains, malformed files, round trips and fuzz.

A hand-written URDF whose joints are not in DH form (non-zero rpy on every joint, axes not
along z, fixed joints in between, a side branch, an insertion stage) imports and matches its
own FK through yourdfpy (and pinocchio) within 1e-9 mm: 1,000 configurations in CI, 10,000
in the ``slow`` variant.  Malformed files raise a one-line ``ValueError`` naming the element;
garbage never raises anything else.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from fuzz_strategies import PROFILE, examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import snakeik
from snakeik import Robot
from snakeik.cli import main as cli_main
from snakeik.model import from_urdf

TOL_MM = 1e-9

#: Not DH: every joint has a non-zero rpy, no axis is along z, unit and non-unit axes, fixed
#: joints inside the chain, a continuous joint, a side branch (camera), a mount before the
#: stage; the stage axis (y of its frame) is perpendicular to joint 1's axis.
HAND_URDF = """<?xml version="1.0"?>
<robot name="hand-written">
  <link name="world"/>
  <link name="mount"/>
  <link name="carriage"/>
  <link name="l1"/><link name="l2"/><link name="bracket"/><link name="l3"/>
  <link name="l4"/><link name="l5"/><link name="l6"/><link name="tool"/><link name="camera"/>
  <joint name="mount_joint" type="fixed">
    <parent link="world"/><child link="mount"/>
    <origin xyz="0.1 0.2 0.05" rpy="0.1 -0.2 0.3"/>
  </joint>
  <joint name="stage" type="prismatic">
    <parent link="mount"/><child link="carriage"/>
    <origin xyz="0.01 -0.02 0.03" rpy="0.3 -0.2 0.7"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="0.12" effort="50" velocity="0.05"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="carriage"/><child link="l1"/>
    <origin xyz="0.004 0.003 -0.002" rpy="0 0.7 0"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-2.0" upper="2.5" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.012 -0.004 0.021" rpy="0.4 -0.3 1.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="bracket_joint" type="fixed">
    <parent link="l2"/><child link="bracket"/>
    <origin xyz="0.005 0.002 -0.003" rpy="-0.2 0.5 0.1"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="bracket"/><child link="l3"/>
    <origin xyz="0.030 0.010 0.001" rpy="1.2 0.3 -0.6"/>
    <axis xyz="0.3 -0.5 0.81"/>
    <limit lower="-3.0" upper="1.0" effort="1" velocity="1"/>
  </joint>
  <joint name="camera_joint" type="fixed">
    <parent link="l3"/><child link="camera"/>
    <origin xyz="0.01 0 0" rpy="0.5 0.5 0.5"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0 0.025 0.005" rpy="-0.7 0.2 0.9"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <joint name="j5" type="revolute">
    <parent link="l4"/><child link="l5"/>
    <origin xyz="0.018 0 0.011" rpy="0.25 -1.1 0.35"/>
    <axis xyz="0 0.6 -0.8"/>
    <limit lower="-2.2" upper="2.2" effort="1" velocity="1"/>
  </joint>
  <joint name="j6" type="revolute">
    <parent link="l5"/><child link="l6"/>
    <origin xyz="0.009 0.014 -0.02" rpy="2.0 0.1 -2.5"/>
    <axis xyz="0.2 0.2 0.9"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="l6"/><child link="tool"/>
    <origin xyz="0.015 -0.005 0.025" rpy="0.3 0.3 0.3"/>
  </joint>
</robot>
"""


def _check_hand_written(count: int) -> float:
    robot = from_urdf(HAND_URDF, "world", "tool")
    assert robot.n == 6 and robot.name == "hand-written"
    assert robot.insertion_limits.tolist() == [-50.0, 120.0]
    assert robot.limits[3].tolist() == [-math.pi, math.pi]  # continuous
    u = yourdfpy.URDF.load(io.StringIO(HAND_URDF), build_scene_graph=True, load_meshes=False)
    assert u.actuated_joint_names == ["stage", "j1", "j2", "j3", "j4", "j5", "j6"]
    rng = np.random.default_rng(20261217)
    lim = robot.limits
    worst = 0.0
    for _ in range(count):
        q = rng.uniform(lim[:, 0], lim[:, 1])
        s = rng.uniform(-50.0, 120.0)
        u.update_cfg(np.r_[s / 1000.0, q])
        want = u.get_transform("tool", "world")[:3, 3] * 1000.0
        worst = max(worst, float(np.abs(snakeik.fk(robot.with_insertion(s), q) - want).max()))
    return worst


def test_hand_written_non_dh_urdf_matches_yourdfpy() -> None:
    worst = _check_hand_written(1_000)
    assert worst <= TOL_MM, f"{worst:.3g} mm"


@pytest.mark.slow
def test_hand_written_non_dh_urdf_matches_yourdfpy_10k() -> None:
    worst = _check_hand_written(10_000)
    assert worst <= TOL_MM, f"{worst:.3g} mm"


def test_hand_written_non_dh_urdf_matches_pinocchio() -> None:
    robot = from_urdf(HAND_URDF, tip_link="tool")  # base_link defaults to the root, "world"
    model = pin.buildModelFromXML(HAND_URDF)
    data = model.createData()
    fid = model.getFrameId("tool")
    rng = np.random.default_rng(7)
    for _ in range(1_000):
        q = rng.uniform(robot.limits[:, 0], robot.limits[:, 1])
        s = rng.uniform(-50.0, 120.0)
        cfg = np.zeros(model.nq)  # a continuous joint takes (cos, sin) in pinocchio
        for name, value in zip(
            ["stage", "j1", "j2", "j3", "j4", "j5", "j6"], np.r_[s / 1000.0, q], strict=True
        ):
            joint = model.joints[model.getJointId(name)]
            cfg[joint.idx_q : joint.idx_q + joint.nq] = (
                [value] if joint.nq == 1 else [math.cos(value), math.sin(value)]
            )
        pin.framesForwardKinematics(model, data, cfg)
        got = snakeik.fk(robot.with_insertion(s), q)
        assert np.abs(got - data.oMf[fid].translation * 1000.0).max() <= TOL_MM


def test_sub_chain_between_inner_links() -> None:
    # base_link/tip_link pick a part of the chain; the base link's frame is the world
    robot = from_urdf(HAND_URDF, "l2", "l5")
    assert robot.n == 3 and robot.insertion_limits.tolist() == [0.0, 0.0]
    u = yourdfpy.URDF.load(io.StringIO(HAND_URDF), build_scene_graph=True, load_meshes=False)
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(robot.limits[:, 0], robot.limits[:, 1])
        cfg = np.zeros(7)
        cfg[3:6] = q  # j3, j4, j5
        u.update_cfg(cfg)
        want = u.get_transform("l5", "l2")[:3, 3] * 1000.0
        assert np.abs(snakeik.fk(robot, q) - want).max() <= TOL_MM


# ------------------------------------------------------------------ malformed files
def _replace(old: str, new: str) -> str:
    assert old in HAND_URDF
    return HAND_URDF.replace(old, new, 1)


MALFORMED = {
    "branching chain": (
        HAND_URDF,
        {},
        r"link 'l3' branches into joints 'camera_joint', 'j4'",
    ),
    "unknown joint type": (
        _replace('name="j2" type="revolute"', 'name="j2" type="hinge"'),
        {},
        r"joint 'j2'.*'hinge'",
    ),
    "missing tip link": (HAND_URDF, {"tip_link": "gripper"}, r"tip_link 'gripper' is not a link"),
    "non-numeric xyz": (
        _replace('xyz="0.030 0.010 0.001"', 'xyz="0.030 abc 0.001"'),
        {"tip_link": "tool"},
        r"joint 'j3': <origin xyz>='0.030 abc 0.001' must be 3 numbers",
    ),
    "two numbers in rpy": (
        _replace('rpy="0.4 -0.3 1.1"', 'rpy="0.4 -0.3"'),
        {"tip_link": "tool"},
        r"joint 'j2': <origin rpy>",
    ),
    "nan in xyz": (
        _replace('xyz="0.012 -0.004 0.021"', 'xyz="nan 0 0"'),
        {"tip_link": "tool"},
        r"joint 'j2'",
    ),
    "parent link missing": (
        _replace('<parent link="l4"/>', '<parent link="l44"/>'),
        {"tip_link": "tool"},
        r"joint 'j5': <parent link='l44'> names no <link>",
    ),
    "no child": (
        _replace('<child link="l5"/>', ""),
        {"tip_link": "tool"},
        r"joint 'j5' needs exactly one <child",
    ),
    "two parents": (
        _replace(
            "</robot>",
            '<joint name="extra" type="fixed"><parent link="l1"/><child link="l5"/></joint></robot>',
        ),
        {"tip_link": "tool"},
        r"link 'l5' is the child of two joints, 'j5' and 'extra'",
    ),
    "floating joint in chain": (
        _replace('name="j2" type="revolute"', 'name="j2" type="floating"'),
        {"tip_link": "tool"},
        r"joint 'j2': type 'floating' is not supported",
    ),
    "zero axis": (
        _replace(
            '<axis xyz="0 1 0"/>\n    <limit lower="-1.5"', '<axis xyz="0 0 0"/>\n    <limit lower="-1.5"'
        ),
        {"tip_link": "tool"},
        r"joint 'j2': <axis xyz='0.0 0.0 0.0'> must be a non-zero vector",
    ),
    "lower above upper": (
        _replace('lower="-1.5" upper="1.5"', 'lower="1.5" upper="-1.5"'),
        {"tip_link": "tool"},
        r"joint 'j2': <limit lower='1.5' upper='-1.5'> has lower > upper",
    ),
    "revolute without limit": (
        _replace('<limit lower="-2.2" upper="2.2" effort="1" velocity="1"/>', ""),
        {"tip_link": "tool"},
        r"joint 'j5' needs exactly one <limit>",
    ),
    "prismatic after revolute": (
        _replace('name="stage" type="prismatic"', 'name="stage" type="fixed"').replace(
            'name="j2" type="revolute"', 'name="j2" type="prismatic"'
        ),
        {"tip_link": "tool"},
        r"joint 'j2': prismatic joint after a revolute joint",
    ),
    "second prismatic joint": (
        _replace('name="j2" type="revolute"', 'name="j2" type="prismatic"'),
        {"tip_link": "tool"},
        r"joint 'j2' is a second prismatic joint",
    ),
    "stage not perpendicular to joint 1": (
        _replace('<axis xyz="0.6 0 0.8"/>', '<axis xyz="0.6 0.3 0.8"/>'),
        {"tip_link": "tool"},
        r"joint 'stage': insertion axis is at .* deg to the axis of joint 'j1'",
    ),
    "duplicate joint": (
        _replace(
            "</robot>",
            '<link name="x"/><joint name="j1" type="fixed"><parent link="l6"/><child link="x"/></joint>'
            "</robot>",
        ),
        {"tip_link": "tool"},
        r"joint 'j1' is defined twice",
    ),
    "not XML": ("<robot><link name='a'></robot>", {}, r"URDF is not well-formed XML"),
    "wrong root": ("<mujoco/>", {}, r"root element must be <robot>, got <mujoco>"),
    "tip above base": (
        HAND_URDF,
        {"base_link": "l3", "tip_link": "l1"},
        r"tip_link 'l1' is not below base_link 'l3'",
    ),
    "mimic joint in chain": (
        _replace('<axis xyz="0 0.6 -0.8"/>', '<axis xyz="0 0.6 -0.8"/><mimic joint="j4"/>'),
        {"tip_link": "tool"},
        r"joint 'j5': <mimic> joints are not supported",
    ),
    "entities": (
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]><robot><link name="&a;"/></robot>',
        {},
        r"ENTITY",
    ),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_urdf_gives_one_line_error_naming_the_element(case: str) -> None:
    text, kwargs, pattern = MALFORMED[case]
    with pytest.raises(ValueError, match=pattern) as info:
        from_urdf(text, **kwargs)
    assert "\n" not in str(info.value)


def test_side_branch_may_hold_what_the_chain_may_not() -> None:
    # a mimic finger on the camera branch: ignored, the chain to the tool imports
    text = _replace(
        "</robot>",
        '<link name="finger"/><joint name="finger_joint" type="revolute"><parent link="camera"/>'
        '<child link="finger"/><axis xyz="0 0 1"/><limit lower="0" upper="1"/><mimic joint="j3"/></joint>'
        "</robot>",
    )
    assert from_urdf(text, tip_link="tool").n == 6
    with pytest.raises(ValueError, match=r"joint 'finger_joint': <mimic>"):
        from_urdf(text, tip_link="finger")


def test_missing_file_and_bad_argument_types(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"nope\.urdf"):
        from_urdf(tmp_path / "nope.urdf")
    with pytest.raises(TypeError, match="tip_link"):
        from_urdf(HAND_URDF, tip_link=3)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="source"):
        from_urdf(12)  # type: ignore[arg-type]


# ------------------------------------------------------------------ round trips
_EXACT_ALPHAS = (0.0, math.pi / 2, -math.pi / 2, math.pi, -math.pi)


def _alpha() -> st.SearchStrategy[float]:
    # exactly parallel / orthogonal twists, general ones, and nearly parallel ones (1e-12..1e-3
    # rad off 0 or pi: the DH common normal is ill-conditioned there; the import computes it in
    # 60-digit decimals, issue #26)
    general = st.floats(-math.pi, math.pi)
    tiny = st.builds(
        lambda e, k, sign: sign * (k * math.pi + 10.0**e),
        st.floats(-12.0, -3.0),
        st.sampled_from([0, 1]),
        st.sampled_from([-1.0, 1.0]),
    )
    return st.one_of(st.sampled_from(_EXACT_ALPHAS), general, tiny)


@st.composite
def dh_robots(draw: st.DrawFn) -> Robot:
    n = draw(st.integers(1, 8))
    length = st.one_of(st.just(0.0), st.floats(0.0, 100.0, allow_subnormal=False))
    a = [draw(length) for _ in range(n)]
    d = [draw(st.one_of(st.just(0.0), st.floats(-50.0, 50.0, allow_subnormal=False))) for _ in range(n)]
    alpha = [draw(_alpha()) for _ in range(n)]
    off = [draw(st.floats(-math.pi, math.pi)) for _ in range(n)]
    lo = [draw(st.floats(-math.pi, 0.0)) for _ in range(n)]
    hi = [draw(st.floats(0.0, math.pi)) for _ in range(n)]
    quat = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(4)])
    base = np.eye(4)
    if np.linalg.norm(quat) > 1e-3:
        w, x, y, z = quat / np.linalg.norm(quat)
        base[:3, :3] = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    base[:3, 3] = [draw(st.floats(-200.0, 200.0)) for _ in range(3)]
    # no subnormal travel: a 1e-311 mm limit does not survive the mm -> m -> mm conversion
    side = {"allow_subnormal": False}
    travel = draw(
        st.one_of(st.none(), st.tuples(st.floats(-100.0, 0.0, **side), st.floats(0.0, 300.0, **side)))
    )
    ins = 0.0 if travel is None else draw(st.floats(*travel))
    return Robot(a, alpha, d, off, np.column_stack([lo, hi]), base, ins, travel, name="hyp")


_SETTINGS = settings(
    max_examples=examples(60),
    deadline=None,
    database=None,
    derandomize=PROFILE == "ci",
    suppress_health_check=[HealthCheck.too_slow],
)


@_SETTINGS
@given(robot=dh_robots(), seed=st.integers(0, 2**32 - 1))
def test_round_trip_reproduces_fk(robot: Robot, seed: int) -> None:
    back = from_urdf(robot.to_urdf(), insertion=robot.insertion)
    assert back.n == robot.n
    assert np.array_equal(back.limits, robot.limits)
    assert back.insertion == robot.insertion
    if np.isfinite(robot.insertion_limits).all():
        assert np.allclose(back.insertion_limits, robot.insertion_limits, rtol=0, atol=1e-12)
    q = np.random.default_rng(seed).uniform(robot.limits[:, 0], robot.limits[:, 1], (50, robot.n))
    want = snakeik.fk_frames(robot, q)[..., -1, :, :]
    got = snakeik.fk_frames(back, q)[..., -1, :, :]
    assert np.abs(got[..., :3, 3] - want[..., :3, 3]).max() <= TOL_MM
    # tip orientation too (a short last link's direction is noisy: the import takes theta_offset
    # from the tip frame's x axis, found by hypothesis with a 6e-8 mm last link)
    assert np.abs(got[..., :3, :3] - want[..., :3, :3]).max() <= 1e-12


@pytest.mark.parametrize("sin", [1e-12, 1e-9, 1e-7, 1e-6, 3e-6, 1e-5, 1e-4, 1e-3])
def test_nearly_parallel_axes(sin: float) -> None:
    # the ill-conditioned band: was 1e-8 mm (float64 construction, worst 6e-9 mm near sin = 2e-6);
    # in decimals it is float64 FK's own rounding (measured worst 5.7e-14 mm over 1e-12..0.1)
    rng = np.random.default_rng(5)
    eps = math.asin(sin)
    robot = Robot(
        rng.uniform(5, 60, 4), [eps, 0.7, -eps, math.pi - eps], rng.uniform(-20, 20, 4), rng.uniform(-3, 3, 4)
    )
    back = from_urdf(robot.to_urdf())
    q = rng.uniform(-math.pi, math.pi, (500, 4))
    assert np.abs(snakeik.fk(back, q) - snakeik.fk(robot, q)).max() <= 1e-11


@pytest.mark.parametrize("tilt", [1e-12, 1e-9, 1e-6])
def test_half_turn_then_nearly_parallel_axes(tilt: float) -> None:
    # found by hypothesis (long profile): alpha = pi leaves axes sin(pi) = 1.2e-16 apart; taking
    # that pair as parallel keeps a z 1.2e-16 rad off joint 2's axis, which moves the next, nearly
    # parallel pair's common normal by ~|r| 1.2e-16 / tilt**2 (206 mm for tilt 1e-9, a = 2 mm),
    # and the bounded construction then left the tip turned 8e-10 rad; the exact import is 3e-17
    robot = Robot(
        a=[2.0, 2.0, 0.0, 0.0, 0.0, 0.0],
        alpha=[math.pi, tilt, 0.0, 0.0, 0.0, 0.0],
        d=[0.0] * 6,
        theta_offset=[0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        limits=[[0.0, 0.0], [0.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]],
        name="hyp",
    )
    back = from_urdf(robot.to_urdf(), insertion=0.0)
    q = np.random.default_rng(0).uniform(robot.limits[:, 0], robot.limits[:, 1], (50, robot.n))
    want = snakeik.fk_frames(robot, q)[..., -1, :, :]
    got = snakeik.fk_frames(back, q)[..., -1, :, :]
    assert np.abs(got[..., :3, 3] - want[..., :3, 3]).max() <= TOL_MM
    assert np.abs(got[..., :3, :3] - want[..., :3, :3]).max() <= 1e-12


def test_presets_round_trip_exactly_in_dh() -> None:
    for name in ("paper-2link", "paper-4link", "snake-6module", "table1-2module"):
        robot = snakeik.preset(name)
        back = from_urdf(robot.to_urdf())
        assert np.allclose(back.a, robot.a, rtol=0, atol=1e-12), name
        assert np.allclose(back.alpha, robot.alpha, rtol=0, atol=1e-15)
        assert np.allclose(back.d, 0.0, atol=1e-12) and np.allclose(back.theta_offset, 0.0, atol=1e-12)
        assert np.array_equal(back.base, np.eye(4))


# ------------------------------------------------------------------ fuzz
_GOOD = snakeik.preset("paper-4link").to_urdf()


@st.composite
def mutated_urdf(draw: st.DrawFn) -> str:
    text = _GOOD if draw(st.booleans()) else HAND_URDF
    for _ in range(draw(st.integers(1, 6))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 20)))
        junk = draw(
            st.one_of(
                st.text(max_size=12),
                st.sampled_from(
                    [
                        '"',
                        "<",
                        ">",
                        "/>",
                        ' type="prismatic"',
                        ' xyz="1 2"',
                        "nan",
                        "1e999",
                        "<joint>",
                        "</link>",
                        "&amp;",
                        "-",
                        "0",
                        ' rpy="a b c"',
                        '<link name="tip"/>',
                    ]
                ),
            )
        )
        text = text[:i] + junk + text[j:]
    return text


@_SETTINGS
@given(text=mutated_urdf(), tip=st.sampled_from([None, "tip", "tool", "link2"]))
def test_garbage_gives_value_error_or_robot(text: str, tip: str | None) -> None:
    try:
        robot = from_urdf(text, tip_link=tip)
    except ValueError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg
        assert msg.startswith(("URDF", "base_link", "tip_link")), msg
    else:
        assert isinstance(robot, Robot)
        q = np.zeros(robot.n)
        assert np.isfinite(snakeik.fk(robot, q)).all()


@_SETTINGS
@given(text=st.text(max_size=200).map(lambda s: "<" + s))
def test_random_text_gives_value_error(text: str) -> None:
    with pytest.raises(ValueError):
        from_urdf(text)


# ------------------------------------------------------------------ CLI
def test_cli_import_to_file_and_stdout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "hand.urdf"
    src.write_text(HAND_URDF)
    out = tmp_path / "robot.toml"
    assert (
        cli_main(["import", str(src), "--base-link", "world", "--tip-link", "tool", "--output", str(out)])
        == 0
    )
    robot = Robot.load(out)
    want = from_urdf(HAND_URDF, "world", "tool")
    q = np.random.default_rng(0).uniform(-1, 1, (100, 6))
    assert np.abs(snakeik.fk(robot, q) - snakeik.fk(want, q)).max() <= 1e-12
    capsys.readouterr()
    assert cli_main(["import", str(src), "--tip-link", "tool"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert Robot.from_dict(data).n == 6
    assert cli_main(["import", str(src)]) == 2  # branches at l3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "link 'l3' branches" in err
    assert cli_main(["import", str(tmp_path / "missing.urdf")]) == 2
