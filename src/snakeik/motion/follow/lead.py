"""The lead module of follow-the-lead: its reachable set, its next via-point and its IK.

A 1-module lead of the paper's kind (2 links ``Rz(q1) Tx(a1) Rx(+-pi/2)``,
``Rz(q2) Tx(a2) ...``, ``d = 0``) reaches, from a given base frame, the surface of
revolution about its base z axis of the circle of radius ``a2`` centred at
``rho = a1``; a longer lead reaches a volume, and its next via-point is taken on a
sphere about its base.  The next via-point is where the path first leaves that set, and
the lead's IK is the exact solver in the lead's base frame.  Both run in the compiled core
(``cpp/src/follow.cpp``, :class:`snakeik._core.FollowLead`, built by :func:`follow_core`);
:func:`solve_lead` answers the criteria the core's step does not (``"clearance"``: the
obstacles move with the lead's base).

All lengths in mm, angles in rad.

References
----------
Omisore et al. (2017), standard DH (Eq. 14); docs/follow_the_lead.md, "The via-point rule".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik._core as _core
from snakeik.ik.registry import solve
from snakeik.model.native import core_chain
from snakeik.model.robot import Robot
from snakeik.safety.obstacles import Obstacles, ObstaclesLike, Spheres

if TYPE_CHECKING:
    from snakeik.ik.bound_solver import Solver

__all__ = [
    "GAP_CHORD",
    "GAP_SURFACE",
    "LeadGap",
    "LeadSolution",
    "core_solves_lead",
    "follow_core",
    "lead_gap",
    "solve_lead",
    "spheres_in_frame",
]

#: :attr:`LeadGap.kind` of a 1-module lead: its reachable surface ``hypot(rho - a1, z) - a2``.
GAP_SURFACE = 0
#: :attr:`LeadGap.kind` of a longer lead: the sphere ``|x| - radius`` about its base.
GAP_CHORD = 1

# the core's FollowSolver codes (cpp/include/snakeik/follow.hpp)
_SHORT_CLOSEST, _SHORT_SEARCH, _LONG_CLOSEST, _NO_SOLVER = 0, 1, 2, 3


@dataclass(frozen=True)
class LeadGap:
    """The set whose boundary the via-point rule looks for, in the lead's base frame.

    Attributes
    ----------
    kind : int
        :data:`GAP_SURFACE` (gap ``hypot(rho - a1, z) - a2``, ``rho`` the distance from the base z axis) or
        :data:`GAP_CHORD` (gap ``|x| - radius``); negative inside.
    a1, a2 : float
        The 1-module lead's link lengths, mm (0 for a chord).
    radius_mm : float
        The chord sphere's radius, mm (0 for a surface).
    """

    kind: int
    a1: float = 0.0
    a2: float = 0.0
    radius_mm: float = 0.0


def lead_gap(lead: Robot, lead_modules: int, chord_mm: float) -> LeadGap:
    """The via-point rule's set for ``lead`` (its sub-chain, at its origin).

    Parameters
    ----------
    lead : Robot
        The lead's sub-chain.
    lead_modules : int
        Modules in the lead: 1 takes the reachable surface, more the sphere of radius ``chord_mm``.
    chord_mm : float
        The sphere's radius for a lead of >= 2 modules, mm.

    Returns
    -------
    LeadGap

    Raises
    ------
    ValueError
        If a 1-module lead is not a 2-link module with ``d = 0`` and a first twist of +-pi/2.
    """
    if lead_modules > 1:
        return LeadGap(GAP_CHORD, radius_mm=float(chord_mm))
    if lead.n != 2 or np.any(lead.d != 0.0) or abs(math.cos(lead.alpha[0])) > 1e-12:
        raise ValueError(
            "the 1-module lead needs a 2-link module with d = 0 and a first twist of +-pi/2 "
            "(the paper's module); use lead_modules >= 2 for other modules"
        )
    return LeadGap(GAP_SURFACE, a1=float(lead.a[0]), a2=float(lead.a[1]))


def follow_core(
    robot: Robot,
    path: NDArray[np.float64],
    cum: NDArray[np.float64],
    *,
    lead_modules: int,
    module_length_mm: float,
    gap: LeadGap,
    ik: Solver | None,
) -> _core.FollowLead:
    """The compiled module step (:class:`snakeik._core.FollowLead`) of ``robot`` along ``path``.

    Parameters
    ----------
    robot : Robot
        The whole snake (its stage position is ignored: states give their own).
    path : ndarray, shape (k, 3)
        The tip's path, mm, world frame.
    cum : ndarray, shape (k,)
        Its arc length at every point, mm.
    lead_modules : int
        Modules in the lead.
    module_length_mm : float
        ``L``, mm.
    gap : LeadGap
        The via-point rule's set (:func:`lead_gap`).
    ik : snakeik.ik.Solver or None
        The lead's exact solver, bound once; where it runs in the compiled core the step solves the lead
        there too (the same core function and options), else (None, or a solver the core does not answer)
        the step finds via-points only and :func:`solve_lead` solves the lead.

    Returns
    -------
    snakeik._core.FollowLead
    """
    from snakeik.ik.exact import native

    kind, short, lim, long = _NO_SOLVER, None, None, None
    criterion, samples, tol, steps = _core.Criterion.CLOSEST, 0, 1e-6, 3
    core = ik._core if ik is not None else None
    if ik is not None and core is not None:
        lead = ik.robot.at_origin()
        tol, steps = core.tol_mm, core.steps
        if core.long and core.criterion is None:
            kind, long = _LONG_CLOSEST, native.long_model(lead)
        elif core.long:  # another criterion or samples of a 2n-link lead: the step finds via-points only
            pass
        elif core.criterion is None:
            kind, short, lim = _SHORT_CLOSEST, native.short_model(lead), native.short_limits(lead)
        else:
            kind, short, lim = _SHORT_SEARCH, native.short_model(lead), native.short_limits(lead)
            criterion, samples = native.search_criterion(core.criterion), core.samples
    return _core.FollowLead(
        kind,
        core_chain(robot.with_insertion(0.0)),
        robot.links_per_module,
        lead_modules,
        float(module_length_mm),
        gap.kind,
        gap.a1,
        gap.a2,
        gap.radius_mm,
        np.ascontiguousarray(path, dtype=np.float64),
        np.ascontiguousarray(cum, dtype=np.float64),
        float(tol),
        int(steps),
        criterion,
        int(samples),
        short,
        lim,
        long,
    )


def spheres_in_frame(obstacles: ObstaclesLike | Obstacles, T: ArrayLike) -> Spheres | Obstacles:
    """World-frame obstacles expressed in the frame of world pose ``T``.

    Parameters
    ----------
    obstacles : Spheres, Obstacles (spheres and meshes) or (centers (m, 3), radii (m,))
        Obstacles, mm, world frame.
    T : array_like, shape (4, 4)
        Pose of the frame in the world (e.g. the lead's base frame).

    Returns
    -------
    Spheres or Obstacles
        Centers ``(c - T[:3, 3]) @ T[:3, :3]``, same radii and names; meshes keep their place, with
        ``T`` as the frame of the points handed to them (:func:`snakeik.ik.frames.obstacles_to_base`).
    """
    from snakeik.ik.frames import obstacles_to_base

    return obstacles_to_base(obstacles, np.asarray(T, dtype=float))


@dataclass(frozen=True, eq=False)
class LeadSolution:
    """The lead's IK at one state (:func:`solve_lead`).

    Attributes
    ----------
    q : ndarray, shape (n_lead,)
        Lead joint angles, rad.
    error_mm : float
        Tip error, mm.
    status : int
        :class:`snakeik.Status` code.
    """

    q: NDArray[np.float64]
    error_mm: float
    status: int


def core_solves_lead(core: _core.FollowLead) -> bool:
    """Whether the compiled step ``core`` (:func:`follow_core`) solves the lead's IK too (else only the
    via-points are its, and :func:`solve_lead` solves the lead)."""
    return bool(core.kind != _NO_SOLVER)


def solve_lead(
    lead: Robot,
    T_base: NDArray[np.float64],
    target: NDArray[np.float64],
    reference: ArrayLike,
    *,
    criterion: str,
    obstacles: Spheres | Obstacles | None,
    link_radius: float,
    ik: Solver | None = None,
) -> LeadSolution:
    """Exact lead IK (:func:`snakeik.solve`) in the lead's base frame ``T_base``.

    ``lead`` is at its origin: the target (and, for the ``"clearance"`` criterion, the
    obstacles) are moved into the lead's base frame here rather than by giving the lead
    ``T_base`` as its base, because building a Robot per call costs more than the solve.
    Only ``"clearance"`` reads the obstacles; for the others a caller that solves many
    states passes ``ik``, the exact solver bound once to ``lead`` and ``criterion``.

    Parameters
    ----------
    lead : Robot
        The lead's sub-chain, at its origin.
    T_base : ndarray, shape (4, 4)
        World pose of the lead's base frame.
    target : ndarray, shape (3,)
        Tip target, mm, world frame.
    reference : array_like, shape (n_lead,)
        Lead angles to stay close to, rad.
    criterion : str
        Exact solver's criterion.
    obstacles : Spheres, optional
        Obstacles, mm, world frame.
    link_radius : float
        Capsule radius, mm.
    ik : snakeik.ik.Solver, optional
        ``Solver(lead, "exact", criterion=criterion)``, built once by the caller; used whenever the
        obstacles are not read (the answer is the same as without it).

    Returns
    -------
    LeadSolution
    """
    R, o = T_base[:3, :3], T_base[:3, 3]
    opts: dict[str, object] = {}
    if criterion == "clearance" and obstacles is not None and len(obstacles):
        # the obstacles move with the lead's base each call: a bound solver cannot hold them
        opts.update(obstacles=spheres_in_frame(obstacles, T_base), link_radius=link_radius)
    if ik is not None and not opts:
        res = ik((target - o) @ R, reference=np.asarray(reference, float))
    else:
        res = solve(
            lead,
            (target - o) @ R,
            method="exact",
            criterion=criterion,
            reference=np.asarray(reference, float),
            **opts,
        )
    return LeadSolution(
        q=np.asarray(res.q, float).reshape(-1), error_mm=float(res.error_mm), status=int(res.status)
    )
