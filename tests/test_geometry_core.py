"""The compiled distance geometry (``cpp/src/geometry.cpp``) against numpy formulations written here and in
``snakeik.model.geometry.segment_point_distance``: capsule-sphere clearances (ordinary, degenerate links,
coordinates near the float range) and point-polyline distances (brute force over every segment)."""

from __future__ import annotations

import numpy as np
import pytest

import snakeik._core as _core
from snakeik.model.geometry import capsule_sphere_clearance, segment_point_distance


def brute_polyline(p: np.ndarray, curve: np.ndarray) -> np.ndarray:
    a, b = curve[:-1], curve[1:]
    ab = b - a
    L2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    q = p[:, None, :]
    w = np.clip(np.einsum("nmj,mj->nm", q - a, ab) / L2, 0.0, 1.0)
    d = q - (a + w[..., None] * ab)
    return np.sqrt(np.einsum("nmj,nmj->nm", d, d).min(axis=1))


@pytest.mark.parametrize("scale", [1.0, 1e-6, 1e290])
def test_capsule_sphere_clearance_is_the_segment_distance_minus_the_radii(scale):
    rng = np.random.default_rng(int(np.log10(scale) + 400))
    pts = rng.uniform(-100, 100, (50, 6, 3)) * scale
    pts[:, 2] = pts[:, 1]  # a degenerate link
    centers = rng.uniform(-100, 100, (7, 3)) * scale
    radii = rng.uniform(0, 20, 7) * scale
    got = capsule_sphere_clearance(pts, centers, radii, 3.0 * scale)
    assert got.shape == (50, 5, 7)
    want = segment_point_distance(pts[:, :-1, None], pts[:, 1:, None], centers) - radii - 3.0 * scale
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * scale)
    # any leading shape; no spheres
    again = capsule_sphere_clearance(pts[:2].reshape(2, 1, 6, 3), centers, radii, 3.0 * scale)
    np.testing.assert_array_equal(again, got[:2].reshape(2, 1, 5, 7))
    assert capsule_sphere_clearance(pts, np.zeros((0, 3)), np.zeros(0)).shape == (50, 5, 0)


def test_point_polyline_distance_equals_brute_force():
    rng = np.random.default_rng(0)
    for trial in range(200):
        M, N = int(rng.integers(1, 1500)), int(rng.integers(1, 400))
        t = np.linspace(0, 1, M)[:, None]
        curve = np.c_[np.cos(3 * t), np.sin(5 * t), t] * rng.uniform(1, 100) + rng.normal(0, 0.01, (M, 3))
        if trial % 7 == 0 and M > 2:
            curve[1] = curve[0]  # a repeated vertex
        p = curve[rng.integers(M, size=N)] + rng.normal(0, rng.choice([1e-9, 1e-3, 1, 30]), (N, 3))
        got = _core.point_polyline_distance(p, curve)
        want = brute_polyline(p, curve) if M > 1 else np.linalg.norm(p - curve[0], axis=1)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13)
    with pytest.raises(ValueError, match="curve"):
        _core.point_polyline_distance(np.zeros((2, 3)), np.zeros((0, 3)))
