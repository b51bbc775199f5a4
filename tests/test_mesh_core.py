"""The compiled mesh queries (snakeik._core.Mesh) through MeshObstacle, with numpy only (no trimesh):
cube cases by hand, an independent numpy brute force on a sphere mesh, the conservative path, bad
meshes refused in one line.  Also run under ASan/UBSan in CI."""

from __future__ import annotations

import numpy as np
import pytest

from snakeik.safety.meshes import MeshObstacle

CUBE_V = np.array(
    [[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0], [0, 0, 10], [10, 0, 10], [10, 10, 10], [0, 10, 10]],
    float,
)
CUBE_F = np.array(
    [
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ]
)


def octasphere(levels: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """A subdivided octahedron pushed onto a sphere: closed, outward (numpy only)."""
    v = [np.array(p, float) for p in ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1])]
    f = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    for _ in range(levels):
        mid: dict[tuple[int, int], int] = {}

        def m(a: int, b: int, mid: dict[tuple[int, int], int] = mid) -> int:
            key = (min(a, b), max(a, b))
            if key not in mid:
                v.append((v[a] + v[b]) / 2)
                mid[key] = len(v) - 1
            return mid[key]

        f = [
            t
            for a, b, c in f
            for t in (
                (a, m(a, b), m(c, a)),
                (b, m(b, c), m(a, b)),
                (c, m(c, a), m(b, c)),
                (m(a, b), m(b, c), m(c, a)),
            )
        ]
    vv = np.array(v)
    return radius * vv / np.linalg.norm(vv, axis=1, keepdims=True), np.array(f, dtype=np.int64)


def point_triangle_distances(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance from points (k, 3) to one triangle by dense barycentric sampling + the exact plane case."""
    a, b, c = tri
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    # projection inside -> plane distance; else the nearest edge point (exact segment projection)
    out = np.full(len(p), np.inf)
    for u, w in ((a, b), (b, c), (c, a)):
        t = np.clip(((p - u) @ (w - u)) / ((w - u) @ (w - u)), 0, 1)
        out = np.minimum(out, np.linalg.norm(p - (u + t[:, None] * (w - u)), axis=1))
    proj = p - ((p - a) @ n)[:, None] * n
    m = np.stack([b - a, c - a], axis=1)
    lam = np.linalg.lstsq(m, (proj - a).T, rcond=None)[0]
    inside = (lam >= 0).all(axis=0) & (lam.sum(axis=0) <= 1)
    out[inside] = np.minimum(out[inside], np.abs((p[inside] - a) @ n))
    return out


def test_cube_signed_distances_by_hand() -> None:
    box = MeshObstacle(CUBE_V, CUBE_F, "box")
    pts = np.array([[5, 5, 20], [5, 5, 5], [1, 2, 3], [13, 14, 5], [13, 14, 15]], float)
    np.testing.assert_allclose(box.signed_distance(pts), [10, -5, -1, 5, np.sqrt(50)], atol=1e-12)
    caps = np.array(
        [[[-5, 5, 5], [15, 5, 5]], [[-2, 13, 4], [12, 13, 6]], [[12, 12, 12], [20, 12, 12]]], float
    )
    np.testing.assert_allclose(
        box.capsule_clearance(caps, 1.5)[:, 0], [-6.5, 1.5, np.sqrt(12) - 1.5], atol=1e-6
    )
    assert box.volume_mm3 == pytest.approx(1000.0)


def test_sphere_mesh_against_numpy_brute_force() -> None:
    v, f = octasphere(3, 25.0)  # 512 triangles
    mesh = MeshObstacle(v, f, "ball")
    rng = np.random.default_rng(0)
    pts = rng.uniform(-40, 40, (300, 3))
    brute = np.min([point_triangle_distances(pts, v[t]) for t in f], axis=0)
    r = np.linalg.norm(pts, axis=1)
    sd = mesh.signed_distance(pts)
    np.testing.assert_allclose(np.abs(sd), brute, atol=1e-9)
    sure = (r < 0.9 * 25.0) | (r > 25.0)  # inside the facets' inscribed ball, or beyond the vertices
    assert ((sd < 0) == (r < 25.0))[sure].all()


def test_fast_path_and_batch() -> None:
    v, f = octasphere(4, 30.0)
    mesh = MeshObstacle(v, f, "ball")
    rng = np.random.default_rng(1)
    chains = rng.uniform(-50, 50, (200, 3, 3))
    exact = mesh.capsule_clearance(chains, 2.0)
    for tol in (0.1, 1.0):
        fast = mesh.capsule_clearance(chains, 2.0, tolerance_mm=tol)
        assert (fast <= exact + 1e-6).all() and (fast >= exact - tol - 1e-6).all()
    for i in range(4):
        np.testing.assert_array_equal(mesh.capsule_clearance(chains[i], 2.0), exact[i])


def test_bad_meshes_are_refused_in_one_line() -> None:
    cases = {
        "open": (CUBE_V, CUBE_F[:-1], "solid", "not closed"),
        "flipped": (CUBE_V, np.vstack([CUBE_F[:1, ::-1], CUBE_F[1:]]), "solid", "not consistently oriented"),
        "inward": (CUBE_V, CUBE_F[:, ::-1], "solid", "volume <= 0"),
        "index": (CUBE_V, np.vstack([CUBE_F, [[0, 1, 8]]]), "surface", "outside \\[0, 8\\)"),
        "nan": (np.vstack([CUBE_V[:7], [[np.nan, 0, 0]]]), CUBE_F, "surface", "not finite"),
        "repeat": (CUBE_V, np.array([[0, 0, 1]]), "surface", "repeats a vertex"),
    }
    for key, (v, f, interior, msg) in cases.items():
        with pytest.raises(ValueError, match=msg) as info:
            MeshObstacle(v, f, f"m_{key}", interior=interior)
        assert "\n" not in str(info.value) and f"m_{key}" in str(info.value)
    open_box = MeshObstacle(CUBE_V, CUBE_F[:-1], "skin", interior="surface")
    assert open_box.signed_distance([[5.0, 5.0, 5.0]])[0] == pytest.approx(5.0)  # unsigned


def test_field_bounds_never_exceed_the_exact_clearance() -> None:
    v, f = octasphere(4, 30.0)
    mesh = MeshObstacle(v, f, "ball")
    field = mesh.field
    assert 0 < field.exact_nodes < field.node_count
    rng = np.random.default_rng(2)
    a = rng.uniform(-45, 45, (2000, 3))
    chains = np.stack([a, a + rng.uniform(-20, 20, (2000, 3))], axis=1)
    exact = mesh.capsule_clearance(chains, 2.0)[:, 0]
    lower = mesh.capsule_lower_bound(chains, 2.0)[:, 0]
    assert (lower <= exact + 1e-6).all()
    near = np.abs(exact + 2.0) < field.band_mm - np.sqrt(3.0) * field.spacing_mm
    near &= (np.abs(chains) < 59.0).all(axis=(1, 2))  # inside the grid (box +- 30 mm margin)
    assert near.sum() > 100
    assert (lower[near] >= exact[near] - field.error_mm - 1e-6).all()


def test_with_record_keeps_the_built_surface() -> None:
    box = MeshObstacle(CUBE_V, CUBE_F, "box")
    renamed = box.with_record(name="organ", approximation_mm=0.5)
    assert renamed.core is box.core and renamed.name == "organ" and renamed.approximation_mm == 0.5
    np.testing.assert_array_equal(renamed.signed_distance([[5.0, 5.0, 5.0]]), [-5.0])
    with pytest.raises(ValueError, match="changes only"):
        box.with_record(vertices=CUBE_V + 1.0)
