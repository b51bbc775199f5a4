"""The solver registry and :func:`solve`, the one entry point to every IK method.

Each method is a pure function ``solve_x(robot, targets, *, options) -> IKResult``
that receives a robot at its own origin and finite targets of shape ``(N, 3)``
expressed in that robot's base frame.  :func:`solve` validates the input, moves
targets into the base frame, dispatches, and restores the batch shape and the
world frame.  Methods are registered by ``"module:function"`` path and imported
on first use, so importing snakeik stays cheap.
"""

from __future__ import annotations

import importlib
import inspect
import weakref

import numpy as np

from snakeik.ik.result import IKResult
from snakeik.model.kinematics import _check_robot
from snakeik.model.robot import Robot
from snakeik.model.validate import as_points

__all__ = ["methods", "register_method", "resolve_method", "solve"]

# canonical name -> "module:function"
_REGISTRY: dict[str, str] = {
    "exact": "snakeik.ik.exact.solver:solve_exact",
    "paper": "snakeik.ik.virtual_points.solver:solve_paper",
    "jacobian-transpose": "snakeik.ik.iterative.jacobian:solve_jacobian_transpose",
    "dls": "snakeik.ik.iterative.jacobian:solve_dls",
    "svd-dls": "snakeik.ik.iterative.jacobian:solve_svd_dls",
    "ccd": "snakeik.ik.iterative.ccd:solve_ccd",
    "fabrik": "snakeik.ik.iterative.fabrik:solve_fabrik",
}
_ALIASES: dict[str, str] = {"virtual-points": "paper"}
_LOADED: dict[str, tuple] = {}


def register_method(name: str, target, *, aliases=()) -> None:
    """Register an IK method.

    Parameters
    ----------
    name : str
        Canonical method name.
    target : str or callable
        ``"module:function"`` or the function itself, with signature
        ``f(robot, targets, **options) -> IKResult`` on ``targets`` of shape (N, 3).
    aliases : sequence of str
        Other names that resolve to ``name``.
    """
    if callable(target):
        _LOADED[name] = (target, _option_names(target))
        _REGISTRY[name] = f"{target.__module__}:{target.__qualname__}"
    else:
        _REGISTRY[name] = str(target)
        _LOADED.pop(name, None)
    for alias in aliases:
        _ALIASES[alias] = name


def methods() -> list[str]:
    """Canonical names of the registered methods."""
    return list(_REGISTRY)


def resolve_method(method: str) -> str:
    """Canonical name for ``method`` (aliases resolved), or a clear ``ValueError``."""
    if not isinstance(method, str):
        raise TypeError(f"method must be a string, got {type(method).__name__}")
    name = _ALIASES.get(method, method)
    if name not in _REGISTRY:
        known = sorted(set(_REGISTRY) | set(_ALIASES))
        raise ValueError(f"unknown method {method!r}; known methods: {', '.join(known)}")
    return name


def _option_names(func) -> frozenset:
    params = inspect.signature(func).parameters
    return frozenset(p.name for p in params.values() if p.kind is inspect.Parameter.KEYWORD_ONLY)


def _load(name: str):
    hit = _LOADED.get(name)
    if hit is None:
        module, _, attr = _REGISTRY[name].partition(":")
        try:
            func = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise NotImplementedError(
                f"method {name!r} is registered as {_REGISTRY[name]} but could not be loaded: {exc}"
            ) from exc
        hit = _LOADED[name] = (func, _option_names(func))
    return hit


def solver_function(method: str):
    """The raw solver function behind ``method`` (for benchmarks and advanced use)."""
    return _load(resolve_method(method))[0]


def solve(robot: Robot, targets, method: str = "exact", **options) -> IKResult:
    """Solve position IK for one or many targets.

    Parameters
    ----------
    robot : Robot
        The chain; its base pose and insertion are honoured.
    targets : array_like, shape (..., 3)
        Tip targets in mm, world frame.
    method : str
        One of :func:`methods` (aliases such as ``"virtual-points"`` accepted).
    **options
        Keyword options of the chosen method; unknown names raise ``TypeError``.
        An ``obstacles`` option is taken in the world frame and handed to the
        method in the robot's base frame.

    Returns
    -------
    IKResult
        Arrays with the targets' leading shape; one target in gives 0-d arrays out.

    Examples
    --------
    >>> import snakeik
    >>> robot = snakeik.preset("paper-4link")
    >>> res = snakeik.solve(robot, snakeik.fk(robot, [0.3, -0.2, 0.5, 0.1]))
    >>> bool(res.success)
    True
    """
    robot = _check_robot(robot)
    name = resolve_method(method)
    func, allowed = _load(name)
    unknown = set(options) - allowed if options else None
    if unknown:
        raise TypeError(
            f"unknown option(s) {sorted(unknown)} for method {name!r}; valid options: {sorted(allowed)}"
        )
    pts = as_points(targets, "targets")
    # one target: a solver may offer a lean path that returns 0-d arrays itself
    single = getattr(func, "single_target", None) if pts.ndim == 1 else None
    if single is not None and robot._base_is_identity:
        return single(robot, pts, **options)
    shape = pts.shape[:-1]
    flat = pts.reshape(-1, 3)
    if len(shape) > 1:
        options = _flatten_per_target(options, shape)
    if robot._base_is_identity:
        result = func(robot, flat, **options)
    else:
        T = robot.base_pose
        local = (flat - T[:3, 3]) @ T[:3, :3]
        if options.get("obstacles") is not None:
            options = dict(options, obstacles=_obstacles_to_base(options["obstacles"], T))
        if single is not None:
            result = single(_at_origin(robot), local[0], **options)
        else:
            result = func(_at_origin(robot), local, **options)
        result = IKResult(
            q=result.q,
            tip=result.tip @ T[:3, :3].T + T[:3, 3],
            error_mm=result.error_mm,
            success=result.success,
            status=result.status,
            iterations=result.iterations,
            method=result.method,
            tolerance_mm=result.tolerance_mm,
            extras=_extras_to_world(result.extras, T),
        )
    if result.shape != shape:
        result = result.reshape(shape)
    return result


#: Options that may carry one joint vector per target, shape (..., n).
_PER_TARGET_OPTIONS = ("reference", "q0")


def _flatten_per_target(options: dict, shape: tuple) -> dict:
    """Per-target joint options of shape ``shape + (n,)`` follow the targets to ``(N, n)``."""
    out = dict(options)
    for key in _PER_TARGET_OPTIONS:
        val = out.get(key)
        if val is None or isinstance(val, str):
            continue
        arr = np.asarray(val)
        if arr.ndim == len(shape) + 1 and arr.shape[:-1] == shape:
            out[key] = arr.reshape(-1, arr.shape[-1])
    return out


_ORIGIN: weakref.WeakKeyDictionary[Robot, Robot] = weakref.WeakKeyDictionary()


def _at_origin(robot: Robot) -> Robot:
    """``robot.at_origin()``, cached per robot (building a Robot costs tens of microseconds)."""
    hit = _ORIGIN.get(robot)
    if hit is None:
        hit = _ORIGIN[robot] = robot.at_origin()
    return hit


def _obstacles_to_base(obstacles, T):
    """World-frame spheres in the robot's base frame: an ``obstacles`` option follows the base pose."""
    from snakeik.safety.obstacles import Spheres

    sp = Spheres.coerce(obstacles, "obstacles")
    return Spheres((sp.centers - T[:3, 3]) @ T[:3, :3], sp.radii, sp.names)


def _extras_to_world(extras, T):
    """Point-valued extras (keys starting ``vp_`` or ending ``_point``) follow the base pose."""
    out = {}
    for key, val in extras.items():
        if (key.startswith("vp_") or key.endswith("_point")) and np.shape(val)[-1:] == (3,):
            out[key] = np.asarray(val) @ T[:3, :3].T + T[:3, 3]
        else:
            out[key] = val
    return out
