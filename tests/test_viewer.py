"""The viewer's logic without a browser: session, result files, validation, geometry, the server loop."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import threading
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.safety.collision import check_collisions
from snakeik.viewer.geometry import capsule_instances, frame_camera, quat_z_to, rotation_to_wxyz
from snakeik.viewer.latest import LatestQueue
from snakeik.viewer.png import png_bytes
from snakeik.viewer.results import load_input
from snakeik.viewer.session import ViewerSession
from snakeik.viewer.validate import RefusedValue, check_number, check_target

TOL_MM = 1e-6
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fig9() -> ViewerSession:
    return ViewerSession.from_input(load_input("paper_fig9"))


@pytest.fixture(scope="module")
def path_json(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("viewer") / "fig9_path.json"
    res = subprocess.run(
        [sys.executable, "-m", "snakeik", "path", "paper_fig9", "--json"], capture_output=True, text=True
    )
    assert res.returncode in (0, 1), res.stderr
    out.write_text(res.stdout)
    return out


@pytest.fixture(scope="module")
def follow_json(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("viewer") / "lumen_follow.json"
    res = subprocess.run(
        [sys.executable, "-m", "snakeik", "follow", "lumen_demo", "--json"], capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr
    out.write_text(res.stdout)
    return out


# ----------------------------------------------------------------------------- session
def test_target_is_reached_and_drawn_from_capsules(fig9: ViewerSession) -> None:
    robot = fig9.robot
    target = snakeik.fk(robot, [0.4, -0.3, 0.9, 0.2])
    v = fig9.set_target(target)
    assert v.reached and v.status == "REACHED"
    assert np.linalg.norm(snakeik.fk(robot, v.q) - target) <= TOL_MM
    assert v.error_mm <= TOL_MM
    np.testing.assert_allclose(v.joints_mm, snakeik.fk_joints(robot, v.q), atol=1e-12)
    rep = check_collisions(robot, v.q, fig9.obstacles, link_radius=fig9.link_radius)
    assert v.min_clearance_mm == pytest.approx(float(rep.min_clearance_mm), abs=1e-12)
    np.testing.assert_array_equal(v.link_collides, rep.collides.any(axis=-1))
    assert v.solve_us > 0
    assert v.intervals.shape[1] == 2 and v.theta1 is not None


def test_every_method_is_selectable(fig9: ViewerSession) -> None:
    assert set(fig9.methods) == set(snakeik.methods())
    target = snakeik.fk(fig9.robot, [0.3, 0.2, -0.4, 0.5])
    for name in fig9.methods:
        v = fig9.set_method(name)
        v = fig9.set_target(target)
        assert v.method == name
        assert v.error_mm == pytest.approx(
            float(np.linalg.norm(snakeik.fk(fig9.robot, v.q) - target)), abs=1e-9
        )
    fig9.set_method("exact")


def test_unreachable_target_shows_nearest_point(fig9: ViewerSession) -> None:
    v = fig9.set_target([400.0, 0.0, 0.0])
    assert not v.reached and v.status == "UNREACHABLE"
    assert v.nearest_point is not None
    assert v.error_mm == pytest.approx(400.0 - fig9.robot.reach, abs=1e-6)
    assert np.linalg.norm(v.nearest_point - v.tip) <= 1e-9
    assert v.intervals.shape == (0, 2)


def test_self_motion_slider_stays_on_the_target_inside_feasible_intervals(fig9: ViewerSession) -> None:
    target = snakeik.fk(fig9.robot, [0.2, 0.7, 0.3, -1.1])
    fig9.set_branch("auto")
    v = fig9.set_target(target)
    iv = v.intervals
    assert len(iv) >= 1
    for value in np.linspace(-math.pi, math.pi, 13):
        v = fig9.set_theta1(float(value))
        assert np.linalg.norm(snakeik.fk(fig9.robot, v.q) - target) <= TOL_MM
        inside = np.any((v.q[0] >= iv[:, 0] - 1e-9) & (v.q[0] <= iv[:, 1] + 1e-9))
        assert inside, (v.q[0], iv)


def test_branch_choice_and_ghost_fan(fig9: ViewerSession) -> None:
    target = snakeik.fk(fig9.robot, [0.2, 0.7, 0.3, -1.1])
    fig9.set_ghosts(True)
    seen = set()
    for b in ("1", "2", "3", "4"):
        try:
            fig9.set_branch(b)
        except RefusedValue:
            continue
        v = fig9.set_target(target)
        assert np.linalg.norm(snakeik.fk(fig9.robot, v.q) - target) <= TOL_MM
        assert v.branch == int(b)
        seen.add(v.branch)
        assert 1 <= v.ghosts_mm.shape[0] <= 16
        np.testing.assert_allclose(
            v.ghosts_mm[:, -1], np.broadcast_to(target, v.ghosts_mm[:, -1].shape), atol=1e-6
        )
    assert len(seen) >= 2
    fig9.set_branch("auto")
    fig9.set_ghosts(False)


def test_criteria(fig9: ViewerSession) -> None:
    target = snakeik.fk(fig9.robot, [0.2, 0.7, 0.3, -1.1])
    clearances = {}
    for crit in ("closest", "limits", "clearance"):
        fig9.set_criterion(crit)
        v = fig9.set_target(target)
        assert v.reached
        clearances[crit] = v.min_clearance_mm
    assert clearances["clearance"] >= max(clearances.values()) - 1e-6
    fig9.set_criterion("closest")
    bare = ViewerSession(snakeik.preset("paper-4link"))
    with pytest.raises(RefusedValue, match="organs"):
        bare.set_criterion("clearance")


def test_collision_flags_links_red() -> None:
    robot = snakeik.preset("paper-4link")
    s = ViewerSession(robot, ([[40.0, 0.0, 0.0]], [5.0]), link_radius=3.0)
    v = s.set_q(np.zeros(4))
    np.testing.assert_array_equal(v.link_collides, [False, True, False, False])
    assert v.min_clearance_mm == pytest.approx(-8.0)


def test_snake_target_is_reached(follow_json: Path) -> None:
    s = ViewerSession.from_input(load_input(follow_json))
    assert s.robot.n == 12 and s.method == "exact"
    v = s.playback_at(2.0)
    body = v.q[:8].copy()
    lead_tip = snakeik.fk(s.robot.with_insertion(v.insertion), np.r_[body, 0.3, -0.4, 0.5, 0.2])
    v2 = s.set_target(lead_tip)
    assert v2.reached and np.linalg.norm(v2.tip - lead_tip) <= TOL_MM
    if v2.lead_start:  # exact solves the lead module only: the body keeps its angles
        assert v2.lead_start == 8
        np.testing.assert_array_equal(v2.q[:8], body)


def test_lead_only_solves_the_last_module_with_its_self_motion(follow_json: Path) -> None:
    s = ViewerSession.from_input(load_input(follow_json))
    v = s.playback_at(2.0)
    body = v.q[:8].copy()
    target = snakeik.fk(s.robot.with_insertion(v.insertion), np.r_[body, 0.3, -0.4, 0.5, 0.2])
    s.set_lead_only(True)
    s.set_ghosts(True)
    v2 = s.set_target(target)
    assert v2.lead_start == 8 and v2.reached
    np.testing.assert_array_equal(v2.q[:8], body)
    assert np.linalg.norm(v2.tip - target) <= TOL_MM
    assert len(v2.intervals) >= 1 and v2.ghosts_mm.shape[1:] == (13, 3)
    v3 = s.set_theta1(float(np.mean(v2.intervals[0])))
    np.testing.assert_array_equal(v3.q[:8], body)
    assert np.linalg.norm(v3.tip - target) <= TOL_MM
    with pytest.raises(RefusedValue, match="no body"):
        ViewerSession(snakeik.preset("paper-4link")).set_lead_only(True)


def test_method_without_whole_chain_support_moves_the_lead_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """A registered method that solves 4-link modules only is offered for a snake, on its lead."""
    from snakeik.ik import registry

    for name in ("_SPECS", "_ALIASES", "_GIVEN", "_BOUND"):
        monkeypatch.setattr(registry, name, dict(getattr(registry, name)))

    def solve_four(robot: snakeik.Robot, targets: np.ndarray, *, tol_mm: float = 1e-6) -> snakeik.IKResult:
        """The exact solver, for 4-link chains only."""
        return snakeik.solve(robot, targets, method="exact", tol_mm=tol_mm)

    def four_only(robot: snakeik.Robot) -> str | None:
        return None if robot.n == 4 else f"four-only solves 4-link chains, not {robot.n}"

    snakeik.register_method("four-only", solve_four, supports=four_only)
    robot = snakeik.preset("snake-3module")
    s = ViewerSession(robot, q=np.full(6, 0.2))
    assert s._chains["four-only"] == (False, True)
    s.set_method("four-only")
    target = snakeik.fk(robot, [0.2, 0.2, 0.5, -0.3, 0.4, 0.1])
    v = s.set_target(target)
    assert v.lead_start == 2 and v.method == "four-only"
    np.testing.assert_array_equal(v.q[:2], [0.2, 0.2])
    assert v.reached and np.linalg.norm(v.tip - target) <= TOL_MM


def test_path_result_playback_ends_on_last_via_point(path_json: Path) -> None:
    data = json.loads(path_json.read_text())
    s = ViewerSession.from_input(load_input(path_json))
    pb = s.playback
    assert pb is not None and pb.kind == "path" and len(pb.t) == len(data["q"])
    v = s.playback_at(pb.t[-1] + 5.0)
    np.testing.assert_allclose(v.q, data["q"][-1], atol=0)
    mid = s.playback_at(0.5)
    np.testing.assert_allclose(mid.q, 0.5 * (np.array(data["q"][0]) + data["q"][1]), atol=1e-12)


def test_follow_plan_playback_uses_insertion(follow_json: Path) -> None:
    data = json.loads(follow_json.read_text())
    s = ViewerSession.from_input(load_input(follow_json))
    k = len(data["states"]["q"]) - 1
    v = s.playback_at(float(k))
    assert v.insertion == pytest.approx(data["states"]["insertion_mm"][k])
    np.testing.assert_allclose(v.tip, data["states"]["tip"][k], atol=1e-9)


def test_trajectory_csv(tmp_path: Path) -> None:
    robot = snakeik.preset("paper-4link")
    t = np.linspace(0.0, 2.0, 21)
    q = np.outer(t, [0.1, -0.2, 0.3, 0.1])
    tip = snakeik.fk(robot, q)
    cols = ["t"] + [f"{p}{i}" for p in ("q", "qd", "qdd") for i in range(1, 5)] + ["x", "y", "z"]
    rows = np.c_[t, q, np.zeros((21, 8)), tip]
    path = tmp_path / "traj.csv"
    path.write_text(
        ",".join(cols) + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n"
    )
    s = ViewerSession.from_input(load_input(path))
    assert s.playback is not None and s.playback.kind == "trajectory"
    v = s.playback_at(1.0)
    np.testing.assert_allclose(v.q, [0.1, -0.2, 0.3, 0.1], atol=1e-12)
    # a follow-the-lead trajectory: 12 joints and the stage's insertion columns, drawn in its scene
    snake = snakeik.preset("snake-6module")
    q12 = np.outer(t, np.full(12, 0.02))
    ins = -5.0 * t
    tip12 = np.array([snakeik.fk(snake.with_insertion(i), qq) for i, qq in zip(ins, q12, strict=True)])
    cols12 = ["t"] + [f"{p}{i}" for p in ("q", "qd", "qdd") for i in range(1, 13)] + ["x", "y", "z"]
    cols12 += ["insertion", "insertion_d", "insertion_dd"]
    rows12 = np.c_[t, q12, np.zeros((21, 24)), tip12, ins, np.zeros((21, 2))]
    path12 = tmp_path / "follow_traj.csv"
    path12.write_text(",".join(cols12) + "\n" + "\n".join(",".join(map(repr, map(float, r))) for r in rows12))
    s12 = ViewerSession.from_input(load_input(path12, scene="lumen_demo"))
    assert len(s12.obstacles) == 5 and s12.playback is not None and s12.playback.uses_insertion
    v12 = s12.playback_at(1.3)
    assert np.linalg.norm(v12.tip - tip12[13]) <= 1e-9
    bad = tmp_path / "bad.csv"
    bad.write_text("time,a,b\n0,1,2\n")
    with pytest.raises(ValueError, match=r"t and q1\.\.qn"):
        load_input(bad)


def test_load_input_names_and_errors(tmp_path: Path) -> None:
    assert load_input("paper-2link").robot.n == 2
    assert load_input("snake-5module").robot.n == 10  # a family name, not in presets()'s list
    assert len(load_input("lumen_demo").obstacles) == 5
    with pytest.raises(FileNotFoundError, match="not a file"):
        load_input("no-such-thing")
    junk = tmp_path / "junk.json"
    junk.write_text("[1, 2")
    with pytest.raises(ValueError, match=r"junk\.json"):
        load_input(junk)


def test_save_config_json_and_csv(tmp_path: Path, fig9: ViewerSession) -> None:
    v = fig9.set_target(snakeik.fk(fig9.robot, [0.1, 0.2, 0.3, 0.4]))
    js = json.loads(fig9.save_config(tmp_path / "c.json").read_text())
    np.testing.assert_allclose(js["q"], v.q)
    assert snakeik.Robot.from_dict(js["robot"]).n == 4
    lines = (fig9.save_config(tmp_path / "c.csv")).read_text().splitlines()
    assert lines[0].split(",")[:4] == ["q1", "q2", "q3", "q4"]
    np.testing.assert_allclose([float(x) for x in lines[1].split(",")[:4]], v.q)
    with pytest.raises(ValueError, match=r"\.json or \.csv"):
        fig9.save_config(tmp_path / "c.txt")


# ----------------------------------------------------------------------------- validation (fuzz)
_junk = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
)


@settings(max_examples=300, deadline=None)
@given(value=st.one_of(_junk, st.lists(_junk, min_size=3, max_size=3)))
def test_fuzz_target_validation(value: object) -> None:
    """Any value either comes out as three finite in-range floats or is refused with a message."""
    try:
        out = check_target(value, 1000.0)
    except RefusedValue as exc:
        assert str(exc)
        return
    assert out.shape == (3,) and np.all(np.isfinite(out)) and np.all(np.abs(out) <= 1000.0)


@settings(max_examples=200, deadline=None)
@given(value=_junk)
def test_fuzz_number_validation(value: object) -> None:
    try:
        out = check_number(value, "theta1", -math.pi, math.pi)
    except RefusedValue as exc:
        assert "theta1" in str(exc)
        return
    assert math.isfinite(out) and -math.pi <= out <= math.pi


@settings(max_examples=150, deadline=None)
@given(
    kind=st.sampled_from(
        ["target", "theta1", "method", "criterion", "branch", "ghosts", "lead_only", "time"]
    ),
    value=_junk,
)
def test_fuzz_session_never_raises_anything_but_refusal(kind: str, value: object) -> None:
    """Whatever the browser sends, the session answers with a view or a RefusedValue, never another error."""
    s = _FUZZ_SESSION
    call = {
        "target": s.set_target,
        "theta1": s.set_theta1,
        "method": s.set_method,
        "criterion": s.set_criterion,
        "branch": s.set_branch,
        "ghosts": s.set_ghosts,
        "lead_only": s.set_lead_only,
        "time": s.playback_at,
    }[kind]
    try:
        v = call(value)
    except RefusedValue:
        return
    assert np.all(np.isfinite(v.q))


_FUZZ_SESSION = ViewerSession.from_input(load_input("paper_fig9"))


# ----------------------------------------------------------------------------- geometry, png, queue
@pytest.mark.parametrize("shape", [(3,), (5, 3), (2, 4, 3)])
def test_quat_turns_z_onto_direction(shape: tuple[int, ...]) -> None:
    rng = np.random.default_rng(1)
    d = rng.normal(size=shape)
    d.reshape(-1, 3)[0] = (0.0, 0.0, -2.0)  # the antiparallel case
    q = quat_z_to(d)
    w, x, y, z = np.moveaxis(q, -1, 0)
    # rotate +z by q: third column of the rotation matrix
    col = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=-1)
    np.testing.assert_allclose(col, d / np.linalg.norm(d, axis=-1, keepdims=True), atol=1e-12)


def test_rotation_to_wxyz_round_trip() -> None:
    frames = snakeik.fk_frames(snakeik.preset("paper-4link"), [0.3, -1.2, 2.5, 3.0])
    q = rotation_to_wxyz(frames[:, :3, :3])
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
    np.testing.assert_allclose(R, frames[:, :3, :3], atol=1e-12)


def test_capsules_match_the_collision_geometry() -> None:
    joints = snakeik.fk_joints(snakeik.preset("paper-4link"), [0.3, -0.2, 0.5, 0.1])
    caps = capsule_instances(joints, 3.0)
    np.testing.assert_allclose(caps.link_scales[:, 2], np.linalg.norm(np.diff(joints, axis=0), axis=1) * 1e-3)
    np.testing.assert_allclose(caps.ball_positions, joints * 1e-3)
    assert caps.ball_scale == pytest.approx(3e-3)


def test_camera_sees_everything() -> None:
    cam = frame_camera([[0, 0, 0], [128.24, 0, 0]], [0.0, 0.0])
    d = np.linalg.norm(np.subtract(cam.position, cam.look_at))
    assert np.linalg.norm(np.subtract(cam.look_at, (0.06412, 0.0, 0.0))) <= 0.5 * cam.radius
    assert d > cam.radius  # outside the bounding sphere, in metres
    assert d < 1.0  # and not at the default metre-scale distance


def test_png_is_decodable() -> None:
    img = np.zeros((2, 3, 3), dtype=np.uint8)
    img[1, 2] = (255, 10, 20)
    data = png_bytes(img)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    idat = data[data.index(b"IDAT") + 4 : data.index(b"IEND") - 8]
    raw = zlib.decompress(idat)
    assert raw[-3:] == bytes((255, 10, 20)) and len(raw) == 2 * (1 + 9)
    with pytest.raises(ValueError, match="shape"):
        png_bytes(np.zeros((2, 2)))


def test_latest_queue_keeps_only_the_newest_per_kind() -> None:
    q = LatestQueue()
    for i in range(100):
        q.put("target", i)
    q.put("method", "dls")
    q.put("target", 100)
    got = q.take(timeout=0.1)
    assert [(r.kind, r.value) for r in got] == [("method", "dls"), ("target", 100)]
    assert q.dropped == 100 and q.received == 102
    q.close()
    assert q.take(timeout=0.01) == []


# ----------------------------------------------------------------------------- the server, no browser
def test_app_applies_latest_target_and_refuses_bad_values(tmp_path: Path) -> None:
    from snakeik.viewer.app import ViewerApp

    session = ViewerSession.from_input(load_input("paper_fig9"))
    with ViewerApp(session, port=0, state_file=tmp_path / "state.json", save_dir=tmp_path) as app:
        robot = session.robot
        targets = snakeik.fk(robot, np.random.default_rng(3).uniform(-1, 1, (200, 4)))

        def drag() -> None:
            for t in targets:
                app.submit("target", list(t), source="gizmo")

        threads = [threading.Thread(target=drag) for _ in range(2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        assert app.wait_idle(20.0)
        v = session.view
        assert np.linalg.norm(v.target - targets[-1]) == 0.0 or any(
            np.array_equal(v.target, t) for t in targets
        )
        assert v.error_mm <= TOL_MM
        state = json.loads((tmp_path / "state.json").read_text())
        assert state["received"] == 400 and state["updates"] >= 1
        for bad in ([math.nan, 0, 0], [1e300, 0, 0], ["1", 2, 3], [1, 2], None, [True, 0, 0]):
            with pytest.raises(RefusedValue):
                app.submit("target", bad)
        # a value refused while applying (theta1 for an unreachable target) is a page message
        app.submit("target", [400.0, 0.0, 0.0])
        app.wait_idle()
        app.submit("theta1", 0.3)
        app.wait_idle()
        assert "refused" in json.loads((tmp_path / "state.json").read_text())["refused"]
        app.submit("target", list(targets[0]))  # and the viewer goes on
        assert app.wait_idle() and session.view.reached
        path = app._save_config("json")
        assert path is not None and json.loads(path.read_text())["status"] == "REACHED"


def test_show_handle_set_q_and_play(follow_json: Path) -> None:
    from snakeik.motion.follow import load_follow_scene, plan_follow

    fs = load_follow_scene("lumen_demo")
    robot = fs.scene.make_robot()
    plan = plan_follow(robot, fs.centerline, obstacles=fs.obstacles, link_radius=fs.link_radius)
    with snakeik.viewer.show(robot, scene="lumen_demo", plan=plan) as h:
        assert h.url.startswith("http://127.0.0.1:")
        v = h.set_q(plan.q[1], plan.insertion[1])
        np.testing.assert_allclose(v.tip, plan.tip[1], atol=1e-9)
        h.play(speed=50.0)
        deadline = 20.0
        import time

        t0 = time.monotonic()
        while h.playing and time.monotonic() - t0 < deadline:
            time.sleep(0.05)
        h._app.wait_idle()
        assert not h.playing
        np.testing.assert_allclose(h.view.tip, plan.tip[-1], atol=1e-9)


def test_cli_view_help_and_bad_port() -> None:
    res = subprocess.run([sys.executable, "-m", "snakeik", "view", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "127.0.0.1" in res.stdout and "--no-browser" in res.stdout
    res = subprocess.run(
        [sys.executable, "-m", "snakeik", "view", "paper-4link", "--port", "70000", "--no-browser"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and "--port" in res.stderr


def test_other_host_warns(capsys: pytest.CaptureFixture[str]) -> None:
    from snakeik.viewer.app import ViewerApp

    with ViewerApp(ViewerSession(snakeik.preset("paper-2link")), host="0.0.0.0", port=0):
        pass
    assert "no authentication" in capsys.readouterr().err


def test_client_closing_mid_update_and_rapid_drags(tmp_path: Path) -> None:
    """A websocket client that vanishes while updates stream out does not stop the server."""
    import socket

    import viser
    from websockets.sync.client import connect

    from snakeik.viewer.app import ViewerApp

    session = ViewerSession.from_input(load_input("paper_fig9"))
    robot = session.robot
    targets = snakeik.fk(robot, np.random.default_rng(5).uniform(-1, 1, (300, 4)))
    with ViewerApp(session, port=0) as app:
        ws = connect(
            app.url.replace("http", "ws"), subprotocols=[f"viser-v{viser.__version__}"], open_timeout=20
        )
        got = 0
        try:
            ws.recv(timeout=20)  # the scene arrives
            got = 1
        except TimeoutError:
            pass
        done = threading.Event()

        def drag() -> None:
            for t in targets:
                app.submit("target", list(t), source="gizmo")
            done.set()

        th = threading.Thread(target=drag)
        th.start()
        # vanish mid-stream: no close handshake, the TCP connection just goes
        ws.socket.shutdown(socket.SHUT_RDWR)
        ws.socket.close()
        th.join(60)
        assert done.is_set()
        assert app.wait_idle(30)
        assert np.linalg.norm(session.view.tip - targets[-1]) <= TOL_MM
        # a new client still gets a working page
        ws2 = connect(
            app.url.replace("http", "ws"), subprotocols=[f"viser-v{viser.__version__}"], open_timeout=20
        )
        assert ws2.recv(timeout=20)
        ws2.close()
        app.submit("target", list(targets[0]))
        assert app.wait_idle() and np.linalg.norm(session.view.tip - targets[0]) <= TOL_MM
    assert got == 1


@pytest.fixture(scope="module")
def fuzz_app() -> object:
    from snakeik.viewer.app import ViewerApp

    app = ViewerApp(ViewerSession.from_input(load_input("paper_fig9")), port=0)
    yield app
    app.close()


@settings(max_examples=150, deadline=None)
@given(
    kind=st.sampled_from(
        ["target", "theta1", "method", "criterion", "branch", "ghosts", "lead_only", "time", "?"]
    ),
    value=st.one_of(_junk, st.lists(_junk, min_size=3, max_size=3)),
)
def test_fuzz_app_messages(fuzz_app: object, kind: str, value: object) -> None:
    """What a browser could send to any control: refused at the door or in the page, the server goes on."""
    from snakeik.viewer.app import ViewerApp

    assert isinstance(fuzz_app, ViewerApp)
    try:
        fuzz_app.submit(kind, value)
    except RefusedValue as exc:
        assert str(exc)
    assert fuzz_app.wait_idle(20.0)
    v = fuzz_app.session.view
    assert np.all(np.isfinite(v.q)) and np.all(np.isfinite(v.joints_mm))
    assert not fuzz_app.message.startswith("refused: internal error"), fuzz_app.message


def test_gizmo_and_handle_refuse_bool_positions(fuzz_app: object) -> None:
    """Issue #26: the viewer applied x = True as 1 mm (a float conversion before the page's checks)."""
    from types import SimpleNamespace

    from snakeik.viewer.app import ViewerApp

    assert isinstance(fuzz_app, ViewerApp)
    before = fuzz_app.session.target
    event = SimpleNamespace(client=object(), target=SimpleNamespace(position=(True, 0.0, 0.0)))
    fuzz_app._on_gizmo(event)
    assert "got a bool" in fuzz_app.message
    fuzz_app.wait_idle()
    t = fuzz_app.session.target
    assert (t is None and before is None) or np.array_equal(t, before)


def test_tool_axis_is_the_tip_frames_x_axis() -> None:
    """The drawn tool axis (docs/aiming.md) starts at the tip and runs TOOL_BEAM_MM along the tip's x axis."""
    from snakeik.viewer.app import TOOL_BEAM_MM, ViewerApp
    from snakeik.viewer.geometry import MM_TO_SCENE

    session = ViewerSession.from_input(load_input("paper_fig9"))
    with ViewerApp(session, port=0) as app:
        assert not app.h_tool.visible
        q = np.array([0.3, -0.5, 0.7, 0.2])
        app.submit("q", (q, None))
        assert app.wait_idle()
        app.h_tool.visible = True  # as the "tool axis" box does
        app.h_tool.points = app._tool_segment(session.view)
        frame = np.asarray(snakeik.fk_frames(session.robot, session.view.q))[-1]
        seg = np.asarray(app.h_tool.points, dtype=float)[0] / MM_TO_SCENE
        np.testing.assert_allclose(seg[0], frame[:3, 3], atol=1e-3)
        np.testing.assert_allclose(seg[1] - seg[0], TOOL_BEAM_MM * frame[:3, 0], atol=1e-3)


def test_mesh_organs_are_drawn_as_their_surfaces_with_clearance() -> None:
    """A scene with organs from patient images (abdomen_demo): each mesh is drawn as its surface and the
    session's clearance is the exact capsule-mesh clearance."""
    pytest.importorskip("nibabel")
    from snakeik.safety.scene import load_scene
    from snakeik.viewer.app import ViewerApp
    from snakeik.viewer.geometry import MM_TO_SCENE

    scene = load_scene("abdomen_demo")
    session = ViewerSession.from_input(load_input("abdomen_demo"))
    assert session.obstacles.names == ("liver", "stomach", "kidney")
    with ViewerApp(session, port=0) as app:
        assert len(app.h_organs) == 3
        for handle, mesh in zip(app.h_organs, scene.meshes, strict=True):
            np.testing.assert_allclose(np.asarray(handle.vertices) / MM_TO_SCENE, mesh.vertices, atol=1e-3)
            assert np.asarray(handle.faces).shape == mesh.faces.shape
        q = np.array([0.3, -0.5, 0.7, 0.2])
        app.submit("q", (q, None))
        assert app.wait_idle()
        want = check_collisions(
            session.robot, session.view.q, scene.obstacles, link_radius=session.link_radius
        )
        assert session.view.min_clearance_mm == pytest.approx(float(want.min_clearance_mm), abs=1e-9)


def _aim_pose(robot, q, s):
    F = np.asarray(snakeik.fk_frames(robot.with_insertion(s), q))[-1]
    return F[:3, 3], F[:3, 0]


def _angle(a, b) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)))


def test_aiming_the_tool_solves_position_and_direction_with_the_stage() -> None:
    """Aim mode (docs/aiming.md): a target and a direction give a pose whose tip and tool axis are on them
    (by FK of the robot with its stage moved); aiming off returns to position-only IK; bad directions and
    robots the aim solver does not take are refused."""
    session = ViewerSession.from_input(load_input("paper_fig9"))
    robot = session.robot
    target, axis = _aim_pose(robot, np.array([0.3, -0.5, 0.7, 0.2]), 5.0)
    session.set_target(target)
    v = session.set_direction(axis * 3.0)  # normalised
    assert v.reached and v.status == "REACHED"
    tip, got = _aim_pose(robot, v.q, v.insertion)
    assert np.linalg.norm(tip - target) < 1e-6 and _angle(got, axis) < 1e-6
    np.testing.assert_allclose(v.direction, axis, atol=1e-12)
    assert v.error_rad < 1e-6 and v.as_dict()["direction"] == pytest.approx(axis.tolist())
    # a new target keeps the direction
    t2 = target + np.array([0.5, -0.3, 0.2])
    v2 = session.set_target(t2)
    tip2, got2 = _aim_pose(robot, v2.q, v2.insertion)
    assert v2.reached and np.linalg.norm(tip2 - t2) < 1e-6 and _angle(got2, axis) < 1e-6
    # a direction the tool cannot take at that target says so, with its errors
    v4 = session.set_direction(-axis)
    assert v4.reached or "aim missed" in v4.message
    v3 = session.set_direction(None)
    assert v3.direction is None and v3.reached and v3.error_rad == 0.0
    for bad in ([0.0, 0.0, 0.0], [True, 0.0, 0.0], [1.0, 2.0], "x"):
        with pytest.raises(RefusedValue):
            session.set_direction(bad)
    two = ViewerSession(snakeik.preset("paper-2link"))
    with pytest.raises(RefusedValue, match="aiming is not available"):
        two.set_direction([1.0, 0.0, 0.0])


def test_the_aim_gizmo_sets_the_direction() -> None:
    """The rotation gizmo at the target: shown while aiming with its x axis on the direction; dragging it
    (its quaternion, as the browser sends it) re-aims the tool."""
    from types import SimpleNamespace

    from snakeik.viewer.app import ViewerApp
    from snakeik.viewer.geometry import MM_TO_SCENE, frame_with_x, wxyz_to_rotation

    session = ViewerSession.from_input(load_input("paper_fig9"))
    robot = session.robot
    target, axis = _aim_pose(robot, np.array([0.3, -0.5, 0.7, 0.2]), 5.0)
    with ViewerApp(session, port=0) as app:
        assert not app.h_aim.visible
        app.submit("target", target)
        app.submit("direction", axis)
        assert app.wait_idle()
        assert app.h_aim.visible
        np.testing.assert_allclose(np.asarray(app.h_aim.position) / MM_TO_SCENE, target, atol=1e-3)
        np.testing.assert_allclose(wxyz_to_rotation(app.h_aim.wxyz)[:, 0], axis, atol=1e-9)
        # drag: a slightly turned frame
        turned = axis + np.array([0.0, 0.05, -0.03])
        turned /= np.linalg.norm(turned)
        event = SimpleNamespace(
            client=object(), target=SimpleNamespace(wxyz=rotation_to_wxyz(frame_with_x(turned)))
        )
        app._on_aim_gizmo(event)
        assert app.wait_idle()
        v = session.view
        np.testing.assert_allclose(v.direction, turned, atol=1e-9)
        tip, got = _aim_pose(robot, v.q, v.insertion)
        assert v.reached and np.linalg.norm(tip - target) < 1e-6 and _angle(got, turned) < 1e-6
        app.submit("direction", None)
        assert app.wait_idle()
        assert not app.h_aim.visible and session.view.direction is None
