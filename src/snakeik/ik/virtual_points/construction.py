"""Virtual-point constructions of the paper's geometric IK (Omisore et al. 2017).

Pure, vectorized functions: every point argument has shape ``(N, 3)`` in mm in the
module's base frame (base point BP at the origin), every angle is in rad.  They
hold the geometry only; :mod:`snakeik.ik.virtual_points.solver` turns the points into joint
angles.

The printed equations contain typos; what is implemented here is what the paper's
Tables 2 and 3 show the authors computed (see ``docs/paper_method.md``):

* Eq. 1 divides by the *horizontal* distance to the target, so the base angle is
  0 or pi for every target on the two-link workspace surface;
* Eqs. 8-9 are used as printed (Eq. 9's vector is not re-normalised);
* Eqs. 5-7 need an unstated auxiliary vector ``e``: the x axis reproduces Table 3
  rows 8, 10, 13 and 15.
"""

from __future__ import annotations

import numpy as np

from snakeik.model.tolerances import ANGLE_EPS_RAD, LENGTH_EPS_MM

_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])


def norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis, shape ``v.shape[:-1]``."""
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def unit(v: np.ndarray, fallback: np.ndarray | float) -> np.ndarray:
    """``v / |v|``, or ``fallback`` (broadcast) where ``|v| <= LENGTH_EPS_MM``."""
    n = norm(v)[..., None]
    ok = n > LENGTH_EPS_MM
    return np.where(ok, v / np.where(ok, n, 1.0), fallback)


def rotate_z(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotate the xy part of ``v`` (N, 3) by ``angle`` (N,) about z; z is kept."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([v[:, 0] * c - v[:, 1] * s, v[:, 1] * c + v[:, 0] * s, v[:, 2]], axis=-1)


def horizontal_unit(v: np.ndarray) -> np.ndarray:
    """Unit vector of the xy projection of ``v`` (z = 0); the x axis where it vanishes."""
    h = v * np.array([1.0, 1.0, 0.0])
    return unit(h, _X)


def clipped_arccos(x: np.ndarray) -> np.ndarray:
    """``arccos`` with its argument clipped to [-1, 1] (never NaN)."""
    return np.arccos(np.clip(x, -1.0, 1.0))


# --------------------------------------------------------------------------- two-link
def two_link_base_angle(tp: np.ndarray, l1: float, l2: float, snap: bool = True) -> np.ndarray:
    """Base angle of Eq. 1, as the authors evaluated it, rad, shape (N,): exactly 0 or pi.

    ``c = (L1^2 + |O|^2 - L2^2) / (2 L1 |O_xy|)``: the numerator uses the 3-D
    distance |O| = |TP - BP|, the denominator the horizontal distance |O_xy| (the
    printed Eq. 1 has |O| in both, and L_V1 = L1 in the denominator).  For a target
    on the two-link workspace surface ``c`` is exactly +1 (VP_1 towards the target)
    or -1 (VP_1 away from it), and ``alpha = acos(c)`` is 0 or pi.  Table 3 rows 1-5
    show the authors' alpha was exactly 0 or pi even for the printed targets,
    rounded to 1 um, whose ``c`` misses +-1 by ~3e-5 (``acos`` would then turn VP_1
    by ~0.008 rad and cost ~0.3 mm): their errors equal the distance of the printed
    target to the surface.  So ``alpha = acos(sign(c))``: 0 where ``c >= 0``, else pi.
    A target on the z axis (|O_xy| <= LENGTH_EPS_MM) gets ``alpha = 0``.  ``snap=False``
    gives the literal ``acos(clip(c))`` (kept to document the difference).
    """
    r = norm(tp[:, :2])
    num = l1**2 + norm(tp) ** 2 - l2**2
    ok = r > LENGTH_EPS_MM
    if not snap:
        return np.where(ok, clipped_arccos(num / (2.0 * l1 * np.where(ok, r, 1.0))), 0.0)
    return np.where(ok & (num < 0.0), np.pi, 0.0)


def two_link_vp1(tp: np.ndarray, alpha: np.ndarray, l1: float) -> np.ndarray:
    """VP_1 of Eq. 2: ``L1`` along the target's horizontal direction turned by ``alpha``, z = BP_z = 0."""
    return l1 * rotate_z(horizontal_unit(tp), alpha)


# --------------------------------------------------------------------------- four-link
def four_link_base_angle(lc: np.ndarray, lv: np.ndarray) -> np.ndarray:
    """Base angle of Eq. 4, ``acos(L_c^2 / (L_c (L_V1 + L_V2)))`` = ``acos(L_c / (2 L_V))``, rad.

    ``lc`` (N,) is |TP - BP| in mm and ``lv`` (N,) or scalar L_V1 = L_V2 in mm.  The
    quotient is written without the removable 0/0 at L_c = 0 and clipped, so a
    target beyond 2 L_V gets ``alpha = 0`` (VP_M on the chord); so does L_V <= LENGTH_EPS_MM.
    """
    lv = np.broadcast_to(lv, np.shape(lc))
    ok = lv > LENGTH_EPS_MM
    return clipped_arccos(np.where(ok, lc / (2.0 * np.where(ok, lv, 1.0)), 1.0))


def bisector_height(lc: np.ndarray, lv: np.ndarray) -> np.ndarray:
    """Height of VP_M above the chord BP-TP, Eq. 7: ``sqrt(((2 L_V)^2 - L_c^2) / 4)``, mm (0 if negative)."""
    return np.sqrt(np.maximum((2.0 * lv) ** 2 - lc**2, 0.0) / 4.0)


def lv_for_height(lc: np.ndarray, h: float) -> np.ndarray:
    """The equal sides L_V1 = L_V2 (mm) of the isosceles triangle of height ``h`` on chord ``lc``.

    Inverse of Eq. 7: ``L_V = sqrt(h^2 + (L_c / 2)^2)``.
    """
    return np.sqrt(h**2 + (lc / 2.0) ** 2)


def vp_mid_eq8_9(tp: np.ndarray, alpha: np.ndarray, lv: np.ndarray) -> np.ndarray:
    """VP_M of Eqs. 8-9 as printed, mm, shape (N, 3).

    ``VP_M = BP + L_V1 v`` with ``v = [dx cos a - dy sin a, dy cos a + dx sin a, dz cos a] / |d|``,
    ``d = TP - BP``.  Eq. 9's vector is not re-normalised (|v| < 1 off the
    horizontal plane), exactly as the paper's Table 2 shows.  A target at the base
    (|d| <= LENGTH_EPS_MM) uses the x axis for ``d / |d|``.
    """
    d = unit(tp, _X)
    c, s = np.cos(alpha), np.sin(alpha)
    v = np.stack([d[:, 0] * c - d[:, 1] * s, d[:, 1] * c + d[:, 0] * s, d[:, 2] * c], axis=-1)
    return np.reshape(lv, (-1, 1)) * v


def vp_mid_eq5_7(tp: np.ndarray, alpha: np.ndarray, h: np.ndarray) -> np.ndarray:
    """VP_M of Eqs. 5-7, mm, shape (N, 3).

    ``VP_M = P_b + h (v cos(alpha) + u sin(alpha))`` with ``P_b = BT / 2`` (Eq. 5,
    L_V1 = L_V2), ``u = unit(e x BT)``, ``v = unit(BT x (BT x e))`` and the unstated
    auxiliary vector ``e`` taken as the x axis (this reproduces Table 3 rows 8, 10,
    13, 15).  Where BT is parallel to x (|e x BT| <= ANGLE_EPS_RAD |BT|) ``e`` is
    the y axis instead; a target at the base gives ``VP_M = BP``.
    """
    bt = tp
    lc = norm(bt)
    ex = np.cross(_X, bt)
    degenerate = norm(ex) <= ANGLE_EPS_RAD * np.maximum(lc, LENGTH_EPS_MM)
    e = np.where(degenerate[:, None], _Y, _X)
    u = unit(np.cross(e, bt), 0.0)
    v = unit(np.cross(bt, np.cross(bt, e)), 0.0)
    return bt / 2.0 + np.reshape(h, (-1, 1)) * (v * np.cos(alpha)[:, None] + u * np.sin(alpha)[:, None])


def connecting_sigma(lv: np.ndarray, l_first: float, l_second: float) -> np.ndarray:
    """Angle of Eqs. 10a/10b, ``acos((L_V^2 + L_a^2 - L_b^2) / (2 L_V L_a))``, rad (clipped).

    Zero for the default L_V = L1 + L2 = 64.12 mm (the argument is 1), which is why
    Table 2's VP_C1 has VP_M's azimuth.  L_V <= LENGTH_EPS_MM gives the clipped limit, pi.
    """
    lv = np.asarray(lv, dtype=np.float64)
    ok = lv > LENGTH_EPS_MM
    safe = np.where(ok, lv, 1.0)
    return clipped_arccos(np.where(ok, (safe**2 + l_first**2 - l_second**2) / (2.0 * safe * l_first), -1.0))


def connecting_vp(base: np.ndarray, toward: np.ndarray, sigma: np.ndarray, length: float) -> np.ndarray:
    """Connecting VP of Eqs. 11/12, mm, shape (N, 3).

    ``length`` along the horizontal direction from ``base`` to ``toward``, turned by
    ``sigma`` about z, at ``base``'s height (VP_C1: base BP, toward VP_M; VP_C2:
    base VP_M, toward TP).
    """
    return base + length * rotate_z(horizontal_unit(toward - base), sigma)


# --------------------------------------------------------------------------- 2m links (extension)
#: Bisection steps for the equal-chord arc angle of m >= 3 modules (2^-60 of 2 pi / m: float precision).
ARC_BISECTIONS = 60


def equal_chord_angle(lc: np.ndarray, lv: float, m: int) -> np.ndarray:
    """Central angle ``beta`` (rad, (N,)) of the arc BP -> TP made of ``m`` equal chords ``lv``.

    The paper's isosceles triangle BP-VP_M-TP (Eqs. 4-9: two equal sides L_V on the chord
    L_c) extended to ``m`` modules: ``m`` equal chords ``lv`` inscribed in one circle through
    BP and TP, ``L_c / L_V = sin(m beta / 2) / sin(beta / 2)``.  That ratio falls from ``m``
    (beta = 0, straight) to 0 (beta = 2 pi / m, closed polygon); for ``m = 2`` it is
    ``2 cos(beta / 2)``, i.e. ``beta / 2`` = Eq. 4's base angle.  Solved in closed form for
    m = 2 and by :data:`ARC_BISECTIONS` bisection steps otherwise (a fixed amount of work);
    ``L_c >= m L_V`` gives 0.
    """
    ratio = np.clip(np.asarray(lc, dtype=float) / lv, 0.0, float(m))
    if m == 1:
        return np.zeros_like(ratio)
    if m == 2:
        return 2.0 * np.arccos(ratio / 2.0)
    lo = np.zeros_like(ratio)
    hi = np.full_like(ratio, 2.0 * np.pi / m)
    for _ in range(ARC_BISECTIONS):
        mid = 0.5 * (lo + hi)
        f = np.sin(m * mid / 2.0) / np.sin(mid / 2.0)  # decreasing on (0, 2 pi / m)
        big = f > ratio
        lo = np.where(big, mid, lo)
        hi = np.where(big, hi, mid)
    return 0.5 * (lo + hi)


def module_end_vps(tp: np.ndarray, beta: np.ndarray, lv: float, m: int, sign: float = 1.0) -> np.ndarray:
    """Module-end virtual points ``M_1 .. M_{m-1}`` (N, m - 1, 3) mm, by Eqs. 8-9 on the arc.

    ``M_j`` is the arc's vertex j: the chord BP -> M_j has length
    ``l_j = L_V sin(j beta / 2) / sin(beta / 2)`` and makes the inscribed angle
    ``alpha_j = (m - j) beta / 2`` (times ``sign``: -1 is Eq. 17) with BP -> TP, and is placed
    as Eqs. 8-9 place VP_M: ``l_j [dx c - dy s, dy c + dx s, dz c] / |d|`` with
    ``c, s = cos, sin(alpha_j)`` (not re-normalised, as printed).  For m = 2 this is VP_M of
    :func:`vp_mid_eq8_9` exactly.
    """
    out = np.empty((tp.shape[0], m - 1, 3))
    sb = np.sin(beta / 2.0)
    for j in range(1, m):
        small = sb <= ANGLE_EPS_RAD
        lj = np.where(small, j * lv, lv * np.sin(j * beta / 2.0) / np.where(small, 1.0, sb))
        out[:, j - 1] = vp_mid_eq8_9(tp, sign * (m - j) * beta / 2.0, lj)
    return out
