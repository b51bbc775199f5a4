"""The method registry and :func:`solve`, the one entry point to every IK method.

Each method is a pure function ``solve_x(robot, targets, *, options) -> IKResult``
that receives a robot at its own origin and finite targets of shape ``(N, 3)``
expressed in that robot's base frame.  What :func:`solve` does around the call is
read from the method's :class:`~snakeik.ik.spec.MethodSpec` alone -- there is no
method-specific branch here:

* unknown option names raise (``MethodSpec.options``);
* a robot the method cannot solve raises with the method's reason (``supports``);
* options marked ``per_target`` follow an N-d batch to ``(N, n)``;
* options marked with a ``frame`` are moved into the base frame, and the extras
  named in ``point_extras`` back into the world frame;
* a single target goes to the ``single`` fast path when there is one.

The built-in specs live in :mod:`snakeik.ik.catalogue`; functions are imported on
first use, so importing snakeik stays cheap.  :func:`register_method` adds a method
at run time, with its options read from the function's signature by default.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.ik.catalogue import BUILTIN
from snakeik.ik.frames import TO_BASE, points_to_base, points_to_world
from snakeik.ik.result import IKResult
from snakeik.ik.spec import MethodSpec, OptionSpec, load_path, options_from_signature
from snakeik.model.robot import Robot, check_robot
from snakeik.model.validate import as_points

__all__ = [
    "describe_methods",
    "method_info",
    "methods",
    "register_method",
    "resolve_method",
    "solve",
    "specs",
]

SolverFunction = Callable[..., IKResult]
SupportsFunction = Callable[[Robot], "str | None"]

#: canonical name -> spec, in listing order
_SPECS: dict[str, MethodSpec] = {spec.name: spec for spec in BUILTIN}
#: alias -> canonical name
_ALIASES: dict[str, str] = {alias: spec.name for spec in BUILTIN for alias in spec.aliases}
#: functions given as objects to register_method: (name, "function" | "single" | "supports") -> callable
_GIVEN: dict[tuple[str, str], Callable[..., Any]] = {}
#: name or alias -> loaded method (cleared whenever the registry changes)
_BOUND: dict[str, _Bound] = {}


class _Bound:
    """A spec with its functions imported and a per-robot cache of ``supports``."""

    __slots__ = ("_reasons", "func", "last", "name", "single", "spec", "supports")

    def __init__(
        self,
        spec: MethodSpec,
        func: SolverFunction,
        single: SolverFunction | None,
        supports: SupportsFunction | None,
    ) -> None:
        self.spec = spec
        self.name = spec.name
        self.func = func
        self.single = single
        self.supports = supports
        self._reasons: weakref.WeakKeyDictionary[Robot, str | None] = weakref.WeakKeyDictionary()
        #: the last robot checked and its verdict, one tuple (read and replaced atomically)
        self.last: tuple[Robot | None, str | None] = (None, None)

    def reason(self, robot: Robot) -> str | None:
        """Why this method cannot solve ``robot`` (``None`` if it can), cached per robot."""
        if self.supports is None:
            verdict = None
        elif robot in self._reasons:
            verdict = self._reasons[robot]
        else:
            verdict = self._reasons[robot] = self.supports(robot)
        self.last = (robot, verdict)
        return verdict


# ----------------------------------------------------------------------------- registration
def register_method(
    name: str,
    function: str | SolverFunction,
    *,
    aliases: Iterable[str] = (),
    options: Iterable[OptionSpec] | None = None,
    single: str | SolverFunction | None = None,
    point_extras: Iterable[str] = (),
    supports: str | SupportsFunction | None = None,
    robots: str | None = None,
    tol_mm: float | None = None,
    summary: str | None = None,
) -> MethodSpec:
    """Register an IK method (or replace the one called ``name``).

    Parameters
    ----------
    name : str
        Canonical method name.
    function : str or callable
        ``"module:function"`` or the function itself, ``f(robot, targets, **options)
        -> IKResult`` with ``targets`` of shape (N, 3) mm in the robot's base frame
        (the robot at its origin).
    aliases : iterable of str
        Other names that resolve to ``name``.
    options : iterable of OptionSpec, optional
        The method's keyword options.  Default: read from ``function``'s keyword-only
        parameters (:func:`~snakeik.ik.spec.options_from_signature`; this imports a
        ``"module:function"`` path now).
    single : str or callable, optional
        One-target fast path ``f(robot, target (3,), **options) -> IKResult`` with 0-d fields.
    point_extras : iterable of str
        Extras that hold points (..., 3) mm in the base frame, moved to the world frame.
    supports : str or callable, optional
        ``f(robot) -> str | None``: ``None`` where the method can solve ``robot``,
        else the message of the ``ValueError`` that :func:`solve` raises (a complete
        sentence naming the method and the robot).  Default: every robot.
    robots : str, optional
        The supported robots in words (default ``"any robot"``, or "see <supports>").
    tol_mm : float, optional
        Default success tolerance, mm (default: the ``tol_mm`` option's default, if any).
    summary : str, optional
        One-line description (default: the first line of ``function``'s docstring).

    Returns
    -------
    MethodSpec
        The registered spec (also returned by :func:`method_info`).

    Examples
    --------
    >>> import snakeik
    >>> def solve_zero(robot, targets, *, tol_mm: float = 1.0):
    ...     '''Always the zero pose.'''
    ...     return snakeik.solve(robot, targets, method="dls", max_iterations=0, tol_mm=tol_mm)
    >>> spec = snakeik.register_method("zero", solve_zero)
    >>> [opt.name for opt in spec.options], spec.tol_mm
    (['tol_mm'], 1.0)
    """
    if not isinstance(name, str) or not name:
        raise TypeError(f"method name must be a non-empty string, got {name!r}")
    if name in _ALIASES:
        raise ValueError(f"{name!r} is already an alias of method {_ALIASES[name]!r}")
    func = function if callable(function) else load_path(function) if options is None else None
    if options is None:
        assert func is not None
        options = options_from_signature(func)
    opts = tuple(options)
    if tol_mm is None:
        tol_mm = next((o.default for o in opts if o.name == "tol_mm" and isinstance(o.default, float)), None)
    if summary is None:
        doc = (getattr(func, "__doc__", None) or "").strip()
        summary = doc.splitlines()[0] if doc else ""
    spec = MethodSpec(
        name=name,
        function=_path_of(function),
        summary=summary,
        aliases=tuple(aliases),
        options=opts,
        single=None if single is None else _path_of(single),
        point_extras=tuple(point_extras),
        supports=None if supports is None else _path_of(supports),
        robots=robots or ("any robot" if supports is None else f"see {_path_of(supports)}"),
        tol_mm=tol_mm,
    )
    for role, given in (("function", function), ("single", single), ("supports", supports)):
        if callable(given):
            _GIVEN[(name, role)] = given
        else:
            _GIVEN.pop((name, role), None)
    for alias, target in list(_ALIASES.items()):
        if target == name:
            del _ALIASES[alias]
    _SPECS[name] = spec
    for alias in spec.aliases:
        _ALIASES[alias] = name
    _BOUND.clear()
    return spec


def _path_of(obj: str | Callable[..., Any]) -> str:
    if isinstance(obj, str):
        return obj
    return f"{getattr(obj, '__module__', '?')}:{getattr(obj, '__qualname__', repr(obj))}"


# ----------------------------------------------------------------------------- look-up
def methods() -> list[str]:
    """Canonical names of the registered methods, in listing order.

    Returns
    -------
    list of str
        E.g. ``["exact", "paper", "jacobian-transpose", ...]``; :func:`method_info`
        and :func:`specs` give each method's :class:`~snakeik.ik.spec.MethodSpec`.
    """
    return list(_SPECS)


def specs() -> tuple[MethodSpec, ...]:
    """The :class:`~snakeik.ik.spec.MethodSpec` of every registered method, in listing order."""
    return tuple(_SPECS.values())


def method_info(method: str) -> MethodSpec:
    """The :class:`~snakeik.ik.spec.MethodSpec` of ``method`` (an alias is accepted).

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known ones.
    """
    return _SPECS[resolve_method(method)]


def resolve_method(method: str) -> str:
    """Canonical name for ``method`` (aliases resolved), or a ``ValueError`` listing the known names."""
    if not isinstance(method, str):
        raise TypeError(f"method must be a string, got {type(method).__name__}")
    name = _ALIASES.get(method, method)
    if name not in _SPECS:
        known = sorted(set(_SPECS) | set(_ALIASES))
        raise ValueError(f"unknown method {method!r}; known methods: {', '.join(known)}")
    return name


def describe_methods() -> str:
    """Every registered method as text: summary, robots, tolerance and options (for ``--help``)."""
    return "\n\n".join(spec.describe() for spec in _SPECS.values())


def _bind(method: str) -> _Bound:
    """Import the functions of ``method`` (a name or alias) and cache them."""
    name = resolve_method(method)
    bound = _BOUND.get(name)
    if bound is None:
        spec = _SPECS[name]
        func = _load(spec, "function", spec.function)
        assert func is not None
        single = _load(spec, "single", spec.single)
        supports = _load(spec, "supports", spec.supports)
        bound = _BOUND[name] = _Bound(spec, func, single, supports)
    _BOUND[method] = bound
    return bound


def _load(spec: MethodSpec, role: str, path: str | None) -> Callable[..., Any] | None:
    given = _GIVEN.get((spec.name, role))
    if given is not None or path is None:
        return given
    try:
        return load_path(path)
    except (ImportError, AttributeError) as exc:
        raise NotImplementedError(
            f"method {spec.name!r} is registered with {role} {path} but it could not be loaded: {exc}"
        ) from exc


def _raise_unknown_options(spec: MethodSpec, options: Mapping[str, object]) -> None:
    unknown = sorted(set(options) - spec.option_names)
    raise TypeError(
        f"unknown option(s) {unknown} for method {spec.name!r}; valid options: {sorted(spec.option_names)}"
    )


# ----------------------------------------------------------------------------- solve
def solve(robot: Robot, targets: ArrayLike, method: str = "exact", **options: Any) -> IKResult:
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
        Keyword options of the chosen method (:func:`method_info` lists them).
        Options the method's spec marks with a frame (``obstacles``) are taken in
        the world frame; per-target options (``reference``, ``q0``) may have the
        targets' leading shape, ``targets.shape[:-1] + (n,)``.

    Returns
    -------
    IKResult
        Arrays with the targets' leading shape (world frame); one target in gives
        0-d arrays out.

    Raises
    ------
    TypeError
        An option the method does not have (the message lists the valid ones).
    ValueError
        An unknown method, bad targets, or a robot the method cannot solve (the
        message gives the method's reason).

    Examples
    --------
    >>> import snakeik
    >>> robot = snakeik.preset("paper-4link")
    >>> res = snakeik.solve(robot, snakeik.fk(robot, [0.3, -0.2, 0.5, 0.1]))
    >>> bool(res.success)
    True
    """
    robot = check_robot(robot)
    if options and options.get("direction") is not None:
        from snakeik.ik.aim import solve_with_direction  # aiming: position + tool axis (docs/aiming.md)

        return solve_with_direction(robot, targets, method, options)
    bound = _BOUND.get(method) if type(method) is str else None
    if bound is None:
        bound = _bind(method)
    spec = bound.spec
    if options and not spec.option_names.issuperset(options):
        _raise_unknown_options(spec, options)
    last = bound.last
    reason = last[1] if last[0] is robot else bound.reason(robot)
    if reason is not None:
        raise ValueError(reason)
    pts = as_points(targets, "targets")
    single = bound.single if pts.ndim == 1 else None
    if single is not None and robot._base_is_identity:
        return single(robot, pts, **options)
    shape = pts.shape[:-1]
    if options and len(shape) > 1 and spec.per_target:
        options = _flatten_per_target(options, spec.per_target, shape)
    if robot._base_is_identity:
        result = bound.func(robot, pts.reshape(-1, 3), **options)
    else:
        result = _solve_in_base_frame(bound, robot, pts, options)
    return result if result.shape == shape else result.reshape(shape)


def _flatten_per_target(
    options: dict[str, Any], names: tuple[str, ...], shape: tuple[int, ...]
) -> dict[str, Any]:
    """Per-target joint options of shape ``shape + (n,)`` follow the targets to ``(N, n)``."""
    out = dict(options)
    for key in names:
        val = out.get(key)
        if val is None or isinstance(val, str):
            continue
        arr = np.asarray(val)
        if arr.ndim == len(shape) + 1 and arr.shape[:-1] == shape:
            out[key] = arr.reshape(-1, arr.shape[-1])
    return out


def _solve_in_base_frame(
    bound: _Bound, robot: Robot, pts: NDArray[np.float64], options: dict[str, Any]
) -> IKResult:
    """Targets and framed options into the base frame, solve at the origin, results back out."""
    T = robot.base_pose
    local = points_to_base(pts, T)
    framed = bound.spec.framed
    if options and framed:
        options = dict(options)
        for key, frame in framed:
            if options.get(key) is not None:
                options[key] = TO_BASE[frame](options[key], T)
    origin = _at_origin(robot)
    if bound.single is not None and local.ndim == 1:
        result = bound.single(origin, local, **options)
    else:
        result = bound.func(origin, local.reshape(-1, 3), **options)
    return _result_to_world(result, bound.spec.point_extras, T)


def _result_to_world(result: IKResult, point_extras: tuple[str, ...], T: NDArray[np.float64]) -> IKResult:
    """``tip`` and the point extras of a base-frame result in the world frame."""
    extras = {
        key: points_to_world(val, T) if key in point_extras and np.shape(val)[-1:] == (3,) else val
        for key, val in result.extras.items()
    }
    return IKResult(
        q=result.q,
        tip=points_to_world(result.tip, T),
        error_mm=result.error_mm,
        success=result.success,
        status=result.status,
        iterations=result.iterations,
        method=result.method,
        tolerance_mm=result.tolerance_mm,
        extras=extras,
    )


def _at_origin(robot: Robot) -> Robot:
    """``robot.at_origin()`` (cached by the robot itself)."""
    return robot.at_origin()
