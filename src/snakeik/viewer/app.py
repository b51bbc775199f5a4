"""The viser wiring: turn a :class:`~snakeik.viewer.session.ViewerSession` into a page.

Every value from the browser goes through :mod:`snakeik.viewer.validate` in the
callback (a refused value is shown in the page, never raised), then into a
:class:`~snakeik.viewer.latest.LatestQueue`.  The thread that queued it then drains the
queue itself, unless another thread is draining already (that one picks the new
request up): one thread at a time applies the newest request of each kind to the
session and sends the scene update, and no hand-over to a worker thread sits between
a drag and its update.  A browser that
closes mid-update costs nothing: updates are broadcast to whoever is connected.
Scene units are metres (:data:`snakeik.viewer.geometry.MM_TO_SCENE`).

viser (``pip install "snakeik[viewer]"``) is imported when a :class:`ViewerApp` is
made, never by ``import snakeik``.
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
import traceback
import webbrowser
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.redundancy import CRITERIA
from snakeik.model.files import atomic_write
from snakeik.viewer.frames import quiet_bad_messages
from snakeik.viewer.geometry import (
    MM_TO_SCENE,
    capsule_instances,
    frame_camera,
    frame_with_x,
    rotation_to_wxyz,
    unit_cylinder,
    unit_sphere,
    wxyz_to_rotation,
)
from snakeik.viewer.latest import LatestQueue, Request
from snakeik.viewer.png import write_png
from snakeik.viewer.results import Playback
from snakeik.viewer.session import BRANCHES, View, ViewerSession
from snakeik.viewer.validate import RefusedValue, check_choice, check_direction, check_number, check_target

__all__ = ["LOCAL_HOSTS", "ViewerApp", "import_viser"]

#: Hosts that keep the viewer on this machine; any other prints a warning (no authentication).
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
#: Frames per second of playback.
PLAYBACK_FPS = 30.0

_LINK_RGB = (45, 95, 170)
_LEAD_RGB = (20, 150, 120)
_HIT_RGB = (230, 40, 40)
_BALL_RGB = (120, 120, 130)
_ORGAN_RGB = (220, 130, 140)
_LINE_RGB = (40, 90, 200)
_GHOST_RGB = (175, 175, 190)
_REACHED_RGB = (40, 180, 60)
_MISSED_RGB = (240, 150, 20)
_NEAREST_RGB = (200, 30, 30)
_TOOL_RGB = (250, 190, 20)

#: Length of the drawn tool axis beyond the tip (the "beam", docs/aiming.md), mm.
TOOL_BEAM_MM = 40.0


def import_viser() -> Any:
    """``import viser`` with a message naming the extra when it is missing."""
    try:
        import viser
    except ModuleNotFoundError as exc:  # pragma: no cover - the test extra installs viser
        raise ModuleNotFoundError(
            f'the viewer needs viser ({exc.msg}); install it with pip install "snakeik[viewer]"'
        ) from None
    return viser


def _fmt(v: float, unit: str, digits: int = 3) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.{digits}g} {unit}"


class ViewerApp:
    """A running viewer: a viser server, its scene and GUI, and the loop that updates them.

    Parameters
    ----------
    session : ViewerSession
        The logic (robot, scene, choices).
    host : str
        Address to bind (default ``127.0.0.1``; any other prints a warning: the viewer
        has no authentication).
    port : int
        Port (0: a free one).
    save_dir : str or Path
        Where screenshots and saved configurations go.
    state_file : str or Path, optional
        Write the current state as JSON here (atomically) after every update, for
        scripts and tests.
    """

    def __init__(
        self,
        session: ViewerSession,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        save_dir: str | Path = ".",
        state_file: str | Path | None = None,
        label: str = "snakeik",
    ) -> None:
        if not isinstance(host, str) or not host:
            raise ValueError(f"host must be a non-empty string, got {host!r}")
        port = int(check_number(port, "port", 0, 65535))
        if host not in LOCAL_HOSTS:
            print(
                f"snakeik view: warning: binding {host}: the viewer has no authentication; "
                "anyone who can reach this address can use it",
                file=sys.stderr,
            )
        viser = import_viser()
        if port == 0:
            port = _free_port(host)
        self.session = session
        self.save_dir = Path(save_dir)
        self.state_file = None if state_file is None else Path(state_file)
        self.server = viser.ViserServer(host=host, port=port, label=label, verbose=False)
        quiet_bad_messages(self.server)  # a malformed websocket frame: one line, no traceback
        self.queue = LatestQueue()
        #: (kind, seconds from queueing to the update sent) of the latest requests applied
        self.latencies_s: deque[tuple[str, float]] = deque(maxlen=10_000)
        #: the latest of those per kind
        self.last_latency_s: dict[str, float] = {}
        self.updates = 0
        #: requests applied (refused ones included)
        self.applied = 0
        self.message = ""
        #: the playback time last applied (s); the player's own clock runs ahead of it
        self.play_time = 0.0 if session.playback is None else float(session.playback.t[0])
        self._clock = self.play_time
        self.playing = False
        self.speed = 1.0
        self._lock = threading.RLock()
        self._processed = threading.Condition()
        self._drain_lock = threading.Lock()
        self._state_lock = threading.Lock()
        self._stop = threading.Event()
        self._build()
        self._push(session.view)
        self._player = threading.Thread(target=self._play_loop, name="snakeik-view-player", daemon=True)
        self._player.start()

    # ------------------------------------------------------------------ addresses
    @property
    def url(self) -> str:
        """``http://host:port`` of the page."""
        host = self.server.get_host()
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        if ":" in shown:
            shown = f"[{shown}]"
        return f"http://{shown}:{self.server.get_port()}"

    def open_browser(self) -> None:
        """Open the page in the default browser (if there is one)."""
        webbrowser.open(self.url)

    # ------------------------------------------------------------------ building the page
    def _build(self) -> None:
        s = self.session
        server = self.server
        scene, gui = server.scene, server.gui
        scene.set_up_direction("+z")
        v = s.view
        robot = s.robot
        n = robot.n
        # camera: the robot straight and as loaded, the organs and the lines fill the view
        pts = [v.joints_mm, s.via_points]
        pts.extend(s.lines)
        if s.playback is not None:
            pts.append(s.playback.targets)
        radii = [np.zeros(len(p)) for p in pts]
        if len(s.obstacles.spheres):
            pts.append(s.obstacles.spheres.centers)
            radii.append(s.obstacles.spheres.radii)
        for mesh in s.obstacles.meshes:
            pts.append(mesh.bounds)
            radii.append(np.zeros(2))
        cam = frame_camera(np.concatenate(pts), np.concatenate(radii))
        self.camera = cam
        server.initial_camera.position = cam.position
        server.initial_camera.look_at = cam.look_at
        server.initial_camera.up = (0.0, 0.0, 1.0)

        @server.on_client_connect
        def _(client: Any) -> None:
            client.camera.near = max(cam.radius * 1e-3, 1e-5)
            client.camera.far = cam.radius * 100.0
            client.camera.position = cam.position
            client.camera.look_at = cam.look_at
            if self.state_file is not None:  # scripts and tests see the camera (to aim the mouse)
                client.camera.on_update(lambda _camera: self._write_state())

        size = 4.0 * cam.radius
        self.h_grid = scene.add_grid(
            "/grid",
            size,
            size,
            cell_size=0.01,
            section_size=0.05,
            position=(cam.look_at[0], cam.look_at[1], 0.0),
        )
        axis = cam.radius * 0.25
        self.h_world = scene.add_frame("/world_frame", axes_length=axis, axes_radius=axis * 0.03)
        base = robot.base_pose
        self.h_base = scene.add_frame(
            "/base_frame",
            axes_length=axis * 0.7,
            axes_radius=axis * 0.025,
            wxyz=rotation_to_wxyz(base[:3, :3]),
            position=base[:3, 3] * MM_TO_SCENE,
        )
        self.h_joint_frames = scene.add_batched_axes(
            "/joint_frames",
            rotation_to_wxyz(v.frames[:, :3, :3]),
            v.frames[:, :3, 3] * MM_TO_SCENE,
            axes_length=axis * 0.4,
            axes_radius=axis * 0.015,
            visible=False,
        )
        # organs, lines, via-points
        self.h_organs = []
        spheres = s.obstacles.spheres
        for i in range(len(spheres)):
            self.h_organs.append(
                scene.add_icosphere(
                    f"/organs/{i}_{_safe(spheres.names[i])}",
                    radius=float(spheres.radii[i]) * MM_TO_SCENE,
                    color=_ORGAN_RGB,
                    opacity=0.55,
                    position=spheres.centers[i] * MM_TO_SCENE,
                )
            )
        for k, mesh in enumerate(s.obstacles.meshes):  # organs from patient images, drawn as their surfaces
            self.h_organs.append(
                scene.add_mesh_simple(
                    f"/organs/{len(spheres) + k}_{_safe(mesh.name)}",
                    vertices=(mesh.vertices * MM_TO_SCENE).astype(np.float32),
                    faces=mesh.faces.astype(np.uint32),
                    color=_ORGAN_RGB,
                    opacity=0.55,
                )
            )
        self.h_lines = []
        for k, line in enumerate(s.lines):
            if len(line) >= 2:
                segs = np.stack([line[:-1], line[1:]], axis=1) * MM_TO_SCENE
                self.h_lines.append(
                    scene.add_line_segments(
                        f"/lines/{k}", segs, _LINE_RGB, thickness=2.0, thickness_units="screen"
                    )
                )
        marks = (
            s.via_points if len(s.via_points) else (s.playback.targets if s.playback is not None else None)
        )
        sphere = unit_sphere()
        self.h_via = None
        if marks is not None and len(marks):
            self.h_via = scene.add_batched_meshes_simple(
                "/lines/via_points",
                sphere.vertices,
                sphere.faces,
                np.tile((1.0, 0, 0, 0), (len(marks), 1)),
                marks * MM_TO_SCENE,
                batched_scales=np.full(len(marks), 1.2 * MM_TO_SCENE),
                batched_colors=(30, 30, 30),
            )
        # the robot: the collision checker's capsules
        cyl = unit_cylinder()
        caps = capsule_instances(v.joints_mm, s.link_radius)
        self.h_links = scene.add_batched_meshes_simple(
            "/robot/links",
            cyl.vertices,
            cyl.faces,
            caps.link_wxyzs,
            caps.link_positions,
            batched_scales=caps.link_scales,
            batched_colors=self._link_colors(v),
            side="double",
            lod="off",
        )
        self.h_balls = scene.add_batched_meshes_simple(
            "/robot/joints",
            sphere.vertices,
            sphere.faces,
            np.tile((1.0, 0, 0, 0), (n + 1, 1)),
            caps.ball_positions,
            batched_scales=np.full(n + 1, caps.ball_scale),
            batched_colors=_BALL_RGB,
            lod="off",
        )
        self.h_ghosts = scene.add_line_segments(
            "/robot/ghosts",
            np.zeros((1, 2, 3)),
            _GHOST_RGB,
            thickness=1.5,
            thickness_units="screen",
            visible=False,
        )
        # the tool axis: the tip frame's x axis, drawn as a beam from the tip (docs/aiming.md)
        self.h_tool = scene.add_line_segments(
            "/robot/tool_axis",
            self._tool_segment(v),
            _TOOL_RGB,
            thickness=3.0,
            thickness_units="screen",
            visible=False,
        )
        # the target
        t0 = v.tip if v.target is None else v.target
        tr = max(1.5, 0.6 * s.link_radius) * MM_TO_SCENE
        self.h_target = scene.add_icosphere(
            "/target/marker", radius=tr, color=_REACHED_RGB, position=t0 * MM_TO_SCENE
        )
        self.h_nearest = scene.add_icosphere(
            "/target/nearest", radius=tr, color=_NEAREST_RGB, position=t0 * MM_TO_SCENE, visible=False
        )
        self.h_miss = scene.add_line_segments(
            "/target/miss",
            np.zeros((1, 2, 3)),
            _NEAREST_RGB,
            thickness=2.0,
            thickness_units="screen",
            visible=False,
        )
        self.h_gizmo = scene.add_transform_controls(
            "/target/gizmo",
            scale=cam.radius * 0.35,
            disable_rotations=True,
            position=t0 * MM_TO_SCENE,
            depth_test=False,
        )
        self.h_gizmo.on_update(self._on_gizmo)
        # aiming the tool (docs/aiming.md): a rotation gizmo at the target whose x axis is the tool direction
        self.h_aim = scene.add_transform_controls(
            "/target/aim",
            scale=cam.radius * 0.25,
            disable_axes=True,
            disable_sliders=True,
            position=t0 * MM_TO_SCENE,
            depth_test=False,
            visible=False,
        )
        self.h_aim.on_update(self._on_aim_gizmo)
        self._build_gui(gui, t0)

    def _build_gui(self, gui: Any, t0: NDArray[np.float64]) -> None:
        s = self.session
        b = s.target_bound_mm
        gui.add_markdown(
            f"**{_md(s.name)}** — robot `{_md(s.robot.name)}` ({s.robot.n} joints); lengths mm, angles rad"
        )
        with gui.add_folder("Target (mm)"):
            self.h_xyz = [
                gui.add_number(axis, float(round(t0[i], 2)), min=-b, max=b, step=0.01)
                for i, axis in enumerate("xyz")
            ]
        for h in self.h_xyz:
            h.on_update(self._on_xyz)
        with gui.add_folder("Solver"):
            self.h_method = gui.add_dropdown("method", s.methods, initial_value=s.method)
            self.h_method.on_update(self._on_choice("method", s.methods))
            self.h_criterion = gui.add_dropdown("criterion", CRITERIA, initial_value=s.criterion)
            self.h_criterion.on_update(self._on_choice("criterion", CRITERIA))
            self.h_branch = gui.add_dropdown("branch", BRANCHES, initial_value=s.branch)
            self.h_branch.on_update(self._on_choice("branch", BRANCHES))
            self.h_theta1 = gui.add_slider("self-motion θ1", -math.pi, math.pi, 0.001, 0.0)
            self.h_theta1.on_update(self._on_theta1)
            self.h_intervals = gui.add_markdown("feasible θ1: -")
            self.h_ghost_box = gui.add_checkbox("ghost fan", False)
            self.h_ghost_box.on_update(self._on_flag("ghosts"))
            if s.robot.n > 4:
                self.h_lead_box = gui.add_checkbox("lead module only", False, hint="IK moves the last module")
                self.h_lead_box.on_update(self._on_flag("lead_only"))
        with gui.add_folder("Aim the tool"):
            self.h_aim_box = gui.add_checkbox(
                "aim (position + direction)", False, hint="drag the rotation gizmo at the target: its x axis"
            )
            self.h_aim_box.on_update(self._on_aim_box)
        self.h_status = gui.add_markdown("")
        self.h_message = gui.add_markdown("")
        with gui.add_folder("Show"):
            for label, handles, on in (
                ("world frame", [self.h_world, self.h_grid], True),
                ("base frame", [self.h_base], True),
                ("joint frames", [self.h_joint_frames], False),
                ("tool axis", [self.h_tool], False),
                ("organs", self.h_organs, True),
                ("lines", self.h_lines + ([self.h_via] if self.h_via is not None else []), True),
            ):
                box = gui.add_checkbox(label, on)
                box.on_update(self._on_visible(handles))
        self.h_time = self.h_play = self.h_speed = None
        pb = s.playback
        if pb is not None:
            with gui.add_folder(f"Playback: {pb.kind}"):
                gui.add_markdown(f"{_md(pb.label)}: {len(pb.t)} states, {pb.duration:.3g} s")
                dur = max(pb.duration, 1e-6)
                self.h_time = gui.add_slider(
                    "time (s)", float(pb.t[0]), float(pb.t[0]) + dur, dur / 1000.0, float(pb.t[0])
                )
                self.h_time.on_update(self._on_time)
                self.h_play = gui.add_button("play / pause")
                self.h_play.on_click(self._on_play)
                self.h_speed = gui.add_number("speed (x)", 1.0, min=0.01, max=1000.0, step=0.01)
                self.h_speed.on_update(self._on_speed)
        with gui.add_folder("Save"):
            shot = gui.add_button("save screenshot")
            shot.on_click(self._on_screenshot)
            js = gui.add_button("save configuration (JSON)")
            js.on_click(lambda event: self._save_config("json"))
            cs = gui.add_button("save configuration (CSV)")
            cs.on_click(lambda event: self._save_config("csv"))
        self.h_saved = gui.add_markdown("")

    # ------------------------------------------------------------------ callbacks: validate, queue
    def _refuse(self, exc: Exception) -> None:
        self.message = f"refused: {exc}"
        self.h_message.content = f"**refused:** {_md(str(exc))}"
        self._write_state()

    def _on_gizmo(self, event: Any) -> None:
        if getattr(event, "client", None) is None:
            return
        try:
            raw = event.target.position
            if any(isinstance(v, (bool, np.bool_)) for v in raw):  # True is not 1 mm (issue #26)
                raise RefusedValue(f"gizmo position must be three numbers, got a bool in {raw!r:.60}")
            pos = np.asarray(raw, dtype=float)
            self.submit("target", pos / MM_TO_SCENE, source="gizmo")
        except (RefusedValue, TypeError, ValueError) as exc:
            self._refuse(exc)

    def _on_aim_box(self, event: Any) -> None:
        if getattr(event, "client", None) is None:
            return
        try:
            if self.h_aim_box.value:  # start from the tool axis shown
                self.submit("direction", self.session.view.frames[-1][:3, 0].tolist())
            else:
                self.submit("direction", None)
        except (RefusedValue, TypeError, ValueError) as exc:
            self.h_aim_box.value = False
            self._refuse(exc)

    def _on_aim_gizmo(self, event: Any) -> None:
        if getattr(event, "client", None) is None:
            return
        try:
            R = wxyz_to_rotation(np.asarray(event.target.wxyz, dtype=float))
            self.submit("direction", R[:, 0].tolist(), source="gizmo")
        except (RefusedValue, TypeError, ValueError) as exc:
            self._refuse(exc)

    def _on_xyz(self, event: Any) -> None:
        if event.client is None:  # our own sync of the fields
            return
        try:
            self.submit("target", [h.value for h in self.h_xyz], source="fields")
        except (RefusedValue, TypeError, ValueError) as exc:
            self._refuse(exc)

    def _on_choice(self, kind: str, choices: tuple[str, ...]) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if event.client is None:
                return
            try:
                self.submit(kind, check_choice(event.target.value, choices, kind))
            except RefusedValue as exc:
                self._refuse(exc)

        return cb

    def _on_theta1(self, event: Any) -> None:
        if event.client is None:
            return
        try:
            self.submit("theta1", check_number(event.target.value, "theta1 (rad)", -math.pi, math.pi))
        except RefusedValue as exc:
            self._refuse(exc)

    def _on_flag(self, kind: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if event.client is None:
                return
            value = event.target.value
            if not isinstance(value, bool):
                self._refuse(RefusedValue(f"{kind} must be true or false, got {value!r:.40}"))
                return
            self.submit(kind, value)

        return cb

    def _on_time(self, event: Any) -> None:
        if event.client is None:
            return
        try:
            self.playing = False
            t = check_number(event.target.value, "time (s)", -1e12, 1e12)
            self._clock = t
            self.submit("time", t)
        except RefusedValue as exc:
            self._refuse(exc)

    def _on_play(self, event: Any) -> None:
        self.toggle_play()

    def _on_speed(self, event: Any) -> None:
        if event.client is None:
            return
        try:
            self.speed = check_number(event.target.value, "speed", 0.01, 1000.0)
        except RefusedValue as exc:
            self._refuse(exc)

    def _on_visible(self, handles: list[Any]) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            on = event.target.value
            if not isinstance(on, bool):
                self._refuse(RefusedValue(f"a show/hide box must be true or false, got {on!r:.40}"))
                return
            for h in handles:
                if on and h is self.h_tool:  # updated only while shown: bring it to the current pose first
                    h.points = self._tool_segment(self.session.view)
                h.visible = on

        return cb

    # ------------------------------------------------------------------ the queue
    def submit(self, kind: str, value: object, *, source: str = "code") -> None:
        """Validate ``value``, queue it and apply the newest request of each kind.

        Kinds: ``"target"`` (3 numbers, mm), ``"theta1"`` (rad), ``"method"``,
        ``"criterion"``, ``"branch"``, ``"ghosts"``, ``"lead_only"`` (bool), ``"time"`` (s),
        ``"q"`` (n angles, rad; with ``insertion`` mm as ``(q, insertion)``), ``"direction"`` (3 numbers:
        aim the tool along them, the stage solved too; None: stop aiming).

        Raises
        ------
        RefusedValue
            For a value the viewer refuses (also shown in the page by the callbacks).
        """
        s = self.session
        if kind == "target":
            value = (check_target(value, s.target_bound_mm), source)
        elif kind == "theta1":
            value = check_number(value, "theta1 (rad)", -math.pi, math.pi)
        elif kind == "time":
            value = check_number(value, "time (s)", -1e12, 1e12)
        elif kind == "method":
            value = check_choice(value, s.methods, "method")
        elif kind == "criterion":
            value = check_choice(value, CRITERIA, "criterion")
        elif kind == "branch":
            value = check_choice(value, BRANCHES, "branch")
        elif kind in ("ghosts", "lead_only"):
            if not isinstance(value, (bool, np.bool_)):
                raise RefusedValue(f"{kind} must be true or false, got {value!r:.40}")
            value = bool(value)
        elif kind == "q":
            if not isinstance(value, tuple) or len(value) != 2:
                raise RefusedValue("q requests are (q (n,) rad, insertion mm or None)")
        elif kind == "direction":
            value = (None if value is None else check_direction(value), source)
        else:
            raise RefusedValue(f"unknown request kind {kind!r:.40}")
        self.queue.put(kind, value)
        self._drain()

    def _drain(self) -> None:
        """Apply everything pending, unless another thread is at it (it will see the new requests)."""
        while not self._stop.is_set():
            if not self._drain_lock.acquire(blocking=False):
                return
            try:
                while requests := self.queue.take_nowait():
                    for req in requests:
                        self._apply(req)
                        self.applied += 1
            finally:
                self._drain_lock.release()
            with self._processed:
                self._processed.notify_all()
            if not self.queue.pending:  # a request queued while we released the lock: go again
                return

    def _apply(self, req: Request) -> None:
        s = self.session
        try:
            with self._lock:
                if req.kind == "target":
                    target, source = cast("tuple[object, str]", req.value)
                    view = s.set_target(target)
                    self._push(view, sync_fields=source != "fields", sync_gizmo=source != "gizmo")
                elif req.kind == "theta1":
                    self._push(s.set_theta1(req.value))
                elif req.kind == "method":
                    self._push(s.set_method(req.value))
                elif req.kind == "criterion":
                    self._push(s.set_criterion(req.value))
                elif req.kind == "branch":
                    self._push(s.set_branch(req.value))
                elif req.kind == "ghosts":
                    self._push(s.set_ghosts(req.value))
                elif req.kind == "lead_only":
                    self._push(s.set_lead_only(req.value))
                elif req.kind == "time":
                    self.play_time = float(req.value)  # type: ignore[arg-type]
                    self._push(s.playback_at(self.play_time), sync_gizmo=False)
                elif req.kind == "q":
                    q, ins = cast("tuple[NDArray[np.float64], float | None]", req.value)
                    self._push(s.set_q(q, ins))
                elif req.kind == "direction":
                    d, source = cast("tuple[NDArray[np.float64] | None, str]", req.value)
                    self._push(s.set_direction(d), sync_aim=source != "gizmo")
                self.message = ""
                self.h_message.content = ""
            lat = time.perf_counter() - req.queued_at
            self.latencies_s.append((req.kind, lat))
            self.last_latency_s[req.kind] = lat
        except RefusedValue as exc:
            self._refuse(exc)
        except Exception as exc:  # never let a callback thread die: show it, log it, go on
            traceback.print_exc(file=sys.stderr)
            self._refuse(
                RefusedValue(f"internal error while applying {req.kind}: {type(exc).__name__}: {exc}")
            )
        self._write_state()

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Wait until every request queued so far is applied or dropped as stale (for code and tests)."""
        end = time.monotonic() + timeout
        with self._processed:
            while self.queue.received - self.queue.dropped > self.applied:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._processed.wait(min(left, 0.05))
        return True

    # ------------------------------------------------------------------ playback
    def toggle_play(self) -> None:
        """Start or pause the playback (from the end: start again)."""
        pb = self.session.playback
        if pb is None:
            self._refuse(RefusedValue("nothing to play"))
            return
        if not self.playing and self._clock >= float(pb.t[-1]):
            self._clock = float(pb.t[0])
        self.playing = not self.playing
        self._write_state()

    def play(self, playback: Playback | None = None) -> None:
        """Play ``playback`` (or the session's) from its start."""
        with self._lock:
            if playback is not None:
                if playback.q.shape[1] != self.session.robot.n:
                    raise ValueError(
                        f"the plan has {playback.q.shape[1]} joints, the robot {self.session.robot.n}"
                    )
                self.session.playback = playback
            if self.session.playback is None:
                raise ValueError("nothing to play: pass a FollowPlan, PathResult or Playback")
            self._clock = float(self.session.playback.t[0])
            self.playing = True

    def _play_loop(self) -> None:
        dt = 1.0 / PLAYBACK_FPS
        last = time.monotonic()
        while not self._stop.wait(dt):
            now = time.monotonic()
            step, last = now - last, now
            pb = self.session.playback
            if not self.playing or pb is None:
                continue
            t = min(self._clock + step * self.speed, float(pb.t[-1]))
            self._clock = t
            if t >= float(pb.t[-1]):
                self.playing = False
            self.queue.put("time", t)
            self._drain()
            if self.h_time is not None:
                with contextlib.suppress(Exception):  # a value the slider refuses: keep playing
                    self.h_time.value = float(min(max(t, self.h_time.min), self.h_time.max))

    # ------------------------------------------------------------------ pushing a view
    def _link_colors(self, v: View) -> NDArray[np.uint8]:
        n = len(v.link_collides)
        colors = np.tile(np.array(_LINK_RGB, dtype=np.uint8), (n, 1))
        if v.lead_start > 0:
            colors[v.lead_start :] = _LEAD_RGB
        colors[v.link_collides] = _HIT_RGB
        return colors

    def _push(
        self, v: View, *, sync_fields: bool = True, sync_gizmo: bool = True, sync_aim: bool = True
    ) -> None:
        """Send ``v`` to the browser(s): robot, target, status (one batch of messages)."""
        s = self.session
        caps = capsule_instances(v.joints_mm, s.link_radius)
        with self.server.atomic():
            self.h_links.batched_positions = caps.link_positions.astype(np.float32)
            self.h_links.batched_wxyzs = caps.link_wxyzs.astype(np.float32)
            self.h_links.batched_scales = caps.link_scales.astype(np.float32)
            self.h_links.batched_colors = self._link_colors(v)
            self.h_balls.batched_positions = caps.ball_positions.astype(np.float32)
            if self.h_joint_frames.visible:
                self.h_joint_frames.batched_wxyzs = rotation_to_wxyz(v.frames[:, :3, :3]).astype(np.float32)
                self.h_joint_frames.batched_positions = (v.frames[:, :3, 3] * MM_TO_SCENE).astype(np.float32)
            if self.h_tool.visible:
                self.h_tool.points = self._tool_segment(v)
            self._push_target(v, sync_fields, sync_gizmo)
            self._push_aim(v, sync_aim)
            self._push_ghosts(v)
            self._push_text(v)
        self.updates += 1

    @staticmethod
    def _tool_segment(v: View) -> NDArray[np.float32]:
        """The tool axis as one segment (1, 2, 3) in scene units: tip -> tip + TOOL_BEAM_MM * x_tip."""
        tip = v.frames[-1][:3, 3]
        end = tip + TOOL_BEAM_MM * v.frames[-1][:3, 0]
        return (np.array([[tip, end]]) * MM_TO_SCENE).astype(np.float32)

    def _push_target(self, v: View, sync_fields: bool, sync_gizmo: bool) -> None:
        if v.target is None:
            self.h_nearest.visible = False
            self.h_miss.visible = False
            return
        pos = v.target * MM_TO_SCENE
        self.h_target.position = pos
        self.h_target.color = _REACHED_RGB if v.reached else _MISSED_RGB
        if sync_gizmo:
            self.h_gizmo.position = pos
        if sync_fields:
            for h, x in zip(self.h_xyz, v.target, strict=True):
                h.value = float(x)
        if v.nearest_point is not None and not v.reached:
            near = v.nearest_point * MM_TO_SCENE
            self.h_nearest.position = near
            self.h_nearest.visible = True
            self.h_miss.points = np.array([[pos, near]], dtype=np.float32)
            self.h_miss.visible = True
        else:
            self.h_nearest.visible = False
            self.h_miss.visible = False

    def _push_aim(self, v: View, sync: bool) -> None:
        """The direction gizmo: shown at the target while aiming, its x axis the direction asked for."""
        aiming = v.direction is not None and v.target is not None
        self.h_aim.visible = aiming
        if not aiming:
            return
        assert v.direction is not None and v.target is not None
        self.h_aim.position = v.target * MM_TO_SCENE
        if sync:
            self.h_aim.wxyz = rotation_to_wxyz(frame_with_x(v.direction))

    def _push_ghosts(self, v: View) -> None:
        g = v.ghosts_mm
        if g.shape[0] == 0:
            if self.h_ghosts.visible:
                self.h_ghosts.visible = False
            return
        segs = np.stack([g[:, :-1], g[:, 1:]], axis=2).reshape(-1, 2, 3) * MM_TO_SCENE
        self.h_ghosts.points = segs.astype(np.float32)
        self.h_ghosts.visible = True

    def _push_text(self, v: View) -> None:
        q = ", ".join(f"{x:+.4f}" for x in v.q)
        hits = [int(i) + 1 for i in np.flatnonzero(v.link_collides)]
        lines = [
            f"**status:** {v.status}" + ("" if v.reached else " (not reached)"),
            f"**error:** {v.error_mm:.3g} mm &nbsp; **solve:** {v.solve_us:.0f} µs ({v.method})",
            f"**min clearance:** {_fmt(v.min_clearance_mm, 'mm')}"
            + (f" &nbsp; **collisions:** links {hits}" if hits else ""),
            f"**q (rad):** {q}",
        ]
        if v.nearest_point is not None and not v.reached:
            lines.append(
                "**nearest reachable point (mm):** " + ", ".join(f"{x:.3f}" for x in v.nearest_point)
            )
        if v.lead_start:
            lines.append(
                f"IK moves joints {v.lead_start + 1}..{len(v.q)} (the lead); the body keeps its angles"
            )
        if v.message:
            lines.append(f"**note:** {_md(v.message)}")
        self.h_status.content = "  \n".join(lines)
        if v.theta1 is not None:
            iv = " \N{UNION} ".join(f"[{a:.3f}, {b:.3f}]" for a, b in v.intervals) or "none (unreachable)"
            br = "" if v.branch is None else f", branch {v.branch}"
            self.h_intervals.content = f"feasible θ1 (rad): {iv}; now {v.theta1:.3f}{br}"
            self.h_theta1.value = float(np.clip(round(v.theta1, 3), -math.pi, math.pi))
        elif v.target is None:
            self.h_intervals.content = "feasible θ1: - (no target: set one to see its self-motion)"
        elif not self.session.exact_available():
            self.h_intervals.content = f"feasible θ1: - (the self-motion needs method exact; now {v.method})"
        else:
            self.h_intervals.content = "feasible θ1: -"

    # ------------------------------------------------------------------ saving
    def _stamp(self) -> str:
        return time.strftime("%Y%m%d-%H%M%S") + f"-{int(time.time() * 1000) % 1000:03d}"

    def _save_config(self, fmt: str) -> Path | None:
        try:
            self.save_dir.mkdir(parents=True, exist_ok=True)
            with self._lock:
                path = self.session.save_config(self.save_dir / f"snakeik_view_{self._stamp()}.{fmt}")
            self.h_saved.content = f"saved {_md(str(path))}"
            self.last_saved = path
            self._write_state()
            return path
        except (OSError, ValueError) as exc:
            self._refuse(RefusedValue(f"cannot save the configuration: {exc}"))
            return None

    def _on_screenshot(self, event: Any) -> None:
        client = event.client
        if client is None:
            clients = list(self.server.get_clients().values())
            if not clients:
                self._refuse(RefusedValue("no browser is connected: nothing to take a screenshot of"))
                return
            client = clients[0]
        self.screenshot(client)

    def screenshot(self, client: Any = None, height: int = 720, width: int = 1280) -> Path | None:
        """Save what a connected browser renders as a PNG in ``save_dir``; ``None`` when none answers."""
        try:
            if client is None:
                clients = list(self.server.get_clients().values())
                if not clients:
                    raise RefusedValue("no browser is connected")
                client = clients[0]
            h = min(height, int(client.camera.image_height) or height)
            w = min(width, int(client.camera.image_width) or width)
            img = client.get_render(height=h, width=w, transport_format="png", timeout=20.0)
            self.save_dir.mkdir(parents=True, exist_ok=True)
            path = write_png(self.save_dir / f"snakeik_view_{self._stamp()}.png", img)
            self.h_saved.content = f"saved {_md(str(path))}"
            self.last_saved = path
            self._write_state()
            return path
        except Exception as exc:  # a browser closed during the render, a timeout, a full disk
            self._refuse(RefusedValue(f"cannot save a screenshot: {type(exc).__name__}: {exc}"))
            return None

    def state(self) -> dict[str, object]:
        """The current state, JSON-ready (what ``state_file`` holds)."""
        d = self.session.view.as_dict()
        pb = self.session.playback
        d.update(
            url=self.url,
            updates=self.updates,
            received=self.queue.received,
            dropped=self.queue.dropped,
            refused=self.message,
            playing=self.playing,
            play_time=self.play_time,
            play_end=None if pb is None else float(pb.t[-1]),
            saved=str(getattr(self, "last_saved", "") or ""),
            criterion=self.session.criterion,
            branch_choice=self.session.branch,
            gizmo_scale=float(self.h_gizmo.scale) if isinstance(self.h_gizmo.scale, (int, float)) else None,
            camera=self._camera_state(),
        )
        return d

    def _camera_state(self) -> dict[str, object] | None:
        """The first connected browser's camera (scene units, OpenCV axes), or ``None``."""
        try:
            for client in list(self.server.get_clients().values())[:1]:
                cam = client.camera
                if cam.update_timestamp == 0.0:
                    return None
                return {
                    "position": [float(x) for x in cam.position],
                    "wxyz": [float(x) for x in cam.wxyz],
                    "fov": float(cam.fov),
                    "width": int(cam.image_width),
                    "height": int(cam.image_height),
                }
        except Exception:  # a browser leaving while we read its camera
            return None
        return None

    def _write_state(self) -> None:
        if self.state_file is None:
            return
        import json

        try:
            with self._state_lock:  # built and written in one go: the last file written is the newest state
                atomic_write(self.state_file, json.dumps(self.state(), allow_nan=False))
        except (OSError, ValueError) as exc:
            print(f"snakeik view: cannot write the state file: {exc}", file=sys.stderr)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Stop the player and the server."""
        self._stop.set()
        self.queue.close()
        self._player.join(timeout=2.0)
        self.server.stop()

    def __enter__(self) -> ViewerApp:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _free_port(host: str) -> int:
    import socket

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)[:40]


def _md(text: str) -> str:
    """``text`` with markdown/HTML metacharacters escaped (names and messages come from files)."""
    out = text
    for c in "\\`*_{}[]()#+!|<>":
        out = out.replace(c, "\\" + c)
    return out
