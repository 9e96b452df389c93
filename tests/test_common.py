"""``cohydra._common``: the JSON-safe conversion every metrics dict goes through."""

from __future__ import annotations

import json
import math

import numpy as np
from cohydra._common import json_safe
from hypothesis import given
from hypothesis import strategies as st


def test_json_safe_converts_numpy_and_non_finite_values():
    value = {"a": 1.5, "b": math.inf, "c": np.float64("nan"), "d": np.bool_(True), "e": True, "f": np.int64(3),
             "g": [np.float32(0.5), None, "x", (1, -math.inf)], "h": np.array([[1.0, np.nan]]), 7: 2}
    out = json_safe(value)
    assert out == {"a": 1.5, "b": None, "c": None, "d": True, "e": True, "f": 3, "g": [0.5, None, "x", [1, None]],
                   "h": [[1.0, None]], "7": 2}
    assert type(out["d"]) is bool and type(out["e"]) is bool and type(out["f"]) is int and type(out["g"][0]) is float
    json.dumps(out, allow_nan=False)  # strict JSON


leaves = st.one_of(st.floats(), st.integers(), st.booleans(), st.none(), st.text(max_size=3),
                   st.floats().map(np.float64), st.integers(-2**31, 2**31 - 1).map(np.int64))


@given(st.recursive(leaves, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner,
                                                                                         max_size=4), max_leaves=20))
def test_json_safe_output_is_strict_json_and_keeps_finite_values(value):
    out = json_safe(value)
    text = json.dumps(out, allow_nan=False)
    if isinstance(value, (float, np.floating)) and math.isfinite(value):
        assert json.loads(text) == float(value)


json_trees = st.recursive(st.one_of(st.floats(), st.integers(), st.booleans(), st.none(), st.text(max_size=3)),
                          lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner,
                                                                                        max_size=4), max_leaves=20)


@given(json_trees)
def test_tree_copy_equals_deepcopy_and_shares_no_container(value):
    import copy

    from cohydra._common import tree_copy

    out = tree_copy(value)
    assert repr(out) == repr(copy.deepcopy(value))  # repr: NaN compares unequal to itself

    def containers(v):
        if isinstance(v, dict):
            yield v
            for x in v.values():
                yield from containers(x)
        elif isinstance(v, list):
            yield v
            for x in v:
                yield from containers(x)

    assert not {id(c) for c in containers(out)} & {id(c) for c in containers(value)}


def test_tree_copy_falls_back_to_deepcopy_for_other_objects():
    from cohydra._common import tree_copy

    arr, inner = np.array([1.0, 2.0]), [2]
    out = tree_copy({"a": arr, "b": (1, inner)})
    assert out["a"] is not arr and np.array_equal(out["a"], arr)
    assert out["b"] == (1, [2]) and out["b"][1] is not inner
