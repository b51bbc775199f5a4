"""Compiles the float specializations of the branch templates (:mod:`snakeik.ik.exact.branch`).

A *template* is a function whose first argument ``ops`` supplies the operations that
are spelled differently for numpy arrays and Python floats (``ops.where(c, a, b)``,
``ops.sqrt``, ...; :class:`snakeik.ik.exact.branch.Ops`).  Called with numpy it runs as
written.  For floats, :class:`Specializer` parses its source once and

* rewrites each ``ops.*`` call into the inline float expression (:class:`_ToFloats`),
* replaces each statement ``x, y = template(ops, ...)`` by that template's float body
  (:class:`_Inline`; parameters and locals renamed, no Python call per formula),
* reads each model constant used more than once (``m.a[1]``, ...) into a local once,

and compiles the result; the generated source goes to :mod:`linecache`, so tracebacks
show it.  :meth:`Specializer.inline_templates` does the same to a float function that
calls templates (the single-target path, :mod:`snakeik.ik.exact.scalar`); undecorated,
such a function computes the same through the templates and
:data:`snakeik.ik.exact.branch.MATH`.  Why: on the single-target path a Python call
costs more than most of these formulas (measurements in :mod:`snakeik.ik.exact.branch`).

A template may use arithmetic, ``abs``, comparisons, ``&``/``|`` between conditions,
tuple results, the ``ops`` operations and Python ``if`` on arguments that are never
arrays; it returns only at its end.
"""

from __future__ import annotations

import ast
import builtins
import functools
import inspect
import itertools
import linecache
import math
import textwrap
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar, cast

_F = TypeVar("_F", bound=Callable[..., Any])

#: Plain functions the float forms call, by the names :class:`_ToFloats` gives them.
_FLOAT_HELPERS: dict[str, Any] = {
    "_f_cos": math.cos,
    "_f_sin": math.sin,
    "_f_atan2": math.atan2,
    "_f_sqrt": math.sqrt,
    "_f_copysign": math.copysign,
    "_f_isfinite": math.isfinite,
}

#: ``ops.<name>`` calls that become a call of a plain function for floats.
_FLOAT_CALLS = {
    "cos": "_f_cos",
    "sin": "_f_sin",
    "atan2": "_f_atan2",
    "sqrt": "_f_sqrt",
    "copysign": "_f_copysign",
}


class _ToFloats(ast.NodeTransformer):
    """Rewrites a template's ``ops.*`` calls into inline float expressions.

    ``ops.where(c, a, b)`` -> ``(a if c else b)``; ``ops.nonzero(v)`` ->
    ``(t if (t := v) != 0.0 else 1.0)``; ``ops.sign(v)`` -> ``(-1.0 if v < 0.0 else
    1.0)``; ``ops.clip1(v)`` -> ``(-1.0 if (t := v) < -1.0 else (1.0 if t > 1.0 else
    t))``; ``ops.bad(v)`` -> ``not math.isfinite(v)``; ``ops.cos`` etc. -> ``math.cos``;
    ``ops.maximum(a, b)`` -> ``(tb if (tb := b) > (ta := a) else ta)`` (what ``max(a, b)``
    returns, without a call); ``a & b`` / ``a | b`` (conditions) -> ``a and b`` / ``a or b``.
    """

    def __init__(self) -> None:
        self._names: Iterator[int] = itertools.count()

    def _temp(self) -> str:
        return f"_t{next(self._names)}"

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        self.generic_visit(node)
        if isinstance(node.op, ast.BitAnd):
            return ast.BoolOp(op=ast.And(), values=[node.left, node.right])
        if isinstance(node.op, ast.BitOr):
            return ast.BoolOp(op=ast.Or(), values=[node.left, node.right])
        return node

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        f = node.func
        if not (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "ops"):
            return node
        args, name = node.args, f.attr
        if name == "maximum":  # max(a, b) without the call: b if b > a else a
            ta, tb = self._temp(), self._temp()
            test = ast.Compare(
                left=ast.NamedExpr(target=ast.Name(tb, ast.Store()), value=args[1]),
                ops=[ast.Gt()],
                comparators=[ast.NamedExpr(target=ast.Name(ta, ast.Store()), value=args[0])],
            )
            return ast.IfExp(test=test, body=_load(tb), orelse=_load(ta))
        if name in _FLOAT_CALLS:
            return ast.Call(func=ast.Name(_FLOAT_CALLS[name], ast.Load()), args=args, keywords=[])
        if name == "where":
            return ast.IfExp(test=args[0], body=args[1], orelse=args[2])
        if name == "sign":
            return ast.IfExp(test=_cmp(args[0], ast.Lt(), 0.0), body=_num(-1.0), orelse=_num(1.0))
        if name == "bad":
            call = ast.Call(func=ast.Name("_f_isfinite", ast.Load()), args=args, keywords=[])
            return ast.UnaryOp(op=ast.Not(), operand=call)
        t = self._temp()
        bound = ast.NamedExpr(target=ast.Name(t, ast.Store()), value=args[0])
        if name == "nonzero":
            return ast.IfExp(test=_cmp(bound, ast.NotEq(), 0.0), body=_load(t), orelse=_num(1.0))
        if name == "clip1":
            upper = ast.IfExp(test=_cmp(_load(t), ast.Gt(), 1.0), body=_num(1.0), orelse=_load(t))
            return ast.IfExp(test=_cmp(bound, ast.Lt(), -1.0), body=_num(-1.0), orelse=upper)
        raise ValueError(f"no float form for ops.{name}")


def _num(v: float) -> ast.expr:
    return ast.UnaryOp(op=ast.USub(), operand=ast.Constant(-v)) if v < 0 else ast.Constant(v)


def _load(name: str) -> ast.Name:
    return ast.Name(name, ast.Load())


def _cmp(left: ast.expr, op: ast.cmpop, v: float) -> ast.Compare:
    return ast.Compare(left=left, ops=[op], comparators=[_num(v)])


class _Inline(ast.NodeTransformer):
    """Replaces ``x = template(ops, ...)`` statements by the (float) body of that template.

    The callee's parameters and locals get a unique prefix; a parameter passed a plain
    name that the callee never assigns becomes that name.  Templates end in their only
    ``return``, which becomes the assignment.  Saves a Python call per use, which on the
    single-target path costs more than most of these formulas.
    """

    def __init__(self, bodies: dict[str, _Body]) -> None:
        self._bodies = bodies
        self._count: Iterator[int] = itertools.count()
        #: the names of the bodies written in
        self.inlined: set[str] = set()

    def visit_Assign(self, node: ast.Assign) -> ast.AST | list[ast.stmt]:
        call = node.value
        if not (
            isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id in self._bodies
        ):
            return node
        callee = self._bodies[call.func.id]
        self.inlined.add(call.func.id)
        prefix = f"_i{next(self._count)}_"
        rename = {name: prefix + name for name in callee.stored | set(callee.params)}
        setup: list[ast.stmt] = []
        for name, arg in zip(callee.params, call.args, strict=True):
            if isinstance(arg, ast.Name) and name not in callee.stored:
                rename[name] = arg.id
            else:
                setup.append(ast.Assign(targets=[ast.Name(rename[name], ast.Store())], value=arg))
        _direct(node.targets[0], callee, rename)
        body = [_copy(stmt, rename) for stmt in callee.body]
        last = body[-1]
        assert isinstance(last, ast.Return) and last.value is not None
        return setup + body[:-1] + _assign(node.targets, last.value)


@dataclass(frozen=True)
class _Body:
    """A float function ready to be written into callers (:class:`_Inline`)."""

    tree: ast.FunctionDef  # the float form, docstring included
    body: list[ast.stmt]  # its statements without the docstring, ending in the only return
    params: list[str]
    stored: frozenset[str]  # names it assigns
    names: frozenset[str]  # every name it reads or assigns
    needs: dict[str, Any]  # the globals it reads (name -> object), those of inlined bodies included

    @classmethod
    def of(cls, tree: ast.FunctionDef, needs: dict[str, Any]) -> _Body:
        body = tree.body
        if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]  # the docstring
        last = body[-1]
        if not (isinstance(last, ast.Return) and last.value is not None) or any(
            isinstance(r, ast.Return) for stmt in body[:-1] for r in ast.walk(stmt)
        ):
            raise ValueError(f"{tree.name} must return once, at its end, to be written into callers")
        names = [n for n in ast.walk(tree) if isinstance(n, ast.Name)]
        stored = frozenset(n.id for n in names if isinstance(n.ctx, ast.Store))
        params = [a.arg for a in tree.args.args]
        return cls(tree, body, params, stored, frozenset(n.id for n in names), needs)


def _copy(node: Any, names: dict[str, str]) -> Any:
    """A copy of the syntax tree ``node`` with its names renamed by ``names`` (much faster than
    ``copy.deepcopy``)."""
    if isinstance(node, ast.Name):
        return ast.Name(names.get(node.id, node.id), node.ctx)
    if isinstance(node, list):
        return [_copy(v, names) for v in node]
    if not isinstance(node, ast.AST) or not node._fields:
        return node  # constants, strings, and the shared Load/Store context objects
    new = node.__class__()
    for field in node._fields:
        setattr(new, field, _copy(getattr(node, field, None), names))
    return new


def _assign(targets: list[ast.expr], value: ast.expr) -> list[ast.stmt]:
    """``a, b = x, y`` as ``a = x; b = y`` where no value reads a name assigned before it
    (saves building and unpacking a tuple), else the one tuple assignment."""
    (target,) = targets
    if isinstance(target, ast.Tuple) and isinstance(value, ast.Tuple) and len(target.elts) == len(value.elts):
        pairs = [
            (t, v)
            for t, v in zip(target.elts, value.elts, strict=True)
            if not (isinstance(t, ast.Name) and isinstance(v, ast.Name) and t.id == v.id)  # x = x
        ]
        names = [t.id if isinstance(t, ast.Name) else None for t, _ in pairs]
        reads = [{n.id for n in ast.walk(v) if isinstance(n, ast.Name)} for _, v in pairs]
        if None not in names and not any(names[i] in r for k, r in enumerate(reads) for i in range(k)):
            return [ast.Assign(targets=[t], value=v) for t, v in pairs]
    elif isinstance(target, ast.Name) and isinstance(value, ast.Name) and target.id == value.id:
        return []
    return [ast.Assign(targets=targets, value=value)]


def _direct(target: ast.expr, callee: _Body, rename: dict[str, str]) -> None:
    """Where the callee returns one of its locals into a plain name, let the local be that
    name (no copy; updates ``rename``), unless the callee reads that name (through a parameter)."""
    last = callee.body[-1]
    assert isinstance(last, ast.Return) and last.value is not None
    rets = last.value.elts if isinstance(last.value, ast.Tuple) else [last.value]
    targets = target.elts if isinstance(target, ast.Tuple) else [target]
    if len(rets) != len(targets):
        return
    local = callee.stored - set(callee.params)
    read = {rename.get(n, n) for n in callee.names}
    names = [t.id for t in targets if isinstance(t, ast.Name)]
    for r, t in zip(rets, targets, strict=True):
        if not (isinstance(r, ast.Name) and r.id in local and isinstance(t, ast.Name)):
            continue
        once = sum(isinstance(o, ast.Name) and o.id == r.id for o in rets) == 1
        if once and names.count(t.id) == 1 and t.id not in read and t.id != "_":
            rename[r.id] = t.id


def _float_tree(fn: Callable[..., Any], bodies: dict[str, _Body]) -> tuple[ast.FunctionDef, set[str]]:
    """The source of ``fn`` for floats: ``ops.*`` rewritten, calls of ``bodies`` inlined, no
    decorators or annotations; and the names of the bodies inlined."""
    fdef = ast.parse(textwrap.dedent(inspect.getsource(fn))).body[0]
    assert isinstance(fdef, ast.FunctionDef)
    fdef.decorator_list = []
    fdef.returns = None
    for a in fdef.args.args + fdef.args.kwonlyargs:
        a.annotation = None
    inline = _Inline(bodies)
    fdef = inline.visit(_ToFloats().visit(fdef))
    left = [n for n in ast.walk(fdef) if isinstance(n, ast.Attribute) and getattr(n.value, "id", "") == "ops"]
    if left:
        raise ValueError(f"{fn.__name__}: ops.{left[0].attr} is not rewritten for floats")
    return fdef, inline.inlined


def _model_key(node: ast.AST) -> tuple[str, int | None] | None:
    """``("a", 1)`` for ``m.a[1]``, ``("L", None)`` for ``m.L``; None for anything else."""
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "m":
        return node.attr, None
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
        key = _model_key(node.value)
        if key is not None and key[1] is None and isinstance(node.slice.value, int):
            return key[0], node.slice.value
    return None


class _ModelLoads(ast.NodeTransformer):
    def __init__(self, names: dict[tuple[str, int | None], str]) -> None:
        self._names = names

    def visit_Subscript(self, node: ast.Subscript) -> ast.AST:
        key = _model_key(node)
        return _load(self._names[key]) if key in self._names else self.generic_visit(node)

    def visit_Attribute(self, node: ast.Attribute) -> ast.AST:
        key = _model_key(node)
        return _load(self._names[key]) if key in self._names else self.generic_visit(node)


def _unconditional_nodes(body: list[ast.stmt]) -> Iterator[ast.AST]:
    """The nodes of ``body`` outside the branches of its ``if`` statements (their tests included)."""
    for stmt in body:
        if isinstance(stmt, ast.If):
            yield from ast.walk(stmt.test)
        elif isinstance(stmt, (ast.For, ast.While)):
            yield from ast.walk(stmt.target if isinstance(stmt, ast.For) else stmt.test)
            if isinstance(stmt, ast.For):
                yield from ast.walk(stmt.iter)
            yield from _unconditional_nodes(stmt.body)
        else:
            yield from ast.walk(stmt)


def _hoist_model_constants(fdef: ast.FunctionDef) -> ast.FunctionDef:
    """Read each constant of the model ``m`` (``m.a[1]``, ``m.L``, ...) that the code outside ``if``
    branches uses more than once into a local at the top of ``fdef`` (the model is frozen and ``m``
    is never assigned); uses inside the branches read the local too."""
    if "m" not in [a.arg for a in fdef.args.args] or any(
        isinstance(n, ast.Name) and n.id == "m" and isinstance(n.ctx, ast.Store) for n in ast.walk(fdef)
    ):
        return fdef
    count: dict[tuple[str, int | None], int] = {}
    for n in _unconditional_nodes(fdef.body):
        key = _model_key(n)
        if key is not None:
            count[key] = count.get(key, 0) + 1
    # ast.walk also meets the m.a inside each m.a[k]: count m.a only where it is read on its own
    for (attr, k), c in list(count.items()):
        if k is not None:
            count[(attr, None)] -= c
    names = {k: f"_m_{k[0]}" + ("" if k[1] is None else f"{k[1]}") for k, c in count.items() if c > 1}
    if not names:
        return fdef
    body = _ModelLoads(names).visit(fdef).body
    doc = 1 if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) else 0
    loads: list[ast.stmt] = []
    for (attr, k), name in sorted(names.items(), key=lambda kv: kv[1]):
        value: ast.expr = ast.Attribute(value=_load("m"), attr=attr, ctx=ast.Load())
        if k is not None:
            value = ast.Subscript(value=value, slice=ast.Constant(k), ctx=ast.Load())
        loads.append(ast.Assign(targets=[ast.Name(name, ast.Store())], value=value))
    fdef.body = body[:doc] + loads + body[doc:]
    return fdef


def _compile(fdef: ast.FunctionDef, fn: Callable[..., Any], ns: dict[str, Any]) -> Callable[..., Any]:
    """Compile ``fdef`` into ``ns``; its source text goes to :mod:`linecache`, so that
    tracebacks and ``inspect.getsource`` show the generated code."""
    fdef = _hoist_model_constants(_copy(fdef, {}))
    text = ast.unparse(ast.fix_missing_locations(ast.Module(body=[fdef], type_ignores=[]))) + "\n"
    filename = f"<{fn.__module__}.{fn.__name__} for floats>"
    linecache.cache[filename] = (len(text), None, text.splitlines(keepends=True), filename)
    exec(compile(text, filename, "exec"), ns)
    out: Callable[..., Any] = ns[fdef.name]
    out.__doc__ = fn.__doc__
    return out


def _globals_of(fdef: ast.FunctionDef) -> set[str]:
    """Names ``fdef`` reads that are not its parameters or locals (globals and builtins)."""
    local = {a.arg for a in fdef.args.args + fdef.args.kwonlyargs} | {
        n.id for n in ast.walk(fdef) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)
    }
    return {n.id for n in ast.walk(fdef) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)} - local


def _has_source(fn: Callable[..., Any]) -> bool:
    try:
        inspect.getsource(fn)
    except (OSError, TypeError):
        return False
    return True


class Specializer:
    """Float versions of a set of templates, and the decorators that inline them.

    Parameters
    ----------
    templates : sequence of callable
        The templates, each after the ones it calls.
    namespace : dict
        The globals of the templates' module (the float versions run in a copy of it).

    Notes
    -----
    Where the source of the templates cannot be read (an installation without ``.py``
    files), nothing is compiled: the float versions are the templates themselves and
    the decorators return their function unchanged -- the same results through
    :data:`snakeik.ik.exact.branch.MATH`, only slower.
    """

    def __init__(self, templates: tuple[Callable[..., Any], ...], namespace: dict[str, Any]) -> None:
        self._bodies: dict[str, _Body] = {}
        self._templates = {fn.__name__: fn for fn in templates}
        self._floats: dict[str, Callable[..., Any]] = {}
        self._namespace = {**namespace, **_FLOAT_HELPERS}
        self.compiled = _has_source(templates[0])
        #: functions to parse (templates, then inlinables in the order declared), done on first use
        self._pending: list[tuple[Callable[..., Any], dict[str, Any]]] = [
            (fn, self._namespace) for fn in templates
        ]

    def _ready(self) -> None:
        """Parse every template and inlinable declared so far (once: it costs tens of ms)."""
        while self._pending:
            fn, ns = self._pending.pop(0)
            self._add(fn, ns)

    def _add(self, fn: Callable[..., Any], ns: dict[str, Any]) -> None:
        if fn.__name__ in self._bodies:
            raise ValueError(f"{fn.__name__} is already a template or inlinable")
        tree, inlined = _float_tree(fn, self._bodies)
        needs: dict[str, Any] = {}
        for callee in inlined:  # what the inlined bodies read, from their own modules
            needs.update(self._bodies[callee].needs)
        for name in _globals_of(tree) - needs.keys():
            if name in ns:
                needs[name] = ns[name]
            elif not hasattr(builtins, name):
                raise NameError(f"{fn.__name__} reads {name}, which its module does not define")
        self._bodies[fn.__name__] = _Body.of(tree, needs)

    def float_version(self, template: _F) -> _F:
        """The compiled float version of ``template`` (compiled on first use).

        Parameters
        ----------
        template : callable
            One of the templates given to the constructor.

        Returns
        -------
        callable
            Its float version: same name, signature (``ops`` is ignored) and docstring.
        """
        name = template.__name__
        if not self.compiled:
            return cast(_F, self._templates[name])
        if name not in self._floats:
            self._ready()
            self._floats[name] = _compile(self._bodies[name].tree, template, dict(self._namespace))
        return cast(_F, self._floats[name])

    def inlinable(self, fn: _F) -> _F:
        """Decorator: let :meth:`inline_templates` write ``fn``'s body into its callers too.

        For small float helpers of the single-target path.

        Parameters
        ----------
        fn : callable
            A module-level function that ends in its only ``return``; its name must not
            be a template's or another inlinable's.

        Returns
        -------
        callable
            ``fn`` unchanged (it stays callable).
        """
        if self.compiled:
            self._pending.append((fn, {**fn.__globals__, **_FLOAT_HELPERS}))
        return fn

    def inline_templates(self, fn: _F) -> _F:
        """Decorator: ``fn`` compiled with the float bodies of the templates it calls written in.

        ``fn`` is ordinary Python on floats that calls templates (and inlinables) as
        statements ``x, y = template(MATH, ...)``; each such statement is replaced by the
        float body.  The globals those bodies read (``_f_cos``, constants, ...) are added to
        ``fn``'s module under their names; a different object there under such a name is
        an error.  The work is done on the first call (importing costs nothing): that call
        compiles ``fn`` and rebinds its module-level name to the compiled function.

        Parameters
        ----------
        fn : callable
            A module-level function.

        Returns
        -------
        callable
            The float version (compiled on its first call), same name, signature and
            docstring; its ``__wrapped__`` is ``fn`` (``inspect.getsource`` shows the
            written form).
        """
        if not self.compiled:
            return fn

        @functools.wraps(fn)
        def first_call(*args: Any, **kwargs: Any) -> Any:
            compiled = self.compile_now(fn)
            fn.__globals__[fn.__name__] = compiled  # later calls go straight to it
            return compiled(*args, **kwargs)

        return cast(_F, first_call)

    def compile_now(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        """The work of :meth:`inline_templates` for ``fn``, now.

        Parameters
        ----------
        fn : callable
            A module-level function (the written form).

        Returns
        -------
        callable
            The compiled float version; its ``__wrapped__`` is ``fn``.
        """
        self._ready()
        ns = fn.__globals__
        tree, inlined = _float_tree(fn, self._bodies)
        for callee in inlined:
            for name, value in self._bodies[callee].needs.items():
                if ns.setdefault(name, value) is not value:
                    raise ValueError(f"{fn.__module__}.{name} is not the {name} that {callee} reads")
        for name, value in _FLOAT_HELPERS.items():
            ns.setdefault(name, value)
        out = _compile(tree, fn, ns)
        out.__wrapped__ = fn  # type: ignore[attr-defined]
        return out
