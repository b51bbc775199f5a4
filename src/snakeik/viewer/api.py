"""``snakeik.viewer.show``: the viewer from a notebook or a script."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from snakeik.model.robot import Robot
from snakeik.model.tolerances import LINK_RADIUS_MM
from snakeik.model.validate import as_joints
from snakeik.viewer.results import Playback, load_input, playback_from_plan
from snakeik.viewer.session import View, ViewerSession

__all__ = ["ViewerHandle", "show"]


class ViewerHandle:
    """A running viewer, updated from code.

    Use :meth:`set_q` to show a configuration, :meth:`set_target` to solve for a tip
    target as the page does, :meth:`play` to play a plan, :meth:`close` to stop the
    server (also on leaving a ``with`` block).
    """

    def __init__(self, app: object) -> None:
        from snakeik.viewer.app import ViewerApp

        assert isinstance(app, ViewerApp)
        self._app = app

    @property
    def url(self) -> str:
        """``http://127.0.0.1:<port>`` of the page."""
        return self._app.url

    @property
    def session(self) -> ViewerSession:
        """The logic behind the page."""
        return self._app.session

    @property
    def view(self) -> View:
        """What the page shows now."""
        return self._app.session.view

    def set_q(self, q: ArrayLike, insertion: float | None = None, *, wait: bool = True) -> View:
        """Show joint angles ``q`` (n,) rad (and a stage position, mm)."""
        qa = as_joints(q, self._app.session.robot.n, "q")
        if qa.shape != (self._app.session.robot.n,):
            raise ValueError(f"q must have shape ({self._app.session.robot.n},), got {qa.shape}")
        self._app.playing = False
        self._app.submit("q", (np.array(qa), insertion))
        if wait:
            self._app.wait_idle()
        return self.view

    def set_target(self, target: ArrayLike, *, wait: bool = True) -> View:
        """Solve for tip target (3,) mm with the page's method and show it."""
        # the elements as given (a float conversion here made True 1 mm): the page's checks refuse bools
        value = list(target) if isinstance(target, (list, tuple)) else list(np.asarray(target).reshape(-1))
        self._app.submit("target", value)
        if wait:
            self._app.wait_idle()
        return self.view

    def play(self, plan: object | None = None, *, speed: float = 1.0) -> None:
        """Play a :class:`~snakeik.motion.follow.FollowPlan`, :class:`~snakeik.motion.path.PathResult` or
        :class:`~snakeik.viewer.results.Playback` (default: the one loaded) from its start."""
        from snakeik.viewer.validate import check_number

        self._app.speed = check_number(speed, "speed", 0.01, 1000.0)
        self._app.play(None if plan is None else playback_from_plan(plan))

    @property
    def playing(self) -> bool:
        return self._app.playing

    def screenshot(self) -> Path | None:
        """Save what the first connected browser shows as a PNG (``None`` without a browser)."""
        return self._app.screenshot()

    def close(self) -> None:
        """Stop the server."""
        self._app.close()

    def __enter__(self) -> ViewerHandle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ViewerHandle({self.url!r}, robot={self._app.session.robot.name!r})"


def show(
    robot: Robot | str,
    q: ArrayLike | None = None,
    scene: object | None = None,
    *,
    plan: object | None = None,
    host: str = "127.0.0.1",
    port: int = 0,
    open_browser: bool = False,
    link_radius: float | None = None,
    save_dir: str | Path = ".",
) -> ViewerHandle:
    """Open the viewer on ``robot`` and return a handle to update it from code.

    Parameters
    ----------
    robot : Robot or str
        The robot, or anything ``snakeik view`` opens (preset, scene, result file).
    q : array_like, shape (n,), optional
        Joint angles to show first, rad.
    scene : Scene, Spheres, Obstacles, MeshObstacle, str or None
        Organs (and lines) to draw: a :class:`~snakeik.safety.scene.Scene`, a scene
        name/file, or :class:`~snakeik.safety.obstacles.Spheres`.
    plan : FollowPlan or PathResult or Playback, optional
        A motion to load for playback (``handle.play()`` starts it).
    host : str
        Bind address (default ``127.0.0.1``; another prints a warning, no authentication).
    port : int
        Port (default 0: a free one).
    open_browser : bool
        Open the page in the default browser.
    link_radius : float, optional
        Capsule radius, mm (default: the scene's, else ``LINK_RADIUS_MM``).
    save_dir : str or Path
        Where screenshots and saved configurations go.

    Returns
    -------
    ViewerHandle
        ``handle.url``, ``handle.set_q(q)``, ``handle.play(plan)``, ``handle.close()``.
    """
    from snakeik.safety.obstacles import Obstacles
    from snakeik.safety.scene import Scene
    from snakeik.viewer.app import ViewerApp

    if isinstance(robot, Robot):
        lines: list[np.ndarray] = []
        obstacles = None
        radius = LINK_RADIUS_MM
        via = None
        name = robot.name
        if isinstance(scene, (str, Path)):
            scene_in = load_input(scene)
            obstacles, lines, radius, via, name = (
                scene_in.obstacles,
                list(scene_in.lines),
                scene_in.link_radius,
                scene_in.via_points,
                scene_in.name,
            )
        elif isinstance(scene, Scene):
            obstacles, radius = scene.obstacles, float(scene.link_radius)
            if scene.path is not None:
                lines = [scene.path.dense()]
                via = scene.via_points()
            name = scene.name or robot.name
        elif scene is not None:
            obstacles = Obstacles.coerce(scene)
        session = ViewerSession(
            robot,
            obstacles,
            link_radius=radius if link_radius is None else link_radius,
            lines=lines,
            via_points=via,
            q=q,
            name=name,
        )
    elif isinstance(robot, (str, Path)):
        session = ViewerSession.from_input(load_input(robot))
        if q is not None:
            session.set_q(q)
    else:
        raise TypeError(f"robot must be a Robot or a name/file, got {type(robot).__name__}")
    if plan is not None:
        pb: Playback = playback_from_plan(plan)
        if pb.q.shape[1] != session.robot.n:
            raise ValueError(f"plan has {pb.q.shape[1]} joints, robot {session.robot.n}")
        session.playback = pb
    app = ViewerApp(session, host=host, port=port, save_dir=save_dir)
    if open_browser:
        app.open_browser()
    return ViewerHandle(app)
