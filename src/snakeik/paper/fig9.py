"""The paper's path-with-obstacles experiment (Fig. 9): both IK methods, without and with avoidance.

Runs :func:`snakeik.motion.path.follow_scene` on the built-in ``paper_fig9`` scene
(the Eq. 18 circle, ten via-points, three obstacles placed as ``docs/safety.md``
describes) for the paper method and the exact method, each plain and with
collision avoidance.

References
----------
Omisore et al. (2017), Fig. 9 and Eq. 18.
"""

from __future__ import annotations

from typing import Any

from snakeik.motion.path import follow_scene
from snakeik.safety.scene import Scene, builtin_scene

__all__ = ["FIG9_RUNS", "fig9_experiment"]

#: Run keys of :func:`fig9_experiment`, as ``(method, avoid)``.
FIG9_RUNS = {
    "paper_plain": ("paper", False),
    "paper_avoid": ("paper", True),
    "exact_plain": ("exact", False),
    "exact_avoid": ("exact", True),
}


def fig9_experiment(*, detector: str = "capsule", scene: Scene | None = None) -> dict[str, Any]:
    """The paper's Fig. 9 experiment, plain and with avoidance, both methods.

    Parameters
    ----------
    detector : {"capsule", "paper"}
        Test deciding what collides.
    scene : Scene, optional
        Default: the built-in ``paper_fig9`` scene.

    Returns
    -------
    dict
        ``"scene"`` (its dict), ``"path"`` (the dense path points, mm, list),
        ``"via_indices"``, and ``"runs"``: for each key of :data:`FIG9_RUNS` the
        :meth:`~snakeik.motion.path.PathResult.as_dict` numbers and the
        :class:`~snakeik.motion.path.PathResult` itself under ``"result"``.
    """
    scene = builtin_scene("paper_fig9") if scene is None else scene
    runs = {}
    for key, (method, avoid) in FIG9_RUNS.items():
        res = follow_scene(scene, method=method, avoid=avoid, detector=detector)
        d = res.as_dict()
        d["result"] = res
        runs[key] = d
    return {
        "scene": scene.to_dict(),
        "path": scene.path.dense().tolist(),
        "via_indices": scene.path.via_indices().tolist(),
        "runs": runs,
    }
