"""The summary figure of a Monte-Carlo study, and the readable names of its columns.

Panels, with no empty ones: a histogram of each metric over the completed runs (labelled with the
core's readable name and unit; single outliers do not squash it: values far beyond the bulk are
counted in an overflow bin at the edge, named with their count and extreme), the metrics against
each varied parameter, a **robustness map** when two parameters vary (the two parameters as axes,
colour = a metric, the contour where it crosses a threshold), and the worst samples listed with
their parameters.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _native

__all__ = ["column_label", "is_numeric_col", "robust_range", "summary_figure"]


def column_label(name: str) -> str:
    """``"max position error (mm)"`` for ``error.max_position_error_mm``: the core's label and unit of a
    metric; any other column (a varied parameter, ``status``) by its own name."""
    info = _native.ext.metric_info([name])[0]
    if info is None:
        return name
    label, unit = info
    return f"{label} ({unit})" if unit else str(label)


def is_numeric_col(col: Any) -> bool:
    """Whether a table column holds numbers (not booleans): a parameter that can be an axis."""
    import pandas as pd

    return bool(pd.api.types.is_numeric_dtype(col)) and not pd.api.types.is_bool_dtype(col)


def robust_range(v: np.ndarray) -> tuple[float, float]:
    """The range a histogram of ``v`` shows: within three interquartile ranges of the quartiles (the
    fences of a box plot, widened), clipped to the data. Quartiles do not move with a few extreme
    values, so those fall beyond the range and are counted apart; data without such values (any
    unimodal bulk) is shown whole."""
    q1, q3 = (float(q) for q in np.quantile(v, [0.25, 0.75]))
    iqr = q3 - q1
    if iqr == 0.0:  # a spike: most values equal
        iqr = 0.05 * max(abs(q1), 1e-12)
    return (max(float(v.min()), q1 - 3.0 * iqr), min(float(v.max()), q3 + 3.0 * iqr))


def _histogram(ax: Any, v: np.ndarray, label: str) -> None:
    lo, hi = robust_range(v)
    below, above = v < lo, v > hi
    inside = v[~(below | above)]
    bins = min(40, max(5, int(np.sqrt(v.size)) + 1))
    width = (hi - lo) / bins if hi > lo else 1.0
    if hi > lo:
        ax.hist(inside, bins=bins, range=(lo, hi), color="tab:blue", alpha=0.8)
    else:
        ax.hist(inside, bins=1, range=(lo - 0.5, lo + 0.5), color="tab:blue", alpha=0.8)
    notes = []
    for mask, edge, side in ((below, lo - width, "below"), (above, hi, "above")):
        n = int(mask.sum())
        if n:
            ax.bar(edge, n, width=width, align="edge", color="tab:red", alpha=0.8)
            extreme = v[mask].min() if side == "below" else v[mask].max()
            notes.append(f"{n} {side} {lo if side == 'below' else hi:.3g} ({'min' if side == 'below' else 'max'} {extreme:.3g})")
    if notes:
        ax.text(0.98, 0.97, "\n".join(notes), transform=ax.transAxes, ha="right", va="top", fontsize=7, color="tab:red")
    ax.set_xlabel(label, fontsize=8)
    ax.set_ylabel("runs", fontsize=8)


def _robustness_map(ax: Any, fig: Any, x: np.ndarray, y: np.ndarray, z: np.ndarray, labels: tuple[str, str, str],
                    threshold: float | None) -> None:
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    x, y, z = x[ok], y[ok], z[ok]
    sc = ax.scatter(x, y, c=z, s=14, cmap="viridis", edgecolors="none")
    spread = len(np.unique(x)) > 2 and len(np.unique(y)) > 2
    if len(z) >= 6 and spread:
        try:
            ax.tricontourf(x, y, z, levels=12, cmap="viridis", alpha=0.45)
            if threshold is not None and z.min() < threshold < z.max():
                cs = ax.tricontour(x, y, z, levels=[threshold], colors="tab:red", linewidths=1.5)
                ax.clabel(cs, fmt=lambda _: f"{threshold:g}", fontsize=7)
        except (ValueError, RuntimeError):  # collinear samples: the scatter alone
            pass
    fig.colorbar(sc, ax=ax).set_label(labels[2], fontsize=8)
    ax.set_xlabel(labels[0], fontsize=8)
    ax.set_ylabel(labels[1], fontsize=8)
    ax.set_title("robustness map" + (f" (red: {threshold:g})" if threshold is not None else ""), fontsize=9)


def _worst_table(ax: Any, worst: Any, by: str, params: Sequence[str]) -> None:
    ax.axis("off")
    cols = ["index", by, *params, "status"]
    cols = [c for c in cols if c in worst.columns]
    cells = [[f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v) for v in row] for row in worst[cols].itertuples(index=False)]
    if not cells:
        ax.text(0.5, 0.5, "no samples", ha="center", va="center")
        return
    heads = [textwrap.fill(column_label(c) if c == by else c, 16) for c in cols]
    table = ax.table(cellText=cells, colLabels=heads, loc="center", cellLoc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(7)
    table.scale(1.0, 1.25)
    lines = max(h.count("\n") + 1 for h in heads)
    for (row, _), cell in table.get_celld().items():
        if row == 0:
            cell.set_height(cell.get_height() * lines)
    ax.set_title(f"worst {len(cells)} by {column_label(by)}", fontsize=9)


def summary_figure(study: Any, metrics: Sequence[str], scatter: Sequence[str] | None = None,
                   map_params: tuple[str, str] | None = None, map_metric: str | None = None,
                   threshold: float | None = None, worst_by: str = "error.max_position_error_mm", n_worst: int = 5) -> Any:
    """The study's summary figure (see the module docstring); returns the matplotlib Figure."""
    import matplotlib.pyplot as plt

    t = study.table
    ok = study.ok()
    metrics = [m for m in metrics if m in t.columns and np.isfinite(ok[m].to_numpy(dtype=float)).any()]
    params = [p for p in study.parameters if p in t.columns and is_numeric_col(t[p])]
    scatter = [m for m in (scatter if scatter is not None else metrics[:2]) if m in metrics]
    panels: list[tuple[str, Any]] = [("hist", m) for m in metrics]
    panels += [("scatter", (m, p)) for m in scatter for p in params]
    if map_params is None and len(params) >= 2:
        map_params = (params[0], params[1])
    if map_params is not None and metrics:
        panels.append(("map", map_params))
    if worst_by in t.columns and len(t):
        panels.append(("worst", worst_by))
    ncols = min(3, max(1, len(panels)))
    nrows = max(1, -(-len(panels) // ncols))
    fig = plt.figure(figsize=(4.2 * ncols, 3.0 * nrows))
    bad = t[t["status"] != "ok"]
    for k, (kind, what) in enumerate(panels):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        ax.tick_params(labelsize=7)
        if kind == "hist":
            v = ok[what].to_numpy(dtype=float)
            _histogram(ax, v[np.isfinite(v)], column_label(what))
        elif kind == "scatter":
            m, p = what
            ax.scatter(ok[p], ok[m], s=6, alpha=0.6, color="tab:blue", label="ok")
            if len(bad) and m in bad:
                top = np.nanmax(ok[m].to_numpy(dtype=float)) if len(ok) else 1.0
                ax.scatter(bad[p], np.full(len(bad), top), s=12, marker="x", color="tab:red", label="not ok (at top)")
                ax.legend(fontsize=7)
            ax.set_xlabel(column_label(p), fontsize=8)
            ax.set_ylabel(column_label(m), fontsize=8)
        elif kind == "map":
            z_name = map_metric if map_metric is not None else metrics[0]
            px, py = what
            _robustness_map(ax, fig, ok[px].to_numpy(dtype=float), ok[py].to_numpy(dtype=float), ok[z_name].to_numpy(dtype=float),
                            (column_label(px), column_label(py), column_label(z_name)), threshold)
        else:
            _worst_table(ax, study.worst(n_worst, by=what).reset_index(), what, params)
    counts = ", ".join(f"{k} {v}" for k, v in (t["status"].value_counts().items() if len(t) else []))
    fig.suptitle(f"Monte-Carlo study of {study.scenario.id}: {len(t)} samples ({counts})", fontsize=10)
    fig.tight_layout()
    return fig
