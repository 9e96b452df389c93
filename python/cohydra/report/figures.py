"""Figure helpers of the reproduction report: palette PNG output, a stacked-axes figure and the standard plots."""

from __future__ import annotations

import io
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from .. import plotting
from ..result import SimResult
from .model import Section

if TYPE_CHECKING:
    from .context import Context

__all__ = ["PLANAR_PLOTS", "RIG_PLOTS", "add_figure", "figure_link", "new_figure", "standard_figures", "write_png"]

_DPI = 80


def write_png(fig: Figure, path: Path) -> None:
    """Save as an optimized palette PNG (antialiased line plots survive 128 colours; ~3× smaller)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow ships with matplotlib
        path.write_bytes(buf.getvalue())
        return
    buf.seek(0)
    with Image.open(buf) as im:
        im.convert("RGB").quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
            path, format="PNG", optimize=True)


def new_figure(nrows: int, height: float = 2.4, sharex: bool = True) -> tuple[Figure, np.ndarray]:
    """A figure of ``nrows`` stacked axes (``height`` inches each), sharing the time axis unless not ``sharex``."""
    fig = Figure(figsize=(10.0, height * nrows + 1.0), layout="constrained")
    return fig, np.asarray(fig.subplots(nrows, 1, sharex=sharex, squeeze=False))[:, 0]


#: The standard plots of a planar run and of a rig run: report name → :mod:`cohydra.plotting` function.
PLANAR_PLOTS: dict[str, str] = {"position": "plot_position", "valve_inputs": "plot_valve_inputs",
                                "internal_force": "plot_internal_force", "lifting_forces": "plot_lifting_forces",
                                "estimates": "plot_estimates", "pressures": "plot_pressures",
                                "friction": "plot_friction"}
RIG_PLOTS: dict[str, str] = {"position": "plot_rig_position", "internal_force": "plot_rig_internal_force",
                             "valve_inputs": "plot_rig_valve_inputs", "pressures": "plot_rig_pressures",
                             "estimates": "plot_rig_estimates", "friction": "plot_rig_friction",
                             "friction_states": "plot_rig_friction_states"}


def figure_link(ctx: Context, sid: str, name: str, make: Callable[[], Figure]) -> str:
    """The link to ``figures/<sid>/<name>.png``; ``make()`` draws it there only when the report draws figures."""
    return ctx.save(sid, name, make()) if ctx.figures else f"figures/{sid}/{name}.png"


def add_figure(ctx: Context, sec: Section, name: str, make: Callable[[], Figure], caption: str) -> None:
    """List the figure ``name`` of section ``sec`` with ``caption`` (drawn by ``make()``, see :func:`figure_link`)."""
    sec.figures.append((figure_link(ctx, sec.sid, name, make), caption))


def standard_figures(ctx: Context, sec: Section, res: SimResult, names: Sequence[str], captions: dict[str, str],
                     plots: Mapping[str, str] = PLANAR_PLOTS) -> None:
    """Draw the standard plots ``names`` of ``res`` (``plots``: :data:`PLANAR_PLOTS` or :data:`RIG_PLOTS`) into the
    report and list them in ``sec.figures`` with ``captions`` (default: the name)."""
    for name in names:
        add_figure(ctx, sec, name, lambda: getattr(plotting, plots[name])(res),
                   captions.get(name, name.replace("_", " ")))
