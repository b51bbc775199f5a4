"""The paper's printed tables (package data copied from the paper's CSVs)."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources

import numpy as np
from numpy.typing import NDArray

__all__ = ["PrintedReach", "load_table", "table2", "table3", "table4", "table4_reach", "table5"]


def load_table(name: str) -> list[dict[str, str]]:
    """Rows of ``data/<name>.csv`` as dictionaries of strings."""
    files = {
        "table2": "table2_virtual_points.csv",
        "table3": "table3_arbitrary_points.csv",
        "table4": "table4_workspace.csv",
        "table5": "table5_comparison.csv",
    }
    if name not in files:
        raise ValueError(f"unknown paper table {name!r}; known: {sorted(files)}")
    text = resources.files("snakeik.paper").joinpath("data").joinpath(files[name]).read_text()
    return list(csv.DictReader(text.splitlines()))


def _num(s: str) -> float:
    return float(s) if s.strip() else np.nan


def _columns(rows: list[dict[str, str]], keys: Sequence[str]) -> NDArray[np.float64]:
    return np.array([[_num(r[k]) for k in keys] for r in rows])


def table2() -> dict[str, NDArray[np.float64]]:
    """Table 2: targets and virtual points (NaN where the 2-link rows have none), mm."""
    rows = load_table("table2")
    out = {
        "id": np.array([int(r["id"]) for r in rows]),
        "module_links": np.array([int(r["module_links"]) for r in rows]),
    }
    for p in ("target", "vpc1", "vpm", "vpc2"):
        out[p] = _columns(rows, [f"{p}_{c}" for c in "xyz"])
    return out


def table3() -> dict[str, NDArray[np.float64]]:
    """Table 3: targets, actual tips, joint angles (NaN for absent theta3/4), errors."""
    rows = load_table("table3")
    return {
        "id": np.array([int(r["id"]) for r in rows]),
        "module_links": np.array([int(r["module_links"]) for r in rows]),
        "target": _columns(rows, ["target_x", "target_y", "target_z"]),
        "actual": _columns(rows, ["actual_x", "actual_y", "actual_z"]),
        "theta": _columns(rows, ["theta1", "theta2", "theta3", "theta4"]),
        "err": _columns(rows, ["err_x", "err_y", "err_z"]),
        "err_mm": np.array([_num(r["err_mm"]) for r in rows]),
    }


def table4() -> list[dict[str, str]]:
    """Table 4: reachability of the paper's method on the complete workspaces."""
    return load_table("table4")


@dataclass(frozen=True)
class PrintedReach:
    """One row of Table 4 as printed: targets reached and the percentage."""

    reached: int
    percent: float


def table4_reach() -> dict[tuple[int, float], PrintedReach]:
    """Table 4 by ``(module links, error threshold mm)``; the paper printed no 2-link row at 3 mm."""
    return {
        (2 if r["configuration"].startswith("two") else 4, float(r["error_threshold_mm"])): PrintedReach(
            int(r["points_reached"]), float(r["reachability_percent"])
        )
        for r in table4()
    }


def table5() -> list[dict[str, str]]:
    """Table 5: the six methods on the four-link workspace."""
    return load_table("table5")
