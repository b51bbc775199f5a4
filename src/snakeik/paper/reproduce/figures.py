"""PNG figures of the reproduction (matplotlib, imported lazily through :mod:`snakeik.plotting`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.plotting import _plt, draw_robot, fit_3d, label_3d, save

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from snakeik.model.robot import Robot
    from snakeik.safety.obstacles import Spheres

__all__ = [
    "build_fig8",
    "build_fig9",
    "fig8_postures",
    "fig9_path",
    "fig11_scatter",
    "fig12_accuracy",
    "fig13_convergence",
    "fig_follow",
]

#: How much of its panel a 3-D box of Fig. 9 fills (see :func:`snakeik.plotting.fit_3d`).
FIG9_ZOOM = 1.1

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
    save(build_fig8(panels), path)
    return Path(path)


def build_fig8(panels: Sequence[Panel]) -> Figure:
    """The Fig. 8 figure (see :func:`fig8_postures`), not saved."""
    plt = _plt()
    cols = 5
    rows = -(-len(panels) // cols)
    fig = plt.figure(figsize=(3.5 * cols, 3.5 * rows))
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
        handles["target"] = ax.scatter(*panel["target"], marker="*", s=70, color="tab:red", depthshade=False)
        base = pts[2][0]  # the first posture's first joint point
        handles["base"] = ax.scatter(*base, marker="s", s=28, color="k", depthshade=False)
        fit_3d(ax, np.concatenate(pts), min_fraction=0.5)
        ax.set_title(panel["title"], fontsize=10, pad=0)
        label_3d(ax, size=8)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=len(handles), fontsize=9)
    fig.suptitle("Fig. 8 — postures for the 15 targets of Table 3 (axes in mm)")
    fig.subplots_adjust(left=0.02, right=0.96, bottom=0.07, top=0.93, wspace=0.18, hspace=0.3)
    return fig


def fig11_scatter(panels: Sequence[Panel], path: PathLike, *, seed: int = 0, title: str = "") -> Path:
    """Fig. 11: workspace targets coloured reached / unreached, one 3-D panel each.

    Parameters
    ----------
    panels : list of dict
        Keys ``title``, ``targets (N, 3)`` mm, ``reached (N,)`` bool.
    path : path-like
    seed : int
        Seed of the subsample drawn when a panel has more than :data:`SCATTER_REACHED_MAX` points.
    title : str
        Figure title (none if empty).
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
        fit_3d(ax, t)
        ax.set_title(panel["title"], fontsize=10)
        label_3d(ax, size=9, nbins=5)
        ax.legend(loc="upper left", fontsize=8, markerscale=4)
    if title:
        fig.suptitle(title, fontsize=11)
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
    ax.set_xlabel("IK method")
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

    One 3-D panel per run (the paper's Fig. 9a/9b and ours), then the via-points seen from
    above with their labels (they sit on a circle too small to label in 3-D), and each run's
    clearance per via-point.

    Parameters
    ----------
    robot : Robot
    path_points : array_like, shape (P, 3)
        Dense path points, mm.
    via_points : array_like, shape (k, 3)
    obstacles : Spheres
        The scene's obstacles (the paper's organs).
    panels : list of dict
        Keys ``title``, ``q (k, n)``, ``collides (k,)`` bool (drawn red) and
        ``clearance (k,)`` mm (smallest capsule clearance per via-point).
    path : path-like
    """
    save(build_fig9(robot, path_points, via_points, obstacles, panels), path)
    return Path(path)


def build_fig9(
    robot: Robot,
    path_points: ArrayLike,
    via_points: ArrayLike,
    obstacles: Spheres,
    panels: Sequence[Panel],
) -> Figure:
    """The Fig. 9 figure (see :func:`fig9_path`), not saved."""
    from snakeik.model.kinematics import fk_joints
    from snakeik.plotting import draw_spheres

    plt = _plt()
    path_points = np.asarray(path_points, float)
    via = np.asarray(via_points, float)
    n = len(panels)
    rows = 2
    cols = -(-n // rows) + 1  # the runs, then a column for the top view and the clearances
    fig = plt.figure(figsize=(5.2 * cols, 5.0 * rows))
    grid = fig.add_gridspec(
        rows, cols, width_ratios=(1.0,) * (cols - 1) + (0.8,), wspace=0.4, hspace=0.2, top=0.9, bottom=0.06
    )
    scene = [
        path_points,
        np.zeros((1, 3)),
        obstacles.centers + obstacles.radii[:, None],
        obstacles.centers - obstacles.radii[:, None],
    ]
    for panel in panels:  # one view for every run, so the panels compare
        scene.append(fk_joints(robot, np.asarray(panel["q"], float)).reshape(-1, 3))
    view = np.concatenate(scene)
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(grid[k % rows, k // rows], projection="3d")
        draw_spheres(ax, obstacles.centers, obstacles.radii, names=obstacles.names)
        ax.plot(*path_points.T, color="0.3", lw=0.9)
        ax.scatter(*via.T, color="k", s=8, depthshade=False)
        ax.text(*(via[0] + [0.0, 0.0, 4.0]), "P1", fontsize=7)
        collides = np.asarray(panel["collides"], bool)
        # a run that stopped early has fewer postures than via-points
        for i, q in enumerate(panel["q"]):
            draw_robot(ax, robot, q, color="tab:red" if collides[i] else "C0", lw=1.2, alpha=0.7)
        fit_3d(ax, view, min_fraction=0.5, zoom=FIG9_ZOOM)
        label_3d(ax, size=8)
        hits = int(collides[: len(panel["q"])].sum())
        ax.set_title(
            f"({'abcdefgh'[k]}) {panel['title']}: {hits} of {len(via)} via-points collide (red)",
            fontsize=9,
        )
    _via_top_view(fig.add_subplot(grid[0, cols - 1]), path_points, via, "abcdefgh"[n])
    ax = fig.add_subplot(grid[1, cols - 1])
    for k, panel in enumerate(panels):
        c = np.asarray(panel["clearance"], float)
        ax.plot(
            np.arange(1, len(c) + 1), c, "o-", ms=3.5, lw=1.1, label=f"({'abcdefgh'[k]}) {panel['title']}"
        )
    ax.axhline(0.0, color="tab:red", lw=0.9, ls="--")
    ax.set_xticks(np.arange(1, len(via) + 1), [f"P{i + 1}" for i in range(len(via))], fontsize=7)
    ax.set_xlabel("via-point")
    ax.set_ylabel("smallest link-organ clearance (mm)")
    ax.tick_params(axis="y", labelsize=7)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"({'abcdefgh'[n + 1]}) clearance per via-point (below 0: collision)", fontsize=9)
    fig.suptitle("Fig. 9 — path with obstacles: plain IK and IK with collision avoidance", fontsize=11)
    return fig


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``v / |v|``, or the x axis for a vector shorter than 1e-9 mm."""
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-9 else np.array([-1.0, 0.0, 0.0])


def _via_top_view(ax: Any, path_points: NDArray[np.float64], via: NDArray[np.float64], letter: str) -> None:
    """The via-points from above (x-y, mm), labelled outward from the path's centre."""
    centre = via.mean(axis=0)
    radius = float(np.linalg.norm(via[:, :2] - centre[:2], axis=1).max())
    closed = np.vstack([path_points, path_points[:1]])
    ax.plot(closed[:, 0], closed[:, 1], color="0.3", lw=1.0)
    ax.scatter(via[:, 0], via[:, 1], color="k", s=14, zorder=3)
    for i, p in enumerate(via):
        d = p[:2] - centre[:2]
        norm = float(np.linalg.norm(d))
        u = d / norm if norm > 1e-9 else np.array([1.0, 0.0])  # 1e-9 mm: a via-point at the centre
        q = p[:2] + 0.28 * radius * u
        ax.text(q[0], q[1], f"P{i + 1}", fontsize=8, ha="center", va="center")
    reach = 1.6 * radius  # room for the labels outside the circle
    ax.set_xlim(centre[0] - reach, centre[0] + reach)
    ax.set_ylim(centre[1] - reach, centre[1] + reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.tick_params(labelsize=7)
    z = via[:, 2]
    where = f"z = {z.mean():.0f} mm" if float(np.ptp(z)) < 1e-6 else f"z {z.min():.0f}–{z.max():.0f} mm"
    ax.set_title(f"({letter}) via-points P1–P{len(via)} from above ({where})", fontsize=9)


def fig_follow(
    panels: Sequence[Panel],
    centerline: ArrayLike,
    obstacles: Spheres,
    path: PathLike,
    *,
    max_bodies: int = 10,
    behind_mm: float = 60.0,
) -> Path:
    """Follow-the-lead: the lumen center-line, the obstacles and the body in several states.

    Parameters
    ----------
    panels : list of dict
        Keys ``title``, ``plan`` (:class:`snakeik.motion.follow.FollowPlan`) and ``keys_only``
        (draw module steps only, or every state including the sub-steps).
    max_bodies : int
        Most bodies drawn per panel.
    behind_mm : float
        How much of the stage axis behind the lumen's entry stays in view, mm.
    """
    from snakeik.plotting import draw_spheres

    plt = _plt()
    from snakeik.plotting import _clip_kw

    clip = _clip_kw()
    fig = plt.figure(figsize=(6.4 * len(panels), 6.0))
    c = np.asarray(centerline, float)
    cmap = plt.get_cmap("viridis")
    organ_extent = (
        [obstacles.centers - obstacles.radii[:, None], obstacles.centers + obstacles.radii[:, None]]
        if len(obstacles.radii)
        else []
    )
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
                **clip,
            )
            ax.scatter(*pts[-1], color=col, s=14, depthshade=False)
        # the lumen fills the panel; the retracted body on the stage axis behind it is clipped
        behind = c[0] + behind_mm * _unit(plan.joints[0][0] - c[0])
        fit_3d(ax, np.concatenate([c, behind[None], *organ_extent]), min_fraction=0.35)
        label_3d(ax, size=9, nbins=5)
        ax.set_title(f"({'abcdefgh'[k]}) {panel['title']}", fontsize=10)
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle(
        f"Follow-the-lead: a snake on its insertion stage entering a lumen (the stage axis is clipped "
        f"{behind_mm:g} mm behind the entry)",
        fontsize=11,
    )
    save(fig, path)
    return Path(path)
