"""Readable results: notebook views of a run, a study and a linear model; the study figure's labels
with units, robust histogram ranges with a named overflow bin, the robustness map, no empty panels,
and the worst samples listed with their parameters."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cohydra
from cohydra.montecarlo.figure import column_label, robust_range


@pytest.fixture(scope="module")
def study() -> cohydra.Study:
    return cohydra.montecarlo("R5", samples=16, seed=3, progress=False, duration=1.0,
                              vary={"plant.object.mass": "uniform(40, 120)", "plant.friction.k_damp": "±50%"})


def test_metric_labels_come_with_units() -> None:
    assert column_label("error.max_position_error_mm") == "max position error (mm)"
    assert column_label("steady_internal_force.tau") == "steady M_int (N m)"
    assert column_label("saturation_fraction") == "fraction of time at the valve limit"
    assert column_label("plant.object.mass") == "plant.object.mass"  # a parameter keeps its path


@settings(max_examples=60, deadline=None)
@given(st.floats(-10.0, 10.0), st.floats(1e-3, 10.0), st.integers(8, 200), st.floats(10.0, 1e6), st.booleans())
def test_a_far_outlier_goes_to_the_overflow_bin(a: float, width: float, n: int, factor: float, high: bool) -> None:
    v = np.linspace(a, a + width, n)  # a bulk without outliers
    lo, hi = robust_range(v)
    assert lo == v.min() and hi == v.max(), "without outliers every value is in a regular bin"
    far = (a + width + factor * width) if high else (a - factor * width)
    w = np.append(v, far)
    lo, hi = robust_range(w)
    beyond = int((w > hi).sum() + (w < lo).sum())
    assert beyond == 1, "the one far value is counted beyond the range, the bulk is inside it"
    assert lo <= v.min() and hi >= v.max()


def test_summary_figure_has_no_empty_panels_and_names_the_worst(study: cohydra.Study) -> None:
    fig = study.plot(threshold=2.0)
    axes = fig.axes
    drawn = [ax for ax in axes if ax.get_label() != "<colorbar>"]
    for ax in drawn:
        assert ax.lines or ax.collections or ax.patches or ax.tables or ax.images, f"empty panel {ax.get_title()!r}"
    labels = {ax.get_xlabel() for ax in drawn}
    assert "max position error (mm)" in labels and "peak |u| (V)" in labels
    assert any(ax.get_title().startswith("robustness map") for ax in drawn)
    (table_ax,) = [ax for ax in drawn if ax.tables]
    cells = table_ax.tables[0].get_celld()
    header = " ".join(cells[(0, c)].get_text().get_text() for c in range(len({c for _, c in cells})))
    assert "plant.object.mass" in header.replace("\n", "")
    rows = {r for r, _ in cells} - {0}
    assert len(rows) == 5
    worst = study.worst(1)
    assert cells[(1, 0)].get_text().get_text() == str(int(worst["index"].iloc[0]))


def test_summary_labels_metrics_with_units(study: cohydra.Study) -> None:
    m = study.summary()["metrics"]["error.max_position_error_mm"]
    assert (m["label"], m["unit"]) == ("max position error", "mm")


def test_notebook_views(study: cohydra.Study) -> None:
    res = cohydra.run("R13", progress=False, duration=0.3)
    h = res._repr_html_()
    assert "max position error" in h and "<td style=\"padding:2px 8px\">mm</td>" in h and "data:image/png;base64" in h
    h = study._repr_html_()
    assert "Study" in h and "max position error" in h and "data:image/png;base64" in h
    lin = cohydra.linearize_plant("magnum")
    h = lin._repr_html_()
    assert "Re λ (1/s)" in h and "data:image/png;base64" in h
