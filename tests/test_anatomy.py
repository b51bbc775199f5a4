"""Mesh and label-map obstacles: distances against coal and trimesh, Slicer's frame tags, NIfTI
affines, scene files with a registration, and one-line errors for bad files."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

import snakeik
from snakeik.safety.collision import check_collisions, link_clearance
from snakeik.safety.meshes import MeshObstacle, load_mesh, read_space_tag
from snakeik.safety.obstacles import MeshesNotSupported, Obstacles, Spheres
from snakeik.safety.scene import SceneError, load_scene

trimesh = pytest.importorskip("trimesh")
nib = pytest.importorskip("nibabel")
pytest.importorskip("skimage")


def bumpy_sphere(subdivisions: int = 4, radius: float = 30.0) -> tuple[np.ndarray, np.ndarray]:
    """A closed, outward, non-convex organ: an icosphere with a radial ripple, mm."""
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(m.vertices)
    r = radius * (1.0 + 0.08 * np.sin(4.0 * v[:, 0]) * np.cos(3.0 * v[:, 1]))
    return v * r[:, None], np.asarray(m.faces, dtype=np.int64)


@pytest.fixture(scope="module")
def organ() -> MeshObstacle:
    v, f = bumpy_sphere()
    return MeshObstacle(v, f, "organ")


def random_capsules(rng: np.random.Generator, n: int, spread: float = 70.0) -> np.ndarray:
    a = rng.uniform(-spread, spread, (n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.stack([a, a + 53.12 * d], axis=1)


# ---------------------------------------------------------------- distances against outside references


def test_clear_capsule_distance_equals_coal(organ: MeshObstacle) -> None:
    coal = pytest.importorskip("coal")
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(organ.faces), len(organ.vertices))
    bvh.addVertices(np.asarray(organ.vertices))
    bvh.addTriangles(np.asarray(organ.faces))
    bvh.endModel()
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-12  # coal's default 1e-6 is relative: ~3e-5 mm at 60 mm
    rng = np.random.default_rng(1)
    caps = random_capsules(rng, 300)
    ours = organ.capsule_clearance(caps, 3.0)[:, 0]
    # coal measures a mesh as a surface: links with an end inside the organ (trimesh's ray test) are ours only
    tm = trimesh.Trimesh(organ.vertices, organ.faces, process=False)
    inside = tm.contains(caps.reshape(-1, 3)).reshape(-1, 2).any(axis=1)
    assert (ours[inside] < -3.0).all()
    checked = 0
    for (a, b), mine in zip(caps[~inside], ours[~inside], strict=True):
        z = (b - a) / np.linalg.norm(b - a)
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        rot = np.column_stack([x, np.cross(z, x), z])
        res = coal.DistanceResult()
        d = coal.distance(
            coal.Capsule(3.0, 53.12),
            coal.Transform3s(rot, 0.5 * (a + b)),
            bvh,
            coal.Transform3s(),
            coal.DistanceRequest(),
            res,
        )
        if d > 1e-3:  # both clear: the same surface gap
            assert abs(mine - d) <= 1e-6, (a, b, mine, d)
            checked += 1
        else:
            assert mine <= 1e-6  # coal sees contact: so do we
    assert checked > 200


def test_signed_distance_equals_trimesh(organ: MeshObstacle) -> None:
    rng = np.random.default_rng(2)
    pts = rng.uniform(-45.0, 45.0, (2000, 3))
    tm = trimesh.Trimesh(organ.vertices, organ.faces, process=False)
    theirs = -trimesh.proximity.signed_distance(tm, pts)  # trimesh: positive inside
    ours = organ.signed_distance(pts)
    np.testing.assert_allclose(ours, theirs, atol=1e-6)
    assert (ours < 0).sum() > 200 and (ours > 0).sum() > 1000


def test_penetration_depth_is_bracketed_by_dense_samples(organ: MeshObstacle) -> None:
    # clearance = min over the axis of sd - r: dense samples bound it from above, and by the
    # 1-Lipschitz property of sd the sampled minimum is at most half a sample spacing too high
    rng = np.random.default_rng(3)
    caps = random_capsules(rng, 60, spread=30.0)
    t = np.linspace(0.0, 1.0, 2001)
    ours = organ.capsule_clearance(caps, 2.0)[:, 0]
    hits = 0
    for (a, b), mine in zip(caps, ours, strict=True):
        samples = organ.signed_distance(a + t[:, None] * (b - a)).min() - 2.0
        spacing = np.linalg.norm(b - a) / (len(t) - 1)
        assert samples - 0.5 * spacing - 1e-6 <= mine <= samples + 1e-6
        hits += mine < -2.0
    assert hits > 20


def test_fast_path_never_over_reports(organ: MeshObstacle) -> None:
    rng = np.random.default_rng(4)
    caps = random_capsules(rng, 400, spread=50.0)
    exact = organ.capsule_clearance(caps, 3.0)[:, 0]
    for tol in (0.05, 0.5, 2.0):
        fast = organ.capsule_clearance(caps, 3.0, tolerance_mm=tol)[:, 0]
        assert (fast <= exact + 1e-6).all()
        assert (fast >= exact - tol - 1e-6).all()


def test_cube_by_hand_and_lumen_sign() -> None:
    box = trimesh.creation.box(extents=(10.0, 10.0, 10.0))
    solid = MeshObstacle(box.vertices, box.faces, "box")
    lumen = MeshObstacle(box.vertices, box.faces, "lumen", interior="free")
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 8.0], [8.0, 9.0, 0.0], [4.0, 0.0, 0.0]])
    want = np.array([-5.0, 3.0, np.hypot(3.0, 4.0), -1.0])
    np.testing.assert_allclose(solid.signed_distance(pts), want, atol=1e-12)
    np.testing.assert_allclose(lumen.signed_distance(pts), -want, atol=1e-12)
    assert solid.volume_mm3 == pytest.approx(1000.0)


def test_batch_equals_loop(organ: MeshObstacle) -> None:
    rng = np.random.default_rng(5)
    chains = rng.uniform(-40, 40, (50, 5, 3))
    batch = organ.capsule_clearance(chains, 1.0)
    for i in range(5):
        np.testing.assert_array_equal(batch[i], organ.capsule_clearance(chains[i], 1.0))


# ---------------------------------------------------------------- files: Slicer's tags, units, bad files


def write_ascii_stl(path: Path, v: np.ndarray, f: np.ndarray, header: str) -> None:
    lines = [f"solid {header}"]
    for tri in f:
        lines += ["facet normal 0 0 0", " outer loop"]
        lines += [f"  vertex {x:.9f} {y:.9f} {z:.9f}" for x, y, z in v[tri]]
        lines += [" endloop", "endfacet"]
    lines.append("endsolid")
    path.write_text("\n".join(lines) + "\n")


def write_binary_stl(path: Path, v: np.ndarray, f: np.ndarray, header: bytes) -> None:
    with path.open("wb") as fh:
        fh.write(header.ljust(80, b"\0"))
        fh.write(struct.pack("<I", len(f)))
        for tri in f:
            fh.write(struct.pack("<12fH", 0, 0, 0, *v[tri].ravel(), 0))


def write_obj(path: Path, v: np.ndarray, f: np.ndarray, comment: str) -> None:
    body = (
        [f"#  {comment}", ""]
        + [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in v]
        + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    )
    path.write_text("\n".join(body) + "\n")


def write_ply(path: Path, v: np.ndarray, f: np.ndarray, comment: str) -> None:
    head = [
        "ply",
        "format ascii 1.0",
        "comment VTK generated PLY File",
        f"comment {comment}",
        f"element vertex {len(v)}",
        "property float x",
        "property float y",
        "property float z",
        f"element face {len(f)}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    body = [f"{x:.17g} {y:.17g} {z:.17g}" for x, y, z in v] + [f"3 {a} {b} {c}" for a, b, c in f]
    path.write_text("\n".join(head + body) + "\n")


@pytest.fixture()
def small_organ() -> tuple[np.ndarray, np.ndarray]:
    v, f = bumpy_sphere(subdivisions=2, radius=20.0)
    return v + np.array([10.0, -20.0, 30.0]), f


def test_slicer_tags_in_every_format(tmp_path: Path, small_organ: tuple[np.ndarray, np.ndarray]) -> None:
    v, f = small_organ
    files = {
        "a.stl": lambda p: write_ascii_stl(p, v, f, "3D Slicer output. SPACE=RAS"),
        "b.stl": lambda p: write_binary_stl(p, v, f, b"3D Slicer output. SPACE=RAS"),
        "c.obj": lambda p: write_obj(p, v, f, "3D Slicer output. SPACE=RAS"),
        "d.ply": lambda p: write_ply(p, v, f, "SPACE=RAS"),
    }
    lps = v * np.array([-1.0, -1.0, 1.0])  # RAS -> LPS
    for name, write in files.items():
        p = tmp_path / name
        write(p)
        assert read_space_tag(p) == "RAS", name
        mesh = load_mesh(p, units="mm")
        assert mesh.closed and mesh.interior == "solid"
        # the same surface, in LPS (vertex order may change with the merge)
        tm = trimesh.Trimesh(lps, f, process=False)
        assert np.abs(trimesh.proximity.closest_point(tm, mesh.vertices)[1]).max() < 1e-4, name
        with pytest.raises(ValueError, match=r"says SPACE=RAS but space = 'LPS'"):
            load_mesh(p, units="mm", space="LPS")
    write_obj(tmp_path / "late.obj", v, f, "made elsewhere")
    (tmp_path / "late.obj").write_text((tmp_path / "late.obj").read_text() + "# SPACE=LPS\n")
    assert (
        read_space_tag(tmp_path / "late.obj") is None
    )  # only the leading comment block counts (as in Slicer)


def test_bad_mesh_files_get_one_line_errors(
    tmp_path: Path, small_organ: tuple[np.ndarray, np.ndarray]
) -> None:
    v, f = small_organ
    good = tmp_path / "organ.obj"
    write_obj(good, v, f, "SPACE=LPS")
    cases: dict[str, tuple[Path, dict[str, object], str]] = {}
    with pytest.raises(FileNotFoundError, match="not found"):
        load_mesh(tmp_path / "missing.stl", units="mm", space="LPS")
    nofr = tmp_path / "noframe.obj"
    write_obj(nofr, v, f, "no tag")
    cases["noframe"] = (nofr, {"units": "mm"}, "states no frame")
    cases["metres"] = (good, {"units": "m"}, r"a file in mm read as metres")
    tiny = tmp_path / "tiny.obj"
    write_obj(tiny, v / 1000.0, f, "SPACE=LPS")
    cases["tiny"] = (tiny, {"units": "mm"}, r"in metres read as mm")
    nan = tmp_path / "nan.obj"
    vn = v.copy()
    vn[3, 1] = np.nan
    write_obj(nan, vn, f, "SPACE=LPS")
    cases["nan"] = (nan, {"units": "mm"}, "not finite")
    empty = tmp_path / "empty.stl"
    empty.write_text("solid SPACE=LPS\nendsolid\n")
    cases["empty"] = (empty, {"units": "mm"}, "no triangles|cannot read")
    nm = tmp_path / "fin.obj"
    fin = np.vstack([f, [[f[0, 0], f[0, 1], len(v)]]])  # a third face on one edge
    write_obj(nm, np.vstack([v, [[0.0, 0.0, 0.0]]]), fin, "SPACE=LPS")
    cases["nonmanifold"] = (nm, {"units": "mm"}, "not manifold")
    holed = tmp_path / "holed.obj"
    write_obj(holed, v, f[1:], "SPACE=LPS")
    cases["open solid"] = (holed, {"units": "mm", "interior": "solid"}, "needs a closed surface")
    for key, (path, kwargs, msg) in cases.items():
        with pytest.raises(ValueError, match=msg) as info:
            load_mesh(path, **kwargs)  # type: ignore[arg-type]
        assert "\n" not in str(info.value) and path.name in str(info.value), key
    opened = load_mesh(holed, units="mm")
    assert not opened.closed and opened.interior == "surface"
    assert (opened.signed_distance(v.mean(axis=0, keepdims=True)) > 0).all()  # unsigned


# ---------------------------------------------------------------- label maps


def ball_labels(
    tmp_path: Path, *, qform_only: bool = False, units: str = "mm"
) -> tuple[Path, np.ndarray, float]:
    """A NIfTI with label 5 = a ball of radius 12 mm centered at a known RAS point, rotated, anisotropic."""
    sp = np.array([0.8, 0.9, 1.5])
    th = 0.3
    rot = np.array([[np.cos(th), -np.sin(th), 0.0], [np.sin(th), np.cos(th), 0.0], [0.0, 0.0, 1.0]])
    aff = np.eye(4)
    aff[:3, :3] = rot * sp
    shape = (56, 56, 36)
    center = np.array([20.0, -30.0, 40.0])
    aff[:3, 3] = center - aff[:3, :3] @ (np.array(shape) / 2)
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), -1).reshape(-1, 3)
    ras = ijk @ aff[:3, :3].T + aff[:3, 3]
    lab = np.where(np.linalg.norm(ras - center, axis=1) <= 12.0, 5, 0).reshape(shape).astype(np.uint8)
    lab[0:3, 0:3, 0:3] = 2  # another label in a corner
    scale = {"mm": 1.0, "meter": 1e-3}[units]
    a = aff.copy()
    a[:3] *= scale
    img = nib.Nifti1Image(lab, None)
    if qform_only:
        img.set_qform(a, code=1)
        img.set_sform(None, code=0)
    else:
        img.set_sform(a, code=2)
        img.set_qform(None, code=0)
    img.header.set_xyzt_units(units)
    p = tmp_path / f"seg_{units}_{int(qform_only)}.nii.gz"
    nib.save(img, p)
    return p, center, float(np.linalg.norm(sp))


def test_label_map_surface_is_placed_by_the_affine(tmp_path: Path) -> None:
    from snakeik.safety.labelmaps import mesh_from_labels

    for kwargs in ({}, {"qform_only": True}, {"units": "meter"}):
        path, center, diag = ball_labels(tmp_path, **kwargs)  # type: ignore[arg-type]
        mesh = mesh_from_labels(path, 5)
        lps = center * np.array([-1.0, -1.0, 1.0])
        r = np.linalg.norm(mesh.vertices - lps, axis=1)
        # the contour of a voxelized ball lies within one voxel diagonal of the sphere
        assert np.abs(r - 12.0).max() <= diag, kwargs
        assert mesh.closed and mesh.interior == "solid" and mesh.approximation_mm == 0.0
        assert mesh.signed_distance(lps[None])[0] == pytest.approx(-12.0, abs=diag)
        assert mesh.volume_mm3 == pytest.approx(4.0 / 3.0 * np.pi * 12.0**3, rel=0.05)
    coarse = mesh_from_labels(path, 5, smooth=5, step=2)
    assert 0.0 < coarse.approximation_mm < 3.0 and len(coarse) < len(mesh)
    with pytest.raises(ValueError, match=r"label 7 is absent \(labels present: 2, 5\)"):
        mesh_from_labels(path, 7)
    with pytest.raises(ValueError, match="RAS\\+ by definition"):
        mesh_from_labels(path, 5, space="LPS")
    with pytest.raises(ValueError, match="says its lengths are in meter"):
        mesh_from_labels(path, 5, units="mm")
    img = nib.load(path)
    bare = nib.Nifti1Image(np.asanyarray(img.dataobj), None)
    bare.set_sform(None, code=0)
    bare.set_qform(None, code=0)
    nib.save(bare, tmp_path / "bare.nii")
    with pytest.raises(ValueError, match="neither an sform nor a qform"):
        mesh_from_labels(tmp_path / "bare.nii", 5)


# ---------------------------------------------------------------- scenes


def scene_text(**extra: str) -> str:
    text = """
name = "anatomy"
robot = "paper-4link"
link_radius_mm = 3.0

[path]
type = "points"
points = [[60.0, 20.0, 30.0]]

[[obstacles]]
name = "ball"
center = [100.0, 0.0, 0.0]
radius = 5.0

[[obstacles]]
name = "liver"
mesh = "organ.obj"
units = "mm"

[[obstacles]]
name = "kidney"
labels = "seg.nii.gz"
label = 5
"""
    for body in extra.values():
        text += body
    return text


@pytest.fixture()
def scene_dir(tmp_path: Path, small_organ: tuple[np.ndarray, np.ndarray]) -> Path:
    v, f = small_organ
    write_obj(tmp_path / "organ.obj", v, f, "3D Slicer output. SPACE=LPS")
    path, _, _ = ball_labels(tmp_path)
    path.rename(tmp_path / "seg.nii.gz")
    return tmp_path


MATRIX = """
[registration]
matrix = [[0.0, -1.0, 0.0, 40.0], [1.0, 0.0, 0.0, 5.0], [0.0, 0.0, 1.0, -10.0], [0.0, 0.0, 0.0, 1.0]]
"""


def test_scene_with_meshes_labels_and_matrix(
    scene_dir: Path, small_organ: tuple[np.ndarray, np.ndarray]
) -> None:
    (scene_dir / "s.toml").write_text(scene_text(reg=MATRIX))
    sc = load_scene(scene_dir / "s.toml")
    assert sc.names == ("ball", "liver", "kidney")
    assert len(sc.obstacles) == 3 and len(sc.meshes) == 2
    m = np.array([[0.0, -1.0, 0.0, 40.0], [1.0, 0.0, 0.0, 5.0], [0.0, 0.0, 1.0, -10.0]])
    v, _ = small_organ
    liver = sc.meshes[0]
    np.testing.assert_allclose(
        np.sort(liver.vertices, axis=0), np.sort(v @ m[:, :3].T + m[:, 3], axis=0), atol=1e-6
    )
    robot = sc.make_robot()
    q = np.random.default_rng(6).uniform(-np.pi, np.pi, (20, 4))
    rep = check_collisions(robot, q, sc.obstacles, link_radius=3.0)
    assert rep.clearance_mm.shape == (20, 4, 3)
    # the mesh columns are each mesh's own capsule clearance of the chain's links
    pts = snakeik.fk_joints(robot, q)
    np.testing.assert_allclose(rep.clearance_mm[..., 1], liver.capsule_clearance(pts, 3.0), atol=0)
    np.testing.assert_allclose(link_clearance(robot, q, sc, link_radius=3.0), rep.clearance_mm, atol=0)
    with pytest.raises(MeshesNotSupported, match=r"'liver', 'kidney'"):
        Spheres.coerce(sc)
    with pytest.raises(MeshesNotSupported):
        _ = sc.centers
    with pytest.raises(MeshesNotSupported):
        check_collisions(robot, q, sc.obstacles, detector="paper")
    # written back and read again: the same obstacles
    out = sc.save(scene_dir / "copy.json")
    back = load_scene(out)
    assert back.names == sc.names
    np.testing.assert_allclose(back.meshes[1].vertices, sc.meshes[1].vertices, atol=1e-9)


def test_scene_registration_by_fiducials_reports_fre(scene_dir: Path) -> None:
    rng = np.random.default_rng(7)
    patient = rng.uniform(-40, 40, (6, 3)) + np.array([10.0, -20.0, 30.0])
    m = np.array([[0.0, -1.0, 0.0, 40.0], [1.0, 0.0, 0.0, 5.0], [0.0, 0.0, 1.0, -10.0]])
    noise = rng.normal(scale=0.2, size=patient.shape)
    robot_pts = patient @ m[:, :3].T + m[:, 3] + noise
    reg = f"\n[registration]\npatient = {patient.tolist()}\nrobot = {robot_pts.tolist()}\n"
    (scene_dir / "f.toml").write_text(scene_text(reg=reg))
    sc = load_scene(scene_dir / "f.toml")
    assert sc.registration is not None and sc.registration.fiducials == 6
    resid = sc.registration.apply(patient) - robot_pts
    assert sc.registration.fre_mm == pytest.approx(float(np.sqrt((resid**2).sum(axis=1).mean())), rel=1e-12)
    assert 0.05 < sc.registration.fre_mm < 0.4


def test_scene_errors_name_file_and_key(scene_dir: Path) -> None:
    bad = {
        "no registration": (scene_text(), "are in patient coordinates: add a \\[registration\\]"),
        "not rigid": (
            scene_text(reg="\n[registration]\nmatrix = [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n"),
            "registration: matrix must be rigid",
        ),
        "mirror": (
            scene_text(reg="\n[registration]\nmatrix = [[-1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n"),
            "matrix must be rigid",
        ),
        "both": (scene_text(reg=MATRIX + "patient = [[0,0,0]]\n"), "give either 'matrix'"),
        "collinear": (
            scene_text(
                reg="\n[registration]\npatient = [[0,0,0],[1,1,1],[2,2,2]]\n"
                "robot = [[0,0,0],[1,1,1],[2,2,2]]\n"
            ),
            "collinear",
        ),
        "units missing": (scene_text(reg=MATRIX).replace('units = "mm"\n', ""), "units must be given"),
        "unknown key": (
            scene_text(reg=MATRIX).replace('units = "mm"', 'units = "mm"\ncolour = 1'),
            "unknown key",
        ),
        "two kinds": (
            scene_text(reg=MATRIX).replace('mesh = "organ.obj"', 'mesh = "organ.obj"\ncenter = [0,0,0]'),
            "give one of",
        ),
        "missing file": (scene_text(reg=MATRIX).replace("organ.obj", "gone.obj"), "not found"),
        "far away": (
            scene_text(reg=MATRIX.replace("40.0]", "40000.0]")).replace(
                'robot = "paper-4link"', 'robot = "limited.json"'
            ),
            "from the robot's base after registration",
        ),
        "frame mix-up": (
            scene_text(
                reg="\n[registration]\npatient = [[900,0,0],[1000,0,0],[900,100,0],[900,0,100]]\n"
                "robot = [[0,0,0],[100,0,0],[0,100,0],[0,0,100]]\n"
            ),
            "from the patient fiducials",
        ),
    }
    (scene_dir / "limited.json").write_text(_limited_robot_json())
    for key, (text, msg) in bad.items():
        (scene_dir / "bad.toml").write_text(text)
        with pytest.raises(SceneError, match=msg) as info:
            load_scene(scene_dir / "bad.toml")
        assert str(info.value).startswith("bad.toml"), key
        assert "\n" not in str(info.value), key


def _limited_robot_json() -> str:
    import json

    d = snakeik.preset("paper-4link").to_dict()
    d["insertion_limits"] = [-20.0, 20.0]
    return json.dumps(d)


def test_obstacles_coerce_forms(organ: MeshObstacle) -> None:
    both = Obstacles(Spheres([[0.0, 0.0, 100.0]], [4.0], ("s",)), (organ,))
    assert Obstacles.coerce(both) is both
    assert Obstacles.coerce(organ).names == ("organ",)
    assert Obstacles.coerce([organ]).meshes == (organ,)
    assert Obstacles.coerce(([[0.0, 0.0, 0.0]], [1.0])).names == ("obstacle1",)
    robot = snakeik.preset("paper-4link")
    rep = check_collisions(robot, np.zeros(4), both, link_radius=1.0)
    assert rep.names == ("s", "organ") and rep.clearance_mm.shape == (4, 2)
    with pytest.raises(MeshesNotSupported, match="'organ'"):
        Spheres.coerce(both)


# ---------------------------------------------------------------- the clearance criterion on meshes


def test_clearance_criterion_on_a_mesh_matches_the_sphere_it_approximates() -> None:
    # an icosphere of 5,120 faces lies within 0.012 mm inside its sphere: the criterion's choice on the
    # mesh must be as clear as on the sphere, up to that and the error of the field the search compares by
    m = trimesh.creation.icosphere(subdivisions=4, radius=15.0)
    center = np.array([60.0, 40.0, 0.0])
    ball = MeshObstacle(np.asarray(m.vertices) + center, m.faces, "ball")
    sagitta = 15.0 - float(np.linalg.norm(ball.vertices[ball.faces].mean(axis=1) - center, axis=1).min())
    assert sagitta < 0.05
    robot = snakeik.preset("paper-4link")
    rng = np.random.default_rng(8)
    targets = snakeik.fk(robot, rng.uniform(-np.pi, np.pi, (40, 4)))
    on_mesh = snakeik.solve(robot, targets, criterion="clearance", obstacles=ball)
    on_sphere = snakeik.solve(robot, targets, criterion="clearance", obstacles=([center], [15.0]))
    assert on_mesh.success.all() and on_sphere.success.all()
    clr_mesh = on_mesh.extras["min_clearance_mm"]
    # the reported clearance is exact: the collision check's
    rep = check_collisions(robot, on_mesh.q, ball, link_radius=3.0)
    np.testing.assert_allclose(clr_mesh, rep.min_clearance_mm, atol=1e-9)
    # as clear as the sphere's choice, measured on the mesh
    sphere_choice_on_mesh = check_collisions(robot, on_sphere.q, ball, link_radius=3.0).min_clearance_mm
    err = ball.field.error_mm
    assert (clr_mesh >= sphere_choice_on_mesh - err - 1e-6).all()
    assert np.abs(clr_mesh - on_sphere.extras["min_clearance_mm"]).max() <= sagitta + err + 1e-6


def test_clearance_criterion_with_a_moved_base_measures_meshes_in_the_world() -> None:
    # the solver works in the robot's base frame; the meshes stay in the world and the links are moved
    # into it at query time (Obstacles.mesh_frame): the answer's exact clearance is the world check's
    m = trimesh.creation.icosphere(subdivisions=3, radius=12.0)
    ball = MeshObstacle(np.asarray(m.vertices) + np.array([55.0, 35.0, 10.0]), m.faces, "ball")
    c, s = np.cos(0.4), np.sin(0.4)
    base = np.array([[c, -s, 0.0, 5.0], [s, c, 0.0, -3.0], [0.0, 0.0, 1.0, 2.0], [0.0, 0.0, 0.0, 1.0]])
    robot = snakeik.preset("paper-4link").with_base(base)
    rng = np.random.default_rng(9)
    targets = snakeik.fk(robot, rng.uniform(-np.pi, np.pi, (30, 4)))
    res = snakeik.solve(robot, targets, criterion="clearance", obstacles=ball)
    assert res.success.all()
    world = check_collisions(robot, res.q, ball, link_radius=3.0).min_clearance_mm
    np.testing.assert_allclose(res.extras["min_clearance_mm"], world, atol=1e-9)
    # and as clear as the same solve on the sphere the mesh approximates, up to the field's error
    sph = snakeik.solve(robot, targets, criterion="clearance", obstacles=([[55.0, 35.0, 10.0]], [12.0]))
    on_mesh = check_collisions(robot, sph.q, ball, link_radius=3.0).min_clearance_mm
    assert (world >= on_mesh - ball.field.error_mm - 1e-6).all()


def test_clearance_criterion_of_the_2n_link_solver_on_a_mesh() -> None:
    m = trimesh.creation.icosphere(subdivisions=4, radius=25.0)
    center = np.array([120.0, 60.0, 0.0])
    ball = MeshObstacle(np.asarray(m.vertices) + center, m.faces, "ball")
    robot = snakeik.preset("snake-3module")  # 6 links: the 2n-link solver
    rng = np.random.default_rng(3)
    targets = snakeik.fk(robot, rng.uniform(-1.5, 1.5, (20, robot.n)))
    on_mesh = snakeik.solve(robot, targets, criterion="clearance", obstacles=ball)
    on_sphere = snakeik.solve(robot, targets, criterion="clearance", obstacles=([center], [25.0]))
    assert on_mesh.success.all() and on_sphere.success.all()
    clr = on_mesh.extras["min_clearance_mm"]
    np.testing.assert_allclose(clr, check_collisions(robot, on_mesh.q, ball).min_clearance_mm, atol=1e-9)
    # the search is greedy over sampled perturbations of its start (the solve with criterion "closest"
    # and no refinement): each kept step raises the conservative clearance, so every answer is at least
    # as clear as that start up to the field's error; the solve on the sphere the mesh approximates
    # follows other samples' verdicts (its distances differ by the tessellation), so it is compared on
    # average: no clearer than the mesh's own choice by more than the field's error
    start = snakeik.solve(robot, targets, criterion="closest", steps=0)
    start_clr = check_collisions(robot, start.q, ball).min_clearance_mm
    assert (clr >= start_clr - ball.field.error_mm - 1e-6).all()
    assert (clr > start_clr + 1.0).any()
    sphere_choice = check_collisions(robot, on_sphere.q, ball).min_clearance_mm
    assert clr.mean() >= sphere_choice.mean() - ball.field.error_mm
