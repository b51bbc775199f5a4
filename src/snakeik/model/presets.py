"""Named robots.

``paper-2link`` / ``paper-4link`` are the robot the paper actually simulated: the
11 mm connecting link comes first (EP = (11, 0, 0), ``|VP_C1|`` = 11 mm in Table 2), and
FK of Table 3's joint angles reproduces its "actual tip" columns within 0.07 mm.
``table1-<n>module`` is Table 1 exactly as printed (53.12 mm first, +pi/2 first),
which does not reproduce Table 3 (see README, "The Table 1 discrepancy").
"""

from __future__ import annotations

import math
import re

from snakeik.model.robot import Robot

__all__ = ["CONNECTING_MM", "PROPER_MM", "preset", "preset_descriptions", "presets"]

#: Proper (long) link length, mm.
PROPER_MM = 53.12
#: Connecting (short) link length, mm.
CONNECTING_MM = 11.0

_HALF_PI = math.pi / 2
_TABLE1 = re.compile(r"^table1-(\d+)module$")
_SNAKE = re.compile(r"^snake-(\d+)module$")


def _paper(n_modules: int, name: str) -> Robot:
    return Robot.from_modules(n_modules, (CONNECTING_MM, PROPER_MM), (-_HALF_PI, _HALF_PI), name=name)


def _table1(n_modules: int, name: str) -> Robot:
    return Robot.from_modules(n_modules, (PROPER_MM, CONNECTING_MM), (_HALF_PI, -_HALF_PI), name=name)


_DESCRIPTIONS = {
    "paper-2link": "lead module as the paper simulated it (one module, 11 mm link first)",
    "paper-4link": "two modules as the paper simulated them (11, 53.12, 11, 53.12 mm)",
    "table1-<n>module": "Table 1 exactly as printed, n modules (53.12 mm first, +pi/2 first)",
    "snake-<n>module": "whole snake of n paper modules (2n links), for follow-the-lead",
}


def presets() -> list[str]:
    """Names accepted by :func:`preset`.

    Returns
    -------
    list of str
        Preset names; the families are shown as patterns with ``<n>`` (a module count).
    """
    return [
        "paper-2link",
        "paper-4link",
        "table1-1module",
        "table1-2module",
        "table1-<n>module",
        "snake-3module",
        "snake-<n>module",
    ]


def preset_descriptions() -> dict[str, str]:
    """Short description per preset family.

    Returns
    -------
    dict of str to str
        Name or pattern (``table1-<n>module``) to one line of prose.
    """
    return dict(_DESCRIPTIONS)


def preset(name: str) -> Robot:
    """Return a named robot.

    Parameters
    ----------
    name : str
        One of :func:`presets`; ``<n>`` is a module count >= 1.

    Returns
    -------
    Robot

    Raises
    ------
    TypeError
        If ``name`` is not a string.
    ValueError
        If the name is unknown.

    Examples
    --------
    >>> from snakeik import preset
    >>> preset("snake-6module").n
    12
    """
    if not isinstance(name, str):
        raise TypeError(f"preset name must be a string, got {type(name).__name__}")
    if name == "paper-2link":
        return _paper(1, name)
    if name == "paper-4link":
        return _paper(2, name)
    for pattern, build in ((_TABLE1, _table1), (_SNAKE, _paper)):
        m = pattern.match(name)
        if m and int(m.group(1)) >= 1:
            return build(int(m.group(1)), name)
    raise ValueError(f"unknown robot preset {name!r}; known: {', '.join(presets())}")
