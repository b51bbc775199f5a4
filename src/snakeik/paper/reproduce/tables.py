"""Result tables of the reproduction: one :class:`Table`, written as Markdown and CSV.

A table puts the paper's printed number in one column and ours in the next.
Cells are numbers, strings, ``None`` (blank) or short sequences (a joint vector,
a point); Markdown shows a sequence as ``a, b, c`` and CSV spreads it over
``col[1]``, ``col[2]``, ... so a spreadsheet gets one number per cell.

Columns listed in ``Table.timing`` hold wall-clock measurements: they are the
only cells that differ between two runs with the same seed.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from snakeik.model.files import atomic_write

#: What a cell may hold: a number, a string, None (blank) or a short sequence.
Cell = Any

__all__ = ["Table", "fmt", "to_csv", "to_markdown", "write_table"]


@dataclass(frozen=True)
class Table:
    """One result table.

    Attributes
    ----------
    name : str
        File stem: the table is written to ``<name>.md`` and ``<name>.csv``.
    title : str
        Markdown heading.
    columns : tuple of str
        Column headers.
    rows : tuple of tuple
        One tuple per row, ``len(columns)`` cells each.
    digits : dict
        Per column, significant digits (int) or a format spec (str, e.g. ``".3f"``) for
        Markdown (default 4 significant digits); CSV keeps full precision.
    notes : tuple of str
        Paragraphs printed under the table (Markdown only).
    timing : frozenset of str
        Columns holding timings (non-deterministic).
    """

    name: str
    title: str
    columns: Sequence[str]
    rows: Sequence[Sequence[Cell]]
    digits: Mapping[str, int | str] = field(default_factory=dict)
    notes: Sequence[str] = ()
    timing: Collection[str] = frozenset()

    def __post_init__(self) -> None:
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "rows", tuple(tuple(r) for r in self.rows))
        object.__setattr__(self, "timing", frozenset(self.timing))
        for i, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise ValueError(
                    f"table {self.name!r}: row {i} has {len(row)} cells, "
                    f"expected {len(self.columns)} ({self.columns})"
                )
        unknown = (set(self.digits) | set(self.timing)) - set(self.columns)
        if unknown:
            raise ValueError(f"table {self.name!r}: digits/timing name unknown columns {sorted(unknown)}")

    def column(self, name: str) -> list[Cell]:
        """The cells of column ``name``, top to bottom."""
        j = list(self.columns).index(name)
        return [row[j] for row in self.rows]


def _is_seq(value: Cell) -> bool:
    return isinstance(value, (list, tuple, np.ndarray))


def fmt(value: Cell, digits: int | str = 4) -> str:
    """Compact text for one cell: ``digits`` significant digits (or a format spec such as
    ``".3f"``), integers exact."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return f"{int(value):,}" if abs(int(value)) >= 10_000 else str(int(value))
    if _is_seq(value):
        return ", ".join(fmt(v, digits) for v in np.asarray(value).ravel().tolist())
    x = float(value)
    if math.isnan(x):
        return ""
    if isinstance(digits, str):
        text = format(x, digits)
        return text[1:] if text.startswith("-") and not text.strip("-0.") else text  # no "-0.000"
    if x == 0.0:
        return "0"
    if 1e-3 <= abs(x) < 1e6:
        decimals = max(digits - 1 - math.floor(math.log10(abs(x))), 0)
        return f"{x:.{decimals}f}"
    return f"{x:.{digits - 1}e}"


def to_markdown(table: Table) -> str:
    """The table as GitHub Markdown, heading and notes included."""
    lines = [f"### {table.title}", ""]
    lines.append("| " + " | ".join(c.replace("|", "\\|") for c in table.columns) + " |")
    lines.append("|" + "|".join("---" for _ in table.columns) + "|")
    for row in table.rows:
        cells = [
            fmt(v, table.digits.get(c, 4)).replace("|", "\\|")
            for c, v in zip(table.columns, row, strict=True)
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if table.timing:
        lines += [
            "",
            "Timing columns ("
            + ", ".join(f"`{c}`" for c in table.columns if c in table.timing)
            + ") are wall-clock measurements and vary between runs; every other cell is deterministic.",
        ]
    for note in table.notes:
        lines += ["", note]
    return "\n".join(lines) + "\n"


def _csv_value(value: Cell) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    x = float(value)
    return "" if math.isnan(x) else repr(x)


def to_csv(table: Table) -> str:
    """The table as CSV; sequence cells spread over ``col[1]``, ``col[2]``, ..."""
    widths = []
    for j in range(len(table.columns)):
        sizes = [np.asarray(r[j]).size for r in table.rows if _is_seq(r[j])]
        widths.append(max(sizes, default=0))
    header = []
    for c, w in zip(table.columns, widths, strict=True):
        header += [f"{c}[{k + 1}]" for k in range(w)] if w else [c]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in table.rows:
        out = []
        for v, w in zip(row, widths, strict=True):
            if not w:
                out.append(_csv_value(v))
            elif _is_seq(v):
                flat = np.asarray(v).ravel().tolist()
                out += [_csv_value(x) for x in flat] + [""] * (w - len(flat))
            else:  # a scalar or blank in a sequence column (e.g. no VP_M for a two-link row)
                out += [_csv_value(v)] + [""] * (w - 1)
        writer.writerow(out)
    return buf.getvalue()


def write_table(table: Table, out_dir: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write ``<name>.md`` and ``<name>.csv`` into ``out_dir``; returns both paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    md, cs = out_dir / f"{table.name}.md", out_dir / f"{table.name}.csv"
    atomic_write(md, to_markdown(table))
    atomic_write(cs, to_csv(table))
    return md, cs
