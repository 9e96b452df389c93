"""A small TOML writer for cohydra's configuration schema.

It covers what the configuration files use: tables, arrays of tables
(``[[robots]]``, ``[[robots.actuators]]``), nested inline arrays (such as
``joint_range_deg``), floats (including ``nan``/``inf``), integers, booleans and
strings. ``None`` values are left out, so that the reader applies the default.
The output is read back by :mod:`tomllib` into the same data.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["dumps"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_SHORT_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _string(text: str) -> str:
    """Render a TOML basic string with every required escape."""
    out = []
    for ch in text:
        if ch in _SHORT_ESCAPES:
            out.append(_SHORT_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _key(key: str) -> str:
    """Render a key, bare when possible."""
    if not isinstance(key, str):
        raise TypeError(f"TOML keys must be strings, got {key!r}")
    return key if _BARE_KEY.match(key) else _string(key)


def _float(value: float) -> str:
    """Render a float so that it reads back exactly."""
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    text = repr(float(value))
    if not any(c in text for c in ".eE"):
        text += ".0"
    return text


def _value(value: Any) -> str:
    """Render an inline value (scalar, inline array or inline table)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, Mapping):
        items = [f"{_key(k)} = {_value(v)}" for k, v in value.items() if v is not None]
        return "{ " + ", ".join(items) + " }" if items else "{}"
    if isinstance(value, Sequence):
        if any(v is None for v in value):
            raise ValueError("TOML arrays cannot hold null values")
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise TypeError(f"cannot write a value of type {type(value).__name__} to TOML")


def _is_table_array(value: Any) -> bool:
    """Whether a value is written as an array of tables (``[[name]]``)."""
    return (
        isinstance(value, Sequence)
        and not isinstance(value, str)
        and len(value) > 0
        and all(isinstance(v, Mapping) for v in value)
    )


def _emit(lines: list[str], path: list[str], table: Mapping[str, Any], header: str | None) -> None:
    """Append one table: its header, its plain values, then its sub-tables."""
    if header is not None:
        if lines:
            lines.append("")
        lines.append(header)
    for key, val in table.items():
        if val is None or isinstance(val, Mapping) or _is_table_array(val):
            continue
        lines.append(f"{_key(key)} = {_value(val)}")
    for key, val in table.items():
        sub = path + [_key(key)]
        name = ".".join(sub)
        if isinstance(val, Mapping):
            _emit(lines, sub, val, f"[{name}]")
        elif _is_table_array(val):
            for item in val:
                _emit(lines, sub, item, f"[[{name}]]")


def dumps(data: Mapping[str, Any], header_comment: str | None = None) -> str:
    """Serialize a configuration mapping to TOML text.

    Parameters
    ----------
    data:
        Nested mappings and sequences of plain Python values.
    header_comment:
        Optional text written as ``#`` comment lines at the top.
    """
    lines: list[str] = []
    if header_comment:
        lines.extend("# " + line if line else "#" for line in header_comment.splitlines())
    _emit(lines, [], data, None)
    return "\n".join(lines) + "\n"
