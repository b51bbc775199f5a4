"""``snakeik sweep-report``: Pareto-front figures and a table of the best designs.

Objectives (those the sweep computed; a column that is NaN everywhere is left out):
reachable fraction, fraction reached with the clearance, dexterity fraction (all larger
is better) and the largest static gravity torque over the joints (smaller is better).  The
front is computed per scene; a value a design lacks (NaN: no reached target to hold, dexterity
of a module the interval code does not cover) counts as the worst.  The paper's design
(11 / 53.12 mm links, four links) is marked in every figure and listed in every table, on the
front or not.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.sweep.pareto import pareto_mask
from snakeik.sweep.store import read_info, results_as_rows

__all__ = ["OBJECTIVES", "SweepReport", "objective_label", "write_report"]

#: (column, larger is better) of every objective, in figure order.
OBJECTIVES: tuple[tuple[str, bool], ...] = (
    ("reach_fraction", True),
    ("clear_fraction", True),
    ("dexterity_fraction", True),
    ("max_torque_nm_max", False),
)
#: Figure panels: (x column, y column).
_PANELS = (
    ("max_torque_nm_max", "reach_fraction"),
    ("clear_fraction", "reach_fraction"),
    ("max_torque_nm_max", "dexterity_fraction"),
    ("max_torque_nm_max", "clear_fraction"),
)
#: Marker per lead-module link count (in increasing order).
_MARKERS = ("^", "o", "s", "D", "v", "P")
_TABLE_COLUMNS = (
    ("lead_links", "links", "{:d}"),
    ("connecting_mm", "connecting mm", "{:g}"),
    ("proper_mm", "proper mm", "{:g}"),
    ("joint_limit_rad", "limit rad", "{:.3g}"),
    ("link_radius_mm", "radius mm", "{:g}"),
    ("insertion_travel_mm", "travel mm", "{:g}"),
    ("reach_fraction", "reach", "{:.3f}"),
    ("clear_fraction", "clear", "{:.3f}"),
    ("dexterity_fraction", "dexterity", "{:.3f}"),
    ("manipulability_mean", "manipulability", "{:.4g}"),
    ("max_torque_nm_max", "max torque N·m", "{:.4g}"),
)


def objective_label(column: str, metrics: Mapping[str, Any]) -> str:
    """Axis label of an objective, with the sweep's thresholds (``metrics`` from ``_sweep.json``)."""
    if column == "reach_fraction":
        return f"reachable fraction (exact, {metrics.get('tol_mm', 1e-6):g} mm)"
    if column == "clear_fraction":
        return f"reached with clearance >= {metrics.get('clearance_mm', float('nan')):g} mm"
    if column == "dexterity_fraction":
        return f"reached with >= {metrics.get('dexterity_rad', float('nan')):g} rad of self-motion"
    if column == "max_torque_nm_max":
        return "max static gravity torque, N·m"
    return column


@dataclass(frozen=True)
class SweepReport:
    """What :func:`write_report` wrote.

    Attributes
    ----------
    out : Path
        The report directory.
    figures : tuple of Path
        One Pareto figure per scene (``pareto.png``, or ``pareto_<scene>.png`` for several).
    table_md, table_csv : Path
        The best designs (Markdown and CSV).
    rows : int
        Result rows read.
    evaluated : int
        Rows with status ``"ok"``.
    front : int
        Pareto-optimal rows (all scenes).
    objectives : tuple of str
        The objective columns used.
    paper_rows : int
        Rows of the paper's design.
    """

    out: Path
    figures: tuple[Path, ...]
    table_md: Path
    table_csv: Path
    rows: int
    evaluated: int
    front: int
    objectives: tuple[str, ...]
    paper_rows: int

    def summary(self) -> str:
        """One line for the CLI."""
        paper = (
            f"{self.paper_rows} rows of the paper's design"
            if self.paper_rows
            else "the paper's design is not in it"
        )
        return (
            f"{self.rows} result rows ({self.evaluated} evaluated), {self.front} on the Pareto front of "
            f"{', '.join(self.objectives)}; {paper}; wrote {', '.join(str(f) for f in self.figures)}, "
            f"{self.table_md}, {self.table_csv}"
        )


def _column(rows: Sequence[Mapping[str, Any]], name: str) -> NDArray[np.float64]:
    return np.array([np.nan if r[name] is None else float(r[name]) for r in rows], dtype=float)


def _objectives(rows: Sequence[Mapping[str, Any]]) -> list[tuple[str, bool]]:
    return [(c, up) for c, up in OBJECTIVES if rows and not np.isnan(_column(rows, c)).all()]


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ModuleNotFoundError:
        raise ModuleNotFoundError("sweep reports need matplotlib: pip install 'snakeik[plot]'") from None
    return plt


def _front_line(
    x: NDArray[np.float64], y: NDArray[np.float64], x_up: bool
) -> tuple[list[float], list[float]]:
    """The 2-D front of (x, y) (y larger is better) as a staircase, sorted along x."""
    keep = pareto_mask(np.stack([x, y], axis=1), [x_up, True])
    order = np.argsort(x[keep], kind="stable")
    fx, fy = x[keep][order], y[keep][order]
    return fx.tolist(), fy.tolist()


def _plot_scene(
    path: Path,
    rows: Sequence[Mapping[str, Any]],
    front: NDArray[np.bool_],
    objectives: Sequence[str],
    metrics: Mapping[str, Any],
    title: str,
) -> None:
    from snakeik.plotting import save

    plt = _pyplot()
    panels = [(x, y) for x, y in _PANELS if x in objectives and y in objectives]
    if not panels:  # only one objective: its distribution over the designs
        panels = [("lead_links", objectives[0])]
    panels = panels[:3]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.4), squeeze=False)
    paper = np.array([bool(r["paper_design"]) for r in rows])
    links = np.array([int(r["lead_links"]) for r in rows])
    for ax, (xc, yc) in zip(axes[0], panels, strict=True):
        x, y = _column(rows, xc), _column(rows, yc)
        for k, n in enumerate(sorted(set(links.tolist()))):
            m = _MARKERS[k % len(_MARKERS)]
            sel = links == n
            ax.scatter(
                x[sel & ~front], y[sel & ~front], s=12, marker=m, color="0.65", label=f"{n}-link designs"
            )
            ax.scatter(x[sel & front], y[sel & front], s=22, marker=m, color="C0")
        ax.scatter([], [], s=22, color="C0", label="Pareto-optimal (all objectives)")
        if xc != "lead_links":
            fx, fy = _front_line(x, y, dict(OBJECTIVES)[xc])
            ax.step(fx, fy, where="post" if dict(OBJECTIVES)[xc] else "pre", color="C0", lw=1, alpha=0.7)
        if paper.any():
            ax.scatter(
                x[paper],
                y[paper],
                s=140,
                marker="*",
                color="tab:red",
                edgecolor="k",
                zorder=5,
                label="paper's design (11 / 53.12 mm, 4 links)",
            )
        ax.set_xlabel(objective_label(xc, metrics) if xc != "lead_links" else "links in the lead module")
        ax.set_ylabel(objective_label(yc, metrics))
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save(fig, path)


def _fmt(value: Any, spec: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return spec.format(value)


def _best(
    rows: Sequence[Mapping[str, Any]], front: NDArray[np.bool_], objectives: Sequence[str], top: int
) -> list[int]:
    """Table rows: the front sorted by reach (then the other objectives), at most ``top``; the paper's."""
    up = dict(OBJECTIVES)

    def sort_key(i: int) -> tuple[float, ...]:
        out = []
        for c in objectives:
            v = rows[i][c]
            v = -math.inf if v is None or math.isnan(v) else float(v)
            out.append(-v if up[c] else (math.inf if v == -math.inf else v))
        return tuple(out)

    chosen = sorted(np.flatnonzero(front).tolist(), key=sort_key)[:top]
    chosen += [i for i, r in enumerate(rows) if r["paper_design"] and i not in chosen]
    return chosen


def write_report(results: str | Path, out: str | Path, *, top: int = 20) -> SweepReport:
    """Read a sweep's results and write the Pareto figures and the best-designs table.

    Parameters
    ----------
    results : str or Path
        The result directory of ``snakeik sweep``.
    out : str or Path
        Report directory (created).
    top : int
        Pareto-optimal designs listed per scene (the paper's design is added to these).

    Returns
    -------
    SweepReport

    Raises
    ------
    FileNotFoundError, ValueError
        ``results`` is missing or not a result directory, or holds no evaluated design.
    """
    from snakeik.model.files import atomic_output, atomic_write

    info = read_info(results)
    metrics = info.get("metrics", {})
    all_rows = results_as_rows(results)
    ok = [r for r in all_rows if r["status"] == "ok"]
    if not ok:
        raise ValueError(
            f"{str(results)!r} holds no evaluated design ({len(all_rows)} rows, none with status ok)"
        )
    objectives = [c for c, _ in _objectives(ok)]
    up = dict(OBJECTIVES)
    dest = Path(out)
    dest.mkdir(parents=True, exist_ok=True)
    scenes = sorted({r["scene"] for r in ok})
    figures: list[Path] = []
    md = [f"# Sweep {info.get('name', '')}: best designs", ""]
    table: list[list[Any]] = []
    n_front = 0
    for scene in scenes:
        rows = [r for r in ok if r["scene"] == scene]
        vals = np.stack([_column(rows, c) for c in objectives], axis=1)
        worst = np.where([up[c] for c in objectives], -np.inf, np.inf)
        vals = np.where(np.isnan(vals), worst, vals)  # not computed (e.g. no reached target) counts as worst
        front = pareto_mask(vals, [up[c] for c in objectives])
        n_front += int(front.sum())
        fig = dest / ("pareto.png" if len(scenes) == 1 else f"pareto_{scene or 'none'}.png")
        title = f"sweep {info.get('name', '')}: {len(rows)} designs" + (f", scene {scene}" if scene else "")
        _plot_scene(fig, rows, front, objectives, metrics, title)
        figures.append(fig)
        md += _scene_table(rows, front, objectives, top, scene, fig.name, table)
    unsupported = len([r for r in all_rows if r["status"] == "unsupported"])
    if unsupported:
        md += [
            f"{unsupported} designs not evaluated (status `unsupported`: the exact solver cannot solve them)."
        ]
    atomic_write(dest / "best_designs.md", "\n".join(md) + "\n")
    with atomic_output(dest / "best_designs.csv") as fh:
        w = csv.writer(fh)
        w.writerow(["scene", "rank", "pareto", "paper_design", "key", *(c for c, _, _ in _TABLE_COLUMNS)])
        w.writerows(table)
    return SweepReport(
        out=dest,
        figures=tuple(figures),
        table_md=dest / "best_designs.md",
        table_csv=dest / "best_designs.csv",
        rows=len(all_rows),
        evaluated=len(ok),
        front=n_front,
        objectives=tuple(objectives),
        paper_rows=sum(1 for r in ok if r["paper_design"]),
    )


def _scene_table(
    rows: Sequence[Mapping[str, Any]],
    front: NDArray[np.bool_],
    objectives: Sequence[str],
    top: int,
    scene: str,
    figure: str,
    csv_rows: list[list[Any]],
) -> list[str]:
    """Markdown lines of one scene's best designs; appends the CSV rows."""
    head = f"## Scene {scene}" if scene else "## No scene"
    lines = [
        head,
        "",
        f"{len(rows)} designs, {int(front.sum())} Pareto-optimal on {', '.join(objectives)} (`{figure}`).",
        "",
    ]
    cols = ["#", "", *(label for _, label, _ in _TABLE_COLUMNS)]
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for rank, i in enumerate(_best(rows, front, objectives, top), start=1):
        r = rows[i]
        mark = ("★ paper " if r["paper_design"] else "") + ("front" if front[i] else "")
        cells = [str(rank), mark.strip(), *(_fmt(r[c], f) for c, _, f in _TABLE_COLUMNS)]
        lines.append("| " + " | ".join(cells) + " |")
        csv_rows.append(
            [
                scene,
                rank,
                bool(front[i]),
                bool(r["paper_design"]),
                r["key"],
                *(r[c] for c, _, _ in _TABLE_COLUMNS),
            ]
        )
    return [*lines, ""]
