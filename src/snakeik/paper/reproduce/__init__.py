"""Reproduce the paper's tables and figures, side by side with ours (``snakeik reproduce``).

Run it with::

    snakeik reproduce --quick --out results/     # seeded subsample, well under a minute
    snakeik reproduce --out results/             # the complete workspaces (minutes)

or from Python with :func:`reproduce`.  Each experiment writes Markdown + CSV
tables (the paper's number in one column, ours in the next) and PNG figures;
``results/README.md`` links everything and records the machine and versions.
"""

from snakeik.paper.reproduce.runner import EXPERIMENTS, Outcome, machine_info, reproduce
from snakeik.paper.reproduce.tables import Table

__all__ = ["EXPERIMENTS", "Outcome", "Table", "machine_info", "reproduce"]
