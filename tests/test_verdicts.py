"""The reproduction report's agreement rule (cohydra._verdicts) and its summary (cohydra.reproduce)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cohydra import _verdicts as v
from cohydra import reproduce as rp


def test_compare_bands() -> None:
    assert v.compare(1.0, 1.0) == v.MATCHES
    assert v.compare(1.25, 1.0) == v.MATCHES
    assert v.compare(0.75, 1.0) == v.MATCHES
    assert v.compare(1.26, 1.0) == v.SAME
    assert v.compare(2.0, 1.0) == v.SAME
    assert v.compare(0.5, 1.0) == v.SAME
    assert v.compare(2.01, 1.0) == v.DIFFERS
    assert v.compare(0.49, 1.0) == v.DIFFERS
    # magnitudes: the thesis's sign conventions are not always stated
    assert v.compare(-41.0, 40.0) == v.MATCHES


def test_compare_refuses_a_looser_rule_but_takes_a_tighter_one() -> None:
    with pytest.raises(ValueError, match="looser"):
        v.compare(1.3, 1.0, rel_match=0.5)
    assert v.compare(1.02, 1.0, rel_match=0.01) == v.SAME


@given(st.floats(0.0, 10.0), st.floats(0.01, 10.0))
def test_bound_is_monotone_and_agrees_with_the_factor(value: float, limit: float) -> None:
    got = v.bound(value, limit)
    if value <= limit:
        assert got == v.MATCHES
    elif value <= v.FACTOR_SAME * limit:
        assert got == v.SAME
    else:
        assert got == v.DIFFERS
    # a larger value is never judged better
    assert v._RANK[v.bound(value * 1.5 + 1e-9, limit)] >= v._RANK[got]


@given(st.floats(1e-3, 1e3), st.floats(1e-3, 1e3))
def test_compare_is_symmetric_in_the_ratio_bands(a: float, b: float) -> None:
    # same size is symmetric in value/thesis (factor 2 either way); matches is the ±25 % band around the thesis
    r = a / b
    if 0.5 <= r <= 2.0:
        assert v.compare(a, b) in (v.MATCHES, v.SAME)
    elif not (math.isclose(r, 0.5) or math.isclose(r, 2.0)):
        assert v.compare(a, b) == v.DIFFERS


def test_worst_ignores_items_without_a_thesis_number() -> None:
    assert v.worst([v.NOT_COMPARED, v.MATCHES]) == v.MATCHES
    assert v.worst([v.NOT_COMPARED]) == v.MATCHES
    assert v.worst([v.SAME, v.MATCHES, v.NOT_COMPARED]) == v.SAME
    assert v.worst([v.SAME, v.DIFFERS]) == v.DIFFERS


def test_failed_check_makes_a_row_differ_and_an_explanation_classifies_it() -> None:
    sec = v.Section("Rx", "case", "thesis", "summary", items=[v.Item("q", "≈ 1", "1.0", v.MATCHES)])
    assert v.row_class(sec) == v.MATCHES
    sec.checks.append(v.Check("identity", False, "off"))
    assert sec.agreement == v.DIFFERS
    assert v.row_class(sec) == v.UNEXPLAINED
    sec.explained_by.append("Why Rx differs")
    assert v.row_class(sec) == v.EXPLAINED


def test_tally_counts_every_row_once() -> None:
    rows = [v.Section("A", "", "", "", items=[v.Item("q", "", "", v.MATCHES)]),
            v.Section("B", "", "", "", items=[v.Item("q", "", "", v.SAME)]),
            v.Section("C", "", "", "", items=[v.Item("q", "", "", v.DIFFERS)], explained_by=["h"]),
            v.Section("D", "", "", "", items=[v.Item("q", "", "", v.DIFFERS)])]
    got = v.tally(rows)
    assert got == {v.MATCHES: 1, v.SAME: 1, v.EXPLAINED: 1, v.UNEXPLAINED: 1}
    assert sum(got.values()) == len(rows)


def test_anchor_follows_the_renderer_rule() -> None:
    assert v.anchor("## R17b") == "r17b"
    assert v.anchor("Rig: proportional control against DSC (thesis Experiments 2 and 3)") == \
        "rig-proportional-control-against-dsc-thesis-experiments-2-and-3"
    assert v.anchor("Ch. 3/5 gains: stability over K_damp") == "ch-35-gains-stability-over-k_damp"


def test_summary_cell_links_the_explanation_and_marks_the_rest() -> None:
    sec = v.Section("Rx", "", "", "", items=[v.Item("q", "", "", v.DIFFERS)])
    assert rp._row_verdict(sec) == "**unexplained**"
    sec.explained_by.append("Internal force with force feedback")
    assert rp._row_verdict(sec) == ("differs — explained by "
                                    "[Internal force with force feedback](#internal-force-with-force-feedback)")


def test_report_refuses_an_explanation_without_its_heading() -> None:
    body = ["## Present heading", "", "text"]
    assert v.anchor("Present heading") in rp._headings(body)
    assert v.anchor("Absent heading") not in rp._headings(body)
