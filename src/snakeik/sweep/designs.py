"""Designs of a lead module: parameters, the robot they make, a stable key, enumeration.

A :class:`Design` is one point of the design space: the connecting and proper link
lengths of a module (the paper: 11 and 53.12 mm), how many links the lead module has (the
paper: 4, two modules), a symmetric joint limit, the capsule radius of every link and the
insertion stage's travel -- plus the scene it is evaluated in.  Its :attr:`Design.key` is a
hash of exactly these values, the same in every process and on every machine, so a result
file can say which designs it already holds.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from snakeik.model.presets import CONNECTING_MM, PROPER_MM
from snakeik.model.robot import Robot
from snakeik.model.tolerances import LINK_RADIUS_MM

__all__ = [
    "PAPER_DESIGN",
    "PARAMETERS",
    "Design",
    "enumerate_designs",
    "exact_unsupported_reason",
]

#: Design parameters, in column order, with their defaults (the paper's prototype) and units.
PARAMETERS: Mapping[str, tuple[float | int, str]] = {
    "connecting_mm": (CONNECTING_MM, "mm"),
    "proper_mm": (PROPER_MM, "mm"),
    "lead_links": (4, "links"),
    "joint_limit_rad": (math.pi, "rad"),
    "insertion_travel_mm": (0.0, "mm"),
    "link_radius_mm": (LINK_RADIUS_MM, "mm"),
}

_HALF_PI = math.pi / 2


@dataclass(frozen=True)
class Design:
    """One lead-module design, evaluated in one scene.

    Attributes
    ----------
    connecting_mm : float
        Length of each module's short (connecting) link, mm; first in the module.
    proper_mm : float
        Length of each module's long (proper) link, mm.
    lead_links : int
        Links of the lead module: ``connecting, proper, connecting, ...`` with twists
        ``-pi/2, +pi/2, ...`` (the paper's order; 4 = two modules).
    joint_limit_rad : float
        Every joint moves in ``[-joint_limit_rad, joint_limit_rad]``, rad.
    link_radius_mm : float
        Capsule radius of every link in the clearance checks, mm.
    insertion_travel_mm : float
        The insertion stage moves the module along the base X axis over ``[0, travel]``, mm.
    scene : str
        Name of the scene whose obstacles the clearance metric uses (``""``: none).
    """

    connecting_mm: float = CONNECTING_MM
    proper_mm: float = PROPER_MM
    lead_links: int = 4
    joint_limit_rad: float = math.pi
    link_radius_mm: float = LINK_RADIUS_MM
    insertion_travel_mm: float = 0.0
    scene: str = ""

    @property
    def key(self) -> str:
        """Stable 16-hex-digit key: SHA-256 of the parameters and the scene (``repr`` of each float).

        Two designs with equal parameters have the same key in every process and Python
        version (no ``hash()`` randomisation); 0.1 and 0.1000000001 differ.
        """
        d = asdict(self)
        text = json.dumps(
            {k: (repr(float(v)) if isinstance(v, float) else v) for k, v in d.items()}, sort_keys=True
        )
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def parameters(self) -> tuple[float, float, int, float, float]:
        """The kinematic parameters: what reach, dexterity and torque depend on (not radius or scene)."""
        return (
            self.connecting_mm,
            self.proper_mm,
            self.lead_links,
            self.joint_limit_rad,
            self.insertion_travel_mm,
        )

    def robot(self, insertion_mm: float = 0.0) -> Robot:
        """The lead module as a :class:`~snakeik.model.robot.Robot` at stage position ``insertion_mm``.

        Parameters
        ----------
        insertion_mm : float
            Stage position, mm, inside ``[0, insertion_travel_mm]``.

        Returns
        -------
        Robot
            ``lead_links`` links alternating ``connecting_mm`` (twist -pi/2) and ``proper_mm``
            (twist +pi/2), joint limits ``+-joint_limit_rad``, ``links_per_module = 2``.
        """
        n = self.lead_links
        a = [self.connecting_mm if i % 2 == 0 else self.proper_mm for i in range(n)]
        alpha = [-_HALF_PI if i % 2 == 0 else _HALF_PI for i in range(n)]
        lim = self.joint_limit_rad
        return Robot(
            a=a,
            alpha=alpha,
            limits=np.tile([-lim, lim], (n, 1)),
            insertion=insertion_mm,
            insertion_limits=(0.0, self.insertion_travel_mm),
            links_per_module=2,
            name=f"lead-{n}link-{self.connecting_mm:g}-{self.proper_mm:g}",
        )

    def mass_model(self, overrides: Mapping[str, float] | None = None) -> object:
        """The torque model's :class:`~snakeik.model.mass.MassModel` with this design's tube radius.

        The link tubes have outer radius ``link_radius_mm`` (the capsule radius of the
        clearance checks) and the model's default wall (0.5 mm, at most the radius); other
        fields from ``overrides`` (a spec's ``[metrics.mass]``) or the model's defaults.

        Parameters
        ----------
        overrides : mapping of str to float, optional
            ``MassModel`` fields other than ``tube_outer_radius_mm``.

        Returns
        -------
        snakeik.model.mass.MassModel

        Raises
        ------
        ValueError
            For ``link_radius_mm = 0`` (no tube) or a bad override.
        """
        from snakeik.model.mass import MassModel

        fields = dict(overrides or {})
        wall = float(fields.pop("tube_wall_mm", MassModel().tube_wall_mm))
        return MassModel.from_dict(
            {
                **fields,
                "tube_outer_radius_mm": self.link_radius_mm,
                "tube_wall_mm": min(wall, self.link_radius_mm),
            }
        )

    def stage_positions(self, steps: int) -> tuple[float, ...]:
        """``steps`` stage positions evenly over ``[0, insertion_travel_mm]`` (one, 0 mm, without travel)."""
        if self.insertion_travel_mm == 0.0 or steps == 1:
            return (0.0,)
        return tuple(float(v) for v in np.linspace(0.0, self.insertion_travel_mm, steps))

    @property
    def is_paper(self) -> bool:
        """Whether this is the paper's lead module: 11 / 53.12 mm links, four links (any limits, radius)."""
        return (
            math.isclose(self.connecting_mm, CONNECTING_MM, abs_tol=1e-9)
            and math.isclose(self.proper_mm, PROPER_MM, abs_tol=1e-9)
            and self.lead_links == 4
        )

    def label(self) -> str:
        """Short text: ``4x 11/53.12 mm, +-3.14 rad, r 3 mm, travel 0 mm``."""
        text = (
            f"{self.lead_links}x {self.connecting_mm:g}/{self.proper_mm:g} mm, "
            f"+-{self.joint_limit_rad:.3g} rad, r {self.link_radius_mm:g} mm, "
            f"travel {self.insertion_travel_mm:g} mm"
        )
        return f"{text} [{self.scene}]" if self.scene else text


#: The paper's design (Omisore et al. 2017, Table 1 as simulated: 11 / 53.12 mm, two modules).
PAPER_DESIGN = Design()


def exact_unsupported_reason(design: Design) -> str | None:
    """Why the exact solver cannot solve this design's robot, asked of the registry at run time.

    Uses the ``supports`` function that :func:`snakeik.ik.method_info` declares for
    ``"exact"``, so a solver for longer lead modules registered later is picked up without a
    change here.

    Parameters
    ----------
    design : Design

    Returns
    -------
    str or None
        The solver's reason (one line), or None when the design is supported.
    """
    from snakeik.ik.registry import method_info
    from snakeik.ik.spec import load_path

    spec = method_info("exact")
    if spec.supports is None:
        return None
    reason = load_path(spec.supports)(design.robot())
    return None if reason is None else " ".join(str(reason).split())


def enumerate_designs(
    values: Mapping[str, Sequence[float | int]],
    scenes: Sequence[str] = ("",),
    *,
    sample: int | None = None,
    seed: int = 0,
) -> list[Design]:
    """Every combination of the parameter values, times every scene (or a seeded sample).

    Parameters
    ----------
    values : mapping of str to sequence
        Values of each :data:`PARAMETERS` name; a missing name takes its default.
    scenes : sequence of str
        Scene names; each design is evaluated in each (``("",)``: no scene).
    sample : int, optional
        Keep a seeded random subset of this many parameter combinations (each with all scenes).
    seed : int
        Seed of the sample.

    Returns
    -------
    list of Design
        Parameters in the order of :data:`PARAMETERS` (last fastest), scenes innermost (so designs
        that share their kinematics sit next to each other and usually in one task);
        combinations with the same key appear once.
    """
    unknown = sorted(set(values) - set(PARAMETERS))
    if unknown:
        raise ValueError(f"unknown design parameters {unknown}; known: {list(PARAMETERS)}")
    axes = [tuple(values.get(name, (default,))) for name, (default, _) in PARAMETERS.items()]
    combos = list(itertools.product(*axes))
    if sample is not None and sample < len(combos):
        idx = np.sort(np.random.default_rng(seed).choice(len(combos), size=sample, replace=False))
        combos = [combos[int(i)] for i in idx]
    out: list[Design] = []
    seen: set[str] = set()
    for combo in _designs(combos, scenes):
        if combo.key not in seen:
            seen.add(combo.key)
            out.append(combo)
    return out


def _designs(combos: Sequence[tuple[float | int, ...]], scenes: Sequence[str]) -> Iterator[Design]:
    for c in combos:
        for scene in scenes:
            yield Design(
                connecting_mm=float(c[0]),
                proper_mm=float(c[1]),
                lead_links=int(c[2]),
                joint_limit_rad=float(c[3]),
                insertion_travel_mm=float(c[4]),
                link_radius_mm=float(c[5]),
                scene=scene,
            )
