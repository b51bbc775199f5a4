"""The robot model: a serial chain of revolute joints in standard DH form.

Each link ``i`` contributes ``T_i = Rz(theta_i + theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
(the paper's Eq. 14).  The chain sits on a translational (insertion) stage that
moves it along the base X axis, optionally after a fixed base pose.

Lengths are in millimetres, angles in radians.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from snakeik.model.validate import as_float_array, check_finite, check_int

__all__ = ["Robot"]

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


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=np.float64, copy=True)
    arr.setflags(write=False)
    return arr


def _column(value, n: int, name: str, default: float) -> np.ndarray:
    if value is None:
        return np.full(n, default)
    arr = as_float_array(value, name)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) (one value per link), got shape {arr.shape}")
    check_finite(arr, name, last_axis=False)
    return arr


@dataclass(frozen=True, eq=False)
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
        Homogeneous pose of the stage frame in the world (default identity).
    insertion : float
        Stage displacement along the base X axis, mm.
    insertion_limits : array_like, shape (2,), optional
        Stage travel in mm (default unbounded).
    links_per_module : int
        Links in one module (2 for the paper's robot).
    name : str
        Display name.

    Examples
    --------
    >>> import snakeik
    >>> robot = snakeik.preset("paper-4link")
    >>> robot.n
    4
    """

    a: np.ndarray
    alpha: np.ndarray
    d: np.ndarray = None
    theta_offset: np.ndarray = None
    limits: np.ndarray = None
    base: np.ndarray = None
    insertion: float = 0.0
    insertion_limits: np.ndarray = None
    links_per_module: int = 2
    name: str = "custom"
    _base_is_identity: bool = field(init=False, repr=False, default=True)
    _pose: np.ndarray = field(init=False, repr=False, default=None)
    _scalar_rows: tuple = field(init=False, repr=False, default=())

    def __post_init__(self):
        a = as_float_array(self.a, "a")
        if a.ndim != 1 or a.size == 0:
            raise ValueError(f"a must be a 1-D array with at least one link length (mm), got shape {a.shape}")
        check_finite(a, "a", last_axis=False)
        n = a.size
        alpha = _column(self.alpha, n, "alpha", 0.0)
        d = _column(self.d, n, "d", 0.0)
        off = _column(self.theta_offset, n, "theta_offset", 0.0)
        if self.limits is None:
            lim = np.tile([-math.pi, math.pi], (n, 1))
        else:
            lim = as_float_array(self.limits, "limits")
            if lim.shape != (n, 2):
                raise ValueError(
                    f"limits must have shape ({n}, 2) (lower, upper in rad per joint), got shape {lim.shape}"
                )
            if np.isnan(lim).any():
                raise ValueError("limits must not contain NaN")
            bad = lim[:, 0] > lim[:, 1]
            if bad.any():
                j = int(np.argmax(bad))
                raise ValueError(f"limits[{j}] has lower > upper: {lim[j].tolist()}")
        if self.base is None:
            base = np.eye(4)
        else:
            base = as_float_array(self.base, "base")
            if base.shape != (4, 4):
                raise ValueError(f"base must be a (4, 4) homogeneous transform, got shape {base.shape}")
            check_finite(base, "base", last_axis=False)
            rot = base[:3, :3]
            # max-abs checks: np.allclose costs more than the rest of the validation
            if (
                float(np.abs(rot @ rot.T - np.eye(3)).max()) > 1e-9
                or float(np.abs(base[3] - (0.0, 0.0, 0.0, 1.0)).max()) > 1e-9
            ):
                raise ValueError(
                    "base must be a rigid homogeneous transform (orthonormal rotation, last row 0 0 0 1)"
                )
        ins = float(self.insertion)
        if not math.isfinite(ins):
            raise ValueError(f"insertion must be finite (mm), got {self.insertion!r}")
        if self.insertion_limits is None:
            ilim = np.array([-math.inf, math.inf])
        else:
            ilim = as_float_array(self.insertion_limits, "insertion_limits")
            if ilim.shape != (2,) or np.isnan(ilim).any() or ilim[0] > ilim[1]:
                raise ValueError(
                    f"insertion_limits must be (lower, upper) in mm, got {self.insertion_limits!r}"
                )
        if not (ilim[0] <= ins <= ilim[1]):
            raise ValueError(f"insertion {ins} mm is outside insertion_limits {ilim.tolist()}")
        lpm = check_int(self.links_per_module, "links_per_module", minimum=1)
        for key, val in (
            ("a", a),
            ("alpha", alpha),
            ("d", d),
            ("theta_offset", off),
            ("limits", lim),
            ("base", base),
            ("insertion_limits", ilim),
        ):
            object.__setattr__(self, key, _readonly(val))
        object.__setattr__(self, "insertion", ins)
        object.__setattr__(self, "links_per_module", lpm)
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "_base_is_identity", bool(ins == 0.0 and np.array_equal(base, np.eye(4))))
        pose = np.array(base)
        pose[:3, 3] += ins * pose[:3, 0]
        object.__setattr__(self, "_pose", _readonly(pose))
        # per-link (a, d, cos alpha, sin alpha, offset) as floats for scalar code paths
        object.__setattr__(
            self,
            "_scalar_rows",
            tuple(
                (float(a[i]), float(d[i]), math.cos(alpha[i]), math.sin(alpha[i]), float(off[i]))
                for i in range(n)
            ),
        )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_modules(
        cls,
        n_modules: int,
        link_lengths=(11.0, 53.12),
        twists=(-math.pi / 2, math.pi / 2),
        *,
        name: str | None = None,
        **kwargs,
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
        **kwargs
            Passed to :class:`Robot` (``limits``, ``base``, ...).
        """
        n_modules = check_int(n_modules, "n_modules", minimum=1)
        ll = as_float_array(link_lengths, "link_lengths").ravel()
        tw = as_float_array(twists, "twists").ravel()
        if ll.size == 0 or ll.shape != tw.shape:
            raise ValueError(
                f"link_lengths and twists must have the same non-zero length, got {ll.size} and {tw.size}"
            )
        return cls(
            a=np.tile(ll, n_modules),
            alpha=np.tile(tw, n_modules),
            links_per_module=ll.size,
            name=name or f"{n_modules}-module",
            **kwargs,
        )

    @classmethod
    def from_dict(cls, data: dict) -> Robot:
        """Build a robot from a mapping (the file format of :meth:`load`).

        Either DH columns (``a``, ``alpha``, optional ``d``, ``theta_offset``, ``limits``)
        or ``modules`` + ``link_lengths`` + ``twists``.
        """
        if not isinstance(data, dict):
            raise TypeError(f"robot description must be a mapping, got {type(data).__name__}")
        data = dict(data)
        if "robot" in data and isinstance(data["robot"], dict) and "a" not in data:
            data = dict(data["robot"])
        if "modules" in data:
            n = data.pop("modules")
            ll = data.pop("link_lengths", (11.0, 53.12))
            tw = data.pop("twists", (-math.pi / 2, math.pi / 2))
            unknown = set(data) - _FILE_KEYS
            if unknown:
                raise ValueError(
                    f"unknown robot keys {sorted(unknown)}; allowed: {sorted(_FILE_KEYS | {'modules', 'link_lengths', 'twists'})}"
                )
            return cls.from_modules(n, ll, tw, **data)
        unknown = set(data) - _FILE_KEYS
        if unknown:
            raise ValueError(f"unknown robot keys {sorted(unknown)}; allowed: {sorted(_FILE_KEYS)}")
        for key in ("a", "alpha"):
            if key not in data:
                raise ValueError(f"robot description is missing required key {key!r}")
        return cls(**data)

    def to_dict(self) -> dict:
        """Plain-Python description that :meth:`from_dict` reads back exactly."""
        out = {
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
            out["insertion_limits"] = self.insertion_limits.tolist()
        return out

    @classmethod
    def load(cls, path) -> Robot:
        """Read a robot from a ``.json`` or ``.toml`` file (see :meth:`from_dict`)."""
        from snakeik.model.files import read_mapping

        data = read_mapping(path, "robot")
        return cls.from_dict(data)

    def save(self, path) -> Path:
        """Write the robot to ``.json`` (stdlib) or ``.toml`` (needs ``tomli-w``)."""
        path = Path(path)
        data = self.to_dict()
        # JSON and TOML cannot hold inf: drop unbounded limits.
        data["limits"] = [
            [lo if math.isfinite(lo) else None, hi if math.isfinite(hi) else None]
            for lo, hi in data["limits"]
        ]
        if any(v is None for row in data["limits"] for v in row):
            raise ValueError("cannot save infinite joint limits; use finite bounds")
        suffix = path.suffix.lower()
        if suffix == ".json":
            path.write_text(json.dumps(data, indent=2) + "\n")
        elif suffix == ".toml":
            try:
                import tomli_w
            except ModuleNotFoundError:
                raise ModuleNotFoundError("saving TOML needs tomli-w: pip install 'snakeik[toml]'") from None
            path.write_text(tomli_w.dumps(data))
        else:
            raise ValueError(f"{path.name}: robot file must end in .toml or .json")
        return path

    # ------------------------------------------------------------------ derived
    @property
    def n(self) -> int:
        """Number of joints (= links)."""
        return int(self.a.size)

    @property
    def n_modules(self) -> float:
        """Number of modules (``n / links_per_module``)."""
        return self.n / self.links_per_module

    @property
    def reach(self) -> float:
        """Upper bound on the tip distance from the first joint, mm (sum of |a| and |d|)."""
        return float(np.abs(self.a).sum() + np.abs(self.d).sum())

    @property
    def base_pose(self) -> np.ndarray:
        """World pose of joint 1's frame: ``base @ Tx(insertion)``, shape (4, 4), read-only."""
        return self._pose

    def with_insertion(self, insertion: float) -> Robot:
        """Same robot with the stage at ``insertion`` mm along base X."""
        return replace(self, insertion=insertion)

    def with_base(self, base) -> Robot:
        """Same robot on another base pose (4, 4)."""
        return replace(self, base=base)

    def at_origin(self) -> Robot:
        """Same chain with identity base and zero insertion (its own base frame)."""
        if self._base_is_identity:
            return self
        return replace(self, base=None, insertion=0.0, insertion_limits=None)

    def sub_chain(self, start: int, stop: int, *, name: str | None = None) -> Robot:
        """Links ``start:stop`` as a robot of their own (at the origin)."""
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
        """The DH table as aligned text (mm, rad)."""
        rows = [
            f"{'link':>4}  {'a (mm)':>8}  {'alpha (rad)':>11}  {'d (mm)':>7}  {'offset':>7}  {'limits (rad)':>17}"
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
