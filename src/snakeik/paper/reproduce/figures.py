"""PNG figures of the reproduction (matplotlib, imported lazily through :mod:`snakeik.plotting`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from snakeik.plotting import _plt, draw_robot, save, set_equal_3d

if TYPE_CHECKING:
    from snakeik.model.robot import Robot
    from snakeik.safety.obstacles import Spheres

__all__ = ["fig8_postures", "fig9_path", "fig11_scatter", "fig12_accuracy", "fig13_convergence", "fig_follow"]

#: One panel of a figure: a dict of named parts (see each function).
Panel = Mapping[str, Any]
#: Where a figure is written.
PathLike = str | Path

#: At most this many reached (and this many unreached) points are drawn per scatter panel;
#: the legend gives the true counts.
SCATTER_REACHED_MAX = 6_000


def fig8_postures(panels: Sequence[Panel], path: PathLike) -> Path:
    """Fig. 8: one 3-D panel per target with several postures.

    Parameters
    ----------
    panels : list of dict
        Keys ``title``, ``robot``, ``target (3,)`` mm, ``configs``: list of
        ``(q (n,), color, label)``, drawn first widest.
    path : path-like
    """
    plt = _plt()
    cols = 5
    rows = -(-len(panels) // cols)
    fig = plt.figure(figsize=(3.2 * cols, 3.0 * rows))
    handles = {}
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        pts = [np.zeros((1, 3)), np.asarray(panel["target"], float)[None]]
        widths = (5.0, 2.6, 1.2)  # widest first, so every posture stays visible where they coincide
        for j, (q, color, label) in enumerate(panel["configs"]):
            p = draw_robot(
                ax, panel["robot"], q, color=color, lw=widths[min(j, 2)], alpha=0.5 if j == 0 else 1.0
            )
            handles[label] = ax.lines[-1]
            pts.append(p)
        ax.scatter(*panel["target"], marker="*", s=60, color="tab:red")
        set_equal_3d(ax, np.concatenate(pts))
        ax.set_title(panel["title"], fontsize=9)
        ax.tick_params(labelsize=6)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=len(handles), fontsize=9)
    fig.suptitle("Fig. 8 — postures for the 15 targets of Table 3 (red star: target; mm)")
    save(fig, path)
    return Path(path)


def fig11_scatter(panels: Sequence[Panel], path: PathLike, *, seed: int = 0) -> Path:
    """Fig. 11: workspace targets coloured reached / unreached, one 3-D panel each.

    Parameters
    ----------
    panels : list of dict
        Keys ``title``, ``targets (N, 3)`` mm, ``reached (N,)`` bool.
    """
    plt = _plt()
    rng = np.random.default_rng(seed)
    fig = plt.figure(figsize=(5.0 * len(panels), 4.6))
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1, projection="3d")
        t = np.asarray(panel["targets"], float)
        ok = np.asarray(panel["reached"], bool)
        good, bad = np.flatnonzero(ok), np.flatnonzero(~ok)
        if good.size > SCATTER_REACHED_MAX:
            good = np.sort(rng.choice(good, SCATTER_REACHED_MAX, replace=False))
        if bad.size > SCATTER_REACHED_MAX:
            bad = np.sort(rng.choice(bad, SCATTER_REACHED_MAX, replace=False))
        ax.scatter(
            t[good, 0],
            t[good, 1],
            t[good, 2],
            s=2,
            color="tab:blue",
            alpha=0.35,
            label=f"reached: {int(ok.sum()):,}",
        )
        ax.scatter(
            t[bad, 0],
            t[bad, 1],
            t[bad, 2],
            s=3,
            color="tab:red",
            alpha=0.6,
            label=f"not reached: {int((~ok).sum()):,}",
        )
        set_equal_3d(ax, t)
        ax.set_title(panel["title"], fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.legend(loc="upper left", fontsize=7, markerscale=4)
    save(fig, path)
    return Path(path)


def fig12_accuracy(
    labels: Sequence[str],
    paper_pct: ArrayLike,
    ours_pct: ArrayLike,
    path: PathLike,
    *,
    threshold_mm: float = 1.0,
) -> Path:
    """Fig. 12: percent of targets within ``threshold_mm``, paper's bars next to ours (NaN: none)."""
    plt = _plt()
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(8, 4))
    p = np.asarray(paper_pct, float)
    o = np.asarray(ours_pct, float)
    ax.bar(x - 0.2, np.nan_to_num(p), 0.4, color="0.6", label="paper (Table 5)")
    ax.bar(x + 0.2, np.nan_to_num(o), 0.4, color="C0", label="ours")
    for xi, v in zip(x - 0.2, p, strict=True):
        ax.text(
            xi, 1 if np.isnan(v) else v + 1, "n/a" if np.isnan(v) else f"{v:.1f}", ha="center", fontsize=7
        )
    for xi, v in zip(x + 0.2, o, strict=True):
        ax.text(
            xi, 1 if np.isnan(v) else v + 1, "n/a" if np.isnan(v) else f"{v:.1f}", ha="center", fontsize=7
        )
    ax.set_xticks(x, labels, rotation=20, fontsize=8)
    ax.set_ylabel(f"targets within {threshold_mm:g} mm (%)")
    ax.set_ylim(0, 110)
    ax.set_title(f"Fig. 12 — accuracy at {threshold_mm:g} mm, four-link workspace")
    ax.legend(fontsize=8)
    save(fig, path)
    return Path(path)


def fig13_convergence(panels: Sequence[Panel], path: PathLike) -> Path:
    """Fig. 13: percent of targets solved by time t (log axis), one panel per timing source.

    Parameters
    ----------
    panels : list of dict
        Keys ``title``, ``xlabel``, ``ylabel`` and ``curves``: label -> ``(t_s (T,), percent (T,))``.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 4.2), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        for label, (grid, pct) in panel["curves"].items():
            ax.step(grid, pct, where="post", label=label)
        for t in (0.1, 1.0):
            ax.axvline(t, color="0.7", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_xlabel(panel["xlabel"])
        ax.set_ylabel(panel["ylabel"])
        ax.set_ylim(0, 102)
        ax.set_title(panel["title"], fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle(
        "Fig. 13 — convergence vs time, four-link workspace (ours; dotted: the paper's 0.1 s and 1 s bins)",
        fontsize=10,
    )
    save(fig, path)
    return Path(path)


def fig9_path(
    robot: Robot,
    path_points: ArrayLike,
    via_points: ArrayLike,
    obstacles: Spheres,
    panels: Sequence[Panel],
    path: PathLike,
) -> Path:
    """Fig. 9: the path, its via-points, the obstacles and the posture at each via-point.

    Parameters
    ----------
    robot : Robot
    path_points : array_like, shape (P, 3)
        Dense path points, mm.
    via_points : array_like, shape (k, 3)
    obstacles : Spheres
        The scene's obstacles (the paper's organs).
    panels : list of dict
        Keys ``title``, ``q (k, n)``, ``collides (k,)`` bool (drawn red).
    """
    from snakeik.plotting import draw_spheres

    plt = _plt()
    fig = plt.figure(figsize=(5.2 * len(panels), 5.0))
    path_points = np.asarray(path_points, float)
    via_points = np.asarray(via_points, float)
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1, projection="3d")
        draw_spheres(ax, obstacles.centers, obstacles.radii, names=obstacles.names)
        ax.plot(*path_points.T, color="0.4", lw=0.8)
        ax.scatter(*via_points.T, color="k", s=10)
        # a run that stopped early has fewer postures than via-points
        for i, (p, q) in enumerate(zip(via_points, panel["q"], strict=False)):
            ax.text(*p, f"P{i + 1}", fontsize=6)
            draw_robot(ax, robot, q, color="tab:red" if panel["collides"][i] else "C0", lw=1.2, alpha=0.7)
        pts = [
            path_points,
            np.zeros((1, 3)),
            obstacles.centers + obstacles.radii[:, None],
            obstacles.centers - obstacles.radii[:, None],
        ]
        set_equal_3d(ax, np.concatenate(pts))
        ax.set_title(panel["title"] + " (red: collides)", fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
    save(fig, path)
    return Path(path)


def fig_follow(
    panels: Sequence[Panel],
    centerline: ArrayLike,
    obstacles: Spheres,
    path: PathLike,
    *,
    max_bodies: int = 10,
) -> Path:
    """Follow-the-lead: the lumen center-line, the obstacles and the body in several states.

    Parameters
    ----------
    panels : list of dict
        Keys ``title``, ``plan`` (:class:`snakeik.motion.follow.FollowPlan`) and ``keys_only``
        (draw module steps only, or every state including the sub-steps).
    """
    from snakeik.plotting import draw_spheres

    plt = _plt()
    fig = plt.figure(figsize=(6.2 * len(panels), 5.4))
    c = np.asarray(centerline, float)
    cmap = plt.get_cmap("viridis")
    for k, panel in enumerate(panels):
        plan = panel["plan"]
        ax = fig.add_subplot(1, len(panels), k + 1, projection="3d")
        ax.plot(*c.T, color="0.5", lw=1.0, ls="--", label="path (lumen centre-line)")
        if len(obstacles.radii):
            draw_spheres(ax, obstacles.centers, obstacles.radii, names=obstacles.names)
        idx = np.flatnonzero(plan.is_key) if panel["keys_only"] else np.arange(plan.n_states)
        if idx.size > max_bodies:
            idx = idx[np.round(np.linspace(0, idx.size - 1, max_bodies)).astype(int)]
        for j, t in enumerate(idx):
            col = cmap(j / max(len(idx) - 1, 1))
            pts = plan.joints[t]
            ax.plot(
                *pts.T,
                "-",
                color=col,
                lw=1.8,
                label=f"state {int(t)} (step {int(plan.step[t])})" if j in (0, len(idx) - 1) else None,
            )
            ax.scatter(*pts[-1], color=col, s=12)
        set_equal_3d(ax, np.concatenate([c, plan.joints[idx].reshape(-1, 3)]))
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.set_title(panel["title"], fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle("Follow-the-lead: a snake on its insertion stage entering a lumen", fontsize=10)
    save(fig, path)
    return Path(path)
