"""The column store of a study's rows (cohydra.montecarlo.columns) against the plain row-dict table."""

from __future__ import annotations

import math
import tracemalloc

import pandas as pd
from cohydra.montecarlo.columns import Columns
from hypothesis import given
from hypothesis import strategies as st

FRONT = ["index", "seed", "status", "reason", "stopped_at"]
METRICS = ["a", "b.c", "d", "e"]


def reference(rows: list[dict]) -> pd.DataFrame:
    """The table as one dict per row gives it: a later row of an index replaces the earlier one, rows
    sorted by index, front columns first, then the others by first appearance (DataFrame.from_records)."""
    by_index: dict[int, dict] = {}
    for r in rows:
        by_index[r["index"]] = dict(r)
    ordered = [by_index[i] for i in sorted(by_index)]
    extra: list[str] = []
    for r in ordered:
        extra += [k for k in r if k not in FRONT and k not in extra]
    return pd.DataFrame.from_records(ordered).reindex(columns=FRONT + extra)


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
# A metric is never None (the core leaves a metric out instead); ``stopped_at`` is None or a float and the
# study table casts it to float64 (None → NaN), so that is how both tables are compared. The store keeps a
# None among floats as NaN, so a column of only Nones would compare as float64 here and object there.
metric_value = floats


@st.composite
def rows(draw):
    n = draw(st.integers(1, 30))
    out = []
    for _ in range(n):
        index = draw(st.integers(0, 12))
        ok = draw(st.booleans())
        row = {"index": index, "seed": 2**63 + index, "status": "ok" if ok else "failed",
               "reason": None if ok else draw(st.sampled_from(["x", "step limit"])),
               "stopped_at": draw(st.one_of(st.none(), floats))}
        keys = draw(st.permutations(METRICS)) if ok else []
        for k in keys[: draw(st.integers(0, len(keys)))]:
            row[k] = draw(metric_value)
        out.append(row)
    return out


@given(rows())
def test_the_table_equals_the_row_dict_table(batch) -> None:
    cols = Columns()
    cols.add(batch)
    got, want = cols.frame(FRONT), reference(batch)
    for df in (got, want):
        df["stopped_at"] = df["stopped_at"].astype("float64")
    pd.testing.assert_frame_equal(got, want, check_dtype=True, check_column_type=False)
    assert len(cols) == len({r["index"] for r in batch}) and cols.indices() == sorted({r["index"] for r in batch})


@given(rows())
def test_records_give_back_the_last_row_of_each_index(batch) -> None:
    cols = Columns()
    for r in batch:  # one at a time, as a study adds them
        cols.add([r])
    last = {r["index"]: r for r in batch}
    got = cols.records()
    assert [r["index"] for r in got] == sorted(last)
    for r in got:
        want = last[r["index"]]
        assert list(r) == list(want)  # the row's own keys, in its own order
        for k, v in want.items():
            same = (v is None and (r[k] is None or math.isnan(r[k]))) or r[k] == v or (
                isinstance(v, float) and math.isnan(v) and math.isnan(r[k]))
            assert same, (k, v, r[k])


def test_a_float_column_turns_into_objects_when_a_string_arrives() -> None:
    cols = Columns()
    cols.add([{"index": 0, "m": 1.5}, {"index": 1, "m": "n/a"}, {"index": 2}])
    df = cols.frame(["index"])
    assert df["m"].tolist()[:2] == [1.5, "n/a"] and math.isnan(df["m"][2])


def test_memory_per_row_is_a_few_hundred_bytes() -> None:
    # A row of 45 float metrics: stored in columns, the float cells cost 8 bytes each. As dicts they
    # cost about 6.6 KiB a row (measured with benches/soak.py before the column store). The bound of
    # 1 KiB a row leaves room for the list columns (index, seed, status, reason: pointers to objects).
    names = [f"metric.{k}" for k in range(45)]
    cols = Columns()
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for i in range(4000):
        row = {"index": i, "seed": 10**12 + i, "status": "ok", "reason": None, "stopped_at": float("nan")}
        row.update({"".join(n): 0.5 + i for n in names})  # fresh key objects per row, as the core gives them
        cols.add([row])
    per_row = (tracemalloc.get_traced_memory()[0] - before) / 4000
    tracemalloc.stop()
    assert per_row < 1024, per_row


@st.composite
def uniform_rows(draw):
    """Rows as a study gives them: every row with the same keys in the same order (the store's append
    path), a few of them with a value that does not fit its column so far (None or a string among
    floats, a float where a string was), and now and then an index seen before or a key left out."""
    n = draw(st.integers(1, 30))
    odd = st.one_of(st.none(), st.sampled_from(["x", "nan"]), floats)
    out = []
    for i in range(n):
        index = draw(st.one_of(st.just(i), st.integers(0, n)))
        row = {"index": index, "seed": 2**63 + index, "status": "ok", "reason": None,
               "stopped_at": draw(st.one_of(st.none(), floats))}
        for k in METRICS:
            row[k] = draw(odd) if draw(st.integers(0, 9)) == 0 else draw(floats)
        if draw(st.integers(0, 9)) == 0:
            del row[draw(st.sampled_from(METRICS))]
        out.append(row)
    return out


class _GeneralPath(Columns):
    """The store without its append path: every row through the general one."""

    def _append(self, index, schema, values) -> bool:
        return False


@given(uniform_rows())
def test_rows_with_the_stored_columns_append_as_the_general_path_stores(batch) -> None:
    fast, general = Columns(), _GeneralPath()
    for r in batch:  # one at a time, as a study adds them
        fast.add([r])
        general.add([r])
    pd.testing.assert_frame_equal(fast.frame(FRONT), general.frame(FRONT), check_dtype=True)
    assert fast.records() == general.records() or _same_records(fast.records(), general.records())
    assert fast.indices() == general.indices()


def _same_records(a: list[dict], b: list[dict]) -> bool:
    """Equal row by row, NaN equal to NaN."""
    nan = lambda v: isinstance(v, float) and math.isnan(v)  # noqa: E731
    return len(a) == len(b) and all(list(x) == list(y) and all(x[k] == y[k] or (nan(x[k]) and nan(y[k])) for k in x)
                                    for x, y in zip(a, b))


def test_a_study_like_row_takes_the_append_path() -> None:
    """Rows with the stored columns in their order append (the test above then compares something)."""
    taken: list[bool] = []

    class Counting(Columns):
        def _append(self, index, schema, values) -> bool:
            taken.append(super()._append(index, schema, values))
            return taken[-1]

    cols = Counting()
    row = {"index": 0, "seed": 1, "status": "ok", "reason": None, "stopped_at": None, "a": 1.0}
    cols.add([row, {**row, "index": 1, "a": None}, {**row, "index": 2, "a": "x"}, {**row, "index": 3}])
    # row 0 creates the columns; 1 appends (None among floats is NaN); 2 does not fit ("x" in a float
    # column: the general path turns the column into objects); 3 appends to the object column
    assert taken == [True, False, True]
    assert cols.records()[2]["a"] == "x" and math.isnan(cols.records()[1]["a"])
