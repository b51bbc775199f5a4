"""The shipped abdominal phantom and the abdomen_demo scene: files equal to their generator, surfaces
within half a voxel of the analytic ones through every frame, frame and unit mix-ups refused, and
distances against coal on many random capsules."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import snakeik
from snakeik.safety import phantom
from snakeik.safety.collision import check_collisions
from snakeik.safety.meshes import load_mesh
from snakeik.safety.scene import load_scene

nib = pytest.importorskip("nibabel")
pytest.importorskip("skimage")
trimesh = pytest.importorskip("trimesh")

DATA = Path(snakeik.__file__).parent / "data" / "anatomy"
HALF_VOXEL_MM = 1.0  # the grid is 2 mm


def test_shipped_label_map_is_the_generators() -> None:
    img = nib.load(DATA / "abdomen_labels.nii.gz")
    np.testing.assert_array_equal(np.asanyarray(img.dataobj), phantom.label_volume())
    np.testing.assert_allclose(img.affine, phantom.VOXEL_AFFINE, atol=0)
    assert img.header.get_xyzt_units()[0] == "mm"
    assert set(np.unique(np.asanyarray(img.dataobj))) == {0, 1, 2, 3, 4}


def test_demo_scene_round_trip_within_half_a_voxel() -> None:
    # label map -> marching cubes -> LPS -> the scene's registration into the robot frame, and back
    sc = load_scene("abdomen_demo")
    assert sc.names == ("liver", "stomach", "kidney")
    reg = sc.registration
    assert reg is not None
    inv = np.linalg.inv(reg.matrix)
    for mesh in sc.meshes:
        organ = next(o for o in phantom.ORGANS if o.name == mesh.name)
        lps = mesh.vertices @ inv[:3, :3].T + inv[:3, 3]
        tol = HALF_VOXEL_MM if mesh.name != "liver" else 1e-4  # the liver STL is analytic (float32 file)
        assert phantom.surface_distance(organ, lps).max() <= tol, mesh.name
        assert mesh.closed and mesh.interior == "solid"


def test_lumen_label_is_a_closed_free_tube() -> None:
    from snakeik.safety.labelmaps import mesh_from_labels

    lumen = mesh_from_labels(DATA / "abdomen_labels.nii.gz", 4, interior="free", name="lumen")
    assert np.abs(phantom.lumen_distance(lumen.vertices)).max() <= HALF_VOXEL_MM
    center, radius, (a0, a1) = phantom.LUMEN_ARC
    mid = 0.5 * (a0 + a1)
    on_axis = np.asarray(center) + radius * np.array([np.cos(mid), np.sin(mid), 0.0])
    # on the center-line: free, about a radius from the wall; beside the tube: obstacle
    assert lumen.signed_distance(on_axis[None])[0] == pytest.approx(
        phantom.LUMEN_RADIUS_MM, abs=HALF_VOXEL_MM
    )
    assert lumen.signed_distance((on_axis + np.array([0.0, 0.0, 25.0]))[None])[0] < 0.0


def test_frame_and_unit_mix_ups_are_refused() -> None:
    stl = DATA / "liver.stl"
    with pytest.raises(ValueError, match="says SPACE=LPS but space = 'RAS'"):
        load_mesh(stl, units="mm", space="RAS")
    with pytest.raises(ValueError, match="read as metres"):
        load_mesh(stl, units="m")
    liver = load_mesh(stl, units="mm")
    assert phantom.surface_distance(phantom.ORGANS[0], liver.vertices).max() <= 1e-4


def _coal_distances(mesh: object, caps: np.ndarray, radius: float) -> np.ndarray:
    coal = pytest.importorskip("coal")
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(mesh.faces), len(mesh.vertices))  # type: ignore[attr-defined]
    bvh.addVertices(np.asarray(mesh.vertices))  # type: ignore[attr-defined]
    bvh.addTriangles(np.asarray(mesh.faces))  # type: ignore[attr-defined]
    bvh.endModel()
    out = np.empty(len(caps))
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-12  # coal's default (1e-6) leaves errors of ~1e-6 relative: 3e-5 mm at 60 mm
    for i, (a, b) in enumerate(caps):
        length = float(np.linalg.norm(b - a))
        z = (b - a) / length
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        rot = np.column_stack([x, np.cross(z, x), z])
        out[i] = coal.distance(
            coal.Capsule(radius, length),
            coal.Transform3s(rot, 0.5 * (a + b)),
            bvh,
            coal.Transform3s(),
            req,
            coal.DistanceResult(),
        )
    return out


def _capsules_near(mesh: object, count: int, rng: np.random.Generator) -> np.ndarray:
    lo, hi = mesh.bounds  # type: ignore[attr-defined]
    a = rng.uniform(lo - 30.0, hi + 30.0, (count, 3))
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.stack([a, a + rng.uniform(5.0, 53.12, (count, 1)) * d], axis=1)


def _against_coal(count: int) -> None:
    sc = load_scene("abdomen_demo")
    rng = np.random.default_rng(11)
    for mesh in sc.meshes:
        caps = _capsules_near(mesh, count, rng)
        theirs = _coal_distances(mesh, caps, 3.0)
        exact = mesh.capsule_clearance(caps, 3.0, tolerance_mm=0.0)[:, 0]
        fast = mesh.capsule_clearance(caps, 3.0, tolerance_mm=0.1)[:, 0]
        # coal measures a mesh as a surface: a link wholly inside the organ is "apart" for it; which
        # links have an end inside, trimesh decides independently (ray parity)
        tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        inside = tm.contains(caps.reshape(-1, 3)).reshape(-1, 2).any(axis=1)
        apart = (theirs > 1e-9) & ~inside
        assert np.abs(exact[apart] - theirs[apart]).max() <= 1e-6, mesh.name  # separated: the same distance
        assert (fast <= theirs + 1e-6).all(), mesh.name  # the fast path never reports more clearance
        assert (exact[~apart] <= 1e-6).all(), mesh.name  # contacts and links inside are flagged
        assert (exact[inside] < -3.0).all(), mesh.name  # an end inside: the axis penetrates
        assert apart.sum() > 0.5 * count and inside.sum() > 0.02 * count, mesh.name


def test_mesh_distances_against_coal() -> None:
    _against_coal(2_000)


@pytest.mark.slow
def test_mesh_distances_against_coal_full() -> None:
    _against_coal(100_000)


def test_demo_scene_solves_clear_of_every_organ_by_coal() -> None:
    sc = load_scene("abdomen_demo")
    robot = sc.make_robot()
    res = snakeik.solve(robot, sc.via_points(), criterion="clearance", obstacles=sc.obstacles)
    assert res.success.all()
    rep = check_collisions(robot, res.q, sc.obstacles, link_radius=sc.link_radius)
    assert not rep.any.any()
    pts = snakeik.fk_joints(robot, res.q)
    for k, mesh in enumerate(sc.meshes):
        caps = np.stack([pts[:, :-1], pts[:, 1:]], axis=2).reshape(-1, 2, 3)
        caps = caps[np.linalg.norm(caps[:, 1] - caps[:, 0], axis=1) > 1e-9]
        theirs = _coal_distances(mesh, caps, sc.link_radius)
        assert (theirs > 0).all(), mesh.name
        np.testing.assert_allclose(
            rep.clearance_mm[..., k].reshape(-1)[: len(theirs)].min(), theirs.min(), atol=1e-6
        )


def test_demo_path_with_avoidance_is_clear_at_every_sample_by_coal() -> None:
    from snakeik.motion.path import follow_scene, transition_steps

    sc = load_scene("abdomen_demo")
    robot = sc.make_robot()
    res = follow_scene(sc, method="exact")
    assert (res.status == 0).all()  # REACHED at every via-point
    assert not res.collisions.any() and not res.transition_collisions.any()
    # every configuration the path passes through (via-points and the swept samples between them)
    qs = [res.q[:1]]
    for a, b in zip(res.q[:-1], res.q[1:], strict=True):
        k = transition_steps(robot, a, b)
        s = np.linspace(0.0, 1.0, k + 1)[1:, None]
        qs.append(a + s * (b - a))
    q = np.concatenate(qs)
    pts = snakeik.fk_joints(robot, q)
    caps = np.stack([pts[:, :-1], pts[:, 1:]], axis=2).reshape(-1, 2, 3)
    caps = caps[np.linalg.norm(caps[:, 1] - caps[:, 0], axis=1) > 1e-9]
    for mesh in sc.meshes:
        theirs = _coal_distances(mesh, caps, sc.link_radius)
        assert (theirs > 0.0).all(), mesh.name
        tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        assert not tm.contains(caps.reshape(-1, 3)).any(), mesh.name  # and no link inside the organ
    assert res.min_clearance_mm.min() > 0.0


def test_plan_around_organ_meshes_is_clear_by_coal() -> None:
    from snakeik.motion.path import transition_steps
    from snakeik.motion.planning import plan

    sc = load_scene("abdomen_demo")
    robot = sc.make_robot()
    rng = np.random.default_rng(21)

    def dense(path: np.ndarray) -> np.ndarray:
        out = [path[:1]]
        for a, b in itertools.pairwise(path):
            s = np.linspace(0.0, 1.0, transition_steps(robot, a, b) + 1)[1:, None]
            out.append(a + s * (b - a))
        return np.concatenate(out)

    # two free configurations whose straight joint-space line passes through an organ
    free = rng.uniform(-np.pi, np.pi, (4000, 4))
    free = free[check_collisions(robot, free, sc.obstacles, link_radius=3.0).min_clearance_mm > 2.0]
    pair = None
    for a, b in zip(free[0::2], free[1::2], strict=False):
        line = dense(np.stack([a, b]))
        if check_collisions(robot, line, sc.obstacles, link_radius=3.0).any.any():
            pair = (a, b)
            break
    assert pair is not None
    res = plan(robot, pair[0], pair[1], sc.obstacles, timed=False, clearance_mm=1.0, timeout_s=10.0)
    assert res.success, res.message
    q = dense(np.asarray(res.path))
    rep = check_collisions(robot, q, sc.obstacles, link_radius=3.0)
    assert rep.min_clearance_mm.min() > 0.0 and not rep.any.any()
    pts = snakeik.fk_joints(robot, q)
    caps = np.stack([pts[:, :-1], pts[:, 1:]], axis=2).reshape(-1, 2, 3)
    caps = caps[np.linalg.norm(caps[:, 1] - caps[:, 0], axis=1) > 1e-9]
    for mesh in sc.meshes:
        assert (_coal_distances(mesh, caps, 3.0) > 0.0).all(), mesh.name
        tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        assert not tm.contains(caps.reshape(-1, 3)).any(), mesh.name


def test_teleop_guard_keeps_the_links_off_organ_meshes() -> None:
    from snakeik.motion.teleop import Teleop

    sc = load_scene("abdomen_demo")
    robot = sc.make_robot()
    start = snakeik.solve(robot, sc.via_points()[:1], criterion="clearance", obstacles=sc.obstacles).q[0]
    tp = Teleop(robot, q0=start, obstacles=sc.obstacles, clearance_mm=1.0, rate=1000.0)
    assert tp._tick is not None  # the compiled tick, its guard on the meshes' fields
    stomach = sc.meshes[1].vertices.mean(axis=0)
    stream = np.linspace(sc.via_points()[0], stomach, 3000)  # a target driven into the stomach
    q = np.array([np.asarray(tp.step(t), dtype=float) for t in stream])
    rep = check_collisions(robot, q, sc.obstacles, link_radius=sc.link_radius)
    assert rep.min_clearance_mm.min() >= 1.0  # the guard's clearance, kept by every command
    assert tp.status.name == "BLOCKED"  # it brakes rather than enter the organ


def test_follow_the_lead_inside_the_lumen_mesh() -> None:
    """The snake inside the phantom's lumen (an open tube mesh): every link of every state clear of the wall
    and the organs, the wall clearance from the mesh equal to the analytic tube's within the tessellation,
    and coal's distances equal to ours."""
    from snakeik.model.presets import preset
    from snakeik.motion.follow import follow_metrics, load_follow_scene, plan_follow

    fs = load_follow_scene("abdomen_follow")
    robot = preset(fs.scene.robot)
    plan = plan_follow(robot, fs.centerline, step_mm=16.03)
    met = follow_metrics(
        plan, obstacles=fs.obstacles, link_radius=fs.link_radius, lumen_radius=fs.lumen_radius
    )
    assert met.tip_error_mm.max() < 1e-6
    assert not met.collisions and met.clearance_mm.min() > 0.0
    J = plan.joints  # (T, n + 1, 3)
    wall = met.clearance_mm[..., fs.scene.names.index("lumen_wall")]
    # the analytic wall clearance of a link: radius - r - its largest distance from the center-line arc,
    # in the patient frame (the registration is rigid); links outside the lumen (x < 0) are left out
    reg = fs.scene.registration
    assert reg is not None
    inv = np.linalg.inv(reg.matrix)
    t = np.linspace(0.0, 1.0, 401)[:, None]
    inside = (J[:, :-1, 0] > 1.0) & (J[:, 1:, 0] > 1.0)
    (cx, cy, cz), radius, _ = phantom.LUMEN_ARC
    for s, i in zip(*np.nonzero(inside), strict=True):
        seg = J[s, i] + t * (J[s, i + 1] - J[s, i])
        lps = seg @ inv[:3, :3].T + inv[:3, 3]
        off = np.hypot(np.hypot(lps[:, 0] - cx, lps[:, 1] - cy) - radius, lps[:, 2] - cz)
        analytic = phantom.LUMEN_RADIUS_MM - fs.link_radius - off.max()
        # the tube's facets lie at most 14 (1 - cos(pi / 32)) = 0.067 mm inside the analytic wall
        assert analytic - 0.08 <= wall[s, i] <= analytic + 1e-3, (s, i)
    pts = J.reshape(-1, 3)
    caps = np.stack([J[:, :-1], J[:, 1:]], axis=2).reshape(-1, 2, 3)
    keep = np.linalg.norm(caps[:, 1] - caps[:, 0], axis=1) > 1e-9
    for k, mesh in enumerate(fs.scene.meshes):
        theirs = _coal_distances(mesh, caps[keep], fs.link_radius)
        assert (theirs > 0.0).all(), mesh.name
        ours = met.clearance_mm[..., len(fs.scene.obstacles.spheres) + k].reshape(-1)[keep]
        if mesh.interior == "surface":  # the wall: coal and snakeik measure the same unsigned distance
            np.testing.assert_allclose(ours, theirs, atol=1e-6)
    assert len(pts) > 100
    # the lead's IK choosing by clearance: the meshes measured in the world from the lead's moving base
    by_clearance = plan_follow(
        robot, fs.centerline, step_mm=16.03, criterion="clearance", obstacles=fs.obstacles
    )
    met2 = follow_metrics(by_clearance, obstacles=fs.obstacles, link_radius=fs.link_radius)
    assert met2.tip_error_mm.max() < 1e-6 and not met2.collisions
    assert met2.clearance_mm.min() >= met.clearance_mm.min() - 1e-9


def test_approach_map_among_organ_meshes_is_conservative() -> None:
    """The approach map of a lesion in abdomen_demo: a direction called feasible has its pose clear of every
    organ mesh by the exact check, and the map's clearance never exceeds the exact one."""
    from snakeik.ik.approach import approach_map

    sc = load_scene("abdomen_demo")
    robot = sc.make_robot()
    amap = approach_map(robot, [60.0, 0.0, 40.0], 20.0, sc.obstacles, count=600, link_radius=sc.link_radius)
    assert amap.feasible.sum() > 50 and (~amap.feasible & amap.reached).sum() > 20  # the organs matter
    for i in np.nonzero(amap.reached)[0]:
        exact = check_collisions(
            robot.with_insertion(float(amap.insertion[i])),
            amap.q[i],
            sc.obstacles,
            link_radius=sc.link_radius,
        ).min_clearance_mm
        assert amap.clearance_mm[i] <= float(exact) + 1e-6
        if amap.feasible[i]:
            assert float(exact) > 0.0


SWEEP_SPEC = """
name = "anatomy"
seed = 3
scenes = ["abdomen_demo"]

[design]
connecting_mm = [11.0]
proper_mm = [45.0, 53.12]
lead_links = [4]
link_radius_mm = [3.0]

[targets]
type = "box"
lo = [40.0, -40.0, 20.0]
hi = [110.0, 40.0, 70.0]
shape = [6, 6, 6]
subsample = 30

[metrics]
clearance_mm = 1.0
clearance_samples = 8
torque = false

[execution]
designs_per_task = 1
"""


def test_sweep_in_a_mesh_scene_serial_equals_cluster(tmp_path: Path) -> None:
    import pickle

    from snakeik.sweep.execute import run_sweep
    from snakeik.sweep.spec import load_spec
    from snakeik.sweep.store import results_as_rows

    # the meshes travel to the workers: pickled without their compiled parts, rebuilt there
    mesh = load_scene("abdomen_demo").meshes[1]
    back = pickle.loads(pickle.dumps(mesh))
    pts = np.random.default_rng(0).uniform(-60.0, 60.0, (50, 3))
    np.testing.assert_array_equal(back.signed_distance(pts), mesh.signed_distance(pts))
    (tmp_path / "spec.toml").write_text(SWEEP_SPEC)
    spec = load_spec(tmp_path / "spec.toml")
    run_sweep(spec, tmp_path / "serial", workers=0)
    run_sweep(spec, tmp_path / "cluster", workers=1)
    serial, cluster = results_as_rows(tmp_path / "serial"), results_as_rows(tmp_path / "cluster")
    assert len(serial) == 2
    for a, b in zip(
        sorted(serial, key=lambda r: r["key"]), sorted(cluster, key=lambda r: r["key"]), strict=True
    ):
        assert a["clear_fraction"] == b["clear_fraction"]
        assert 0.0 < a["clear_fraction"] <= a["reach_fraction"]
