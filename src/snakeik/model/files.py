"""Reading the small TOML/JSON files that describe robots and scenes."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def read_mapping(path: str | Path, kind: str, *, error: type[ValueError] = ValueError) -> dict[str, Any]:
    """Parse a ``.toml`` or ``.json`` file whose top level is a table/object.

    Parameters
    ----------
    path : str or Path
        The file (must exist).
    kind : str
        What the file describes, for messages (``"robot"``, ``"scene"``).
    error : type
        Exception class raised for unreadable content (a ``ValueError`` subclass).

    Returns
    -------
    dict
        The parsed top-level table/object.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        (or ``error``) naming the file: wrong suffix, a parse error with its position, or a
        top level that is not a table/object.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{kind} file not found: {str(path)!r}")
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise error(f"{p.name}: {kind} file must end in .toml or .json")
    text = p.read_text(encoding="utf-8-sig")
    try:
        if suffix == ".toml":
            if sys.version_info >= (3, 11):
                import tomllib
            else:  # Python 3.10: the same parser, from PyPI
                import tomli as tomllib
            data = tomllib.loads(text)
        else:
            data = json.loads(text)
    except ValueError as exc:  # tomllib.TOMLDecodeError and json.JSONDecodeError are ValueErrors
        raise error(f"{p.name}: cannot parse {suffix[1:].upper()}: {exc}") from None
    if not isinstance(data, dict):
        raise error(f"{p.name}: expected a table/object at the top level, got {type(data).__name__}")
    return data
