"""The :class:`Scenario` data model: loading, validation and overrides of a scenario table.

The TOML layout is documented in :mod:`cohydra.scenario`, which also holds :func:`cohydra.run`;
this module holds what a result needs to know about its scenario, without the runner.
"""

from __future__ import annotations

import functools
import json
import os
import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from . import _scenario_schema as schema
from . import _toml
from ._common import EqualByData, tree_copy
from ._native import pure
from .config import Config, _read_toml, available_configs, load_config, set_path
from .errors import ConfigError
from .plant import Plant

if TYPE_CHECKING:
    from .rig_config import RigConfig

__all__ = ["Scenario", "ScenarioSource", "list_scenarios", "load_scenario"]

ScenarioSource = Union[str, "os.PathLike[str]", Mapping[str, Any], "Scenario"]
_ID = re.compile(r"^[A-Za-z0-9_-]+$")
_SHIPPED_DIR = "scenarios"


def _natural(name: str) -> list[Any]:
    return [int(tok) if tok.isdigit() else tok for tok in re.split(r"(\d+)", name)]


def list_scenarios() -> list[str]:
    """Ids of the shipped scenarios (``R1``, ``R1t``, ``R2``, …), in natural order."""
    return list(_shipped_ids())


@functools.lru_cache(maxsize=1)
def _shipped_ids() -> tuple[str, ...]:
    # the shipped files are part of the installed package: listed once per process
    folder = resources.files("cohydra").joinpath(_SHIPPED_DIR)
    if not folder.is_dir():
        return ()
    return tuple(sorted((p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")), key=_natural))


def _config_from(spec: Mapping[str, Any], base_dir: Path | None, field: str) -> Config:
    """Load ``spec["config"]`` (name or path) and apply ``spec["changes"]``; errors name ``field``."""
    src = spec["config"]
    if base_dir is not None and src not in available_configs() and not Path(src).is_absolute():
        candidate = base_dir / src
        if candidate.is_file():
            src = str(candidate)
    key = _changes_key(spec["changes"]) if src in available_configs() else None
    try:
        if key is not None:  # a shipped configuration with these changes: built once (a Config is immutable)
            return _shipped_config(src, key)
        cfg = load_config(src)
    except ConfigError as err:
        if key is None:
            raise ConfigError(err.message, field=f"{field}.config") from None
        sub = f"{field}.changes" + (f".{err.field}" if err.field else "")
        raise ConfigError(err.message, field=sub) from None
    if not spec["changes"]:
        return cfg
    try:
        return cfg.with_changes(spec["changes"])
    except ConfigError as err:
        sub = f"{field}.changes" + (f".{err.field}" if err.field else "")
        raise ConfigError(err.message, field=sub) from None


def _changes_key(changes: Any) -> str | None:
    """``changes`` as a cache key (their order kept: they apply in order), None if not plain JSON."""
    try:
        return json.dumps(changes, allow_nan=True)
    except (TypeError, ValueError):
        return None


@functools.lru_cache(maxsize=64)
def _shipped_config(name: str, changes_json: str) -> Config:
    """The shipped configuration ``name`` with the changes of ``changes_json`` (a ConfigError is not cached)."""
    cfg = load_config(name)
    changes = json.loads(changes_json)
    return cfg.with_changes(changes) if changes else cfg


def _set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set (or, for ``None``, remove) a dotted path in nested dicts/lists."""
    for prefix in ("plant.changes.", "controller.nominal.changes."):
        if path.startswith(prefix):  # the rest is one key of a `changes` table (it has dots itself)
            node = data
            for key in prefix.strip(".").split("."):
                node = node.setdefault(key, {})
            key = path[len(prefix):]
            if value is None:
                node.pop(key, None)
            else:
                node[key] = value
            return
    set_path(data, path, value)


def _core_tables(top: Mapping[str, Any], plant: Mapping[str, Any], nominal: Any,
                 rig: bool) -> tuple[dict[str, Any], dict[str, Any]]:
    """The ``controller``, ``reference``, ``simulation`` (and ``rig``) tables, checked and normalized by the
    core in one call (``cohydra_core::sim::scenario``; defaults filled in, errors naming the field; each
    table keeps the order of its given keys, the defaults after them), and the controller document the
    core's factories read (without ``nominal``)."""
    keys = ("controller", "reference", "simulation") + (("rig",) if rig else ())
    doc = {k: top[k] for k in keys if k in top}
    if nominal is not None:
        doc["controller"] = {**doc["controller"], "nominal": nominal.to_dict()}
    out: dict[str, Any] = json.loads(pure("validate_scenario", json.dumps(schema.json_text(doc)), json.dumps(plant), rig))
    document: dict[str, Any] = out.pop("controller_document")
    for key, table in out.items():
        given = top.get(key)
        order = [k for k in given if k in table] if isinstance(given, Mapping) else []
        out[key] = {**{k: table[k] for k in order}, **{k: v for k, v in table.items() if k not in order}}
    return out, document


def _table(key: str, doc: str) -> Any:
    """A read-only property: a copy of the table ``key`` of the validated document."""
    def get(self: Scenario) -> dict[str, Any]:
        out: dict[str, Any] = tree_copy(self._data[key])
        return out

    get.__doc__ = doc
    return property(get)


class Scenario(EqualByData):
    """A validated scenario: plant, controller, reference, solver settings and expectations.

    Parameters
    ----------
    data:
        A mapping shaped like the TOML document (see the module docstring).
    source:
        Where it came from (shipped id or file path), for messages.
    base_dir:
        Folder against which a relative ``plant.config`` path is resolved.
    """

    def __init__(self, data: Mapping[str, Any], source: str | None = None, base_dir: Path | None = None) -> None:
        top = schema.check_top(data)
        self._source = source
        self._base_dir = base_dir
        if schema.plant_kind(top.get("plant")) == "rig":
            self._init_rig(top)
            return
        if "rig" in top:
            raise ConfigError('the [rig] table belongs to a rig scenario (plant.kind = "rig")', field="rig")
        plant = schema.check_plant(top.get("plant"))
        self._config: Config | RigConfig = _config_from(plant, base_dir, "plant")
        controller = schema.table(top["controller"], "controller")
        nominal = schema.check_config_ref(controller["nominal"], "controller.nominal") if "nominal" in controller else None
        self._nominal: Config | RigConfig | None = \
            _config_from(nominal, base_dir, "controller.nominal") if nominal is not None else None
        tables, self._document = _core_tables(top, self._config.to_dict(), self._nominal, rig=False)
        if nominal is not None:
            tables["controller"]["nominal"] = nominal
        self._data: dict[str, Any] = {
            **{k: top[k] for k in ("id", "title", "chapter", "thesis_figures", "thesis_reports", "notes") if k in top},
            "plant": plant, **tables, "expect": schema.check_expect(top.get("expect")),
        }

    def _init_rig(self, top: dict[str, Any]) -> None:
        """A rig scenario (``plant.kind = "rig"``, thesis Ch. 8; see :mod:`cohydra.rig`)."""
        from .rig_config import RigConfig

        raw = schema.table(top["plant"], "plant")
        fields = {k: v for k, v in raw.items() if k != "kind"}
        known_keys = ("name", "hydraulics", "actuators", "friction", "object")
        schema.known_keys(fields, known_keys, "plant.")
        self._config = RigConfig(fields)
        controller = schema.table(top["controller"], "controller")
        nominal = schema.table(controller["nominal"], "controller.nominal") if "nominal" in controller else None
        self._nominal = RigConfig({k: v for k, v in nominal.items() if k != "kind"}, field="controller.nominal") \
            if nominal is not None else None
        tables, self._document = _core_tables(top, self._config.to_dict(), self._nominal, rig=True)
        if self._nominal is not None:
            tables["controller"]["nominal"] = self._nominal.to_dict()
        self._data = {
            **{k: top[k] for k in ("id", "title", "chapter", "thesis_figures", "thesis_reports", "notes") if k in top},
            "plant": {"kind": "rig", **self._config.to_dict()},
            "rig": tables.pop("rig"), **tables, "expect": schema.check_expect(top.get("expect")),
        }

    # ------------------------------------------------------------------ loading

    @classmethod
    def load(cls, source: ScenarioSource) -> Scenario:
        """A shipped id (``"R1"``), a TOML path, a mapping or a Scenario (returned unchanged)."""
        if isinstance(source, Scenario):
            return source
        if isinstance(source, Mapping):
            return cls(source)
        if not isinstance(source, (str, os.PathLike)):
            raise ConfigError(f"cannot load a scenario from a {type(source).__name__}")
        text = os.fspath(source)
        if _ID.match(text) and text in _shipped_ids():
            return _shipped(text)
        path = Path(text)
        if not path.is_file():
            raise ConfigError(f"no scenario file {text!r}, and no shipped scenario of that name "
                              f"(shipped: {', '.join(list_scenarios())})")
        try:
            raw = _read_toml(path.read_text(encoding="utf-8"), str(path))
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"cannot read {path}: {exc}") from None
        return cls(raw, source=str(path), base_dir=path.parent)

    # ------------------------------------------------------------------ access

    @property
    def id(self) -> str:
        """Scenario id (``"R1"``)."""
        return str(self._data["id"])

    @property
    def title(self) -> str:
        """One-line title."""
        return str(self._data["title"])

    @property
    def chapter(self) -> int | None:
        """Thesis chapter, if given."""
        return self._data.get("chapter")

    @property
    def source(self) -> str | None:
        """Shipped id or file path it was loaded from."""
        return self._source

    controller = _table("controller", "The validated ``[controller]`` table (a copy).")
    reference = _table("reference", "The validated ``[reference]`` table (a copy).")
    simulation = _table("simulation", "The ``[simulation]`` table with defaults filled in (a copy).")
    expect = _table("expect", "The ``[expect]`` table (a copy).")

    @property
    def plant_kind(self) -> str:
        """``"planar"`` (the benchmark of Ch. 2–7) or ``"rig"`` (the test rig of Ch. 8)."""
        return "rig" if self._data["plant"].get("kind") == "rig" else "planar"

    @property
    def rig(self) -> dict[str, Any] | None:
        """The validated ``[rig]`` table (sensors, network_delay) of a rig scenario, else ``None``."""
        return tree_copy(self._data["rig"]) if "rig" in self._data else None

    @property
    def plant_config(self) -> Any:
        """The plant configuration: a :class:`~cohydra.Config` (``plant.config`` with ``plant.changes``
        applied), or for a rig scenario a :class:`cohydra.rig.RigConfig`."""
        return self._config

    @property
    def nominal_config(self) -> Any:
        """The controller's nominal configuration, or ``None`` (= the plant's)."""
        return self._nominal

    def to_dict(self) -> dict[str, Any]:
        """The validated scenario as nested dicts (defaults filled in); ``Scenario(d)`` rebuilds it."""
        return tree_copy(self._data)

    def with_changes(self, changes: Mapping[str, Any]) -> Scenario:
        """A new validated Scenario with dotted paths changed.

        ``{"controller.k_i": 0.5, "simulation.duration": 5.0, "plant.changes.object.mass": 90.0}``;
        below ``plant.changes.`` (and ``controller.nominal.changes.``) the rest of the path is one
        key of that table. A value of ``None`` removes the key (its default applies).
        """
        data = self.to_dict()
        for path, value in changes.items():
            _set_path(data, path, tree_copy(value))
        return Scenario(data, source=self._source, base_dir=self._base_dir)

    def with_overrides(self, changes: Mapping[str, Any], overrides: Mapping[str, Any]) -> Scenario:
        """:meth:`with_changes` of dotted ``changes`` and keyword ``overrides`` of :func:`cohydra.run`
        (``k_i=0.5``, ``dt=1e-4``, ``plant__changes__object__mass=90``); a bare keyword that is no field
        of the scenario's controller is reported as an unknown override naming the keyword."""
        paths = {_override_path(k, self): k for k in overrides}
        all_changes = {**changes, **{p: overrides[k] for p, k in paths.items()}}
        try:
            return self.with_changes(all_changes) if all_changes else self
        except ConfigError as err:
            key = paths.get(err.field or "")
            if key is not None and "__" not in key and "unknown field" in err.message:
                raise ConfigError(f"unknown override {key!r}: use a simulation or controller field, or a dotted "
                                  "path with `__` (e.g. plant__changes__object__mass)", field=key) from None
            raise

    def to_toml(self) -> str:
        """The validated scenario as TOML text."""
        return _toml.dumps(self._data, f"cohydra scenario {self.id} (validated, defaults filled in).")

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_toml` to ``path``; return it."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(self.to_toml(), encoding="utf-8")
        return target

    # ------------------------------------------------------------------ what the core reads

    def reference_start(self) -> list[float]:
        """The reference's start pose X^d(0) (m, m, rad)."""
        ref = self._data["reference"]
        return list({"step": lambda: ref["pose"], "steps": lambda: ref["poses"][0],
                     "ptp": lambda: ref["start"], "sine": lambda: ref["center"],
                     "travel": lambda: ref["start"]}[ref["type"]]())

    def targets(self) -> list[list[Any]]:
        """Step/steps reference as the regulating controllers' ``targets``: ``[[t_start, pose], …]``."""
        ref = self._data["reference"]
        if ref["type"] == "step":
            return [[0.0, list(ref["pose"])]]
        if ref["type"] == "steps":
            return [[float(t), list(p)] for t, p in zip(ref["times"], ref["poses"], strict=True)]
        raise ConfigError(f"a {ref['type']!r} reference has no step targets", field="reference.type")

    def controller_spec(self) -> dict[str, Any]:
        """The controller JSON document for ``_core.simulate`` (the core's, from the validation: the table
        with its reference as ``targets``, ``target`` or ``reference``), with the resolved nominal plant."""
        spec = tree_copy(self._document)
        if self._nominal is not None:
            spec["nominal"] = self._nominal.to_dict()
        return spec

    def options(self) -> dict[str, Any]:
        """The options JSON document for ``_core.simulate``."""
        sim = self.simulation
        opts = {k: sim[k] for k in ("duration", "period", "integrator", "record_every")}
        keys = ("dt",) if sim["integrator"] == "rk4" else ("rtol", "atol", "h_max", *STEP_LIMIT_KEYS)
        opts.update({k: sim[k] for k in keys if k in sim})
        if sim["mode"] != "sampled":  # sampled is the core's default (and all an older core knows)
            opts["mode"] = sim["mode"]
        if sim.get("xc_method", "euler") != "euler":
            opts["xc_method"] = sim["xc_method"]
        return opts

    def initial_state(self, plant: Plant) -> np.ndarray:
        """x0: the configured initial state (regulating/proportional) or rest at the reference start (tracking)."""
        if self._data["controller"]["type"] in schema.TRACKING_TYPES:
            return plant.static_state(self.reference_start(), on_ground=False)
        return plant.initial_state()

    def initial_config(self) -> Config | RigConfig:
        """The plant configuration whose own initial state is this scenario's x0 (:meth:`initial_state`):
        for a tracking controller, ``initial`` at rest at the reference start, off the ground, with no
        internal force; otherwise the plant configuration as it is. For a plant model that starts by
        itself (an exported FMU)."""
        if self._data["controller"]["type"] in schema.TRACKING_TYPES:
            return self._config.with_changes({"initial.pose": [float(v) for v in self.reference_start()],
                                              "initial.f_int": [0.0, 0.0, 0.0], "initial.settle_on_ground": False})
        return self._config

    def __repr__(self) -> str:
        ctrl = self._data["controller"]
        kind = ctrl["type"] + (f"/{ctrl['variant']}" if "variant" in ctrl else "")
        if self.plant_kind == "rig":
            kind += ", plant=rig"
        return (f"Scenario(id={self.id!r}, controller={kind}, reference={self._data['reference']['type']}, "
                f"duration={self._data['simulation']['duration']:g} s, mode={self._data['simulation']['mode']})")


#: The step-size guards of the adaptive integrators (dopri5, tsit5, rodas4: the core's ``StepLimits``), fields of
#: ``[simulation]``; both adaptive methods also take rtol, atol and h_max.
STEP_LIMIT_KEYS = ("max_steps", "max_steps_per_period", "h_min", "on_step_limit")


@functools.lru_cache(maxsize=None)
def _shipped(sid: str) -> Scenario:
    """The shipped scenario ``sid``, read and validated once per process (a Scenario is immutable: its
    accessors return copies, and changes make a new one), so that repeated runs of a shipped id do not
    parse and validate its file again."""
    res = resources.files("cohydra").joinpath(_SHIPPED_DIR, f"{sid}.toml")
    return Scenario(_read_toml(res.read_text(encoding="utf-8"), f"{sid}.toml"), source=sid)


def clear_caches() -> None:
    """Forget the shipped scenarios and configurations built so far (as in a fresh process)."""
    _shipped.cache_clear()
    _shipped_config.cache_clear()


def load_scenario(source: ScenarioSource) -> Scenario:
    """Same as :meth:`Scenario.load`."""
    return Scenario.load(source)


def _override_path(key: str, scenario: Scenario) -> str:
    """Map a keyword of :func:`run` to a dotted scenario path (any other bare keyword is a controller
    field, which the core checks: see :meth:`Scenario.with_overrides`)."""
    if "__" in key:
        return key.replace("__", ".")
    if key in ("integrator", "dt", "rtol", "atol", "h_max", *STEP_LIMIT_KEYS, "record_every"):
        return f"simulation.{key}"
    if scenario.plant_kind == "rig" and key in ("network_delay", "sensors"):
        return f"rig.{key}"
    return f"controller.{key}"
