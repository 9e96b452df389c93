"""The agreement rule of the reproduction report and its row structure.

One rule decides every verdict of ``docs/reproduction.md`` (stated in the
report's introduction by :func:`rule_text`):

* a number the thesis gives (``≈ v``): **matches** within ±25 % of it, **same
  size** within a factor of 2 (SPEC §6: the geometry differs), else
  **differs** (:func:`compare`);
* a bound the thesis gives (``< b``): **matches** at or below it, **same size**
  up to twice it, else **differs** (:func:`bound`);
* a qualitative statement, or a value theory fixes exactly (ratios, limits,
  identities — their checks carry the tolerance of the computation, never one
  looser than the thesis's number): **matches** or **differs**
  (:func:`holds`);
* a quantity for which the thesis gives nothing is shown without a verdict
  (:data:`NOT_COMPARED`) and does not count.

A scenario's row takes its worst item (a failed check counts as *differs*).
A *differs* row must name the computed experiment in the report that explains
it (:attr:`Section.explained_by`, a heading of the report); a row without one is
**unexplained**, and the summary counts each class (:func:`tally`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

__all__ = ["MATCHES", "SAME", "DIFFERS", "NOT_COMPARED", "EXPLAINED", "UNEXPLAINED", "REL_MATCH", "FACTOR_SAME",
           "Item", "Check", "Section", "compare", "bound", "holds", "worst", "anchor", "rule_text", "row_class",
           "tally"]

MATCHES, SAME, DIFFERS = "matches", "same size", "differs — see note"
#: An item without a thesis number: shown, never counted.
NOT_COMPARED = "—"
#: Summary classes of a *differs* row.
EXPLAINED, UNEXPLAINED = "differs, explained", "unexplained"
_RANK = {NOT_COMPARED: -1, MATCHES: 0, SAME: 1, DIFFERS: 2}

#: Relative tolerance of "matches" for a number the thesis gives.
REL_MATCH = 0.25
#: Factor of "same size".
FACTOR_SAME = 2.0


def compare(value: float, thesis: float, rel_match: float = REL_MATCH, signed: bool = False) -> str:
    """Verdict of ``value`` against the thesis's ``≈ thesis``.

    ``rel_match`` may be tightened (a value theory fixes) but never loosened
    beyond :data:`REL_MATCH`. Magnitudes are compared (the thesis's sign
    conventions are not always stated) unless ``signed``: then a value of the
    other sign differs.
    """
    if rel_match > REL_MATCH:
        raise ValueError(f"rel_match {rel_match} is looser than the report's rule ({REL_MATCH})")
    if thesis == 0.0:
        return MATCHES if abs(value) <= rel_match else DIFFERS
    if signed and value * thesis < 0.0:
        return DIFFERS
    ratio = abs(value) / abs(thesis)
    if abs(ratio - 1.0) <= rel_match:
        return MATCHES
    return SAME if 1.0 / FACTOR_SAME <= ratio <= FACTOR_SAME else DIFFERS


def bound(value: float, limit: float) -> str:
    """Verdict of a non-negative ``value`` against the thesis's ``< limit``."""
    if value <= limit:
        return MATCHES
    return SAME if value <= FACTOR_SAME * limit else DIFFERS


def holds(ok: bool) -> str:
    """Verdict of a qualitative statement or an exact relation."""
    return MATCHES if ok else DIFFERS


def worst(labels: Iterable[str]) -> str:
    """The worst verdict among ``labels`` (items without a verdict are ignored; none left: :data:`NOT_COMPARED`)."""
    counted = [s for s in labels if _RANK[s] >= 0]
    return max(counted, key=lambda s: _RANK[s]) if counted else NOT_COMPARED


def anchor(heading: str) -> str:
    """The link anchor a Markdown renderer gives a heading (GitHub's rule: lower case, punctuation
    dropped, spaces to hyphens)."""
    text = heading.strip().lstrip("#").strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def rule_text() -> str:
    """The rule as the report states it."""
    return (f"Agreement, one rule for every row: a number the thesis gives (≈ v) **matches** within "
            f"±{REL_MATCH:.0%} of it and is the **same size** within a factor of {FACTOR_SAME:g} (SPEC §6: the "
            f"geometry differs); a bound (< b) **matches** at or below b and is the **same size** up to "
            f"{FACTOR_SAME:g} b; a qualitative statement, or a value theory fixes exactly (ratios, limits, "
            "identities), **matches** or **differs**; anything else **differs**. A quantity the thesis gives no "
            f"number for is shown with '{NOT_COMPARED}' and not counted. Checks hold the computed identities at the "
            "tolerance of the computation, never looser than the thesis's number, and a failed check counts as "
            "*differs*. A scenario's row takes its worst item. Every *differs* row names the computed experiment in "
            "this report that explains it; a row without one is **unexplained**.")


@dataclass
class Item:
    """One compared quantity: what the thesis reports, what cohydra gives, the agreement."""

    quantity: str
    thesis: str
    cohydra: str
    agreement: str


@dataclass
class Check:
    """A pass/fail check computed from the runs."""

    name: str
    passed: bool
    detail: str


@dataclass
class Section:
    """The report of one scenario."""

    sid: str
    case: str
    thesis: str
    summary: str
    items: list[Item] = field(default_factory=list)
    checks: list[Check] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)
    body: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: Headings of the report's sections whose computed experiments explain a *differs* verdict.
    explained_by: list[str] = field(default_factory=list)

    @property
    def agreement(self) -> str:
        """The row's verdict: its worst item, *differs* if a check failed, :data:`NOT_COMPARED` if nothing counts."""
        labels = [i.agreement for i in self.items]
        if any(not c.passed for c in self.checks):
            labels.append(DIFFERS)
        return worst(labels)


def row_class(sec: Section) -> str:
    """The summary class of a row: matches, same size, differs (explained) or unexplained."""
    a = sec.agreement
    if a != DIFFERS:
        return a
    return EXPLAINED if sec.explained_by else UNEXPLAINED


def tally(sections: Sequence[Section]) -> dict[str, int]:
    """How many rows fall in each summary class."""
    out = {MATCHES: 0, SAME: 0, EXPLAINED: 0, UNEXPLAINED: 0, NOT_COMPARED: 0}
    for s in sections:
        out[row_class(s)] += 1
    return out
