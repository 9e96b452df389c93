"""The finished rows of a study, stored by column.

A study without a checkpoint keeps its rows in memory until it returns. Kept as one dict per row, a
row of R13's study (49 columns) costs about 6.6 KiB — the dict, a float object per cell and a copy of
every key — so a 20 000-sample study grew by 130 MiB. :class:`Columns` keeps one ``array('d')`` per
column whose values are floats (8 bytes a cell) and a list for the few others (index, seed, status,
reason; strings interned), and remembers each distinct key order once; :meth:`Columns.frame` builds the same table as
``DataFrame.from_records`` over the rows sorted by index would (column order by first appearance in
that order, a key a row does not have is NaN).
"""

from __future__ import annotations

import math
import sys
from array import array
from collections.abc import Iterable, Mapping
from typing import Any

__all__ = ["Columns"]

_NAN = math.nan


class _Missing:
    """A cell whose row did not have the key (NaN in the table, as ``from_records`` gives)."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()


def _is_float(v: Any) -> bool:
    return type(v) is float


class Columns:
    """Rows by sample index, stored column by column; adding a row with an index already stored replaces it."""

    def __init__(self) -> None:
        self._index: list[int] = []  # the sample index of each stored row (position → index)
        self._pos: dict[int, int] = {}  # index → position
        self._cols: dict[str, array[float] | list[Any]] = {}
        self._schemas: dict[tuple[str, ...], int] = {}  # each distinct key order → an id
        self._schema_of = array("l")  # position → id of the row's key order
        self._all: tuple[str, ...] = ()  # the stored columns, in order (a row with exactly these appends)

    def __len__(self) -> int:
        return len(self._index)

    def __contains__(self, index: object) -> bool:
        return index in self._pos

    def indices(self) -> list[int]:
        """The stored sample indices, sorted."""
        return sorted(self._pos)

    def add(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Store rows (each with an ``index`` key)."""
        for r in rows:
            self._add(r)

    def _add(self, row: Mapping[str, Any]) -> None:
        index = int(row["index"])
        keys = tuple(row)
        schema = self._schemas.setdefault(keys, len(self._schemas))
        pos = self._pos.get(index)
        if pos is None and keys == self._all and self._append(index, schema, row.values()):
            return
        if pos is None:  # a new row: every column grows by one missing cell, then the row's cells are set
            pos = len(self._index)
            self._pos[index] = pos
            self._index.append(index)
            self._schema_of.append(schema)
            for col in self._cols.values():
                if isinstance(col, array):
                    col.append(_NAN)
                else:
                    col.append(_MISSING)
        else:
            self._schema_of[pos] = schema
            for name, col in self._cols.items():
                if name in row:
                    continue
                if isinstance(col, array):
                    col[pos] = _NAN
                else:
                    col[pos] = _MISSING
        for name in keys:
            self._set(name, pos, row[name])
        if len(self._all) != len(self._cols):
            self._all = tuple(self._cols)

    def _append(self, index: int, schema: int, values: Iterable[Any]) -> bool:
        """The common case, a new row with exactly the stored columns in their order: each value
        appended to its column. False (nothing changed) when a value does not fit its column as it is
        (a float column given anything but a float or None), which :meth:`_add`'s general path handles."""
        cols = list(self._cols.values())
        cells = list(values)
        for col, v in zip(cols, cells):
            if type(col) is array and type(v) is not float and v is not None:
                return False
        pos = len(self._index)
        self._pos[index] = pos
        self._index.append(index)
        self._schema_of.append(schema)
        for col, v in zip(cols, cells):
            if isinstance(col, array):  # v is a float or None (checked above)
                col.append(_NAN if v is None else float(v))
            else:
                col.append(sys.intern(v) if type(v) is str else v)
        return True

    def _set(self, name: str, pos: int, value: Any) -> None:
        col = self._cols.get(name)
        if col is None:  # a new column: earlier rows did not have the key
            n = len(self._index)
            col = array("d", [_NAN]) * n if _is_float(value) else [_MISSING] * n
            self._cols[name] = col
        if isinstance(col, array):
            if _is_float(value):
                col[pos] = value
                return
            if value is None:  # None among floats is NaN in the table too
                col[pos] = _NAN
                return
            col = self._cols[name] = list(col)  # a value that is not a float: the column becomes objects
        col[pos] = sys.intern(value) if type(value) is str else value  # "ok" once, not once a row

    def _order(self) -> list[int]:
        """Positions in the order of their sample index."""
        return sorted(range(len(self._index)), key=self._index.__getitem__)

    def column_order(self, front: list[str]) -> list[str]:
        """``front``, then the other keys in order of first appearance over the rows sorted by index."""
        first: dict[int, int] = {}  # key order id → rank of the first row (by index) that has it
        for rank, pos in enumerate(self._order()):
            first.setdefault(self._schema_of[pos], rank)
        by_id = {sid: keys for keys, sid in self._schemas.items()}
        out = list(front)
        seen = set(front)
        for sid in sorted(first, key=first.__getitem__):
            for k in by_id[sid]:
                if k not in seen:
                    seen.add(k)
                    out.append(k)
        return out

    def records(self) -> list[dict[str, Any]]:
        """The rows as dicts, sorted by index, each with the keys it was stored with (small studies and chunks)."""
        by_id = {sid: keys for keys, sid in self._schemas.items()}
        out = []
        for pos in self._order():
            out.append({k: self._cols[k][pos] for k in by_id[self._schema_of[pos]]})
        return out

    def frame(self, front: list[str]) -> Any:
        """The table (pandas DataFrame): rows sorted by index, the columns of :meth:`column_order`."""
        import numpy as np
        import pandas as pd

        order = np.asarray(self._order(), dtype=np.intp)
        data: dict[str, Any] = {}
        for name in self.column_order(front):
            col = self._cols.get(name)
            if col is None:
                data[name] = np.full(len(order), np.nan)
            elif isinstance(col, array):
                data[name] = np.frombuffer(col, dtype=np.float64)[order]
            else:
                values = [col[p] for p in order]
                if any(v is _MISSING for v in values):
                    values = [_NAN if v is _MISSING else v for v in values]
                data[name] = values
        return pd.DataFrame(data, columns=list(data))
