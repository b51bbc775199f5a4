"""Blocks of ``README.md`` and the docs that are generated from a results folder, never typed.

A block sits between two HTML comments (invisible in rendered Markdown)::

    <!-- BEGIN generated NAME: ... -->
    text written by this module
    <!-- END generated NAME -->

and :func:`render` rewrites the text between them from the committed results
(``docs/results``: the full ``snakeik reproduce`` run), so the numbers a reader sees
in the README are the numbers in the results.  After a new full run::

    python -m snakeik.paper.reproduce.generated README.md docs/digital_twin.md

and ``--check`` (what ``tests/test_readme.py`` does) fails when a block is stale.
Lengths in mm.
"""

from __future__ import annotations

import argparse
import csv
import re
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["BLOCKS", "Fig10Budget", "fig10_budget", "fig10_readme", "fig10_twin_results", "main", "render"]

#: ``<!-- BEGIN generated NAME ... -->`` (group 1: NAME) up to its ``<!-- END generated NAME -->``.
_BLOCK = re.compile(
    r"(<!-- BEGIN generated (?P<name>[\w-]+)[^>]*-->\n)(?P<body>.*?)(<!-- END generated (?P=name) -->)",
    re.DOTALL,
)
#: Prose is wrapped at this width, like the hand-written Markdown around it.
_WIDTH = 100
_TITLE = re.compile(r"\((?P<method>\w+) IK, (?P<trials>\d+) trials, seed (?P<seed>\d+)\)")


@dataclass(frozen=True)
class Fig10Budget:
    """The Fig. 10 error budget read back from a results folder.

    Attributes
    ----------
    method : str
        IK method (``paper`` or ``exact``).
    trials, seed : int
        Monte Carlo trials per posture and their seed.
    postures : tuple of str
        ``default``, ``row 13``, ...
    stats : dict
        ``{posture: {term: {"mean", "rms", "p95", "max"}}}``, mm (terms as in the table:
        ``IK``, ``mechanism``, ``tracker``, ``registration``, ``offset vs model``, ``total vs target``).
    notes : tuple of str
        The note paragraphs under ``fig10_points.md``'s table.
    """

    method: str
    trials: int
    seed: int
    postures: tuple[str, ...]
    stats: dict[str, dict[str, dict[str, float]]]
    notes: tuple[str, ...]

    def term(self, term: str, key: str = "mean") -> list[float]:
        """One statistic of one term, per posture, mm."""
        return [self.stats[p][term][key] for p in self.postures]


def fig10_budget(results: str | Path) -> Fig10Budget:
    """The Fig. 10 error budget of a results folder.

    Parameters
    ----------
    results : path-like
        A ``snakeik reproduce`` output folder (reads ``fig10_budget.csv``, ``fig10_budget.md``
        and ``fig10_points.md``).

    Returns
    -------
    Fig10Budget

    Raises
    ------
    ValueError
        A file is missing or not what ``snakeik reproduce`` writes (the file is named).
    """
    folder = Path(results)
    csv_path, md_path = folder / "fig10_budget.csv", folder / "fig10_budget.md"
    try:
        with open(csv_path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        title = md_path.read_text(encoding="utf-8").splitlines()[0]
        points = (folder / "fig10_points.md").read_text(encoding="utf-8").splitlines()
    except (OSError, IndexError) as exc:
        raise ValueError(f"results: cannot read the Fig. 10 tables in {folder} ({exc})") from None
    m = _TITLE.search(title)
    if m is None:
        raise ValueError(f"{md_path}: title {title!r} does not name the method, trials and seed")
    stats: dict[str, dict[str, dict[str, float]]] = {}
    try:
        for r in rows:
            stats.setdefault(r["posture"], {})[r["term"]] = {
                k: float(r[f"{col} (mm)"])
                for k, col in (("mean", "mean"), ("rms", "RMS"), ("p95", "p95"), ("max", "max"))
            }
    except (KeyError, ValueError) as exc:
        raise ValueError(f"{csv_path}: not a Fig. 10 budget table ({exc})") from None
    return Fig10Budget(
        method=m["method"],
        trials=int(m["trials"]),
        seed=int(m["seed"]),
        postures=tuple(stats),
        stats=stats,
        notes=tuple(line for line in points if line and not line.startswith(("#", "|"))),
    )


def _range(values: Sequence[float], digits: int = 2) -> str:
    """``0.75–0.92`` (or one number when all round the same)."""
    lo, hi = f"{min(values):.{digits}f}", f"{max(values):.{digits}f}"
    return lo if lo == hi else f"{lo}–{hi}"


def fig10_readme(results: str | Path) -> str:
    """README's Fig. 10 sentence: the offsets and what they are made of, from ``results``."""
    b = fig10_budget(results)
    return (
        textwrap.fill(
            f"With the assumed drive and mass model the {b.method} method's offsets come out at "
            f"{_range(b.term('offset vs model'))} mm (mean per posture; p95 "
            f"{_range(b.term('offset vs model', 'p95'))} mm; {b.trials} trials, seed {b.seed}, "
            f"[docs/results](docs/results/fig10_budget.md)): mechanism (mostly the 0.5° backlash) "
            f"{_range(b.term('mechanism'))} mm, tracker {_range(b.term('tracker'))} mm, "
            f"registration {_range(b.term('registration'))} mm.",
            width=_WIDTH,
        )
        + "\n"
    )


def fig10_twin_results(results: str | Path) -> str:
    """docs/digital_twin.md's results: the per-posture budget table, FRE / TRE and the default's sag."""
    b = fig10_budget(results)
    try:
        with open(Path(results) / "fig10_points.csv", newline="", encoding="utf-8") as f:
            default = next(r for r in csv.DictReader(f) if r["posture"] == "default")
        sag = float(default["ideal FK tip (mm)[3]"]) - float(default["simulated tip, mean (mm)[3]"])
    except (OSError, StopIteration, KeyError, ValueError) as exc:
        raise ValueError(f"results: {results}/fig10_points.csv has no default posture ({exc})") from None
    lines = [
        textwrap.fill(
            f"From the committed full reproduction ([docs/results](results/fig10_budget.md): "
            f"{b.method} IK, {b.trials} trials per posture, seed {b.seed}; `snakeik experiment fig10` "
            "with its defaults gives the same numbers), mm:",
            width=_WIDTH,
        ),
        "",
        "| posture | IK | mechanism mean / p95 | tracker mean / p95 | registration mean / p95 "
        "| offset vs model mean / p95 | total mean / p95 |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in b.postures:
        s = b.stats[p]
        cells = [f"{s['IK']['mean']:.3f}"] + [
            f"{s[t]['mean']:.3f} / {s[t]['p95']:.3f}"
            for t in ("mechanism", "tracker", "registration", "offset vs model", "total vs target")
        ]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    fre = [n.split(";")[0] for n in b.notes if n.startswith("Mean FRE")]
    offsets, mechanism = _range(b.term("offset vs model")), _range(b.term("mechanism"))
    text = (
        f"Offsets vs model {offsets} mm mean: mechanism {mechanism} mm, tracker "
        f"{_range(b.term('tracker'))} mm, registration {_range(b.term('registration'))} mm. "
        + (f"{fre[0]}. " if fre else "")
        + f"The simulated default (straight) posture sags {sag:.2f} mm in -Z under gravity."
    )
    lines += ["", textwrap.fill(text, width=_WIDTH)]
    return "\n".join(lines) + "\n"


#: Block name -> the function writing its text from a results folder.
BLOCKS: dict[str, Callable[[str | Path], str]] = {
    "fig10-readme": fig10_readme,
    "fig10-twin-results": fig10_twin_results,
}


def render(text: str, results: str | Path) -> str:
    """``text`` with every generated block rewritten from ``results``.

    Raises
    ------
    ValueError
        A block names no function of :data:`BLOCKS`.
    """

    def one(m: re.Match[str]) -> str:
        name = m["name"]
        if name not in BLOCKS:
            raise ValueError(f"generated block {name!r} is unknown; known: {', '.join(BLOCKS)}")
        return m.group(1) + BLOCKS[name](results) + m.group(4)

    return _BLOCK.sub(one, text)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m snakeik.paper.reproduce.generated [--check] [--results DIR] FILE...``."""
    parser = argparse.ArgumentParser(
        description="Rewrite the generated blocks of Markdown files from results."
    )
    parser.add_argument(
        "files", nargs="+", type=Path, help="Markdown files (e.g. README.md docs/digital_twin.md)"
    )
    parser.add_argument("--results", type=Path, default=Path("docs/results"), help="results folder")
    parser.add_argument("--check", action="store_true", help="only report stale blocks (exit 1)")
    args = parser.parse_args(argv)
    stale = []
    for path in args.files:
        try:
            old = path.read_text(encoding="utf-8")
            new = render(old, args.results)
        except (OSError, ValueError) as exc:
            parser.exit(2, f"{parser.prog}: error: {path}: {exc}\n")
        if not _BLOCK.search(old):
            parser.exit(2, f"{parser.prog}: error: {path}: no generated block\n")
        if new != old:
            stale.append(path)
            if not args.check:
                from snakeik.model.files import atomic_write

                atomic_write(path, new)
    for path in stale:
        print(f"{'stale' if args.check else 'updated'}: {path}")
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
