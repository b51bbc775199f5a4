"""FK of Table 3's printed joint angles against its printed tips (``snakeik robots --check-table3``).

The check behind the choice of robot: ``paper-<n>link`` (11 mm link first) reproduces
Table 3's "actual tip" columns, ``table1-<n>module`` (Table 1 as printed) does not
(docs/robot.md, "The Table 1 discrepancy").
"""

from __future__ import annotations

import numpy as np

from snakeik.model.kinematics import fk
from snakeik.model.presets import preset
from snakeik.paper.printed_tables import table3

__all__ = ["check_table3"]


def check_table3() -> list[dict[str, float | int]]:
    """Per Table 3 row, the distance from FK of the printed angles to the printed tip.

    Returns
    -------
    list of dict
        One per row: ``id``, ``links`` (2 or 4), ``paper`` (mm, on ``paper-<n>link``)
        and ``table1`` (mm, on ``table1-<n/2>module``).
    """
    t = table3()
    rows: list[dict[str, float | int]] = []
    for i, n in enumerate(t["module_links"]):
        n = int(n)
        q = t["theta"][i, :n]
        row: dict[str, float | int] = {"id": int(t["id"][i]), "links": n}
        for label, name in (("paper", f"paper-{n}link"), ("table1", f"table1-{n // 2}module")):
            row[label] = float(np.linalg.norm(fk(preset(name), q) - t["actual"][i]))
        rows.append(row)
    return rows
