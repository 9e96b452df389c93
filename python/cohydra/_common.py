"""Small helpers shared by several modules of the package (a leaf: it imports nothing of cohydra)."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from typing import Any, TypeVar, cast

import numpy as np

__all__ = ["EqualByData", "by_name", "fmt", "json_safe", "progress_callback", "tree_copy"]


def json_safe(value: Any) -> Any:
    """Convert NumPy values to plain Python and non-finite floats to ``None``."""
    kind = type(value)  # the plain leaves first: a run's metrics are thousands of them
    if kind is float:
        return value if math.isfinite(value) else None
    if kind is str or kind is int or value is None:
        return value
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        out = float(value)
        return out if math.isfinite(out) else None
    return value


_T = TypeVar("_T")


def tree_copy(value: _T) -> _T:
    """A deep copy of validated configuration data: dicts and lists are copied, strings, numbers, bools
    and None shared (they are immutable), anything else through :func:`copy.deepcopy`. The same result
    as ``copy.deepcopy`` on such trees, several times faster (no memo: the trees have no shared nodes)."""
    kind = type(value)
    if kind is dict:
        return cast(_T, {k: tree_copy(v) for k, v in cast(dict[Any, Any], value).items()})
    if kind is list:
        return cast(_T, [tree_copy(v) for v in cast(list[Any], value)])
    if kind is float or kind is int or kind is str or kind is bool or value is None:
        return value
    return copy.deepcopy(value)


def by_name(names: tuple[str, ...], values: Any) -> dict[str, float]:
    """``{name: float(value)}`` for equally long ``names`` and ``values``."""
    return {n: float(v) for n, v in zip(names, values, strict=True)}


def progress_callback(bar: Any) -> Callable[[float], None] | None:
    """A callback for the core that moves a 0–100 % tqdm bar to ``fraction``; None for a disabled bar
    (the core then only checks for Ctrl-C and the cancel token at those points)."""
    if getattr(bar, "disable", False):
        return None

    def update(fraction: float) -> None:
        pct = int(round(100.0 * min(max(float(fraction), 0.0), 1.0)))
        if pct > bar.n:
            bar.update(pct - bar.n)

    return update


def fmt(value: float | None, scale: float = 1.0) -> str:
    """Format a metric (``n/a`` for a missing value)."""
    return "n/a" if value is None else f"{value * scale:.4g}"


class EqualByData:
    """Value semantics for the configuration objects: equal when of the same class with equal ``_data``
    (their normalized documents); mutable in principle, so not hashable."""

    __slots__ = ()
    _data: Any

    def __eq__(self, other: object) -> bool:
        """Equal when ``other`` is of this class and its normalized data are equal."""
        if not isinstance(other, type(self)):
            return NotImplemented
        return bool(self._data == other._data)

    __hash__ = None  # type: ignore[assignment]
