"""The paper's virtual-point IK (method="paper") against the paper's Tables 2 and 3.

Reference values come from the paper's printed tables (the package data
snakeik/paper/data/*.csv, found through importlib.resources and read here with the
csv module, independently of snakeik.paper.printed_tables) and from forward
kinematics.  Tolerances are in mm and rad and stated per test; the printed tables
have 3 decimals (+-0.0005 from rounding alone).
"""

import csv
import math
from importlib import resources

import numpy as np
import pytest
from agreement import Q_RAD, TIP_MM, angle_gap
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik import Status, fk, fk_joints, solve
from snakeik.paper.experiments import paper_tables

DATA = resources.files("snakeik.paper").joinpath("data")
R2 = snakeik.preset("paper-2link")
R4 = snakeik.preset("paper-4link")


def _rows(name):
    text = DATA.joinpath(name).read_text(encoding="utf-8")
    return {int(r["id"]): r for r in csv.DictReader(text.splitlines())}


T2 = _rows("table2_virtual_points.csv")
T3 = _rows("table3_arbitrary_points.csv")


def _vec(row, prefix, keys="xyz"):
    return np.array([float(row[f"{prefix}_{k}"]) for k in keys])


def _target(rid):
    return _vec(T3[rid], "target")


def _theta(rid):
    r = T3[rid]
    n = int(r["module_links"])
    return np.array([float(r[f"theta{k}"]) for k in range(1, n + 1)])


def _solve1(robot, target, **kw):
    res = solve(robot, target, method="paper", **kw)
    assert res.shape == ()
    return res


# --------------------------------------------------------------------------- Table 2
@pytest.mark.parametrize("rid", [2, 3, 4, 5])
def test_table2_two_link_vp1(rid):
    # Eq. 1 (horizontal denominator, base angle 0 or pi) and Eq. 2.
    res = _solve1(R2, _vec(T2[rid], "target"))
    np.testing.assert_allclose(res.extras["vp_1"], _vec(T2[rid], "vpc1"), atol=0.002)


def test_table2_row1_y_lost_a_digit():
    res = _solve1(R2, _vec(T2[1], "target"))
    printed = _vec(T2[1], "vpc1")
    assert abs(res.extras["vp_1"][0] - printed[0]) <= 0.002
    # printed y 8.477; ours 8.7477 (= 11 * unit(target_xy)): the printed value is ours
    # with its first 7 dropped, not a rounding difference.
    y = f"{res.extras['vp_1'][1]:.4f}"
    assert y == "8.7477" and y[:2] + y[3:] == T2[1]["vpc1_y"]


@pytest.mark.parametrize("rid", [6, 7, 8, 10, 11, 13, 14, 15])
def test_table2_four_link_vps(rid):
    # Eqs. 4, 8-9 (as printed), 10-12 with L_V = 64.12 mm, VP_M recomputed by FK (Eq. 14).
    res = _solve1(R4, _vec(T2[rid], "target"))
    for ours, paper in (("vp_c1", "vpc1"), ("vp_m", "vpm"), ("vp_c2", "vpc2")):
        np.testing.assert_allclose(res.extras[ours], _vec(T2[rid], paper), atol=0.002, err_msg=ours)


def test_table2_rows_9_and_12_belong_to_other_targets():
    # Row 12's printed VPs are row 9's target's (within 0.003 mm: VP_C2 y is 0.0022 off);
    # row 9's are those of y = 29.263 (not the printed 21.263), within 0.002 mm.
    t9 = _vec(T2[9], "target")
    for target, rid, tol in ((t9, 12, 0.003), (t9 + np.array([0.0, 8.0, 0.0]), 9, 0.002)):
        res = _solve1(R4, target)
        for ours, paper in (("vp_c1", "vpc1"), ("vp_m", "vpm"), ("vp_c2", "vpc2")):
            np.testing.assert_allclose(
                res.extras[ours], _vec(T2[rid], paper), atol=tol, err_msg=f"{rid} {ours}"
            )
        other = _solve1(R4, _vec(T2[rid], "target"))
        assert np.abs(other.extras["vp_m"] - _vec(T2[rid], "vpm")).max() > 5.0  # its own target does not


# --------------------------------------------------------------------------- Table 3
@pytest.mark.parametrize("rid", [1, 2, 3, 4, 5])
def test_table3_two_link(rid):
    res = _solve1(R2, _target(rid))
    np.testing.assert_allclose(res.q, _theta(rid), atol=0.0015)
    # The printed errors (~2e-4 .. 8e-4 mm) are the distance of the rounded target to the
    # workspace surface: base angle exactly 0 or pi reproduces them to 1e-5 mm.
    assert abs(float(res.error_mm) - float(T3[rid]["err_mm"])) <= 1e-5
    np.testing.assert_allclose(res.tip, _vec(T3[rid], "actual"), atol=0.0015)


# (row, vp_m, tip and error tolerances mm): the construction that reproduces each four-link
# row.  Row 8's theta4 is 0.0011 rad off the printed value: its tip moves 0.03 mm, its error 0.005 mm.
REPRODUCED = [
    (6, "eq8-9", 0.015, 0.005),
    (7, "eq8-9", 0.015, 0.005),
    (9, "eq8-9", 0.015, 0.005),
    (12, "eq8-9", 0.015, 0.005),
    (8, "eq5-7", 0.035, 0.006),
    (10, "eq5-7", 0.015, 0.005),
    (13, "eq5-7", 0.015, 0.005),
]


@pytest.mark.parametrize("rid, vp_m, tip_tol, err_tol", REPRODUCED)
def test_table3_four_link_rows(rid, vp_m, tip_tol, err_tol):
    res = _solve1(R4, _target(rid), vp_m=vp_m)
    np.testing.assert_allclose(res.q, _theta(rid), atol=0.0015)
    np.testing.assert_allclose(res.tip, _vec(T3[rid], "actual"), atol=tip_tol)
    assert abs(float(res.error_mm) - float(T3[rid]["err_mm"])) <= err_tol


def test_table3_row15_theta4_off_by_0p0026():
    res = _solve1(R4, _target(15), vp_m="eq5-7")
    np.testing.assert_allclose(res.q[:3], _theta(15)[:3], atol=0.0015)
    assert 0.002 < abs(res.q[3] - _theta(15)[3]) < 0.003  # documented, unexplained


def test_table3_row14_mixes_two_runs():
    # Angles: Eqs. 8-9 without the Eq. 15 correction.
    res = _solve1(R4, _target(14), correction=False)
    np.testing.assert_allclose(res.q, _theta(14), atol=0.0015)
    # Printed tip and error: Eqs. 5-7 with the correction.
    res57 = _solve1(R4, _target(14), vp_m="eq5-7")
    np.testing.assert_allclose(res57.tip, _vec(T3[14], "actual"), atol=0.015)
    assert abs(float(res57.error_mm) - float(T3[14]["err_mm"])) <= 0.002
    # ... which is why FK of the printed angles misses the printed tip (0.76 mm).
    gap = np.linalg.norm(fk(R4, _theta(14)) - _vec(T3[14], "actual"))
    assert 0.7 < gap < 0.8


def test_table3_row11_paper_applied_a_worsening_correction():
    res = _solve1(R4, _target(11))
    np.testing.assert_allclose(res.q[1:], _theta(11)[1:], atol=0.0015)
    assert float(res.extras["gamma"]) == 0.0  # the text's rule: +-gamma would not help
    lc = np.linalg.norm(_target(11))
    gamma = math.asin(float(res.error_mm) / lc)
    assert abs(res.q[0] + gamma - _theta(11)[0]) <= 0.0015  # the paper's theta1 = theta1 + gamma
    worse = np.linalg.norm(fk(R4, res.q + np.array([gamma, 0.0, 0.0, 0.0])) - _target(11))
    assert worse > float(res.error_mm)


def test_comparison_functions_agree_with_the_pins():
    t2 = {r["id"]: r for r in paper_tables.table2_comparison()}
    assert {i for i, r in t2.items() if r["reproduced"]} == {2, 3, 4, 5, 6, 7, 8, 10, 11, 13, 14, 15}
    a = {r["id"]: r for r in paper_tables.table3_comparison()}
    assert {i for i, r in a.items() if r["reproduced"]} == {1, 2, 3, 4, 5, 6, 7, 9, 12}
    b = {r["id"]: r for r in paper_tables.table3_comparison(vp_m="eq5-7")}
    assert {i for i, r in b.items() if r["reproduced"] and r["module_links"] == 4} == {8, 10, 13}
    c = {r["id"]: r for r in paper_tables.table3_comparison(correction=False)}
    assert c[14]["reproduced"] and not a[14]["reproduced"]
    assert a[14]["fk_gap_mm"] > 0.7 and max(r["fk_gap_mm"] for i, r in a.items() if i != 14) < 0.07


def test_alternative_readings_miss_the_tables():
    checks = {c["reading"]: c for c in paper_tables.reading_checks(reach_subsample=1000)}
    eq1 = checks["eq1"]  # literal acos costs ~0.3 mm on rows 3-5; the printed errors are < 1 um
    assert max(eq1["chosen_value"]) < 1e-3 and min(eq1["alternative_value"][2:]) > 0.25
    for key in ("eq9", "lv"):
        assert max(checks[key]["chosen_value"]) <= 0.002 and max(checks[key]["alternative_value"]) > 0.05
    assert max(checks["eq13"]["chosen_value"]) <= 0.0015 and max(checks["eq13"]["alternative_value"]) > 0.05
    v = checks["variants"]
    assert v["alternative_value"][0] >= v["chosen_value"][0] and v["alternative_value"][0] < 50


# --------------------------------------------------------------------------- FK consistency of the extras
joint = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(joint, joint, joint, joint), min_size=1, max_size=6),
    st.sampled_from(["eq8-9", "eq5-7"]),
    st.sampled_from(["eq4", "eq17"]),
)
def test_four_link_extras_match_fk(qs, vp_m, base_angle):
    targets = fk(R4, np.array(qs))
    res = solve(R4, targets, method="paper", vp_m=vp_m, base_angle=base_angle)
    q0 = res.extras["q_uncorrected"]
    pts = fk_joints(R4, q0)
    np.testing.assert_allclose(res.extras["vp_c1"], pts[:, 1], atol=1e-9)  # joint 1 tip
    np.testing.assert_allclose(res.extras["vp_m"], pts[:, 2], atol=1e-9)  # Eq. 14
    np.testing.assert_allclose(res.extras["vp_c1"][:, 2], 0.0, atol=1e-12)  # at BP's height
    np.testing.assert_allclose(res.extras["vp_c2"][:, 2], res.extras["vp_m"][:, 2], atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(res.extras["vp_c2"] - res.extras["vp_m"], axis=1), 11.0, atol=1e-9
    )
    dq = np.angle(np.exp(1j * (res.q[:, 0] - q0[:, 0] - res.extras["gamma"])))
    np.testing.assert_allclose(dq, 0.0, atol=1e-12)
    np.testing.assert_allclose(res.q[:, 1:], q0[:, 1:], atol=0)
    np.testing.assert_allclose(res.tip, fk(R4, res.q), atol=1e-9)
    np.testing.assert_allclose(res.error_mm, np.linalg.norm(res.tip - targets, axis=1), atol=1e-9)
    # Eq. 15 is kept only where it helps.
    off = solve(R4, targets, method="paper", vp_m=vp_m, base_angle=base_angle, correction=False)
    assert np.all(res.error_mm <= off.error_mm + 1e-12)
    np.testing.assert_allclose(off.extras["vp_c1"], fk_joints(R4, off.q)[:, 1], atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi)), min_size=1, max_size=6)
)
def test_two_link_exact_on_its_workspace(qs):
    targets = fk(R2, np.array(qs))
    res = solve(R2, targets, method="paper")
    np.testing.assert_allclose(res.extras["vp_1"], fk_joints(R2, res.q)[:, 1], atol=1e-9)
    # base angle exactly 0 or pi, so every workspace point is reached (to rounding).
    assert np.all(np.isclose(res.extras["base_angle"], 0.0) | np.isclose(res.extras["base_angle"], math.pi))
    r = np.hypot(targets[:, 0], targets[:, 1])
    ok = r > 1e-6
    assert np.all(res.error_mm[ok] <= 1e-8)
    assert np.all(res.status[ok] == Status.REACHED)


# --------------------------------------------------------------------------- batches
@pytest.mark.parametrize("shape", [(), (5,), (2, 3), (2, 1, 3)])
@pytest.mark.parametrize("robot", [R2, R4], ids=["2link", "4link"])
def test_batch_equals_loop(shape, robot):
    rng = np.random.default_rng(7)
    q = rng.uniform(-3, 3, (*shape, robot.n))
    targets = fk(robot, q) + rng.normal(0, 2.0, (*shape, 3))
    batch = solve(robot, targets, method="paper")
    assert batch.q.shape == (*shape, robot.n)
    flat_t = targets.reshape(-1, 3)
    for i, t in enumerate(flat_t):
        one = solve(robot, t, method="paper")
        idx = np.unravel_index(i, shape) if shape else ()
        # the same numpy code on arrays of other lengths, which numpy may give to other SIMD
        # kernels: equal to rounding, not bit for bit (tests/agreement.py); the extras are
        # angles (rad, compared wrapped) and virtual points (mm) of the same closed form
        assert angle_gap(batch.q[idx], one.q) <= Q_RAD
        np.testing.assert_allclose(batch.error_mm[idx], one.error_mm, rtol=0, atol=TIP_MM)
        for k, v in one.extras.items():
            if k in ("base_angle", "gamma", "q_uncorrected"):
                assert angle_gap(np.atleast_1d(batch.extras[k][idx]), np.atleast_1d(v)) <= Q_RAD, k
            else:
                np.testing.assert_allclose(batch.extras[k][idx], v, rtol=0, atol=TIP_MM, err_msg=k)


def test_base_pose_moves_virtual_points_to_world():
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [10.0, -5.0, 3.0]
    moved = R4.with_base(T).with_insertion(7.0)
    local = _target(7)
    world = moved.base_pose[:3, :3] @ local + moved.base_pose[:3, 3]
    res = solve(moved, world, method="paper")
    np.testing.assert_allclose(res.q, _theta(7), atol=0.0015)
    vpm_world = moved.base_pose[:3, :3] @ _vec(T2[7], "vpm") + moved.base_pose[:3, 3]
    np.testing.assert_allclose(res.extras["vp_m"], vpm_world, atol=0.002)


# --------------------------------------------------------------------------- degenerate targets
DEGENERATE = [
    [0, 0, 0],
    [0, 0, 50],
    [0, 0, -130],
    [1e-13, 0, 0],
    [50, 0, 0],
    [128.24, 0, 0],
    [500, 0, 0],
    [0, 0, 1e6],
    [1e5, -1e5, 3e4],
    [11, 0, 0],
    [0, 64.12, 0],
]


@pytest.mark.parametrize("robot", [R2, R4], ids=["2link", "4link"])
def test_degenerate_targets_never_nan(robot):
    targets = np.array(DEGENERATE, dtype=float)
    variants = (
        [{}]
        if robot.n == 2
        else [
            {"vp_m": v, "base_angle": b, "correction": c, **h}
            for v in ("eq8-9", "eq5-7")
            for b in ("eq4", "eq17")
            for c in (True, False)
            for h in ({}, {"bisector_height": 0.0}, {"bisector_height": 200.0})
        ]
    )
    for kw in variants:
        res = solve(robot, targets, method="paper", **kw)
        assert np.all(np.isfinite(res.q)), kw
        for k, v in res.extras.items():
            assert np.all(np.isfinite(v)), (k, kw)
        np.testing.assert_allclose(
            res.error_mm, np.linalg.norm(fk(robot, res.q) - targets, axis=1), rtol=1e-12, atol=1e-9
        )
        assert np.all(res.status[res.error_mm > res.tolerance_mm] == Status.APPROXIMATE)
        assert np.all(res.status[res.error_mm <= res.tolerance_mm] == Status.REACHED)
        far = np.linalg.norm(targets, axis=1) > robot.reach + 1
        assert not np.any(res.success[far])


def test_straight_snake_is_reached():
    for robot in (R2, R4):
        res = solve(robot, fk(robot, np.zeros(robot.n)), method="paper")
        assert float(res.error_mm) <= 1e-9 and res.statuses is Status.REACHED


# --------------------------------------------------------------------------- options
def test_default_lv_is_l1_plus_l2():
    t = _target(6)
    a = solve(R4, t, method="paper")
    b = solve(R4, t, method="paper", lv=64.12)
    np.testing.assert_array_equal(a.q, b.q)


@pytest.mark.parametrize("vp_m", ["eq8-9", "eq5-7"])
def test_bisector_height_maps_to_lv(vp_m):
    t = _target(9)
    lc = np.linalg.norm(t)
    h_default = math.sqrt(64.12**2 - lc**2 / 4)  # Eq. 7
    a = solve(R4, t, method="paper", vp_m=vp_m)
    b = solve(R4, t, method="paper", vp_m=vp_m, bisector_height=h_default)
    np.testing.assert_allclose(b.q, a.q, atol=1e-12)
    h = 20.0
    c = solve(R4, t, method="paper", vp_m=vp_m, bisector_height=h)
    d = solve(R4, t, method="paper", vp_m=vp_m, lv=math.sqrt(h**2 + lc**2 / 4))
    np.testing.assert_allclose(c.q, d.q, atol=1e-12)
    if vp_m == "eq5-7":  # VP_M sits h above the chord's midpoint (Eqs. 5-6)
        assert abs(np.linalg.norm(c.extras["vp_m_geometric"] - t / 2) - h) <= 1e-9


def test_eq17_mirrors_the_base_angle():
    t = _target(7)
    a = solve(R4, t, method="paper")
    b = solve(R4, t, method="paper", base_angle="eq17")
    assert float(b.extras["base_angle"]) == -float(a.extras["base_angle"]) != 0.0
    az = math.atan2(t[1], t[0])
    da = math.atan2(a.extras["vp_m_geometric"][1], a.extras["vp_m_geometric"][0]) - az
    db = math.atan2(b.extras["vp_m_geometric"][1], b.extras["vp_m_geometric"][0]) - az
    assert abs(np.angle(np.exp(1j * (da + db)))) <= 1e-12
    assert abs(a.extras["vp_m_geometric"][2] - b.extras["vp_m_geometric"][2]) <= 1e-12
    assert np.linalg.norm(a.extras["vp_m"] - b.extras["vp_m"]) > 10.0  # a different posture


def test_tolerance_sets_success():
    t = _target(12)  # error ~0.751 mm
    assert not solve(R4, t, method="paper", tol_mm=0.5).success
    res = solve(R4, t, method="paper", tol_mm=0.8)
    assert res.success and res.statuses is Status.REACHED and res.tolerance_mm == 0.8
    assert solve(R4, t, method="virtual-points").tolerance_mm == 1.0


@pytest.mark.parametrize(
    "kw, exc, msg",
    [
        ({"vp_m": "eq9"}, ValueError, r"vp_m must be one of \['eq5-7', 'eq8-9'\], got 'eq9'"),
        ({"base_angle": "eq18"}, ValueError, r"base_angle must be one of \['eq17', 'eq4'\], got 'eq18'"),
        ({"lv": 0.0}, ValueError, r"lv must be finite and > 0, got 0.0"),
        ({"lv": "abc"}, TypeError, r"lv must be a number, got 'abc'"),
        ({"bisector_height": -1.0}, ValueError, r"bisector_height must be finite and >= 0, got -1.0"),
        ({"correction": "yes"}, TypeError, r"correction must be True or False, got 'yes'"),
        ({"tol_mm": -1}, ValueError, r"tol_mm must be finite and >= 0, got -1"),
        ({"tol_mm": float("nan")}, ValueError, r"tol_mm must be finite"),
        ({"l_v": 60}, TypeError, r"unknown option\(s\) \['l_v'\] for method 'paper'"),
    ],
)
def test_bad_options(kw, exc, msg):
    with pytest.raises(exc, match=msg):
        solve(R4, [50.0, 20.0, 5.0], method="paper", **kw)


def test_four_link_options_rejected_for_two_link():
    with pytest.raises(ValueError, match=r"option\(s\) \['base_angle'\] apply to the four-link module only"):
        solve(R2, [50.0, 20.0, 5.0], method="paper", base_angle="eq17")
    # correction and tol_mm are fine (nothing to correct on two links).
    assert solve(R2, fk(R2, [0.3, 0.2]), method="paper", correction=False, tol_mm=0.1).success


@pytest.mark.parametrize(
    "robot, msg",
    [
        (
            snakeik.Robot(a=[11, 53.12, 11, 53.12, 11], alpha=[-math.pi / 2, math.pi / 2] * 2 + [0.0]),
            r"has 5 links",
        ),
        (snakeik.Robot(a=[11, 53.12], alpha=[0.0, 0.0]), r"twists alternating \+-pi/2"),
        (snakeik.Robot(a=[11, 53.12], alpha=[-math.pi / 2, math.pi / 2], d=[1.0, 0.0]), r"zero link offsets"),
        (
            snakeik.Robot(a=[11, 53.12, 12, 53.12], alpha=[-math.pi / 2, math.pi / 2] * 2),
            r"two identical modules",
        ),
    ],
)
def test_robots_outside_the_method(robot, msg):
    with pytest.raises(ValueError, match=msg):
        solve(robot, [50.0, 20.0, 5.0], method="paper")


def test_table1_robot_runs():
    # Table 1 as printed (53.12 mm link first) has the same structure; the method runs on it.
    robot = snakeik.preset("table1-2module")
    targets = fk(robot, np.random.default_rng(3).uniform(-3, 3, (50, 4)))
    res = solve(robot, targets, method="paper")
    assert np.all(np.isfinite(res.q))
    np.testing.assert_allclose(
        res.extras["vp_c1"], fk_joints(robot, res.extras["q_uncorrected"])[:, 1], atol=1e-9
    )


# --------------------------------------------------------------------------- reach (Table 4)
def test_workspace_reach_full():
    # Our measured reach on the complete Table 4 grids (docs/paper_method.md), not the paper's
    # 99.21 / 88.61 / 99.49 %: a regression pin for the documented figures.
    two = paper_tables.workspace_reach(2)
    assert [r["reached"] for r in two["reach"]] == [194481, 194481]
    four = paper_tables.workspace_reach(4)
    assert four["total"] == four["evaluated"] == 194481
    assert [r["reached"] for r in four["reach"]] == [51681, 84777]
    assert [r["paper_percent"] for r in four["reach"]] == [88.61, 99.49]
    # Reach falls with elevation: near the horizontal plane almost all, above 50 deg none.
    by_el = four["by_elevation"]
    assert by_el[0]["percent_1mm"] > 95 and all(b["percent_3mm"] == 0 for b in by_el[5:])
    assert sum(b["n"] for b in four["by_z"]) == sum(b["n"] for b in four["by_p"]) == 194481
    planar = {p["subset"][:7]: p["percent"] for p in four["planar"]}
    assert planar["q2=q4=0"] == 100.0


def test_workspace_reach_subsample_and_errors():
    w = paper_tables.workspace_reach(4, thresholds=(2.0,), subsample=500, vp_m="eq5-7")
    assert w["evaluated"] == 500 and w["options"] == {"vp_m": "eq5-7"}
    # Eqs. 5-7 on the seeded 500-target subsample: 25 reached within 2 mm (the paper printed
    # no 2 mm column); pinned, as computed by the pre-refactor code too
    assert w["reach"][0]["paper_percent"] is None
    assert (w["reach"][0]["reached"], w["reach"][0]["percent"]) == (25, 5.0)
    with pytest.raises(ValueError, match="n_links must be 2 or 4"):
        paper_tables.workspace_reach(3)
