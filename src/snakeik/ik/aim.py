"""Aiming the tool: IK for the tip position *and* the pointing direction (``docs/aiming.md``).

The tool axis is the x axis of the tip frame (from the last joint to the tip).  A pointing direction is
two constraints, the tip point three: five in all.  The paper's 4-link lead module has four joints; its
insertion stage (:attr:`Robot.insertion`, within :attr:`Robot.insertion_limits`) is the fifth, so with
``insertion=True`` position plus direction has finitely many solutions.  The compiled core
(``cpp/src/aim.cpp``) finds all of them (eqs. A1-A6 of ``docs/aiming.md``) and picks one by a criterion:

* ``"closest"``: smallest ``sum wrap(q - q_ref)^2 + ((s - s_ref) / scale)^2``, ``scale = sum |a_i|``
  (mm; the stage moved by the module's length counts as one radian);
* ``"limits"``: nearest the middle of every joint range (normalised squares), ties by that distance;
* ``"clearance"``: the largest smallest clearance between the link capsules (radius ``link_radius``) and
  the spherical ``obstacles``, ties by that distance.

Where no solution lies inside the joint and insertion limits, the result is the pose inside them that a
projected Gauss-Newton descent on ``|dp|^2 + (a_4 |du|)^2`` reaches from the solutions and the reference,
flagged ``Status.UNREACHABLE`` with its position error (mm) and angle error (rad): a local minimum, the
smallest found, never a claim of success.  With ``insertion=False`` the stage stays at ``robot.insertion``:
four joints for five constraints, so only targets consistent with that stage are reached.

Lead modules of 2n >= 6 links (``cpp/src/aim_long.cpp``) are redundant for a direction: the answer is the
pose that minimum-norm Gauss-Newton steps reach from the reference, else from up to 256 deterministic
seeds (every other one put on the target first by the exact 2n-link position solver); the stage is
solved too with ``insertion=True``, fixed otherwise.  Every answer is verified by forward kinematics.

Lengths mm, angles rad; targets and directions in the world frame.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.ik.exact.model import supports_reason
from snakeik.ik.exact.native import mesh_args
from snakeik.ik.frames import mesh_frame_from_base
from snakeik.ik.result import IKResult, Status
from snakeik.model.native import core_chain
from snakeik.model.robot import Robot, check_robot
from snakeik.model.tolerances import EXACT_TOL_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_points, as_vectors, check_int, check_positive
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

__all__ = ["AIM_CRITERIA", "AIM_TOL_RAD", "DEFAULT_AIM_SAMPLES", "AimResult", "aim_solutions", "solve_aim"]

Array = NDArray[np.float64]

#: A direction is reached when the tool axis is within this angle of it, rad.
AIM_TOL_RAD = 1e-6
#: Samples of eq. A6 per branch and segment of the stage's range (each interval is then halved until
#: the joints move by at most 0.1 rad across it).
DEFAULT_AIM_SAMPLES: int = _core.DEFAULT_AIM_SAMPLES
#: The criteria of :func:`solve_aim`.
AIM_CRITERIA = ("closest", "limits", "clearance")
_CRITERIA = {
    "closest": _core.Criterion.CLOSEST,
    "limits": _core.Criterion.LIMITS,
    "clearance": _core.Criterion.CLEARANCE,
}
_NO_CENTERS = np.empty((0, 3))
_NO_RADII = np.empty(0)

_MODELS: weakref.WeakKeyDictionary[Robot, _core.AimModel | _core.AimLongModel] = weakref.WeakKeyDictionary()
_FIXED_MODELS: weakref.WeakKeyDictionary[Robot, _core.AimModel | _core.AimLongModel] = (
    weakref.WeakKeyDictionary()
)
_REASONS: weakref.WeakKeyDictionary[Robot, str | None] = weakref.WeakKeyDictionary()
_DEFAULT_REFS: weakref.WeakKeyDictionary[Robot, Array] = weakref.WeakKeyDictionary()


def _empty() -> np.ndarray:
    return np.empty(0)


@dataclass(frozen=True, eq=False)
class AimResult(IKResult):
    """Outcome of :func:`solve_aim` (``snakeik.solve(..., direction=D, insertion=True)``).

    An :class:`~snakeik.ik.result.IKResult` (``q`` (..., 4) rad inside ``robot.limits``, ``tip`` (..., 3) mm
    world frame, ``error_mm``, ``success``, ``status``: ``Status.REACHED`` or ``Status.UNREACHABLE``,
    ``iterations`` (1), ``method`` ``"exact"``, ``tolerance_mm``) with the aim's own fields.  ``success`` is
    ``error_mm <= tolerance_mm`` and ``error_rad <= tolerance_rad``.

    Attributes
    ----------
    insertion : ndarray, shape (...)
        Stage position, mm (inside ``robot.insertion_limits``): the pose is ``robot.with_insertion(s)``
        at ``q``.
    axis : ndarray, shape (..., 3)
        Tool axis of that pose (unit, world frame).
    error_rad : ndarray, shape (...)
        Angle between ``axis`` and the direction asked for, rad.
    solutions : ndarray of int, shape (...)
        Exact solutions inside the joint and insertion limits (0 where unreachable).
    clearance_mm : ndarray, shape (...)
        Smallest capsule clearance of the pose to the ``obstacles``, mm (negative: penetration;
        ``+inf`` without obstacles): exact for spheres; for meshes their distance fields' lower bound
        (never above the exact clearance; ``MeshObstacle.field``).
    tolerance_rad : float
        The angle threshold of ``success``, rad.
    """

    insertion: np.ndarray = field(default_factory=_empty)
    axis: np.ndarray = field(default_factory=_empty)
    error_rad: np.ndarray = field(default_factory=_empty)
    solutions: np.ndarray = field(default_factory=_empty)
    clearance_mm: np.ndarray = field(default_factory=_empty)
    tolerance_rad: float = AIM_TOL_RAD

    def reshape(self, shape: tuple[int, ...]) -> AimResult:
        """Same result with batch shape ``shape``."""
        shape = tuple(shape)
        return AimResult(
            q=self.q.reshape((*shape, self.q.shape[-1])),
            tip=self.tip.reshape((*shape, 3)),
            error_mm=self.error_mm.reshape(shape),
            success=self.success.reshape(shape),
            status=self.status.reshape(shape),
            iterations=self.iterations.reshape(shape),
            method=self.method,
            tolerance_mm=self.tolerance_mm,
            insertion=self.insertion.reshape(shape),
            axis=self.axis.reshape((*shape, 3)),
            error_rad=self.error_rad.reshape(shape),
            solutions=self.solutions.reshape(shape),
            clearance_mm=self.clearance_mm.reshape(shape),
            tolerance_rad=self.tolerance_rad,
        )

    def summary(self) -> str:
        """One line: reached count, error maxima."""
        n = self.error_mm.size
        return (
            f"{self.method} aim: {int(np.count_nonzero(self.success))}/{n} within {self.tolerance_mm:g} mm "
            f"and {self.tolerance_rad:g} rad; error max {self.error_mm.max():.3g} mm, "
            f"{self.error_rad.max():.3g} rad"
        )


def aim_reason(robot: Robot) -> str | None:
    """Why :func:`solve_aim` refuses ``robot``, or None (cached per robot).

    4-link lead modules of the exact solver's form (the exact solver of eqs. A1-A6) and lead modules of
    2n >= 6 links of the form of :mod:`snakeik.ik.exact.long` (Gauss-Newton from seeds) are covered.
    """
    if robot in _REASONS:
        return _REASONS[robot]
    reason = supports_reason(robot)
    if reason is None and robot.n == 2:
        reason = (
            f"aiming (direction=) needs 4 or more links; robot {robot.name!r} has 2 (2 joints and the stage "
            "cannot meet the 5 constraints of a position and a direction)"
        )
    if reason is None and robot.n > _core.AIM_LONG_MAX_LINKS:
        reason = f"aiming (direction=) is offered up to {_core.AIM_LONG_MAX_LINKS} links; robot has {robot.n}"
    _REASONS[robot] = reason
    return reason


def _model(robot: Robot, stage: bool) -> _core.AimModel | _core.AimLongModel:
    """The core's aiming model: the 4-link exact solver, or the longer modules' (stage solved or fixed)."""
    cache = _MODELS if stage else _FIXED_MODELS
    model = cache.get(robot)
    if model is None:
        lo, hi = (float(v) for v in robot.insertion_limits)
        s0 = float(robot.insertion)
        if robot.n == 4:
            model = (
                _core.aim_model(core_chain(robot), lo, hi)
                if stage
                else _core.aim_model(core_chain(robot), s0, s0)
            )
        else:
            model = _core.aim_long_model(core_chain(robot), stage, lo, hi, s0)
        cache[robot] = model
    return model


def _directions(direction: ArrayLike, shape: tuple[int, ...]) -> Array:
    if (
        shape == ()
        and type(direction) is np.ndarray
        and direction.shape == (3,)
        and direction.dtype == np.float64
    ):
        x, y, z = direction.tolist()  # one direction: plain floats are cheaper than numpy reductions
        n = math.sqrt(x * x + y * y + z * z)
        if math.isfinite(n) and n > 1e-12:
            return np.array([x / n, y / n, z / n])
    d = as_vectors(direction, 3, "direction", "x, y, z of the tool axis")
    try:
        d = np.broadcast_to(d, (*shape, 3))
    except ValueError:
        raise ValueError(
            f"direction must have shape (3,) or the targets' shape {(*shape, 3)}, got {d.shape}"
        ) from None
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    if not (norm > 1e-12).all():
        raise ValueError("direction must be a nonzero vector (the tool axis), got a zero row")
    return np.asarray(d / norm, dtype=np.float64)


def _to_base(robot: Robot, pts: Array, dirs: Array) -> tuple[Array, Array]:
    """World points and directions into the frame of ``robot.base`` (before the stage)."""
    if robot._base_is_identity:
        return pts, dirs
    R, t = robot.base[:3, :3], robot.base[:3, 3]
    return (pts - t) @ R, dirs @ R


def _reference(robot: Robot, reference: ArrayLike | None, insertion_ref: float | None, count: int) -> Array:
    n = robot.n
    if reference is None and insertion_ref is None:
        return _default_reference(robot)
    ref_s = robot.insertion if insertion_ref is None else float(insertion_ref)
    if not math.isfinite(ref_s):
        raise ValueError(f"reference_insertion must be finite (mm), got {insertion_ref!r}")
    if reference is None:
        q = np.zeros((1, n))
    else:
        q = np.asarray(as_vectors(reference, n, "reference", f"q1..q{n} in rad"), dtype=np.float64).reshape(
            -1, n
        )
        if q.shape[0] not in (1, count):
            raise ValueError(f"reference must have shape ({n},) or ({count}, {n}), got {np.shape(reference)}")
    return np.ascontiguousarray(np.c_[q, np.full(q.shape[0], ref_s)])


def _default_reference(robot: Robot) -> Array:
    ref = _DEFAULT_REFS.get(robot)
    if ref is None:
        ref = np.zeros((1, robot.n + 1))
        ref[0, -1] = robot.insertion
        ref.setflags(write=False)
        _DEFAULT_REFS[robot] = ref
    return ref


def _mesh_args(robot: Robot, obs: Obstacles | None) -> tuple[list[Any], list[Any], list[float]]:
    """The meshes, their fields and the base frame's pose in the meshes' frame, for the core's aim."""
    if obs is None or not obs.meshes:
        return [], [], []
    return mesh_args(obs.meshes, mesh_frame_from_base(obs, robot.base))


def solve_aim(
    robot: Robot,
    targets: ArrayLike,
    direction: ArrayLike,
    *,
    insertion: bool = True,
    criterion: str = "closest",
    reference: ArrayLike | None = None,
    reference_insertion: float | None = None,
    obstacles: ObstaclesLike | Obstacles | None = None,
    link_radius: float = LINK_RADIUS_MM,
    samples: int = DEFAULT_AIM_SAMPLES,
    tol_mm: float = EXACT_TOL_MM,
    tol_rad: float = AIM_TOL_RAD,
    nearest: bool = True,
    threads: int = 1,
) -> AimResult:
    """Tip position and tool direction, with the insertion stage solved as a joint.

    Parameters
    ----------
    robot : Robot
        A 4-link lead module of the exact solver's form (``snakeik.ik.exact``), or a lead module of 2n >= 6
        links of the form of ``snakeik.ik.exact.long``; its base pose is honoured, its
        ``insertion_limits`` bound the stage.
    targets : array_like, shape (..., 3)
        Tip targets, mm (world frame).
    direction : array_like, shape (3,) or (..., 3)
        Tool axes (normalised here; world frame).
    insertion : bool
        Solve the stage position too (default here; ``snakeik.solve`` defaults to False).  False keeps the
        stage at ``robot.insertion``: a 4-link module then reaches only targets consistent with it.
    criterion : {"closest", "limits", "clearance"}
        How one solution is chosen (module docstring).
    reference : array_like, shape (n,) or (N, n), optional
        Joint reference of ``"closest"``, rad (default zeros).
    reference_insertion : float, optional
        Stage reference of ``"closest"``, mm (default ``robot.insertion``).
    obstacles : Spheres, Obstacles (spheres and meshes), a scene or (centers, radii), optional
        Organs, mm (world frame): needed by ``"clearance"``; with any criterion the result's
        ``clearance_mm`` is measured against them.
    link_radius : float
        Capsule radius of every link, mm.
    samples : int
        Samples of eq. A6 per branch and segment (>= 4; more only costs time; 4 links only).
    tol_mm, tol_rad : float
        Success thresholds (mm, rad).
    nearest : bool
        Where no solution lies inside the limits, descend to the nearest pose (module docstring); False
        returns the reference pose instead (with its own errors, still UNREACHABLE): for maps that only
        need to know what is reached.  On 2n-link modules False also tries 32 seeds instead of 256, so a
        target flagged UNREACHABLE may be reachable (a map's "not reached" is then "not found").
    threads : int
        Threads of the batch (1: the calling thread; 0: one per core).

    Returns
    -------
    AimResult
        Arrays of the targets' leading shape.

    Raises
    ------
    ValueError
        A robot the solver does not cover, bad shapes or values.
    """
    robot = check_robot(robot)
    reason = aim_reason(robot)
    if reason is not None:
        raise ValueError(reason)
    if not isinstance(insertion, (bool, np.bool_)):
        raise ValueError(f"insertion must be True or False, got {insertion!r}")
    if criterion not in _CRITERIA:
        raise ValueError(f"criterion must be one of {AIM_CRITERIA} for aiming, got {criterion!r}")
    samples = check_int(samples, "samples", minimum=4)
    threads = check_int(threads, "threads", minimum=0)
    rho = check_positive(link_radius, "link_radius", allow_zero=True)
    if obstacles is None:
        if criterion == "clearance":
            raise ValueError(
                "criterion 'clearance' needs obstacles (snakeik.Spheres or (centers (m, 3), radii (m,)))"
            )
        centers, radii = _NO_CENTERS, _NO_RADII
        obs = None
    else:
        obs = Obstacles.coerce(obstacles, "obstacles")
        centers, radii = obs.spheres.centers, obs.spheres.radii
    for name, tol in (("tol_mm", tol_mm), ("tol_rad", tol_rad)):
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (tol > 0 and math.isfinite(tol)):
            raise ValueError(f"{name} must be a positive number, got {tol!r}")
    pts = as_points(targets, "targets")
    shape = pts.shape[:-1]
    dirs = _directions(direction, shape)
    p_b, u_b = _to_base(robot, pts.reshape(-1, 3), dirs.reshape(-1, 3))
    count = p_b.shape[0]
    ref = _reference(robot, reference, reference_insertion, count)
    if centers.shape[0] and not robot._base_is_identity:
        centers = (centers - robot.base[:3, 3]) @ robot.base[:3, :3]
    model = _model(robot, bool(insertion))
    common = (
        np.ascontiguousarray(p_b),
        np.ascontiguousarray(u_b),
        ref,
        _CRITERIA[criterion],
    )
    obst = (
        np.ascontiguousarray(centers, dtype=np.float64),
        np.ascontiguousarray(radii, dtype=np.float64),
        rho,
    )
    meshes = _mesh_args(robot, obs)
    if isinstance(model, _core.AimModel):
        out = _core.aim_short(
            model, *common, samples, float(tol_mm), float(tol_rad), *obst, bool(nearest), threads, *meshes
        )
    else:
        out = _core.aim_long(
            model, *common, float(tol_mm), float(tol_rad), *obst, bool(nearest), threads, *meshes
        )
    q, s, tip, axis, err, err_rad, clear, sols, status = out
    if robot._base_is_identity:
        tip_w, axis_w = tip, axis
    else:
        R, t = robot.base[:3, :3], robot.base[:3, 3]
        tip_w, axis_w = tip @ R.T + t, axis @ R.T
    success = status == int(Status.REACHED)
    return AimResult(
        q=q.reshape((*shape, robot.n)),
        tip=tip_w.reshape((*shape, 3)),
        error_mm=err.reshape(shape),
        success=success.reshape(shape),
        status=status.reshape(shape),
        iterations=np.ones(shape, dtype=np.int64),
        method="exact",
        tolerance_mm=float(tol_mm),
        insertion=s.reshape(shape),
        axis=axis_w.reshape((*shape, 3)),
        error_rad=err_rad.reshape(shape),
        solutions=sols.astype(np.int64).reshape(shape),
        clearance_mm=clear.reshape(shape),
        tolerance_rad=float(tol_rad),
    )


def aim_solutions(
    robot: Robot, target: ArrayLike, direction: ArrayLike, *, samples: int = DEFAULT_AIM_SAMPLES
) -> Array:
    """Every exact pose that puts the tip on ``target`` with the tool along ``direction``.

    The stage is taken within ``robot.insertion_limits``; the joint limits are not applied (angles wrapped
    into [-pi, pi)).

    Parameters
    ----------
    robot : Robot
        As :func:`solve_aim`.
    target : array_like, shape (3,)
        Tip target, mm (world frame).
    direction : array_like, shape (3,)
        Tool axis (normalised here; world frame).
    samples : int
        As :func:`solve_aim`.

    Returns
    -------
    ndarray, shape (k, 5)
        ``q1..q4`` (rad) and the stage position (mm) of each solution, ordered by the stage position.
    """
    robot = check_robot(robot)
    reason = aim_reason(robot)
    if reason is not None:
        raise ValueError(reason)
    if robot.n != 4:
        raise ValueError(
            f"aim_solutions lists the finitely many poses of a 4-link module with its stage; robot "
            f"{robot.name!r} has {robot.n} links (redundant for a direction: a continuous family)"
        )
    samples = check_int(samples, "samples", minimum=4)
    pts = as_points(target, "target")
    if pts.shape != (3,):
        raise ValueError(f"target must have shape (3,), got {pts.shape}")
    dirs = _directions(direction, ())
    p_b, u_b = _to_base(robot, pts[None], dirs[None])
    lo, hi = (float(v) for v in robot.insertion_limits)
    model = _model(robot, True)
    assert isinstance(model, _core.AimModel)
    poses, _found = _core.aim_short_all(model, p_b[0].copy(), u_b[0].copy(), lo, hi, samples)
    order = np.argsort(poses[:, 4], kind="stable")
    out: Array = poses[order]
    return out


def solve_with_direction(robot: Robot, targets: ArrayLike, method: str, options: dict[str, Any]) -> AimResult:
    """:func:`snakeik.solve` with ``direction=``: the aiming solver (method ``"exact"`` only)."""
    if method != "exact":
        raise ValueError(f"direction= is solved by method 'exact' only, got method={method!r}")
    opts = dict(options)
    direction = opts.pop("direction")
    opts.setdefault("insertion", False)
    allowed = {
        "insertion",
        "criterion",
        "reference",
        "reference_insertion",
        "samples",
        "obstacles",
        "link_radius",
        "tol_mm",
        "tol_rad",
        "nearest",
        "threads",
    }
    unknown = sorted(set(opts) - allowed)
    if unknown:
        raise TypeError(f"options {unknown} are not offered with direction=; valid: {sorted(allowed)}")
    return solve_aim(robot, targets, direction, **opts)
