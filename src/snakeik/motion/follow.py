"""Follow-the-lead motion of a whole snake on the insertion stage (the paper's future work).

A snake of ``N`` identical modules (``2N`` links) sits on the translational stage,
which moves it along the base X axis.  The *lead* is the distal module (the last
``links_per_module`` links, at the tip); module 1 is the proximal one, on the stage.
Each *module step*

1. advances the stage by one module length ``L`` (64.12 mm for the paper's
   module: 11 + 53.12 mm, straight along X at zero angles);
2. shifts joint angles one module towards the base: module ``k`` takes the angles
   module ``k + 1`` had ("the IK solution of the nth module can be assumed by the
   (n+1)th module in the subsequent iteration", paper, Introduction);
3. solves the lead's IK to the next via-point, expressed in the lead's base frame
   (FK of the followers and the stage).

This reproduces the tip's path with the body *exactly* while the module(s)
leaving the stage are straight -- see ``docs/follow_the_lead.md`` for the
derivation -- and only approximately between module steps, where the motion is
interpolated (``interpolation="track"`` or ``"joint"``).

All lengths are in mm, angles in rad.

References
----------
Omisore et al. (2017), Introduction and "Conclusion and future works"
(trans-rotational follow-the-lead); standard DH, Eq. 14.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from snakeik.ik.registry import _obstacles_to_base, solve
from snakeik.ik.result import Status
from snakeik.model.geometry import capsule_sphere_clearance
from snakeik.model.kinematics import _check_robot, fk_frames, fk_joints
from snakeik.model.robot import Robot
from snakeik.model.tolerances import ANGLE_EPS_RAD, EXACT_TOL_MM, LENGTH_EPS_MM, LINK_RADIUS_MM
from snakeik.model.validate import as_joints, as_points, check_choice, check_int, check_positive
from snakeik.motion.curves import arc_length, catmull_rom, point_at, polyline_distance
from snakeik.safety.obstacles import Spheres

__all__ = [
    "INTERPOLATIONS",
    "LEAD_CHORD_FRACTION",
    "LEAD_METHODS",
    "CollisionEvent",
    "FollowMetrics",
    "FollowPlan",
    "FollowScene",
    "demo_experiment",
    "follow_metrics",
    "interpolate_states",
    "load_follow_scene",
    "module_length",
    "plan_follow",
    "shift_modules",
]

#: Motion between module steps (``docs/follow_the_lead.md``): ``"replay"`` -- the lead
#: re-solves IK at every sub-step and each follower replays the angles the module
#: ahead had one step earlier (fractional module shift); ``"track"`` -- the lead
#: re-solves IK, the followers interpolate linearly between the module-step states;
#: ``"joint"`` -- every joint interpolates linearly between the module-step states.
INTERPOLATIONS = ("replay", "track", "joint")
#: How the lead's IK is solved: ``"exact"`` through :func:`snakeik.solve`.
LEAD_METHODS = ("exact",)
#: For a lead of >= 2 modules, the next via-point is the first path point at
#: this fraction of the lead's straight length from the lead's base.
LEAD_CHORD_FRACTION = 0.95

_BISECT_ITERS = 80


# ----------------------------------------------------------------------------- geometry
def module_length(robot: Robot) -> float:
    """Length (mm) of one module when straight, after checking the chain suits follow-the-lead.

    The chain must consist of identical modules of ``links_per_module`` links whose
    zero-angle transform is a pure translation ``Tx(L)`` along X, so a straight snake
    lies along the stage axis.  For the paper's module ``L = 11 + 53.12 = 64.12`` mm.

    Raises
    ------
    ValueError
        If the modules differ or are not straight along X at zero angles.
    """
    robot = _check_robot(robot)
    lpm = robot.links_per_module
    if robot.n % lpm:
        raise ValueError(f"robot has {robot.n} links, not a whole number of {lpm}-link modules")
    cols = np.stack(
        [robot.a, robot.alpha, robot.d, robot.theta_offset, robot.limits[:, 0], robot.limits[:, 1]]
    ).reshape(6, -1, lpm)
    if not np.all(cols == cols[:, :1]):
        raise ValueError(
            "follow-the-lead needs identical modules (same DH columns and limits in every module)"
        )
    T = fk_frames(robot.sub_chain(0, lpm), np.zeros(lpm))[-1]
    if not (
        np.allclose(T[:3, :3], np.eye(3), atol=1e-9)
        and np.allclose(T[1:3, 3], 0.0, atol=1e-9)
        and T[0, 3] > LENGTH_EPS_MM
    ):
        raise ValueError(
            "follow-the-lead needs modules that are straight along +X at zero joint angles "
            f"(module transform at q = 0 must be Tx(L)); got translation {T[:3, 3].round(6).tolist()}"
        )
    return float(T[0, 3])


def shift_modules(q, shift: int, links_per_module: int = 2) -> np.ndarray:
    """Shift joint angles ``shift`` modules towards the base (follow-the-lead).

    Module ``k`` takes the angles of module ``k + shift``; the last ``shift``
    modules (the lead) keep their old angles, as the starting guess for the
    lead's next IK.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Joint angles, rad; ``n`` a multiple of ``links_per_module``.
    shift : int
        Modules to shift by (>= 0, at most the module count).
    links_per_module : int

    Returns
    -------
    q_shifted : ndarray, shape (..., n)

    Examples
    --------
    >>> shift_modules([1, 2, 3, 4, 5, 6], 1).tolist()
    [3.0, 4.0, 5.0, 6.0, 5.0, 6.0]
    """
    q = np.asarray(q, dtype=float)
    lpm = check_int(links_per_module, "links_per_module", minimum=1)
    if q.ndim == 0 or q.shape[-1] % lpm:
        raise ValueError(f"q must have shape (..., n) with n a multiple of {lpm}, got shape {q.shape}")
    q = as_joints(q, q.shape[-1], "q")
    k = check_int(shift, "shift", minimum=0)
    if k * lpm > q.shape[-1]:
        raise ValueError(f"shift must be <= the module count {q.shape[-1] // lpm}, got {shift}")
    out = np.array(q, copy=True)
    c = k * lpm
    if c:
        out[..., :-c] = q[..., c:]
    return out


def _wrap(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def interpolate_states(q_a, q_b, fraction) -> np.ndarray:
    """Joint-space interpolation ``q_a + f * wrap(q_b - q_a)`` (shortest way round).

    Parameters
    ----------
    q_a, q_b : array_like, shape (n,)
        Joint angles at two module steps, rad.
    fraction : array_like, shape (m,)
        Fractions in [0, 1].

    Returns
    -------
    q : ndarray, shape (m, n)
    """
    q_a, q_b = np.asarray(q_a, float), np.asarray(q_b, float)
    f = np.asarray(fraction, float).reshape(-1, 1)
    return q_a + f * _wrap(q_b - q_a)


def _torus_gap(module: Robot):
    """Signed distance-like function to the reachable surface of one paper-like module.

    For links ``Rz(q1) Tx(a1) Rx(+-pi/2)``, ``Rz(q2) Tx(a2) ...`` with ``d = 0`` the
    tip in the module's base frame is ``Rz(q1) (a1 + a2 cos q2, 0, +-a2 sin q2)``:
    the surface of revolution about z of the circle of radius ``a2`` centred at
    ``rho = a1``.  Its outer sheet is ``hypot(rho - a1, z) = a2``; the gap is
    negative inside.
    """
    a1, a2 = float(module.a[0]), float(module.a[1])
    if module.n != 2 or np.any(module.d != 0.0) or abs(math.cos(module.alpha[0])) > 1e-12:
        raise ValueError(
            "the 1-module lead needs a 2-link module with d = 0 and a first twist of +-pi/2 "
            "(the paper's module); use lead_modules >= 2 for other modules"
        )

    def gap(local):
        rho = np.hypot(local[..., 0], local[..., 1])
        return np.hypot(rho - a1, local[..., 2]) - a2

    return gap


def _first_crossing(path, cum, u_start, gap_world):
    """First point after arc length ``u_start`` where ``gap`` goes from < 0 to >= 0."""
    i0 = int(np.searchsorted(cum, u_start, side="right"))
    pts = np.vstack([point_at(path, u_start)[None], path[i0:]])
    us = np.concatenate([[u_start], cum[i0:]])
    g = gap_world(pts)
    hits = np.flatnonzero((g[:-1] < 0.0) & (g[1:] >= 0.0))
    if hits.size == 0:
        return None
    j = int(hits[0])
    lo, hi = 0.0, 1.0
    a, b = pts[j], pts[j + 1]
    for _ in range(_BISECT_ITERS):  # g is continuous along the segment
        mid = 0.5 * (lo + hi)
        if gap_world((a + mid * (b - a))[None])[0] < 0.0:
            lo = mid
        else:
            hi = mid
    p = a + hi * (b - a)
    return p, float(us[j] + hi * (us[j + 1] - us[j]))


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class FollowPlan:
    """A follow-the-lead motion, sampled at module steps and the sub-steps between.

    Attributes
    ----------
    robot : Robot
        The whole snake (its own insertion is ignored; see ``insertion``).
    path : ndarray, shape (k, 3)
        The tip's path (dense polyline), mm, world frame.
    q : ndarray, shape (T, n)
        Joint angles at every sample, rad.
    insertion : ndarray, shape (T,)
        Stage position along base X at every sample, mm.
    joints : ndarray, shape (T, n + 1, 3)
        ``fk_joints`` of every sample (index 0 the stage point, -1 the tip), mm.
    step : ndarray of int, shape (T,)
        Module step the sample belongs to (0 = start; sub-steps before step ``t``
        carry ``t``).
    fraction : ndarray, shape (T,)
        Position inside the step, in (0, 1]; 1 at a module step (0 for the start).
    is_key : ndarray of bool, shape (T,)
        True at module steps (and the start).
    target : ndarray, shape (T, 3)
        The lead's IK target (a path point), mm; for ``"joint"`` sub-steps the tip itself.
    target_arc : ndarray, shape (T,)
        Arc length of ``target`` along ``path``, mm (NaN for ``"joint"`` sub-steps).
    ik_error_mm : ndarray, shape (T,)
        ``|tip - target|`` of the lead's IK, mm (0 where no IK was solved).
    status : ndarray of int8, shape (T,)
        :class:`snakeik.Status` of the lead's IK (REACHED where none was solved).
    module_length_mm : float
        ``L``, the stage advance per module.
    lead_modules : int
        Modules in the lead (the stage advances ``lead_modules * L`` per step).
    interpolation, method : str
    stop_reason : str
        Why planning stopped (``"path end"``, ``"max_steps"``, ``"insertion limit"``).
    """

    robot: Robot
    path: np.ndarray
    q: np.ndarray
    insertion: np.ndarray
    joints: np.ndarray
    step: np.ndarray
    fraction: np.ndarray
    is_key: np.ndarray
    target: np.ndarray
    target_arc: np.ndarray
    ik_error_mm: np.ndarray
    status: np.ndarray
    module_length_mm: float
    lead_modules: int
    interpolation: str
    method: str
    stop_reason: str

    @property
    def n_samples(self) -> int:
        return int(self.q.shape[0])

    @property
    def n_steps(self) -> int:
        """Module steps taken (excluding the start)."""
        return int(self.is_key.sum()) - 1

    @property
    def n_modules(self) -> int:
        return self.robot.n // self.robot.links_per_module

    @property
    def tip(self) -> np.ndarray:
        """Tip positions, shape (T, 3), mm."""
        return self.joints[:, -1]

    @property
    def robot_length_mm(self) -> float:
        """Straight length of the whole snake, ``N * L`` mm."""
        return self.n_modules * self.module_length_mm

    def module_points(self) -> np.ndarray:
        """Module boundary points ``P_0 .. P_N`` (stage point .. tip), shape (T, N + 1, 3), mm."""
        return self.joints[:, :: self.robot.links_per_module]


@dataclass(frozen=True)
class CollisionEvent:
    """One link-organ contact at one sample: ``clearance_mm < 0`` (capsule test)."""

    sample: int
    step: int
    link: int  # 1-based link index along the whole snake
    module: int  # 1-based module index (1 = proximal, N = lead)
    organ: str
    clearance_mm: float


@dataclass(frozen=True, eq=False)
class FollowMetrics:
    """How well the body follows the tip (see ``docs/follow_the_lead.md``).

    Attributes
    ----------
    tip_error_mm : ndarray, shape (T,)
        Distance from the tip to the path, mm.
    deviation_mm, deviation_mean_mm : ndarray, shape (T,)
        Max / mean distance of the module boundary points ``P_0 .. P_{N-1}`` from
        the path the tip has traced up to that sample (the polyline of earlier tip
        positions, preceded by the straight start along the stage axis), mm.
    joint_deviation_mm : ndarray, shape (T,)
        Max distance of every joint point but the tip from the same trace, mm
        (includes the corner the 11 mm link cuts inside each module).
    pose_repeat_error_mm : ndarray, shape (K,)
        At module step ``t = 1..K``: max distance between each follower module's joint
        points and those the module ``lead_modules`` ahead had at step ``t - 1``, mm.
    exact_transition : ndarray of bool, shape (K,)
        Whether the modules leaving the stage at step ``t`` were straight (the
        condition for exact reproduction).
    clearance_mm : ndarray, shape (T, n, m)
        Capsule-sphere clearance of every link and organ, mm.
    collisions : tuple of CollisionEvent
    wall_clearance_mm : ndarray, shape (T,) or None
        ``lumen_radius - link_radius - max distance of the body from the centre-line``, mm.
    robot_length_mm : float
    """

    tip_error_mm: np.ndarray
    deviation_mm: np.ndarray
    deviation_mean_mm: np.ndarray
    joint_deviation_mm: np.ndarray
    pose_repeat_error_mm: np.ndarray
    exact_transition: np.ndarray
    clearance_mm: np.ndarray
    collisions: tuple
    wall_clearance_mm: np.ndarray | None
    robot_length_mm: float
    is_key: np.ndarray = field(repr=False, default=None)
    organ_names: tuple = ()

    @property
    def min_clearance_mm(self) -> np.ndarray:
        """Smallest organ clearance per sample, shape (T,), mm (inf without organs)."""
        if self.clearance_mm.shape[-1] == 0:
            return np.full(self.clearance_mm.shape[0], np.inf)
        return self.clearance_mm.min(axis=(-2, -1))

    def summary(self) -> dict:
        """Scalar metrics (plain Python), mm and % of the robot length."""
        L = self.robot_length_mm
        key, sub = self.is_key, ~self.is_key

        def mx(a, m):
            return float(a[m].max()) if m.any() else 0.0

        def mean(a, m):
            return float(a[m].mean()) if m.any() else 0.0

        out = {
            "samples": int(self.tip_error_mm.size),
            "module_steps": int(key.sum()) - 1,
            "robot_length_mm": L,
            "tip_error_max_mm": float(self.tip_error_mm.max()),
            "deviation_max_mm": float(self.deviation_mm.max()),
            "deviation_mean_mm": float(self.deviation_mean_mm.mean()),
            "deviation_max_pct": 100.0 * float(self.deviation_mm.max()) / L,
            "deviation_mean_pct": 100.0 * float(self.deviation_mean_mm.mean()) / L,
            "deviation_max_at_steps_mm": mx(self.deviation_mm, key),
            "deviation_max_between_steps_mm": mx(self.deviation_mm, sub),
            "deviation_mean_between_steps_mm": mean(self.deviation_mean_mm, sub),
            "joint_deviation_max_mm": float(self.joint_deviation_mm.max()),
            "pose_repeat_error_max_mm": float(self.pose_repeat_error_mm.max())
            if self.pose_repeat_error_mm.size
            else 0.0,
            "exact_steps": int(np.cumprod(self.exact_transition).sum()) if self.exact_transition.size else 0,
            "min_clearance_mm": float(self.min_clearance_mm.min()),
            "collisions": len(self.collisions),
            "colliding_samples": len({c.sample for c in self.collisions}),
            "colliding_links": sorted({c.link for c in self.collisions}),
            "colliding_organs": sorted({c.organ for c in self.collisions}),
        }
        if self.wall_clearance_mm is not None:
            out["wall_clearance_min_mm"] = float(self.wall_clearance_mm.min())
        return out


# ----------------------------------------------------------------------------- planner
def _solve_lead(lead: Robot, T_base, target, reference, *, criterion, obstacles, link_radius):
    """Exact lead IK (:func:`snakeik.solve`) in the lead's base frame ``T_base``; ``(q, error_mm, status)``.

    ``lead`` is at its origin: the target (and, for the ``"clearance"`` criterion, the
    organs) are moved into the lead's base frame here rather than by giving the lead
    ``T_base`` as its base, because building a Robot per call costs more than the solve.
    Only ``"clearance"`` reads the organs, so the others take the solver's
    single-target fast path.
    """
    R, o = T_base[:3, :3], T_base[:3, 3]
    opts = {}
    if criterion == "clearance" and obstacles is not None and len(obstacles):
        opts.update(obstacles=_obstacles_to_base(obstacles, T_base), link_radius=link_radius)
    res = solve(
        lead,
        (target - o) @ R,
        method="exact",
        criterion=criterion,
        reference=np.asarray(reference, float),
        **opts,
    )
    return np.asarray(res.q, float).reshape(-1), float(res.error_mm), int(res.status)


def plan_follow(
    robot: Robot,
    path,
    *,
    lead_modules: int = 1,
    step_mm: float | None = None,
    interpolation: str = "replay",
    method: str = "exact",
    criterion: str = "closest",
    obstacles=None,
    link_radius: float = LINK_RADIUS_MM,
    max_steps: int | None = None,
) -> FollowPlan:
    """Plan follow-the-lead motion of the whole snake along a tip path.

    The snake starts straight along the stage axis with its tip at ``path[0]``
    (so it is retracted behind the path's start by its own length).  Each module
    step advances the stage by ``lead_modules * L``, shifts the angles by
    ``lead_modules`` modules (:func:`shift_modules`) and solves the lead's IK to
    the next via-point:

    - 1-module lead (default, the paper's lead module, 2 DOF): the via-point is the
      first point where the path leaves the lead's reachable surface (the outer sheet
      ``hypot(rho - 11, z) = 53.12`` in the lead's base frame), so every via-point is
      reached exactly and the lead has no redundancy to spend;
    - lead of >= 2 modules (redundant): the first path point at
      ``LEAD_CHORD_FRACTION * lead length`` from the lead's base; the exact solver's
      ``criterion`` (``"closest"`` to the previous lead angles = continuity,
      ``"clearance"``, ``"limits"``) picks the configuration.

    Parameters
    ----------
    robot : Robot
        ``N`` identical modules straight along +X at zero angles (see :func:`module_length`).
    path : array_like, shape (k, 3)
        Tip path as a dense polyline (e.g. :func:`snakeik.motion.curves.catmull_rom`), mm,
        world frame; ``path[0]`` must lie on the stage axis (base X).
    lead_modules : int
        Modules in the lead (1 .. N).
    step_mm : float, optional
        Stage advance per sample, mm; default one step (``lead_modules * L``).  A
        smaller value is rounded down to ``lead_modules * L / m`` for a whole ``m``.
    interpolation : {"replay", "track", "joint"}
        Between module steps.  ``"replay"``: the lead re-solves IK to stay on the
        path at every sub-step and every follower takes the angles the module ahead
        had at the same sub-step of the previous module step (exact, like the module
        steps).  ``"track"``: the lead re-solves IK, the followers interpolate in
        joint space between the two module-step states.  ``"joint"``: every joint
        interpolates between the two module-step states (the tip leaves the path).
    method : {"exact"}
        Lead IK: :func:`snakeik.solve` with ``method="exact"``.
    criterion : str
        Exact solver's choice among solutions (``"closest"`` uses the previous lead
        angles as ``reference``).
    obstacles : Spheres or (centers, radii), optional
        Passed to the exact solver (and to :func:`follow_metrics` by the CLI).
    link_radius : float
        Capsule radius of the links, mm.
    max_steps : int, optional
        Stop after this many module steps.

    Returns
    -------
    FollowPlan

    Raises
    ------
    ValueError
        If the robot is not a chain of identical straight modules, the path is not
        on the stage axis at its start, or an option is invalid.
    """
    robot = _check_robot(robot)
    L = module_length(robot)
    lpm, n = robot.links_per_module, robot.n
    N = n // lpm
    k = check_int(lead_modules, "lead_modules", minimum=1)
    if k > N:
        raise ValueError(f"lead_modules must be <= the module count {N}, got {lead_modules}")
    check_choice(interpolation, INTERPOLATIONS, "interpolation")
    check_choice(method, LEAD_METHODS, "method")
    link_radius = check_positive(link_radius, "link_radius", allow_zero=True)
    if obstacles is not None:
        obstacles = Spheres.coerce(obstacles)
    pts = as_points(path, "path")
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise ValueError(f"path must have shape (k, 3) with k >= 2 (a polyline in mm), got shape {pts.shape}")
    cum = arc_length(pts)
    if cum[-1] <= LENGTH_EPS_MM:
        raise ValueError("path has zero length")
    advance = k * L
    if step_mm is None:
        m = 1
    else:
        step_mm = check_positive(step_mm, "step_mm")
        if step_mm > advance * (1 + 1e-12):
            raise ValueError(
                f"step_mm must be <= the lead length {advance:.4f} mm "
                f"({k} module(s) x {L:.4f} mm), got {step_mm}"
            )
        m = int(math.ceil(advance / step_mm - 1e-9))
    if max_steps is not None:
        max_steps = check_int(max_steps, "max_steps", minimum=1)

    # the snake starts straight along the stage axis, tip at path[0]
    B = robot.base
    rel = pts[0] - B[:3, 3]
    x0 = float(rel @ B[:3, 0])
    off = float(np.linalg.norm(rel - x0 * B[:3, 0]))
    if off > EXACT_TOL_MM:
        raise ValueError(
            f"path[0] must lie on the stage axis (base X) so the straight snake's tip can start there; "
            f"it is {off:.6g} mm off the axis"
        )
    s0 = x0 - N * L
    lead = robot.sub_chain(n - k * lpm, n)
    lb = n - k * lpm  # frame index of the lead's base
    if k == 1:
        surf = _torus_gap(lead)
    else:
        radius = LEAD_CHORD_FRACTION * advance

        def surf(local):
            return np.linalg.norm(local, axis=-1) - radius

    ilim = robot.insertion_limits

    def gap_in(T):
        R, o = T[:3, :3], T[:3, 3]
        return lambda p: surf((p - o) @ R)

    def lead_ik(T, target, ref):
        return _solve_lead(
            lead, T, target, ref, criterion=criterion, obstacles=obstacles, link_radius=link_radius
        )

    rows = []  # (s, q, step, fraction, key, target, arc, err, status)
    q = np.zeros(n)
    s, u = s0, 0.0
    rows.append((s, q, 0, 0.0, True, pts[0].copy(), 0.0, 0.0, int(Status.REACHED)))
    # sub-step states of the previous step; before the start the snake was straight
    history = [np.zeros(n)] * m
    stop = "path end"
    t = 0
    while True:
        if max_steps is not None and t >= max_steps:
            stop = "max_steps"
            break
        s_new = s + advance
        if not (ilim[0] <= s_new <= ilim[1]):
            stop = "insertion limit"
            break
        q_new = shift_modules(q, k, lpm)
        T_lb = fk_frames(robot.with_insertion(s_new), q_new)[lb]
        hit = _first_crossing(pts, cum, u, gap_in(T_lb))
        if hit is None:
            break
        target, u_new = hit
        q_lead, err, status = lead_ik(T_lb, target, q[n - k * lpm :])
        q_new[n - k * lpm :] = q_lead
        t += 1
        # sub-steps between (s, q) and (s_new, q_new)
        step_q = []
        if m > 1:
            fr = np.arange(1, m) / m
            Q = interpolate_states(q, q_new, fr)
            u_sub, ref = u, q[n - k * lpm :]
            for i, (f, qi) in enumerate(zip(fr, Q)):
                si = s + f * advance
                if interpolation == "replay":
                    # fractional shift: every follower takes the angles the module
                    # ahead had one step (lead_modules * L of insertion) earlier
                    qi = shift_modules(history[i], k, lpm)
                    qi[n - k * lpm :] = Q[i, n - k * lpm :]
                if interpolation == "joint":
                    tip = fk_frames(robot.with_insertion(si), qi)[-1, :3, 3]
                    rows.append((si, qi, t, f, False, tip, np.nan, 0.0, int(Status.REACHED)))
                    step_q.append(qi)
                    continue
                T_i = fk_frames(robot.with_insertion(si), qi)[lb]
                hit_i = _first_crossing(pts, cum, u_sub, gap_in(T_i))
                if hit_i is None:  # path ends inside the lead's reach: keep the interpolated lead
                    tip = fk_frames(robot.with_insertion(si), qi)[-1, :3, 3]
                    rows.append((si, qi, t, f, False, tip, np.nan, 0.0, int(Status.REACHED)))
                    step_q.append(qi)
                    continue
                tgt_i, u_sub = hit_i
                ql, e_i, st_i = lead_ik(T_i, tgt_i, ref)
                qi = qi.copy()
                qi[n - k * lpm :] = ql
                ref = ql
                rows.append((si, qi, t, f, False, tgt_i, u_sub, e_i, st_i))
                step_q.append(qi)
        step_q.append(q_new)
        history = step_q
        rows.append((s_new, q_new, t, 1.0, True, target, u_new, err, status))
        q, s, u = q_new, s_new, u_new

    S = np.array([r[0] for r in rows])
    Q = np.array([r[1] for r in rows])
    joints = np.array([fk_joints(robot.with_insertion(si), qi) for si, qi in zip(S, Q)])
    return FollowPlan(
        robot=robot,
        path=pts,
        q=Q,
        insertion=S,
        joints=joints,
        step=np.array([r[2] for r in rows], dtype=int),
        fraction=np.array([r[3] for r in rows]),
        is_key=np.array([r[4] for r in rows], dtype=bool),
        target=np.array([r[5] for r in rows]),
        target_arc=np.array([r[6] for r in rows]),
        ik_error_mm=np.array([r[7] for r in rows]),
        status=np.array([r[8] for r in rows], dtype=np.int8),
        module_length_mm=L,
        lead_modules=k,
        interpolation=interpolation,
        method=method,
        stop_reason=stop,
    )


# ----------------------------------------------------------------------------- metrics
def _link_samples(joints, per_link: int = 4) -> np.ndarray:
    """Points along every link, shape (..., n * per_link + 1, 3)."""
    a, b = joints[..., :-1, :], joints[..., 1:, :]
    f = np.arange(per_link) / per_link
    pts = a[..., None, :] + f[:, None] * (b - a)[..., None, :]
    pts = pts.reshape(joints.shape[:-2] + (-1, 3))
    return np.concatenate([pts, joints[..., -1:, :]], axis=-2)


def follow_metrics(
    plan: FollowPlan,
    *,
    obstacles=None,
    link_radius: float = LINK_RADIUS_MM,
    lumen_radius: float | None = None,
) -> FollowMetrics:
    """Tip error, body deviation from the traced path, pose repeat error and collisions.

    Parameters
    ----------
    plan : FollowPlan
    obstacles : Spheres or (centers, radii), optional
        Organs, mm; every link of every module is checked at every sample.
    link_radius : float
        Capsule radius, mm.
    lumen_radius : float, optional
        Lumen radius around ``plan.path`` (its centre-line), mm; enables ``wall_clearance_mm``.

    Returns
    -------
    FollowMetrics
    """
    if not isinstance(plan, FollowPlan):
        raise TypeError(f"plan must be a FollowPlan (from plan_follow), got {type(plan).__name__}")
    link_radius = check_positive(link_radius, "link_radius", allow_zero=True)
    J = plan.joints
    T = J.shape[0]
    lpm = plan.robot.links_per_module
    N, k = plan.n_modules, plan.lead_modules
    start = J[0, 0]
    tip = J[:, -1]
    tip_err = polyline_distance(tip, plan.path)
    dev = np.zeros(T)
    dev_mean = np.zeros(T)
    jdev = np.zeros(T)
    for i in range(T):
        trace = np.vstack([start[None], tip[: i + 1]])
        d_mod = polyline_distance(J[i, 0:-1:lpm], trace)  # P_0 .. P_{N-1}
        d_all = polyline_distance(J[i, :-1], trace)
        dev[i], dev_mean[i], jdev[i] = d_mod.max(), d_mod.mean(), d_all.max()
    keys = np.flatnonzero(plan.is_key)
    rep, exact = [], []
    for a, b in zip(keys[:-1], keys[1:]):
        worst = 0.0
        for j in range(N - k):
            now = J[b, j * lpm : (j + 1) * lpm + 1]
            before = J[a, (j + k) * lpm : (j + k + 1) * lpm + 1]
            worst = max(worst, float(np.linalg.norm(now - before, axis=-1).max()))
        rep.append(worst)
        exact.append(bool(np.all(np.abs(_wrap(plan.q[a, : k * lpm])) <= ANGLE_EPS_RAD)))
    names: tuple = ()
    if obstacles is not None:
        obstacles = Spheres.coerce(obstacles)
        clr = capsule_sphere_clearance(J, obstacles.centers, obstacles.radii, link_radius)
        names = obstacles.names
    else:
        clr = np.zeros((T, plan.robot.n, 0))
    events = tuple(
        CollisionEvent(
            sample=int(i),
            step=int(plan.step[i]),
            link=int(l) + 1,
            module=int(l) // lpm + 1,
            organ=names[o],
            clearance_mm=float(clr[i, l, o]),
        )
        for i, l, o in zip(*np.nonzero(clr < 0.0))
    )
    wall = None
    if lumen_radius is not None:
        lumen_radius = check_positive(lumen_radius, "lumen_radius")
        centre = np.vstack([start[None], plan.path])  # the straight start along the stage axis
        body = _link_samples(J)
        wall = lumen_radius - link_radius - polyline_distance(body, centre).max(axis=-1)
    return FollowMetrics(
        tip_error_mm=tip_err,
        deviation_mm=dev,
        deviation_mean_mm=dev_mean,
        joint_deviation_mm=jdev,
        pose_repeat_error_mm=np.array(rep),
        exact_transition=np.array(exact, dtype=bool),
        clearance_mm=clr,
        collisions=events,
        wall_clearance_mm=wall,
        robot_length_mm=plan.robot_length_mm,
        is_key=plan.is_key.copy(),
        organ_names=names,
    )


# ----------------------------------------------------------------------------- scenes
@dataclass(frozen=True, eq=False)
class FollowScene:
    """A scene (:class:`snakeik.safety.scene.Scene`) plus its lumen.

    Attributes
    ----------
    scene : Scene
        Organs, robot name, link radius; ``scene.path`` holds the lumen's
        centre-line control points (``type = "points"``).
    centreline : ndarray, shape (k, 3)
        The dense centre-line (the tip path), mm.
    lumen_radius : float or None
        Lumen radius, mm.
    """

    scene: object
    centreline: np.ndarray
    lumen_radius: float | None

    @property
    def organs(self) -> Spheres:
        return self.scene.organs

    @property
    def link_radius(self) -> float:
        return float(self.scene.link_radius)


_SCENES_DIR = Path(__file__).resolve().parent.parent / "data" / "scenes"
_LUMEN_KEYS = {"radius", "spline", "samples_per_segment", "start_tangent"}


def _lumen_from(data, where: str, control: np.ndarray):
    if data is None:
        return control, None
    if not isinstance(data, dict):
        raise ValueError(f"{where}: lumen must be a table, got {type(data).__name__}")
    unknown = sorted(set(data) - _LUMEN_KEYS)
    if unknown:
        raise ValueError(f"{where}: lumen: unknown key(s) {unknown}; allowed: {sorted(_LUMEN_KEYS)}")
    radius = data.get("radius")
    if radius is not None:
        radius = check_positive(radius, f"{where}: lumen.radius")
    spline = data.get("spline", "catmull-rom")
    check_choice(spline, ("catmull-rom", "polyline"), f"{where}: lumen.spline")
    if spline == "polyline":
        return control, radius
    sps = data.get("samples_per_segment", 24)
    if isinstance(sps, bool) or not isinstance(sps, int):
        raise TypeError(f"{where}: lumen.samples_per_segment must be an integer, got {sps!r}")
    return catmull_rom(control, sps, start_tangent=data.get("start_tangent")), radius


def load_follow_scene(path) -> FollowScene:
    """Read a follow-the-lead scene (TOML/JSON, or a built-in name such as ``"lumen_demo"``).

    The file is a :mod:`snakeik.safety.scene` file (``[[organs]]``, ``[path]`` with
    ``type = "points"``, ``robot``, ``link_radius_mm``) plus an optional
    ``[lumen]`` table read here::

        [lumen]
        radius = 10.0                 # mm
        spline = "catmull-rom"        # or "polyline": the path points as they are
        samples_per_segment = 24
        start_tangent = [1.0, 0.0, 0.0]

    Raises
    ------
    FileNotFoundError, ValueError
    """
    from snakeik.model.files import read_mapping
    from snakeik.safety.scene import Scene

    p = Path(path)
    if not p.is_file():
        builtin = _SCENES_DIR / f"{path}.toml"
        if builtin.is_file():
            p = builtin
        else:
            raise FileNotFoundError(f"scene file not found: {str(path)!r}")
    data = read_mapping(p, "scene")
    data = dict(data)
    lumen = data.pop("lumen", None)
    scene = Scene.from_dict(data, source=p.name, base_dir=str(p.resolve().parent))
    control = scene.path.dense()
    if control.shape[0] < 2:
        raise ValueError(
            f"{p.name}: path needs at least 2 points for follow-the-lead, got {control.shape[0]}"
        )
    centre, radius = _lumen_from(lumen, p.name, control)
    return FollowScene(scene=scene, centreline=centre, lumen_radius=radius)


# ----------------------------------------------------------------------------- demo
def demo_experiment(quick: bool = True, *, method: str = "exact") -> dict:
    """The follow-the-lead experiment on the shipped ``lumen_demo`` scene.

    A 6-module snake (12 joints) enters a curved lumen along X with organs nearby,
    first at module-length steps, then at finer steps with each interpolation
    (``"replay"``, ``"track"``, ``"joint"``).

    Parameters
    ----------
    quick : bool
        Finer-step run at L/4 (quick) or L/16.
    method : {"exact"}
        Lead IK method (:data:`LEAD_METHODS`).

    Returns
    -------
    dict
        ``"scene"`` (FollowScene), ``"runs"``: a list of dicts with ``name``,
        ``step_mm``, ``interpolation``, ``plan`` (FollowPlan), ``metrics``
        (FollowMetrics), ``summary`` (dict of scalars); ``"method"``.
    """
    fs = load_follow_scene("lumen_demo")
    robot = fs.scene.make_robot()
    L = module_length(robot)
    runs = []
    div = 4 if quick else 16
    for name, d, interp in (
        ("module steps", 1, "replay"),
        ("finer steps, replay", div, "replay"),
        ("finer steps, track", div, "track"),
        ("finer steps, joint", div, "joint"),
    ):
        step = L / d
        plan = plan_follow(
            robot,
            fs.centreline,
            step_mm=step,
            interpolation=interp,
            method=method,
            obstacles=fs.organs,
            link_radius=fs.link_radius,
        )
        met = follow_metrics(
            plan, obstacles=fs.organs, link_radius=fs.link_radius, lumen_radius=fs.lumen_radius
        )
        runs.append(
            {
                "name": name,
                "step_mm": step,
                "interpolation": interp,
                "plan": plan,
                "metrics": met,
                "summary": met.summary(),
            }
        )
    return {"scene": fs, "runs": runs, "method": method, "robot": robot.name}
