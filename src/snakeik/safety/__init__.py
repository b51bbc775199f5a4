"""Safety: spherical obstacles, scenes, collision detection (capsules and the paper's Eq. 16).

Submodules: :mod:`~snakeik.safety.obstacles` (:class:`Spheres`),
:mod:`~snakeik.safety.scene` (scene files), :mod:`~snakeik.safety.collision`.  They depend on the
model only; collision *avoidance*, which solves IK, is :mod:`snakeik.ik.avoidance`.
"""

from snakeik._lazy import lazy_submodules
from snakeik.safety.obstacles import Spheres

__all__ = ["Spheres"]

__getattr__, __dir__ = lazy_submodules(__name__, ("obstacles", "scene", "collision"))
