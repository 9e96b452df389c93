"""A study's checkpoint directory (:class:`Checkpoint`): finished rows on disk as they complete, so that a
killed process, a crashed kernel or a lost Dask worker costs only the samples in flight.

Layout of ``DIR``:

* ``spec.json`` — what fixes the study (:func:`identity`: scenario document, varied fields and their
  distributions, cases, seed, number of samples, ``max_position_error``), written first;
* ``part-00000.parquet``, ``part-00001.parquet``, … — finished rows (the table's columns; a metric a row
  does not have is null). Each part is written to a hidden temporary name in ``DIR``, synced and renamed
  (``os.replace``, atomic), so a part is either complete or absent. Rows leave memory once written.
  Now and then the small parts are merged into one (the merged part is renamed into place first, then the
  merged ones are deleted): a crash in between leaves some rows twice, and the reader keeps one row per
  ``index``.

A resume (:meth:`Checkpoint.open` with ``resume=True``) checks that ``spec.json`` describes the same
study and reads the rows; the study then runs only the missing indices. While a study writes ``DIR`` it
holds an exclusive lock on ``DIR/.lock`` (``flock``; released by the system when the process ends, even
killed), so a second study cannot write the same directory at the same time.
"""

from __future__ import annotations

import json
import os
import re
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._common import json_safe
from ..errors import ConfigError
from .columns import Columns
from .spec import Spec

__all__ = ["Checkpoint", "count_rows", "identity", "stored_seed"]

SPEC_FILE = "spec.json"
LOCK_FILE = ".lock"
_PART = re.compile(r"^part-(\d{5,})\.parquet$")
_TMP_PREFIX = ".tmp-"
#: Checkpoint format version (in ``spec.json``).
FORMAT = 1
#: Parts smaller than this (rows) are merged once there are :data:`MERGE_COUNT` of them.
MERGE_BELOW = 4096
#: Number of small parts that triggers a merge.
MERGE_COUNT = 16
#: A study's rows are written at least this often (s) and whenever this many are queued (a killed
#: process loses the samples in flight and at most those finished in the last FLUSH_SECONDS).
FLUSH_SECONDS = 0.5
FLUSH_ROWS = 256
#: The study's description fields compared on resume (see :func:`identity`).
IDENTITY_KEYS = ("scenario", "vary", "cases", "seed", "samples", "max_position_error")


def identity(spec: Spec) -> dict[str, Any]:
    """The JSON form of what fixes a study's rows: two studies with equal identities give equal tables
    (except the wall-time columns). The scenario's file location is not part of it."""
    d = spec.to_dict()
    out: dict[str, Any] = json.loads(json.dumps(json_safe({k: d[k] for k in IDENTITY_KEYS})))
    return out


def stored_seed(directory: str | os.PathLike[str]) -> int | None:
    """The study seed recorded in a checkpoint directory (None if it holds none)."""
    try:
        path = Path(os.fspath(directory)) / SPEC_FILE
    except TypeError:
        return None  # Checkpoint.open names the bad argument
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):  # none, or unreadable: Checkpoint.open says so
        return None
    seed = doc.get("study", {}).get("seed") if isinstance(doc, dict) else None
    return seed if isinstance(seed, int) else None


def _differences(want: Mapping[str, Any], have: Mapping[str, Any]) -> list[str]:
    """The identity keys on which two identities differ, with the values when short."""
    out = []
    for k in IDENTITY_KEYS:
        if want.get(k) != have.get(k):
            a, b = json.dumps(have.get(k)), json.dumps(want.get(k))
            out.append(f"{k} ({a} in the checkpoint, {b} here)" if len(a) + len(b) < 120 else k)
    return out


def _atomic_write(path: Path, write: Any) -> None:
    """Call ``write(file)`` on a temporary file next to ``path``, sync it and rename it to ``path``."""
    tmp = path.with_name(f"{_TMP_PREFIX}{path.name}.{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _lock(directory: Path) -> Any:
    """An open file holding an exclusive lock on ``directory/.lock`` (refused, naming ``checkpoint``, if
    another study holds it). Without ``fcntl`` (Windows) the file is opened and nothing is locked."""
    f = open(directory / LOCK_FILE, "a+b")  # noqa: SIM115 (held open while the study writes)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        return f
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise ConfigError(f"{directory} is being written by another study (its lock {LOCK_FILE} is held)",
                          field="checkpoint") from None
    return f


def _num_rows(path: Path) -> int:
    import pyarrow.parquet as pq

    return int(pq.ParquetFile(path).metadata.num_rows)


def _to_arrow(rows: list[Mapping[str, Any]]) -> Any:
    """A pyarrow table of rows (columns in order of first appearance; a key a row lacks is null)."""
    import pyarrow as pa

    cols: dict[str, None] = {}
    for r in rows:
        cols.update(dict.fromkeys(r))
    arrays = {}
    for c in cols:
        values = [r.get(c) for r in rows]
        arrays[c] = pa.array(values, type=pa.uint64() if c == "seed" else None)
    return pa.table(arrays)


def _rows_of(table: Any, front: frozenset[str]) -> list[dict[str, Any]]:
    """The rows of a part as dicts, without the metric keys a row did not have (nulls; a metric is never
    None, a missing one is): the rows as they were added, for :func:`~.study.table_from_rows`."""
    return [{k: v for k, v in r.items() if v is not None or k in front} for r in table.to_pylist()]


class Checkpoint:
    """A checkpoint directory being written (see the module docstring). Use :meth:`open`."""

    def __init__(self, directory: Path, spec: Spec) -> None:
        self.directory = directory
        self.spec = spec
        self._buffer: list[dict[str, Any]] = []
        self._front = frozenset(("index", "seed", "status", "reason", "stopped_at", *(f.column for f in spec.fields)))
        self._next = 1 + max(self._numbers(), default=-1)
        self._lock: Any = None
        self._flushed = time.monotonic()
        self._small = [p for p in self._parts() if _num_rows(p) < MERGE_BELOW]  # merge candidates

    # -- opening

    @classmethod
    def open(cls, directory: str | os.PathLike[str], spec: Spec, resume: bool = False,
             overwrite: bool = False) -> Checkpoint:
        """Open ``directory`` for ``spec``'s study.

        A missing or empty directory starts the study (``spec.json`` is written). A directory holding a
        checkpoint is continued with ``resume=True`` (refused, naming ``checkpoint``, if its study differs)
        or emptied of it with ``overwrite=True``; otherwise refused. A non-empty directory that holds no
        checkpoint is always refused (nothing of the user's is deleted).
        """
        if resume and overwrite:
            raise ConfigError("give resume=True or overwrite=True, not both", field="checkpoint")
        try:
            d = Path(os.fspath(directory))
        except TypeError:
            raise ConfigError(f"must be a directory path, got {type(directory).__name__}",
                              field="checkpoint") from None
        if d.exists() and not d.is_dir():
            raise ConfigError(f"{d} exists and is not a directory", field="checkpoint")
        d.mkdir(parents=True, exist_ok=True)
        entries = [p for p in d.iterdir() if not p.name.startswith(_TMP_PREFIX) and p.name != LOCK_FILE]
        ours = [p for p in entries if p.name == SPEC_FILE or _PART.match(p.name)]
        if len(ours) < len(entries) or (ours and not (d / SPEC_FILE).is_file()):
            raise ConfigError(f"{d} is not empty and holds no study checkpoint (spec.json and part-*.parquet); "
                              "give an empty or new directory", field="checkpoint")
        lock = _lock(d)
        try:
            return cls._open_locked(d, spec, resume, overwrite, ours, lock)
        except BaseException:
            lock.close()
            raise

    @classmethod
    def _open_locked(cls, d: Path, spec: Spec, resume: bool, overwrite: bool, ours: list[Path],
                     lock: Any) -> Checkpoint:
        """:meth:`open` once the directory is locked (``ours``: the checkpoint files found in it)."""
        cp = cls(d, spec)
        cp._lock = lock
        want = identity(spec)
        if ours and resume:
            try:
                doc = json.loads((d / SPEC_FILE).read_text(encoding="utf-8"))
            except (OSError, ValueError) as err:
                raise ConfigError(f"cannot read {d / SPEC_FILE}: {err}", field="checkpoint") from None
            if not isinstance(doc, dict) or doc.get("format") != FORMAT:
                raise ConfigError(f"{d / SPEC_FILE} is not a checkpoint of format {FORMAT}", field="checkpoint")
            diff = _differences(want, doc.get("study") or {})
            if diff:
                raise ConfigError(f"{d} holds the checkpoint of a different study; it differs in "
                                  + "; ".join(diff), field="checkpoint")
        elif ours and not overwrite:
            raise ConfigError(f"{d} already holds a study checkpoint; pass resume=True to continue it "
                              "(or overwrite=True to start again)", field="checkpoint")
        else:
            for p in ours:
                p.unlink()
            cp._next, cp._small = 0, []
            doc = {"format": FORMAT, "study": want, "spec": json_safe(spec.to_dict())}
            _atomic_write(d / SPEC_FILE, lambda f: f.write(json.dumps(doc, indent=1).encode("utf-8")))
        for p in d.iterdir():  # temporaries of a writer that was killed
            if p.name.startswith(_TMP_PREFIX):
                p.unlink(missing_ok=True)
        return cp

    def close(self) -> None:
        """Release the directory's lock (the rows are on disk already)."""
        lock, self._lock = self._lock, None
        if lock is not None:
            lock.close()

    # -- writing

    def add(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Queue finished rows; :meth:`flush` writes them."""
        self._buffer.extend(dict(r) for r in rows)

    def flush(self, force: bool = True) -> None:
        """Write the queued rows as one new part (atomically), then merge small parts if there are many.

        ``force=False`` writes only when :data:`FLUSH_SECONDS` have passed since the last write (or
        :data:`FLUSH_ROWS` rows are queued), which bounds the cost of many short samples. The queue is
        emptied only once the part is in place, so an interrupted flush can be repeated (rows written
        twice are read once)."""
        if not self._buffer:
            return
        if not force and len(self._buffer) < FLUSH_ROWS and time.monotonic() - self._flushed < FLUSH_SECONDS:
            return
        self._write(self._buffer)
        self._buffer = []
        self._flushed = time.monotonic()
        if len(self._small) >= MERGE_COUNT:
            self._merge_small()

    def _write(self, rows: Any) -> None:
        """Write rows (dicts, or a pyarrow table) as the next part; its number is used up first, so an
        interrupted write never leads to a later part replacing one that is in place."""
        import pyarrow.parquet as pq

        table = rows if not isinstance(rows, list) else _to_arrow(sorted(rows, key=lambda r: r["index"]))
        n, self._next = self._next, self._next + 1
        path = self.directory / f"part-{n:05d}.parquet"
        _atomic_write(path, lambda f: pq.write_table(table, f))
        if table.num_rows < MERGE_BELOW:
            self._small.append(path)

    def _merge_small(self) -> None:
        """Merge the small parts into one (renamed into place before they are deleted)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        small, self._small = self._small, []
        table = pa.concat_tables([pq.read_table(p) for p in small], promote_options="default")
        _, first = np.unique(table.column("index").to_numpy(), return_index=True)  # one row per index
        self._write(table.take(first))
        for p in small:
            p.unlink()

    # -- reading

    def _numbers(self) -> list[int]:
        return [int(m.group(1)) for p in self.directory.iterdir() if (m := _PART.match(p.name))]

    def _parts(self) -> list[Path]:
        return sorted((p for p in self.directory.iterdir() if _PART.match(p.name)),
                      key=lambda p: int(_PART.match(p.name).group(1)))  # type: ignore[union-attr]

    def done(self) -> set[int]:
        """The indices of the rows on disk."""
        import pyarrow.parquet as pq

        out: set[int] = set()
        for p in self._parts():
            out.update(pq.read_table(p, columns=["index"]).column("index").to_pylist())
        return out

    def rows(self) -> Columns:
        """Every row on disk (one per index; a later part's row replaces an earlier one's)."""
        import pyarrow.parquet as pq

        out = Columns()
        for p in self._parts():
            out.add(_rows_of(pq.read_table(p), self._front))
        return out


def count_rows(directory: str | os.PathLike[str]) -> int:
    """Number of distinct sample indices in the parts of a checkpoint directory (readable while a study
    writes it)."""
    import pyarrow.parquet as pq

    seen: set[int] = set()
    for p in Path(directory).iterdir():
        if _PART.match(p.name):
            try:
                seen.update(pq.read_table(p, columns=["index"]).column("index").to_pylist())
            except (FileNotFoundError, OSError):  # merged and deleted meanwhile
                continue
    return len(seen)
