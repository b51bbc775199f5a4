"""Reading the small TOML/JSON files that describe robots and scenes."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any


class _DuplicateKeyError(ValueError):
    pass


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``json`` object hook: a key given twice is an error (JSON parsers differ on which wins)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKeyError(f"duplicate key {key!r}")
        out[key] = value
    return out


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
    if p.is_dir():
        raise error(f"{str(path)!r}: is a directory, not a {kind} file")
    if not p.is_file():
        raise FileNotFoundError(f"{kind} file not found: {str(path)!r}")
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise error(f"{p.name}: {kind} file must end in .toml or .json")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{p.name}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        if suffix == ".toml":
            if sys.version_info >= (3, 11):
                import tomllib
            else:  # Python 3.10: the same parser, from PyPI
                import tomli as tomllib
            data = tomllib.loads(text)
        else:
            data = json.loads(text, object_pairs_hook=_unique_keys)
    except _DuplicateKeyError as exc:
        raise error(f"{p.name}: {exc}") from None
    except ValueError as exc:  # tomllib.TOMLDecodeError and json.JSONDecodeError are ValueErrors
        raise error(f"{p.name}: cannot parse {suffix[1:].upper()}: {exc}") from None
    except RecursionError:
        raise error(f"{p.name}: cannot parse {suffix[1:].upper()}: nested too deeply") from None
    if not isinstance(data, dict):
        raise error(f"{p.name}: expected a table/object at the top level, got {type(data).__name__}")
    return data


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it onto ``path`` atomically.

    For writers that want a file name (``matplotlib``'s ``savefig``, ``np.save``).  The
    temporary file lives in the same folder so :func:`os.replace` is atomic.  If the body
    raises (disk full, file-size limit, ...), the temporary file is removed, ``path`` is
    left exactly as it was, and the exception propagates.

    Parameters
    ----------
    path : str or Path
        The final destination.

    Yields
    ------
    Path
        Where to write; keeps ``path``'s suffix (writers pick the format from it).

    Raises
    ------
    OSError
        ``IsADirectoryError`` if ``path`` is a directory, ``PermissionError`` if it exists and
        is read-only, or whatever the write raised (with ``path`` as its file name).

    Notes
    -----
    A symbolic link is followed (the file it points to is replaced, the link stays).  An
    existing path that is not a regular file (``/dev/null``, a FIFO, ``/dev/stdout``) is
    yielded as is and written in place: such a target cannot be replaced.
    """
    dest = Path(path)
    if dest.is_dir():
        raise IsADirectoryError(f"{str(path)!r} is a directory, not a file")
    if dest.is_symlink():  # replace the file the link points to, keep the link
        dest = Path(os.path.realpath(dest))
    if dest.exists() and not dest.is_file():  # /dev/null, a FIFO, a terminal: write in place
        yield dest
        return
    if dest.exists() and not os.access(dest, os.W_OK):  # as ``open(path, "w")`` would refuse
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
    folder = dest.parent if str(dest.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=f".tmp{dest.suffix}", dir=folder)
    except OSError as exc:
        if exc.errno is None:
            raise
        raise _naming(exc, dest) from exc
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        if dest.exists():  # keep the existing file's permission bits
            with contextlib.suppress(OSError):
                os.chmod(tmp, dest.stat().st_mode & 0o7777)
        else:
            umask = os.umask(0)
            os.umask(umask)
            with contextlib.suppress(OSError):
                os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, dest)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if exc.errno is not None and exc.filename in (None, tmp_name, str(tmp)):
            raise _naming(exc, dest) from exc  # name the destination, not the temporary
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _naming(exc: OSError, dest: Path) -> OSError:
    """``exc`` again (same class, errno and reason) with ``dest`` as its file name."""
    if exc.errno is None:
        return exc
    return type(exc)(exc.errno, exc.strerror or os.strerror(exc.errno), str(dest))


@contextlib.contextmanager
def atomic_output(path: str | Path, mode: str = "w", *, encoding: str | None = "utf-8") -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path`` for writing; rename it onto ``path`` on success.

    ``mode`` is ``"w"`` (text, ``encoding``) or ``"wb"``.  On any exception inside the
    ``with`` block (or while flushing/closing) ``path`` is untouched and the exception
    propagates.  ``newline=""`` is used in text mode so :mod:`csv` writers behave.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as tmp:
        if mode == "wb":
            fh: IO[Any] = open(tmp, "wb")  # noqa: SIM115
        else:
            fh = open(tmp, "w", encoding=encoding, newline="")  # noqa: SIM115
        with fh:
            yield fh
            fh.flush()
            if tmp.is_file():  # not for /dev/null and the like (fsync fails there)
                os.fsync(fh.fileno())


def atomic_write(path: str | Path, data: str | bytes, *, encoding: str = "utf-8") -> None:
    """Write ``data`` to ``path`` atomically (temporary file + :func:`os.replace`).

    On failure ``path`` keeps its old content (or stays absent) and the ``OSError`` propagates.
    """
    if isinstance(data, bytes):
        with atomic_output(path, "wb") as fh:
            fh.write(data)
    else:
        with atomic_output(path, "w", encoding=encoding) as fh:
            fh.write(data)


def write_mapping(
    path: str | Path, data: dict[str, Any], kind: str, *, toml_data: dict[str, Any] | None = None
) -> Path:
    """Write a robot or scene mapping to ``.json`` (strict) or ``.toml`` atomically.

    The writing twin of :func:`read_mapping`.

    Parameters
    ----------
    path : str or Path
        Output file; its suffix picks the format.
    data : dict
        The mapping, as :func:`read_mapping` reads it back.  JSON is strict
        (``allow_nan=False``): a NaN or infinity raises ``ValueError``.
    kind : str
        What the file describes, for messages (``"robot"``, ``"scene"``).
    toml_data : dict, optional
        What to write instead of ``data`` for TOML (which has ``inf`` but no ``null``).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        For a suffix other than ``.toml`` or ``.json``.
    ModuleNotFoundError
        For ``.toml`` without ``tomli-w``.
    OSError
        If writing fails; an existing file at ``path`` is then left untouched.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".json":
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    elif suffix == ".toml":
        try:
            import tomli_w
        except ModuleNotFoundError:
            raise ModuleNotFoundError("saving TOML needs tomli-w: pip install 'snakeik[toml]'") from None
        text = tomli_w.dumps(data if toml_data is None else toml_data)
    else:
        raise ValueError(f"{p.name}: {kind} file must end in .toml or .json")
    atomic_write(p, text)
    return p
