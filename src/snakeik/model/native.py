"""The robot as the compiled core sees it: a :class:`snakeik._core.Chain`, built once per robot.

The C++ core (``cpp/``, bound as :mod:`snakeik._core`) takes plain DH columns and a 4x4 base pose;
this module makes that value from a :class:`~snakeik.model.robot.Robot` and keeps it beside the robot
(a weak-keyed cache: the chain lives as long as the robot), so a loop of calls converts nothing.
"""

from __future__ import annotations

import weakref

import snakeik._core as _core
from snakeik.model.robot import Robot

__all__ = ["core_chain"]

_CHAINS: weakref.WeakKeyDictionary[Robot, _core.Chain] = weakref.WeakKeyDictionary()


def core_chain(robot: Robot) -> _core.Chain:
    """The compiled core's chain of ``robot`` (cached per robot).

    Parameters
    ----------
    robot : Robot
        Any robot (its columns are validated by :class:`Robot` itself).

    Returns
    -------
    snakeik._core.Chain
        DH columns ``a``, ``alpha``, ``d``, ``theta_offset`` (mm, rad), joint limits ``lower`` /
        ``upper`` (rad) and ``base``: :attr:`Robot.base_pose` (insertion stage applied), row-major.
    """
    chain = _CHAINS.get(robot)
    if chain is None:
        chain = _core.Chain()
        chain.a = robot.a.tolist()
        chain.alpha = robot.alpha.tolist()
        chain.d = robot.d.tolist()
        chain.theta_offset = robot.theta_offset.tolist()
        chain.lower = robot.limits[:, 0].tolist()
        chain.upper = robot.limits[:, 1].tolist()
        chain.base = robot.base_pose.reshape(16).tolist()
        _CHAINS[robot] = chain
    return chain
