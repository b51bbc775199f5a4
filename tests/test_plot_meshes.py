"""Figures with mesh obstacles (organs and lumens from patient images): ``snakeik.plotting.draw_obstacles``
draws every mesh's triangles in the world frame and frames the view around them; ``snakeik path --plot``
and ``snakeik follow --plot`` take scenes with meshes (they refused them before)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("trimesh")
pytest.importorskip("nibabel")
pytest.importorskip("skimage")

from snakeik.cli import main
from snakeik.plotting import draw_obstacles, new_3d_axes
from snakeik.safety.obstacles import Obstacles
from snakeik.safety.scene import load_scene


def test_every_mesh_is_drawn_in_the_world_frame_and_framed() -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    obs = load_scene("abdomen_demo").obstacles
    assert obs.meshes  # the demo's organs are meshes
    fig, ax = new_3d_axes()
    extent = draw_obstacles(ax, obs)
    fig.canvas.draw()  # 3-D collections project their polygons when drawn
    polys = [c for c in ax.collections if isinstance(c, Poly3DCollection) and len(c.get_paths()) > 100]
    assert len(polys) == len(obs.meshes)
    assert sorted(len(p.get_paths()) for p in polys) == sorted(len(m.faces) for m in obs.meshes)
    lo, hi = extent.min(axis=0), extent.max(axis=0)
    for m in obs.meshes:
        assert np.all(m.vertices.min(axis=0) >= lo - 1e-9) and np.all(m.vertices.max(axis=0) <= hi + 1e-9)
    labels = {t.get_text() for t in ax.texts}
    assert {m.name for m in obs.meshes} <= labels
    # meshes given in another frame (a solver's base frame) are moved back into the axes' frame
    F = np.eye(4)
    F[:3, 3] = [10.0, -20.0, 5.0]
    moved = Obstacles(obs.spheres, obs.meshes, mesh_frame=F)
    _fig2, ax2 = new_3d_axes()
    extent2 = draw_obstacles(ax2, moved)
    np.testing.assert_allclose(extent2.min(axis=0), lo - F[:3, 3], atol=1e-9)
    import matplotlib.pyplot as plt

    plt.close(fig)
    plt.close(_fig2)


@pytest.mark.parametrize(
    "argv", [["path", "abdomen_demo"], ["follow", "abdomen_follow"]], ids=["path", "follow"]
)
def test_cli_plots_scenes_with_meshes(argv, tmp_path) -> None:
    png = tmp_path / "scene.png"
    assert main([*argv, "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000
