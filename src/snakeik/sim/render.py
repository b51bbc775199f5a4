"""Offscreen pictures of twin postures: MuJoCo via EGL, else OSMesa, else none (the caller draws).

MuJoCo picks its OpenGL backend once, when ``mujoco`` is first imported (``MUJOCO_GL``), and
this process has usually imported it already for the twin.  So each backend is tried in a
fresh Python subprocess (``python -m snakeik.sim.render``) that loads the twin's MJCF, poses
it and writes the images as one ``.npy`` file.  :func:`render_postures` returns the images and
the backend that made them, or ``None`` images and the reasons every backend failed, so the
figure can say it fell back to matplotlib.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["BACKENDS", "Rendering", "render_postures"]

#: Backends tried in order (``MUJOCO_GL`` values).
BACKENDS = ("egl", "osmesa")


@dataclass(frozen=True)
class Rendering:
    """Images of postures, or why there are none.

    Attributes
    ----------
    images : ndarray, shape (p, height, width, 3) or None
        RGB, uint8.
    backend : str or None
        ``"egl"`` or ``"osmesa"``; ``None`` when every backend failed.
    errors : dict of str to str
        Per backend tried and failed, the last line of its error.
    """

    images: NDArray[np.uint8] | None
    backend: str | None
    errors: dict[str, str]

    @property
    def note(self) -> str:
        """One line for a figure: which backend, or that none worked."""
        if self.backend is not None:
            return f"rendered by MuJoCo offscreen ({self.backend.upper()})"
        tried = "; ".join(f"{k}: {v}" for k, v in self.errors.items())
        return f"MuJoCo offscreen rendering unavailable ({tried}): matplotlib fallback"


def render_postures(
    xml: str,
    qpos: ArrayLike,
    *,
    width: int = 480,
    height: int = 400,
    lookat_m: ArrayLike = (0.064, 0.0, 0.0),
    distance_m: float = 0.32,
    azimuth_deg: float = -125.0,
    elevation_deg: float = -30.0,
    markers_m: ArrayLike | None = None,
    marker_rgba: ArrayLike | None = None,
    marker_radius_m: float = 0.003,
    backends: tuple[str, ...] = BACKENDS,
    timeout_s: float = 60.0,
) -> Rendering:
    """Render a model at each of several ``qpos`` vectors, offscreen.

    Parameters
    ----------
    xml : str
        The MJCF (e.g. :attr:`snakeik.sim.twin.Twin.xml`).
    qpos : array_like, shape (p, nq)
        Full MuJoCo position vectors, one per picture.
    width, height : int
        Pixels.
    lookat_m, distance_m, azimuth_deg, elevation_deg
        Free camera (MuJoCo ``mjvCamera``), SI.
    markers_m : array_like, shape (p, k, 3), optional
        Spheres drawn per picture (e.g. target and measured tip), world frame, m.
    marker_rgba : array_like, shape (k, 4), optional
        Their colours (default red).
    marker_radius_m : float
        Their radius, m.
    backends : tuple of str
        ``MUJOCO_GL`` values to try, in order.
    timeout_s : float
        Per backend.

    Returns
    -------
    Rendering
    """
    q = np.atleast_2d(np.asarray(qpos, dtype=float))
    errors: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="snakeik-render-") as tmp:
        folder = Path(tmp)
        (folder / "model.xml").write_text(xml, encoding="utf-8")
        np.save(folder / "qpos.npy", q)
        marks = np.zeros((q.shape[0], 0, 3)) if markers_m is None else np.asarray(markers_m, dtype=float)
        np.save(folder / "markers.npy", marks.reshape(q.shape[0], -1, 3))
        rgba = np.tile([0.85, 0.1, 0.1, 1.0], (marks.shape[1], 1)) if marker_rgba is None else marker_rgba
        np.save(folder / "rgba.npy", np.asarray(rgba, dtype=float).reshape(-1, 4))
        job = {
            "width": int(width),
            "height": int(height),
            "lookat": [float(v) for v in np.asarray(lookat_m, dtype=float)],
            "distance": float(distance_m),
            "azimuth": float(azimuth_deg),
            "elevation": float(elevation_deg),
            "marker_radius": float(marker_radius_m),
        }
        (folder / "job.json").write_text(json.dumps(job), encoding="utf-8")
        for backend in backends:
            env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
            try:
                proc = subprocess.run(
                    [sys.executable, "-m", "snakeik.sim.render", str(folder)],
                    env=env,
                    capture_output=True,
                    text=True,
                    timeout=timeout_s,
                )
            except (OSError, subprocess.TimeoutExpired) as exc:
                errors[backend] = type(exc).__name__
                continue
            out = folder / "images.npy"
            if proc.returncode == 0 and out.is_file():
                images = np.load(out)
                return Rendering(images=images.astype(np.uint8), backend=backend, errors=errors)
            lines = [s for s in (proc.stderr or "").strip().splitlines() if s.strip()]
            errors[backend] = lines[-1][:160] if lines else f"exit {proc.returncode}"
    return Rendering(images=None, backend=None, errors=errors)


def _worker(folder: Path) -> None:
    """Subprocess body: render ``folder/model.xml`` at every row of ``qpos.npy``."""
    import mujoco

    job = json.loads((folder / "job.json").read_text(encoding="utf-8"))
    spec = mujoco.MjSpec.from_string((folder / "model.xml").read_text(encoding="utf-8"))
    spec.visual.global_.offwidth = max(int(job["width"]), 640)
    spec.visual.global_.offheight = max(int(job["height"]), 480)
    marks = np.load(folder / "markers.npy")
    rgba = np.load(folder / "rgba.npy")
    for k in range(marks.shape[1]):
        body = spec.worldbody.add_body()
        body.name = f"marker{k}"
        body.mocap = True
        geom = body.add_geom()
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.size = np.array([job["marker_radius"], 0.0, 0.0])
        geom.rgba = rgba[k]
        geom.contype = 0
        geom.conaffinity = 0
    model = spec.compile()
    data = mujoco.MjData(model)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = job["lookat"]
    cam.distance = job["distance"]
    cam.azimuth = job["azimuth"]
    cam.elevation = job["elevation"]
    images = []
    with mujoco.Renderer(model, height=job["height"], width=job["width"]) as renderer:
        for i, row in enumerate(np.load(folder / "qpos.npy")):
            data.qpos[:] = row
            if marks.shape[1]:
                data.mocap_pos[:] = marks[i]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            images.append(renderer.render().copy())
    np.save(folder / "images.npy", np.stack(images))


if __name__ == "__main__":  # pragma: no cover - run in a subprocess by render_postures
    _worker(Path(sys.argv[1]))
