"""Independent re-implementation of the paper's four-link virtual-point IK (Eqs. 4, 8-9, 5-7, 11-15).

Written from the paper by a reviewer without reading snakeik.ik.virtual_points.solver; used only by
tests/test_paper_independent.py and benchmarks/paper_theta2_bound.py as a second formulation.
"""

import numpy as np

A = np.array([11.0, 53.12, 11.0, 53.12])
TW = np.array([-np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2])
LV = 64.12


def nrm(v):
    return np.linalg.norm(v, axis=-1)


def unit(v):
    n = nrm(v)[..., None]
    return v / np.where(n > 1e-12, n, 1.0)


def dot(a, b):
    return np.einsum("ni,ni->n", a, b)


def link(R, o, th, a, al):
    """standard DH: T = Rz(th) Tx(a) Rx(al). R (N,3,3), o (N,3)."""
    c, s = np.cos(th), np.sin(th)
    ca, sa = np.cos(al), np.sin(al)
    L = np.zeros((*th.shape, 3, 3))
    L[:, 0, 0] = c
    L[:, 0, 1] = -s * ca
    L[:, 0, 2] = s * sa
    L[:, 1, 0] = s
    L[:, 1, 1] = c * ca
    L[:, 1, 2] = -c * sa
    L[:, 2, 1] = sa
    L[:, 2, 2] = ca
    Rn = R @ L
    return Rn, o + a * Rn[:, :, 0]


def fk_all(q):
    N = q.shape[0]
    R = np.broadcast_to(np.eye(3), (N, 3, 3)).copy()
    o = np.zeros((N, 3))
    frames = [(R, o)]
    for k in range(q.shape[1]):
        R, o = link(R, o, q[:, k], A[k], TW[k])
        frames.append((R, o))
    return frames


def sang(L, Lp, axis, mode="3d"):
    """Eq. 13. mode '3d': |angle| signed by axis; 'proj': angle of projection in the joint plane."""
    c = np.cross(L, Lp)
    if mode == "proj":
        return np.arctan2(dot(c, axis), dot(L, Lp))
    m = np.arctan2(nrm(c), dot(L, Lp))
    return np.where(dot(c, axis) >= 0, m, -m)


def rotz(v, g):
    c, s = np.cos(g), np.sin(g)
    return np.stack([v[:, 0] * c - v[:, 1] * s, v[:, 1] * c + v[:, 0] * s, v[:, 2]], -1)


def hunit(v):
    h = v.copy()
    h[:, 2] = 0
    return unit(h)


def vpm_eq89(tp, lv=LV, normalise=False):
    lc = nrm(tp)
    al = np.arccos(np.clip(lc / (2 * lv), -1, 1))  # Eq. 4
    d = tp / lc[:, None]
    c, s = np.cos(al), np.sin(al)
    v = np.stack([d[:, 0] * c - d[:, 1] * s, d[:, 1] * c + d[:, 0] * s, d[:, 2] * c], -1)  # Eq. 9
    if normalise:
        v = unit(v)
    return lv * v  # Eq. 8


def vpm_eq57(tp, lv=LV):
    lc = nrm(tp)
    al = np.arccos(np.clip(lc / (2 * lv), -1, 1))
    h = np.sqrt(np.maximum(4 * lv**2 - lc**2, 0) / 4)  # Eq. 7
    e = np.broadcast_to([1.0, 0, 0], tp.shape)
    u = unit(np.cross(e, tp))
    v = unit(np.cross(tp, np.cross(tp, e)))
    return tp / 2 + h[:, None] * (v * np.cos(al)[:, None] + u * np.sin(al)[:, None])


def solve(tp, vpm="eq89", c2="world", angles="3d", th4mode=None, eq15="once", eq15_th3=False):
    """c2: 'world' = VP_C2 at VP_M's world z (Eq. 12 / Table 2);
        'plane' = VP_C2 along projection of TP-VP_M onto link 3's rotation plane;
        'plane_close' = VP_C2 on link-3 circle at distance L4 from TP (triangle closure), better side;
        'world_close' = horizontal circle, distance L4 closure (sigma2 from actual |TP-VP_M|).
    angles: '3d' or 'proj' for theta3 (and theta4 unless th4mode given).
    eq15: 'none' | 'once' | 'iter' (10x) | 'opt' (align azimuth exactly)."""
    N = tp.shape[0]
    th4mode = th4mode or angles
    vm = vpm_eq89(tp) if vpm == "eq89" else vpm_eq57(tp)
    vc1 = A[0] * hunit(vm)  # Eq. 11 (sigma1 = 0)
    R0 = np.broadcast_to(np.eye(3), (N, 3, 3)).copy()
    o0 = np.zeros((N, 3))
    th1 = sang(np.broadcast_to([A[0], 0, 0], (N, 3)), vc1, R0[:, :, 2])
    R1, o1 = link(R0, o0, th1, A[0], TW[0])
    th2 = sang(R1[:, :, 0], vm - o1, R1[:, :, 2])
    R2, o2 = link(R1, o1, th2, A[1], TW[1])  # Eq. 14: VP_M by FK
    d = tp - o2
    z2 = R2[:, :, 2]
    if c2 == "world":
        vc2 = o2 + A[2] * hunit(d)
    elif c2 == "plane":
        vc2 = o2 + A[2] * unit(d - dot(d, z2)[:, None] * z2)
    elif c2 in ("plane_close", "world_close"):
        ax = z2 if c2 == "plane_close" else np.broadcast_to([0, 0, 1.0], (N, 3))
        dp = d - dot(d, ax)[:, None] * ax
        r = nrm(dp)
        cs = np.clip((dot(d, d) + A[2] ** 2 - A[3] ** 2) / (2 * A[2] * np.maximum(r, 1e-12)), -1, 1)
        sg = np.arccos(cs)
        best = None
        for sgn in (1, -1):
            # rotate unit(dp) about ax by sgn*sg (Rodrigues)
            u = unit(dp)
            w = np.cross(ax, u)
            dirn = u * np.cos(sgn * sg)[:, None] + w * np.sin(sgn * sg)[:, None]
            cand = o2 + A[2] * dirn
            q = _finish(R2, o2, th1, th2, cand, tp, angles, th4mode)
            e = nrm(fk_all(q)[-1][1] - tp)
            best = (
                (q, e)
                if best is None
                else (np.where((e < best[1])[:, None], q, best[0]), np.minimum(e, best[1]))
            )
        q = best[0]
        return _eq15(q, tp, eq15, eq15_th3)
    q = _finish(R2, o2, th1, th2, vc2, tp, angles, th4mode)
    return _eq15(q, tp, eq15, eq15_th3)


def _finish(R2, o2, th1, th2, vc2, tp, angles, th4mode):
    th3 = sang(R2[:, :, 0], vc2 - o2, R2[:, :, 2], angles)
    R3, o3 = link(R2, o2, th3, A[2], TW[2])
    th4 = sang(R3[:, :, 0], tp - o3, R3[:, :, 2], th4mode)
    return np.stack([th1, th2, th3, th4], -1)


def _eq15(q, tp, mode, th3=False):
    q = q.copy()
    if mode == "none":
        return q
    lc = nrm(tp)
    reps = {"once": 1, "iter": 10}.get(mode, 0)
    if mode == "opt":
        tip = fk_all(q)[-1][1]
        g = np.arctan2(tp[:, 1], tp[:, 0]) - np.arctan2(tip[:, 1], tip[:, 0])
        q[:, 0] += g
    for _ in range(reps):
        tip = fk_all(q)[-1][1]
        e0 = nrm(tip - tp)
        g = np.arcsin(np.clip(e0 / lc, 0, 1))
        ep, em = nrm(rotz(tip, g) - tp), nrm(rotz(tip, -g) - tp)
        best = np.where(ep <= em, g, -g)
        q[:, 0] += np.where(np.minimum(ep, em) < e0, best, 0.0)
    if th3:  # Eq.15-style correction of theta3 about joint-3 axis, base point VP_M
        fr = fk_all(q)
        o2 = fr[2][1]
        tip = fr[-1][1]
        e0 = nrm(tip - tp)
        g = np.arcsin(np.clip(e0 / np.maximum(nrm(tp - o2), 1e-9), 0, 1))
        res = []
        for s in (1, -1):
            qq = q.copy()
            qq[:, 2] += s * g
            res.append((qq, nrm(fk_all(qq)[-1][1] - tp)))
        better = np.where((res[0][1] <= res[1][1])[:, None], res[0][0], res[1][0])
        eb = np.minimum(res[0][1], res[1][1])
        q = np.where((eb < e0)[:, None], better, q)
    q[:, 0] = (q[:, 0] + np.pi) % (2 * np.pi) - np.pi
    return q


def tip(q):
    return fk_all(q)[-1][1]
