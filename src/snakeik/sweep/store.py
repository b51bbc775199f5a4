"""The result store: a Parquet dataset directory written only by the sweep's client.

``results.parquet/`` holds

* ``part-<time>-<pid>-<n>.parquet`` -- result rows, each file written atomically (a
  temporary ``.part-*`` file renamed into place), so a process killed mid-write leaves
  either the whole part or nothing;
* ``_sweep.json`` -- the sweep's name and the :attr:`Evaluation.fingerprint` the rows
  were computed under;
* ``_lock`` -- while a sweep writes (the writer's pid and host).

:class:`ResultStore` keeps the set of keys already on disk and drops every row whose key
it has seen, so a design is written once however often it is computed (a rerun, a Dask
retry, a task recomputed after its worker died).  ``pyarrow.parquet.read_table(path)``
and :func:`read_results` read the directory as one table (names starting with ``.`` or
``_`` are not data).
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from snakeik.sweep.evaluate import COLUMNS

__all__ = ["ResultStore", "arrow_schema", "read_info", "read_results", "results_as_rows"]

_META = "_sweep.json"
_LOCK = "_lock"
_PART_GLOB = "part-*.parquet"


def _pyarrow() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet
    except ModuleNotFoundError:
        raise ModuleNotFoundError("sweep results need pyarrow: pip install 'snakeik[sweep]'") from None
    return pyarrow


def arrow_schema() -> Any:
    """The ``pyarrow.Schema`` of the result rows (:data:`~snakeik.sweep.evaluate.COLUMNS`)."""
    pa = _pyarrow()
    kinds = {
        "str": pa.string(),
        "int": pa.int64(),
        "float": pa.float64(),
        "bool": pa.bool_(),
        "list<float>": pa.list_(pa.float64()),
    }
    return pa.schema([pa.field(name, kinds[kind]) for name, kind in COLUMNS.items()])


def _parts(path: Path) -> list[Path]:
    return sorted(path.glob(_PART_GLOB))


def read_results(path: str | Path, columns: Sequence[str] | None = None) -> Any:
    """All rows of a result directory as one ``pyarrow.Table`` (part files in name order).

    Parameters
    ----------
    path : str or Path
        The ``--out`` directory of ``snakeik sweep``.
    columns : sequence of str, optional
        Read only these columns.

    Returns
    -------
    pyarrow.Table
        With :func:`arrow_schema` (or the selected columns); no rows for an empty directory.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If ``path`` is not a sweep result directory.
    """
    pa = _pyarrow()
    import pyarrow.parquet as pq

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"sweep results not found: {str(path)!r}")
    if not p.is_dir() or not (p / _META).is_file():
        raise ValueError(f"{str(path)!r} is not a sweep result directory (no {_META} inside)")
    schema = arrow_schema()
    if columns is not None:
        unknown = sorted(set(columns) - set(schema.names))
        if unknown:
            raise ValueError(f"unknown result columns {unknown}; columns: {schema.names}")
        schema = pa.schema([schema.field(c) for c in columns])
    tables = [pq.read_table(f, columns=list(schema.names), schema=schema) for f in _parts(p)]
    if not tables:
        return schema.empty_table()
    return pa.concat_tables(tables)


def results_as_rows(path: str | Path) -> list[dict[str, Any]]:
    """All rows of a result directory as dicts, sorted by key (for comparisons and reports)."""
    rows: list[dict[str, Any]] = read_results(path).to_pylist()
    return sorted(rows, key=lambda r: r["key"])


def read_info(path: str | Path) -> dict[str, Any]:
    """The ``_sweep.json`` of a result directory (name, fingerprint, metric settings)."""
    meta = Path(path) / _META
    if not Path(path).exists():
        raise FileNotFoundError(f"sweep results not found: {str(path)!r}")
    if not meta.is_file():
        raise ValueError(f"{str(path)!r} is not a sweep result directory (no {_META} inside)")
    try:
        doc: dict[str, Any] = json.loads(meta.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise ValueError(f"{str(meta)!r} is not valid JSON: {exc}") from None
    return doc


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


class ResultStore:
    """Append-only, deduplicating writer of a sweep's result directory (used by the client only).

    Parameters
    ----------
    path : str or Path
        The result directory; created when missing.
    fingerprint : str
        :attr:`Evaluation.fingerprint` of the sweep; an existing directory written under a
        different one is refused (its rows would not be comparable).
    name : str
        The sweep's name (recorded in ``_sweep.json``).
    info : mapping, optional
        More JSON-able facts for ``_sweep.json`` (the metric settings, for the report's labels).
    flush_seconds : float
        Rows wait at most this long in memory before they are written (0: each
        :meth:`add` writes).
    flush_rows : int
        ... or until this many are pending.

    Raises
    ------
    ValueError
        ``path`` is a file, or holds results of a different evaluation.
    RuntimeError
        Another live process is writing to ``path`` (its ``_lock``).
    """

    def __init__(
        self,
        path: str | Path,
        fingerprint: str,
        *,
        name: str = "",
        info: Mapping[str, Any] | None = None,
        flush_seconds: float = 5.0,
        flush_rows: int = 2048,
    ) -> None:
        self.path = Path(path)
        self.fingerprint = fingerprint
        self.flush_seconds = float(flush_seconds)
        self.flush_rows = int(flush_rows)
        self._pending: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        self._count = 0
        self._locked = False
        self.written = 0
        self.duplicates = 0
        if self.path.exists() and not self.path.is_dir():
            raise ValueError(
                f"--out {str(self.path)!r} is a file; sweep results are a directory of Parquet parts"
            )
        if self.path.is_dir() and any(self.path.iterdir()) and not (self.path / _META).is_file():
            raise ValueError(f"--out {str(self.path)!r} is a non-empty directory that holds no sweep results")
        self.path.mkdir(parents=True, exist_ok=True)
        self._lock()
        try:
            self._check_meta(name, dict(info or {}))
            self._cleanup()
            self.keys: set[str] = set(read_results(self.path, ["key"]).column("key").to_pylist())
        except BaseException:
            self._unlock()
            raise

    # ------------------------------------------------------------------ directory
    def _lock(self) -> None:
        lock = self.path / _LOCK
        me = {"pid": os.getpid(), "host": socket.gethostname()}
        for _ in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    other = json.loads(lock.read_text(encoding="utf-8"))
                except (OSError, ValueError):
                    other = {}
                if other.get("host") == me["host"] and not _pid_alive(int(other.get("pid", -1))):
                    with contextlib.suppress(OSError):
                        lock.unlink()  # a killed sweep's lock
                    continue
                raise RuntimeError(
                    f"another sweep (pid {other.get('pid')} on {other.get('host')}) is writing to "
                    f"{str(self.path)!r}; wait for it, or remove {str(lock)!r} if it is gone"
                ) from None
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(me, fh)
            self._locked = True
            return
        raise RuntimeError(f"cannot take the lock {str(lock)!r}")

    def _unlock(self) -> None:
        if self._locked:
            with contextlib.suppress(OSError):
                (self.path / _LOCK).unlink()
            self._locked = False

    def _check_meta(self, name: str, info: dict[str, Any]) -> None:
        from snakeik.model.files import atomic_write

        meta = self.path / _META
        if meta.is_file():
            try:
                old = json.loads(meta.read_text(encoding="utf-8"))
            except ValueError as exc:
                raise ValueError(f"{str(meta)!r} is not valid JSON: {exc}") from None
            if old.get("fingerprint") != self.fingerprint:
                raise ValueError(
                    f"{str(self.path)!r} holds results of a sweep with other targets, scenes or metrics "
                    f"(fingerprint {old.get('fingerprint')} != {self.fingerprint}); write to a new --out"
                )
            return
        doc = {"name": name, "fingerprint": self.fingerprint, "columns": list(COLUMNS), "format": 1, **info}
        atomic_write(meta, json.dumps(doc, indent=2) + "\n")

    def _cleanup(self) -> None:
        """Remove temporary parts left by a killed writer (never complete parts)."""
        for tmp in self.path.glob(".part-*"):
            with contextlib.suppress(OSError):
                tmp.unlink()

    # ------------------------------------------------------------------ writing
    def add(self, rows: Iterable[Mapping[str, Any]]) -> int:
        """Queue rows whose key is new; write when enough are pending or enough time has passed.

        Parameters
        ----------
        rows : iterable of mapping
            Rows with every :data:`~snakeik.sweep.evaluate.COLUMNS` key.

        Returns
        -------
        int
            How many rows were new (the others are dropped and counted in :attr:`duplicates`).
        """
        new = 0
        for row in rows:
            key = str(row["key"])
            if key in self.keys:
                self.duplicates += 1
                continue
            self.keys.add(key)
            self._pending.append({name: row[name] for name in COLUMNS})
            new += 1
        if len(self._pending) >= self.flush_rows or time.monotonic() - self._last_flush >= self.flush_seconds:
            self.flush()
        return new

    def flush(self) -> None:
        """Write the pending rows as one part file (atomically); nothing when none are pending."""
        self._last_flush = time.monotonic()
        if not self._pending:
            return
        pa = _pyarrow()
        import pyarrow.parquet as pq

        from snakeik.model.files import atomic_path

        table = pa.Table.from_pylist(self._pending, schema=arrow_schema())
        self._count += 1
        name = f"part-{time.time_ns():020d}-{os.getpid()}-{self._count:05d}.parquet"
        dest = self.path / name
        with atomic_path(dest) as tmp:
            pq.write_table(table, tmp)
        self.written += len(self._pending)
        self._pending = []

    def close(self) -> None:
        """Write what is pending and release the lock."""
        try:
            self.flush()
        finally:
            self._unlock()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
