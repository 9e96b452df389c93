"""What Python checks of a scenario document (see :mod:`cohydra.scenario`): the top-level keys and
descriptive fields, the ``[plant]`` / ``controller.nominal`` references to configuration files, and the
free-form ``[expect]`` table.

The tables the core owns — ``[controller]``, ``[reference]``, ``[simulation]`` and the rig's ``[rig]`` —
are checked and normalized by the core in one call (``_core.validate_scenario``,
``cohydra_core::sim::scenario``; see :func:`cohydra.scenario_spec._core_tables`). Every check raises
:class:`~cohydra.errors.ConfigError` naming the dotted field (``controller.k_p``, ``plant.config``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from . import _native
from .errors import ConfigError

__all__ = ["TOP_KEYS", "TRACKING_TYPES", "PLANT_KINDS", "check_top", "check_plant", "check_config_ref", "json_text", "check_expect",
           "check_rig_loop", "plant_kind"]

#: Top-level keys of a scenario document; True marks the required ones.
TOP_KEYS: dict[str, bool] = {
    "id": True, "title": True, "chapter": False, "thesis_figures": False, "thesis_reports": False,
    "notes": False, "plant": False, "rig": False, "controller": True, "reference": True, "simulation": True,
    "expect": False,
}
#: Controllers that track a reference in object space and start at rest at its start point.
TRACKING_TYPES = ("tracking", "accel_feedback", "friction_tracking", "dsc")
#: Plant kinds: the planar benchmark (Ch. 2–7) and the single-axis rig (Ch. 8, :mod:`cohydra.rig`).
PLANT_KINDS = ("planar", "rig")


# --------------------------------------------------------------------------- primitive checks
def table(value: Any, field: str) -> dict[str, Any]:
    """A mapping with string keys, else ConfigError."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"must be a table, got {type(value).__name__}", field=field)
    for key in value:
        if not isinstance(key, str):
            raise ConfigError(f"keys must be strings, got {key!r}", field=field)
    return dict(value)


def known_keys(data: Mapping[str, Any], allowed: Mapping[str, Any] | tuple[str, ...], prefix: str) -> None:
    """Reject the first key of ``data`` that is not in ``allowed``."""
    for key in data:
        if key not in allowed:
            names = ", ".join(sorted(allowed))
            raise ConfigError(f"unknown field `{key}` (known: {names})", field=f"{prefix}{key}")


def number(value: Any, field: str, kind: str = "any") -> float:
    """A finite float; ``kind`` is ``"pos"`` (> 0), ``"nonneg"`` (≥ 0) or ``"any"``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"must be a number, got {value!r}", field=field)
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(f"must be finite, got {value!r}", field=field)
    if kind == "pos" and out <= 0.0:
        raise ConfigError(f"must be positive, got {value!r}", field=field)
    if kind == "nonneg" and out < 0.0:
        raise ConfigError(f"must be non-negative, got {value!r}", field=field)
    return out


def integer(value: Any, field: str, minimum: int = 1) -> int:
    """An integer ≥ ``minimum`` (floats with no fraction are accepted)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
        raise ConfigError(f"must be an integer, got {value!r}", field=field)
    if int(value) < minimum:
        raise ConfigError(f"must be at least {minimum}, got {value!r}", field=field)
    return int(value)


def string(value: Any, field: str, choices: tuple[str, ...] | None = None) -> str:
    """A string, optionally one of ``choices``."""
    if not isinstance(value, str):
        raise ConfigError(f"must be a string, got {value!r}", field=field)
    if choices is not None and value not in choices:
        raise ConfigError(f"unknown value {value!r} (use one of: {', '.join(choices)})", field=field)
    return value


def check_top(data: Mapping[str, Any]) -> dict[str, Any]:
    """Top-level keys and the descriptive fields."""
    data = table(data, "<root>")
    known_keys(data, TOP_KEYS, "")
    for key, required in TOP_KEYS.items():
        if required and key not in data:
            raise ConfigError("is required", field=key)
    out = dict(data)
    out["id"] = string(data["id"], "id")
    if not out["id"]:
        raise ConfigError("must not be empty", field="id")
    for key in ("title", "thesis_figures", "thesis_reports", "notes"):
        if key in data:
            out[key] = string(data[key], key)
    if "chapter" in data:
        out["chapter"] = integer(data["chapter"], "chapter", minimum=1)
    return out


def plant_kind(data: Any) -> str:
    """``plant.kind``: ``"planar"`` (default) or ``"rig"``."""
    if not isinstance(data, Mapping):
        return "planar"
    return string(data.get("kind", "planar"), "plant.kind", PLANT_KINDS)


def check_plant(data: Any) -> dict[str, Any]:
    """``[plant]``: ``config`` (shipped name or path) and ``changes`` (dotted path → value)."""
    data = table(data if data is not None else {}, "plant")
    if plant_kind(data) == "rig":
        raise ConfigError("a rig plant is checked by cohydra.rig", field="plant.kind")
    data.pop("kind", None)
    return check_config_ref(data, "plant")


def _plain(value: Any, field: str) -> Any:
    if isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return number(value, field)
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{field}[{k}]") for k, v in enumerate(value)]
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{field}.{k}") for k, v in table(value, field).items()}
    raise ConfigError(f"unsupported value {value!r}", field=field)


def check_expect(data: Any) -> dict[str, Any]:
    """``[expect]``: free-form numbers and strings that the thesis reports."""
    out: dict[str, Any] = _plain(table(data if data is not None else {}, "expect"), "expect")
    return out


def check_config_ref(value: Any, field: str) -> dict[str, Any]:
    """A configuration reference (``[plant]``, ``controller.nominal`` of a planar scenario): ``config``
    (shipped name or path, default ``magnum``) and ``changes`` (dotted path → value)."""
    value = table(value, field)
    known_keys(value, ("config", "changes"), field + ".")
    return {"config": string(value.get("config", "magnum"), field + ".config"),
            "changes": table(value.get("changes", {}), field + ".changes")}


def check_rig_loop(data: Any) -> dict[str, Any]:
    """The ``[rig]`` table (sensors, network; see :mod:`cohydra.rig`) with every default filled in, checked
    by the core (``RigLoopConfig``); errors name the field (``rig.sensors.pressure_noise``)."""
    data = table(data if data is not None else {}, "rig")
    out: dict[str, Any] = json.loads(_native.ext.validate_rig_loop(json.dumps(json_text(data))))
    return out


def json_text(value: Any) -> Any:
    """``value`` for JSON: numpy scalars and arrays as Python numbers and lists; a non-finite float becomes
    its text (``"inf"``), which the core rejects naming the field (``must be a finite number, got inf``);
    an integer beyond 64 bits becomes a float (or, beyond the float range, ``"inf"``), which the core
    rejects the same way, instead of a number that breaks the JSON reader or an OverflowError."""
    if isinstance(value, (np.generic, np.ndarray)):
        value = value.tolist()
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 2**64:
        try:
            value = float(value)
        except OverflowError:
            return "inf" if value > 0 else "-inf"
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, Mapping):
        return {k: json_text(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_text(v) for v in value]
    return value
