"""One sweep task: the metrics of a few designs, as result rows.

:class:`Evaluation` is everything a worker needs besides the designs (the task region, the
scenes' organs, the metric settings) and its :attr:`~Evaluation.fingerprint`, which a
result file records so that a rerun never mixes rows computed under different settings.
:func:`evaluate_designs` is the Dask task: a pure function of its arguments, so a retried
task returns the same rows (the writer on the client keeps one row per key).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.safety.obstacles import Obstacles
from snakeik.sweep.designs import PARAMETERS, Design
from snakeik.sweep.metrics import (
    clearance_fraction,
    dexterity_fraction,
    manipulability,
    max_static_torque,
    solve_reach,
)
from snakeik.sweep.spec import MetricsSpec, SceneRef, SweepSpec
from snakeik.sweep.targets import TargetGrid, points_digest

__all__ = ["COLUMNS", "TIMING_COLUMNS", "Evaluation", "evaluate_designs", "unsupported_row"]

#: Result columns and their kinds (``str``, ``int``, ``float``, ``bool``, ``list<float>``), in order.
COLUMNS: Mapping[str, str] = {
    "key": "str",
    "scene": "str",
    **{name: ("int" if name == "lead_links" else "float") for name in PARAMETERS},
    "paper_design": "bool",
    "status": "str",
    "reason": "str",
    "n_targets": "int",
    "reach_fraction": "float",
    "clear_fraction": "float",
    "dexterity_fraction": "float",
    "manipulability_mean": "float",
    "max_torque_nm": "list<float>",
    "max_torque_nm_max": "float",
    "notes": "str",
    "solve_s": "float",
    "solve_us_per_target": "float",
    "eval_s": "float",
    "fingerprint": "str",
}
#: Columns that hold wall times (differ between runs; every other column is deterministic).
TIMING_COLUMNS = ("solve_s", "solve_us_per_target", "eval_s")

_NAN = float("nan")
Row = dict[str, Any]
#: Task regions a worker process keeps built (each task arrives with its own copy of the Evaluation).
_POINTS: dict[str, NDArray[np.float64]] = {}
_POINTS_KEPT = 4


def _scene_identity(scene: SceneRef) -> list[Any]:
    """What a scene contributes to an evaluation's fingerprint: its spheres and its meshes' contents."""
    obs = Obstacles.coerce(scene.obstacles)
    meshes = [
        [m.name, m.interior, hashlib.sha256(m.vertices.tobytes() + m.faces.tobytes()).hexdigest()[:16]]
        for m in obs.meshes
    ]
    return [scene.name, obs.spheres.centers.tolist(), obs.spheres.radii.tolist(), *meshes]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """What every design of a sweep is evaluated on.

    Attributes
    ----------
    targets : TargetGrid
        The task region (a worker rebuilds its points; :attr:`targets_sha` checks them).
    targets_sha : str
        :func:`~snakeik.sweep.targets.points_digest` of the targets.
    n_targets : int
    scenes : tuple of SceneRef
        Organs per scene name.
    metrics : MetricsSpec
    fingerprint : str
        SHA-256 (16 hex digits) of the targets, the organs and the metric settings.
    """

    targets: TargetGrid
    targets_sha: str
    n_targets: int
    scenes: tuple[SceneRef, ...]
    metrics: MetricsSpec
    fingerprint: str = field(init=False)

    def __post_init__(self) -> None:
        doc = {
            "targets": self.targets_sha,
            "scenes": [_scene_identity(s) for s in self.scenes],
            "metrics": {k: repr(v) for k, v in vars(self.metrics).items()},
        }
        digest = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
        object.__setattr__(self, "fingerprint", digest)

    @classmethod
    def from_spec(cls, spec: SweepSpec) -> Evaluation:
        """The evaluation settings of a validated spec."""
        pts = spec.targets.targets()
        return cls(spec.targets, points_digest(pts), len(pts), spec.scenes, spec.metrics)

    def target_points(self) -> NDArray[np.float64]:
        """The targets, shape (N, 3), mm; checked against :attr:`targets_sha`.

        Raises
        ------
        RuntimeError
            When this process computes other targets than the client did (a different numpy
            or snakeik on a worker): no row is computed on the wrong task region.
        """
        cached = _POINTS.get(self.targets_sha)
        if cached is not None:
            return cached
        pts = self.targets.targets()
        if points_digest(pts) != self.targets_sha:
            raise RuntimeError(
                "this process built a different target grid than the sweep's client (digest mismatch): "
                "install the same snakeik and numpy versions on every worker"
            )
        if len(_POINTS) >= _POINTS_KEPT:
            _POINTS.pop(next(iter(_POINTS)))
        _POINTS[self.targets_sha] = pts
        return pts

    def describe(self) -> dict[str, Any]:
        """The metric settings as JSON-able values (recorded next to the results)."""
        out: dict[str, Any] = {}
        for k, v in vars(self.metrics).items():
            out[k] = dict(v) if k == "mass" else (list(v) if isinstance(v, tuple) else v)
        out["scenes"] = [s.name for s in self.scenes]
        return out

    def obstacles(self, scene: str) -> SceneRef | None:
        """The scene called ``scene`` (None for ``""``)."""
        for s in self.scenes:
            if s.name == scene:
                return s
        if scene:
            raise ValueError(f"design refers to scene {scene!r}, which this evaluation does not hold")
        return None


def _base_row(design: Design, evaluation: Evaluation) -> Row:
    row: Row = {name: getattr(design, name) for name in PARAMETERS}
    row.update(
        key=design.key,
        scene=design.scene,
        paper_design=design.is_paper,
        status="ok",
        reason="",
        n_targets=evaluation.n_targets,
        reach_fraction=_NAN,
        clear_fraction=_NAN,
        dexterity_fraction=_NAN,
        manipulability_mean=_NAN,
        max_torque_nm=None,
        max_torque_nm_max=_NAN,
        notes="",
        solve_s=_NAN,
        solve_us_per_target=_NAN,
        eval_s=0.0,
        fingerprint=evaluation.fingerprint,
    )
    return {name: row[name] for name in COLUMNS}


def unsupported_row(design: Design, reason: str, evaluation: Evaluation) -> Row:
    """The row of a design the exact solver cannot solve: status ``"unsupported"``, its reason, no metrics."""
    row = _base_row(design, evaluation)
    row.update(status="unsupported", reason=reason)
    return row


def _shared_metrics(design: Design, evaluation: Evaluation, pts: NDArray[np.float64]) -> Row:
    """The scene-independent metrics of one design: reach, dexterity, manipulability, torque, timings."""
    m = evaluation.metrics
    t0 = time.perf_counter()
    stages = [design.robot(s) for s in design.stage_positions(m.insertion_steps)]
    reach = solve_reach(stages, pts, tol_mm=m.tol_mm)
    out: Row = {
        "reach_fraction": reach.fraction,
        "solve_s": reach.solve_s,
        "solve_us_per_target": 1e6 * reach.solve_s / max(len(pts) * len(stages), 1),
    }
    notes = []
    q_ok = reach.q[reach.reached]
    if m.dexterity_rad is not None:
        try:
            out["dexterity_fraction"] = dexterity_fraction(
                stages, pts, min_interval_rad=m.dexterity_rad, tol_mm=m.tol_mm, reach=reach
            )
        except ValueError:  # the exact feasible-interval code covers 2- and 4-link modules only
            notes.append(
                f"dexterity not computed: theta1 intervals cover 2 or 4 links, not {design.lead_links}"
            )
    if m.manipulability and q_ok.size:
        out["manipulability_mean"] = float(np.mean(manipulability(stages[0], q_ok)))
    out["notes"] = "; ".join(notes)
    out["eval_s"] = time.perf_counter() - t0
    out["_q"] = (stages[0], q_ok)  # for the torque of each link radius; not a column
    return out


def _torque(design: Design, evaluation: Evaluation, shared: Row) -> Row:
    """Max static gravity torque per joint over the reached targets' solutions."""
    robot, q_ok = shared["_q"]
    if not q_ok.size:  # no reached target: no configuration to hold
        return {}
    t0 = time.perf_counter()
    m = evaluation.metrics
    tau = max_static_torque(robot, q_ok, mass=design.mass_model(dict(m.mass)), gravity_mm_s2=m.gravity_mm_s2)
    return {
        "max_torque_nm": [float(v) for v in tau],
        "max_torque_nm_max": float(tau.max()),
        "eval_s": shared["eval_s"] + time.perf_counter() - t0,
    }


def evaluate_designs(evaluation: Evaluation, designs: Sequence[Design]) -> list[Row]:
    """The result rows of ``designs`` (the Dask task; deterministic except the timing columns).

    Designs that differ only in their scene or link radius share reach, dexterity and
    manipulability (computed once); the torque depends on the radius (the tubes' mass).

    Parameters
    ----------
    evaluation : Evaluation
    designs : sequence of Design
        Designs the exact solver supports.

    Returns
    -------
    list of dict
        One row per design, keys :data:`COLUMNS`.
    """
    pts = evaluation.target_points()
    m = evaluation.metrics
    shared: dict[tuple[float | int, ...], Row] = {}
    rows = []
    for d in designs:
        row = _base_row(d, evaluation)
        p = d.parameters()
        if p not in shared:
            shared[p] = _shared_metrics(d, evaluation, pts)
        row.update({k: v for k, v in shared[p].items() if k in row})
        if m.torque:
            row.update(_torque(d, evaluation, shared[p]))
        scene = evaluation.obstacles(d.scene)
        if m.clearance_mm is not None and scene is not None:
            t0 = time.perf_counter()
            stages = [d.robot(s) for s in d.stage_positions(m.insertion_steps)]
            row["clear_fraction"] = clearance_fraction(
                stages,
                pts,
                scene.obstacles,
                clearance_mm=m.clearance_mm,
                link_radius=d.link_radius_mm,
                samples=m.clearance_samples,
                tol_mm=m.tol_mm,
            )
            row["eval_s"] = row["eval_s"] + time.perf_counter() - t0
        rows.append(row)
    return rows
