"""Notebook views (``_repr_html_``) of a run, a Monte-Carlo study and a linear model: the summary as a
table, labelled with the core's readable metric names and units, and the key figure inline."""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = ["linearization_html", "result_html", "study_html"]


def _fmt(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return "–" if not math.isfinite(float(v)) else f"{float(v):.4g}"
    return html.escape(str(v))


def _table(rows: Iterable[Sequence[Any]], head: Sequence[str] | None = None) -> str:
    out = ['<table style="border-collapse:collapse;font-size:90%">']
    if head:
        out.append("<tr>" + "".join(f'<th style="text-align:left;padding:2px 8px">{html.escape(h)}</th>' for h in head) + "</tr>")
    for r in rows:
        out.append("<tr>" + "".join(f'<td style="padding:2px 8px">{_fmt(c)}</td>' for c in r) + "</tr>")
    out.append("</table>")
    return "".join(out)


def _figure(fig: Any) -> str:
    """The figure as an inline PNG (closed afterwards)."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=72, bbox_inches="tight")
    plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    return f'<img src="data:image/png;base64,{data}" style="max-width:100%"/>'


def _labels(names: Sequence[str]) -> list[tuple[str, str]]:
    """(label, unit) of each metric name from the core (the name itself when it is not a metric)."""
    from . import _native

    return [(str(i[0]), str(i[1])) if i is not None else (n, "") for n, i in zip(names, _native.ext.metric_info(list(names)))]


#: The metrics a run's and a study's table show first, when present.
_KEY = ("error.max_position_error_mm", "error.rms_position_error_mm", "steady_state.position_error_mm",
        "steady_internal_force.fx", "steady_internal_force.tau", "peak_abs_u", "saturation_fraction", "real_time_factor")


def result_html(res: Any) -> str:
    """A run: what it is, its key metrics (label, value, unit), and the position figure."""
    from .plotting import plot_position

    title = res.info.get("scenario", {}).get("id") if isinstance(res.info.get("scenario"), dict) else None
    head = [("plant", "rig" if res.is_rig else getattr(res.config, "name", "")), ("scenario", title or "–"),
            ("simulated", f"{float(res.t[-1]) if len(res.t) else 0.0:g} s"), ("recorded samples", len(res.t))]
    if "stopped" in res.info:
        head.append(("stopped early", res.info["stopped"]))
    flat = dict(getattr(res, "_core_metrics", None) or [])  # the core's metrics of the run, as it named them
    names = [k for k in _KEY if k in flat]
    rows = [(lab, flat[n], unit) for n, (lab, unit) in zip(names, _labels(names))]
    body = _table(head) + "<br/>" + _table(rows, ["metric", "value", "unit"])
    try:
        body += _figure(plot_position(res))
    except (KeyError, ValueError):  # a run without the channels of the position figure
        pass
    return f"<div><b>SimResult</b>{body}</div>"


def study_html(study: Any) -> str:
    """A study: samples and status counts, quantiles of the key metrics with units, and its figure."""
    s = study.summary()
    head = [("scenario", s["scenario"]), ("samples", f"{s['finished']} of {s['samples']}"), ("seed", s["seed"]),
            ("status", ", ".join(f"{k} {v}" for k, v in s["status"].items()) or "–"), ("varied", ", ".join(s["vary"]))]
    names = list(s["metrics"])
    rows = [(lab, unit, s["metrics"][n]["median"], s["metrics"][n]["p95"], s["metrics"][n]["max"])
            for n, (lab, unit) in zip(names, _labels(names))]
    body = _table(head) + "<br/>" + _table(rows, ["metric", "unit", "median", "95 %", "max"])
    if len(study.table):
        body += _figure(study.plot())
    return f"<div><b>Study</b>{body}</div>"


def linearization_html(lin: Any) -> str:
    """A linear model: its size and signals, the least damped eigenvalues, and the pole map."""
    import matplotlib.pyplot as plt

    ev = np.asarray(lin.eigenvalues)
    head = [("point", f"t = {lin.t:g} s" + (f" of {lin.scenario}" if lin.scenario else "")), ("states", len(lin.names)),
            ("inputs", ", ".join(lin.inputs) or "–"), ("outputs", f"{len(lin.outputs)} signals")]
    order = np.argsort(-ev.real)[:8]
    rows = [(f"{ev[k].real:.4g}", f"{ev[k].imag:.4g}", f"{abs(ev[k].imag) / (2 * np.pi):.4g}",
             f"{-ev[k].real / abs(ev[k]):.3g}" if abs(ev[k]) > 0 else "–") for k in order]
    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    ax.scatter(ev.real, ev.imag, s=12, marker="x")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("Re λ (1/s)")
    ax.set_ylabel("Im λ (1/s)")
    ax.set_title("eigenvalues")
    body = _table(head) + "<br/>" + _table(rows, ["Re λ (1/s)", "Im λ (1/s)", "f (Hz)", "damping"]) + _figure(fig)
    return f"<div><b>Linearization</b>{body}</div>"
