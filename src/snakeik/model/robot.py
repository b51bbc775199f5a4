"""The robot model: a serial chain of revolute joints in standard DH form.

Each link ``i`` contributes ``T_i = Rz(theta_i + theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
(the paper's Eq. 14).  The chain sits on a translational (insertion) stage that
moves it along the base X axis, optionally after a fixed base pose.

Lengths are in millimetres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.model.bounds import MAX_LINKS
from snakeik.model.tolerances import ROTATION_TOL
from snakeik.model.validate import as_float_array, check_finite, check_int

__all__ = ["Robot", "check_robot", "register_writer"]

#: Robot-file writers by format name, each ``writer(robot, path, **options) -> str``.
#: :mod:`snakeik.model` (the package, which stands above this module and the writers) registers
#: ``"urdf"`` (:func:`snakeik.model.urdf.to_urdf`) and ``"mjcf"`` (:func:`snakeik.model.mjcf.to_mjcf`),
#: so that this module, which every writer imports, imports none of them.
_WRITERS: dict[str, Callable[..., str]] = {}

_FILE_KEYS = {
    "name",
    "a",
    "alpha",
    "d",
    "theta_offset",
    "limits",
    "base",
    "insertion",
    "insertion_limits",
    "links_per_module",
}
_MODULE_KEYS = {"modules", "link_lengths", "twists"}

Array = NDArray[np.float64]


def _readonly(arr: ArrayLike) -> Array:
    out = np.array(arr, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


def _column(value: ArrayLike | None, n: int, name: str, default: float) -> Array:
    if value is None:
        return np.full(n, default)
    arr = as_float_array(value, name)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) (one value per link), got shape {arr.shape}")
    check_finite(arr, name, last_axis=False)
    return arr


def _check_limits(value: ArrayLike | None, n: int) -> Array:
    """Joint limits ``(n, 2)`` rad; default ``[-pi, pi]`` per joint."""
    if value is None:
        return np.tile([-math.pi, math.pi], (n, 1))
    lim = as_float_array(value, "limits")
    if lim.shape != (n, 2):
        raise ValueError(
            f"limits must have shape ({n}, 2) (lower, upper in rad per joint), got shape {lim.shape}"
        )
    if not np.isfinite(lim).all():
        j = int(np.argmax(~np.isfinite(lim).all(axis=1)))
        raise ValueError(
            f"limits[{j}] must be finite (lower, upper in rad), got {lim[j].tolist()}; "
            "a revolute joint that turns freely is written [-pi, pi]"
        )
    bad = lim[:, 0] > lim[:, 1]
    if bad.any():
        j = int(np.argmax(bad))
        raise ValueError(f"limits[{j}] has lower > upper: {lim[j].tolist()}")
    return lim


def _has_bool(value: object, depth: int = 0) -> bool:
    """Whether a (nested) file value holds a boolean, which is not a number (``true`` is not 1)."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind == "b"
    if isinstance(value, (list, tuple)) and depth < 4:
        return any(_has_bool(v, depth + 1) for v in value)
    return False


def _det3(r: list[list[float]]) -> float:
    # scalar 3x3 determinant: several times cheaper than np.linalg.det on one matrix
    return (
        r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
    )


def _check_base(value: ArrayLike | None) -> Array:
    """A rigid base pose ``(4, 4)``: proper orthonormal rotation, last row ``0 0 0 1``."""
    if value is None:
        return np.eye(4)
    base = as_float_array(value, "base")
    if base.shape != (4, 4):
        raise ValueError(f"base must be a (4, 4) homogeneous transform, got shape {base.shape}")
    check_finite(base, "base", last_axis=False)
    rot = base[:3, :3]
    # max-abs checks: np.allclose costs more than the rest of the validation
    if (
        float(np.abs(rot @ rot.T - np.eye(3)).max()) > ROTATION_TOL
        or float(np.abs(base[3] - (0.0, 0.0, 0.0, 1.0)).max()) > ROTATION_TOL
    ):
        raise ValueError(
            "base must be a rigid homogeneous transform (orthonormal rotation, last row 0 0 0 1)"
        )
    det = _det3(rot.tolist())
    if abs(det - 1.0) > ROTATION_TOL:
        raise ValueError(
            f"base must be a proper rotation (det = +1, right-handed), got det = {det:+.6g}: "
            "base[:3, :3] is a reflection"
        )
    return base


def _check_insertion(insertion: float, limits: ArrayLike | None) -> tuple[float, Array]:
    """Stage position (mm) and its travel ``(2,)`` mm; the position must lie inside."""
    if isinstance(insertion, (bool, np.bool_, str, bytes)) or insertion is None:
        raise TypeError(f"insertion must be a number (stage position in mm), got {insertion!r}")
    try:
        ins = float(insertion)
    except OverflowError:
        raise ValueError(f"insertion must be finite (mm), got {insertion!r}") from None
    except (TypeError, ValueError):
        raise TypeError(f"insertion must be a number (stage position in mm), got {insertion!r}") from None
    if not math.isfinite(ins):
        raise ValueError(f"insertion must be finite (mm), got {insertion!r}")
    if limits is None:
        ilim = np.array([-math.inf, math.inf])
    else:
        if isinstance(limits, (list, tuple)) and len(limits) == 2:
            # a saved file writes an unbounded side as null (JSON has no infinity)
            limits = [
                -math.inf if limits[0] is None else limits[0],
                math.inf if limits[1] is None else limits[1],
            ]
        ilim = as_float_array(limits, "insertion_limits")
        if ilim.shape != (2,) or np.isnan(ilim).any() or ilim[0] > ilim[1]:
            raise ValueError(f"insertion_limits must be (lower, upper) in mm, got {limits!r}")
    if not (ilim[0] <= ins <= ilim[1]):
        raise ValueError(f"insertion {ins} mm is outside insertion_limits {ilim.tolist()}")
    return ins, ilim


@dataclass(frozen=True, eq=False, init=False)
class Robot:
    """A modular snake chain described by DH columns.

    Parameters
    ----------
    a : array_like, shape (n,)
        Link lengths in mm.
    alpha : array_like, shape (n,)
        Link twists in rad.
    d : array_like, shape (n,), optional
        Link offsets in mm (default 0).
    theta_offset : array_like, shape (n,), optional
        Joint zero offsets in rad (default 0).
    limits : array_like, shape (n, 2), optional
        Lower and upper joint limits in rad (default ``[-pi, pi]``).
    base : array_like, shape (4, 4), optional
        Homogeneous pose of the stage frame in the world (default identity): a
        proper rotation (orthonormal, ``det = +1``) and a last row ``0 0 0 1``,
        both within :data:`~snakeik.model.tolerances.ROTATION_TOL`.
    insertion : float
        Stage displacement along the base X axis, mm.
    insertion_limits : array_like, shape (2,), optional
        Stage travel in mm (default unbounded).
    links_per_module : int
        Links in one module (2 for the paper's robot).  :attr:`n_modules` counts
        the complete modules, ``n // links_per_module``.
    name : str
        Display name.

    Raises
    ------
    ValueError
        Naming the argument: a wrong shape, a non-finite value, limits with
        lower > upper, a ``base`` that is not a rigid transform with a proper
        rotation (a reflection is rejected), an insertion outside its limits.
    TypeError
        For a non-numeric column or a non-integer ``links_per_module``.

    Examples
    --------
    >>> import snakeik
    >>> robot = snakeik.preset("paper-4link")
    >>> robot.n, robot.n_modules
    (4, 2)
    """

    a: Array
    alpha: Array
    d: Array
    theta_offset: Array
    limits: Array
    base: Array
    insertion: float
    insertion_limits: Array
    links_per_module: int
    name: str
    _base_is_identity: bool = field(init=False, repr=False)
    _pose: Array = field(init=False, repr=False)

    def __init__(
        self,
        a: ArrayLike,
        alpha: ArrayLike,
        d: ArrayLike | None = None,
        theta_offset: ArrayLike | None = None,
        limits: ArrayLike | None = None,
        base: ArrayLike | None = None,
        insertion: float = 0.0,
        insertion_limits: ArrayLike | None = None,
        links_per_module: int = 2,
        name: str = "custom",
    ) -> None:
        a_arr = as_float_array(a, "a")
        if a_arr.ndim != 1 or a_arr.size == 0:
            raise ValueError(
                f"a must be a 1-D array with at least one link length (mm), got shape {a_arr.shape}"
            )
        if a_arr.size > MAX_LINKS:
            raise ValueError(
                f"a has {a_arr.size} links; a robot has at most {MAX_LINKS} (snakeik.model.bounds.MAX_LINKS)"
            )
        check_finite(a_arr, "a", last_axis=False)
        n = a_arr.size
        cols = {
            "a": a_arr,
            "alpha": _column(alpha, n, "alpha", 0.0),
            "d": _column(d, n, "d", 0.0),
            "theta_offset": _column(theta_offset, n, "theta_offset", 0.0),
            "limits": _check_limits(limits, n),
            "base": _check_base(base),
        }
        ins, cols["insertion_limits"] = _check_insertion(insertion, insertion_limits)
        lpm = check_int(links_per_module, "links_per_module", minimum=1)
        for key, val in cols.items():
            object.__setattr__(self, key, _readonly(val))
        object.__setattr__(self, "insertion", ins)
        object.__setattr__(self, "links_per_module", lpm)
        object.__setattr__(self, "name", str(name))
        self._derive()

    def _derive(self) -> None:
        """Cached pose (set once, at construction)."""
        base = self.base
        ins = self.insertion
        object.__setattr__(self, "_base_is_identity", bool(ins == 0.0 and np.array_equal(base, np.eye(4))))
        pose = np.array(base)
        pose[:3, 3] += ins * pose[:3, 0]
        object.__setattr__(self, "_pose", _readonly(pose))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_modules(
        cls,
        n_modules: int,
        link_lengths: ArrayLike = (11.0, 53.12),
        twists: ArrayLike = (-math.pi / 2, math.pi / 2),
        *,
        name: str | None = None,
        **kwargs: Any,
    ) -> Robot:
        """Build a chain of ``n_modules`` identical modules.

        Parameters
        ----------
        n_modules : int
            Number of modules; the chain has ``n_modules * len(link_lengths)`` links.
        link_lengths : sequence of float
            Link lengths (mm) of one module, base to tip.  Default: the paper's
            simulated robot, connecting link (11 mm) first, proper link (53.12 mm) second.
        twists : sequence of float
            Link twists (rad) of one module, same length as ``link_lengths``.
        name : str, optional
            Display name (default ``"<n_modules>-module"``).
        **kwargs
            Passed to :class:`Robot` (``limits``, ``base``, ...).

        Returns
        -------
        Robot
            With ``links_per_module = len(link_lengths)``.

        Raises
        ------
        ValueError
            If ``link_lengths`` and ``twists`` differ in length or are empty.
        """
        n_modules = check_int(n_modules, "n_modules", minimum=1, maximum=MAX_LINKS)
        ll = as_float_array(link_lengths, "link_lengths").ravel()
        tw = as_float_array(twists, "twists").ravel()
        if ll.size == 0 or ll.shape != tw.shape:
            raise ValueError(
                f"link_lengths and twists must have the same non-zero length, got {ll.size} and {tw.size}"
            )
        if n_modules * ll.size > MAX_LINKS:
            raise ValueError(
                f"n_modules * len(link_lengths) = {n_modules * ll.size} links; a robot has at most "
                f"{MAX_LINKS} (snakeik.model.bounds.MAX_LINKS)"
            )
        return cls(
            a=np.tile(ll, n_modules),
            alpha=np.tile(tw, n_modules),
            links_per_module=ll.size,
            name=name or f"{n_modules}-module",
            **kwargs,
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Robot:
        """Build a robot from a mapping (the file format of :meth:`load`).

        Parameters
        ----------
        data : dict
            Either DH columns (``a``, ``alpha``, optional ``d``, ``theta_offset``,
            ``limits``, ...) or ``modules`` + ``link_lengths`` + ``twists``; may be
            nested under a ``robot`` key.

        Returns
        -------
        Robot

        Raises
        ------
        TypeError
            If ``data`` is not a mapping.
        ValueError
            For an unknown or missing key.
        """
        if not isinstance(data, Mapping):
            raise TypeError(f"robot description must be a mapping, got {type(data).__name__}")
        spec = dict(data)
        if isinstance(spec.get("robot"), Mapping) and "a" not in spec:
            spec = dict(spec["robot"])
        for key, value in spec.items():
            if key != "name" and _has_bool(value):
                raise TypeError(f"robot key {key!r} must hold numbers, not booleans: {value!r}")
            if key in ("insertion", "modules") and value is None:
                raise TypeError(f"robot key {key!r} must be a number, got null/None")
        if "modules" in spec:
            n = spec.pop("modules")
            ll = spec.pop("link_lengths", (11.0, 53.12))
            tw = spec.pop("twists", (-math.pi / 2, math.pi / 2))
            unknown = set(spec) - _FILE_KEYS
            if unknown:
                raise ValueError(
                    f"unknown robot keys {sorted(unknown)}; allowed: {sorted(_FILE_KEYS | _MODULE_KEYS)}"
                )
            return cls.from_modules(n, ll, tw, **spec)
        unknown = set(spec) - _FILE_KEYS
        if unknown:
            raise ValueError(f"unknown robot keys {sorted(unknown)}; allowed: {sorted(_FILE_KEYS)}")
        for key in ("a", "alpha"):
            if key not in spec:
                raise ValueError(f"robot description is missing required key {key!r}")
        return cls(**spec)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python description that :meth:`from_dict` reads back exactly.

        Returns
        -------
        dict
            DH columns as lists; ``base``, ``insertion`` and ``insertion_limits``
            only where they differ from the defaults.
        """
        out: dict[str, Any] = {
            "name": self.name,
            "a": self.a.tolist(),
            "alpha": self.alpha.tolist(),
            "d": self.d.tolist(),
            "theta_offset": self.theta_offset.tolist(),
            "limits": self.limits.tolist(),
            "links_per_module": self.links_per_module,
        }
        if not np.array_equal(self.base, np.eye(4)):
            out["base"] = self.base.tolist()
        if self.insertion != 0.0:
            out["insertion"] = self.insertion
        if np.isfinite(self.insertion_limits).any():
            # JSON has no infinity: an unbounded side is written as None (null)
            out["insertion_limits"] = [
                v if math.isfinite(v) else None for v in self.insertion_limits.tolist()
            ]
        return out

    @classmethod
    def load(cls, path: str | Path) -> Robot:
        """Read a robot from a ``.json`` or ``.toml`` file (see :meth:`from_dict`).

        Parameters
        ----------
        path : str or Path
            The file.

        Returns
        -------
        Robot

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        ValueError, TypeError
            Naming the file, for unparsable or malformed content (the message of
            :meth:`from_dict` prefixed with the file name).
        """
        from snakeik.model.files import read_mapping

        data = read_mapping(path, "robot")
        try:
            return cls.from_dict(data)
        except (TypeError, ValueError) as exc:  # same type, message prefixed with the file name
            kind = TypeError if isinstance(exc, TypeError) else ValueError
            raise kind(f"{Path(path).name}: {exc}") from None

    def save(self, path: str | Path) -> Path:
        """Write the robot to ``.json`` (stdlib) or ``.toml`` (needs ``tomli-w``).

        Parameters
        ----------
        path : str or Path
            Output file; its suffix picks the format.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        ValueError
            For another suffix.
        OSError
            If writing fails; an existing file at ``path`` is then left untouched
            (the file is written to a temporary file and renamed).
        """
        from snakeik.model.files import write_mapping

        # strict JSON: an unbounded insertion side is null, never Infinity; TOML has inf (and no null)
        data = self.to_dict()
        toml_data = dict(data)
        if "insertion_limits" in data:
            lo, hi = data["insertion_limits"]
            toml_data["insertion_limits"] = [-math.inf if lo is None else lo, math.inf if hi is None else hi]
        return write_mapping(path, data, "robot", toml_data=toml_data)

    def to_urdf(self, path: str | Path | None = None, *, mass: Any = None, actuator: Any = None) -> str:
        """The robot as URDF text (SI units); see :func:`snakeik.model.urdf.to_urdf`.

        Parameters
        ----------
        path : str or Path, optional
            Also write the text there (atomically).
        mass : snakeik.model.mass.MassModel, optional
            Mass parameters of the inertials.
        actuator : object, optional
            Joint effort/velocity limits (e.g. ``snakeik.model.actuator.ActuatorModel``).

        Returns
        -------
        str
        """
        return _writer("urdf")(self, path, mass=mass, actuator=actuator)

    def to_mjcf(
        self,
        path: str | Path | None = None,
        *,
        mass: Any = None,
        actuator: Any = None,
        gravity: bool = True,
        **options: Any,
    ) -> str:
        """The robot as MJCF text (SI units); see :func:`snakeik.model.mjcf.to_mjcf`.

        Parameters
        ----------
        path : str or Path, optional
            Also write the text there (atomically).
        mass : snakeik.model.mass.MassModel, optional
            Mass parameters of the inertials.
        actuator : object, optional
            Joint gains, limits and armature (e.g. ``snakeik.model.actuator.ActuatorModel``).
        gravity : bool
            Standard gravity along world -z (default) or none.
        **options
            ``timestep``, ``floor``, ``link_radius`` of :func:`~snakeik.model.mjcf.to_mjcf`.

        Returns
        -------
        str
        """
        return _writer("mjcf")(self, path, mass=mass, actuator=actuator, gravity=gravity, **options)

    # ------------------------------------------------------------------ derived
    @property
    def n(self) -> int:
        """Number of joints (= links)."""
        return int(self.a.size)

    @property
    def n_modules(self) -> int:
        """Number of complete modules, ``n // links_per_module``.

        A chain whose ``n`` is not a multiple of ``links_per_module`` (a 3-link
        planar arm, a :meth:`sub_chain` of odd length) keeps its trailing links
        out of the count; follow-the-lead checks that the chain is whole modules.
        """
        return self.n // self.links_per_module

    @property
    def reach(self) -> float:
        """Upper bound on the tip distance from the first joint, mm (sum of ``|a|`` and ``|d|``)."""
        return float(np.abs(self.a).sum() + np.abs(self.d).sum())

    @property
    def base_pose(self) -> Array:
        """World pose of joint 1's frame: ``base @ Tx(insertion)``, shape (4, 4), read-only."""
        return self._pose

    def _replaced(self, **changes: Any) -> Robot:
        # dataclasses.replace, typed for the constructor's arguments (which validates them again)
        kwargs: dict[str, Any] = {
            "a": self.a,
            "alpha": self.alpha,
            "d": self.d,
            "theta_offset": self.theta_offset,
            "limits": self.limits,
            "base": self.base,
            "insertion": self.insertion,
            "insertion_limits": self.insertion_limits,
            "links_per_module": self.links_per_module,
            "name": self.name,
        }
        kwargs.update(changes)
        return Robot(**kwargs)

    def with_insertion(self, insertion: float) -> Robot:
        """Same robot with the stage at another position.

        Parameters
        ----------
        insertion : float
            Stage position along base X, mm.

        Returns
        -------
        Robot
        """
        return self._replaced(insertion=insertion)

    def with_base(self, base: ArrayLike) -> Robot:
        """Same robot on another base pose.

        Parameters
        ----------
        base : array_like, shape (4, 4)
            Rigid transform with a proper rotation.

        Returns
        -------
        Robot
        """
        return self._replaced(base=base)

    def at_origin(self) -> Robot:
        """Same chain with identity base and zero insertion (its own base frame).

        Returns
        -------
        Robot
            ``self`` when it is already at the origin; built once per robot (a robot never changes).
        """
        if self._base_is_identity:
            return self
        hit: Robot | None = self.__dict__.get("_origin")
        if hit is None:
            hit = self._replaced(base=None, insertion=0.0, insertion_limits=None)
            object.__setattr__(self, "_origin", hit)
        return hit

    def sub_chain(self, start: int, stop: int, *, name: str | None = None) -> Robot:
        """Links ``start:stop`` as a robot of their own (at the origin).

        Parameters
        ----------
        start, stop : int
            Slice of the links (Python slice rules).
        name : str, optional
            Display name (default ``"<name>[start:stop]"``).

        Returns
        -------
        Robot

        Raises
        ------
        ValueError
            If the slice is empty.
        """
        sl = slice(start, stop)
        if len(range(self.n)[sl]) == 0:
            raise ValueError(f"sub_chain({start}, {stop}) is empty for a {self.n}-link robot")
        return Robot(
            a=self.a[sl],
            alpha=self.alpha[sl],
            d=self.d[sl],
            theta_offset=self.theta_offset[sl],
            limits=self.limits[sl],
            links_per_module=self.links_per_module,
            name=name or f"{self.name}[{start}:{stop}]",
        )

    def dh_table(self) -> str:
        """The DH table as aligned text (mm, rad).

        Returns
        -------
        str
            One header line and one line per link.
        """
        rows = [
            f"{'link':>4}  {'a (mm)':>8}  {'alpha (rad)':>11}  {'d (mm)':>7}  "
            f"{'offset':>7}  {'limits (rad)':>17}"
        ]
        for i in range(self.n):
            rows.append(
                f"{i + 1:>4}  {self.a[i]:>8.3f}  {self.alpha[i]:>+11.4f}  {self.d[i]:>7.3f}  "
                f"{self.theta_offset[i]:>7.3f}  [{self.limits[i, 0]:+.3f}, {self.limits[i, 1]:+.3f}]"
            )
        return "\n".join(rows)

    def __repr__(self) -> str:
        return (
            f"Robot(name={self.name!r}, n={self.n}, a={self.a.tolist()}, "
            f"alpha={np.round(self.alpha, 4).tolist()})"
        )


def check_robot(robot: object) -> Robot:
    """``robot`` itself if it is a :class:`Robot`, for the API boundary of every function that takes one.

    Parameters
    ----------
    robot : object
        The argument to check.

    Returns
    -------
    Robot
        The same object.

    Raises
    ------
    TypeError
        If ``robot`` is not a :class:`Robot` (one line, naming the argument and what came).
    """
    if not isinstance(robot, Robot):
        raise TypeError(
            f"robot must be a snakeik.Robot (e.g. snakeik.preset('paper-4link')), got {type(robot).__name__}"
        )
    return robot


def register_writer(fmt: str, writer: Callable[..., str]) -> None:
    """Make ``writer`` the robot-file writer behind ``Robot.to_<fmt>`` (``"urdf"``, ``"mjcf"``).

    Parameters
    ----------
    fmt : str
        Format name.
    writer : callable
        ``writer(robot, path=None, **options) -> str``: the file's text, also written to ``path``.
    """
    if not callable(writer):
        raise TypeError(f"writer must be callable, got {type(writer).__name__}")
    _WRITERS[str(fmt)] = writer


def _writer(fmt: str) -> Callable[..., str]:
    try:
        return _WRITERS[fmt]
    except KeyError:
        raise RuntimeError(
            f"no {fmt} writer is registered (importing snakeik.model registers them); "
            f"registered: {sorted(_WRITERS)}"
        ) from None
