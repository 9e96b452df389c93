"""Figure helpers of the reproduction report: palette PNG output, a stacked-axes figure and the standard plots."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from .. import plotting
from ..result import SimResult
from .model import Section

if TYPE_CHECKING:
    from .context import Context

__all__ = ["new_figure", "standard_figures", "write_png"]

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


def new_figure(nrows: int, height: float = 2.4) -> tuple[Figure, np.ndarray]:
    """A figure of ``nrows`` stacked axes sharing the time axis (``height`` inches each)."""
    fig = Figure(figsize=(10.0, height * nrows + 1.0), layout="constrained")
    return fig, np.asarray(fig.subplots(nrows, 1, sharex=True, squeeze=False))[:, 0]


def standard_figures(ctx: Context, sec: Section, res: SimResult, names: Sequence[str], captions: dict[str, str]) -> None:
    """Draw the standard plots ``names`` of ``res`` into the report and list them in ``sec.figures`` with ``captions``."""
    funcs = {"position": plotting.plot_position, "valve_inputs": plotting.plot_valve_inputs,
             "internal_force": plotting.plot_internal_force, "lifting_forces": plotting.plot_lifting_forces,
             "estimates": plotting.plot_estimates, "pressures": plotting.plot_pressures,
             "friction": plotting.plot_friction}
    for name in names:
        link = ctx.save(sec.sid, name, funcs[name](res)) if ctx.figures else f"figures/{sec.sid}/{name}.png"
        sec.figures.append((link, captions.get(name, name.replace("_", " "))))

