"""The batch job of a study's samples without building a scenario per sample (:class:`JobTemplate`).

A sample's job is four JSON documents (plant configuration, controller, options, extras). Building them
through :meth:`Scenario.with_changes` — copy, validate, normalize — takes milliseconds, as long as a short
run itself. When every varied field is a plant field, the documents of two samples differ only at the
leaves those fields set: the template finds those leaves once per study, by building the base scenario's
job and the job of each target set to probe values (the distribution's support, or valid cases) and
comparing them, and then writes a sample's documents by putting its values into the base documents'
text. The core validates each sample as it builds the plant (``PlantConfig::validate``, the same check
:func:`cohydra.load_config` runs), so an invalid sample is still a failed row; its reason is then taken
from the scenario path, to be the same as without the template.

The template is used only where it is exact: if a probe changes any leaf other than its target's, or
sets it to anything but the value given, or a field is not a plant field of a planar scenario, or a
value is not a finite number, the sample is built through the scenario as before.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Callable

__all__ = ["JobTemplate"]

Job = tuple[str, str, str, str]
#: A leaf of a job: (document index, path of keys and list indices).
Leaf = tuple[int, tuple[Any, ...]]
_SLOT = "@@cohydra-slot-{}@@"


def _leaves(node: Any, path: tuple[Any, ...], out: dict[tuple[Any, ...], Any]) -> None:
    if isinstance(node, Mapping):
        for k, v in node.items():
            _leaves(v, path + (k,), out)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _leaves(v, path + (i,), out)
    else:
        out[path] = node


def _flat(docs: Sequence[Any]) -> dict[Leaf, Any]:
    out: dict[Leaf, Any] = {}
    for d, doc in enumerate(docs):
        leaves: dict[tuple[Any, ...], Any] = {}
        _leaves(doc, (), leaves)
        out.update({(d, p): v for p, v in leaves.items()})
    return out


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


class JobTemplate:
    """The base job's text with a slot at each leaf a varied plant field sets.

    Build it with :meth:`build` (None when the study's fields do not allow it); :meth:`job` then writes a
    sample's four documents from its leaf values in microseconds.
    """

    def __init__(self, parts: list[list[str]], slots: list[tuple[int, int]]) -> None:
        # parts[d]: document d's text split at its slots; slots[t]: (document, piece) of leaf t's value
        self._parts = parts
        self._slots = slots

    @classmethod
    def build(cls, base_docs: Sequence[Any], leaves: Sequence[Leaf],
              probes: Iterable[tuple[dict[str, Any], Sequence[float]]],
              job_of: Callable[[dict[str, Any]], Sequence[Any] | None]) -> JobTemplate | None:
        """The template of ``base_docs`` (the base job's parsed documents) with a slot at each of ``leaves``.

        ``probes`` are (scenario changes, the value they put at each leaf); ``job_of(changes)`` returns the
        parsed job of the base scenario with ``changes`` (None if they do not validate). Returns None unless
        every probe that validates changes the job at ``leaves`` only, each to its value, and each leaf is
        changed by at least one probe.
        """
        base = _flat(base_docs)
        if len(set(leaves)) != len(leaves) or any(not isinstance(base.get(leaf), float) for leaf in leaves):
            return None
        seen: set[Leaf] = set()
        for changes, values in probes:
            if len(values) != len(leaves) or not all(_number(v) for v in values):
                return None
            docs = job_of(changes)
            if docs is None:
                continue
            flat = _flat(docs)
            if flat.keys() != base.keys():
                return None
            expect = dict(zip(leaves, values))
            for leaf, x in flat.items():
                want = expect.get(leaf, base[leaf])
                if leaf in expect:
                    if not _number(x) or float(x) != float(want):
                        return None
                    if float(x) != float(base[leaf]):
                        seen.add(leaf)
                elif x != want:
                    return None  # a leaf no varied field names depends on one
        if seen != set(leaves):
            return None
        docs = json.loads(json.dumps(list(base_docs)))
        for s, (d, path) in enumerate(leaves):
            node = docs[d]
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = _SLOT.format(s)
        parts: list[list[str]] = []
        slots: list[tuple[int, int] | None] = [None] * len(leaves)
        for d, doc in enumerate(docs):
            text = json.dumps(doc, allow_nan=False)
            rest = text
            pieces: list[str] = []
            for s in sorted((s for s, (dd, _) in enumerate(leaves) if dd == d),
                            key=lambda s: text.find(json.dumps(_SLOT.format(s)))):
                head, sep, rest = rest.partition(json.dumps(_SLOT.format(s)))
                if not sep:
                    return None
                slots[s] = (d, len(pieces))
                pieces.append(head)
            pieces.append(rest)
            parts.append(pieces)
        return cls(parts, [s for s in slots if s is not None])

    def job(self, values: Sequence[float]) -> Job | None:
        """The four documents with leaf ``t`` set to ``values[t]``; None if a value is not a finite number."""
        if len(values) != len(self._slots) or not all(_number(v) for v in values):
            return None
        fill = {pair: repr(float(v)) for pair, v in zip(self._slots, values)}
        out = []
        for d, pieces in enumerate(self._parts):
            chunks = []
            for s, head in enumerate(pieces[:-1]):
                chunks.append(head)
                chunks.append(fill[(d, s)])
            chunks.append(pieces[-1])
            out.append("".join(chunks))
        return out[0], out[1], out[2], out[3]
