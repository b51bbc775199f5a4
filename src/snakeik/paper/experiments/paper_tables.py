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

import time

import numpy as np

from snakeik.ik.registry import solve
from snakeik.model.kinematics import fk, fk_frames
from snakeik.model.presets import preset
from snakeik.model.tolerances import LENGTH_EPS_MM
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.workspace import paper_workspace, subsample_indices

__all__ = [
    "PAPER_REACH_PERCENT",
    "TABLE2_NOTES",
    "TABLE3_NOTES",
    "TABLE_TOL_MM",
    "THETA_TOL_RAD",
    "main",
    "reading_checks",
    "table2_comparison",
    "table3_comparison",
    "workspace_reach",
]

#: Table 4: the paper's reach (%) by (links, threshold mm).
PAPER_REACH_PERCENT = {(2, 1.0): 99.21, (4, 1.0): 88.61, (4, 3.0): 99.49}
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


def _robot(n_links: int):
    if n_links == 2:
        return preset("paper-2link")
    if n_links == 4:
        return preset("paper-4link")
    raise ValueError(f"n_links must be 2 or 4 (the paper's modules), got {n_links!r}")


def _solve_rows(targets: np.ndarray, links: np.ndarray, **options):
    """Solve each table row with its own module; returns {row index: IKResult of one target}."""
    out = {}
    for n in (2, 4):
        idx = np.flatnonzero(links == n)
        if idx.size == 0:
            continue
        opts = options if n == 4 else {}
        res = solve(_robot(n), targets[idx], method="paper", **opts)
        for k, i in enumerate(idx):
            out[int(i)] = (res, k)
    return out


def table2_comparison(*, vp_m: str = "eq8-9") -> list[dict]:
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
            other = solve(_robot(4), target, method="paper")
            row["explained_by_target"] = list(target)
            row["explained_max_diff_mm"] = max(
                float(np.abs(other.extras[k] - t2[pk][i]).max()) for k, pk in _VP_KEYS
            )
        rows.append(row)
    return rows


def table3_comparison(*, vp_m: str = "eq8-9", correction: bool = True) -> list[dict]:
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
        alt = {}
        if n == 4:
            q0 = res.extras["q_uncorrected"][k]
            e0 = float(np.linalg.norm(fk(_robot(4), q0) - t3["target"][i]))
            g = float(np.arcsin(min(e0 / np.linalg.norm(t3["target"][i]), 1.0)))
            alt = {
                "err_uncorrected_mm": e0,
                "gamma_rad": g,
                "err_plus_gamma_mm": float(
                    np.linalg.norm(fk(_robot(4), q0 + [g, 0, 0, 0]) - t3["target"][i])
                ),
                "err_minus_gamma_mm": float(
                    np.linalg.norm(fk(_robot(4), q0 - [g, 0, 0, 0]) - t3["target"][i])
                ),
            }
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
                "fk_gap_mm": float(np.linalg.norm(fk(_robot(n), paper_theta) - paper_tip)),
                "reproduced": bool(np.abs(theta - paper_theta).max() <= THETA_TOL_RAD),
                "note": TABLE3_NOTES.get(
                    int(rid), "Eq. 1 with base angle 0 or pi, Eqs. 2-3" if n == 2 else ""
                ),
                **alt,
            }
        )
    return rows


def _bins(values: np.ndarray, err: np.ndarray, edges, thresholds, unit: str = "mm") -> list[dict]:
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (values >= lo) & (values < hi)
        row = {f"lo_{unit}": float(lo), f"hi_{unit}": float(hi), "n": int(m.sum())}
        for t in thresholds:
            row[f"percent_{t:g}mm"] = float(100.0 * np.mean(err[m] <= t)) if m.any() else float("nan")
        out.append(row)
    return out


def workspace_reach(
    n_links: int,
    thresholds=(1.0, 3.0),
    subsample: int | None = None,
    *,
    z_step_mm: float = 10.0,
    p_step_mm: float = 10.0,
    seed: int | None = None,
    **options,
) -> dict:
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
        one batched solve), ``options``; ``reach``: one dict per threshold with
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
    robot = _robot(n_links)
    q, targets = paper_workspace(robot)
    total = int(q.shape[0])
    if subsample is not None:
        from snakeik.paper.workspace import QUICK_SEED

        idx = subsample_indices(total, int(subsample), QUICK_SEED if seed is None else seed)
        q, targets = q[idx], targets[idx]
    thresholds = tuple(float(t) for t in thresholds)
    t0 = time.perf_counter()
    res = solve(robot, targets, method="paper", **(options if n_links == 4 else {}))
    seconds = time.perf_counter() - t0
    err = res.error_mm
    z = np.abs(targets[:, 2])
    p = np.linalg.norm(targets, axis=1)
    top = float(robot.reach) + max(z_step_mm, p_step_mm)
    z_edges = np.arange(0.0, top, z_step_mm)
    p_edges = np.arange(0.0, top, p_step_mm)
    elevation = np.degrees(np.arcsin(np.clip(targets[:, 2] / np.maximum(p, LENGTH_EPS_MM), -1.0, 1.0)))
    by_joint, by_miss, planar = [], [], []
    if n_links == 4:
        grid = np.unique(q[:, 0])
        for j in range(n_links):
            by_joint.append(
                [
                    {
                        "value_rad": float(v),
                        "percent": float(100.0 * np.mean(err[np.isclose(q[:, j], v)] <= thresholds[0])),
                    }
                    for v in grid
                ]
            )
        # Why links 3-4 miss: Eq. 12 puts VP_C2 at VP_M's height, but link 3 can only sweep the
        # plane normal to joint 3's axis z_2, which tilts with theta_2.  The angle by which the
        # direction VP_M -> VP_C2 leaves that plane is what the second module cannot follow.
        frames = fk_frames(robot, res.extras["q_uncorrected"])
        d = res.extras["vp_c2"] - res.extras["vp_m"]
        d = d / np.linalg.norm(d, axis=1)[:, None]
        miss = np.degrees(np.arcsin(np.clip(np.abs(np.einsum("ni,ni->n", d, frames[:, 2, :3, 2])), 0.0, 1.0)))
        for label, (i, j) in (
            ("q2=q4=0 (horizontal plane)", (1, 3)),
            ("q1=q3=0 (vertical x-z plane)", (0, 2)),
        ):
            m = np.isclose(q[:, i], 0.0) & np.isclose(q[:, j], 0.0)
            planar.append(
                {
                    "subset": label,
                    "n": int(m.sum()),
                    "percent": float(100.0 * np.mean(err[m] <= thresholds[0])) if m.any() else float("nan"),
                }
            )
        by_miss = _bins(miss, err, np.array([0.0, 2, 5, 10, 20, 30, 45, 90.001]), thresholds, unit="deg")
    return {
        "n_links": n_links,
        "total": total,
        "evaluated": int(err.size),
        "seconds": seconds,
        "options": dict(options) if n_links == 4 else {},
        "reach": [
            {
                "threshold_mm": t,
                "reached": int(np.count_nonzero(err <= t)),
                "percent": float(100.0 * np.mean(err <= t)),
                "paper_percent": PAPER_REACH_PERCENT.get((n_links, t)),
            }
            for t in thresholds
        ],
        "error_mm": {
            "median": float(np.median(err)),
            "p90": float(np.percentile(err, 90)),
            "max": float(err.max()),
        },
        "by_z": _bins(z, err, z_edges, thresholds),
        "by_p": _bins(p, err, p_edges, thresholds),
        "by_elevation": _bins(
            np.abs(elevation), err, np.append(np.arange(0.0, 90.0, 10.0), 90.001), thresholds, unit="deg"
        ),
        "by_joint": by_joint,
        "by_link3_miss": by_miss,
        "planar": planar,
    }


def reading_checks(*, reach_subsample: int | None = None) -> list[dict]:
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
    from snakeik.ik.virtual_points import solver as _paper

    r2, r4 = _robot(2), _robot(4)
    t2, t3 = paper_data.table2(), paper_data.table3()
    out = []

    rows2 = [1, 2, 3, 4, 5]
    tp = t3["target"][:5]
    vals = []
    for snap in (True, False):
        q, _ = _paper._solve_two_link(r2, tp, _snap=snap)
        vals.append(np.linalg.norm(fk(r2, q) - tp, axis=1).tolist())
    out.append(
        {
            "reading": "eq1",
            "chosen": "base angle exactly 0 or pi (sign of Eq. 1's argument)",
            "alternative": "acos(clip(Eq. 1's argument))",
            "rows": rows2,
            "unit": "mm",
            "paper_value": t3["err_mm"][:5].tolist(),
            "chosen_value": vals[0],
            "alternative_value": vals[1],
        }
    )

    def four(tp, **kw):
        base = {
            "lv": 64.12,
            "vp_m": "eq8-9",
            "base_angle": "eq4",
            "bisector_height": None,
            "correction": True,
        }
        base.update(kw)
        return _paper._solve_four_link(r4, tp, **base)

    rows4 = [6, 7, 8, 10, 11, 13, 14, 15]  # Table 2 rows our Eqs. 8-9 reproduce
    idx = [i - 1 for i in rows4]
    tp2 = t2["target"][idx]

    def vp_diff(extras):
        return np.max([np.abs(extras[k] - t2[p][idx]).max(axis=1) for k, p in _VP_KEYS], axis=0).tolist()

    out.append(
        {
            "reading": "eq9",
            "chosen": "Eq. 9 as printed (not re-normalised)",
            "alternative": "Eq. 9 re-normalised to a unit vector",
            "rows": rows4,
            "unit": "mm",
            "chosen_value": vp_diff(four(tp2)[1]),
            "alternative_value": vp_diff(four(tp2, _normalise_eq9=True)[1]),
        }
    )
    out.append(
        {
            "reading": "lv",
            "chosen": "L_V = L1 + L2 = 64.12 mm (Eq. 10's sigma = 0)",
            "alternative": f"L_V = 64 mm as the text says (Eq. 10's sigma = "
            f"{float(_paper.vp.connecting_sigma(np.array(64.0), 11.0, 53.12)):.3f} rad)",
            "rows": rows4,
            "unit": "mm",
            "chosen_value": vp_diff(four(tp2)[1]),
            "alternative_value": vp_diff(four(tp2, lv=64.0)[1]),
        }
    )

    rows13 = [
        (6, "eq8-9"),
        (7, "eq8-9"),
        (9, "eq8-9"),
        (12, "eq8-9"),
        (8, "eq5-7"),
        (10, "eq5-7"),
        (13, "eq5-7"),
    ]
    vals = {False: [], True: []}
    for rid, vm in rows13:
        tp1 = t3["target"][rid - 1 : rid]
        for proj in (False, True):
            q, _ = four(tp1, vp_m=vm, _projected=proj)
            vals[proj].append(float(np.abs(q[0] - t3["theta"][rid - 1]).max()))
    out.append(
        {
            "reading": "eq13",
            "chosen": "3-D angle signed about the joint axis",
            "alternative": "angle after projection onto the joint's plane",
            "rows": [r for r, _ in rows13],
            "unit": "rad",
            "chosen_value": vals[False],
            "alternative_value": vals[True],
        }
    )

    _, targets = paper_workspace(r4)
    if reach_subsample is not None:
        targets = targets[subsample_indices(len(targets), int(reach_subsample))]
    errs = {}
    for vm in ("eq8-9", "eq5-7"):
        for ba in ("eq4", "eq17"):
            errs[(vm, ba)] = solve(r4, targets, method="paper", vp_m=vm, base_angle=ba).error_mm
    best = np.minimum.reduce(list(errs.values()))
    default = errs[("eq8-9", "eq4")]
    out.append(
        {
            "reading": "variants",
            "chosen": "Eqs. 8-9 with Eq. 4 for every target",
            "alternative": "best per target of Eqs. 8-9 / 5-7 x Eq. 4 / 17",
            "rows": ["1 mm", "3 mm"],
            "unit": "%",
            "chosen_value": [float(100 * np.mean(default <= t)) for t in (1.0, 3.0)],
            "alternative_value": [float(100 * np.mean(best <= t)) for t in (1.0, 3.0)],
            "paper_value": [PAPER_REACH_PERCENT[(4, 1.0)], PAPER_REACH_PERCENT[(4, 3.0)]],
        }
    )
    return out


# --------------------------------------------------------------------------- printing
def _v(x, d=3) -> str:
    return "(" + ", ".join(f"{float(c):.{d}f}" for c in x) + ")"


def main(subsample: int | None = None) -> None:
    """Print the Table 2, Table 3 and Table 4 comparisons (full workspaces unless ``subsample``)."""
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
                f"        ours for target {_v(r['explained_by_target'])}: max diff {r['explained_max_diff_mm']:.4f} mm"
            )
    print()
    variants = [("eq8-9", True), ("eq5-7", True), ("eq8-9", False)]
    tables = {v: table3_comparison(vp_m=v[0], correction=v[1]) for v in variants}
    print("== Table 3: max |theta - paper| rad / our error mm (paper error) per variant")
    print("   variants: A = Eqs. 8-9 + Eq. 15, B = Eqs. 5-7 + Eq. 15, C = Eqs. 8-9 without Eq. 15")
    for i, base in enumerate(tables[variants[0]]):
        cells = []
        for name, v in zip("ABC", variants):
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
                f"        A: Eq. 15 candidates: e0={base['err_uncorrected_mm']:.3f}, gamma={base['gamma_rad']:.4f}, "
                f"+gamma e={base['err_plus_gamma_mm']:.3f}, -gamma e={base['err_minus_gamma_mm']:.3f}"
            )
    print("   (* = all angles within", THETA_TOL_RAD, "rad; tipd = |our tip - printed tip| mm)")
    print()
    for n in (2, 4):
        for opts in [{}] if n == 2 else [{}, {"vp_m": "eq5-7"}]:
            w = workspace_reach(n, subsample=subsample, **opts)
            reach = ", ".join(
                f"<= {r['threshold_mm']:g} mm: {r['percent']:.2f}% ({r['reached']}/{w['evaluated']})"
                + (f" [paper {r['paper_percent']}%]" if r["paper_percent"] else "")
                for r in w["reach"]
            )
            print(
                f"== Table 4: {n}-link {opts or ''} {reach}; solve {w['seconds']:.2f} s; "
                f"error median {w['error_mm']['median']:.3g} mm, max {w['error_mm']['max']:.3g} mm"
            )
            if n == 4:
                for key, label in (("by_z", "|z|"), ("by_p", "|p|")):
                    print(
                        f"   reach by {label} (mm): "
                        + "; ".join(
                            f"{b['lo_mm']:.0f}-{b['hi_mm']:.0f}: n={b['n']} {b['percent_1mm']:.1f}%/{b['percent_3mm']:.1f}%"
                            for b in w[key]
                            if b["n"]
                        )
                    )
                for key, label in (("by_elevation", "elevation"), ("by_link3_miss", "link-3 plane miss")):
                    print(
                        f"   reach by {label} (deg): "
                        + "; ".join(
                            f"{b['lo_deg']:.0f}-{b['hi_deg']:.0f}: n={b['n']} {b['percent_1mm']:.1f}%/{b['percent_3mm']:.1f}%"
                            for b in w[key]
                            if b["n"]
                        )
                    )
                print(
                    "   planar postures: "
                    + "; ".join(f"{pl['subset']}: n={pl['n']} {pl['percent']:.1f}%" for pl in w["planar"])
                )
                for j, row in enumerate(w["by_joint"]):
                    print(f"   reach (1 mm) by q{j + 1}: " + " ".join(f"{c['percent']:.0f}" for c in row))
    print("   bins: n targets, % reached at 1 mm / 3 mm; by_joint columns: q = -3.0, -2.7, ..., 3.0 rad")
    print()
    print("== Alternative readings of the printed equations (chosen vs alternative, per row)")
    for c in reading_checks(reach_subsample=subsample):
        fmt = lambda x: f"{x:.3g}"
        print(f"-- {c['reading']}: {c['chosen']}  vs  {c['alternative']}  [{c['unit']}], rows {c['rows']}")
        print("   chosen:      " + " ".join(fmt(x) for x in c["chosen_value"]))
        print("   alternative: " + " ".join(fmt(x) for x in c["alternative_value"]))
        if "paper_value" in c:
            print("   paper:       " + " ".join(fmt(x) for x in c["paper_value"]))


if __name__ == "__main__":
    main()
