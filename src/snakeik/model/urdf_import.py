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

Every import is checked: the robot's FK is compared with the plain product of the URDF's
transforms (:mod:`snakeik.model.urdf_chain`) at 300 configurations (random stage values too) at
every joint origin and the tip, and refused (one line, the first joint where it shows) when it is
more than ``tol_mm`` (1e-6 mm) off.  The DH parameters are computed in 60-digit decimal
arithmetic from the parsed transforms (:mod:`snakeik.model.urdf_dh`), so nearly parallel axes
(CAD noise) import exactly, their common normal far along the axis (a warning says so, and
which ``tol_mm`` takes them as parallel with bounded ``d``).  The tip's orientation is
reproduced where DH frame ``n`` can hold it (always for files from
:func:`snakeik.model.urdf.to_urdf`).  Lengths are converted from m to mm.  Parsed with expat,
DTDs and entity declarations refused by the parser whatever the encoding; every malformed input
raises ``ValueError`` naming the element.
"""

from __future__ import annotations

import math
import re
import warnings
import xml.etree.ElementTree as ET
import xml.parsers.expat as expat
from decimal import Decimal
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from snakeik.model.robot import Robot
from snakeik.model.urdf_chain import (
    AXIS_POINT_MM,
    CHECK_CONFIGS,
    Reference,
    UrdfJoint,
    import_mismatch,
    reference,
)
from snakeik.model.urdf_dh import (
    SKEW_FK_RTOL,
    DHColumns,
    Vec,
    along,
    as_unit,
    compose,
    dh_columns,
    world_axis,
)

__all__ = ["IMPORT_TOL_MM", "PARALLEL_TOL", "PLAUSIBLE_LENGTH_MM", "URDFImportWarning", "from_urdf"]

Array = NDArray[np.float64]

#: ``|cos|`` of the angle between the insertion stage's axis and joint 1's above which the stage is
#: refused as not perpendicular (snakeik's stage moves along base X, joint 1 turns about base Z).
PARALLEL_TOL = 1e-6
#: Default ``tol_mm`` of :func:`from_urdf`: the largest FK mismatch (mm) an import may have.
IMPORT_TOL_MM = 1e-6
#: A joint origin farther (mm) from its parent link than this, or a longer stage travel, draws a
#: warning: a snake's links are mm to cm; 11,000 mm is a file written in mm, not m.
PLAUSIBLE_LENGTH_MM = 2000.0
#: Constructions tried for nearly parallel axes, in order, until one passes the FK check
#: (:func:`snakeik.model.urdf_dh.dh_columns`).
_MODES = ("bounded", "auto", "exact")
#: Largest joint origin offset accepted, mm (1000 km): keeps every product of a long chain finite.
_MAX_OFFSET_MM = 1e9


class URDFImportWarning(UserWarning):
    """An import that is exact but most likely not what the file meant (one line, the joint named)."""


_NUMERAL = re.compile(r"\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\s*")
_KNOWN_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


_Joint = UrdfJoint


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
    missing: tuple[str, ...] = ()
    if kind in ("revolute", "prismatic"):
        lims = el.findall("limit")
        if len(lims) != 1:
            raise _err(what, f"needs exactly one <limit> (a {kind} joint; URDF spec)")
        mm = kind == "prismatic"
        lo = _numbers(lims[0].get("lower"), 1, what, "<limit lower>", (0.0,), to_mm=mm)[0]
        hi = _numbers(lims[0].get("upper"), 1, what, "<limit upper>", (0.0,), to_mm=mm)[0]
        missing = tuple(side for side in ("lower", "upper") if lims[0].get(side) is None)
        if lo > hi:
            raise _err(
                what,
                f"<limit lower={lims[0].get('lower')!r} upper={lims[0].get('upper')!r}> has lower > upper",
            )
        limits = (lo, hi)
    elif kind == "continuous":
        limits = (-math.pi, math.pi)
    mimic = el.find("mimic") is not None and kind != "fixed"
    return _Joint(name, kind, ends[0], ends[1], origin, axis, limits, mimic, missing)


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


class _Refused(Exception):
    """A DTD or entity declaration met by the XML parser (turned into a one-line ValueError)."""


def _refuse_doctype(name: str, system_id: str | None, public_id: str | None, internal: int) -> None:
    if internal or system_id or public_id:
        raise _Refused(f"<!DOCTYPE {name}> with a DTD")


def _refuse_entity(name: str, *_: object) -> None:
    raise _Refused(f"<!ENTITY {name}>")


def _qname(name: str) -> str:
    # expat gives "uri}local" for a namespaced name; ElementTree writes "{uri}local"
    return "{" + name if "}" in name else name


def _parse_xml(text: str | bytes) -> ET.Element:
    """The element tree of ``text``; DTDs and entity declarations refused by the parser itself.

    expat reads the document's own encoding (UTF-8, UTF-16 LE/BE with or without BOM, or the
    XML declaration's), so the refusal holds whatever the bytes look like; an entity reference
    without a declaration is then "undefined entity", a well-formedness error.
    """
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate(None, "}")
    parser.buffer_text = True
    parser.StartDoctypeDeclHandler = _refuse_doctype
    parser.EntityDeclHandler = _refuse_entity
    parser.UnparsedEntityDeclHandler = _refuse_entity
    parser.StartElementHandler = lambda tag, attrs: builder.start(
        _qname(tag), {_qname(k): v for k, v in attrs.items()}
    )
    parser.EndElementHandler = lambda tag: builder.end(_qname(tag))
    parser.CharacterDataHandler = builder.data
    try:
        parser.Parse(text, True)
    except _Refused as exc:
        raise ValueError(
            f"URDF: {exc} is not supported (no DTDs, no <!ENTITY> declarations: no entity expansion)"
        ) from None
    except expat.ExpatError as exc:
        raise ValueError(f"URDF is not well-formed XML: {exc}") from None
    except (UnicodeError, LookupError) as exc:
        raise ValueError(f"URDF cannot be decoded: {exc}") from None
    return builder.close()


def _parse(source: str | bytes | Path) -> tuple[str, dict[str, ET.Element], list[_Joint]]:
    root = _parse_xml(_read_text(source))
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


def _warn(message: str) -> None:
    warnings.warn(message, URDFImportWarning, stacklevel=3)


def _check_tol(tol_mm: object) -> float:
    if isinstance(tol_mm, (bool, np.bool_)) or not isinstance(tol_mm, (int, float, np.integer, np.floating)):
        raise TypeError(f"tol_mm must be a number (mm), got {type(tol_mm).__name__}")
    tol = float(tol_mm)
    if not (math.isfinite(tol) and tol > 0.0):
        raise ValueError(f"tol_mm must be a positive finite length (mm), got {tol_mm!r}")
    return tol


def _length(joint: _Joint) -> float:
    return float(np.linalg.norm(joint.origin[:3, 3]))


def _plausibility(chain: list[_Joint], arm: list[_Joint]) -> None:
    """One-line warnings for what imports but is most likely a mistake in the file."""
    for j in chain:
        if j.defaulted and j.kind != "fixed":
            unit = "mm" if j.kind == "prismatic" else "rad"
            lo, hi = j.limits or (0.0, 0.0)
            state = "locked" if lo == hi else "with a range"
            _warn(
                f"URDF joint {j.name!r}: <limit> has no {' or '.join(j.defaulted)}; imported {state} at "
                f"[{lo:g}, {hi:g}] {unit} (the URDF default 0): give both to let it move"
            )
    long = [j for j in arm if _length(j) > PLAUSIBLE_LENGTH_MM]
    if long:
        more = f" (and {len(long) - 1} more)" if len(long) > 1 else ""
        _warn(
            f"URDF joint {long[0].name!r}: origin is {_length(long[0]):.6g} mm from its parent link{more}, "
            f"more than {PLAUSIBLE_LENGTH_MM:g} mm: is the file in mm? URDF lengths are metres"
        )
    for j in chain:
        if j.kind == "prismatic" and j.limits and j.limits[1] - j.limits[0] > PLAUSIBLE_LENGTH_MM:
            _warn(
                f"URDF joint {j.name!r}: stage travel is {j.limits[1] - j.limits[0]:.6g} mm, more than "
                f"{PLAUSIBLE_LENGTH_MM:g} mm: is the file in mm? URDF lengths are metres"
            )


def from_urdf(
    source: str | bytes | Path,
    base_link: str | None = None,
    tip_link: str | None = None,
    *,
    insertion: float | None = None,
    links_per_module: int = 2,
    name: str | None = None,
    tol_mm: float = IMPORT_TOL_MM,
) -> Robot:
    """A snakeik robot from the serial chain ``base_link -> tip_link`` of a URDF, exact or refused.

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
    tol_mm : float
        Largest distance (mm) accepted between the imported robot's and the URDF's joint origins
        and tip, checked at :data:`~snakeik.model.urdf_chain.CHECK_CONFIGS` configurations
        (default :data:`IMPORT_TOL_MM`, 1e-6 mm).  A larger value lets nearly parallel axes whose
        exact DH common normal lies far away be taken as parallel (bounded ``d``), when that
        stays within it.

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
        One line naming the element: not well-formed XML, a DTD or entity declaration, a joint
        without parent/child, an unknown or unsupported joint type (``floating``, ``planar``,
        ``mimic``), a missing link, a link with two parents, a branching tree without
        ``tip_link``, non-numeric or non-finite ``xyz``/``rpy``/limits, a zero axis, a second
        prismatic joint or one after a revolute joint, an insertion axis not perpendicular to
        joint 1's axis; or, naming the first joint where it appears, an imported robot whose FK
        is more than ``tol_mm`` off the URDF's.
    TypeError
        If ``source`` is not a path or text, or ``tol_mm`` not a number.

    Warns
    -----
    URDFImportWarning
        One line each: a revolute or prismatic ``<limit>`` without ``lower``/``upper`` (imported
        as the URDF default 0, a locked joint); a joint origin or stage travel over
        :data:`PLAUSIBLE_LENGTH_MM` (a file in mm); nearly parallel axes imported exactly with a
        DH frame far from the arm (FK exact, but capsules and drawings use the frame origins).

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
    tol = _check_tol(tol_mm)
    robot_name, links, joints = _parse(source)
    chain = _chain(links, joints, base_link, tip_link)
    for j in chain:
        if j.kind in ("floating", "planar"):
            raise _err(f"joint {j.name!r}", f"type {j.kind!r} is not supported in a snakeik chain")
        if j.mimic:
            raise _err(
                f"joint {j.name!r}", "<mimic> joints are not supported (each snakeik joint moves on its own)"
            )
    at = [k for k, j in enumerate(chain) if j.kind != "fixed"]  # chain indices of the moving joints
    stage = [k for k in at if chain[k].kind == "prismatic"]
    revolute = [k for k in at if chain[k].kind != "prismatic"]
    if len(stage) > 1:
        raise _err(
            f"joint {chain[stage[1]].name!r}", "is a second prismatic joint; snakeik has one insertion stage"
        )
    if stage and stage[0] != at[0]:
        raise _err(
            f"joint {chain[stage[0]].name!r}",
            "prismatic joint after a revolute joint; only an insertion stage before joint 1 is supported",
        )
    if not revolute:
        raise ValueError(
            f"URDF chain {chain[0].parent if chain else base_link!r} -> tip has no revolute joint"
        )
    arm = chain[revolute[0] + 1 :]
    _plausibility(chain, arm)
    poses = compose([j.origin for j in chain])  # exact pose of each joint's frame at q = 0
    points = [poses[k][1] for k in revolute]
    axes = [world_axis(poses[k][0], chain[k].axis) for k in revolute]
    z0 = np.array([float(c) for c in axes[0]])
    if stage:
        x_stage = np.array([float(c) for c in world_axis(poses[stage[0]][0], chain[stage[0]].axis)])
        if abs(float(x_stage @ z0)) > PARALLEL_TOL:
            raise _err(
                f"joint {chain[stage[0]].name!r}",
                f"insertion axis is at {math.degrees(math.acos(min(1.0, abs(float(x_stage @ z0))))):.6g} deg "
                f"to the axis of joint {chain[revolute[0]].name!r}; snakeik's stage moves along base X, "
                "perpendicular to joint 1",
            )
        lo, hi = chain[stage[0]].limits or (0.0, 0.0)
        x0 = x_stage
    else:
        # no stage: base x from the base link's x axis (y if that is near joint 1's axis);
        # joint 1's frame origin is on its axis, so it is the base origin
        x0 = np.array([1.0, 0.0, 0.0]) if abs(z0[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        lo = hi = 0.0
    x0 = x0 - float(x0 @ z0) * z0
    sizes = [_length(j) for j in chain]
    # what a tilted axis moves: the chain beyond the joint, and the check point along each axis
    beyond = [float(sum(sizes[k + 1 :])) + AXIS_POINT_MM for k in revolute]
    limits = np.array([chain[k].limits for k in revolute], dtype=float)
    if insertion is None:
        insertion = min(max(0.0, lo), hi)
    ref = reference(chain, len(revolute), (lo, hi), insertion)
    tried: list[tuple[float, Robot, DHColumns, Array]] = []
    for mode in _MODES:
        cols = dh_columns(points, axes, poses[-1], as_unit(x0), beyond, beyond[0], mode)
        for arr, label in ((cols.a, "a"), (cols.d, "d"), (cols.base, "base")):
            if not np.isfinite(arr).all():
                raise ValueError(f"URDF chain gives a non-finite {label}: lengths too large")
        robot = Robot(
            a=cols.a,
            alpha=cols.alpha,
            d=cols.d,
            theta_offset=cols.theta_offset,
            limits=limits,
            base=cols.base,
            insertion=insertion,
            insertion_limits=[lo, hi],
            links_per_module=links_per_module,
            name=robot_name if name is None else name,
        )
        err = _mismatch(robot, cols, points, axes, ref)
        worst = float(err.max()) if not np.isnan(err).any() else math.inf
        tried.append((worst, robot, cols, err))
        if worst <= tol or not any(cols.limit_mm < pair.far_mm < math.inf for pair in cols.pairs):
            break  # accepted, or no other construction to try
    worst, robot, cols, err = min(tried, key=lambda t: t[0])  # the first of the best
    if not worst <= tol:
        raise _refusal(err, tol, chain, revolute, stage, cols)
    far = [p for p in cols.pairs if not p.parallel and cols.limit_mm < p.far_mm < math.inf]
    if far:
        p = far[0]
        first, second = chain[revolute[p.index]].name, chain[revolute[p.index + 1]].name
        _warn(
            f"URDF joint {second!r}: axis {p.sin:.2g} rad from parallel to the axis "
            f"of joint {first!r}, so their exact DH common normal is at d = "
            f"{robot.d[p.index]:.6g} mm: FK matches the URDF, but DH frame origins (link capsules, "
            f"drawings) lie far from the arm; tol_mm={_round_up(tried[0][0])} takes such axes as "
            "parallel (FK within that)"
        )
    return robot


def _round_up(x: float) -> str:
    """``x`` rounded up to one significant digit, as text (``3.2e-4`` -> ``'0.0004'``)."""
    if not (math.isfinite(x) and x > 0.0):
        return "1e-06"
    e = math.floor(math.log10(x))
    return f"{math.ceil(x / 10.0**e - 1e-9) * 10.0**e:.1g}"


def _mismatch(robot: Robot, cols: DHColumns, points: list[Vec], axes: list[Vec], ref: Reference) -> Array:
    """Per-link FK mismatch (mm) of ``robot`` against the URDF chain (``import_mismatch``)."""
    local = np.empty((robot.n, 2, 3))
    for k, (frame, p, w) in enumerate(zip(cols.frames, points, axes, strict=True)):
        local[k, 0] = frame.local(p)
        local[k, 1] = frame.local(along(p, w, AXIS_POINT_MM))
    return import_mismatch(robot, local, ref)


def _refusal(
    err: Array, tol: float, chain: list[_Joint], revolute: list[int], stage: list[int], cols: DHColumns
) -> ValueError:
    """One line naming the first joint whose check point is off, the error, and the likely cause."""
    n = err.size - 1
    k = int(np.argmax(~(err <= tol)))  # the first check point off (NaN counts as off)
    culprit = chain[revolute[k - 1]] if k >= 1 else chain[stage[0] if stage else revolute[0]]
    where = "the tip" if k == n else f"the origin of joint {chain[revolute[k]].name!r}"
    hint = ""
    near = [pair for pair in cols.pairs[: max(k, 1)] if cols.limit_mm < pair.far_mm < math.inf]
    if near:  # the far pair with the largest error either way
        pair = max(near, key=lambda pair: min(pair.bound_mm, SKEW_FK_RTOL * pair.far_mm))
        first, second = chain[revolute[pair.index]].name, chain[revolute[pair.index + 1]].name
        hint = (
            f"; the axes of joints {first!r} and {second!r} are {pair.sin:.2g} rad from parallel: exact DH "
            f"needs d = {pair.far_mm:.3g} mm, taken as parallel they are up to {pair.bound_mm:.2g} mm off "
            "(fix the axes, or give tol_mm)"
        )
    return _err(
        f"joint {culprit.name!r}",
        f"the imported DH robot is {float(err[k]):.3g} mm off the URDF at {where} (tol_mm = {tol:g} mm; "
        f"{float(np.nanmax(err)):.3g} mm at worst over {CHECK_CONFIGS} configurations){hint}",
    )
