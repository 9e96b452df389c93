"""The context of one report: the cached runs, the extra results of the sections and the figure output."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from ..plant import Plant
from ..result import SimResult
from ..scenario import run
from .figures import write_png

__all__ = ["Context"]


class Context:
    """Runs (cached), plants and figure output of one report."""

    def __init__(self, out: Path | None, figures: bool, log: Callable[[str], None]) -> None:
        self.out = out
        self.figures = figures and out is not None
        self.log = log
        self.results: dict[str, SimResult] = {}
        self.extra: dict[str, Any] = {}
        self.walls: dict[str, float] = {}

    def res(self, sid: str) -> SimResult:
        """The shipped run of scenario ``sid`` (run once, then cached)."""
        if sid not in self.results:
            t0 = time.perf_counter()
            self.results[sid] = run(sid, progress=False)
            self.walls[sid] = time.perf_counter() - t0
        return self.results[sid]

    def plant(self, sid: str) -> Plant:
        """A plant of scenario ``sid``'s configuration."""
        return Plant(self.res(sid).config)

    def save(self, sid: str, name: str, fig: Figure) -> str:
        """Write ``fig`` to figures/<sid>/<name>.png (dpi 80, palette PNG); return the relative link."""
        rel = f"figures/{sid}/{name}.png"
        if self.figures:
            assert self.out is not None
            path = self.out / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            write_png(fig, path)
        return rel

