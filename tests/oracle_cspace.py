"""The numpy collision checker of the planners (``snakeik.motion.cspace.ConfigChecker`` before the compiled
``snakeik._core.ConfigSpace``): the capsule clearance of batches of configurations and the level-by-level
certification of edges, written on whole arrays.  An independent second formulation for
``tests/test_cspace_core.py``; ``self`` is a ConfigChecker (its joints, spheres, meshes, limits and reach).
"""

from __future__ import annotations

import numpy as np


def clearance(self, q):
    """Minimum capsule clearance of configurations ``q (B, n)``, mm, shape (B,) (inf: no obstacles)."""
    pts = self.joints(q)
    return clearance_of_points(self, pts)


def clearance_of_points(self, pts):
    """Minimum clearance of chains given by their joint points ``(B, n + 1, 3)``, mm."""
    B = pts.shape[0]
    out = np.full(B, np.inf)
    for mesh in self.meshes:
        out = np.minimum(out, mesh.capsule_lower_bound(pts, self.link_radius).min(axis=-1))
    if self.radii.size == 0:
        return out
    # one component at a time: fewer, larger numpy operations than einsum over (..., 3)
    ax, ay, az = (pts[:, :-1, k, None] for k in range(3))
    ux, uy, uz = (pts[:, 1:, k, None] - pts[:, :-1, k, None] for k in range(3))
    cx, cy, cz = self.centers[:, 0], self.centers[:, 1], self.centers[:, 2]
    wx, wy, wz = cx - ax, cy - ay, cz - az
    L2 = ux * ux + uy * uy + uz * uz
    t = np.minimum(np.maximum((wx * ux + wy * uy + wz * uz) / np.maximum(L2, 1e-300), 0.0), 1.0)
    dx, dy, dz = wx - t * ux, wy - t * uy, wz - t * uz
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    spheres = (dist - self.radii).reshape(B, -1).min(axis=1)
    return np.minimum(spheres, out)


def edges_valid(self, a, b, *, initial=32):
    """Edges ``a (E, n) -> b (E, n)`` whose every configuration keeps ``required_mm``, shape (E,).

    Certified, not sampled: between two configurations of an edge whose points move at
    most ``h`` mm apart, with clearances ``c0`` and ``c1`` at the ends, the clearance
    stays >= ``(c0 + c1 - h) / 2`` (1-Lipschitz).  Each edge starts with ``initial``
    intervals; intervals not yet certified are split in four, all edges in one numpy pass
    per level, until every interval is certified or a sample is below ``required_mm``
    (invalid).  Far from obstacles an edge costs a handful of samples.
    """
    a = np.asarray(a, dtype=float).reshape(-1, self.n)
    b = np.asarray(b, dtype=float).reshape(-1, self.n)
    E = a.shape[0]
    ok = np.ones(E, dtype=bool)
    if E == 0 or self.free:
        ok &= self.in_limits(a) & self.in_limits(b)
        return ok
    ok &= self.in_limits(a) & self.in_limits(b)  # limits are boxes: the segment stays inside
    req = self.required_mm
    motion = np.abs(b - a) @ self.reach  # mm of point motion over the whole edge
    k0 = np.maximum(1, np.minimum(initial, np.ceil(motion / max(req, self.sweep_tol_mm)).astype(np.intp)))
    edge = np.repeat(np.arange(E), k0 + 1)
    starts = np.concatenate([[0], np.cumsum(k0 + 1)[:-1]])
    s = (np.arange(edge.size) - np.repeat(starts, k0 + 1)) / np.repeat(k0, k0 + 1)
    c = clearance(self, a[edge] + s[:, None] * (b[edge] - a[edge]))
    bad = c < req
    if bad.any():
        ok[np.unique(edge[bad])] = False
    # intervals between consecutive samples of the same edge
    same = edge[1:] == edge[:-1]
    ie, s0, s1 = edge[:-1][same], s[:-1][same], s[1:][same]
    c0, c1 = c[:-1][same], c[1:][same]
    split = 4  # each interval not yet certified becomes `split` intervals per pass
    fr = np.arange(1, split) / split
    for _ in range(30):
        keep = ok[ie] & (c0 + c1 - (s1 - s0) * motion[ie] < 2.0 * req)
        if not keep.any():
            break
        ie, s0, s1, c0, c1 = ie[keep], s0[keep], s1[keep], c0[keep], c1[keep]
        sm = s0[:, None] + fr * (s1 - s0)[:, None]  # (k, split - 1)
        cm = clearance(self, a[ie, None] + sm[..., None] * (b[ie] - a[ie])[:, None]).reshape(sm.shape)
        bad = (cm < req).any(axis=1)
        if bad.any():
            ok[np.unique(ie[bad])] = False
        lo_s = np.concatenate([s0[:, None], sm], axis=1)
        hi_s = np.concatenate([sm, s1[:, None]], axis=1)
        lo_c = np.concatenate([c0[:, None], cm], axis=1)
        hi_c = np.concatenate([cm, c1[:, None]], axis=1)
        ie = np.repeat(ie, split)
        s0, s1, c0, c1 = lo_s.ravel(), hi_s.ravel(), lo_c.ravel(), hi_c.ravel()
    else:
        ok[np.unique(ie)] = False  # not certified after 30 passes (4**-30 of the edge): touching
    return ok
