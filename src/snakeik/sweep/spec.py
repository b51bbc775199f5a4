"""Sweep spec files (TOML or JSON): parsing and validation with one-line errors naming the key.

A spec has five parts (``docs/sweeps.md`` documents every key; ``docs/examples/sweep.toml``
is a complete example)::

    name = "lead-module"          # optional
    seed = 1                      # seeds the target subsample and the design sample
    scenes = ["paper_fig9"]       # built-in scene names or scene files (relative to the spec)

    [design]                      # each parameter: a number, a list, or {start, stop, num|step}
    connecting_mm = [9.0, 11.0, 13.0]
    proper_mm = {start = 40.0, stop = 60.0, num = 5}
    lead_links = [2, 4]

    [targets]                     # the task region
    type = "box"
    lo = [-20.0, -60.0, -60.0]
    hi = [100.0, 60.0, 60.0]
    shape = [9, 9, 9]

    [metrics]
    clearance_mm = 2.0
    dexterity_rad = 0.5
    torque = true

    [execution]
    task_seconds = 1.0

Every error is a :class:`SpecError` (a ``ValueError``) whose one-line message starts with the
file name and the key, e.g. ``sweep.toml: design.proper_mm[2]: must be > 0 mm, got -1.0``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from snakeik.model.bounds import MAX_LINKS, MAX_THETA1_SAMPLES
from snakeik.model.tolerances import EXACT_TOL_MM
from snakeik.safety.obstacles import Obstacles, Spheres
from snakeik.sweep.designs import PARAMETERS, Design, enumerate_designs, exact_unsupported_reason
from snakeik.sweep.metrics import STANDARD_GRAVITY_MM_S2, torque_model_missing
from snakeik.sweep.targets import MAX_TARGETS, TARGET_KINDS, TargetGrid

__all__ = [
    "MAX_DESIGNS",
    "MAX_VALUES",
    "ExecutionSpec",
    "MetricsSpec",
    "SceneRef",
    "SpecError",
    "SweepSpec",
    "load_spec",
    "parse_spec",
]

#: Most designs (parameter combinations times scenes) of one sweep.
MAX_DESIGNS = 1_000_000
#: Most values of one design parameter.
MAX_VALUES = 10_000
#: Most insertion-stage positions evaluated per design.
MAX_INSERTION_STEPS = 64

_TOP_KEYS = ("name", "description", "seed", "scenes", "design", "targets", "metrics", "execution")
_DESIGN_KEYS = (*PARAMETERS, "sample", "on_unsupported")
_TARGET_KEYS = {
    "box": ("lo", "hi", "shape"),
    "sphere": ("center", "radius", "shape"),
    "workspace": ("robot", "values", "joint_range"),
    "points": ("points",),
}
_METRIC_KEYS = (
    "tol_mm",
    "clearance_mm",
    "clearance_samples",
    "dexterity_rad",
    "manipulability",
    "torque",
    "gravity_mm_s2",
    "insertion_steps",
    "mass",
)
_EXECUTION_KEYS = ("task_seconds", "designs_per_task", "flush_seconds", "retries")
_UNSUPPORTED = ("error", "report")


class SpecError(ValueError):
    """A sweep spec is malformed; the message is one line naming the file and the key."""


@dataclass(frozen=True)
class _Where:
    """Names the file in messages."""

    source: str

    def fail(self, key: str, msg: str) -> NoReturn:
        text = " ".join(f"{self.source}: {key}: {msg}".split())
        raise SpecError(text)


# ----------------------------------------------------------------------------- scalar readers
def _is_number(v: object) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))


def _float(w: _Where, key: str, v: object, *, lo: float | None = None, lo_open: bool = False) -> float:
    if not _is_number(v):
        w.fail(key, f"must be a number, got {v!r}")
    try:
        x = float(v)  # type: ignore[arg-type]
    except OverflowError:
        w.fail(key, "must be finite, got an integer too large for a float")
    if not math.isfinite(x):
        w.fail(key, f"must be finite, got {v!r}")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        w.fail(key, f"must be {'>' if lo_open else '>='} {lo:g}, got {v!r}")
    return x


def _int(w: _Where, key: str, v: object, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        w.fail(key, f"must be an integer, got {v!r}")
    if not lo <= int(v) <= hi:
        w.fail(key, f"must be an integer in [{lo}, {hi}], got {v!r}")
    return int(v)


def _bool(w: _Where, key: str, v: object) -> bool:
    if not isinstance(v, bool):
        w.fail(key, f"must be true or false, got {v!r}")
    return v


def _str(w: _Where, key: str, v: object) -> str:
    if not isinstance(v, str):
        w.fail(key, f"must be a string, got {v!r}")
    return v


def _vec3(w: _Where, key: str, v: object) -> tuple[float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        w.fail(key, f"must be 3 numbers [x, y, z], got {v!r}")
    a, b, c = (_float(w, f"{key}[{i}]", x) for i, x in enumerate(v))
    return a, b, c


def _table(w: _Where, key: str, v: object, allowed: Sequence[str]) -> dict[str, Any]:
    if not isinstance(v, Mapping):
        w.fail(key or "top level", f"must be a table, got {v!r}")
    unknown = sorted(str(k) for k in v if k not in allowed)
    if unknown:
        w.fail(f"{key}.{unknown[0]}" if key else unknown[0], f"unknown key; allowed: {', '.join(allowed)}")
    return dict(v)


# ----------------------------------------------------------------------------- design values
def _check_param(w: _Where, key: str, name: str, x: float) -> float | int:
    """One value of design parameter ``name`` (already a finite float), checked against its range."""
    if name == "lead_links":
        if x != int(x) or not 1 <= x <= MAX_LINKS:
            w.fail(key, f"must be an integer number of links in [1, {MAX_LINKS}], got {x!r}")
        return int(x)
    if name == "proper_mm" and x <= 0:
        w.fail(key, f"must be > 0 mm, got {x!r}")
    if name in ("connecting_mm", "link_radius_mm", "insertion_travel_mm") and x < 0:
        w.fail(key, f"must be >= 0 mm, got {x!r}")
    if name == "joint_limit_rad":
        if not 0 < x <= math.pi + 1e-9:
            w.fail(key, f"must be in (0, pi] rad (joints move in [-x, x]), got {x!r}")
        return min(x, math.pi)
    return x


def _range_values(w: _Where, key: str, v: Mapping[str, Any]) -> list[float]:
    t = _table(w, key, v, ("start", "stop", "num", "step"))
    if "start" not in t or "stop" not in t:
        w.fail(key, "a range needs start and stop (and num or step)")
    start, stop = _float(w, f"{key}.start", t["start"]), _float(w, f"{key}.stop", t["stop"])
    if stop < start:
        w.fail(f"{key}.stop", f"must be >= start ({start:g}), got {stop:g}")
    if ("num" in t) == ("step" in t):
        w.fail(key, "a range needs exactly one of num and step")
    if "num" in t:
        num = _int(w, f"{key}.num", t["num"], 1, MAX_VALUES)
        return [start] if num == 1 else [float(x) for x in np.linspace(start, stop, num)]
    step = _float(w, f"{key}.step", t["step"], lo=0.0, lo_open=True)
    count = math.floor((stop - start) / step * (1 + 1e-12) + 1e-9) + 1
    if count > MAX_VALUES:
        w.fail(key, f"gives {count} values, more than {MAX_VALUES} (sweep.spec.MAX_VALUES)")
    return [float(start + i * step) for i in range(count)]


def _param_values(w: _Where, name: str, v: object) -> tuple[float | int, ...]:
    key = f"design.{name}"
    if isinstance(v, Mapping):
        raw: list[object] = list(_range_values(w, key, v))
        keys = [f"{key}" for _ in raw]
    elif isinstance(v, (list, tuple)):
        if not v:
            w.fail(key, "must not be an empty list")
        if len(v) > MAX_VALUES:
            w.fail(key, f"has {len(v)} values, more than {MAX_VALUES} (sweep.spec.MAX_VALUES)")
        raw = list(v)
        keys = [f"{key}[{i}]" for i in range(len(v))]
    else:
        raw, keys = [v], [key]
    out = []
    for k, x in zip(keys, raw, strict=True):
        out.append(_check_param(w, k, name, _float(w, k, x)))
    return tuple(dict.fromkeys(out))  # repeated values once, order kept


# ----------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class SceneRef:
    """A scene a sweep evaluates in: its name and organs (spheres and meshes, mm, world frame)."""

    name: str
    obstacles: Spheres | Obstacles


@dataclass(frozen=True)
class MetricsSpec:
    """What is computed per design ([metrics] of a spec).

    Attributes
    ----------
    tol_mm : float
        Reach tolerance of the exact solver, mm (default 1e-6).
    clearance_mm : float or None
        Required clearance c from the scene's organs, mm; None: no clearance metric.
    clearance_samples : int
        Joint-1 samples of the self-motion searched for clearance.
    dexterity_rad : float or None
        Required feasible joint-1 length X, rad; None: no dexterity fraction.
    manipulability : bool
        Mean Yoshikawa manipulability over the reached targets.
    torque : bool
        Max static gravity torque per joint (needs :mod:`snakeik.dynamics`).
    gravity_mm_s2 : tuple of 3 float
        Gravity in the world frame, mm/s^2.
    insertion_steps : int
        Stage positions evaluated over each design's insertion travel.
    mass : tuple of (str, float)
        ``MassModel`` fields for the torque (``[metrics.mass]``); the tube radius is the design's.
    """

    tol_mm: float = EXACT_TOL_MM
    clearance_mm: float | None = None
    clearance_samples: int = 16
    dexterity_rad: float | None = None
    manipulability: bool = True
    torque: bool = False
    gravity_mm_s2: tuple[float, float, float] = STANDARD_GRAVITY_MM_S2
    insertion_steps: int = 1
    mass: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class ExecutionSpec:
    """How the sweep is run ([execution] of a spec).

    Attributes
    ----------
    task_seconds : float
        Aimed duration of one Dask task, s (designs per task are sized from a timed first design).
    designs_per_task : int or None
        Fixed designs per task instead (overrides ``task_seconds``).
    flush_seconds : float
        Longest time finished rows wait in memory before they are written, s.
    retries : int
        Dask retries of a task that raised.
    """

    task_seconds: float = 1.0
    designs_per_task: int | None = None
    flush_seconds: float = 5.0
    retries: int = 2


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A parsed, validated sweep spec (see the module docstring for the file format).

    Attributes
    ----------
    name : str
    description : str
    seed : int
    values : dict of str to tuple
        Values of each design parameter (:data:`~snakeik.sweep.designs.PARAMETERS`).
    sample : int or None
        Seeded random subset of the parameter combinations.
    on_unsupported : {"error", "report"}
        Designs the exact solver cannot solve: a validation error, or rows with status
        ``"unsupported"`` and the solver's reason.
    targets : TargetGrid
    scenes : tuple of SceneRef
    metrics : MetricsSpec
    execution : ExecutionSpec
    source : str
        The file name, for messages.
    """

    name: str
    description: str
    seed: int
    values: Mapping[str, tuple[float | int, ...]]
    sample: int | None
    on_unsupported: str
    targets: TargetGrid
    scenes: tuple[SceneRef, ...]
    metrics: MetricsSpec
    execution: ExecutionSpec
    source: str = "spec"
    _designs: list[list[Design]] = field(default_factory=list, init=False, repr=False)

    def designs(self) -> list[Design]:
        """Every design of the sweep (parameter combinations times scenes), computed once."""
        if not self._designs:
            names = [s.name for s in self.scenes] or [""]
            self._designs.append(enumerate_designs(self.values, names, sample=self.sample, seed=self.seed))
        return list(self._designs[0])

    def unsupported(self) -> dict[str, str]:
        """``{design key: the exact solver's reason}`` for the designs it cannot solve."""
        reasons: dict[tuple[float | int, ...], str | None] = {}
        out = {}
        for d in self.designs():
            p = d.parameters()
            if p not in reasons:
                reasons[p] = exact_unsupported_reason(d)
            r = reasons[p]
            if r is not None:
                out[d.key] = r
        return out

    def validate_runnable(self) -> None:
        """Checks that need the library at run time: the torque model, the solver's support.

        Raises
        ------
        SpecError
            ``metrics.torque`` without :mod:`snakeik.dynamics`; with ``on_unsupported =
            "error"``, designs the exact solver cannot solve (how many, and the first reason).
        """
        w = _Where(self.source)
        if self.metrics.torque:
            missing = torque_model_missing()
            if missing is not None:
                w.fail("metrics.torque", missing)
        if self.on_unsupported == "error":
            bad = self.unsupported()
            if bad:
                first = next(d for d in self.designs() if d.key in bad)
                w.fail(
                    "design",
                    f"{len(bad)} of {len(self.designs())} designs cannot be solved by the exact solver "
                    f"(first: lead_links={first.lead_links}, {first.connecting_mm:g}/{first.proper_mm:g} mm: "
                    f'{bad[first.key]}); set design.on_unsupported = "report" to record them as status '
                    "'unsupported'",
                )


def _parse_design(w: _Where, data: object) -> tuple[dict[str, tuple[float | int, ...]], int | None, str]:
    t = _table(w, "design", data, _DESIGN_KEYS)
    values = {name: _param_values(w, name, t[name]) for name in PARAMETERS if name in t}
    sample = None if "sample" not in t else _int(w, "design.sample", t["sample"], 1, MAX_DESIGNS)
    on_unsup = _str(w, "design.on_unsupported", t.get("on_unsupported", "error"))
    if on_unsup not in _UNSUPPORTED:
        w.fail("design.on_unsupported", f"must be one of {list(_UNSUPPORTED)}, got {on_unsup!r}")
    return values, sample, on_unsup


def _parse_targets(w: _Where, data: object, seed: int) -> TargetGrid:
    if not isinstance(data, Mapping):
        w.fail("targets", f"must be a table, got {data!r}")
    kind = _str(w, "targets.type", data.get("type", "box"))
    if kind not in TARGET_KINDS:
        w.fail("targets.type", f"must be one of {list(TARGET_KINDS)}, got {kind!r}")
    t = _table(w, "targets", data, ("type", "subsample", *_TARGET_KEYS[kind]))
    missing = [k for k in _TARGET_KEYS[kind] if k not in t]
    if missing:
        w.fail(f"targets.{missing[0]}", f"is required for type {kind!r}")
    sub = None if "subsample" not in t else _int(w, "targets.subsample", t["subsample"], 1, MAX_TARGETS)
    kw: dict[str, Any] = {"kind": kind, "subsample": sub, "seed": seed}
    if kind in ("box", "sphere"):
        shape = t["shape"]
        if not isinstance(shape, (list, tuple)) or len(shape) != 3:
            w.fail("targets.shape", f"must be 3 integers [nx, ny, nz], got {shape!r}")
        kw["shape"] = tuple(_int(w, f"targets.shape[{i}]", v, 1, MAX_TARGETS) for i, v in enumerate(shape))
        if math.prod(kw["shape"]) > MAX_TARGETS:
            w.fail("targets.shape", f"gives more than {MAX_TARGETS} points (sweep.targets.MAX_TARGETS)")
    if kind == "box":
        kw["lo"], kw["hi"] = _vec3(w, "targets.lo", t["lo"]), _vec3(w, "targets.hi", t["hi"])
        for i in range(3):
            if kw["lo"][i] > kw["hi"][i]:
                w.fail(
                    f"targets.hi[{i}]", f"must be >= targets.lo[{i}] ({kw['lo'][i]:g}), got {kw['hi'][i]:g}"
                )
    elif kind == "sphere":
        kw["center"] = _vec3(w, "targets.center", t["center"])
        kw["radius"] = _float(w, "targets.radius", t["radius"], lo=0.0, lo_open=True)
    elif kind == "workspace":
        kw.update(_parse_workspace(w, t))
    else:
        pts = t["points"]
        if not isinstance(pts, (list, tuple)) or not pts:
            w.fail("targets.points", f"must be a non-empty list of [x, y, z] (mm), got {pts!r}")
        if len(pts) > MAX_TARGETS:
            w.fail("targets.points", f"has more than {MAX_TARGETS} points")
        kw["points"] = tuple(_vec3(w, f"targets.points[{i}]", p) for i, p in enumerate(pts))
    grid = TargetGrid(**kw)
    try:
        n = len(grid.targets())
    except ValueError as exc:
        w.fail("targets", str(exc))
    if n == 0:
        w.fail("targets", "the task region holds no target (a sphere smaller than the grid spacing?)")
    return grid


def _parse_workspace(w: _Where, t: Mapping[str, Any]) -> dict[str, Any]:
    from snakeik.model.presets import preset

    robot = _str(w, "targets.robot", t["robot"])
    try:
        n = preset(robot).n
    except ValueError as exc:
        w.fail("targets.robot", str(exc))
    values = _int(w, "targets.values", t["values"], 1, MAX_TARGETS)
    if values**n > MAX_TARGETS:
        w.fail("targets.values", f"{values}**{n} joints gives more than {MAX_TARGETS} targets; use fewer")
    jr = t["joint_range"]
    if not isinstance(jr, (list, tuple)) or len(jr) != 2:
        w.fail("targets.joint_range", f"must be [lo, hi] in rad, got {jr!r}")
    lo, hi = (_float(w, f"targets.joint_range[{i}]", v) for i, v in enumerate(jr))
    if lo > hi:
        w.fail("targets.joint_range", f"must have lo <= hi, got {[lo, hi]}")
    return {"robot": robot, "values": values, "joint_range": (lo, hi)}


def _parse_scenes(w: _Where, data: object, base_dir: str) -> tuple[SceneRef, ...]:
    from snakeik.safety.scene import builtin_scenes, load_scene

    if not isinstance(data, (list, tuple)):
        w.fail("scenes", f"must be a list of scene names or files, got {data!r}")
    out: list[SceneRef] = []
    for i, item in enumerate(data):
        key = f"scenes[{i}]"
        name = _str(w, key, item)
        path = Path(name)
        if not path.is_absolute() and base_dir and name not in builtin_scenes():
            path = Path(base_dir) / path
        try:
            scene = load_scene(path if path.is_file() else name)
        except (ValueError, FileNotFoundError) as exc:
            w.fail(key, str(exc))
        label = scene.name or path.stem
        if any(s.name == label for s in out):
            w.fail(key, f"scene {label!r} is listed twice")
        out.append(SceneRef(label, scene.obstacles))
    return tuple(out)


def _parse_metrics(w: _Where, data: object) -> MetricsSpec:
    t = _table(w, "metrics", data, _METRIC_KEYS)
    kw: dict[str, Any] = {}
    if "tol_mm" in t:
        kw["tol_mm"] = _float(w, "metrics.tol_mm", t["tol_mm"], lo=0.0, lo_open=True)
    if "clearance_mm" in t:
        kw["clearance_mm"] = _float(w, "metrics.clearance_mm", t["clearance_mm"], lo=0.0)
    if "clearance_samples" in t:
        kw["clearance_samples"] = _int(
            w, "metrics.clearance_samples", t["clearance_samples"], 1, MAX_THETA1_SAMPLES
        )
    if "dexterity_rad" in t:
        x = _float(w, "metrics.dexterity_rad", t["dexterity_rad"], lo=0.0, lo_open=True)
        if x > 2 * math.pi:
            w.fail("metrics.dexterity_rad", f"must be <= 2 pi rad (a full turn), got {x!r}")
        kw["dexterity_rad"] = x
    for key in ("manipulability", "torque"):
        if key in t:
            kw[key] = _bool(w, f"metrics.{key}", t[key])
    if "gravity_mm_s2" in t:
        kw["gravity_mm_s2"] = _vec3(w, "metrics.gravity_mm_s2", t["gravity_mm_s2"])
    if "insertion_steps" in t:
        kw["insertion_steps"] = _int(
            w, "metrics.insertion_steps", t["insertion_steps"], 1, MAX_INSERTION_STEPS
        )
    if "mass" in t:
        kw["mass"] = _parse_mass(w, t["mass"])
    return MetricsSpec(**kw)


def _parse_mass(w: _Where, data: object) -> tuple[tuple[str, float], ...]:
    from snakeik.model.mass import MassModel

    fields = [f for f in MassModel.__dataclass_fields__ if f != "tube_outer_radius_mm"]
    if isinstance(data, Mapping) and "tube_outer_radius_mm" in data:
        w.fail(
            "metrics.mass.tube_outer_radius_mm", "is the design's link_radius_mm; set design.link_radius_mm"
        )
    t = _table(w, "metrics.mass", data, fields)
    out = tuple((k, _float(w, f"metrics.mass.{k}", v, lo=0.0)) for k, v in sorted(t.items()))
    try:
        MassModel.from_dict(dict(out))
    except (TypeError, ValueError) as exc:
        w.fail("metrics.mass", str(exc))
    return out


def _parse_execution(w: _Where, data: object) -> ExecutionSpec:
    t = _table(w, "execution", data, _EXECUTION_KEYS)
    kw: dict[str, Any] = {}
    if "task_seconds" in t:
        s = _float(w, "execution.task_seconds", t["task_seconds"], lo=0.0, lo_open=True)
        if s > 3600:
            w.fail("execution.task_seconds", f"must be <= 3600 s, got {s!r}")
        kw["task_seconds"] = s
    if "designs_per_task" in t:
        kw["designs_per_task"] = _int(w, "execution.designs_per_task", t["designs_per_task"], 1, MAX_DESIGNS)
    if "flush_seconds" in t:
        kw["flush_seconds"] = _float(w, "execution.flush_seconds", t["flush_seconds"], lo=0.0)
    if "retries" in t:
        kw["retries"] = _int(w, "execution.retries", t["retries"], 0, 100)
    return ExecutionSpec(**kw)


def parse_spec(data: object, *, source: str = "spec", base_dir: str = "") -> SweepSpec:
    """Validate a parsed spec mapping and build a :class:`SweepSpec`.

    Parameters
    ----------
    data : mapping
        The parsed TOML/JSON file.
    source : str
        File name used at the start of every message.
    base_dir : str
        Directory against which scene files resolve.

    Returns
    -------
    SweepSpec

    Raises
    ------
    SpecError
        One line: ``<source>: <key>: <what is wrong>``.
    """
    w = _Where(source)
    t = _table(w, "", data, _TOP_KEYS)
    name = _str(w, "name", t.get("name", Path(source).stem))
    desc = _str(w, "description", t.get("description", ""))
    seed = _int(w, "seed", t.get("seed", 0), 0, 2**63 - 1)
    values, sample, on_unsup = _parse_design(w, t.get("design", {}))
    if "targets" not in t:
        w.fail("targets", "is required (the task region: type = box | sphere | workspace | points)")
    targets = _parse_targets(w, t["targets"], seed)
    scenes = _parse_scenes(w, t.get("scenes", []), base_dir)
    metrics = _parse_metrics(w, t.get("metrics", {}))
    if metrics.clearance_mm is not None and not scenes:
        w.fail(
            "metrics.clearance_mm", "needs at least one scene (scenes = [...]) whose organs to keep clear of"
        )
    if metrics.torque and 0.0 in values.get("link_radius_mm", ()):
        w.fail(
            "design.link_radius_mm", "must be > 0 mm with metrics.torque (the tube radius sets the link mass)"
        )
    combos = math.prod(len(values.get(n, (0,))) for n in PARAMETERS)
    total = min(combos, sample or combos) * max(len(scenes), 1)
    if total > MAX_DESIGNS:
        w.fail(
            "design", f"gives {total} designs, more than {MAX_DESIGNS} (sweep.spec.MAX_DESIGNS); use sample"
        )
    return SweepSpec(
        name=name,
        description=desc,
        seed=seed,
        values=values,
        sample=sample,
        on_unsupported=on_unsup,
        targets=targets,
        scenes=scenes,
        metrics=metrics,
        execution=_parse_execution(w, t.get("execution", {})),
        source=source,
    )


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file (``.toml`` or ``.json``).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    SweepSpec

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    SpecError
        One line naming the file and the key (a parse error gives its position).
    """
    from snakeik.model.files import read_mapping

    p = Path(path)
    data = read_mapping(p, "sweep spec", error=SpecError)
    return parse_spec(data, source=p.name, base_dir=str(p.resolve().parent))
