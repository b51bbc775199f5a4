"""Import a serial chain from URDF as a :class:`~snakeik.model.robot.Robot` (DH form).

:func:`from_urdf` reads the chain from ``base_link`` to ``tip_link``: revolute (and
``continuous``, imported with limits ``[-pi, pi]``) joints with any ``origin xyz/rpy`` and any
``axis``, any fixed joints in between, and at most one prismatic joint before the first
revolute joint, which becomes snakeik's insertion stage.  The chain's joint axes at the zero
configuration are lines in space; the standard DH frames are built on them (``z_{i-1}`` along
joint ``i``'s axis, ``x_i`` along the common normal of axes ``i`` and ``i + 1``), which gives
``a, alpha, d, theta_offset`` of links ``1 .. n - 1``; link ``n`` carries the tip link's
origin (any point can be reached by ``Rz(theta_offset) Tz(d) Tx(a)``), and its ``alpha`` turns
DH frame ``n``'s z axis onto the tip link's z axis where that is possible.  What lies before
joint 1 (the base link's pose, fixed joints, the stage) goes into ``Robot.base``.

FK of the imported robot equals the URDF's tip position at every configuration (the tip's
orientation too where DH frame ``n`` can hold it: always for files from
:func:`snakeik.model.urdf.to_urdf`).  Lengths are converted from m to mm.  Parsed with the
standard library's :mod:`xml.etree.ElementTree`; every malformed input raises ``ValueError``
naming the element.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from snakeik.model.robot import Robot

__all__ = ["PARALLEL_TOL", "from_urdf"]

Array = NDArray[np.float64]

#: ``|sin|`` of the angle below which two joint axes are treated as parallel (their common
#: normal is then taken through the previous frame's origin, ``d = 0``).  The DH common normal
#: of nearly parallel axes is ill-conditioned: the skew construction loses ~1e-15 L / sin, the
#: parallel one ~sin² L (L the link lengths); 1e-6 is where the two meet for links of tens of
#: mm (measured FK mismatch at most 6e-9 mm, near sin = 2e-6; below 1e-9 mm away from
#: 1e-6 < sin < 1e-5; docs/interop.md).
PARALLEL_TOL = 1e-6
#: Lengths (mm) below which two axes are treated as intersecting / a point as on an axis.
_LENGTH_TOL_MM = 1e-12
#: Distance (mm) within which the tip counts as lying on the tip frame's x axis (its DH frame).
_ON_AXIS_TOL_MM = 1e-10
#: Largest joint origin offset accepted, mm (1000 km): keeps every product of a long chain finite.
_MAX_OFFSET_MM = 1e9

_NUMERAL = re.compile(r"\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\s*")
_KNOWN_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    origin: Array  # (4, 4), mm
    axis: Array  # (3,), unit
    limits: tuple[float, float] | None  # rad or mm
    mimic: bool  # follows another joint (<mimic>): not a snakeik joint


def _err(what: str, message: str) -> ValueError:
    """``URDF joint 'j2': <origin xyz>=...`` or, for a sentence, ``URDF link 'l3' branches ...``."""
    sentence = message.startswith(("is ", "branches ", "has ", "needs "))
    return ValueError(f"URDF {what}{' ' if sentence else ': '}{message}")


def _numbers(
    text: str | None, count: int, what: str, attr: str, default: tuple[float, ...], *, to_mm: bool = False
) -> tuple[float, ...]:
    """``count`` plain decimal numerals; ``to_mm``: metres read as mm exactly (0.05312 -> 53.12)."""
    if text is None:
        return default
    parts = text.split()
    if len(parts) != count or not all(_NUMERAL.fullmatch(p) for p in parts):
        shown = text if len(text) <= 60 else text[:57] + "..."
        raise _err(what, f"{attr}={shown!r} must be {count} numbers")
    # decimal shift by 3 places: no binary rounding of x * 1000 (so 0.05312 m is 53.12 mm)
    try:
        values = tuple(float(Decimal(p).scaleb(3)) if to_mm else float(p) for p in parts)
    except ArithmeticError:  # decimal.Overflow of an absurd exponent
        values = (math.inf,)
    if not all(math.isfinite(v) for v in values):
        shown = text if len(text) <= 60 else text[:57] + "..."
        raise _err(what, f"{attr}={shown!r} must be finite")
    return values


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> Array:
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))  # fmt: skip
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _parse_joint(el: ET.Element, links: dict[str, ET.Element], index: int) -> _Joint:
    name = el.get("name")
    if not name:
        raise _err(f"joint #{index + 1}", "has no name attribute")
    what = f"joint {name!r}"
    kind = el.get("type")
    if kind not in _KNOWN_TYPES:
        raise _err(what, f"unknown joint type {kind!r}; URDF types are {', '.join(_KNOWN_TYPES)}")
    ends = []
    for tag in ("parent", "child"):
        sub = el.findall(tag)
        if len(sub) != 1 or not sub[0].get("link"):
            raise _err(what, f"needs exactly one <{tag} link='...'>")
        link = str(sub[0].get("link"))
        if link not in links:
            raise _err(what, f"<{tag} link={link!r}> names no <link> of this URDF")
        ends.append(link)
    origin = np.eye(4)
    origins = el.findall("origin")
    if len(origins) > 1:
        raise _err(what, "has more than one <origin>")
    if origins:
        xyz = _numbers(origins[0].get("xyz"), 3, what, "<origin xyz>", (0.0, 0.0, 0.0), to_mm=True)
        rpy = _numbers(origins[0].get("rpy"), 3, what, "<origin rpy>", (0.0, 0.0, 0.0))
        origin[:3, :3] = _rpy_matrix(*rpy)
        if max(abs(v) for v in xyz) > _MAX_OFFSET_MM:
            raise _err(what, f"<origin xyz={origins[0].get('xyz')!r}> is beyond {_MAX_OFFSET_MM / 1e3:g} m")
        origin[:3, 3] = xyz
    axes = el.findall("axis")
    if len(axes) > 1:
        raise _err(what, "has more than one <axis>")
    raw_axis = _numbers(axes[0].get("xyz") if axes else None, 3, what, "<axis xyz>", (1.0, 0.0, 0.0))
    if axes and axes[0].get("xyz") is None:
        raise _err(what, "<axis> has no xyz attribute")
    axis = np.array(raw_axis)
    norm = math.hypot(*raw_axis)  # no overflow for huge components
    if kind in ("revolute", "continuous", "prismatic") and not (math.isfinite(norm) and norm > 0.0):
        raise _err(what, f"<axis xyz={' '.join(map(str, raw_axis))!r}> must be a non-zero vector")
    if math.isfinite(norm) and norm > 0.0:
        axis = axis / norm
    limits = None
    if kind in ("revolute", "prismatic"):
        lims = el.findall("limit")
        if len(lims) != 1:
            raise _err(what, f"needs exactly one <limit> (a {kind} joint; URDF spec)")
        mm = kind == "prismatic"
        lo = _numbers(lims[0].get("lower"), 1, what, "<limit lower>", (0.0,), to_mm=mm)[0]
        hi = _numbers(lims[0].get("upper"), 1, what, "<limit upper>", (0.0,), to_mm=mm)[0]
        if lo > hi:
            raise _err(
                what,
                f"<limit lower={lims[0].get('lower')!r} upper={lims[0].get('upper')!r}> has lower > upper",
            )
        limits = (lo, hi)
    elif kind == "continuous":
        limits = (-math.pi, math.pi)
    mimic = el.find("mimic") is not None and kind != "fixed"
    return _Joint(name, kind, ends[0], ends[1], origin, axis, limits, mimic)


def _read_text(source: str | bytes | Path) -> str | bytes:
    if isinstance(source, bytes):
        return source
    if isinstance(source, str) and not source.strip():
        raise ValueError("source is empty: give a URDF file path or the URDF text")
    # text holds markup (or several lines); a file name never does
    if isinstance(source, Path) or (isinstance(source, str) and "<" not in source and "\n" not in source):
        p = Path(source)
        if p.is_dir():
            raise ValueError(f"{str(source)!r}: is a directory, not a URDF file")
        if not p.is_file():
            raise FileNotFoundError(f"URDF file not found: {str(source)!r}")
        return p.read_bytes()
    if isinstance(source, str):
        return source
    raise TypeError(f"source must be a URDF file path or the URDF text, got {type(source).__name__}")


def _parse(source: str | bytes | Path) -> tuple[str, dict[str, ET.Element], list[_Joint]]:
    text = _read_text(source)
    if ("<!ENTITY" if isinstance(text, str) else b"<!ENTITY") in text:  # type: ignore[operator]
        raise ValueError("URDF: <!ENTITY> declarations are not supported (no entity expansion)")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f"URDF is not well-formed XML: {exc}") from None
    except (UnicodeError, LookupError) as exc:
        raise ValueError(f"URDF cannot be decoded: {exc}") from None
    if root.tag != "robot":
        raise ValueError(f"URDF root element must be <robot>, got <{root.tag}>")
    links: dict[str, ET.Element] = {}
    for k, el in enumerate(root.findall("link")):
        name = el.get("name")
        if not name:
            raise _err(f"link #{k + 1}", "has no name attribute")
        if name in links:
            raise _err(f"link {name!r}", "is defined twice")
        links[name] = el
    if not links:
        raise ValueError("URDF has no <link>")
    joints: list[_Joint] = []
    seen: set[str] = set()
    for k, el in enumerate(root.findall("joint")):
        joint = _parse_joint(el, links, k)
        if joint.name in seen:
            raise _err(f"joint {joint.name!r}", "is defined twice")
        seen.add(joint.name)
        joints.append(joint)
    return str(root.get("name") or "urdf"), links, joints


def _chain(
    links: dict[str, ET.Element], joints: list[_Joint], base: str | None, tip: str | None
) -> list[_Joint]:
    """The joints from ``base`` to ``tip``, base first."""
    parent_of: dict[str, _Joint] = {}
    children: dict[str, list[_Joint]] = {name: [] for name in links}
    for j in joints:
        if j.child in parent_of:
            raise _err(
                f"link {j.child!r}",
                f"is the child of two joints, {parent_of[j.child].name!r} and {j.name!r} (a URDF is a tree)",
            )
        if j.child == j.parent:
            raise _err(f"joint {j.name!r}", f"has link {j.child!r} as both parent and child")
        parent_of[j.child] = j
        children[j.parent].append(j)
    if base is None:
        roots = [name for name in links if name not in parent_of]
        if len(roots) != 1:
            raise ValueError(
                f"URDF has {len(roots)} root links ({', '.join(map(repr, roots[:5]))}); give base_link"
                if roots
                else "URDF has no root link (its joints form a loop)"
            )
        base = roots[0]
    elif base not in links:
        raise ValueError(f"base_link {base!r} is not a link of this URDF")
    if tip is None:
        path, link = [], base
        while children[link]:
            if len(children[link]) > 1:
                names = ", ".join(repr(j.name) for j in children[link][:5])
                raise _err(
                    f"link {link!r}", f"branches into joints {names}: not a serial chain; give tip_link"
                )
            path.append(children[link][0])
            link = children[link][0].child
            if len(path) > len(joints):  # pragma: no cover - parent_of uniqueness rules loops out
                raise ValueError("URDF joints form a loop")
        return path
    if tip not in links:
        raise ValueError(f"tip_link {tip!r} is not a link of this URDF")
    path, link = [], tip
    while link != base:
        if link not in parent_of:
            raise ValueError(f"tip_link {tip!r} is not below base_link {base!r}")
        path.append(parent_of[link])
        link = parent_of[link].parent
        if len(path) > len(joints):
            raise ValueError(f"URDF joints above tip_link {tip!r} form a loop")
    return path[::-1]


def _unit(v: Array) -> Array:
    return v / float(np.linalg.norm(v))


def _angle_about(u: Array, v: Array, axis: Array) -> float:
    """Angle turning ``u`` onto ``v`` about ``axis`` (all unit, ``u, v`` perpendicular to ``axis``)."""
    return math.atan2(float(np.cross(u, v) @ axis), float(u @ v))


def from_urdf(
    source: str | bytes | Path,
    base_link: str | None = None,
    tip_link: str | None = None,
    *,
    insertion: float | None = None,
    links_per_module: int = 2,
    name: str | None = None,
) -> Robot:
    """A snakeik robot from the serial chain ``base_link -> tip_link`` of a URDF.

    Parameters
    ----------
    source : str, bytes or Path
        A URDF file path, or the URDF text itself (a string holding ``<`` or a newline).
    base_link : str, optional
        The chain's first link (default: the URDF's root link).  Its frame is the world.
    tip_link : str, optional
        The link whose origin is the tip (default: the end of the chain; then the tree must
        not branch below ``base_link``).  Side branches off the chain are ignored when it is given.
    insertion : float, optional
        Stage position (mm) of the returned robot when the chain has a prismatic joint (the
        joint's value x 1000; default 0 clipped into its limits).
    links_per_module : int
        Links per module of the returned robot (default 2).
    name : str, optional
        Robot name (default the URDF's ``<robot name>``).

    Returns
    -------
    Robot
        DH columns, ``limits`` (rad; ``continuous`` -> ``[-pi, pi]``), ``base`` (mm), and the
        prismatic joint as ``insertion_limits`` (mm; ``(0, 0)`` when the chain has none).

    Raises
    ------
    FileNotFoundError
        If ``source`` names a file that does not exist.
    ValueError
        One line naming the element: not well-formed XML, a joint without parent/child, an
        unknown or unsupported joint type (``floating``, ``planar``, ``mimic``), a missing
        link, a link with two parents, a branching tree without ``tip_link``, non-numeric or
        non-finite ``xyz``/``rpy``/limits, a zero axis, a second prismatic joint or one after
        a revolute joint, or an insertion axis not perpendicular to joint 1's axis.
    TypeError
        If ``source`` is not a path or text.

    Examples
    --------
    >>> import snakeik
    >>> from snakeik.model.urdf_import import from_urdf
    >>> robot = snakeik.preset("paper-4link")
    >>> back = from_urdf(robot.to_urdf())
    >>> q = [0.3, -0.2, 0.5, 0.1]
    >>> bool(abs(snakeik.fk(back, q) - snakeik.fk(robot, q)).max() < 1e-9)
    True
    """
    for arg, value in (("base_link", base_link), ("tip_link", tip_link), ("name", name)):
        if value is not None and not isinstance(value, str):
            raise TypeError(f"{arg} must be a link name (str) or None, got {type(value).__name__}")
    robot_name, links, joints = _parse(source)
    chain = _chain(links, joints, base_link, tip_link)
    # every joint's frame in the base link's frame at the zero configuration (mm)
    pose = np.eye(4)
    moving: list[tuple[_Joint, Array]] = []
    for j in chain:
        if j.kind in ("floating", "planar"):
            raise _err(f"joint {j.name!r}", f"type {j.kind!r} is not supported in a snakeik chain")
        if j.mimic:
            raise _err(
                f"joint {j.name!r}", "<mimic> joints are not supported (each snakeik joint moves on its own)"
            )
        pose = pose @ j.origin
        if j.kind != "fixed":
            moving.append((j, pose))
    tip_pose = pose
    stage = [(j, p) for j, p in moving if j.kind == "prismatic"]
    revolute = [(j, p) for j, p in moving if j.kind != "prismatic"]
    if len(stage) > 1:
        raise _err(
            f"joint {stage[1][0].name!r}", "is a second prismatic joint; snakeik has one insertion stage"
        )
    if stage and moving[0][0].kind != "prismatic":
        raise _err(
            f"joint {stage[0][0].name!r}",
            "prismatic joint after a revolute joint; only an insertion stage before joint 1 is supported",
        )
    if not revolute:
        raise ValueError(
            f"URDF chain {chain[0].parent if chain else base_link!r} -> tip has no revolute joint"
        )
    z0 = revolute[0][1][:3, :3] @ revolute[0][0].axis
    z0 = _unit(z0)
    p0 = revolute[0][1][:3, 3]
    if stage:
        x0 = stage[0][1][:3, :3] @ stage[0][0].axis
        if abs(float(x0 @ z0)) > PARALLEL_TOL:
            raise _err(
                f"joint {stage[0][0].name!r}",
                f"insertion axis is at {math.degrees(math.acos(min(1.0, abs(float(x0 @ z0))))):.6g} deg "
                f"to the axis of joint {revolute[0][0].name!r}; snakeik's stage moves along base X, "
                "perpendicular to joint 1",
            )
        lo, hi = stage[0][0].limits or (0.0, 0.0)
    else:
        # no stage: base x from the base link's x axis (y if that is near joint 1's axis);
        # joint 1's frame origin is on its axis, so it is the base origin
        x0 = np.array([1.0, 0.0, 0.0]) if abs(z0[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        lo = hi = 0.0
    x0 = _unit(x0 - float(x0 @ z0) * z0)
    base = np.eye(4)
    base[:3, 0], base[:3, 1], base[:3, 2], base[:3, 3] = x0, np.cross(z0, x0), z0, p0
    n = len(revolute)
    a, alpha, d, offset = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    o, x, z = p0, x0, z0
    for i in range(n):
        if i + 1 < n:
            jp = revolute[i + 1][1]
            p, w = jp[:3, 3], _unit(jp[:3, :3] @ revolute[i + 1][0].axis)
            c = np.cross(z, w)
            sin = float(np.linalg.norm(c))
            r = p - o
            if sin > PARALLEL_TOL:
                cn = c / sin
                # closest points o + t z and p + s w of the two axes; |z x w|^2 rather than
                # 1 - (z.w)^2, which cancels catastrophically for nearly parallel axes
                t = float(np.cross(r, w) @ c) / (sin * sin)
                s = float(np.cross(r, z) @ c) / (sin * sin)
                gap = float((p + s * w - o - t * z) @ cn)
                xi = cn if gap >= 0.0 else -cn
                d[i], a[i] = t, abs(gap)
                o_next = p + s * w
            else:
                v = r - float(r @ w) * w  # perpendicular from o to the parallel axis
                v = v - float(v @ z) * z
                dist = float(np.linalg.norm(v))
                xi = v / dist if dist > _LENGTH_TOL_MM else x
                a[i] = dist if dist > _LENGTH_TOL_MM else 0.0
                o_next = o + a[i] * xi
            alpha[i] = _angle_about(z, w, xi)
            offset[i] = _angle_about(x, xi, z)
            o, x, z = o_next, xi, w
        else:
            rot = np.column_stack([x, np.cross(z, x), z])
            local = rot.T @ (tip_pose[:3, 3] - o)
            zt = rot.T @ tip_pose[:3, 2]
            xt = rot.T @ tip_pose[:3, 0]
            d[i] = local[2]
            # theta_offset from the tip frame's x axis when it is perpendicular to z_{n-1} and
            # the tip lies on it (then DH frame N is the tip frame: exports always), else from
            # the tip's position (a short last link's direction is noisy, its x axis is not)
            th = math.atan2(xt[1], xt[0])
            along = local[0] * math.cos(th) + local[1] * math.sin(th)
            across = -local[0] * math.sin(th) + local[1] * math.cos(th)
            if abs(xt[2]) <= PARALLEL_TOL and abs(across) <= _ON_AXIS_TOL_MM:
                offset[i], a[i] = th, along
            elif math.hypot(local[0], local[1]) > _LENGTH_TOL_MM:
                offset[i], a[i] = math.atan2(local[1], local[0]), math.hypot(local[0], local[1])
            else:
                offset[i] = th if math.hypot(xt[0], xt[1]) > PARALLEL_TOL else 0.0
            co, so = math.cos(offset[i]), math.sin(offset[i])
            y_comp = -so * zt[0] + co * zt[1]  # tip z along the turned frame's y axis
            alpha[i] = math.atan2(-y_comp, zt[2]) if math.hypot(y_comp, zt[2]) > PARALLEL_TOL else 0.0
    limits = np.array([j.limits for j, _ in revolute], dtype=float)
    if insertion is None:
        insertion = min(max(0.0, lo), hi)
    for arr, label in ((a, "a"), (d, "d"), (base, "base")):
        if not np.isfinite(arr).all():
            raise ValueError(f"URDF chain gives a non-finite {label}: lengths too large")
    return Robot(
        a=a,
        alpha=alpha,
        d=d,
        theta_offset=offset,
        limits=limits,
        base=base,
        insertion=insertion,
        insertion_limits=[lo, hi],
        links_per_module=links_per_module,
        name=robot_name if name is None else name,
    )
