"""The Fig. 10 figure: the four postures, their offsets made visible, and the offsets' distribution.

Row 1 (a-d): each posture rendered by MuJoCo offscreen, the camera aimed at that posture so
the robot fills its panel (the floor, a visual plane only, is moved just under the robot so
its shadow stays in view and the horizon out of it), a red sphere at the target and a dark one
at the base; a matplotlib top view (x-y) when no OpenGL backend works.  Row 2 (e-h): every
trial's offset of the measured tip from the model tip ``fk(q_IK)`` (the paper's "error
offset"), in mm, in the plane across the arm, with the mean offset vector as an arrow, a 1 mm
circle and a 0.5 mm scale bar; each title gives how many times larger 1 mm is drawn there than
in the picture above it (about 40 times).  Row 3: (i) the histogram of the offset magnitudes per
posture, and (j) what they are made of (the error budget's mean terms).  Lengths in mm.
"""

from __future__ import annotations

import re
import string
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from snakeik.model.kinematics import fk_joints
from snakeik.model.presets import preset
from snakeik.paper.experiments.fig10_result import Fig10Result

if TYPE_CHECKING:
    from matplotlib.figure import Figure


__all__ = ["Pictures", "build_fig10", "fig10_plot", "offset_axes", "render_fitted"]


#: Colour per posture (default, rows 13, 14, 15), shared by rows 2 and 3.
COLORS = ("C0", "C1", "C2", "C3")
#: Rendered pixels per posture (cropped to the robot afterwards).
RENDER_SIZE = (900, 600)
#: Marker colours in row 1 (RGBA).
TARGET_RGBA = (0.85, 0.1, 0.1, 1.0)
BASE_RGBA = (0.15, 0.15, 0.15, 1.0)
#: Length of the scale bar of row 2, mm.
SCALE_BAR_MM = 0.5
#: Row 1's note when nothing was rendered.
NOT_RENDERED = "matplotlib drawing (rendering not requested)"
#: Width over height of every picture of row 1 (the render's own).
PICTURE_ASPECT = RENDER_SIZE[0] / RENDER_SIZE[1]
#: Camera elevation (deg; negative looks down) and distance in units of the posture's extent.
CAMERA_ELEVATION_DEG = -40.0
CAMERA_DISTANCE = 1.3
#: The floor goes this far under the posture's lowest point for the picture, m.
FLOOR_GAP_M = 0.012


def offset_axes(joints_mm: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit vectors (lateral, vertical, along) of a posture: across the arm, world z, along it.

    Parameters
    ----------
    joints_mm : ndarray, shape (n + 1, 3)
        Joint points, base first, mm.

    Returns
    -------
    ndarray, shape (3, 3)
        Rows: horizontal unit vector perpendicular to the base-to-tip chord, ``(0, 0, 1)``,
        and the horizontal chord direction (their cross product completes the frame).
    """
    chord = joints_mm[-1] - joints_mm[0]
    horizontal = np.array([chord[0], chord[1], 0.0])
    norm = float(np.linalg.norm(horizontal))
    along = horizontal / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])  # 1e-9 mm: tip above base
    up = np.array([0.0, 0.0, 1.0])
    return np.stack([np.cross(up, along), up, along])


@dataclass(frozen=True)
class Pictures:
    """Row 1 of the figure: one rendered picture per posture.

    Attributes
    ----------
    images : list of ndarray (h, w, 3) uint8, or None
        ``None`` when no offscreen backend works.
    note : str
        Which backend, or why none.
    px_per_mm : tuple of float
        Picture pixels per mm at the posture's centre (the camera's look-at point), one per
        picture; empty when ``images`` is None.
    """

    images: list[NDArray[np.uint8]] | None
    note: str
    px_per_mm: tuple[float, ...] = ()


def render_fitted(result: Fig10Result) -> Pictures:
    """One MuJoCo picture per posture, the camera fitted to it and the picture cropped to it.

    Each picture shows the posture of ``q_IK`` (no backlash), a red sphere at the target and a
    dark one at the base.

    Parameters
    ----------
    result : Fig10Result

    Returns
    -------
    Pictures
    """
    from snakeik.sim import render
    from snakeik.sim.twin import Twin

    b = result.budget
    robot = preset("paper-4link")
    twin = Twin(robot, actuator=replace(result.actuator, backlash_deg=0.0))
    qpos = twin.qpos(b.q_ik)
    images = []
    scales = []
    note = ""
    fovy = _fovy_deg(twin.xml)
    for i in range(len(result.labels)):
        joints = fk_joints(robot, b.q_ik[i]) / 1000.0
        lo, hi = joints.min(axis=0), joints.max(axis=0)
        centre = (lo + hi) / 2
        chord = joints[-1] - joints[0]
        floor = f"{centre[0]:.5f} {centre[1]:.5f} {lo[2] - FLOOR_GAP_M:.5f}"
        xml = re.sub(r'(<geom name="floor"[^>]*?pos=")[^"]*(")', rf"\g<1>{floor}\g<2>", twin.xml)
        distance = CAMERA_DISTANCE * float(np.linalg.norm(hi - lo))
        # the measured tip is < 1.5 mm from the model tip: row 2 shows the offsets
        markers = np.stack([b.targets[i] / 1000.0, joints[0]])[None]
        rendering = render.render_postures(
            xml,
            qpos[i : i + 1],
            width=RENDER_SIZE[0],
            height=RENDER_SIZE[1],
            lookat_m=centre,
            distance_m=distance,
            azimuth_deg=float(np.degrees(np.arctan2(chord[1], chord[0]))) - 125.0,
            elevation_deg=CAMERA_ELEVATION_DEG,
            markers_m=markers,
            marker_rgba=[TARGET_RGBA, BASE_RGBA],
            marker_radius_m=0.004,
        )
        note = rendering.note
        if rendering.images is None:
            return Pictures(None, note)
        images.append(_crop(rendering.images[0]))
        # perspective: the picture's height spans 2 d tan(fovy / 2) at the look-at distance d
        scales.append(RENDER_SIZE[1] / (2000.0 * distance * np.tan(np.radians(fovy) / 2)))
    return Pictures(images, note, tuple(float(v) for v in scales))


def _fovy_deg(xml: str) -> float:
    """The free camera's vertical field of view of a model, degrees (MuJoCo's ``visual/global``)."""
    import mujoco

    return float(mujoco.MjModel.from_xml_string(xml).vis.global_.fovy)


def _crop(image: NDArray[np.uint8], pad: float = 0.06, aspect: float = PICTURE_ASPECT) -> NDArray[np.uint8]:
    """The part of a picture that holds the robot and its shadow, ``aspect`` wide per unit high.

    The robot and its shadow are what differs from the floor; specks of shadow acne apart from
    them (separated by a band of floor) are left out.
    """
    floor = np.median(image.reshape(-1, 3), axis=0)
    mask = np.abs(image.astype(float) - floor).sum(axis=-1) > 60
    if mask.sum() < 50:  # 50 pixels: nothing but the floor (or a few specks of shadow acne)
        return image
    rows = _main_run(mask.sum(axis=1))
    cols = _main_run(mask[rows[0] : rows[1]].sum(axis=0))
    h, w = image.shape[:2]
    py, px = pad * (rows[1] - rows[0]) + 4, pad * (cols[1] - cols[0]) + 4  # picture pixels
    y0, y1, x0, x1 = rows[0] - py, rows[1] + py, cols[0] - px, cols[1] + px
    # widen the short side to the common aspect, centred, shifted back inside the picture
    if (x1 - x0) < aspect * (y1 - y0):
        x0, x1 = _fit((x0 + x1) / 2, aspect * (y1 - y0), w)
        y0, y1 = max(y0, 0.0), min(y1, float(h))
    else:
        y0, y1 = _fit((y0 + y1) / 2, (x1 - x0) / aspect, h)
        x0, x1 = max(x0, 0.0), min(x1, float(w))
    return image[int(y0) : int(np.ceil(y1)), int(x0) : int(np.ceil(x1))]


def _main_run(counts: NDArray[np.int_], gap: int = 6) -> tuple[int, int]:
    """``[start, stop)`` of the run of non-zero ``counts`` (gaps up to ``gap`` bridged) around the largest."""
    on = counts > 0
    start = stop = int(np.argmax(counts))
    while start > 0 and on[max(start - gap, 0) : start].any():
        start -= 1
    while stop < len(on) - 1 and on[stop + 1 : stop + 1 + gap].any():
        stop += 1
    return start, stop + 1


def _fit(centre: float, size: float, limit: int) -> tuple[float, float]:
    """An interval of ``size`` about ``centre``, moved (then clipped) to lie within ``[0, limit]``."""
    lo = min(max(centre - size / 2, 0.0), max(limit - size, 0.0))
    return lo, min(lo + size, float(limit))


def fig10_plot(result: Fig10Result, path: str | Path, *, render: bool = True) -> tuple[Path, str]:
    """Write the Fig. 10 figure (see the module docstring) to ``path`` (PNG).

    Parameters
    ----------
    result : Fig10Result
    path : str or Path
    render : bool
        Try MuJoCo offscreen rendering for row 1; ``False`` or failure draws the postures
        with matplotlib, and the figure says so.

    Returns
    -------
    path : Path
    note : str
        How row 1 was made.
    """
    from snakeik.plotting import save

    pictures = render_fitted(result) if render else Pictures(None, NOT_RENDERED)
    save(build_fig10(result, pictures), path)
    return Path(path), pictures.note


def build_fig10(result: Fig10Result, pictures: Pictures | None = None) -> Figure:
    """The Fig. 10 figure as a matplotlib ``Figure`` (not saved; :func:`fig10_plot` saves it).

    Parameters
    ----------
    result : Fig10Result
    pictures : Pictures, optional
        Row 1 (:func:`render_fitted`); ``None`` or no images: top views drawn by matplotlib.
    """
    from snakeik.plotting import _plt

    plt = _plt()
    pictures = pictures if pictures is not None else Pictures(None, NOT_RENDERED)
    rendered = pictures.images is not None
    b = result.budget
    robot = preset("paper-4link")
    p = len(result.labels)
    letters = string.ascii_lowercase
    fig = plt.figure(figsize=(3.4 * p, 10.0))
    heights = (0.56 if rendered else 0.66, 0.92, 0.92)  # a picture is wider than a top view
    outer = fig.add_gridspec(3, 1, height_ratios=heights, hspace=0.24, top=0.88, bottom=0.05)
    row1 = outer[0].subgridspec(1, p, wspace=0.05 if rendered else 0.35)
    row2 = outer[1].subgridspec(1, p, wspace=0.32)
    row3 = outer[2].subgridspec(1, 2, wspace=0.2)
    offsets = b.offset
    magnitudes = np.linalg.norm(offsets, axis=-1)
    limit = 1.15 * float(np.percentile(np.abs(offsets), 99.5))
    posture_axes, offset_axes_ = [], []
    for i, label in enumerate(result.labels):
        target = ", ".join(f"{v:.1f}" for v in b.targets[i])
        joints = fk_joints(robot, b.q_ik[i])
        ax = fig.add_subplot(row1[0, i])
        if pictures.images is not None:
            ax.imshow(pictures.images[i])
            ax.set_axis_off()
        else:
            _draw_posture(ax, joints, b.targets[i])
        ax.set_title(f"({letters[i]}) {_posture_name(label)}\ntarget ({target}) mm", fontsize=9)
        posture_axes.append(ax)
        ax = fig.add_subplot(row2[0, i])
        _offset_panel(ax, offsets[i], offset_axes(joints), limit, COLORS[i % len(COLORS)])
        offset_axes_.append(ax)
    for i, (pic, ax) in enumerate(zip(posture_axes, offset_axes_, strict=True)):
        zoom = _magnification(pic, ax, pictures, i)
        mean = offsets[i].mean(axis=0)
        along = round(float(mean @ offset_axes(fk_joints(robot, b.q_ik[i]))[2]), 2) + 0.0  # no "-0.00"
        ax.set_title(
            f"({letters[p + i]}) {result.labels[i]}: \u00d7{zoom:.0f} the scale of ({letters[i]})\n"
            f"mean vector {np.linalg.norm(mean):.2f} mm, along arm {along:+.2f}",
            fontsize=9,
        )
    _histogram(fig.add_subplot(row3[0, 0]), magnitudes, result.labels, f"({letters[2 * p]})")
    _budget_bars(fig.add_subplot(row3[0, 1]), result, f"({letters[2 * p + 1]})")
    where = "red: the target, dark: the base"
    fig.suptitle(
        f"Fig. 10 on the digital twin: the prototype experiment ({result.method} IK, "
        f"{b.simulated.shape[1]} Monte Carlo trials per posture, seed {b.seed})\n"
        f"(a-d) the postures ({where}; {pictures.note})\n(e-h) each trial's offset of the measured "
        "tip from the model tip FK(q_IK), magnified (axes and scale bar in mm; arrow: the mean; "
        "dotted: 1 mm)",
        fontsize=10,
    )
    return fig


def _magnification(picture: Any, offsets: Any, pictures: Pictures, i: int) -> float:
    """How many times longer 1 mm is drawn in an offset panel than in its posture panel.

    Both are equal-aspect: an offset panel's scale is its width over its x range; a rendered
    picture's is its picture pixels per mm at the posture's centre (:class:`Pictures`) times
    the displayed size of one pixel; a drawn top view's is its width over its x range.
    """
    fig = picture.figure
    width_in = fig.get_figwidth()
    offsets.apply_aspect()
    picture.apply_aspect()
    off_box, pic_box = offsets.get_position(), picture.get_position()
    offset_scale = off_box.width * width_in / float(np.ptp(offsets.get_xlim()))  # inch per mm
    if pictures.images is not None:
        pixels = pictures.images[i].shape[1]
        picture_scale = pic_box.width * width_in / pixels * pictures.px_per_mm[i]
    else:
        picture_scale = pic_box.width * width_in / float(np.ptp(picture.get_xlim()))
    return offset_scale / picture_scale


def _posture_name(label: str) -> str:
    return "default posture" if label == "default" else f"Table 2 {label}"


def _draw_posture(ax: Any, joints: NDArray[np.float64], target: Any) -> None:
    """Row 1 without rendering: the chain seen from above (x-y, mm), its base and the target."""
    ax.plot(joints[:, 0], joints[:, 1], "-o", color="0.55", lw=3, ms=4)
    ax.scatter(*joints[0, :2], color=BASE_RGBA[:3], s=40, zorder=3, label="base")
    ax.scatter(*target[:2], color=TARGET_RGBA[:3], s=40, zorder=3, label="target")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.12)
    ax.set_xlabel("x (mm)", fontsize=8)
    ax.set_ylabel("y (mm)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=7, loc="best")


def _offset_panel(
    ax: Any, offsets: NDArray[np.float64], frame: NDArray[np.float64], limit: float, color: str
) -> None:
    """Row 2: each trial's offset (measured - model tip) across the arm, mm, with its mean arrow."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    lateral, vertical, _ = (offsets @ frame.T).T
    ax.scatter(lateral, vertical, s=5, color=color, alpha=0.35, linewidths=0, label="one trial")
    mean = np.array([lateral.mean(), vertical.mean()])
    ax.annotate("", xy=tuple(mean), xytext=(0, 0), arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.4})
    ax.plot([0], [0], "+", color="k", ms=9, mew=1.2)
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(t), np.sin(t), ":", color="0.5", lw=0.9)
    bar = AnchoredSizeBar(
        ax.transData,
        SCALE_BAR_MM,
        f"{SCALE_BAR_MM:g} mm",
        loc="upper right",
        pad=0.4,
        sep=3,
        frameon=False,
        size_vertical=0.012 * 2 * limit,
        fontproperties={"size": 7},
    )
    bar.set_label("scale bar")
    ax.add_artist(bar)
    ax.set_xlim(-limit, limit)
    ax.set_ylim(-limit, limit)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)
    ax.axvline(0, color="0.85", lw=0.6, zorder=0)
    ax.set_xlabel("across the arm (mm)", fontsize=8)
    ax.set_ylabel("vertical, z (mm)", fontsize=8)
    ax.tick_params(labelsize=7)


def _histogram(ax: Any, magnitudes: NDArray[np.float64], labels: tuple[str, ...], letter: str) -> None:
    """Row 3, left: the offset magnitudes per posture, with their means."""
    edges = np.linspace(0.0, float(magnitudes.max()) * 1.05, 31)
    for i, label in enumerate(labels):
        color = COLORS[i % len(COLORS)]
        m = magnitudes[i]
        ax.hist(m, bins=edges, histtype="step", lw=1.6, color=color, label=f"{label}: mean {m.mean():.2f} mm")
        ax.axvline(m.mean(), color=color, ls="--", lw=1.0)
    ax.set_xlabel("offset vs model, |measured tip - FK(q_IK)| (mm)", fontsize=8)
    ax.set_ylabel(f"trials (of {magnitudes.shape[1]})", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_xlim(left=0)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(
        f"{letter} offset magnitudes per posture (dashed: mean)\nthe paper's Fig. 10a-d annotates "
        "its offsets on photographs and prints no values",
        fontsize=8,
    )


def _budget_bars(ax: Any, result: Fig10Result, letter: str) -> None:
    """Row 3, right: mean magnitude of each budget term per posture."""
    terms = (
        ("ik", "IK"),
        ("mechanism", "mechanism"),
        ("tracker", "tracker"),
        ("registration", "registration"),
        ("offset", "offset vs model"),
    )
    p = len(result.labels)
    width = 0.8 / p
    x = np.arange(len(terms))
    for i, label in enumerate(result.labels):
        s = result.budget.stats(i)
        ax.bar(
            x + (i - (p - 1) / 2) * width,
            [s[k].mean for k, _ in terms],
            width,
            color=COLORS[i % len(COLORS)],
            label=label,
        )
    ax.set_xticks(x, [name for _, name in terms], fontsize=8)
    ax.set_xlabel("error term", fontsize=8)
    ax.set_ylabel("mean magnitude (mm)", fontsize=8)
    ax.tick_params(axis="y", labelsize=7)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(
        f"{letter} error budget, mean magnitude per term\n(offset vector = mechanism + tracker + "
        "registration vectors)",
        fontsize=8,
    )
