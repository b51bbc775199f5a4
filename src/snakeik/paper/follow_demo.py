"""The follow-the-lead demo (the paper's future work) on the shipped ``lumen_demo`` scene.

The paper proposes follow-the-lead ("the IK solution of the nth module can be
assumed by the (n+1)th module in the subsequent iteration") without numbers; this
runs :func:`snakeik.motion.follow.plan_follow` and
:func:`snakeik.motion.follow.follow_metrics` for ``snakeik reproduce`` and
``benchmarks/bench_follow.py``.

References
----------
Omisore et al. (2017), Introduction and "Conclusion and future works".
"""

from __future__ import annotations

from typing import Any

from snakeik.motion.follow import follow_metrics, load_follow_scene, module_length, plan_follow

__all__ = ["demo_experiment"]


def demo_experiment(quick: bool = True, *, method: str = "exact") -> dict[str, Any]:
    """The follow-the-lead experiment on the shipped ``lumen_demo`` scene.

    A 6-module snake (12 joints) enters a curved lumen along X with obstacles nearby,
    first at module-length steps, then at finer steps with each interpolation
    (``"replay"``, ``"track"``, ``"joint"``).

    Parameters
    ----------
    quick : bool
        Finer-step run at L/4 (quick) or L/16.
    method : {"exact"}
        Lead IK method (:data:`snakeik.motion.follow.LEAD_METHODS`).

    Returns
    -------
    dict
        ``"scene"`` (FollowScene), ``"runs"``: a list of dicts with ``name``,
        ``step_mm``, ``interpolation``, ``plan`` (FollowPlan), ``metrics``
        (FollowMetrics), ``numbers`` (:meth:`FollowMetrics.as_dict`); ``"method"``,
        ``"robot"`` (its name).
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
            fs.centerline,
            step_mm=step,
            interpolation=interp,
            method=method,
            obstacles=fs.obstacles,
            link_radius=fs.link_radius,
        )
        met = follow_metrics(
            plan, obstacles=fs.obstacles, link_radius=fs.link_radius, lumen_radius=fs.lumen_radius
        )
        runs.append(
            {
                "name": name,
                "step_mm": step,
                "interpolation": interp,
                "plan": plan,
                "metrics": met,
                "numbers": met.as_dict(),
            }
        )
    return {"scene": fs, "runs": runs, "method": method, "robot": robot.name}
