"""The method registry: specs as data, validation from the spec alone, run-time registration."""

from __future__ import annotations

import inspect
import math
import subprocess
import sys

import numpy as np
import pytest

import snakeik
from snakeik import IKResult, Status, solve
from snakeik.cli import main
from snakeik.ik.catalogue import BUILTIN
from snakeik.ik.registry import describe_methods, method_info, register_method, specs
from snakeik.ik.spec import MethodSpec, OptionSpec, load_path, options_from_signature

P2 = snakeik.preset("paper-2link")
P4 = snakeik.preset("paper-4link")


@pytest.fixture(autouse=True)
def _restore_registry():
    # methods registered by a test here stay out of other test files (the viewer lists every method)
    from snakeik.ik import registry

    saved = [(d, dict(d)) for d in (registry._SPECS, registry._ALIASES, registry._GIVEN, registry._BOUND)]
    yield
    for d, copy in saved:
        d.clear()
        d.update(copy)


def _moved(robot: snakeik.Robot) -> snakeik.Robot:
    """``robot`` on a rotated and shifted base, with an insertion."""
    T = np.eye(4)
    c, s = math.cos(0.7), math.sin(0.7)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T[:3, 3] = [5.0, -3.0, 2.0]
    return robot.with_base(T).with_insertion(7.0)


# ----------------------------------------------------------------------------- the catalogue
def test_methods_lists_canonical_names_in_catalogue_order():
    names = snakeik.methods()
    assert names[: len(BUILTIN)] == [s.name for s in BUILTIN]
    assert names[:2] == ["exact", "paper"]
    assert [s.name for s in specs()] == names


@pytest.mark.parametrize("spec", BUILTIN, ids=lambda s: s.name)
def test_catalogue_matches_the_function_signature(spec):
    """Every declared option is a keyword-only parameter with the declared default, and vice versa."""
    params = {
        p.name: p.default
        for p in inspect.signature(load_path(spec.function)).parameters.values()
        if p.kind is inspect.Parameter.KEYWORD_ONLY and not p.name.startswith("_")
    }
    assert {o.name: o.default for o in spec.options} == params
    assert spec.tol_mm == params["tol_mm"]
    assert all(o.doc and o.kind for o in spec.options)


def test_catalogue_imports_no_solver():
    code = (
        "import sys, snakeik\n"
        "snakeik.methods(); snakeik.ik.registry.describe_methods()\n"
        "bad = [m for m in sys.modules if m.startswith(('snakeik.ik.exact', 'snakeik.ik.virtual_points',"
        " 'snakeik.ik.iterative.driver'))]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_method_info_and_alias():
    spec = method_info("virtual-points")
    assert spec.name == "paper" and "virtual-points" in spec.aliases
    assert spec.tol_mm == 1.0 and not spec.takes_obstacles
    assert method_info("exact").takes_obstacles
    assert method_info("exact").option("reference").per_target
    with pytest.raises(KeyError, match=r"no option 'refrence'; options: \['bounded', 'criterion'"):
        method_info("exact").option("refrence")


def test_spec_rejects_bad_declarations():
    with pytest.raises(ValueError, match="not a 'module:function' path"):
        MethodSpec("x", "no_colon")
    with pytest.raises(ValueError, match="duplicate option names"):
        MethodSpec("x", "m:f", options=(OptionSpec("a"), OptionSpec("a")))
    with pytest.raises(ValueError, match="frame must be one of"):
        OptionSpec("a", frame="tool")  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- validation messages
@pytest.mark.parametrize("method", ["exakt", "Paper"])
def test_unknown_method_names_the_valid_ones(method):
    with pytest.raises(ValueError, match=rf"unknown method '{method}'; known methods: .*ccd.*exact.*paper"):
        solve(P4, [50.0, 20.0, 5.0], method=method)


@pytest.mark.parametrize("spec", BUILTIN, ids=lambda s: s.name)
def test_unknown_option_names_the_valid_ones(spec):
    valid = sorted(spec.option_names)
    with pytest.raises(TypeError, match=rf"unknown option\(s\) \['tol'\] for method '{spec.name}'") as info:
        solve(P4, [50.0, 20.0, 5.0], method=spec.name, tol=1.0)
    assert str(valid) in str(info.value)


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_unsupported_robot_raises_the_spec_reason(method):
    spec = method_info(method)
    if spec.supports is None or not _has(spec.supports):
        pytest.skip(f"{spec.supports} not written yet")
    # an odd chain: both methods solve 2m-link modules (m >= 1), never 3 links
    robot = snakeik.Robot(a=[11, 53.12, 11], alpha=[-np.pi / 2, np.pi / 2, 0.0])
    reason = load_path(spec.supports)(robot)
    assert isinstance(reason, str) and "has 3 links" in reason
    assert load_path(spec.supports)(P4) is None
    with pytest.raises(ValueError) as info:
        solve(robot, [50.0, 20.0, 5.0], method=method)
    assert str(info.value) == reason


def _has(path: str) -> bool:
    try:
        load_path(path)
    except (ImportError, AttributeError):
        return False
    return True


def test_iterative_methods_take_any_robot():
    robot = snakeik.preset("snake-3module")
    q = np.full(robot.n, 0.05)
    res = solve(robot, snakeik.fk(robot, q), method="dls", q0=q)
    assert bool(res.success)


# ----------------------------------------------------------------------------- run-time registration
def _zero_pose(robot, targets, *, scale: float = 1.0, tol_mm: float = 0.5, mode="a"):
    """Zero pose for every target (a test stand-in).

    Parameters
    ----------
    scale : float
        Factor on the reported error.
    tol_mm : float
        Success threshold, mm.
    mode : {"a", "b"}
        Unused switch.
    """
    n = targets.shape[0]
    q = np.zeros((n, robot.n))
    tip = snakeik.fk(robot, q)
    err = np.linalg.norm(tip - targets, axis=-1) * scale
    return IKResult(
        q=q,
        tip=tip,
        error_mm=err,
        success=err <= tol_mm,
        status=np.where(err <= tol_mm, Status.REACHED, Status.APPROXIMATE).astype(np.int8),
        iterations=np.ones(n, int),
        method="zero-pose",
        tolerance_mm=tol_mm,
        extras={"target_point": targets.copy()},
    )


def test_third_party_method_gets_options_from_its_signature(capsys):
    spec = register_method("zero-pose", _zero_pose, aliases=("zp",), point_extras=("target_point",))
    assert spec == method_info("zp")
    assert [o.name for o in spec.options] == ["scale", "tol_mm", "mode"]
    assert spec.option("scale") == OptionSpec("scale", "float", 1.0, "Factor on the reported error.")
    assert spec.option("mode").kind == '{"a", "b"}' and spec.option("mode").default == "a"
    assert spec.tol_mm == 0.5 and spec.summary == "Zero pose for every target (a test stand-in)."
    assert "zero-pose" in snakeik.methods()
    assert "zero-pose (alias zp): Zero pose" in describe_methods()
    with pytest.raises(TypeError, match=r"unknown option\(s\) \['scael'\] for method 'zero-pose'"):
        solve(P2, [1.0, 2.0, 3.0], method="zp", scael=2.0)
    res = solve(P2, [[1.0, 2.0, 3.0]], method="zp", scale=2.0)
    assert res.method == "zero-pose" and res.shape == (1,)
    # the help of `snakeik ik` lists it too, with its options
    with pytest.raises(SystemExit) as info:
        main(["ik", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert (
        "zero-pose (alias zp): Zero pose" in out
        and "tol_mm (float, default 0.5): Success threshold, mm." in out
    )


def test_third_party_method_in_help(capsys):
    register_method("zero-pose-2", _zero_pose)
    assert main(["ik", "--list-methods"]) == 0
    out = capsys.readouterr().out
    assert "zero-pose-2: Zero pose" in out and "scale (float, default 1.0): Factor" in out


def test_third_party_supports_and_declared_options():
    def refuse_long(robot):
        return (
            None if robot.n <= 2 else f"method 'two-only' takes 2 links; robot {robot.name!r} has {robot.n}"
        )

    spec = register_method(
        "two-only",
        _zero_pose,
        options=(OptionSpec("scale", "float", 1.0, "factor"),),
        supports=refuse_long,
        robots="2-link chains",
    )
    assert spec.option_names == {"scale"} and spec.robots == "2-link chains"
    with pytest.raises(TypeError, match=r"valid options: \['scale'\]"):
        solve(P2, [1.0, 2.0, 3.0], method="two-only", tol_mm=1.0)
    with pytest.raises(ValueError, match="method 'two-only' takes 2 links; robot 'paper-4link' has 4"):
        solve(P4, [1.0, 2.0, 3.0], method="two-only")
    assert solve(P2, [1.0, 2.0, 3.0], method="two-only").shape == ()


def test_name_taken_by_an_alias_is_refused():
    with pytest.raises(ValueError, match="already an alias of method 'paper'"):
        register_method("virtual-points", _zero_pose)


def test_options_from_signature_reads_annotations_without_docs():
    def f(robot, targets, *, k: int = 3, flag=False):
        return None

    opts = options_from_signature(f)
    assert [(o.name, o.kind, o.default) for o in opts] == [("k", "int", 3), ("flag", "object", False)]


# ----------------------------------------------------------------------------- shapes and frames
@pytest.mark.parametrize("shape", [(), (5,), (2, 3), (2, 1, 2)])
@pytest.mark.parametrize("spec", [s for s in BUILTIN if s.per_target], ids=lambda s: s.name)
def test_per_target_options_follow_nd_batches(spec, shape):
    """A per-target joint option of shape batch + (n,) is matched to the targets element by element."""
    rng = np.random.default_rng(len(shape))
    q = rng.uniform(-0.6, 0.6, (*shape, 4))
    targets = snakeik.fk(P4, q)
    (key,) = spec.per_target
    res = solve(P4, targets, method=spec.name, **{key: q})
    assert res.q.shape == (*shape, 4) and res.error_mm.shape == shape
    np.testing.assert_allclose(res.q, q, atol=1e-9)  # started at / closest to its own answer
    flat = solve(P4, targets.reshape(-1, 3), method=spec.name, **{key: q.reshape(-1, 4)})
    np.testing.assert_allclose(res.q.reshape(-1, 4), flat.q, atol=1e-12)


@pytest.mark.parametrize("spec", [s for s in BUILTIN if s.point_extras], ids=lambda s: s.name)
@pytest.mark.parametrize("robot", [P2, P4], ids=["2link", "4link"])
def test_point_extras_follow_the_base_pose(spec, robot):
    """Each declared point extra of a moved robot is the unmoved robot's, mapped to the world."""
    moved = _moved(robot)
    q = np.array([0.3, -0.2, 0.5, 0.1][: robot.n])
    target_local = snakeik.fk(robot, q)
    T = moved.base_pose
    target_world = target_local @ T[:3, :3].T + T[:3, 3]
    here = solve(robot, target_local, method=spec.name)
    there = solve(moved, target_world, method=spec.name)
    np.testing.assert_allclose(there.q, here.q, atol=1e-9)
    np.testing.assert_allclose(there.tip, here.tip @ T[:3, :3].T + T[:3, 3], atol=1e-9)
    found = [k for k in spec.point_extras if k in here.extras]
    assert found  # the method returns at least one of its declared point extras
    for key in found:
        np.testing.assert_allclose(there.extras[key], here.extras[key] @ T[:3, :3].T + T[:3, 3], atol=1e-9)
    for key in set(here.extras) - set(spec.point_extras):
        np.testing.assert_allclose(there.extras[key], here.extras[key], atol=1e-9)


@pytest.mark.parametrize("spec", [s for s in BUILTIN if s.takes_obstacles], ids=lambda s: s.name)
@pytest.mark.parametrize("ndim", [0, 1])
def test_obstacles_follow_the_base_pose(spec, ndim):
    """World-frame obstacles of a moved robot give the same answer as base-frame ones of the unmoved robot."""
    moved = _moved(P4)
    T = moved.base_pose
    q = np.array([0.3, -0.2, 0.5, 0.1])
    target_local = snakeik.fk(P4, q).reshape((1,) * ndim + (3,))
    centers_local = np.array([[30.0, 10.0, 5.0], [60.0, -15.0, 0.0]])
    radii = np.array([6.0, 4.0])
    world = snakeik.Spheres(centers_local @ T[:3, :3].T + T[:3, 3], radii)
    here = solve(P4, target_local, method=spec.name, criterion="clearance", obstacles=(centers_local, radii))
    there = solve(
        moved, target_local @ T[:3, :3].T + T[:3, 3], method=spec.name, criterion="clearance", obstacles=world
    )
    np.testing.assert_allclose(there.q, here.q, atol=1e-9)
    np.testing.assert_allclose(there.extras["min_clearance_mm"], here.extras["min_clearance_mm"], atol=1e-9)
    assert np.all(here.extras["min_clearance_mm"] > 0)
