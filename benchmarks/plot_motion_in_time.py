"""The figure of docs/motion_in_time.md: a planned, timed trajectory in the Fig. 9 scene.

Run from the repository root::

    python benchmarks/plot_motion_in_time.py      # writes docs/img/motion_in_time.png

A seeded Fig. 9 query (start posture at one path point, a tip goal at another, the scene's
organs A, B, C plus jittered extras) whose straight joint-space motion is blocked, planned
with ``planner="snakeik"``, shortcut and time-parametrised (toppra, the default actuator limits);
the panels show joint angles, joint velocities (with the limits) and the minimum capsule
clearance over time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import snakeik
from snakeik.motion.planning import plan
from snakeik.motion.queries import fig9_query
from snakeik.safety.scene import load_scene

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "motion_in_time.png"


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from snakeik.model.files import atomic_path

    robot = snakeik.preset("paper-4link")
    scene = load_scene("paper_fig9")
    rng = np.random.default_rng(15)
    for _ in range(200):  # the first seeded query that needs more than the straight motion
        q = fig9_query(robot, scene.obstacles, scene.path.dense(), rng)
        res = plan(robot, q.start, q.goal, q.obstacles, link_radius=3.0, seed=0)
        if res.success and res.message != "direct":
            break
    traj = res.trajectory
    assert traj is not None
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for j in range(robot.n):
        ax[0].plot(traj.t, traj.q[:, j], label=f"q{j + 1}")
        ax[1].plot(traj.t, traj.qd[:, j], label=f"qd{j + 1}")
    v = traj.limits.velocity[0]
    for s in (-1, 1):
        ax[1].axhline(s * v, color="k", ls="--", lw=0.8)
    ax[1].text(traj.t[-1], v, " v_max", va="center", fontsize=8)
    ax[2].plot(traj.t, traj.clearance_mm, color="C3")
    ax[2].axhline(0.0, color="k", lw=0.8)
    ax[0].set_ylabel("joint angle (rad)")
    ax[1].set_ylabel("joint velocity (rad/s)")
    ax[2].set_ylabel("min capsule clearance (mm)")
    ax[2].set_xlabel("time (s)")
    ax[0].legend(ncol=4, fontsize=8)
    ax[1].legend(ncol=4, fontsize=8)
    ax[0].set_title(
        f"Fig. 9 scene, {len(q.obstacles)} organs: snakeik plan ({res.message}, "
        f"{len(res.path)} configurations), toppra at {traj.rate:g} Hz\nduration {traj.duration:.2f} s, "
        f"min clearance {traj.min_clearance_mm:.2f} mm, "
        f"max tip deviation {traj.max_path_deviation_mm:.3f} mm",
        fontsize=9,
    )
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(OUT) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    print(f"wrote {OUT}: {res.summary()}; {traj.summary()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
