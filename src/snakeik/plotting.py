"""Matplotlib helpers (optional extra ``snakeik[plot]``; imported lazily).

Shared by the CLI subcommands and the reproduction.  Functions take an existing
3-D axes so callers compose figures; :func:`new_3d_axes` makes one.
"""

from __future__ import annotations

import numpy as np


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ModuleNotFoundError:
        raise ModuleNotFoundError("plotting needs matplotlib: pip install 'snakeik[plot]'") from None
    return plt


def new_3d_axes(title: str = "", figsize=(6, 5)):
    """A new figure with one 3-D axes; returns ``(fig, ax)``."""
    plt = _plt()
    fig = plt.figure(figsize=figsize)
    ax = fig.add_subplot(projection="3d")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    if title:
        ax.set_title(title)
    return fig, ax


def draw_robot(ax, robot, q, *, color="C0", label=None, alpha=1.0, lw=2.5):
    """Draw the chain for one configuration ``q (n,)`` as links and joint dots."""
    from snakeik.model.kinematics import fk_joints

    pts = fk_joints(robot, q)
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-", color=color, lw=lw, alpha=alpha, label=label)
    ax.scatter(pts[:-1, 0], pts[:-1, 1], pts[:-1, 2], color="k", s=8, alpha=alpha)
    ax.scatter(*pts[-1], color=color, s=20, marker="^", alpha=alpha)
    return pts


def draw_spheres(ax, centers, radii, *, color="tab:red", alpha=0.25, names=None):
    """Draw spheres (mm) as translucent surfaces."""
    u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
    for i, (c, r) in enumerate(zip(np.asarray(centers, float), np.asarray(radii, float))):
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


def set_equal_3d(ax, points) -> None:
    """Equal aspect for a 3-D axes around ``points (..., 3)``."""
    p = np.asarray(points, float).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    mid, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-9)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)


def save(fig, path) -> None:
    """Save and close a figure."""
    fig.savefig(path, dpi=120, bbox_inches="tight")
    _plt().close(fig)


# ---------------------------------------------------------------- follow-the-lead (issue 8)
def _follow_view(ax, plan, obstacles, behind_mm: float = 60.0):
    """Equal-aspect view of the path and organs plus ``behind_mm`` of the stage axis."""
    pts = [plan.path, plan.path[:1] - behind_mm * plan.robot.base[:3, 0]]
    if obstacles is not None and len(obstacles):
        c, r = np.asarray(obstacles.centers), np.asarray(obstacles.radii)
        pts += [c - r[:, None], c + r[:, None]]
    set_equal_3d(ax, np.vstack(pts))


def _clip_kw():
    import matplotlib

    major, minor = (int(x) for x in matplotlib.__version__.split(".")[:2])
    return {"axlim_clip": True} if (major, minor) >= (3, 10) else {}


def draw_follow(ax, plan, samples=None, *, obstacles=None, cmap="viridis", trace_until=None):
    """Draw a :class:`snakeik.motion.follow.FollowPlan`: the path, the tip's trace, and the
    whole snake at ``samples`` (default: every module step), coloured by time.
    Module boundaries are dots; the part of the body behind the view is clipped."""
    plt = _plt()
    clip = _clip_kw()
    idx = np.flatnonzero(plan.is_key) if samples is None else np.atleast_1d(np.asarray(samples, int))
    end = plan.n_samples if trace_until is None else int(trace_until) + 1
    ax.plot(*plan.path.T, "--", color="0.5", lw=1, label="path (lumen centre-line)", **clip)
    ax.plot(*plan.tip[:end].T, "-", color="tab:orange", lw=1, alpha=0.9, label="tip trace", **clip)
    colors = plt.get_cmap(cmap)(np.linspace(0.1, 0.9, max(len(idx), 1)))
    lpm = plan.robot.links_per_module
    for c, i in zip(colors, idx):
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
    if obstacles is not None and len(obstacles):
        draw_spheres(ax, obstacles.centers, obstacles.radii, names=getattr(obstacles, "names", None))
    _follow_view(ax, plan, obstacles)
    return ax


def plot_follow(
    plan, path, *, obstacles=None, samples=None, title="follow-the-lead", max_panels: int = 6
) -> None:
    """Save a figure of the snake at several module steps, one 3-D panel per step."""
    plt = _plt()
    keys = np.flatnonzero(plan.is_key) if samples is None else np.atleast_1d(np.asarray(samples, int))
    if len(keys) > max_panels:
        keys = keys[np.round(np.linspace(0, len(keys) - 1, max_panels)).astype(int)]
    cols = min(3, len(keys))
    rows = int(np.ceil(len(keys) / cols))
    fig = plt.figure(figsize=(4.2 * cols, 3.8 * rows))
    for j, i in enumerate(keys):
        ax = fig.add_subplot(rows, cols, j + 1, projection="3d")
        draw_follow(ax, plan, [i], obstacles=obstacles, trace_until=i)
        ax.set_title(f"step {plan.step[i]} (stage {plan.insertion[i]:.1f} mm)", fontsize=9)
        ax.tick_params(labelsize=6)
    fig.suptitle(title)
    save(fig, path)


def animate_follow(plan, path, *, obstacles=None, fps: int = 8, title="follow-the-lead") -> None:
    """Save an animated GIF of the whole motion (matplotlib.animation + PillowWriter)."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    clip = _clip_kw()
    fig, ax = new_3d_axes(title, figsize=(6, 5))
    ax.plot(*plan.path.T, "--", color="0.5", lw=1, **clip)
    if obstacles is not None and len(obstacles):
        draw_spheres(ax, obstacles.centers, obstacles.radii)
    _follow_view(ax, plan, obstacles)
    (body,) = ax.plot([], [], [], "-o", color="C0", lw=2.2, ms=2.5, **clip)
    (trace,) = ax.plot([], [], [], "-", color="tab:orange", lw=1, **clip)
    label = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=8)

    def frame(i):
        J = plan.joints[i]
        body.set_data_3d(J[:, 0], J[:, 1], J[:, 2])
        T = plan.tip[: i + 1]
        trace.set_data_3d(T[:, 0], T[:, 1], T[:, 2])
        label.set_text(f"step {plan.step[i]}  stage {plan.insertion[i]:.1f} mm")
        return body, trace, label

    anim = FuncAnimation(fig, frame, frames=plan.n_samples, interval=1000 // max(int(fps), 1), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=max(int(fps), 1)))
    plt.close(fig)


# --------------------------------------------------------------------------- via-point paths (snakeik.motion.path)
def draw_path_result(
    ax, robot, result, *, organs=None, path_points=None, color="C0", collide_color="tab:red", label=None
):
    """Draw a :class:`snakeik.motion.path.PathResult`: every via-point posture (colliding ones
    in ``collide_color``), the via-points, the dense path ``path_points (k, 3)`` and the organs."""
    if organs is not None and len(organs):
        draw_spheres(ax, organs.centers, organs.radii, names=organs.names)
    if path_points is not None:
        p = np.asarray(path_points, float)
        closed = np.vstack([p, p[:1]])
        ax.plot(closed[:, 0], closed[:, 1], closed[:, 2], "-", color="0.4", lw=1)
    tg = np.asarray(result.targets, float)
    ax.scatter(tg[:, 0], tg[:, 1], tg[:, 2], color="k", s=10, marker="o")
    for i, t in enumerate(tg):
        ax.text(*t, f"P{i + 1}", fontsize=6)
    hit = result.collisions.any(axis=(-2, -1))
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
    pts = [tg, np.asarray(robot.base_pose[:3, 3])[None]]
    if organs is not None and len(organs):
        pts.append(organs.centers + organs.radii[:, None])
        pts.append(organs.centers - organs.radii[:, None])
    return np.vstack(pts)


def plot_path_result(robot, result, path, *, organs=None, path_points=None, title="") -> None:
    """Save a 3-D figure of one path run (postures, path, organs), like the paper's Fig. 9a/9b."""
    from snakeik.model.kinematics import fk_joints

    fig, ax = new_3d_axes(title, figsize=(7, 6))
    pts = draw_path_result(ax, robot, result, organs=organs, path_points=path_points)
    set_equal_3d(ax, np.vstack([pts, fk_joints(robot, result.q).reshape(-1, 3)]))
    save(fig, path)


def plot_path_pair(
    robot,
    plain,
    avoided,
    path,
    *,
    organs=None,
    path_points=None,
    titles=("ordinary IK", "IK with collision avoidance"),
) -> None:
    """Save two 3-D panels side by side (the paper's Fig. 9a and 9b)."""
    from snakeik.model.kinematics import fk_joints

    plt = _plt()
    fig = plt.figure(figsize=(12, 5.5))
    allpts, axes = [], []
    for k, (res, ttl) in enumerate(zip((plain, avoided), titles)):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        n_hit = res.n_via_collisions + res.n_transition_collisions
        ax.set_title(f"{ttl}\n{n_hit} colliding via-points/transitions", fontsize=9)
        allpts.append(draw_path_result(ax, robot, res, organs=organs, path_points=path_points))
        allpts.append(fk_joints(robot, res.q).reshape(-1, 3))
        axes.append(ax)
    pts = np.vstack(allpts)
    for ax in axes:
        set_equal_3d(ax, pts)
    save(fig, path)
