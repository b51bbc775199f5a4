"""How well a follow-the-lead plan follows: :func:`follow_metrics` and :class:`FollowMetrics`.

Tip error, body deviation from the path the tip has traced, the pose repeat error of each
module step (whether it reproduced the module ahead exactly), obstacle clearances and
collision events, and the clearance to a lumen's wall (``docs/follow_the_lead.md``).
Lengths in mm.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.model.angles import wrap_angle
from snakeik.model.geometry import capsule_sphere_clearance, norm_last
from snakeik.model.tolerances import ANGLE_EPS_RAD, LINK_RADIUS_MM
from snakeik.model.validate import check_positive
from snakeik.motion.curves import polyline_distance
from snakeik.motion.follow.plan import FollowPlan
from snakeik.safety.obstacles import Obstacles, ObstaclesLike

__all__ = ["CollisionEvent", "FollowMetrics", "follow_metrics"]


@dataclass(frozen=True)
class CollisionEvent:
    """One link-obstacle contact at one state: ``clearance_mm < 0`` (capsule test)."""

    state: int
    step: int
    link: int  # 1-based link index along the whole snake
    module: int  # 1-based module index (1 = proximal, N = lead)
    obstacle: str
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
        the path the tip has traced up to that state (the polyline of earlier tip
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
        Capsule-sphere clearance of every link and obstacle, mm.
    collisions : tuple of CollisionEvent
    wall_clearance_mm : ndarray, shape (T,) or None
        ``lumen_radius - link_radius - max distance of the body from the center-line``, mm.
    robot_length_mm : float
    is_key : ndarray of bool, shape (T,)
        The plan's module-step states.
    obstacle_names : tuple of str
    """

    tip_error_mm: NDArray[np.float64]
    deviation_mm: NDArray[np.float64]
    deviation_mean_mm: NDArray[np.float64]
    joint_deviation_mm: NDArray[np.float64]
    pose_repeat_error_mm: NDArray[np.float64]
    exact_transition: NDArray[np.bool_]
    clearance_mm: NDArray[np.float64]
    collisions: tuple[CollisionEvent, ...]
    wall_clearance_mm: NDArray[np.float64] | None
    robot_length_mm: float
    is_key: NDArray[np.bool_]
    obstacle_names: tuple[str, ...] = ()

    @property
    def min_clearance_mm(self) -> NDArray[np.float64]:
        """Smallest obstacle clearance per state, shape (T,), mm (inf without obstacles)."""
        if self.clearance_mm.shape[-1] == 0:
            return np.full(self.clearance_mm.shape[0], np.inf)
        return np.asarray(self.clearance_mm.min(axis=(-2, -1)), dtype=np.float64)

    def as_dict(self) -> dict[str, Any]:
        """Scalar metrics (plain Python), mm and % of the robot length.

        Returns
        -------
        dict
            ``n_states``, ``module_steps``, tip error, body deviation (max and mean,
            mm and %, at and between module steps), joint deviation, pose repeat
            error, ``exact_steps`` (leading exact module steps), clearances and
            collision counts; ``wall_clearance_min_mm`` with a lumen.
        """
        L = self.robot_length_mm
        key, sub = self.is_key, ~self.is_key

        def mx(a: NDArray[np.float64], m: NDArray[np.bool_]) -> float:
            return float(a[m].max()) if m.any() else 0.0

        def mean(a: NDArray[np.float64], m: NDArray[np.bool_]) -> float:
            return float(a[m].mean()) if m.any() else 0.0

        out: dict[str, Any] = {
            "n_states": int(self.tip_error_mm.size),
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
            "colliding_states": len({c.state for c in self.collisions}),
            "colliding_links": sorted({c.link for c in self.collisions}),
            "colliding_obstacles": sorted({c.obstacle for c in self.collisions}),
        }
        if self.wall_clearance_mm is not None:
            out["wall_clearance_min_mm"] = float(self.wall_clearance_mm.min())
        return out

    def summary(self) -> str:
        """A few lines: tip error, body deviation, exact steps, clearances, collisions."""
        s = self.as_dict()
        lines = [
            f"tip error max {s['tip_error_max_mm']:.3g} mm over {s['n_states']} states, "
            f"{s['module_steps']} module steps",
            f"body deviation from the tip's trace: max {s['deviation_max_mm']:.4g} mm "
            f"({s['deviation_max_pct']:.3g} % of length), mean {s['deviation_mean_mm']:.4g} mm "
            f"({s['deviation_mean_pct']:.3g} %); at module steps {s['deviation_max_at_steps_mm']:.3g} mm, "
            f"between {s['deviation_max_between_steps_mm']:.4g} mm",
            f"exact module steps {s['exact_steps']} of {s['module_steps']} "
            f"(pose repeat error max {s['pose_repeat_error_max_mm']:.3g} mm)",
        ]
        if "wall_clearance_min_mm" in s:
            lines.append(f"lumen wall clearance min {s['wall_clearance_min_mm']:.3f} mm")
        lines.append(
            f"obstacle clearance min {s['min_clearance_mm']:.3f} mm; collisions: {s['collisions']}"
            + (
                f" (links {s['colliding_links']}, obstacles {s['colliding_obstacles']})"
                if s["collisions"]
                else ""
            )
        )
        return "\n".join(lines)


def _link_points(joints: NDArray[np.float64], per_link: int = 4) -> NDArray[np.float64]:
    """Points along every link, shape (..., n * per_link + 1, 3)."""
    a, b = joints[..., :-1, :], joints[..., 1:, :]
    f = np.arange(per_link) / per_link
    pts = a[..., None, :] + f[:, None] * (b - a)[..., None, :]
    pts = pts.reshape((*joints.shape[:-2], -1, 3))
    return np.concatenate([pts, joints[..., -1:, :]], axis=-2)


@dataclass(frozen=True, eq=False)
class _Deviation:
    """Body deviation from the tip's trace per state, mm."""

    max_mm: NDArray[np.float64]
    mean_mm: NDArray[np.float64]
    joint_max_mm: NDArray[np.float64]


def _deviation(plan: FollowPlan) -> _Deviation:
    J, lpm = plan.joints, plan.robot.links_per_module
    T = J.shape[0]
    start, tip = J[0, 0], J[:, -1]
    dev, dev_mean, jdev = np.zeros(T), np.zeros(T), np.zeros(T)
    for i in range(T):
        trace = np.vstack([start[None], tip[: i + 1]])
        d_mod = polyline_distance(J[i, 0:-1:lpm], trace)  # P_0 .. P_{N-1}
        d_all = polyline_distance(J[i, :-1], trace)
        dev[i], dev_mean[i], jdev[i] = d_mod.max(), d_mod.mean(), d_all.max()
    return _Deviation(max_mm=dev, mean_mm=dev_mean, joint_max_mm=jdev)


@dataclass(frozen=True, eq=False)
class _PoseRepeat:
    """Per module step: follower vs predecessor pose error (mm), and whether the step was exact."""

    error_mm: NDArray[np.float64]
    exact: NDArray[np.bool_]


def _pose_repeat(plan: FollowPlan) -> _PoseRepeat:
    J, lpm = plan.joints, plan.robot.links_per_module
    N, k = plan.n_modules, plan.lead_modules
    keys = np.flatnonzero(plan.is_key)
    rep, exact = [], []
    for a, b in itertools.pairwise(keys):
        worst = 0.0
        for j in range(N - k):
            now = J[b, j * lpm : (j + 1) * lpm + 1]
            before = J[a, (j + k) * lpm : (j + k + 1) * lpm + 1]
            worst = max(worst, float(norm_last(now - before).max()))
        rep.append(worst)
        exact.append(bool(np.all(np.abs(wrap_angle(plan.q[a, : k * lpm])) <= ANGLE_EPS_RAD)))
    return _PoseRepeat(error_mm=np.array(rep), exact=np.array(exact, dtype=bool))


def _collision_events(
    plan: FollowPlan, clearance_mm: NDArray[np.float64], names: tuple[str, ...]
) -> tuple[CollisionEvent, ...]:
    lpm = plan.robot.links_per_module
    return tuple(
        CollisionEvent(
            state=int(i),
            step=int(plan.step[i]),
            link=int(link) + 1,
            module=int(link) // lpm + 1,
            obstacle=names[o],
            clearance_mm=float(clearance_mm[i, link, o]),
        )
        for i, link, o in zip(*np.nonzero(clearance_mm < 0.0), strict=True)
    )


def follow_metrics(
    plan: FollowPlan,
    *,
    obstacles: ObstaclesLike | None = None,
    link_radius: float = LINK_RADIUS_MM,
    lumen_radius: float | None = None,
) -> FollowMetrics:
    """Tip error, body deviation from the traced path, pose repeat error and collisions.

    Parameters
    ----------
    plan : FollowPlan
    obstacles : Spheres, Obstacles (spheres and meshes), a scene, or (centers, radii), optional
        Obstacles, mm; every link of every module is checked at every state (meshes exactly: a lumen
        wall given as a mesh is one of them).
    link_radius : float
        Capsule radius, mm.
    lumen_radius : float, optional
        Lumen radius around ``plan.path`` (its center-line), mm; enables ``wall_clearance_mm``.

    Returns
    -------
    FollowMetrics
    """
    if not isinstance(plan, FollowPlan):
        raise TypeError(f"plan must be a FollowPlan (from plan_follow), got {type(plan).__name__}")
    link_radius = check_positive(link_radius, "link_radius", allow_zero=True)
    J = plan.joints
    dev = _deviation(plan)
    rep = _pose_repeat(plan)
    names: tuple[str, ...] = ()
    if obstacles is not None:
        obs = Obstacles.coerce(obstacles)
        clr = capsule_sphere_clearance(J, obs.spheres.centers, obs.spheres.radii, link_radius)
        if obs.meshes:  # exact capsule-mesh clearance of every link at every state
            meshes = [m.capsule_clearance(J, link_radius)[..., None] for m in obs.meshes]
            clr = np.concatenate([clr, *meshes], axis=-1)
        names = tuple(obs.names or ())
    else:
        clr = np.zeros((J.shape[0], plan.robot.n, 0))
    wall = None
    if lumen_radius is not None:
        lumen_radius = check_positive(lumen_radius, "lumen_radius")
        center = np.vstack([J[0, 0][None], plan.path])  # the straight start along the stage axis
        wall = lumen_radius - link_radius - polyline_distance(_link_points(J), center).max(axis=-1)
    return FollowMetrics(
        tip_error_mm=polyline_distance(J[:, -1], plan.path),
        deviation_mm=dev.max_mm,
        deviation_mean_mm=dev.mean_mm,
        joint_deviation_mm=dev.joint_max_mm,
        pose_repeat_error_mm=rep.error_mm,
        exact_transition=rep.exact,
        clearance_mm=clr,
        collisions=_collision_events(plan, clr, names),
        wall_clearance_mm=wall,
        robot_length_mm=plan.robot_length_mm,
        is_key=plan.is_key.copy(),
        obstacle_names=names,
    )
