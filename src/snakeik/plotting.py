"""Matplotlib helpers (optional extra ``snakeik[plot]``; imported lazily).

Shared by the CLI subcommands and the reproduction.  Functions take an existing
3-D axes so callers compose figures; :func:`new_3d_axes` makes one.  All
coordinates are in mm.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.angles import TWO_PI

if TYPE_CHECKING:
    from types import ModuleType

    from matplotlib.figure import Figure

    from snakeik.ik.approach import ApproachMap
    from snakeik.model.robot import Robot
    from snakeik.motion.follow import FollowPlan
    from snakeik.motion.path import PathResult
    from snakeik.safety.obstacles import Obstacles, Spheres

#: A matplotlib 3-D axes (``mpl_toolkits.mplot3d.Axes3D``; untyped upstream).
Axes3D = Any
Points = NDArray[np.float64]


def _plt() -> ModuleType:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ModuleNotFoundError:
        raise ModuleNotFoundError("plotting needs matplotlib: pip install 'snakeik[plot]'") from None
    return plt


def new_3d_axes(title: str = "", figsize: tuple[float, float] = (6, 5)) -> tuple[Figure, Axes3D]:
    """A new figure with one 3-D axes, labelled in mm.

    Parameters
    ----------
    title : str
        Axes title (none if empty).
    figsize : (float, float)
        Figure size, inches.

    Returns
    -------
    fig : matplotlib.figure.Figure
    ax : mpl_toolkits.mplot3d.Axes3D
    """
    plt = _plt()
    fig = plt.figure(figsize=figsize)
    ax = fig.add_subplot(projection="3d")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    if title:
        ax.set_title(title)
    return fig, ax


def draw_robot(
    ax: Axes3D,
    robot: Robot,
    q: ArrayLike,
    *,
    color: str = "C0",
    label: str | None = None,
    alpha: float = 1.0,
    lw: float = 2.5,
) -> Points:
    """Draw the chain for one configuration as links and joint dots.

    Parameters
    ----------
    ax : Axes3D
        Where to draw.
    robot : Robot
        The chain.
    q : array_like, shape (n,)
        Joint angles, rad.
    color : str
        Link color; the tip marker uses it too.
    label : str, optional
        Legend label.
    alpha : float
        Opacity.
    lw : float
        Line width, points.

    Returns
    -------
    ndarray, shape (n + 1, 3)
        The joint points drawn, mm.
    """
    from snakeik.model.kinematics import fk_joints

    pts = fk_joints(robot, q)
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-", color=color, lw=lw, alpha=alpha, label=label)
    ax.scatter(pts[:-1, 0], pts[:-1, 1], pts[:-1, 2], color="k", s=8, alpha=alpha)
    ax.scatter(*pts[-1], color=color, s=20, marker="^", alpha=alpha)
    return pts


def draw_spheres(
    ax: Axes3D,
    centers: ArrayLike,
    radii: ArrayLike,
    *,
    color: str = "tab:red",
    alpha: float = 0.25,
    names: Sequence[str] | None = None,
) -> None:
    """Draw spheres as translucent surfaces.

    Parameters
    ----------
    ax : Axes3D
        Where to draw.
    centers : array_like, shape (m, 3)
        Sphere centers, mm.
    radii : array_like, shape (m,)
        Sphere radii, mm.
    color : str
        Surface color.
    alpha : float
        Opacity.
    names : sequence of str, optional
        A label at each center.
    """
    u, v = np.mgrid[0:TWO_PI:24j, 0 : np.pi : 12j]
    for i, (c, r) in enumerate(zip(np.asarray(centers, float), np.asarray(radii, float), strict=True)):
        ax.plot_surface(
            c[0] + r * np.cos(u) * np.sin(v),
            c[1] + r * np.sin(u) * np.sin(v),
            c[2] + r * np.cos(v),
            color=color,
            alpha=alpha,
            linewidth=0,
        )
        if names is not None:
            ax.text(*c, str(names[i]), fontsize=7)


def draw_obstacles(
    ax: Axes3D,
    obstacles: Spheres | Obstacles | object,
    *,
    color: str = "tab:red",
    alpha: float = 0.25,
    names: bool = True,
) -> Points:
    """Draw obstacles: spheres as translucent surfaces, meshes (organs, lumens) as translucent triangles.

    Parameters
    ----------
    ax : Axes3D
        Where to draw.
    obstacles : Spheres, Obstacles (spheres and meshes), a scene or (centers, radii)
        Obstacles, mm, in the axes' frame (a mesh given in another frame, ``Obstacles.mesh_frame``, is
        moved into it).
    color : str
        Surface color (a lumen, a mesh whose inside is free, is drawn lighter).
    alpha : float
        Opacity.
    names : bool
        A label at each sphere's center and at each mesh's box middle.

    Returns
    -------
    ndarray, shape (p, 3)
        Points that must be in view (the spheres' and meshes' extents), mm.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from snakeik.safety.obstacles import Obstacles as _Obstacles

    obs = _Obstacles.coerce(obstacles)
    sp = obs.spheres
    pts: list[Points] = [np.zeros((0, 3))]
    if len(sp):
        draw_spheres(ax, sp.centers, sp.radii, color=color, alpha=alpha, names=sp.names if names else None)
        pts += [sp.centers - sp.radii[:, None], sp.centers + sp.radii[:, None]]
    for mesh in obs.meshes:
        v = np.asarray(mesh.vertices, dtype=float)
        if obs.mesh_frame is not None:  # x_mesh = F x: back into the axes' frame
            F = obs.mesh_frame
            v = (v - F[:3, 3]) @ F[:3, :3]
        free = getattr(mesh, "interior", "solid") == "free"
        ax.add_collection3d(
            Poly3DCollection(
                v[np.asarray(mesh.faces)],
                facecolor="tab:blue" if free else color,
                alpha=alpha * (0.5 if free else 1.0),
                edgecolor="none",
            )
        )
        lo, hi = v.min(axis=0), v.max(axis=0)
        if names:
            ax.text(*(0.5 * (lo + hi)), str(mesh.name), fontsize=7)
        pts.append(np.stack([lo, hi]))
    return np.vstack(pts)


def set_equal_3d(ax: Axes3D, points: ArrayLike) -> None:
    """Equal aspect for a 3-D axes around some points.

    Parameters
    ----------
    ax : Axes3D
        The axes.
    points : array_like, shape (..., 3)
        Points that must be in view, mm.
    """
    p = np.asarray(points, float).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    mid, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-9)  # 1e-9 mm: one point still gets a view
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)


def fit_3d(
    ax: Axes3D, points: ArrayLike, *, pad: float = 0.04, min_fraction: float = 0.3, zoom: float = 1.0
) -> None:
    """Equal scale on every axis, with the box shaped like the points so they fill the panel.

    :func:`set_equal_3d` puts the points in a cube, so a flat or long scene fills a fraction of
    it; here each axis spans the points' own range (plus ``pad``), and the box aspect follows
    the ranges, so 1 mm is as long on every axis.

    Parameters
    ----------
    ax : Axes3D
        The axes.
    points : array_like, shape (..., 3)
        Points that must be in view, mm.
    pad : float
        Margin on each side, as a fraction of the largest range.
    min_fraction : float
        No axis gets less than this fraction of the largest range (a flat scene keeps some depth).
    zoom : float
        Size of the 3-D box in its panel (matplotlib's ``set_box_aspect`` zoom; 1 leaves
        room for the axis labels in any view, about 1.2 fills the panel).
    """
    p = np.asarray(points, float).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    largest = max(float((hi - lo).max()), 1e-9)  # 1e-9 mm: one point still gets a view
    span = np.maximum(hi - lo, min_fraction * largest) + 2 * pad * largest
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - span[0] / 2, mid[0] + span[0] / 2)
    ax.set_ylim(mid[1] - span[1] / 2, mid[1] + span[1] / 2)
    ax.set_zlim(mid[2] - span[2] / 2, mid[2] + span[2] / 2)
    ax.set_box_aspect(tuple(float(v) for v in span), zoom=zoom)


def label_3d(ax: Axes3D, size: int = 8, nbins: int = 4) -> None:
    """Label the axes of a 3-D panel ``x (mm)``, ``y (mm)``, ``z (mm)``, with at most ``nbins`` ticks each.

    Parameters
    ----------
    ax : Axes3D
        The axes.
    size : int
        Label font size, points (tick labels two points smaller).
    nbins : int
        Most tick intervals per axis (a narrow axis stays legible).
    """
    from matplotlib.ticker import MaxNLocator

    for name in ("x", "y", "z"):
        getattr(ax, f"set_{name}label")(f"{name} (mm)", fontsize=size, labelpad=1)
        getattr(ax, f"{name}axis").set_major_locator(MaxNLocator(nbins=nbins))
    ax.tick_params(labelsize=max(size - 2, 5), pad=0)


def save(fig: Figure, path: str | Path) -> None:
    """Save a figure (120 dpi, tight) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        Output file; its suffix picks the format.
    """
    from snakeik.model.files import atomic_path

    try:
        with atomic_path(path) as tmp:  # a failed write leaves an existing ``path`` untouched
            fig.savefig(tmp, dpi=120, bbox_inches="tight", format=Path(path).suffix[1:] or None)
    finally:
        _plt().close(fig)


def _axes_on(ax: Any) -> bool:
    """Whether an axes draws its axis lines (a 3-D axes keeps that in ``_axis3don``, its
    ``axison`` is always False)."""
    return bool(getattr(ax, "_axis3don", ax.axison))


def unlabelled_axes(fig: Figure) -> list[str]:
    """Axes of a figure that show data but lack an axis label (for tests of paper figures).

    An axes counts when its axis lines are on (a picture with ``set_axis_off`` does not); it
    needs a non-empty x and y label, and a z label when it is 3-D.

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    list of str
        ``"<axes title>: missing x"``-style entries; empty when every axes is labelled.
    """
    missing = []
    for ax in fig.axes:
        if not _axes_on(ax) or ax.get_label() == "<colorbar>":
            continue
        names = ("x", "y", "z") if hasattr(ax, "get_zlabel") else ("x", "y")
        for name in names:
            if not getattr(ax, f"get_{name}label")().strip():
                missing.append(f"{ax.get_title() or '(untitled)'}: missing {name}")
    return missing


def text_overlaps(fig: Figure, *, pad_px: float = 0.0) -> list[tuple[str, str]]:
    """Pairs of texts that overlap on the canvas (for tests that labels stay legible).

    Checked: the free texts of each axes (``ax.text``, e.g. via-point labels) among
    themselves, and every axes title and axis label (x, y and z) against every other title
    and axis label of the figure and the figure's suptitle.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Drawn here (Agg) to know where its texts land.
    pad_px : float
        Extra margin around each text box, pixels.

    Returns
    -------
    list of (str, str)
        The overlapping texts; empty when none overlap.
    """
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]

    def extent(t: Any) -> Any:
        if not hasattr(t, "get_position_3d"):
            return t.get_window_extent(renderer)
        # a 3-D text is placed at its projection only while it is drawn: project it here
        from mpl_toolkits.mplot3d import proj3d

        x, y, z = t.get_position_3d()
        x2, y2, _ = proj3d.proj_transform(x, y, z, t.axes.get_proj())
        old = t.get_position()
        t.set_position((x2, y2))
        try:
            return t.get_window_extent(renderer)
        finally:
            t.set_position(old)

    def boxes(texts: Sequence[Any]) -> list[tuple[str, Any]]:
        return [
            (t.get_text(), extent(t).padded(pad_px))
            for t in texts
            if t.get_visible() and t.get_text().strip()
        ]

    def pairs(items: list[tuple[str, Any]]) -> list[tuple[str, str]]:
        return [
            (a, b)
            for i, (a, box_a) in enumerate(items)
            for b, box_b in items[i + 1 :]
            if box_a.overlaps(box_b)
        ]

    found = []
    for ax in fig.axes:
        found += pairs(boxes(ax.texts))
    titles = [ax.title for ax in fig.axes]
    for ax in fig.axes:
        if _axes_on(ax):
            titles += [getattr(ax, f"{n}axis").label for n in ("x", "y", "z") if hasattr(ax, f"{n}axis")]
    suptitle = getattr(fig, "_suptitle", None)  # matplotlib keeps it private
    if suptitle is not None:
        titles.append(suptitle)
    found += pairs(boxes(titles))
    return found


def panel_overlaps(fig: Figure, *, pad_px: float = 0.0) -> list[tuple[str, str]]:
    """Pairs of axes whose drawn extents (box, axis lines, ticks, tick labels, axis labels) overlap.

    A 3-D box, its tick labels or its z label spilling into the next panel shows here.  Titles
    are left to :func:`text_overlaps` (a title wider than its panel would otherwise count
    against the next panel's y label beside it, which it does not touch).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Drawn here (Agg).
    pad_px : float
        Extra margin around each extent, pixels.

    Returns
    -------
    list of (str, str)
        The overlapping axes, by title (or ``"axes <i>"``); empty when none overlap.
    """
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    from matplotlib.transforms import Bbox

    def extent(ax: Any) -> Any:
        parts = [ax.get_window_extent(renderer)]
        for name in ("x", "y", "z"):
            axis = getattr(ax, f"{name}axis", None)
            box = axis.get_tightbbox(renderer) if axis is not None and _axes_on(ax) else None
            if box is not None and box.width > 0 and box.height > 0:
                parts.append(box)
        return Bbox.union(parts).padded(pad_px)

    boxes = [(ax.get_title() or f"axes {i}", extent(ax)) for i, ax in enumerate(fig.axes) if ax.get_visible()]
    return [
        (a, b) for i, (a, box_a) in enumerate(boxes) for b, box_b in boxes[i + 1 :] if box_a.overlaps(box_b)
    ]


# ---------------------------------------------------------------- follow-the-lead
def _follow_view(ax: Axes3D, plan: FollowPlan, extent: Points, behind_mm: float = 60.0) -> None:
    """Equal-aspect view of the path and the obstacles' ``extent`` plus ``behind_mm`` of the stage axis."""
    pts = [plan.path, plan.path[:1] - behind_mm * plan.robot.base[:3, 0], extent]
    set_equal_3d(ax, np.vstack(pts))


def _clip_kw() -> dict[str, bool]:
    import matplotlib

    major, minor = (int(x) for x in matplotlib.__version__.split(".")[:2])
    return {"axlim_clip": True} if (major, minor) >= (3, 10) else {}


def _frame_indices(plan: FollowPlan, indices: ArrayLike | None) -> NDArray[np.intp]:
    """The plan's configurations to draw: the given ones, or every module step."""
    if indices is None:
        return np.flatnonzero(plan.is_key)
    return np.atleast_1d(np.asarray(indices, dtype=np.intp))


def draw_follow(
    ax: Axes3D,
    plan: FollowPlan,
    indices: ArrayLike | None = None,
    *,
    obstacles: Spheres | Obstacles | None = None,
    cmap: str = "viridis",
    trace_until: int | None = None,
) -> Axes3D:
    """Draw a follow-the-lead plan: the path, the tip's trace and the snake, colored by time.

    Module boundaries are dots; the part of the body behind the view is clipped.

    Parameters
    ----------
    ax : Axes3D
        Where to draw.
    plan : snakeik.motion.follow.FollowPlan
        The motion.
    indices : array_like of int, optional
        Configurations of the plan to draw (default: every module step).
    obstacles : Spheres or Obstacles (spheres and meshes), optional
        Obstacles to draw, mm.
    cmap : str
        Colormap over the drawn configurations.
    trace_until : int, optional
        Last configuration of the tip trace (default: all).

    Returns
    -------
    Axes3D
        ``ax``.
    """
    plt = _plt()
    clip = _clip_kw()
    idx = _frame_indices(plan, indices)
    end = plan.n_states if trace_until is None else int(trace_until) + 1
    ax.plot(*plan.path.T, "--", color="0.5", lw=1, label="path (lumen centre-line)", **clip)
    ax.plot(*plan.tip[:end].T, "-", color="tab:orange", lw=1, alpha=0.9, label="tip trace", **clip)
    colors = plt.get_cmap(cmap)(np.linspace(0.1, 0.9, max(len(idx), 1)))
    lpm = plan.robot.links_per_module
    for c, i in zip(colors, idx, strict=False):  # one color even for no index
        J = plan.joints[i]
        ax.plot(
            *J.T,
            "-",
            color=c,
            lw=2.2,
            label=f"step {plan.step[i]}, stage {plan.insertion[i]:.1f} mm"
            if plan.is_key[i]
            else f"stage {plan.insertion[i]:.1f} mm",
            **clip,
        )
        ax.scatter(*J[::lpm].T, color=c, s=10, **clip)
    extent = draw_obstacles(ax, obstacles) if obstacles is not None else np.zeros((0, 3))
    _follow_view(ax, plan, extent)
    return ax


def plot_follow(
    plan: FollowPlan,
    path: str | Path,
    *,
    obstacles: Spheres | Obstacles | None = None,
    indices: ArrayLike | None = None,
    title: str = "follow-the-lead",
    max_panels: int = 6,
) -> None:
    """Save a figure of the snake at several module steps, one 3-D panel per step.

    Parameters
    ----------
    plan : snakeik.motion.follow.FollowPlan
        The motion.
    path : str or Path
        Output image file.
    obstacles : Spheres or Obstacles (spheres and meshes), optional
        Obstacles to draw, mm.
    indices : array_like of int, optional
        Configurations to show (default: every module step), at most ``max_panels``
        of them, evenly chosen.
    title : str
        Figure title.
    max_panels : int
        Largest number of panels.
    """
    plt = _plt()
    keys = _frame_indices(plan, indices)
    if len(keys) > max_panels:
        keys = keys[np.round(np.linspace(0, len(keys) - 1, max_panels)).astype(int)]
    cols = min(3, len(keys))
    rows = int(np.ceil(len(keys) / cols))
    fig = plt.figure(figsize=(4.2 * cols, 3.8 * rows))
    for j, i in enumerate(keys):
        ax = fig.add_subplot(rows, cols, j + 1, projection="3d")
        draw_follow(ax, plan, [i], obstacles=obstacles, trace_until=int(i))
        ax.set_title(f"step {plan.step[i]} (stage {plan.insertion[i]:.1f} mm)", fontsize=9)
        ax.tick_params(labelsize=6)
    fig.suptitle(title)
    save(fig, path)


def animate_follow(
    plan: FollowPlan,
    path: str | Path,
    *,
    obstacles: Spheres | Obstacles | None = None,
    fps: int = 8,
    title: str = "follow-the-lead",
) -> None:
    """Save an animated GIF of the whole motion (matplotlib.animation + PillowWriter).

    Parameters
    ----------
    plan : snakeik.motion.follow.FollowPlan
        The motion; one frame per configuration.
    path : str or Path
        Output ``.gif`` file.
    obstacles : Spheres or Obstacles (spheres and meshes), optional
        Obstacles to draw, mm.
    fps : int
        Frames per second.
    title : str
        Figure title.
    """
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    clip = _clip_kw()
    fig, ax = new_3d_axes(title, figsize=(6, 5))
    ax.plot(*plan.path.T, "--", color="0.5", lw=1, **clip)
    extent = draw_obstacles(ax, obstacles, names=False) if obstacles is not None else np.zeros((0, 3))
    _follow_view(ax, plan, extent)
    (body,) = ax.plot([], [], [], "-o", color="C0", lw=2.2, ms=2.5, **clip)
    (trace,) = ax.plot([], [], [], "-", color="tab:orange", lw=1, **clip)
    label = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=8)

    def frame(i: int) -> tuple[Any, Any, Any]:
        J = plan.joints[i]
        body.set_data_3d(J[:, 0], J[:, 1], J[:, 2])
        T = plan.tip[: i + 1]
        trace.set_data_3d(T[:, 0], T[:, 1], T[:, 2])
        label.set_text(f"step {plan.step[i]}  stage {plan.insertion[i]:.1f} mm")
        return body, trace, label

    anim = FuncAnimation(fig, frame, frames=plan.n_states, interval=1000 // max(int(fps), 1), blit=False)
    from snakeik.model.files import atomic_path

    try:
        with atomic_path(path) as tmp:  # a failed write leaves an existing ``path`` untouched
            anim.save(str(tmp), writer=PillowWriter(fps=max(int(fps), 1)))
    finally:
        plt.close(fig)


# ---------------------------------------------------------------- via-point paths (snakeik.motion.path)
def draw_path_result(
    ax: Axes3D,
    robot: Robot,
    result: PathResult,
    *,
    obstacles: Spheres | Obstacles | None = None,
    path_points: ArrayLike | None = None,
    color: str = "C0",
    collide_color: str = "tab:red",
    label: str | None = None,
) -> Points:
    """Draw a via-point path run: every posture, the via-points, the path and the obstacles.

    Parameters
    ----------
    ax : Axes3D
        Where to draw.
    robot : Robot
        The chain.
    result : snakeik.motion.path.PathResult
        The run; postures that collide are drawn in ``collide_color``.
    obstacles : Spheres or Obstacles (spheres and meshes), optional
        Obstacles to draw, mm.
    path_points : array_like, shape (k, 3), optional
        The dense closed path, mm.
    color : str
        Color of the collision-free postures.
    collide_color : str
        Color of the colliding postures.
    label : str, optional
        Legend label of the first posture.

    Returns
    -------
    ndarray, shape (p, 3)
        Points that must be in view (targets, base, obstacle extents), mm.
    """
    extent = draw_obstacles(ax, obstacles) if obstacles is not None else np.zeros((0, 3))
    if path_points is not None:
        p = np.asarray(path_points, float)
        closed = np.vstack([p, p[:1]])
        ax.plot(closed[:, 0], closed[:, 1], closed[:, 2], "-", color="0.4", lw=1)
    tg = np.asarray(result.targets, float)
    ax.scatter(tg[:, 0], tg[:, 1], tg[:, 2], color="k", s=10, marker="o")
    for i, t in enumerate(tg):
        ax.text(*t, f"P{i + 1}", fontsize=6)
    hit: NDArray[np.bool_] = np.any(result.collisions, axis=(-2, -1))
    for i, q in enumerate(result.q):
        draw_robot(
            ax,
            robot,
            q,
            color=collide_color if hit[i] else color,
            lw=1.5,
            alpha=0.8,
            label=label if i == 0 else None,
        )
    return np.vstack([tg, np.asarray(robot.base_pose[:3, 3])[None], extent])


def plot_path_result(
    robot: Robot,
    result: PathResult,
    path: str | Path,
    *,
    obstacles: Spheres | Obstacles | None = None,
    path_points: ArrayLike | None = None,
    title: str = "",
) -> None:
    """Save a 3-D figure of one path run, like the paper's Fig. 9a/9b.

    Parameters
    ----------
    robot : Robot
        The chain.
    result : snakeik.motion.path.PathResult
        The run.
    path : str or Path
        Output image file.
    obstacles : Spheres or Obstacles (spheres and meshes), optional
        Obstacles to draw, mm.
    path_points : array_like, shape (k, 3), optional
        The dense closed path, mm.
    title : str
        Axes title.
    """
    from snakeik.model.kinematics import fk_joints

    fig, ax = new_3d_axes(title, figsize=(7, 6))
    pts = draw_path_result(ax, robot, result, obstacles=obstacles, path_points=path_points)
    set_equal_3d(ax, np.vstack([pts, fk_joints(robot, result.q).reshape(-1, 3)]))
    save(fig, path)


def plot_path_pair(
    robot: Robot,
    plain: PathResult,
    avoided: PathResult,
    path: str | Path,
    *,
    obstacles: Spheres | Obstacles | None = None,
    path_points: ArrayLike | None = None,
    titles: tuple[str, str] = ("ordinary IK", "IK with collision avoidance"),
) -> None:
    """Save two 3-D panels side by side (the paper's Fig. 9a and 9b).

    Parameters
    ----------
    robot : Robot
        The chain.
    plain, avoided : snakeik.motion.path.PathResult
        The run without and with collision avoidance.
    path : str or Path
        Output image file.
    obstacles : Spheres or Obstacles (spheres and meshes), optional
        Obstacles to draw, mm.
    path_points : array_like, shape (k, 3), optional
        The dense closed path, mm.
    titles : (str, str)
        Panel titles.
    """
    from snakeik.model.kinematics import fk_joints

    plt = _plt()
    fig = plt.figure(figsize=(12, 5.5))
    allpts, axes = [], []
    for k, (res, ttl) in enumerate(zip((plain, avoided), titles, strict=True)):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        n_hit = res.n_via_collisions + res.n_transition_collisions
        ax.set_title(f"{ttl}\n{n_hit} colliding via-points/transitions", fontsize=9)
        allpts.append(draw_path_result(ax, robot, res, obstacles=obstacles, path_points=path_points))
        allpts.append(fk_joints(robot, res.q).reshape(-1, 3))
        axes.append(ax)
    pts = np.vstack(allpts)
    for ax in axes:
        set_equal_3d(ax, pts)
    save(fig, path)


def plot_approach_map(amap: ApproachMap, path: str | Path, *, title: str = "") -> None:
    """Save the approach map of a lesion: two equal-area (Hammer) projections of the tool directions.

    Left: the clearance of each reached direction's pose to the organs (mm); right: its joint margin (rad).
    Directions not reached are grey; a star marks the best feasible direction.  Longitude is
    ``atan2(v_y, v_x)``, latitude ``asin(v_z)`` of the tool axis ``v`` (world frame).

    Parameters
    ----------
    amap : snakeik.ik.approach.ApproachMap
        The map.
    path : str or Path
        Output image file.
    title : str
        Figure title.
    """
    plt = _plt()
    v = amap.directions
    lon = np.arctan2(v[:, 1], v[:, 0])
    lat = np.arcsin(np.clip(v[:, 2], -1.0, 1.0))
    fig = plt.figure(figsize=(12, 4.6))
    size = max(1.0, 12000.0 / max(len(v), 1))
    panels = (
        ("clearance to the organs (mm)", amap.clearance_mm, "viridis"),
        ("joint margin (rad)", amap.joint_margin_rad, "magma"),
    )
    for k, (label, values, cmap) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1, projection="hammer")
        ax.scatter(
            lon[~amap.reached], lat[~amap.reached], s=size, c="0.85", linewidths=0, label="not reached"
        )
        ok = amap.reached & np.isfinite(values)
        if ok.any():
            sc = ax.scatter(lon[ok], lat[ok], s=size, c=values[ok], cmap=cmap, linewidths=0)
            fig.colorbar(sc, ax=ax, orientation="horizontal", pad=0.08, shrink=0.7, label=label)
        else:
            ax.set_xlabel(label + ": none (no organs)" if k == 0 else label)
        if amap.best >= 0:
            ax.scatter(
                lon[amap.best], lat[amap.best], s=160, marker="*", c="red", edgecolors="k", label="best"
            )
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.legend(loc="lower left", fontsize=7, markerscale=1.5)
    p = amap.lesion
    fig.suptitle(
        title
        or f"approach map: lesion ({p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f}) mm, standoff {amap.standoff_mm:g} mm, "
        f"{len(v)} directions",
        fontsize=10,
    )
    save(fig, path)
