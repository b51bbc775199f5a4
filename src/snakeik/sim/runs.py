"""A recorded twin run: what the MuJoCo twin did while it settled one commanded posture.

:meth:`snakeik.sim.twin.Twin.settle` records one when asked (``record_every_s``): time, the
link angles (output side of the gears, backlash included), their rates and accelerations,
and the tip site of the MuJoCo model, every few milliseconds of simulated time.

:meth:`TwinRun.to_csv` writes the samples in the column format of a timed trajectory
(:meth:`snakeik.motion.timing.TimedTrajectory.to_csv`: ``t, q1..qn, qd1..qdn, qdd1..qddn,
x, y, z``), so ``snakeik view run.csv`` plays it like any trajectory, and a JSON sidecar next to
it (same stem, ``.json``) saying it is a twin run: the robot (name and full description), the
commanded angles, where the drive started, the backlash phase and the settle error.  Both are
written atomically.  Lengths mm, angles rad, time s.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.model.files import atomic_output, atomic_write

__all__ = ["TWIN_RUN_KIND", "TwinRun", "read_sidecar", "sidecar_path"]

Array = NDArray[np.float64]

#: The ``kind`` of a twin run's JSON sidecar.
TWIN_RUN_KIND = "snakeik.twin_run"
#: Format version of the sidecar.
TWIN_RUN_VERSION = 1


def _jsonable(value: object) -> object:
    """numpy scalars and arrays in ``meta`` as plain JSON values; anything else as its ``str``."""
    tolist = getattr(value, "tolist", None)
    return tolist() if callable(tolist) else str(value)


def sidecar_path(csv_path: str | Path) -> Path:
    """The JSON sidecar of a twin-run CSV: same folder and stem, suffix ``.json``."""
    return Path(csv_path).with_suffix(".json")


def read_sidecar(path: str | Path) -> dict[str, Any] | None:
    """The twin-run sidecar at ``path`` as a dict, or ``None`` when ``path`` is not one.

    Raises
    ------
    ValueError
        When ``path`` says it is a twin run but cannot be read as one.
    """
    p = Path(path)
    if not p.is_file():
        return None
    try:
        data = json.loads(p.read_text(encoding="utf-8-sig"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("kind") != TWIN_RUN_KIND:
        return None
    if not isinstance(data.get("csv"), str) or not isinstance(data.get("robot"), str):
        raise ValueError(f"{p.name}: a twin-run sidecar needs the strings 'csv' and 'robot'")
    return data


@dataclass(frozen=True, eq=False)
class TwinRun:
    """The simulated trajectory of one settle of the twin.

    Attributes
    ----------
    robot : str
        Robot name.
    t : ndarray, shape (T,)
        Simulated time, s, strictly increasing from 0.
    q : ndarray, shape (T, n)
        Link angles (gear output + backlash hinge), rad.
    qd, qdd : ndarray, shape (T, n)
        Their rates (rad/s) and accelerations (rad/s²).
    tip : ndarray, shape (T, 3)
        Tip site of the MuJoCo model, world frame, mm.
    q_cmd : ndarray, shape (n,)
        The commanded angles, rad.
    q_start : ndarray, shape (n,)
        Gear-output angles the drive started from, rad.
    backlash_phase : ndarray, shape (n,)
        Starting backlash phase, -1 .. 1.
    robot_model : dict
        ``Robot.to_dict()`` of the chain (the viewer rebuilds the robot from it).
    meta : dict
        Free-form extras for the sidecar (posture label, method, trial, ...).
    """

    robot: str
    t: Array
    q: Array
    qd: Array
    qdd: Array
    tip: Array
    q_cmd: Array
    q_start: Array
    backlash_phase: Array
    robot_model: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(f"t must have shape (T,) with T >= 1, got {t.shape}")
        T = t.size
        q = np.asarray(self.q, dtype=float)
        if q.ndim != 2 or q.shape[0] != T or q.shape[1] < 1:
            raise ValueError(f"q must have shape ({T}, n), got {q.shape}")
        n = q.shape[1]
        for name, shape in (("qd", (T, n)), ("qdd", (T, n)), ("tip", (T, 3))):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
        for name in ("q_cmd", "q_start", "backlash_phase"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
        if np.any(np.diff(t) <= 0):
            raise ValueError("t must be strictly increasing")

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(np.asarray(self.q).shape[1])

    @property
    def duration(self) -> float:
        """Last sample time minus first, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def settled_tip_mm(self) -> Array:
        """Tip at the last sample (the settled tip), mm."""
        return np.asarray(self.tip[-1], dtype=float).copy()

    @property
    def settled_q(self) -> Array:
        """Link angles at the last sample, rad."""
        return np.asarray(self.q[-1], dtype=float).copy()

    @property
    def commanded_tip_mm(self) -> Array:
        """``fk(q_cmd)`` of the chain in ``robot_model`` (NaN without one), mm."""
        if not self.robot_model:
            return np.full(3, math.nan)
        from snakeik.model.kinematics import fk
        from snakeik.model.robot import Robot

        return np.asarray(fk(Robot.from_dict(self.robot_model), self.q_cmd), dtype=float)

    @property
    def settle_error_mm(self) -> float:
        """``|settled tip - fk(q_cmd)|``: what the mechanism adds to the commanded posture, mm."""
        return float(np.linalg.norm(self.settled_tip_mm - self.commanded_tip_mm))

    def columns(self) -> list[str]:
        """CSV header, as a timed trajectory's: ``t, q1..qn, qd1..qdn, qdd1..qddn, x, y, z``."""
        n = self.n
        cols = ["t"] + [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]
        return cols + [f"qdd{i + 1}" for i in range(n)] + ["x", "y", "z"]

    def table(self) -> Array:
        """The samples as one array, shape (T, 3 n + 4)."""
        return np.hstack([np.asarray(self.t)[:, None], self.q, self.qd, self.qdd, self.tip])

    def sidecar(self, csv_name: str) -> dict[str, Any]:
        """The JSON sidecar's content for a CSV called ``csv_name``.

        ``tip_commanded_mm`` and ``settle_error_mm`` are ``None`` without a ``robot_model``.
        """
        cmd = self.commanded_tip_mm
        known = bool(np.all(np.isfinite(cmd)))
        return {
            "kind": TWIN_RUN_KIND,
            "version": TWIN_RUN_VERSION,
            "csv": csv_name,
            "robot": self.robot,
            "robot_model": self.robot_model,
            "q_cmd": [float(v) for v in self.q_cmd],
            "q_start": [float(v) for v in self.q_start],
            "backlash_phase": [float(v) for v in self.backlash_phase],
            "q_settled": [float(v) for v in self.settled_q],
            "tip_settled_mm": [float(v) for v in self.settled_tip_mm],
            "tip_commanded_mm": [float(v) for v in cmd] if known else None,
            "settle_error_mm": self.settle_error_mm if known else None,
            "samples": len(self.t),
            "duration_s": self.duration,
            "meta": self.meta,
        }

    def to_csv(self, path: str | Path) -> tuple[Path, Path]:
        """Write the samples (CSV, header :meth:`columns`) and the sidecar, each atomically.

        Parameters
        ----------
        path : str or Path
            The CSV file (its suffix should be ``.csv``); the sidecar is :func:`sidecar_path`.

        Returns
        -------
        csv_path, json_path : Path
        """
        p = Path(path)
        if p.suffix.lower() != ".csv":
            raise ValueError(f"path must end in .csv, got {p.name!r}")
        with atomic_output(p) as fh:
            w = csv.writer(fh)
            w.writerow(self.columns())
            for row in self.table():
                w.writerow([repr(float(v)) for v in row])
        side = sidecar_path(p)
        text = json.dumps(self.sidecar(p.name), indent=1, allow_nan=False, default=_jsonable)
        atomic_write(side, text + "\n")
        return p, side

    @classmethod
    def from_csv(cls, path: str | Path) -> TwinRun:
        """Read a run :meth:`to_csv` wrote (the CSV and its sidecar).

        Raises
        ------
        ValueError
            Naming the file, for a CSV or sidecar that is not a twin run.
        """
        p = Path(path)
        side = read_sidecar(sidecar_path(p))
        if side is None:
            raise ValueError(f"{p.name}: no twin-run sidecar {sidecar_path(p).name} next to it")
        with p.open(newline="", encoding="utf-8-sig") as fh:
            try:
                header = [h.strip() for h in next(csv.reader(fh))]
            except StopIteration:
                raise ValueError(f"{p.name}: empty CSV file") from None
            try:
                arr = np.loadtxt(fh, delimiter=",", ndmin=2)
            except ValueError as exc:
                raise ValueError(
                    f"{p.name}: a cell is not a number or a row has the wrong length: {exc}"
                ) from None
        n = (len(header) - 4) // 3
        expected = (
            ["t"]
            + [f"q{i + 1}" for i in range(n)]
            + [f"qd{i + 1}" for i in range(n)]
            + [f"qdd{i + 1}" for i in range(n)]
            + ["x", "y", "z"]
        )
        if n < 1 or header != expected:
            raise ValueError(
                f"{p.name}: expected the header {expected[:3]}..{expected[-3:]}, got {header[:8]}"
            )
        if arr.shape[0] < 1 or arr.shape[1] != len(header) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{p.name}: every row needs {len(header)} finite numbers")
        try:
            return cls(
                robot=str(side["robot"]),
                t=arr[:, 0],
                q=arr[:, 1 : 1 + n],
                qd=arr[:, 1 + n : 1 + 2 * n],
                qdd=arr[:, 1 + 2 * n : 1 + 3 * n],
                tip=arr[:, 1 + 3 * n :],
                q_cmd=np.asarray(side["q_cmd"], dtype=float),
                q_start=np.asarray(side["q_start"], dtype=float),
                backlash_phase=np.asarray(side["backlash_phase"], dtype=float),
                robot_model=dict(side.get("robot_model") or {}),
                meta=dict(side.get("meta") or {}),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{sidecar_path(p).name}: not a readable twin-run sidecar: {exc}") from None
