"""Distributions of a Monte-Carlo study's ``vary`` specs: the :class:`Dist` objects, their constructors
(:func:`uniform`, :func:`normal`, :func:`loguniform`, :func:`choice`, :func:`scale`) and :func:`parse_dist`,
which reads one from an object, a string (``"uniform(40, 120)"``, ``"±30%"``), a tuple or a dict."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError

__all__ = ["Dist", "as_number", "choice", "fmt_value", "loguniform", "normal", "parse_dist", "plain", "scale",
           "uniform"]


@dataclass(frozen=True)
class Dist:
    """A distribution of one varied field.

    ``kind`` is ``"uniform"`` (``low``, ``high``), ``"normal"`` (``mean``, ``std``),
    ``"loguniform"`` (``low``, ``high``, both > 0) or ``"choice"`` (``values``);
    ``relative`` makes it a factor on the field's nominal value (:func:`scale`).
    """

    kind: str
    params: tuple[Any, ...]
    relative: bool = False

    def draw(self, rng: np.random.Generator) -> Any:
        """One value from ``rng``."""
        if self.kind == "uniform":
            return float(rng.uniform(self.params[0], self.params[1]))
        if self.kind == "normal":
            return float(rng.normal(self.params[0], self.params[1]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.params[0]), math.log(self.params[1]))))
        return plain(self.params[int(rng.integers(len(self.params)))])

    def support(self) -> list[Any]:
        """Values that every draw lies between (or among): bounds, the mean, the choices."""
        if self.kind == "normal":
            return [self.params[0]]
        return list(self.params)

    def to_spec(self) -> dict[str, Any]:
        """JSON-safe description (the dict form :func:`parse_dist` reads)."""
        names = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "std")}
        spec: dict[str, Any] = {"dist": self.kind}
        if self.kind == "choice":
            spec["values"] = [plain(v) for v in self.params]
        else:
            spec.update(dict(zip(names[self.kind], (float(p) for p in self.params), strict=True)))
        if self.relative:
            spec["scale"] = True
        return spec

    def __str__(self) -> str:
        inner = f"{self.kind}({', '.join(fmt_value(p) for p in self.params)})"
        return f"scale:{inner}" if self.relative else inner


def plain(v: Any) -> Any:
    """A NumPy scalar as the plain Python number it holds (anything else unchanged)."""
    if isinstance(v, np.generic):
        return v.item()
    return v


def fmt_value(v: Any) -> str:
    """A drawn value as text (strings quoted, floats ``%g``)."""
    return json.dumps(v) if isinstance(v, str) else f"{v:g}" if isinstance(v, float) else str(v)


def as_number(v: Any, what: str, field: str) -> float:
    """``v`` as a float if it is a finite number, else a ConfigError naming ``field`` (``what``: the parameter)."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(float(v)):
        raise ConfigError(f"{what} must be a finite number, got {v!r}", field=field)
    return float(v)


def _make(kind: str, params: Sequence[Any], relative: bool, field: str) -> Dist:
    """Check the parameters of a distribution; errors name ``field``."""
    kind = str(kind).lower().replace("-", "").replace("_", "")
    if kind in ("uniform", "loguniform"):
        if len(params) != 2:
            raise ConfigError(f"{kind} takes 2 parameters (low, high), got {len(params)}", field=field)
        low, high = (as_number(p, f"{kind} bound", field) for p in params)
        if not low < high:
            raise ConfigError(f"{kind}: low ({low:g}) must be below high ({high:g})", field=field)
        if kind == "loguniform" and low <= 0:
            raise ConfigError(f"loguniform bounds must be positive, got {low:g}", field=field)
        if relative and low < 0:
            raise ConfigError(f"a scale factor must not be negative, got {low:g}", field=field)
        return Dist(kind, (low, high), relative)
    if kind == "normal":
        if len(params) != 2:
            raise ConfigError(f"normal takes 2 parameters (mean, std), got {len(params)}", field=field)
        mean, std = (as_number(p, "normal parameter", field) for p in params)
        if std < 0:
            raise ConfigError(f"normal: std must not be negative, got {std:g}", field=field)
        if relative and mean <= 0:
            raise ConfigError(f"a scale factor must be positive, got a mean of {mean:g}", field=field)
        return Dist(kind, (mean, std), relative)
    if kind == "choice":
        values = tuple(plain(v) for v in params)
        if not values:
            raise ConfigError("choice needs at least one value", field=field)
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"choice values must be finite, got {v!r}", field=field)
            if relative:
                f = as_number(v, "a scale factor", field)
                if f < 0:
                    raise ConfigError(f"a scale factor must not be negative, got {f:g}", field=field)
        return Dist(kind, values, relative)
    raise ConfigError(f"unknown distribution {kind!r} (uniform, normal, loguniform, choice, scale)", field=field)


def uniform(low: float, high: float) -> Dist:
    """Uniform on [low, high]."""
    return _make("uniform", (low, high), False, "vary")


def normal(mean: float, std: float) -> Dist:
    """Normal with ``mean`` and standard deviation ``std``."""
    return _make("normal", (mean, std), False, "vary")


def loguniform(low: float, high: float) -> Dist:
    """Log-uniform on [low, high] (0 < low < high)."""
    return _make("loguniform", (low, high), False, "vary")


def choice(*values: Any) -> Dist:
    """One of ``values`` with equal probability (``choice(1, 2)`` or ``choice([1, 2])``)."""
    if len(values) == 1 and isinstance(values[0], (list, tuple)):
        values = tuple(values[0])
    return _make("choice", values, False, "vary")


def scale(dist: Dist | float, high: float | None = None) -> Dist:
    """A factor on the nominal value: ``scale(uniform(0.7, 1.3))``, or ``scale(0.7, 1.3)`` for the uniform."""
    if isinstance(dist, Dist):
        return _make(dist.kind, dist.params, True, "vary")
    if high is None:
        raise ConfigError("scale(low, high) needs both bounds, or scale(<distribution>)", field="vary")
    return _make("uniform", (dist, high), True, "vary")


_CALL = re.compile(r"^\s*([A-Za-z_-]+)\s*\((.*)\)\s*$", re.S)
_PCT = re.compile(r"^\s*(?:±|\+-|\+/-)\s*([0-9.eE+-]+)\s*%\s*$")


def _parse_atom(tok: str, field: str) -> Any:
    tok = tok.strip()
    if not tok:
        raise ConfigError("empty parameter in a distribution", field=field)
    try:
        return json.loads(tok)
    except json.JSONDecodeError:
        low = tok.lower()
        if low in ("true", "false"):
            return low == "true"
        if tok[0] in "'\"" and tok[-1] == tok[0]:
            return tok[1:-1]
        return tok


def _split_args(text: str) -> list[str]:
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        out.append(cur)
    return out


def _parse_string(text: str, field: str) -> Dist:
    pct = _PCT.match(text)
    if pct:
        p = as_number(float(pct.group(1)), "a percentage", field) / 100.0
        if not 0 < p < 1:
            raise ConfigError(f"±{p * 100:g}% must be between 0 and 100 %", field=field)
        return _make("uniform", (1.0 - p, 1.0 + p), True, field)
    relative = False
    body = text.strip()
    if body.lower().startswith("scale:"):
        relative, body = True, body[len("scale:"):]
    m = _CALL.match(body)
    if not m:
        raise ConfigError(f"cannot read the distribution {text!r} (e.g. uniform(40, 120), normal(80, 10), "
                          "loguniform(1e2, 1e4), choice(1, 2), scale:uniform(0.7, 1.3), ±30%)", field=field)
    kind, args = m.group(1).lower(), [_parse_atom(a, field) for a in _split_args(m.group(2))]
    if kind == "scale":
        if relative:
            raise ConfigError(f"cannot read the distribution {text!r}", field=field)
        return _make("uniform", args, True, field)
    return _make(kind, args, relative, field)


def parse_dist(spec: Any, field: str = "vary") -> Dist:
    """A :class:`Dist` from an object, a string, a tuple ``(kind, *params)`` or a dict.

    Dict form: ``{"dist": "uniform", "low": .., "high": ..}``, ``{"dist": "normal", "mean": ..,
    "std": ..}``, ``{"dist": "choice", "values": [..]}``, with ``"scale": true`` for a factor on
    the nominal value. Errors are :class:`~cohydra.ConfigError` naming ``field``.
    """
    if isinstance(spec, Dist):
        return _make(spec.kind, spec.params, spec.relative, field)
    if isinstance(spec, str):
        return _parse_string(spec, field)
    if isinstance(spec, Mapping):
        d = dict(spec)
        kind = d.pop("dist", d.pop("kind", None))
        relative = bool(d.pop("scale", False))
        if kind is None:
            raise ConfigError("a distribution dict needs a 'dist' key", field=field)
        keys = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "std"),
                "choice": ("values",)}.get(str(kind).lower())
        if keys is None:
            return _make(str(kind), (), relative, field)
        if set(d) != set(keys):
            raise ConfigError(f"a {kind} distribution takes the keys {', '.join(keys)}, got {', '.join(sorted(d)) or 'none'}",
                              field=field)
        params = tuple(d["values"]) if kind == "choice" else tuple(d[k] for k in keys)
        return _make(str(kind), params, relative, field)
    if isinstance(spec, (tuple, list)) and spec and isinstance(spec[0], str):
        return _make(spec[0], tuple(spec[1:]), False, field)
    raise ConfigError(f"cannot read a distribution from {spec!r}", field=field)
