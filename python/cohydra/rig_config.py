"""The rig's configuration (thesis Ch. 8, SPEC §5): :class:`RigConfig`, its defaults and nominal values.

The validated, normalized rig configuration is the rig's counterpart of :class:`cohydra.Config`
(item access by dotted path, :meth:`~RigConfig.with_changes`, :meth:`~RigConfig.save`); the core
validates it and fills its defaults (``_core.rig_config_normalized``). See :mod:`cohydra.rig`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import _toml
from ._native import lugre_stribeck, pure
from ._scenario_schema import json_text
from .config import _Dotted, format_path, parse_path
from .errors import ConfigError

__all__ = ["RigConfig", "START_TRANSIENT", "default_rig_config",
           "is_rig_config_file", "load_rig_config", "nominal_values", "stribeck"]

#: Samples after which the rig's errors are reported as ``error_after_start`` (s).
START_TRANSIENT = 0.5


# --------------------------------------------------------------------------- configuration


def _merge(base: Any, over: Any) -> Any:
    """``over`` laid over ``base``: tables key by key, lists of tables element by element."""
    if isinstance(base, dict) and isinstance(over, Mapping):
        out = dict(base)
        for k, v in over.items():
            out[k] = _merge(base[k], v) if k in base else v
        return out
    if isinstance(base, list) and isinstance(over, (list, tuple)) and len(base) == len(over) \
            and all(isinstance(b, dict) for b in base):
        return [_merge(b, o) for b, o in zip(base, over, strict=True)]
    return over


def default_rig_config() -> dict[str, Any]:
    """The core's default rig (SPEC §5) as nested dicts."""
    out: dict[str, Any] = json.loads(pure("rig_config_normalized", "{}"))
    return out


def _normalize(data: Mapping[str, Any], prefix: str = "plant") -> dict[str, Any]:
    """Fill defaults (partial tables are laid over the default rig) and validate in the core."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"must be a table, got {type(data).__name__}", field=prefix)
    merged = _merge(default_rig_config(), dict(data))
    acts = merged.get("actuators")
    if isinstance(acts, list) and len(acts) != 2:
        raise ConfigError(f"the rig has 2 actuators, got {len(acts)}", field=f"{prefix}.actuators")
    try:
        text = pure("rig_config_normalized", json.dumps(json_text(merged)))
    except ConfigError as err:
        field = err.field or prefix
        if prefix != "plant" and field.startswith("plant"):
            field = prefix + field[len("plant"):]
        raise ConfigError(err.message, field=field) from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc), field=prefix) from None
    out: dict[str, Any] = json.loads(text)
    return out


class RigConfig(_Dotted):
    """A validated, normalized rig configuration (``[plant]`` of a rig scenario without ``kind``).

    Fields (SI units; defaults of SPEC §5): ``name``; ``hydraulics`` (supply_pressure,
    return_pressure, u_max, bulk_modulus, line_volume, valve_lag, supply_ripple,
    supply_ripple_hz, supply_droop, supply_tau); ``actuators`` (2 × stroke, area,
    rated_flow_lpm, rise_time, moving_mass, direction, x0); ``friction`` (LuGre sigma0,
    sigma1, sigma2, f_st, f_sl, v_s); ``object`` (mass_1, mass_2, stiffness, damping,
    rigid, f_int0). Partial tables are laid over the defaults.
    """

    kind = "rig"
    __slots__ = ("_data", "_source")

    def __init__(self, data: Mapping[str, Any] | None = None, source: str | None = None, field: str = "plant") -> None:
        self._data = _normalize(data or {}, field)
        self._source = source

    @property
    def name(self) -> str:
        """The ``name`` field."""
        return str(self._data.get("name") or "rig")

    @property
    def source(self) -> str | None:
        """Where it came from, if known."""
        return self._source

    @property
    def n_cylinders(self) -> int:
        """Number of cylinders (2)."""
        return 2

    @property
    def n_robots(self) -> int:
        """Number of "robots" (one cylinder each: 2)."""
        return 2

    def with_changes(self, changes: Mapping[str, Any]) -> RigConfig:
        """A new RigConfig with dotted paths changed (``"hydraulics.valve_lag"``, ``"actuators[0].x0"``)."""
        data = self.to_dict()
        for path, value in changes.items():
            tokens = parse_path(path)
            node: Any = data
            for depth, tok in enumerate(tokens[:-1]):
                try:
                    node = node[tok]
                except (KeyError, IndexError, TypeError):
                    raise ConfigError("no such field", field="plant." + format_path(tokens[: depth + 1])) from None
            last = tokens[-1]
            if isinstance(last, int):
                if not isinstance(node, list) or not 0 <= last < len(node):
                    raise ConfigError("index out of range", field="plant." + path)
                node[last] = value
            elif value is None:
                node.pop(last, None)
            else:
                node[last] = value
        return RigConfig(data, self._source)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the normalized configuration as TOML (``kind = "rig"`` first); return the path."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        header = f"cohydra rig configuration {self.name!r} (thesis Ch. 8; normalized, defaults filled in). SI units."
        target.write_text(_toml.dumps({"kind": "rig", **self._data}, header), encoding="utf-8")
        return target

    def __repr__(self) -> str:
        h, o = self._data["hydraulics"], self._data["object"]
        return (f"RigConfig(name={self.name!r}, supply={h['supply_pressure'] / 1e6:g} MPa, "
                f"droop={h['supply_droop']:g}, ripple={h['supply_ripple']:g}, valve_lag={h['valve_lag']}, "
                f"object={o['mass_1'] + o['mass_2']:g} kg, rigid={o['rigid']})")


def load_rig_config(source: str | os.PathLike[str] | Mapping[str, Any]) -> RigConfig:
    """A rig configuration from a mapping or a TOML file written by :meth:`RigConfig.save`."""
    if isinstance(source, Mapping):
        data = dict(source)
        label = None
    else:
        from .config import _read_toml

        path = Path(source)
        data = _read_toml(path.read_text(encoding="utf-8"), str(path))
        label = str(path)
    data.pop("kind", None)
    return RigConfig(data, label)


def is_rig_config_file(path: str | os.PathLike[str]) -> bool:
    """Whether a saved ``config.toml`` holds a rig configuration."""
    import tomllib

    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8")).get("kind") == "rig"
    except (OSError, ValueError):
        return False


def stribeck(fr: Mapping[str, Any], v: np.ndarray) -> np.ndarray:
    """s(ẋ) = F_sl + (F_st − F_sl) exp(−(ẋ/ẋ_s)²) (N) of a rig friction table (2.33a)."""
    return lugre_stribeck(fr, v)


def nominal_values(cfg: RigConfig) -> dict[str, np.ndarray]:
    """The nominal parameters the DSC adapts, from a rig configuration.

    ``theta`` = (m_rod1, m_rod2, m_o, σ12, σ12) (σ12 = σ1 + σ2 per cylinder), ``phi`` (2, 2) =
    (β K K_sp, β) per cylinder (K = rated flow / √(10.5 MPa), K_sp = 1/u_max), ``sigma0``, ``sigma1`` (2).
    """
    d = cfg.to_dict()
    acts, fr, h = d["actuators"], d["friction"], d["hydraulics"]
    s12 = float(fr["sigma1"]) + float(fr["sigma2"])
    theta = [acts[0]["moving_mass"], acts[1]["moving_mass"], d["object"]["mass_1"] + d["object"]["mass_2"], s12, s12]
    phi = [[h["bulk_modulus"] * a["rated_flow_lpm"] / 60000.0 / np.sqrt(10.5e6) / h["u_max"], h["bulk_modulus"]]
           for a in acts]
    return {"theta": np.asarray(theta, float), "phi": np.asarray(phi, float),
            "sigma0": np.full(2, float(fr["sigma0"])), "sigma1": np.full(2, float(fr["sigma1"]))}
