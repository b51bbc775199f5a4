"""Standard DH columns of a URDF chain's joint axes, computed in 60-digit decimal arithmetic.

At the zero configuration the joint axes are lines in space.  DH frame ``i`` has ``z_i`` on the
axis of joint ``i + 1`` and ``x_i`` on the common normal of the axes of joints ``i`` and
``i + 1``, which fixes ``a, alpha, d, theta_offset`` of link ``i``.  The inputs (the parsed
float64 transforms) are taken as exact and composed without rounding, so each DH parameter is
the correctly rounded value of the file's geometry.  That matters where the axes are nearly
parallel: the common normal's foot then lies about ``offset / sin`` along the axis (``d`` of
295,000 mm for CAD noise of ``1.7e-5`` rad), and any float64 construction of it is off by far
more than the 1e-6 mm an import must hold.

For each pair of consecutive axes :func:`dh_columns` takes one of two constructions:

- **common normal** (exact; the standard one), the default;
- **parallel**: the axes are taken as parallel, the common normal through joint ``i + 1``'s URDF
  origin (so ``d`` is bounded by the link).  Exact for parallel axes; for nearly parallel ones
  joint ``i + 1`` then turns about a direction ``sin`` rad off its own, an error below
  ``2 sin R`` mm with ``R`` the length of the chain beyond the joint.

Where the common normal lies far away (``FAR_FACTOR`` chain lengths), ``mode`` says which to
take: float64 FK through a frame ``|d|`` mm away loses about ``1e-15 |d|`` mm, so past
``|d|`` ~ 1e9 mm neither construction holds 1e-6 mm.

The caller checks the resulting robot against the URDF chain; nothing here is trusted blindly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from decimal import Context, Decimal, localcontext

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FAR_FACTOR",
    "SKEW_FK_RTOL",
    "DHColumns",
    "Frame",
    "Pair",
    "Vec",
    "along",
    "as_unit",
    "compose",
    "dh_columns",
    "world_axis",
]

Array = NDArray[np.float64]
Vec = tuple[Decimal, Decimal, Decimal]
Mat = tuple[Vec, Vec, Vec]  # rows

_CONTEXT = Context(prec=60)
#: Relative float64 error of FK through a DH frame ``|d|`` mm away (measured ~1e-15; margin 7x).
SKEW_FK_RTOL = 32 * 2.0**-52
#: A common normal whose foot is farther than this many chain lengths from the previous frame
#: is "far" (the parallel construction is then preferred when it is within the tolerance).
FAR_FACTOR = 10.0
#: ``|sin|`` (rad) below which the tip frame's axes count as perpendicular/parallel to z.
_ANGLE_TOL = 1e-6
#: ``|sin|`` of two axes below which they are parallel: the 60-digit cross product's rounding
#: (~1e-60) leaves the common normal's direction good to 1e-20 there; the parallel
#: construction is off by ``2 sin R`` < 1e-39 R mm.
_DECIMAL_SIN = 1e-40
#: Lengths (mm) below which a point counts as on an axis.
_ON_AXIS_TOL_MM = 1e-10
_LENGTH_TOL_MM = 1e-12


def _vec(values: Sequence[float] | Array) -> Vec:
    return (Decimal(float(values[0])), Decimal(float(values[1])), Decimal(float(values[2])))


def _add(u: Vec, v: Vec) -> Vec:
    return (u[0] + v[0], u[1] + v[1], u[2] + v[2])


def _sub(u: Vec, v: Vec) -> Vec:
    return (u[0] - v[0], u[1] - v[1], u[2] - v[2])


def _scale(k: Decimal, v: Vec) -> Vec:
    return (k * v[0], k * v[1], k * v[2])


def _dot(u: Vec, v: Vec) -> Decimal:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _cross(u: Vec, v: Vec) -> Vec:
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def _norm(v: Vec) -> Decimal:
    return _dot(v, v).sqrt()


def _unit(v: Vec) -> Vec:
    return _scale(1 / _norm(v), v)


def _matvec(m: Mat, v: Vec) -> Vec:
    return (_dot(m[0], v), _dot(m[1], v), _dot(m[2], v))


def _matmul(m: Mat, n: Mat) -> Mat:
    cols = tuple(zip(*n, strict=True))
    return tuple(tuple(_dot(row, col) for col in cols) for row in m)  # type: ignore[return-value]


def _floats(v: Vec) -> Array:
    return np.array([float(c) for c in v])


def _angle_about(u: Vec, v: Vec, axis: Vec) -> float:
    """Angle turning ``u`` onto ``v`` about ``axis`` (unit; ``u, v`` perpendicular to it)."""
    return math.atan2(float(_dot(_cross(u, v), axis)), float(_dot(u, v)))


@dataclass(frozen=True)
class Frame:
    """A DH frame at the zero configuration (exact): origin ``o`` (mm), unit axes ``x``, ``z``."""

    o: Vec
    x: Vec
    z: Vec

    def local(self, point: Vec) -> Array:
        """``point`` (mm, base-link frame) in this frame's coordinates, shape (3,)."""
        with localcontext(_CONTEXT):
            r = _sub(point, self.o)
            y = _cross(self.z, self.x)
            return np.array([float(_dot(r, self.x)), float(_dot(r, y)), float(_dot(r, self.z))])


@dataclass(frozen=True)
class Pair:
    """How the common normal of the axes of joints ``index + 1`` and ``index + 2`` was taken."""

    index: int  # 0-based: link index + 1 of DH link ``index``
    sin: float  # sine of the angle between the axes
    parallel: bool  # taken as parallel (bounded d) rather than by the exact common normal
    far_mm: float  # |d| of the exact common normal (inf for parallel axes)
    bound_mm: float  # the parallel construction's error bound, 2 sin R


@dataclass(frozen=True)
class DHColumns:
    """The result of :func:`dh_columns` (mm, rad)."""

    a: Array
    alpha: Array
    d: Array
    theta_offset: Array
    base: Array  # (4, 4): DH frame 0 in the base link's frame
    frames: tuple[Frame, ...]  # DH frames 0 .. n - 1 at q = 0
    pairs: tuple[Pair, ...]  # pairs of consecutive axes, n - 1 of them
    limit_mm: float  # FAR_FACTOR x the chain length: a common normal farther is 'far'


def compose(origins: Sequence[Array]) -> list[tuple[Mat, Vec]]:
    """Exact products ``origin_1 @ ... @ origin_k`` of float64 (4, 4) transforms, k = 1 .. len."""
    out: list[tuple[Mat, Vec]] = []
    with localcontext(_CONTEXT):
        rot: Mat = ((Decimal(1), Decimal(0), Decimal(0)), (Decimal(0), Decimal(1), Decimal(0)),
                    (Decimal(0), Decimal(0), Decimal(1)))  # fmt: skip
        pos: Vec = (Decimal(0), Decimal(0), Decimal(0))
        for t in origins:
            m: Mat = (_vec(t[0, :3]), _vec(t[1, :3]), _vec(t[2, :3]))
            pos = _add(pos, _matvec(rot, _vec(t[:3, 3])))
            rot = _matmul(rot, m)
            out.append((rot, pos))
    return out


def world_axis(rot: Mat, axis: Array) -> Vec:
    """``rot @ axis``, normalised (exact up to 60 digits)."""
    with localcontext(_CONTEXT):
        return _unit(_matvec(rot, _vec(axis)))


def as_unit(v: Array) -> Vec:
    """The float vector ``v`` as exact decimals, normalised."""
    with localcontext(_CONTEXT):
        return _unit(_vec(v))


def along(p: Vec, w: Vec, length_mm: float) -> Vec:
    """The point ``p + length_mm * w`` (exact)."""
    with localcontext(_CONTEXT):
        return _add(p, _scale(Decimal(length_mm), w))


def dh_columns(
    points: Sequence[Vec],
    axes: Sequence[Vec],
    tip: tuple[Mat, Vec],
    x0: Vec,
    beyond_mm: Sequence[float],
    chain_mm: float,
    mode: str = "auto",
) -> DHColumns:
    """DH columns of the joint axes ``(points[i], axes[i])`` and the tip pose.

    Parameters
    ----------
    points, axes : sequence of 3 Decimals, n each
        Each revolute joint's URDF origin (mm) and unit axis at the zero configuration, in the
        base link's frame.
    tip : (rotation, position)
        The tip link's pose (mm).
    x0 : 3 Decimals
        Unit x axis of DH frame 0, perpendicular to ``axes[0]``.
    beyond_mm : sequence of float, n
        Length of the chain beyond each joint's origin (sum of the URDF offsets, plus how far
        along an axis its direction is checked), mm: a tilt of ``sin`` moves that by ``sin`` x it.
    chain_mm : float
        Length of the whole chain, mm (scales "far").
    mode : {"bounded", "auto", "exact"}
        What to do with a pair of axes whose common normal is far (``FAR_FACTOR`` chain lengths
        from the previous frame): ``"bounded"``: always take them as parallel (every ``d``
        bounded); ``"auto"``: take them as parallel when its error bound is below the far
        frame's estimated FK error (``SKEW_FK_RTOL |d|``); ``"exact"``: never (only exactly
        parallel axes are).  The caller tries them in this order and keeps the first that passes
        its FK check.

    Returns
    -------
    DHColumns
    """
    n = len(points)
    a, alpha, d, offset = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    frames: list[Frame] = []
    pairs: list[Pair] = []
    far_limit = FAR_FACTOR * max(chain_mm, 1.0)
    with localcontext(_CONTEXT):
        o, x, z = points[0], x0, axes[0]
        base = np.eye(4)
        base[:3, 0], base[:3, 2], base[:3, 3] = _floats(x), _floats(z), _floats(o)
        base[:3, 1] = _floats(_cross(z, x))
        for i in range(n - 1):
            frames.append(Frame(o, x, z))
            p, w = points[i + 1], axes[i + 1]
            c = _cross(z, w)
            s2 = _dot(c, c)
            sin = float(s2.sqrt())
            r = _sub(p, o)
            bound = 2.0 * sin * beyond_mm[i + 1]
            t = _dot(_cross(r, w), c) / s2 if s2 > 0 else Decimal("Infinity")
            far = abs(float(t))
            if mode == "bounded":  # every far common normal replaced: d bounded everywhere
                parallel = far > far_limit
            elif mode == "auto":  # the smaller estimated error
                parallel = far > far_limit and bound < SKEW_FK_RTOL * far
            else:  # "exact": the common normal unless the axes are exactly parallel
                parallel = False
            # parallel also below the decimals' own resolution: the common normal's direction
            # (c / sin) is only good to 1e-60 / sin.  Not at float64's resolution (sin(pi) =
            # 1.2e-16): the kept z is then that far off joint i+1's axis, and the next pair's
            # common normal, if nearly parallel too, moves by |r| sin / sin_next**2 (issue #26)
            parallel = parallel or sin <= _DECIMAL_SIN
            if parallel:
                # common normal through joint i+1's origin: d = the origin's height along z
                d[i] = float(_dot(r, z))
                v = _sub(r, _scale(_dot(r, z), z))
                dist = _norm(v)
                xi = _scale(1 / dist, v) if dist > _LENGTH_TOL_MM else x
                a[i] = float(dist) if dist > _LENGTH_TOL_MM else 0.0
                alpha[i] = 0.0 if _dot(z, w) > 0 else math.pi
                o_next, z_next = p, (z if _dot(z, w) > 0 else _scale(Decimal(-1), z))
            else:
                cn = _scale(1 / s2.sqrt(), c)
                s = _dot(_cross(r, z), c) / s2
                foot1, foot2 = _add(o, _scale(t, z)), _add(p, _scale(s, w))
                gap = _dot(_sub(foot2, foot1), cn)
                xi = cn if gap >= 0 else _scale(Decimal(-1), cn)
                d[i], a[i] = float(t), float(abs(gap))
                alpha[i] = _angle_about(z, w, xi)
                o_next, z_next = foot2, w
            offset[i] = _angle_about(x, xi, z)
            pairs.append(Pair(i, sin, parallel, far, bound))
            o, x, z = o_next, xi, z_next
        frames.append(Frame(o, x, z))
        # link n reaches the tip (any point is Rz(theta_offset) Tz(d) Tx(a) away)
        rot, pos = tip
        local = frames[-1].local(pos)
        y = _cross(z, x)
        tz, tx = (rot[0][2], rot[1][2], rot[2][2]), (rot[0][0], rot[1][0], rot[2][0])
        zt = np.array([float(_dot(tz, x)), float(_dot(tz, y)), float(_dot(tz, z))])
        xt = np.array([float(_dot(tx, x)), float(_dot(tx, y)), float(_dot(tx, z))])
    i = n - 1
    d[i] = local[2]
    # theta_offset from the tip frame's x axis when it is perpendicular to z_{n-1} and the tip
    # lies on it (then DH frame N is the tip frame: exports always), else from the tip's
    # position (a short last link's direction is noisy, its x axis is not)
    th = math.atan2(xt[1], xt[0])
    along = local[0] * math.cos(th) + local[1] * math.sin(th)
    across = -local[0] * math.sin(th) + local[1] * math.cos(th)
    if abs(xt[2]) <= _ANGLE_TOL and abs(across) <= _ON_AXIS_TOL_MM:
        offset[i], a[i] = th, along
    elif math.hypot(local[0], local[1]) > _LENGTH_TOL_MM:
        offset[i], a[i] = math.atan2(local[1], local[0]), math.hypot(local[0], local[1])
    else:
        offset[i] = th if math.hypot(xt[0], xt[1]) > _ANGLE_TOL else 0.0
    co, so = math.cos(offset[i]), math.sin(offset[i])
    y_comp = -so * zt[0] + co * zt[1]  # tip z along the turned frame's y axis
    alpha[i] = math.atan2(-y_comp, zt[2]) if math.hypot(y_comp, zt[2]) > _ANGLE_TOL else 0.0
    return DHColumns(a, alpha, d, offset, base, tuple(frames), tuple(pairs), far_limit)
