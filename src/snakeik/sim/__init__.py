"""The digital twin: a robot's MJCF export in MuJoCo with real drives, a tracker and registration.

Optional extra ``snakeik[sim]`` (MuJoCo, matplotlib, tqdm); ``mujoco`` is imported only when a
:class:`~snakeik.sim.twin.Twin` is built.  Lengths in mm and angles in rad at the interface.

Submodules: :mod:`~snakeik.sim.twin` (the MuJoCo model, gravity, backlash, encoder
quantisation, the PD settle loop), :mod:`~snakeik.sim.tracker` (Polaris-class optical tracker,
fiducials), :mod:`~snakeik.sim.registration` (Arun / Kabsch-Umeyama fit, FLE/FRE/TRE,
Fitzpatrick's TRE prediction), :mod:`~snakeik.sim.budget` (Monte Carlo error budget of a tip
measurement), :mod:`~snakeik.sim.runs` (a recorded settle, saved as a trajectory CSV),
:mod:`~snakeik.sim.render` (offscreen pictures: EGL, else OSMesa).
"""

from snakeik._lazy import lazy_submodules

__all__: list[str] = []

__getattr__, __dir__ = lazy_submodules(
    __name__, ("twin", "runs", "tracker", "registration", "budget", "render")
)
