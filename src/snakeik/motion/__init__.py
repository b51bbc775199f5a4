"""Motion: via-point paths (:mod:`~snakeik.motion.path`), follow-the-lead (:mod:`~snakeik.motion.follow`,
:mod:`~snakeik.motion.lead`) and curves (:mod:`~snakeik.motion.curves`)."""

from snakeik._lazy import lazy_submodules

__getattr__, __dir__ = lazy_submodules(__name__, ("path", "follow", "lead", "curves"))
