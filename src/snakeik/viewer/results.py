"""What ``snakeik view ARG`` opens: a robot, a scene, or a saved result to play back.

``ARG`` is read as, in order: a robot preset name; a built-in scene name; a file.
A ``.json`` file is a ``snakeik path --json`` result (keys ``targets``, ``q``,
``option``), a ``snakeik follow --json`` plan (key ``states``), a robot file (key
``a``) or a scene file; a ``.toml`` file a scene or a robot; a ``.csv`` file a timed
trajectory with a header ``t, q1..qn`` (any further columns, such as
``qd1..qdn, qdd1..qddn, x, y, z``, are read and ignored except ``x, y, z``, drawn as the
tip's trace, and ``qd1..qdn``, the velocities the file states, used by the jump check).

Every motion is checked before it is played (:func:`check_playback`): a joint value outside
the robot's limits, a stage position outside its ``insertion_limits``, and -- for a timed
trajectory -- a *jump* are refused in one line naming the sample and the joint.  A jump is a
step between consecutive samples larger than :data:`JUMP_FACTOR` times ``v dt``, where ``dt``
is the time between them and ``v`` the larger of the actuator's rated joint speed
(:func:`snakeik.motion.timing.default_limits`, 0.838 rad/s; the insertion stage's 10 mm/s) and
the fastest velocity the file itself states for that joint (its ``qd`` column,
``insertion_d`` for the stage): a CSV cannot ask for a 100 rad step in one millisecond.

A twin run (``snakeik experiment fig10 --save-runs``: :meth:`snakeik.sim.runs.TwinRun.to_csv`)
is such a CSV with a JSON sidecar of the same stem; the sidecar names the robot, so
``snakeik view run_row_13.csv`` (or ``run_row_13.json``) plays it on that robot unless
``--robot`` says otherwise.  Lengths mm, angles rad, time s.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.presets import preset, presets
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LINK_RADIUS_MM
from snakeik.model.validate import as_joints
from snakeik.safety.obstacles import Obstacles, Spheres
from snakeik.sim.runs import read_sidecar, sidecar_path

__all__ = [
    "JUMP_FACTOR",
    "PLAYBACK_KINDS",
    "Playback",
    "ViewerInput",
    "check_playback",
    "load_input",
    "playback_from_plan",
]

#: Kinds of playback: via-point path, follow-the-lead plan, timed trajectory (CSV).
PLAYBACK_KINDS = ("path", "follow", "trajectory")
#: Most rows of a trajectory CSV the viewer reads.
MAX_TRAJECTORY_ROWS = 1_000_000
#: Most points of a trajectory's tip trace drawn (the trace is subsampled to this).
MAX_TRACE_POINTS = 2_000
#: A step between consecutive samples of a timed trajectory larger than this many times ``v dt`` is a
#: jump (``v``: the larger of the rated joint speed and the file's own fastest ``qd`` for the joint).  The
#: factor covers the speed between two samples exceeding both sampled velocities: the MuJoCo twin's PD step
#: response runs faster than the rated speed between 5 ms samples (48 twin runs of `snakeik experiment fig10`,
#: seeds 0-11, first trial of each posture: up to 2.36 x that bound; tests/test_twin_runs.py plays such runs);
#: a jump the check is for (a wrapped or corrupted angle) is orders of magnitude above.
JUMP_FACTOR = 4.0


@dataclass(frozen=True, eq=False)
class Playback:
    """A motion to play: joint angles (and stage positions) against time.

    Attributes
    ----------
    kind : str
        One of :data:`PLAYBACK_KINDS`.
    t : ndarray, shape (T,)
        Time of each state, s, increasing (via-point paths and follow plans: one
        second per via-point / state).
    q : ndarray, shape (T, n)
        Joint angles, rad.
    insertion : ndarray, shape (T,)
        Stage position along base X, mm (zeros where the motion has none).
    label : str
        What it is, for the page.
    targets : ndarray, shape (k, 3)
        Points marked with it (via-points, the lead's targets), mm.
    uses_insertion : bool
        ``insertion`` moves the stage (follow plans, trajectories with an ``insertion`` column).
    qd : ndarray, shape (T, n), optional
        Joint velocities the source states, rad/s (a trajectory CSV's ``qd`` columns), for the jump check.
    insertion_d : ndarray, shape (T,), optional
        Stage velocities the source states, mm/s (``insertion_d``).
    """

    kind: str
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    insertion: NDArray[np.float64]
    label: str
    targets: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 3)))
    uses_insertion: bool = False
    qd: NDArray[np.float64] | None = None
    insertion_d: NDArray[np.float64] | None = None

    @property
    def duration(self) -> float:
        """Last time minus first, s."""
        return float(self.t[-1] - self.t[0])

    def at(self, time_s: float) -> tuple[NDArray[np.float64], float]:
        """Joint angles and insertion at ``time_s`` (clamped to the motion), linear between states.

        Via-point transitions are joint-space straight lines (:mod:`snakeik.motion.path`
        checks exactly these), so the linear interpolation is what the path result checked.

        Returns
        -------
        q : ndarray, shape (n,)
            rad.
        insertion : float
            mm.
        """
        t = self.t
        s = min(max(float(time_s), float(t[0])), float(t[-1]))
        k = int(np.searchsorted(t, s, side="right")) - 1
        k = min(max(k, 0), len(t) - 1)
        if k == len(t) - 1:
            return self.q[k].copy(), float(self.insertion[k])
        w = (s - t[k]) / (t[k + 1] - t[k])
        q = (1.0 - w) * self.q[k] + w * self.q[k + 1]
        return q, float((1.0 - w) * self.insertion[k] + w * self.insertion[k + 1])


def _playback(
    kind: str,
    t: ArrayLike,
    q: ArrayLike,
    n: int,
    label: str,
    insertion: ArrayLike | None = None,
    targets: ArrayLike | None = None,
) -> Playback:
    qa = as_joints(q, n, "q")
    if qa.ndim != 2 or len(qa) < 1:
        raise ValueError(f"{label}: expected joint angles of shape (T, {n}), got {qa.shape}")
    ta = np.asarray(t, dtype=float).reshape(-1)
    if ta.shape != (len(qa),) or not np.all(np.isfinite(ta)) or np.any(np.diff(ta) <= 0):
        raise ValueError(f"{label}: times must be finite and strictly increasing, one per state")
    ins = np.zeros(len(qa)) if insertion is None else np.asarray(insertion, dtype=float).reshape(-1)
    if ins.shape != (len(qa),) or not np.all(np.isfinite(ins)):
        raise ValueError(f"{label}: insertion must hold one finite value (mm) per state")
    pts = np.empty((0, 3)) if targets is None else np.asarray(targets, dtype=float).reshape(-1, 3)
    return Playback(kind, ta, qa, ins, label, pts[np.all(np.isfinite(pts), axis=1)], insertion is not None)


def check_playback(pb: Playback, robot: Robot) -> Playback:
    """``pb`` if ``robot`` can make it, else a one-line ``ValueError`` naming the sample and joint.

    Refused: joint angles outside ``robot.limits`` (values within
    :data:`~snakeik.ik.result.LIMIT_ROUNDING_RAD` of a bound are moved onto it), stage positions
    outside ``robot.insertion_limits`` (when the motion moves the stage), and for a timed
    trajectory (``kind == "trajectory"``) jumps: a step ``|q[k+1] - q[k]|`` larger than
    ``JUMP_FACTOR * v * (t[k+1] - t[k])`` (+ rounding), ``v`` the larger of the rated joint speed
    (:func:`~snakeik.motion.timing.default_limits`) and the largest ``|qd|`` the source states
    for the joint (see the module docstring).

    Parameters
    ----------
    pb : Playback
    robot : Robot
        The robot it is played on.

    Returns
    -------
    Playback
        ``pb``, or a copy with rounding-sized limit excursions moved onto the bounds.
    """
    from snakeik.ik.result import LIMIT_ROUNDING_RAD
    from snakeik.motion.timing import INSERTION_LIMITS, check_in_limits, default_limits

    if pb.q.ndim != 2 or pb.q.shape[1] != robot.n:
        raise ValueError(
            f"{pb.label}: the motion has {pb.q.shape[-1]} joints, robot {robot.name} has {robot.n}"
        )
    q = check_in_limits(robot, pb.q, f"{pb.label}: sample")
    if pb.uses_insertion:
        lo, hi = (float(v) for v in robot.insertion_limits)
        bad = (pb.insertion < lo - 1e-9) | (pb.insertion > hi + 1e-9)
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(
                f"{pb.label}: sample[{k}] insertion = {pb.insertion[k]:.6g} mm is outside the robot's "
                f"insertion_limits [{lo:g}, {hi:g}] mm"
            )
    if pb.kind == "trajectory" and len(q) > 1:
        h = np.diff(pb.t)
        rated = default_limits(robot.n).velocity
        v = rated if pb.qd is None else np.maximum(rated, np.abs(pb.qd).max(axis=0))
        step = np.abs(np.diff(q, axis=0))
        allowed = JUMP_FACTOR * v * h[:, None] + LIMIT_ROUNDING_RAD
        jump = step > allowed
        if jump.any():
            k, j = (int(i) for i in np.argwhere(jump)[0])
            raise ValueError(
                f"{pb.label}: a jump the robot cannot make between samples {k} and {k + 1} "
                f"(t = {pb.t[k]:.6g} to {pb.t[k + 1]:.6g} s): joint {j + 1} moves {step[k, j]:.4g} rad, "
                f"more than {JUMP_FACTOR:g} x {v[j]:.4g} rad/s x {h[k]:.4g} s (the larger of the rated joint "
                f"speed and the file's fastest qd{j + 1})"
            )
        if pb.uses_insertion:
            vi = INSERTION_LIMITS[0]
            if pb.insertion_d is not None:
                vi = max(vi, float(np.abs(pb.insertion_d).max()))
            istep = np.abs(np.diff(pb.insertion))
            ijump = istep > JUMP_FACTOR * vi * h + 1e-9
            if ijump.any():
                k = int(np.argmax(ijump))
                raise ValueError(
                    f"{pb.label}: a jump the stage cannot make between samples {k} and {k + 1}: the "
                    f"insertion moves {istep[k]:.4g} mm in {h[k]:.4g} s, more than {JUMP_FACTOR:g} x "
                    f"{vi:.4g} mm/s (the larger of the stage's rated speed and the file's fastest "
                    "insertion_d)"
                )
    return pb if q is pb.q else dataclasses.replace(pb, q=q)


def playback_from_plan(plan: object) -> Playback:
    """A :class:`Playback` of a :class:`~snakeik.motion.follow.FollowPlan` or a
    :class:`~snakeik.motion.path.PathResult` (one second per state).

    Raises
    ------
    TypeError
        For anything else.
    """
    from snakeik.motion.follow import FollowPlan
    from snakeik.motion.path import PathResult

    if isinstance(plan, FollowPlan):
        T = plan.n_states
        return _playback(
            "follow",
            np.arange(T, dtype=float),
            plan.q,
            plan.robot.n,
            "follow-the-lead plan",
            plan.insertion,
            plan.target,
        )
    if isinstance(plan, PathResult):
        q = np.asarray(plan.q)
        return _playback(
            "path", np.arange(len(q), dtype=float), q, q.shape[-1], "via-point path", targets=plan.targets
        )
    if isinstance(plan, Playback):
        return plan
    raise TypeError(f"plan must be a FollowPlan, PathResult or Playback, got {type(plan).__name__}")


@dataclass(frozen=True, eq=False)
class ViewerInput:
    """What the viewer opens with.

    Attributes
    ----------
    robot : Robot
    obstacles : Obstacles
        Organs (spheres and meshes), mm (may be empty).
    lines : tuple of ndarray, each shape (k, 3)
        Polylines to draw (lumen centre-lines, paths), mm.
    via_points : ndarray, shape (v, 3)
        Points drawn as markers, mm.
    link_radius : float
        Capsule radius, mm.
    playback : Playback or None
    name : str
    """

    robot: Robot
    obstacles: Spheres | Obstacles
    lines: tuple[NDArray[np.float64], ...] = ()
    via_points: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 3)))
    link_radius: float = LINK_RADIUS_MM
    playback: Playback | None = None
    name: str = ""


def _empty_spheres() -> Spheres:
    return Spheres(np.empty((0, 3)), np.empty(0))


def _from_scene(scene_arg: str | Path) -> ViewerInput:
    from snakeik.safety.scene import load_scene

    scene = load_scene(scene_arg)
    lines: list[NDArray[np.float64]] = []
    via = np.empty((0, 3))
    if scene.path is not None:
        lines.append(np.asarray(scene.path.dense(), dtype=float))
        via = np.asarray(scene.via_points(), dtype=float)
    try:  # a follow scene: draw the lumen's smoothed centre-line instead of its control points
        from snakeik.motion.follow import load_follow_scene

        fs = load_follow_scene(scene_arg)
        lines = [np.asarray(fs.centerline, dtype=float)]
    except (ValueError, TypeError):
        pass
    return ViewerInput(
        robot=scene.make_robot(),
        obstacles=scene.obstacles,
        lines=tuple(lines),
        via_points=via,
        link_radius=float(scene.link_radius),
        name=scene.name or str(scene_arg),
    )


def _preset_or_none(name: object) -> Robot | None:
    """The preset called ``name`` (``snake-6module`` and the like included), else ``None``."""
    if not isinstance(name, str):
        return None
    try:
        return preset(name)
    except (ValueError, TypeError, KeyError):
        return None


def _robot_named(name: object, where: str) -> Robot:
    robot = _preset_or_none(name)
    if robot is None:
        raise ValueError(f"{where}: robot {name!r} is not a preset name ({', '.join(presets())})")
    return robot


def _from_path_json(data: dict[str, object], p: Path) -> ViewerInput:
    base = _scene_or_robot(data, p)
    q = np.asarray(data["q"], dtype=float)
    pb = _playback(
        "path",
        np.arange(len(q), dtype=float),
        q,
        base.robot.n,
        f"path result {p.name}",
        targets=np.asarray(data.get("targets", []), dtype=float),
    )
    pb = check_playback(pb, base.robot)
    radius = data.get("link_radius_mm", base.link_radius)
    lr = float(radius) if isinstance(radius, (int, float)) and math.isfinite(radius) else base.link_radius
    return ViewerInput(base.robot, base.obstacles, base.lines, pb.targets, lr, pb, p.name)


def _from_follow_json(data: dict[str, object], p: Path) -> ViewerInput:
    base = _scene_or_robot(data, p)
    states = data["states"]
    if not isinstance(states, dict) or "q" not in states:
        raise ValueError(f"{p.name}: a follow plan needs states.q")
    q = np.asarray(states["q"], dtype=float)
    ins = states.get("insertion_mm")
    pb = _playback(
        "follow",
        np.arange(len(q), dtype=float),
        q,
        base.robot.n,
        f"follow plan {p.name}",
        insertion=None if ins is None else np.asarray(ins, dtype=float),
        targets=np.asarray(states.get("tip", []), dtype=float),
    )
    pb = check_playback(pb, base.robot)
    return ViewerInput(base.robot, base.obstacles, base.lines, np.empty((0, 3)), base.link_radius, pb, p.name)


def _scene_or_robot(data: dict[str, object], p: Path) -> ViewerInput:
    """The scene a result names (built-in or next to the file), else just its robot."""
    from snakeik.safety.scene import builtin_scenes

    scene = data.get("scene")
    if isinstance(scene, str):
        if scene in builtin_scenes():
            base = _from_scene(scene)
        elif (p.parent / scene).is_file():
            base = _from_scene(p.parent / scene)
        else:
            base = ViewerInput(_robot_named(data.get("robot"), p.name), _empty_spheres())
        robot_name = data.get("robot")
        named = _preset_or_none(robot_name) if robot_name != base.robot.name else None
        if named is not None:
            base = ViewerInput(named, base.obstacles, base.lines, base.via_points, base.link_radius)
        return base
    return ViewerInput(_robot_named(data.get("robot"), p.name), _empty_spheres())


def _twin_run_robot(side: dict[str, object], where: str) -> Robot:
    """The robot a twin-run sidecar describes (its full model, else its preset name)."""
    model = side.get("robot_model")
    if isinstance(model, dict) and model:
        try:
            return Robot.from_dict(model)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{where}: the twin run's robot_model is not a robot: {exc}") from None
    return _robot_named(side.get("robot"), where)


def _from_csv(p: Path, robot: Robot | None, scene: str | Path | None = None) -> ViewerInput:
    side = read_sidecar(sidecar_path(p))
    what = "trajectory" if side is None else "twin run"
    if side is not None and robot is None:
        robot = _twin_run_robot(side, sidecar_path(p).name)
    with p.open(newline="", encoding="utf-8-sig") as fh:
        try:
            header = [h.strip() for h in next(csv.reader(fh))]
        except StopIteration:
            raise ValueError(f"{p.name}: empty CSV file") from None
        qcols = [h for h in header if h.startswith("q") and h[1:].isdigit()]
        n = len(qcols)
        if "t" not in header or n == 0 or qcols != [f"q{i + 1}" for i in range(n)]:
            raise ValueError(f"{p.name}: a trajectory CSV needs a header with t and q1..qn, got {header[:8]}")
        try:
            arr = np.loadtxt(fh, delimiter=",", ndmin=2, max_rows=MAX_TRAJECTORY_ROWS + 1)
        except ValueError as exc:
            raise ValueError(
                f"{p.name}: a cell is not a number or a row has the wrong length: {exc}"
            ) from None
    if len(arr) > MAX_TRAJECTORY_ROWS:
        raise ValueError(f"{p.name}: more than {MAX_TRAJECTORY_ROWS} rows")
    if len(arr) == 0 or arr.shape[1] != len(header):
        raise ValueError(f"{p.name}: every row needs {len(header)} cells")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{p.name}: every cell must be a finite number")
    col = {h: i for i, h in enumerate(header)}
    rob = robot if robot is not None else _default_robot(n)
    if rob.n != n:
        raise ValueError(f"{p.name}: {n} joint columns, but robot {rob.name} has {rob.n} joints")
    tip = arr[:, [col["x"], col["y"], col["z"]]] if {"x", "y", "z"} <= set(col) else None
    pb = _playback(
        "trajectory",
        arr[:, col["t"]],
        arr[:, [col[c] for c in qcols]],
        n,
        f"{what} {p.name}",
        insertion=arr[:, col["insertion"]] if "insertion" in col else None,
    )
    qd_cols = [f"qd{i + 1}" for i in range(n)]
    if set(qd_cols) <= set(col):
        pb = dataclasses.replace(pb, qd=arr[:, [col[c] for c in qd_cols]])
    if "insertion_d" in col:
        pb = dataclasses.replace(pb, insertion_d=arr[:, col["insertion_d"]])
    pb = check_playback(pb, rob)
    lines = () if tip is None else (tip[:: max(1, len(tip) // MAX_TRACE_POINTS)],)
    if scene is None:
        return ViewerInput(rob, _empty_spheres(), lines, np.empty((0, 3)), LINK_RADIUS_MM, pb, p.name)
    sc = _from_scene(scene)
    return ViewerInput(rob, sc.obstacles, sc.lines + lines, sc.via_points, sc.link_radius, pb, p.name)


def _default_robot(n: int) -> Robot:
    if n == 4:
        return preset("paper-4link")
    if n == 2:
        return preset("paper-2link")
    if n % 2 == 0:
        return preset(f"snake-{n // 2}module")
    raise ValueError(f"no preset robot has {n} joints; pass the robot (--robot)")


def load_input(
    arg: str | Path | None, robot: Robot | None = None, scene: str | Path | None = None
) -> ViewerInput:
    """Read what ``snakeik view ARG`` opens (see the module docstring for the rules).

    Parameters
    ----------
    arg : str or Path or None
        A preset name, a built-in scene name or a file; ``None``: ``paper_fig9``.
    robot : Robot, optional
        The robot of a trajectory CSV (default: the preset with as many joints).
    scene : str or Path, optional
        A scene whose organs and lines a trajectory CSV is drawn with (a CSV names none).

    Raises
    ------
    FileNotFoundError
        For a name that is neither a preset, a built-in scene nor a file.
    ValueError
        Naming the file, for content it cannot read.
    """
    from snakeik.safety.scene import builtin_scenes

    if arg is None:
        arg = "paper_fig9"
    s = str(arg)
    p = Path(s)
    if not p.is_file():
        named = _preset_or_none(s)
        if named is not None:
            return ViewerInput(named, _empty_spheres(), name=s)
        if s in builtin_scenes():
            return _from_scene(s)
        raise FileNotFoundError(
            f"{s!r} is not a file, a robot preset ({', '.join(presets())}) "
            f"or a built-in scene ({', '.join(builtin_scenes())})"
        )
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return _from_csv(p, robot, scene)
    if suffix == ".json":
        try:
            data = json.loads(p.read_text(encoding="utf-8-sig"))
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise ValueError(f"{p.name}: cannot parse JSON: {exc}") from None
        if not isinstance(data, dict):
            raise ValueError(f"{p.name}: expected a JSON object at the top level")
        side = read_sidecar(p)
        if side is not None:  # a twin run's sidecar: play its CSV
            run_csv = p.parent / Path(str(side["csv"])).name
            if not run_csv.is_file():
                raise ValueError(f"{p.name}: the twin run's CSV {run_csv.name} is not next to it")
            return _from_csv(run_csv, robot, scene)
        if "states" in data:
            return _from_follow_json(data, p)
        if "q" in data and "targets" in data:
            return _from_path_json(data, p)
        if "a" in data:
            return ViewerInput(Robot.load(p), _empty_spheres(), name=p.name)
        return _from_scene(p)
    if suffix == ".toml":
        from snakeik.model.files import read_mapping

        data = read_mapping(p, "scene or robot")
        if "a" in data or "modules" in data:
            return ViewerInput(Robot.load(p), _empty_spheres(), name=p.name)
        return _from_scene(p)
    raise ValueError(f"{p.name}: expected a .json, .toml or .csv file")
