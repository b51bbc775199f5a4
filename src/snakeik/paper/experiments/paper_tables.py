"""The paper's method next to the paper's Tables 2, 3 and 4, as plain data.

* :func:`table2_comparison` - virtual points (Table 2), row by row;
* :func:`table3_comparison` - joint angles, tips and errors (Table 3), row by row;
* :func:`workspace_reach` - reach on the Table 4 workspaces (two-link 441^2,
  four-link 21^4) at 1 and 3 mm, broken down by target elevation |z|, distance
  |p| and joint value.

Every function returns lists / dicts of Python numbers (JSON-serialisable), reads
only the package data (:mod:`snakeik.paper.printed_tables`) and writes nothing.  Run
``python -m snakeik.paper.experiments.paper_tables`` to print all three comparisons.
All lengths in mm, angles in rad.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.registry import solve
from snakeik.ik.result import IKResult
from snakeik.ik.virtual_points.chain import ModuleSolution
from snakeik.model.kinematics import fk, fk_frames
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LENGTH_EPS_MM, PAPER_THRESHOLDS_MM
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.workspace import (
    QUICK_SEED,
    WORKSPACE_SIZE,
    WorkspaceRun,
    paper_robot,
    reach,
    solve_workspace,
)

__all__ = [
    "PAPER_REACH_PERCENT",
    "TABLE2_NOTES",
    "TABLE3_NOTES",
    "TABLE_TOL_MM",
    "THETA_TOL_RAD",
    "main",
    "reach_breakdown",
    "reading_checks",
    "table2_comparison",
    "table3_comparison",
    "workspace_reach",
]

#: Table 4: the paper's reach (%) by (links, threshold mm), from the printed table.
PAPER_REACH_PERCENT = {key: row.percent for key, row in paper_data.table4_reach().items()}
#: A printed coordinate (3 decimals) counts as reproduced within this, mm.
TABLE_TOL_MM = 0.002
#: A printed angle (3 decimals, so +-0.0005 from rounding) counts as reproduced within this, rad.
THETA_TOL_RAD = 0.0015

#: What we found about Table 2 rows that do not reproduce with Eqs. 8-9.
TABLE2_NOTES = {
    1: "VP y printed 8.477; 11 * unit(target_xy) gives 8.7477: the print dropped a digit (8.[7]477)",
    9: "these VPs are those of target (-40.512, 29.263, -13.329) (y 29.263, not 21.263): "
    "a digit typo in the printed target or in the VPs' input; Table 3 row 9's angles are for y = 21.263",
    12: "these VPs are row 9's (target y = 21.263), copied into row 12; Table 3 row 12's "
    "angles are for row 12's own target",
}
#: What we found about Table 3 rows (which construction reproduces them, and the exceptions).
TABLE3_NOTES = {
    6: "Eqs. 8-9",
    7: "Eqs. 8-9",
    9: "Eqs. 8-9",
    12: "Eqs. 8-9",
    8: "Eqs. 5-7 (Eqs. 8-9 give other angles)",
    10: "Eqs. 5-7 (Eqs. 8-9 give the mirrored posture, VP_M across the chord: theta3 -1.264 vs 1.262)",
    11: "Eqs. 8-9, but the paper applied Eq. 15's +gamma (theta1 2.754) although it moves the tip "
    "0.004 mm further away (0.433 -> 0.437 mm); the text's rule keeps theta1 = 2.740",
    13: "Eqs. 5-7 (Eqs. 8-9 would give 0.974 mm, below 1 mm)",
    14: "angles = Eqs. 8-9 WITHOUT Eq. 15 (correction=False); the printed tip and error are those of "
    "Eqs. 5-7 with Eq. 15 (tip within 0.011 mm, error 0.267 vs 0.266): the row mixes two runs, "
    "which is why FK of its printed angles misses its printed tip by 0.76 mm",
    15: "Eqs. 5-7; theta4 0.4974 vs printed 0.500 (unexplained 0.0026 rad), other angles match",
}

_VP_KEYS = (("vp_c1", "vpc1"), ("vp_m", "vpm"), ("vp_c2", "vpc2"))
#: Table 2 rows whose VPs belong to another target (found by search; see TABLE2_NOTES).
_TABLE2_EXPLAINED = {9: (-40.512, 29.263, -13.329), 12: (-40.512, 21.263, -13.329)}


def _solve_rows(
    targets: NDArray[np.float64], links: NDArray[np.float64], **options: Any
) -> dict[int, tuple[IKResult, int]]:
    """Solve each table row with its own module: {row index: (batch result, index in it)}."""
    out = {}
    for n in (2, 4):
        idx = np.flatnonzero(links == n)
        if idx.size == 0:
            continue
        opts = options if n == 4 else {}
        res = solve(paper_robot(n), targets[idx], method="paper", **opts)
        for k, i in enumerate(idx):
            out[int(i)] = (res, k)
    return out


def table2_comparison(*, vp_m: str = "eq8-9") -> list[dict[str, Any]]:
    """Our virtual points next to Table 2's, row by row.

    Parameters
    ----------
    vp_m : {"eq8-9", "eq5-7"}
        Construction of VP_M for the four-link rows (Table 2 itself is Eqs. 8-9).

    Returns
    -------
    list of dict
        One per row: ``id``, ``module_links``, ``target`` [x, y, z] mm, then for each
        point ``p`` in ``vp_c1``, ``vp_m``, ``vp_c2`` (two-link rows: ``vp_c1`` only, our
        ``vp_1``): ``paper_<p>`` and ``ours_<p>`` [x, y, z] mm and ``diff_<p>_mm``
        (largest coordinate difference); ``max_diff_mm``, ``reproduced``
        (``max_diff_mm <= TABLE_TOL_MM``) and ``note`` (see :data:`TABLE2_NOTES`).  Rows 9
        and 12 (with Eqs. 8-9) also carry ``explained_by_target`` (the target whose VPs
        they print) and ``explained_max_diff_mm``.
    """
    t2 = paper_data.table2()
    solved = _solve_rows(t2["target"], t2["module_links"], vp_m=vp_m)
    rows = []
    for i, rid in enumerate(t2["id"]):
        res, k = solved[i]
        n = int(t2["module_links"][i])
        row = {"id": int(rid), "module_links": n, "target": t2["target"][i].tolist()}
        diffs = []
        for ours_key, paper_key in _VP_KEYS[:1] if n == 2 else _VP_KEYS:
            ours = res.extras["vp_1" if n == 2 else ours_key][k]
            paper = t2[paper_key][i]
            d = float(np.abs(ours - paper).max())
            row[f"paper_{ours_key}"] = paper.tolist()
            row[f"ours_{ours_key}"] = ours.tolist()
            row[f"diff_{ours_key}_mm"] = d
            diffs.append(d)
        row["max_diff_mm"] = max(diffs)
        row["reproduced"] = bool(row["max_diff_mm"] <= TABLE_TOL_MM)
        row["note"] = TABLE2_NOTES.get(int(rid), "")
        if int(rid) in _TABLE2_EXPLAINED and vp_m == "eq8-9":
            target = _TABLE2_EXPLAINED[int(rid)]
            other = solve(paper_robot(4), target, method="paper")
            row["explained_by_target"] = list(target)
            row["explained_max_diff_mm"] = max(
                float(np.abs(other.extras[k] - t2[pk][i]).max()) for k, pk in _VP_KEYS
            )
        rows.append(row)
    return rows


def _eq15_candidates(q0: NDArray[np.float64], target: NDArray[np.float64]) -> dict[str, float]:
    """Eq. 15's correction of theta1 by +-gamma from the uncorrected four-link answer ``q0`` (rad)."""
    robot = paper_robot(4)
    e0 = float(np.linalg.norm(fk(robot, q0) - target))
    g = float(np.arcsin(min(e0 / np.linalg.norm(target), 1.0)))
    step = np.array([g, 0.0, 0.0, 0.0])
    return {
        "err_uncorrected_mm": e0,
        "gamma_rad": g,
        "err_plus_gamma_mm": float(np.linalg.norm(fk(robot, q0 + step) - target)),
        "err_minus_gamma_mm": float(np.linalg.norm(fk(robot, q0 - step) - target)),
    }


def table3_comparison(*, vp_m: str = "eq8-9", correction: bool = True) -> list[dict[str, Any]]:
    """Our joint angles, tips and errors next to Table 3's, row by row.

    Parameters
    ----------
    vp_m : {"eq8-9", "eq5-7"}
        Construction of VP_M for the four-link rows.
    correction : bool
        Eq. 15 on or off for the four-link rows.

    Returns
    -------
    list of dict
        One per row: ``id``, ``module_links``, ``target`` mm; ``paper_theta`` and ``theta``
        (rad, 2 or 4 values), ``theta_diff_rad`` (largest difference); ``paper_tip``, ``tip``
        mm and ``tip_diff_mm`` (distance between them); ``paper_err_mm``, ``err_mm``;
        ``fk_gap_mm`` (distance from FK of the paper's printed angles to its printed tip:
        a check of the table itself); ``reproduced`` (angles within
        :data:`THETA_TOL_RAD`); ``note`` (see :data:`TABLE3_NOTES`).  Four-link rows also
        carry Eq. 15's candidates: ``err_uncorrected_mm``, ``gamma_rad``,
        ``err_plus_gamma_mm`` and ``err_minus_gamma_mm``.
    """
    t3 = paper_data.table3()
    links = t3["module_links"]
    solved = _solve_rows(t3["target"], links, vp_m=vp_m, correction=correction)
    rows = []
    for i, rid in enumerate(t3["id"]):
        res, k = solved[i]
        n = int(links[i])
        paper_theta = t3["theta"][i, :n]
        theta = res.q[k]
        paper_tip = t3["actual"][i]
        alt = _eq15_candidates(res.extras["q_uncorrected"][k], t3["target"][i]) if n == 4 else {}
        rows.append(
            {
                "id": int(rid),
                "module_links": n,
                "target": t3["target"][i].tolist(),
                "paper_theta": paper_theta.tolist(),
                "theta": theta.tolist(),
                "theta_diff_rad": float(np.abs(theta - paper_theta).max()),
                "paper_tip": paper_tip.tolist(),
                "tip": res.tip[k].tolist(),
                "tip_diff_mm": float(np.linalg.norm(res.tip[k] - paper_tip)),
                "paper_err_mm": float(t3["err_mm"][i]),
                "err_mm": float(res.error_mm[k]),
                "fk_gap_mm": float(np.linalg.norm(fk(paper_robot(n), paper_theta) - paper_tip)),
                "reproduced": bool(np.abs(theta - paper_theta).max() <= THETA_TOL_RAD),
                "note": TABLE3_NOTES.get(
                    int(rid), "Eq. 1 with base angle 0 or pi, Eqs. 2-3" if n == 2 else ""
                ),
                **alt,
            }
        )
    return rows


def _bins(
    values: NDArray[np.float64],
    err: NDArray[np.float64],
    edges: NDArray[np.float64],
    thresholds: Sequence[float],
    unit: str = "mm",
) -> list[dict[str, Any]]:
    """Per bin ``[lo, hi)`` of ``values``: ``lo_<unit>``, ``hi_<unit>``, ``n`` and ``percent_<t>mm``."""
    out = []
    for lo, hi in itertools.pairwise(edges):
        m = (values >= lo) & (values < hi)
        row: dict[str, Any] = {f"lo_{unit}": float(lo), f"hi_{unit}": float(hi), "n": int(m.sum())}
        for t in thresholds:
            row[f"percent_{t:g}mm"] = float(100.0 * np.mean(err[m] <= t)) if m.any() else float("nan")
        out.append(row)
    return out


@dataclass(frozen=True)
class _FourLinkBreakdown:
    """The four-link-only parts of :func:`reach_breakdown` (see its Returns)."""

    by_joint: list[list[dict[str, float]]]
    by_link3_miss: list[dict[str, Any]]
    planar: list[dict[str, Any]]


def _by_joint(
    q: NDArray[np.float64], err: NDArray[np.float64], threshold: float
) -> list[list[dict[str, float]]]:
    """Per joint, per grid value: percent reached at ``threshold`` (mm)."""
    grid = np.unique(q[:, 0])
    return [
        [
            {
                "value_rad": float(v),
                "percent": float(100.0 * np.mean(err[np.isclose(q[:, j], v)] <= threshold)),
            }
            for v in grid
        ]
        for j in range(q.shape[1])
    ]


def _link3_miss_deg(robot: Robot, extras: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
    """Angle (deg) by which VP_M -> VP_C2 leaves the plane link 3 can sweep.

    Eq. 12 puts VP_C2 at VP_M's height, but link 3 can only sweep the plane normal to
    joint 3's axis z_2, which tilts with theta_2: this angle is what the second module
    cannot follow.
    """
    frames = fk_frames(robot, extras["q_uncorrected"])
    d = extras["vp_c2"] - extras["vp_m"]
    d = d / np.linalg.norm(d, axis=1)[:, None]
    return np.degrees(np.arcsin(np.clip(np.abs(np.einsum("ni,ni->n", d, frames[:, 2, :3, 2])), 0.0, 1.0)))


def _planar(q: NDArray[np.float64], err: NDArray[np.float64], threshold: float) -> list[dict[str, Any]]:
    """Percent reached at ``threshold`` (mm) on the planar postures the paper names."""
    out = []
    for label, (i, j) in (
        ("q2=q4=0 (horizontal plane)", (1, 3)),
        ("q1=q3=0 (vertical x-z plane)", (0, 2)),
    ):
        m = np.isclose(q[:, i], 0.0) & np.isclose(q[:, j], 0.0)
        percent = float(100.0 * np.mean(err[m] <= threshold)) if m.any() else float("nan")
        out.append({"subset": label, "n": int(m.sum()), "percent": percent})
    return out


def _four_link_breakdown(run: WorkspaceRun, thresholds: Sequence[float]) -> _FourLinkBreakdown:
    err = run.batch.error_mm
    miss = _link3_miss_deg(paper_robot(4), run.batch.extras)
    return _FourLinkBreakdown(
        by_joint=_by_joint(run.grid_q, err, thresholds[0]),
        by_link3_miss=_bins(miss, err, np.array([0.0, 2, 5, 10, 20, 30, 45, 90.001]), thresholds, unit="deg"),
        planar=_planar(run.grid_q, err, thresholds[0]),
    )


def reach_breakdown(
    run: WorkspaceRun,
    thresholds: Sequence[float] = PAPER_THRESHOLDS_MM,
    *,
    z_step_mm: float = 10.0,
    p_step_mm: float = 10.0,
) -> dict[str, Any]:
    """Reach of the paper's method on a solved Table 4 workspace, with its breakdowns.

    Parameters
    ----------
    run : WorkspaceRun
        ``method="paper"`` over a workspace (:func:`snakeik.paper.workspace.solve_workspace`).
    thresholds : sequence of float
        Error thresholds in mm; a target counts as reached when ``error_mm <= threshold``.
    z_step_mm, p_step_mm : float
        Bin widths (mm) of the breakdowns by target elevation |z| and distance |p|.

    Returns
    -------
    dict
        As :func:`workspace_reach`.
    """
    if run.method != "paper":
        raise ValueError(f"reach_breakdown analyses the paper method's run, got method {run.method!r}")
    thr = tuple(float(t) for t in thresholds)
    robot = paper_robot(run.n_links)
    err, targets = run.batch.error_mm, run.targets
    z = np.abs(targets[:, 2])
    p = np.linalg.norm(targets, axis=1)
    top = float(robot.reach) + max(z_step_mm, p_step_mm)
    elevation = np.degrees(np.arcsin(np.clip(targets[:, 2] / np.maximum(p, LENGTH_EPS_MM), -1.0, 1.0)))
    four = _four_link_breakdown(run, thr) if run.n_links == 4 else _FourLinkBreakdown([], [], [])
    return {
        "n_links": run.n_links,
        "total": WORKSPACE_SIZE,
        "evaluated": run.n,
        "seconds": run.batch.wall_s,
        "options": dict(run.batch.options),
        "reach": [
            {
                "threshold_mm": r.threshold_mm,
                "reached": r.reached,
                "percent": r.percent,
                "paper_percent": PAPER_REACH_PERCENT.get((run.n_links, r.threshold_mm)),
            }
            for r in run.reach(thr)
        ],
        "error_mm": {
            "median": float(np.median(err)),
            "p90": float(np.percentile(err, 90)),
            "max": float(err.max()),
        },
        "by_z": _bins(z, err, np.arange(0.0, top, z_step_mm), thr),
        "by_p": _bins(p, err, np.arange(0.0, top, p_step_mm), thr),
        "by_elevation": _bins(
            np.abs(elevation), err, np.append(np.arange(0.0, 90.0, 10.0), 90.001), thr, unit="deg"
        ),
        "by_joint": four.by_joint,
        "by_link3_miss": four.by_link3_miss,
        "planar": four.planar,
    }


def workspace_reach(
    n_links: int,
    thresholds: Sequence[float] = PAPER_THRESHOLDS_MM,
    subsample: int | None = None,
    *,
    z_step_mm: float = 10.0,
    p_step_mm: float = 10.0,
    seed: int | None = None,
    **options: Any,
) -> dict[str, Any]:
    """Reach of the paper's method on a Table 4 workspace.

    Parameters
    ----------
    n_links : {2, 4}
        Two-link (441^2 grid, step 2 pi / 441) or four-link (21^4 grid, step 0.3 rad) module.
    thresholds : sequence of float
        Error thresholds in mm; a target counts as reached when ``error_mm <= threshold``.
    subsample : int, optional
        Evaluate a seeded random subsample of this many grid points (default: all 194,481).
    z_step_mm, p_step_mm : float
        Bin widths (mm) of the breakdowns by target elevation |z| and distance |p|.
    seed : int, optional
        Subsample seed (default :data:`snakeik.paper.workspace.QUICK_SEED`).
    **options
        Options of the paper method (``vp_m``, ``correction``, ...), four links only.

    Returns
    -------
    dict
        ``n_links``, ``total`` (grid size), ``evaluated``, ``seconds`` (wall time of the
        batched solve), ``options``; ``reach``: one dict per threshold with
        ``threshold_mm``, ``reached``, ``percent`` and ``paper_percent`` (Table 4, or
        None); ``error_mm``: ``median``, ``p90``, ``max``; ``by_z`` and ``by_p``: per bin
        ``lo_mm``, ``hi_mm``, ``n`` and ``percent_<t>mm`` per threshold; ``by_elevation``:
        the same by target elevation angle asin(|z| / |p|) (``lo_deg``, ``hi_deg``);
        four links only (else empty lists): ``by_joint``, per joint, per grid value,
        ``percent`` reached at the first threshold, and ``by_link3_miss``, bins (deg) of
        the angle by which the direction VP_M -> VP_C2 (Eq. 12, horizontal) leaves the
        plane link 3 can sweep (normal to joint 3's axis), and ``planar``: ``percent``
        reached (first threshold) on the planar postures the paper names, q2 = q4 = 0
        and q1 = q3 = 0.
    """
    run = solve_workspace(
        "paper",
        n_links,
        subsample,
        QUICK_SEED if seed is None else seed,
        options=options if n_links == 4 else {},
    )
    return reach_breakdown(run, thresholds, z_step_mm=z_step_mm, p_step_mm=p_step_mm)


#: Options of the four-link construction as the paper method uses them by default.
_FOUR_LINK_DEFAULTS: dict[str, Any] = {
    "lv": 64.12,
    "vp_m": "eq8-9",
    "base_angle": "eq4",
    "bisector_height": None,
    "correction": True,
}
#: Table 2 rows our Eqs. 8-9 reproduce (1-based ids).
_TABLE2_EQ89_ROWS = [6, 7, 8, 10, 11, 13, 14, 15]


def _four_link(targets: NDArray[np.float64], **changes: Any) -> ModuleSolution:
    """The four-link construction of the paper method with ``changes`` to its defaults."""
    from snakeik.ik.virtual_points import solver as vp_solver

    return vp_solver._solve_four_link(paper_robot(4), targets, **(_FOUR_LINK_DEFAULTS | changes))


def _check_eq1() -> dict[str, Any]:
    """Two-link base angle exactly 0 / pi vs the literal ``acos``: our error (mm), Table 3 rows 1-5."""
    from snakeik.ik.virtual_points import solver as vp_solver

    r2, t3 = paper_robot(2), paper_data.table3()
    tp = t3["target"][:5]
    vals = []
    for snap in (True, False):
        q = vp_solver._solve_two_link(r2, tp, _snap=snap).q
        vals.append(np.linalg.norm(fk(r2, q) - tp, axis=1).tolist())
    return {
        "reading": "eq1",
        "chosen": "base angle exactly 0 or pi (sign of Eq. 1's argument)",
        "alternative": "acos(clip(Eq. 1's argument))",
        "rows": [1, 2, 3, 4, 5],
        "unit": "mm",
        "paper_value": t3["err_mm"][:5].tolist(),
        "chosen_value": vals[0],
        "alternative_value": vals[1],
    }


def _vp_diff(extras: Mapping[str, NDArray[np.float64]]) -> list[float]:
    """Per row of :data:`_TABLE2_EQ89_ROWS`, the largest VP difference (mm) to Table 2."""
    t2 = paper_data.table2()
    idx = [i - 1 for i in _TABLE2_EQ89_ROWS]
    return np.max([np.abs(extras[k] - t2[p][idx]).max(axis=1) for k, p in _VP_KEYS], axis=0).tolist()


def _check_eq9_and_lv() -> list[dict[str, Any]]:
    """Eq. 9 as printed vs re-normalised, and L_V = 64.12 vs 64 mm: VP differences to Table 2."""
    from snakeik.ik.virtual_points.construction import connecting_sigma

    tp = paper_data.table2()["target"][[i - 1 for i in _TABLE2_EQ89_ROWS]]
    chosen = _vp_diff(_four_link(tp).extras)
    sigma = float(connecting_sigma(np.array(64.0), 11.0, 53.12))
    return [
        {
            "reading": "eq9",
            "chosen": "Eq. 9 as printed (not re-normalised)",
            "alternative": "Eq. 9 re-normalised to a unit vector",
            "rows": _TABLE2_EQ89_ROWS,
            "unit": "mm",
            "chosen_value": chosen,
            "alternative_value": _vp_diff(_four_link(tp, _normalise_eq9=True).extras),
        },
        {
            "reading": "lv",
            "chosen": "L_V = L1 + L2 = 64.12 mm (Eq. 10's sigma = 0)",
            "alternative": f"L_V = 64 mm as the text says (Eq. 10's sigma = {sigma:.3f} rad)",
            "rows": _TABLE2_EQ89_ROWS,
            "unit": "mm",
            "chosen_value": chosen,
            "alternative_value": _vp_diff(_four_link(tp, lv=64.0).extras),
        },
    ]


def _check_eq13() -> dict[str, Any]:
    """3-D angle vs angle projected on the joint's plane: largest |theta - printed| (rad)."""
    t3 = paper_data.table3()
    rows13 = [
        (6, "eq8-9"),
        (7, "eq8-9"),
        (9, "eq8-9"),
        (12, "eq8-9"),
        (8, "eq5-7"),
        (10, "eq5-7"),
        (13, "eq5-7"),
    ]
    vals: dict[bool, list[float]] = {False: [], True: []}
    for rid, vm in rows13:
        tp1 = t3["target"][rid - 1 : rid]
        for proj in (False, True):
            q = _four_link(tp1, vp_m=vm, _projected=proj).q
            vals[proj].append(float(np.abs(q[0] - t3["theta"][rid - 1]).max()))
    return {
        "reading": "eq13",
        "chosen": "3-D angle signed about the joint axis",
        "alternative": "angle after projection onto the joint's plane",
        "rows": [r for r, _ in rows13],
        "unit": "rad",
        "chosen_value": vals[False],
        "alternative_value": vals[True],
    }


def _check_variants(reach_subsample: int | None) -> dict[str, Any]:
    """The best per target of Eqs. 8-9 / 5-7 x Eq. 4 / 17: four-link reach (%) at 1 and 3 mm."""
    errs = {
        (vm, ba): solve_workspace(
            "paper", 4, reach_subsample, options={"vp_m": vm, "base_angle": ba}
        ).batch.error_mm
        for vm in ("eq8-9", "eq5-7")
        for ba in ("eq4", "eq17")
    }
    best = np.minimum.reduce(list(errs.values()))
    return {
        "reading": "variants",
        "chosen": "Eqs. 8-9 with Eq. 4 for every target",
        "alternative": "best per target of Eqs. 8-9 / 5-7 x Eq. 4 / 17",
        "rows": ["1 mm", "3 mm"],
        "unit": "%",
        "chosen_value": [r.percent for r in reach(errs[("eq8-9", "eq4")], PAPER_THRESHOLDS_MM)],
        "alternative_value": [r.percent for r in reach(best, PAPER_THRESHOLDS_MM)],
        "paper_value": [PAPER_REACH_PERCENT[(4, 1.0)], PAPER_REACH_PERCENT[(4, 3.0)]],
    }


def reading_checks(*, reach_subsample: int | None = None) -> list[dict[str, Any]]:
    """Alternative readings of the printed equations, and how far each misses the tables.

    Each entry justifies one choice of :mod:`snakeik.ik.virtual_points.solver` with numbers:
    ``reading``, ``chosen`` and ``alternative`` (descriptions), ``rows`` (the table rows
    compared), ``chosen_value`` and ``alternative_value`` (lists, one per row) and ``unit``.

    * ``eq1``: two-link base angle exactly 0 / pi vs the literal ``acos`` - our error (mm) on
      Table 3 rows 1-5 (printed 2.3e-4 .. 8.0e-4 mm);
    * ``eq9``: Eq. 9 as printed vs re-normalised - largest VP difference (mm) to Table 2;
    * ``eq13``: 3-D angle vs angle projected on the joint's plane - largest |theta - printed|
      (rad) on the Table 3 rows each construction reproduces;
    * ``lv``: L_V = 64.12 vs the text's 64 mm - largest VP difference (mm) to Table 2;
    * ``variants``: the best per target of Eqs. 8-9 / 5-7 x Eq. 4 / 17 - four-link reach (%)
      at 1 and 3 mm (``reach_subsample`` targets, default all), next to the default's.
    """
    eq9, lv = _check_eq9_and_lv()
    return [_check_eq1(), eq9, lv, _check_eq13(), _check_variants(reach_subsample)]


# --------------------------------------------------------------------------- printing
def _v(x: Sequence[float], d: int = 3) -> str:
    return "(" + ", ".join(f"{float(c):.{d}f}" for c in x) + ")"


def _print_table2() -> None:
    print("== Table 2: virtual points, ours (Eqs. 8-9) vs paper; max coordinate difference mm")
    for r in table2_comparison():
        pts = ["vp_c1"] if r["module_links"] == 2 else ["vp_c1", "vp_m", "vp_c2"]
        diffs = " ".join(f"{k}={r[f'diff_{k}_mm']:.4f}" for k in pts)
        print(
            f"row {r['id']:2d} ({r['module_links']}-link) {'ok ' if r['reproduced'] else 'NO '} {diffs}"
            + (f"  [{r['note']}]" if r["note"] else "")
        )
        if "explained_by_target" in r:
            print(
                f"        ours for target {_v(r['explained_by_target'])}: "
                f"max diff {r['explained_max_diff_mm']:.4f} mm"
            )


def _print_table3() -> None:
    variants = [("eq8-9", True), ("eq5-7", True), ("eq8-9", False)]
    tables = {v: table3_comparison(vp_m=v[0], correction=v[1]) for v in variants}
    print("== Table 3: max |theta - paper| rad / our error mm (paper error) per variant")
    print("   variants: A = Eqs. 8-9 + Eq. 15, B = Eqs. 5-7 + Eq. 15, C = Eqs. 8-9 without Eq. 15")
    for i, base in enumerate(tables[variants[0]]):
        cells = []
        for name, v in zip("ABC", variants, strict=True):
            r = tables[v][i]
            mark = "*" if r["reproduced"] else " "
            cells.append(
                f"{name} {r['theta_diff_rad']:.4f}{mark} e={r['err_mm']:.3f} tipd={r['tip_diff_mm']:.3f}"
            )
        print(
            f"row {base['id']:2d} paper e={base['paper_err_mm']:.3g} fk_gap={base['fk_gap_mm']:.3f} | "
            + " | ".join(cells if base["module_links"] == 4 else cells[:1])
        )
        if base["note"]:
            print(f"        {base['note']}")
        if base["module_links"] == 4:
            print(
                f"        A: Eq. 15 candidates: e0={base['err_uncorrected_mm']:.3f}, "
                f"gamma={base['gamma_rad']:.4f}, +gamma e={base['err_plus_gamma_mm']:.3f}, "
                f"-gamma e={base['err_minus_gamma_mm']:.3f}"
            )
    print("   (* = all angles within", THETA_TOL_RAD, "rad; tipd = |our tip - printed tip| mm)")


def _bin_line(bins: list[dict[str, Any]], unit: str) -> str:
    return "; ".join(
        f"{b[f'lo_{unit}']:.0f}-{b[f'hi_{unit}']:.0f}: n={b['n']} "
        f"{b['percent_1mm']:.1f}%/{b['percent_3mm']:.1f}%"
        for b in bins
        if b["n"]
    )


def _print_four_link_breakdown(w: dict[str, Any]) -> None:
    for key, label in (("by_z", "|z|"), ("by_p", "|p|")):
        print(f"   reach by {label} (mm): " + _bin_line(w[key], "mm"))
    for key, label in (("by_elevation", "elevation"), ("by_link3_miss", "link-3 plane miss")):
        print(f"   reach by {label} (deg): " + _bin_line(w[key], "deg"))
    print(
        "   planar postures: "
        + "; ".join(f"{pl['subset']}: n={pl['n']} {pl['percent']:.1f}%" for pl in w["planar"])
    )
    for j, row in enumerate(w["by_joint"]):
        print(f"   reach (1 mm) by q{j + 1}: " + " ".join(f"{c['percent']:.0f}" for c in row))


def _print_table4(subsample: int | None) -> None:
    for n in (2, 4):
        variants: list[dict[str, Any]] = [{}] if n == 2 else [{}, {"vp_m": "eq5-7"}]
        for opts in variants:
            w = workspace_reach(n, subsample=subsample, **opts)
            reached = ", ".join(
                f"<= {r['threshold_mm']:g} mm: {r['percent']:.2f}% ({r['reached']}/{w['evaluated']})"
                + (f" [paper {r['paper_percent']}%]" if r["paper_percent"] else "")
                for r in w["reach"]
            )
            print(
                f"== Table 4: {n}-link {opts or ''} {reached}; solve {w['seconds']:.2f} s; "
                f"error median {w['error_mm']['median']:.3g} mm, max {w['error_mm']['max']:.3g} mm"
            )
            if n == 4:
                _print_four_link_breakdown(w)
    print("   bins: n targets, % reached at 1 mm / 3 mm; by_joint columns: q = -3.0, -2.7, ..., 3.0 rad")


def _print_reading_checks(subsample: int | None) -> None:
    print("== Alternative readings of the printed equations (chosen vs alternative, per row)")

    def fmt(x: float) -> str:
        return f"{x:.3g}"

    for c in reading_checks(reach_subsample=subsample):
        print(f"-- {c['reading']}: {c['chosen']}  vs  {c['alternative']}  [{c['unit']}], rows {c['rows']}")
        print("   chosen:      " + " ".join(fmt(x) for x in c["chosen_value"]))
        print("   alternative: " + " ".join(fmt(x) for x in c["alternative_value"]))
        if "paper_value" in c:
            print("   paper:       " + " ".join(fmt(x) for x in c["paper_value"]))


def main(subsample: int | None = None) -> None:
    """Print the Table 2, Table 3 and Table 4 comparisons (full workspaces unless ``subsample``)."""
    _print_table2()
    print()
    _print_table3()
    print()
    _print_table4(subsample)
    print()
    _print_reading_checks(subsample)


if __name__ == "__main__":
    main()
