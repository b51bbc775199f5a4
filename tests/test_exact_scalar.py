"""The single-target (plain math) path agrees with the batch (numpy) path."""

import math

import numpy as np
import pytest

import snakeik
from snakeik.ik.exact import branch as br
from snakeik.ik.exact import scalar as sc
from snakeik.ik.exact.model import exact_model
from snakeik.ik.exact.solver import solve_exact
from snakeik.ik.exact.specialize import Specializer
from snakeik.ik.redundancy import joint_distance
from snakeik.model.angles import wrap_angle

P2 = snakeik.preset("paper-2link")
P4 = snakeik.preset("paper-4link")


@pytest.mark.parametrize(
    "robot", [P2, P4, snakeik.preset("table1-2module")], ids=["2link", "4link", "table1"]
)
def test_scalar_equals_batch(robot):
    rng = np.random.default_rng(12)
    q = rng.uniform(-math.pi, math.pi, (400, robot.n))
    targets = snakeik.fk(robot, q)
    ref = rng.uniform(-1, 1, robot.n)
    batch = solve_exact(robot, targets, reference=ref)
    for i, t in enumerate(targets):
        one = snakeik.solve(robot, t, reference=ref)  # 0-d path
        assert one.q.shape == (robot.n,) and one.error_mm.shape == ()
        assert bool(one.success) == bool(batch.success[i]) and int(one.status) == int(batch.status[i])
        # same configuration; at a fold of the family (theta1 projected onto an interval end)
        # the last bits of the end point move q like a square root, hence 1e-5 rad
        assert np.abs(wrap_angle(one.q - batch.q[i])).max() < 1e-5
        assert abs(joint_distance(one.q, ref) - joint_distance(batch.q[i], ref)) < 1e-6
        assert np.isclose(one.error_mm, np.linalg.norm(snakeik.fk(robot, one.q) - t), atol=1e-12)


def test_scalar_equals_batch_to_rounding_when_theta1_of_reference_is_feasible():
    rng = np.random.default_rng(13)
    q = rng.uniform(-math.pi, math.pi, (300, 4))
    ref = q + rng.normal(0, 0.05, q.shape)
    ref[:, 0] = q[:, 0]  # theta1 of the reference reaches the target
    targets = snakeik.fk(P4, q)
    batch = solve_exact(P4, targets, reference=ref)
    for i, t in enumerate(targets):
        one = snakeik.solve(P4, t, reference=ref[i])
        assert np.abs(wrap_angle(one.q - batch.q[i])).max() < 1e-9


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"criterion": "limits", "samples": 8},
        {"tol_mm": 1e-3},
        {"reference": [0.1, 0.2, 0.3, 0.4]},
        {"reference": (0, 1, 0, 1)},
        {"reference": np.array([0.1, 0.2, 0.3, 0.4])},
    ],
)
def test_single_target_result_fields(options):
    t = snakeik.fk(P4, [0.3, -0.2, 0.5, 0.1])
    res = snakeik.solve(P4, t, **options)
    assert res.q.shape == (4,) and res.tip.shape == (3,) and res.status.shape == ()
    assert res.success.shape == () and res.iterations.shape == () and res.error_mm.shape == ()
    assert res.extras["nearest_point"].shape == (3,)
    assert res.statuses == snakeik.Status.REACHED and res.method == "exact"


def test_list_reference_equals_array_reference():
    t = snakeik.fk(P4, [1.2, -0.4, 0.8, 2.0])
    a = snakeik.solve(P4, t, reference=[0.5, 0.0, 0.0, 1.0])
    b = snakeik.solve(P4, t, reference=np.array([0.5, 0.0, 0.0, 1.0]))
    c = solve_exact(P4, t[None], reference=[0.5, 0.0, 0.0, 1.0])
    assert np.array_equal(a.q, b.q) and np.abs(wrap_angle(a.q - c.q[0])).max() < 1e-9


def test_single_unreachable_goes_through_batch_path():
    res = snakeik.solve(P4, np.array([0.0, 0.0, 400.0]))
    assert res.status == snakeik.Status.UNREACHABLE and res.error_mm > 250
    assert np.isfinite(res.q).all() and res.q.shape == (4,)


def test_single_target_validation_matches_batch():
    with pytest.raises(ValueError, match="targets must be finite"):
        snakeik.solve(P4, np.array([1.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="tol_mm must be finite and > 0"):
        snakeik.solve(P4, np.array([50.0, 0.0, 0.0]), tol_mm=-1.0)


# ----------------------------------------------------------------------------- generated float code
def _sample_targets(robot, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, (n, robot.n))
    q[: n // 4, -1] = rng.choice([0.0, math.pi], n // 4)  # folds (4 links: sin(theta4) = 0)
    pts = snakeik.fk(robot, q)
    pts[: n // 8] *= rng.uniform(1.0, 1.5, (n // 8, 1))  # some out of reach (complex roots)
    return pts, rng.uniform(-math.pi, math.pi, n)


@pytest.mark.parametrize("robot", [P4, snakeik.preset("table1-2module")], ids=["4link", "table1"])
def test_float_versions_equal_templates_on_arrays(robot):
    """Each generated float version of a branch.py template gives the template's numpy values."""
    m = exact_model(robot)
    pts, t1 = _sample_targets(robot, 500, 3)
    x, y, z = pts.T
    with np.errstate(all="ignore"):
        arr = br.roots(br.NUMPY, m, x, y, z, t1)
        rb = br.root_branches(br.NUMPY, m, arr[3], arr[2], arr[4], arr[5], arr[7], t1)
        step = br.gn_step(br.NUMPY, m, *arr[:4], arr[5], rb[1], -rb[2], rb[3], t1, t1, t1, t1)
        c = np.cos(t1)
        vc = br.violation_at_c(br.NUMPY, m, c, np.hypot(x, y), br.k0(m, (pts * pts).sum(1)))
    for i in range(len(t1)):
        f_roots = br.roots_f(br.MATH, m, x[i], y[i], z[i], t1[i])
        np.testing.assert_allclose(f_roots, [v[i] for v in arr], rtol=1e-12, atol=1e-9)
        f_rb = br.root_branches_f(br.MATH, m, *(arr[k][i] for k in (3, 2, 4, 5, 7)), t1[i])
        np.testing.assert_allclose(f_rb, [v[i] for v in rb], rtol=1e-12, atol=1e-9)
        f_step = br.gn_step_f(
            br.MATH,
            m,
            *(v[i] for v in arr[:4]),
            arr[5][i],
            rb[1][i],
            -rb[2][i],
            rb[3][i],
            t1[i],
            t1[i],
            t1[i],
            t1[i],
        )
        np.testing.assert_allclose(f_step, [v[i] for v in step], rtol=1e-9, atol=1e-9)
        r_i, k_i = math.hypot(x[i], y[i]), br.k0(m, float(pts[i] @ pts[i]))
        assert br.violation_at_c_f(br.MATH, m, c[i], r_i, k_i) == pytest.approx(vc[i], rel=1e-9, abs=1e-9)


def test_inlined_scalar_functions_equal_their_written_form():
    """The functions compiled by inline_templates compute what their source says (through the
    templates with MATH), bit for bit, on every path: exact, folds, out of reach."""
    m = exact_model(P4)
    pts, t1 = _sample_targets(P4, 400, 4)
    shift = (0.3, -0.2, 0.1, 0.4)
    for (x, y, z), t in zip(pts.tolist(), t1.tolist(), strict=True):
        for want in (False, True):
            args = (m, x, y, z, t, shift, 1e-9, 1e-6, want)
            assert sc._branches4(*args) == sc._branches4.__wrapped__(*args)
        for j in range(4):
            args2 = (m, x, y, z, t, j, shift, 1e-9, True)
            assert sc._branch_one(*args2) == sc._branch_one.__wrapped__(*args2)
        args3 = (m, x, y, z, t, 1e-9, 1e-6)
        assert sc._nearest_theta1(*args3) == sc._nearest_theta1.__wrapped__(*args3)
        args4 = (m, x, y, z, [t, 0.1, -0.2, 0.3], 1e-6)
        assert sc._finish(*args4) == sc._finish.__wrapped__(*args4)
    m2 = exact_model(P2)
    for x, y, z in _sample_targets(P2, 200, 5)[0].tolist():
        args5 = (m2, x, y, z, (0.2, -0.1), 1e-9, 1e-6)
        assert sc._solve2(*args5) == sc._solve2.__wrapped__(*args5)


def test_generated_source_is_inspectable():
    import inspect

    text = "".join(inspect.getsource(br.roots_f))
    assert "ops." not in text and "_f_atan2" in text
    assert "roots(MATH" in inspect.getsource(sc._branches4)  # the written form


def _template_max(ops, a, b):
    return ops.maximum(a, b) + ops.where((a > b) & (b == b), 1.0, 0.0)


def _template_unknown(ops, a):
    return ops.unknown(a)


def test_specializer_float_form_is_the_float_semantics():
    """ops.maximum and ops.where inline as max() and a conditional would compute them."""
    import inspect

    f = Specializer((_template_max,), globals()).float_version(_template_max)
    for a, b in [(1.0, 2.0), (2.0, 1.0), (-0.0, 0.0), (0.0, -0.0), (math.nan, 1.0), (1.0, math.nan)]:
        got, want = f(br.MATH, a, b), max(a, b) + (1.0 if a > b and b == b else 0.0)
        assert got == want or (math.isnan(got) and math.isnan(want))
        assert math.copysign(1.0, got) == math.copysign(1.0, want)
    body = inspect.getsource(f).split("\n", 1)[1]  # the generated code, below its def line
    assert "ops." not in body and "max(" not in body


def test_specializer_refuses_an_operation_it_cannot_rewrite():
    spec = Specializer((_template_unknown,), globals())  # parses on first use
    with pytest.raises(ValueError, match=r"no float form for ops\.unknown"):
        spec.float_version(_template_unknown)


def test_specializer_without_source_falls_back_to_the_templates(monkeypatch):
    """No .py files (source unreadable): the templates themselves, through MATH."""
    import inspect

    def no_source(obj):
        raise OSError("could not get source code")

    monkeypatch.setattr(inspect, "getsource", no_source)
    spec = Specializer((_template_max,), globals())
    assert not spec.compiled and spec.float_version(_template_max) is _template_max
    assert spec.inline_templates(_template_unknown) is _template_unknown
    assert spec.float_version(_template_max)(br.MATH, 2.0, 1.0) == 3.0
