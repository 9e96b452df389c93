"""Number and Markdown formatting of the reproduction report (a leaf: it imports nothing of the report)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from ..scenario import Scenario

__all__ = ["cell", "gains_text", "num", "num0", "section_head", "table_head", "table_section", "vec", "wrench"]


def num(x: float | None, digits: int = 3) -> str:
    """A number with ``digits`` significant digits (plain notation where sensible)."""
    if x is None or not np.isfinite(x):
        return "n/a"
    x = float(x)
    if x == 0.0:
        return "0"
    mag = math.floor(math.log10(abs(x)))
    if -3 <= mag < 6:
        return f"{x:.{max(digits - 1 - mag, 0)}f}"
    return f"{x:.{digits - 1}e}"


def num0(x: float, digits: int) -> str:
    """Like :func:`num`, but round-off below 1e-8 (a component that is zero by symmetry) prints as 0."""
    return "0" if x is not None and np.isfinite(x) and abs(x) < 1e-8 else num(x, digits)


def vec(v: Iterable[float], digits: int = 3) -> str:
    """A wrench (x, y, ψ components) as "(a, b, c) N, N, N m"."""
    return "(" + ", ".join(num0(float(a), digits) for a in v) + ") N, N, N m"


def wrench(v: Sequence[float], digits: int = 3) -> str:
    """A wrench as "f_x a N, f_y b N, τ c N m" (round-off zeros print as 0)."""
    return f"f_x {num0(v[0], digits)} N, f_y {num0(v[1], digits)} N, τ {num0(v[2], digits)} N m"


def cell(text: str) -> str:
    """Escape a Markdown table cell."""
    return str(text).replace("|", "\\|")



def gains_text(sc: Scenario, keys: Sequence[str] = ("k_p", "gamma", "k_f", "k_i")) -> str:
    """The regulating gains of a scenario as text ("K_p 50, Γ 1e-4, K_F 10, K_I 1"), read from its file."""
    names = {"k_p": "K_p", "gamma": "Γ", "k_f": "K_F", "k_i": "K_I", "k_int": "K_int"}
    ctrl = sc.controller
    out = []
    for k in keys:
        v = np.atleast_1d(np.asarray(ctrl.get(k, 0.0), dtype=np.float64))
        out.append(f"{names[k]} {f'{v[0]:g}' if np.all(v == v[0]) else [float(x) for x in v]}")
    return ", ".join(out)


def section_head(heading: str, text: str, level: int = 3) -> list[str]:
    """A Markdown heading of ``level`` and the paragraph ``text`` (report lines, each block followed by a blank)."""
    return ["#" * level + " " + heading, "", text, ""]


def table_head(columns: Sequence[str]) -> list[str]:
    """The head of a Markdown table of ``columns`` (cells as given, already escaped) and its separator."""
    return ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]


def table_section(heading: str, text: str, columns: Sequence[str], level: int = 3) -> list[str]:
    """:func:`section_head` followed by :func:`table_head`."""
    return section_head(heading, text, level) + table_head(columns)
