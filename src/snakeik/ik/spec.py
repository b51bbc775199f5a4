"""What the registry knows about an IK method: :class:`MethodSpec` and :class:`OptionSpec`.

A method is described by data, not by branches in the dispatcher: its names, its
keyword options (with kind, default and a one-line doc), which of them carry one
joint vector per target or live in a frame, which extras are points, which robots
it supports and its default success tolerance.  :func:`snakeik.solve` validates
and transforms options using only these fields.

Functions are named by ``"module:function"`` paths and imported on first use, so a
spec costs nothing to declare (see :mod:`snakeik.ik.catalogue`).
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

__all__ = ["FRAMES", "MethodSpec", "OptionSpec", "load_path", "options_from_signature"]

#: Frames an option may be given in, besides none (a plain value): ``"obstacles"`` is a
#: Spheres-like value in the world frame, handed to the method in the robot's base frame;
#: ``"points"`` is an array of points ``(..., 3)`` mm, moved the same way.
FRAMES = ("obstacles", "points")

Frame = Literal["obstacles", "points"]


@dataclass(frozen=True)
class OptionSpec:
    """One keyword option of an IK method.

    Attributes
    ----------
    name : str
        Keyword name, as passed to :func:`snakeik.solve`.
    kind : str
        Human-readable type, e.g. ``"float"``, ``"int | None"``, ``"{'eq4', 'eq17'}"``,
        ``"array (..., n) rad"`` (documentation only; the method checks values).
    default : object
        Default value (the method's own; shown in listings).
    doc : str
        One-line description, with units.
    per_target : bool
        The value may hold one joint vector per target, shape ``batch + (n,)``:
        :func:`snakeik.solve` flattens it with the targets to ``(N, n)``.
    frame : {"obstacles", "points"} or None
        The value is geometry in the world frame that :func:`snakeik.solve` moves
        into the robot's base frame (see :data:`FRAMES`); ``None``: a plain value.
    """

    name: str
    kind: str = "object"
    default: object = None
    doc: str = ""
    per_target: bool = False
    frame: Frame | None = None

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"option name must be a Python identifier, got {self.name!r}")
        if self.frame is not None and self.frame not in FRAMES:
            raise ValueError(
                f"option {self.name!r}: frame must be one of {FRAMES} or None, got {self.frame!r}"
            )

    def describe(self) -> str:
        """``name (kind, default ...): doc`` (one line)."""
        return f"{self.name} ({self.kind}, default {self.default!r}): {self.doc}".rstrip(": ")


@dataclass(frozen=True)
class MethodSpec:
    """Everything :func:`snakeik.solve` needs to know about one IK method.

    Attributes
    ----------
    name : str
        Canonical name (``method=`` of :func:`snakeik.solve`).
    function : str
        ``"module:function"`` of the batch solver ``f(robot, targets (N, 3), **options)
        -> IKResult``; the robot is at its origin and the targets in its base frame.
    summary : str
        One-line description.
    aliases : tuple of str
        Other names accepted for ``name``.
    options : tuple of OptionSpec
        The keyword options; any other name raises ``TypeError`` in :func:`snakeik.solve`.
    single : str or None
        ``"module:function"`` of a one-target fast path ``f(robot, target (3,),
        **options) -> IKResult`` with 0-d fields, or ``None``.
    point_extras : tuple of str
        Names of ``IKResult.extras`` that hold points ``(..., 3)`` mm in the base
        frame; :func:`snakeik.solve` moves them into the world frame.
    supports : str or None
        ``"module:function"`` of ``f(robot) -> str | None``: ``None`` where the method
        can solve ``robot``, else the reason it cannot: a complete message naming the
        method and the robot, raised as ``ValueError`` by :func:`snakeik.solve`.
        ``None``: any robot.
    robots : str
        The robots it supports, in words (for listings).
    tol_mm : float or None
        Default success tolerance on the tip error, mm (the ``tol_mm`` option's default).
    """

    name: str
    function: str
    summary: str = ""
    aliases: tuple[str, ...] = ()
    options: tuple[OptionSpec, ...] = ()
    single: str | None = None
    point_extras: tuple[str, ...] = ()
    supports: str | None = None
    robots: str = "any robot"
    tol_mm: float | None = None
    # derived once, so that the dispatcher's checks are set operations
    option_names: frozenset[str] = field(init=False, repr=False, compare=False)
    per_target: tuple[str, ...] = field(init=False, repr=False, compare=False)
    framed: tuple[tuple[str, Frame], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for path in (self.function, self.single, self.supports):
            if path is not None and path.count(":") != 1:
                raise ValueError(f"method {self.name!r}: {path!r} is not a 'module:function' path")
        names = [o.name for o in self.options]
        if len(set(names)) != len(names):
            raise ValueError(f"method {self.name!r}: duplicate option names in {names}")
        object.__setattr__(self, "aliases", tuple(self.aliases))
        object.__setattr__(self, "options", tuple(self.options))
        object.__setattr__(self, "point_extras", tuple(self.point_extras))
        object.__setattr__(self, "option_names", frozenset(names))
        object.__setattr__(self, "per_target", tuple(o.name for o in self.options if o.per_target))
        object.__setattr__(
            self, "framed", tuple((o.name, o.frame) for o in self.options if o.frame is not None)
        )

    @property
    def takes_obstacles(self) -> bool:
        """Whether the method has an ``obstacles``-frame option (spheres to avoid)."""
        return any(frame == "obstacles" for _, frame in self.framed)

    def option(self, name: str) -> OptionSpec:
        """The :class:`OptionSpec` called ``name``; ``KeyError`` naming the valid ones."""
        for opt in self.options:
            if opt.name == name:
                return opt
        raise KeyError(f"method {self.name!r} has no option {name!r}; options: {sorted(self.option_names)}")

    def describe(self) -> str:
        """Multi-line text: name, aliases, summary, robots, tolerance, one line per option."""
        head = self.name + (f" (alias {', '.join(self.aliases)})" if self.aliases else "")
        lines = [f"{head}: {self.summary}", f"    robots: {self.robots}"]
        if self.tol_mm is not None:
            lines.append(f"    success tolerance: {self.tol_mm:g} mm")
        lines += [f"    {opt.describe()}" for opt in self.options]
        return "\n".join(lines)


def load_path(path: str) -> Callable[..., object]:
    """Import ``"module:function"`` and return the function (``AttributeError``/``ImportError`` propagate)."""
    module, _, attr = path.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    if not callable(obj):
        raise TypeError(f"{path} is not callable")
    return obj


_PARAM_LINE = re.compile(r"^(\s*)([A-Za-z_][\w, ]*?)\s*:\s*(.*)$")


def _numpydoc_params(doc: str | None) -> dict[str, tuple[str, str]]:
    """``{name: (type, first description line)}`` from a numpydoc Parameters section."""
    if not doc:
        return {}
    import inspect  # only for run-time registration; keeps `import snakeik` cheap

    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, tuple[str, str]] = {}
    try:
        start = next(
            i
            for i, ln in enumerate(lines[:-1])
            if ln.strip() == "Parameters" and set(lines[i + 1].strip()) == {"-"}
        )
    except StopIteration:
        return out
    current: list[str] = []
    for i in range(start + 2, len(lines)):
        line = lines[i]
        if i + 1 < len(lines) and line.strip() and set(lines[i + 1].strip()) == {"-"}:
            break  # the next section
        match = _PARAM_LINE.match(line)
        if match and not match.group(1):
            current = [n.strip() for n in match.group(2).split(",")]
            for n in current:
                out[n] = (match.group(3).strip(), "")
        elif line.strip() and current:
            for n in current:
                kind, text = out[n]
                if not text:
                    out[n] = (kind, line.strip())
    return out


def options_from_signature(func: Callable[..., object]) -> tuple[OptionSpec, ...]:
    """Options of a method function: its keyword-only parameters.

    Parameters
    ----------
    func : callable
        ``f(robot, targets, *, option=default, ...)``.

    Returns
    -------
    tuple of OptionSpec
        One per keyword-only parameter, in order: default from the signature, kind
        from the numpydoc ``Parameters`` entry or else the annotation, doc from the
        first description line.  ``per_target`` and ``frame`` are off; pass
        :class:`OptionSpec` objects to :func:`snakeik.register_method` to set them.
    """
    import inspect  # only for run-time registration; keeps `import snakeik` cheap

    params = inspect.signature(func).parameters.values()
    docs = _numpydoc_params(inspect.getdoc(func))
    out = []
    for p in params:
        if p.kind is not inspect.Parameter.KEYWORD_ONLY:
            continue
        default = None if p.default is inspect.Parameter.empty else p.default
        kind, text = docs.get(p.name, ("", ""))
        if not kind and p.annotation is not inspect.Parameter.empty:
            ann = p.annotation
            kind = ann if isinstance(ann, str) else getattr(ann, "__name__", str(ann))
        out.append(OptionSpec(p.name, kind or "object", default, text))
    return tuple(out)
