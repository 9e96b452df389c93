"""Monte-Carlo studies: many seeded closed-loop runs of one scenario, in parallel.

``cohydra.montecarlo(scenario, samples=..., vary={...}, seed=..., workers=...)``
draws the varied fields of every sample, runs all samples in the Rust core on
a thread pool (the GIL released), folds each run into scalar metrics while it
runs (no trajectory is kept unless asked for) and returns a :class:`Study`
whose :attr:`Study.table` is a pandas DataFrame with one row per sample.

What varies (``vary``: field → distribution)
-------------------------------------------
Fields are dotted paths below the scenario (see :mod:`cohydra.scenario`):

* ``plant.<config field>``: the plant configuration, e.g. ``plant.object.mass``,
  ``plant.friction.k_damp``, ``plant.robots[0].alpha``; ``[*]`` stands for every
  index (``plant.robots[*].actuators[*].bulk_modulus``: one draw for all);
* ``controller.<field>`` (``controller.k_d``), ``reference.<field>``,
  ``simulation.<field>`` (``simulation.duration``).

The controller's model stays the scenario's *nominal* (unvaried) configuration:
a varied plant is the "true" plant that the controller does not know, which is
what a robustness study is about. (Fields below ``controller.nominal`` can be
varied explicitly.)

Distributions (objects, strings, tuples or dicts)::

    uniform(40, 120)            "uniform(40, 120)"      ("uniform", 40, 120)
    normal(80, 10)              "normal(80, 10)"        {"dist": "normal", "mean": 80, "std": 10}
    loguniform(1e2, 1e4)        "loguniform(1e2, 1e4)"
    choice(300, 700, 900)       "choice(300, 700, 900)"
    scale(uniform(0.7, 1.3))    "scale:uniform(0.7, 1.3)"   "±30%"   "scale(0.7, 1.3)"

A ``scale`` form multiplies the field's nominal value (every element of a
list, every index of a ``[*]`` path) by the drawn factor: ``"±30%"`` is
``scale(uniform(0.7, 1.3))``. An explicit table of cases (``cases=``: a
DataFrame, a list of dicts or a dict of lists, columns = fields) gives fixed
values per sample instead of (or besides) random draws.

Seeds and replay
----------------
Sample ``i`` has its own seed, derived from (study seed, i) by NumPy's
``SeedSequence``; its draws come from a generator started at that seed, in the
order of ``vary``. The table, and any single run, can therefore be reproduced:
:func:`replay` (``cohydra.replay(study, i)``) re-runs sample ``i`` with every
channel. The table does not depend on the number of workers or the backend
(except the wall-time columns).

Table
-----
``index``, ``seed``, one column per varied field (the drawn value; for a
``scale`` form, the factor, in a column ``scale:<field>``), ``status``
(``ok``; ``stopped``: the run ended early, e.g. a non-finite state or a
singular model; ``diverged``: the position error passed ``max_position_error``;
``failed``: the sample could not run, e.g. an invalid drawn value), ``reason``,
``stopped_at`` (s), and the metrics, named like the flattened
:attr:`SimResult.metrics <cohydra.SimResult.metrics>`: ``max_abs_error.{x,y,psi}``,
``rms_error.*``, ``final_abs_error.*`` (m, rad); ``error.max_position_error_mm``,
``error.rms_position_error_mm``, ``error.max_angle_error_mrad``,
``error.rms_angle_error_mrad``; ``steady_state.position_error_mm``,
``steady_state.angle_error_mrad``, ``steady_state.max_position_error_mm`` (last
10 % of the run); ``segments.<label>.{max,rms}_position_error_mm``,
``…{max,rms}_angle_error_mrad``, ``….steady_position_error_mm`` per reference
segment; ``steady_internal_force.{fx,fy,tau}`` and ``max_abs_internal_force.*``
(N, N m); ``final_lift.<i>``, ``steady_lift.<i>`` (N), ``lift_ratio``;
``peak_abs_u`` (V), ``saturation_time`` (s), ``saturation_fraction``; ``p_min``,
``p_max`` (Pa); ``steps_accepted``, ``steps_rejected``; ``wall_time`` (s),
``real_time_factor``. For a run that ended early the metrics cover what was
recorded; steady-state values of windows that did not finish are NaN.

Progress, interruption, backends
--------------------------------
A tqdm bar shows the finished samples and an ETA. Ctrl-C stops the study
cleanly: running samples are interrupted, finished rows are kept
(:attr:`Study.interrupted`). ``backend="dask"`` (or ``client=`` a
``distributed.Client``) sends chunks of sample indices to Dask workers, each of
which prepares its samples and runs the same Rust batch on its own threads.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import _scenario_schema as _schema
from ._metrics import reference_segments
from ._native import core
from .errors import ConfigError
from ._common import json_safe as _json_safe
from .result import SimResult
from .scenario import Scenario, ScenarioSource

__all__ = [
    "Dist", "uniform", "normal", "loguniform", "choice", "scale", "parse_dist",
    "Study", "montecarlo", "replay", "KEY_METRICS",
]

#: Metrics shown by default in :meth:`Study.plot` and :meth:`Study.summary`.
KEY_METRICS = (
    "error.max_position_error_mm",
    "error.rms_position_error_mm",
    "steady_state.position_error_mm",
    "steady_internal_force.tau",
    "peak_abs_u",
    "saturation_fraction",
)
_SECTIONS = ("plant", "controller", "reference", "simulation", "rig")
_WALL_COLUMNS = ("wall_time", "real_time_factor")
_MISSING = object()
_FIELD_PATH = re.compile(r"^[A-Za-z_]\w*(?:\[(?:\d+|\*)\])*(?:\.[A-Za-z_]\w*(?:\[(?:\d+|\*)\])*)*$")
_FIELD_TOKEN = re.compile(r"([A-Za-z_]\w*)|\[(\d+|\*)\]")

# --------------------------------------------------------------------------- distributions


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
        return _plain(self.params[int(rng.integers(len(self.params)))])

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
            spec["values"] = [_plain(v) for v in self.params]
        else:
            spec.update(dict(zip(names[self.kind], (float(p) for p in self.params), strict=True)))
        if self.relative:
            spec["scale"] = True
        return spec

    def __str__(self) -> str:
        inner = f"{self.kind}({', '.join(_fmt_value(p) for p in self.params)})"
        return f"scale:{inner}" if self.relative else inner


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    return v


def _fmt_value(v: Any) -> str:
    return json.dumps(v) if isinstance(v, str) else f"{v:g}" if isinstance(v, float) else str(v)


def _number(v: Any, what: str, field: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(float(v)):
        raise ConfigError(f"{what} must be a finite number, got {v!r}", field=field)
    return float(v)


def _make(kind: str, params: Sequence[Any], relative: bool, field: str) -> Dist:
    """Check the parameters of a distribution; errors name ``field``."""
    kind = str(kind).lower().replace("-", "").replace("_", "")
    if kind in ("uniform", "loguniform"):
        if len(params) != 2:
            raise ConfigError(f"{kind} takes 2 parameters (low, high), got {len(params)}", field=field)
        low, high = (_number(p, f"{kind} bound", field) for p in params)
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
        mean, std = (_number(p, "normal parameter", field) for p in params)
        if std < 0:
            raise ConfigError(f"normal: std must not be negative, got {std:g}", field=field)
        if relative and mean <= 0:
            raise ConfigError(f"a scale factor must be positive, got a mean of {mean:g}", field=field)
        return Dist(kind, (mean, std), relative)
    if kind == "choice":
        values = tuple(_plain(v) for v in params)
        if not values:
            raise ConfigError("choice needs at least one value", field=field)
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"choice values must be finite, got {v!r}", field=field)
            if relative:
                f = _number(v, "a scale factor", field)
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
        p = _number(float(pct.group(1)), "a percentage", field) / 100.0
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


# --------------------------------------------------------------------------- fields


def _expand(node: Any, tokens: list[Any], prefix: list[Any], field: str) -> list[tuple[list[Any], Any]]:
    """Concrete paths (tokens) and nominal values for a path with ``*`` indices; missing → _MISSING."""
    if not tokens:
        return [(prefix, copy.deepcopy(node))]
    tok, rest = tokens[0], tokens[1:]
    if tok == "*":
        if not isinstance(node, list) or not node:
            raise ConfigError("[*] needs a non-empty list here", field=field)
        out = []
        for i, child in enumerate(node):
            out += _expand(child, rest, prefix + [i], field)
        return out
    if isinstance(tok, int):
        if not isinstance(node, list) or not 0 <= tok < len(node):
            raise ConfigError(f"index {tok} out of range", field=field)
        return _expand(node[tok], rest, prefix + [tok], field)
    if not isinstance(node, Mapping) or tok not in node:
        if any(t == "*" for t in rest):
            raise ConfigError("no such field", field=field)
        return [(prefix + tokens, _MISSING)]
    return _expand(node[tok], rest, prefix + [tok], field)


def _fmt_tokens(tokens: list[Any]) -> str:
    out = ""
    for t in tokens:
        out += f"[{t}]" if isinstance(t, int) else ("." if out else "") + str(t)
    return out


@dataclass
class _Field:
    """A varied field: its name, distribution (None: from the cases table) and concrete targets."""

    name: str
    dist: Dist | None
    targets: list[tuple[str, Any]]  # (scenario change path, nominal value)

    @property
    def column(self) -> str:
        return f"scale:{self.name}" if self.dist is not None and self.dist.relative else self.name

    def changes(self, value: Any) -> dict[str, Any]:
        """Scenario changes for one drawn value."""
        out = {}
        for path, nominal in self.targets:
            if self.dist is not None and self.dist.relative:
                out[path] = _scaled(nominal, value)
            else:
                out[path] = value
        return out


def _scaled(nominal: Any, factor: float) -> Any:
    if isinstance(nominal, list):
        return [_scaled(v, factor) for v in nominal]
    return float(nominal) * float(factor)


_BRACES = re.compile(r"\{([^{}]*)\}")


def _resolve(name: str, base: Scenario, dist: Dist | None) -> _Field:
    """Map a field name to its scenario change paths; errors name the field.

    ``{a,b}`` in a name is a group: ``plant.friction.{f_st,f_sl}`` varies both with one draw.
    """
    if not isinstance(name, str) or not name:
        raise ConfigError(f"a varied field is a dotted path, got {name!r}", field=str(name))
    group = _BRACES.search(name)
    if group:
        parts = [p.strip() for p in group.group(1).split(",")]
        if len(parts) < 2 or not all(parts):
            raise ConfigError("a group {a,b,...} needs at least two names", field=name)
        targets: list[tuple[str, Any]] = []
        for part in parts:
            sub = name[:group.start()] + part + name[group.end():]
            try:
                targets += _resolve(sub, base, dist).targets
            except ConfigError as err:
                raise ConfigError(f"{err.message} (in {sub!r})", field=name) from None
        return _Field(name, dist, targets)
    section = re.split(r"[.\[]", name, maxsplit=1)[0]
    rest = name[len(section):].lstrip(".")
    if section not in _SECTIONS or not rest:
        raise ConfigError(f"unknown field {name!r}: a varied field starts with "
                          f"{', '.join(s + '.' for s in _SECTIONS)} (e.g. plant.object.mass, controller.k_d)",
                          field=name)
    if not _FIELD_PATH.match(rest):
        raise ConfigError(f"malformed field path {name!r}", field=name)
    tokens: list[Any] = [m.group(1) if m.group(1) else ("*" if m.group(2) == "*" else int(m.group(2)))
                         for m in _FIELD_TOKEN.finditer(rest)]
    rig = getattr(base, "plant_kind", "planar") == "rig"
    if section == "rig" and not rig:
        raise ConfigError(f"{name!r}: rig.* fields exist only in rig scenarios (plant.kind = \"rig\")", field=name)
    if section == "plant":
        if tokens[0] in ("config", "changes", "kind"):
            raise ConfigError("vary the plant through its configuration fields (plant.object.mass), "
                              "not plant.config / plant.changes / plant.kind", field=name)
        root: Any = base.plant_config.to_dict()
        found = _expand(root, tokens, [], name)
        # a rig scenario keeps its plant fields directly under [plant]
        targets = [(f"plant.{_fmt_tokens(p)}" if rig else f"plant.changes.{_fmt_tokens(p)}", nom) for p, nom in found]
    else:
        root = base.to_dict()[section]
        if section == "controller" and tokens[0] == "type":
            raise ConfigError("the controller type cannot be varied", field=name)
        found = _expand(root, tokens, [], name)
        targets = [(f"{section}.{_fmt_tokens(p)}", nom) for p, nom in found]
    for path, nominal in targets:
        if nominal is _MISSING:
            if section == "plant":
                raise ConfigError(f"unknown field {name!r}: the plant configuration has no such field", field=name)
            if dist is not None and dist.relative:
                raise ConfigError(f"{name!r} has no nominal value in the scenario to scale", field=name)
        elif dist is not None and dist.relative and not _numeric(nominal):
            raise ConfigError(f"a scale form needs a numeric nominal value, {name!r} is {nominal!r}", field=name)
    return _Field(name, dist, targets)


def _numeric(v: Any) -> bool:
    if isinstance(v, list):
        return bool(v) and all(_numeric(x) for x in v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


# --------------------------------------------------------------------------- study spec


def sample_seed(seed: int, index: int) -> int:
    """The seed of sample ``index`` of a study seeded with ``seed`` (NumPy SeedSequence)."""
    return int(np.random.SeedSequence(int(seed), spawn_key=(int(index),)).generate_state(1, np.uint64)[0])


def _planned_end(duration: float, period: float, record_every: int) -> float:
    """Time of the last record of a complete run (as the core computes it)."""
    x = duration / period
    n = max(int(math.floor(x)) + (1 if x - math.floor(x) >= 0.5 else 0), 1)
    return float((n // record_every) * record_every) * period


class _Spec:
    """Everything that fixes a study's samples: base scenario, fields, cases, seed, limits."""

    def __init__(self, scenario: Scenario, fields: list[_Field], cases: list[dict[str, Any]] | None,
                 seed: int, samples: int, max_position_error: float | None) -> None:
        self.scenario = scenario
        self.fields = fields
        self.cases = cases
        self.seed = seed
        self.samples = samples
        self.max_position_error = max_position_error
        # the controller's model: the unvaried plant (or the scenario's own nominal)
        data = scenario.to_dict()
        self._nominal_fixed = "nominal" in data["controller"] or any(
            t.startswith("controller.nominal") for f in fields for t, _ in f.targets)
        if not self._nominal_fixed:
            if getattr(scenario, "plant_kind", "planar") == "rig":  # the rig table without its kind
                data["controller"]["nominal"] = {k: copy.deepcopy(v) for k, v in data["plant"].items() if k != "kind"}
            else:
                data["controller"]["nominal"] = {"config": data["plant"]["config"],
                                                 "changes": copy.deepcopy(data["plant"]["changes"])}
        self.base = Scenario(data, source=scenario.source, base_dir=scenario._base_dir)

    # -- samples

    def params(self, index: int) -> dict[str, Any]:
        """Column values of sample ``index`` (cases first, then draws in the order of ``vary``)."""
        out: dict[str, Any] = {}
        rng = np.random.default_rng(sample_seed(self.seed, index))
        for f in self.fields:
            if f.dist is None:
                out[f.column] = _plain(self.cases[index][f.name])  # type: ignore[index]
            else:
                out[f.column] = f.dist.draw(rng)
        return out

    def scenario_for(self, index: int, params: Mapping[str, Any] | None = None) -> Scenario:
        """The validated scenario of sample ``index`` (raises ConfigError for an invalid draw)."""
        params = self.params(index) if params is None else params
        changes: dict[str, Any] = {}
        for f in self.fields:
            changes.update(f.changes(params[f.column]))
        try:
            return self.base.with_changes(changes)
        except ConfigError as err:
            raise ConfigError(f"sample {index}: {err.message}", field=err.field) from None

    def job(self, sc: Scenario) -> tuple[str, str, str, str]:
        """The four JSON documents of a sample for ``_core.BatchRun``."""
        sim = sc.simulation
        t_end = _planned_end(float(sim["duration"]), float(sim["period"]), int(sim["record_every"]))
        segs = [[a, b, label] for a, b, label in reference_segments(sc.reference, t_end)] \
            if sc.controller["type"] != "proportional" else []
        # as Scenario.initial_state: tracking-type controllers start at rest at the reference start
        tracking = getattr(_schema, "TRACKING_TYPES", ("tracking",))
        x0: Any = {"static": sc.reference_start(), "on_ground": False} \
            if sc.controller["type"] in tracking else "initial"
        extra = {"x0": x0, "segments": segs, "max_position_error": self.max_position_error}
        if getattr(sc, "plant_kind", "planar") == "rig":
            # the two-workstation loop with the sample's sensors and network, from the rig's rest state
            extra.update({"x0": "initial", "rig": sc.rig})
        return (sc.plant_config.to_json(), json.dumps(sc.controller_spec()), json.dumps(sc.options()),
                json.dumps(extra))

    # -- (de)serialization: what a Dask worker, a replay or Study.load needs

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario.to_dict(),
            "base_dir": None if self.scenario._base_dir is None else str(self.scenario._base_dir),
            "source": self.scenario.source,
            "vary": {f.name: f.dist.to_spec() for f in self.fields if f.dist is not None},
            "cases": self.cases,
            "seed": int(self.seed),
            "samples": int(self.samples),
            "max_position_error": self.max_position_error,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> _Spec:
        base_dir = None if d.get("base_dir") is None else Path(d["base_dir"])
        sc = Scenario(d["scenario"], source=d.get("source"), base_dir=base_dir)
        return _build_spec(sc, d.get("vary") or {}, d.get("cases"), int(d["seed"]), int(d["samples"]),
                           d.get("max_position_error"))


def _normalize_cases(cases: Any) -> list[dict[str, Any]]:
    if hasattr(cases, "to_dict") and hasattr(cases, "columns"):  # a DataFrame
        cases = cases.to_dict(orient="records")
    if isinstance(cases, Mapping):
        cols = {str(k): list(v) for k, v in cases.items()}
        lengths = {len(v) for v in cols.values()}
        if len(lengths) > 1:
            raise ConfigError("the columns of `cases` must have equal lengths", field="cases")
        n = lengths.pop() if lengths else 0
        cases = [{k: v[i] for k, v in cols.items()} for i in range(n)]
    if not isinstance(cases, Sequence) or not all(isinstance(r, Mapping) for r in cases):
        raise ConfigError("`cases` must be a DataFrame, a list of dicts or a dict of lists", field="cases")
    rows = [{str(k): _plain(v) for k, v in r.items()} for r in cases]
    if not rows:
        raise ConfigError("`cases` is empty", field="cases")
    keys = set(rows[0])
    for i, r in enumerate(rows):
        if set(r) != keys:
            raise ConfigError(f"case {i} has fields {sorted(r)}, case 0 has {sorted(keys)}", field="cases")
    return rows


def _build_spec(sc: Scenario, vary: Mapping[str, Any], cases: Any, seed: int, samples: int | None,
                max_position_error: float | None) -> _Spec:
    if not isinstance(vary, Mapping):
        raise ConfigError("`vary` must map field names to distributions", field="vary")
    fields: list[_Field] = []
    case_rows = None
    if cases is not None:
        case_rows = _normalize_cases(cases)
        for name in case_rows[0]:
            fields.append(_resolve(name, sc, None))
        if samples is None:
            samples = len(case_rows)
        elif samples != len(case_rows):
            raise ConfigError(f"samples ({samples}) differs from the number of cases ({len(case_rows)})",
                              field="samples")
    for name, spec in vary.items():
        if case_rows is not None and name in case_rows[0]:
            raise ConfigError("is both in `cases` and in `vary`", field=str(name))
        fields.append(_resolve(str(name), sc, parse_dist(spec, str(name))))
    if samples is None:
        raise ConfigError("give the number of samples (or a table of cases)", field="samples")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ConfigError(f"must be a positive integer, got {samples!r}", field="samples")
    if max_position_error is not None and not (_number(max_position_error, "max_position_error",
                                                       "max_position_error") > 0):
        raise ConfigError("must be positive (m)", field="max_position_error")
    spec = _Spec(sc, fields, case_rows, seed, int(samples), max_position_error)
    _check_support(spec)
    return spec


def _check_support(spec: _Spec) -> None:
    """Validate each distribution at its bounds/mean/choices (negative masses etc. fail here, naming the
    field). Explicit cases are not checked: an invalid case is a failed row, like an invalid draw."""
    for f in spec.fields:
        if f.dist is None:
            continue
        for v in f.dist.support():
            try:
                spec.base.with_changes(f.changes(v))
            except ConfigError as err:
                what = "the factor" if f.dist.relative else "the value"
                raise ConfigError(f"{what} {_fmt_value(v)} is invalid: {err}", field=f.name) from None


# --------------------------------------------------------------------------- execution


def _result_from(raw: Mapping[str, Any], sc: Scenario) -> SimResult:
    """A SimResult like :func:`cohydra.run` builds it, from a batch trace."""
    spec, opts = sc.controller_spec(), sc.options()
    ctrl_info = {k: v for k, v in spec.items() if k != "nominal"}
    if "nominal" in spec:
        ctrl_info["nominal"] = sc.nominal_config.name if sc.nominal_config is not None else None
    info = {"scenario": sc.to_dict(), "config": sc.plant_config.name, "controller": ctrl_info, "options": opts}
    return SimResult(dict(raw), sc.plant_config, info, scenario=sc)


def _rows(spec: _Spec, indices: Sequence[int], workers: int, traces: bool,
          on_progress: Callable[[int], None] | None) -> tuple[dict[int, dict[str, Any]], dict[int, Any], bool]:
    """Rows (by index) and raw traces of some samples of a study, run on the Rust batch.

    Samples are prepared (drawn, validated, serialized) here and queued one by one while the
    batch thread already runs the first ones; a sample that does not validate is a failed row.
    Ctrl-C (KeyboardInterrupt) cancels the batch and keeps what finished.
    """
    run = core().BatchRun(int(workers), bool(traces))
    params: dict[int, dict[str, Any]] = {}
    failed: dict[int, dict[str, Any]] = {}
    interrupted = False

    def report() -> None:
        if on_progress is not None:
            on_progress(run.done() + len(failed))

    try:
        for i in indices:
            p = spec.params(i)
            params[i] = p
            try:
                job = spec.job(spec.scenario_for(i, p))
            except ConfigError as err:
                failed[i] = {"status": "failed", "reason": str(err), "stopped_at": None, "metrics": {}}
                continue
            run.submit(i, *job)
            report()
        run.close()
        while not run.finished():
            time.sleep(0.05)
            report()
    except KeyboardInterrupt:
        run.cancel()
        interrupted = True
    results = run.join()
    report()
    rows: dict[int, dict[str, Any]] = dict(failed)
    raw_traces: dict[int, Any] = {}
    for i, res in results:
        if res.get("trace") is not None:
            raw_traces[i] = res.pop("trace")
        rows[i] = res
    out = {}
    for i in sorted(rows):
        res = rows[i]
        row = {"index": i, "seed": sample_seed(spec.seed, i), **params[i], "status": res["status"],
               "reason": res["reason"], "stopped_at": res["stopped_at"]}
        row.update(res["metrics"])
        out[i] = row
    return out, raw_traces, interrupted


def _dask_chunk(spec_json: str, indices: list[int], traces: bool) -> tuple[list[dict[str, Any]], dict[int, Any]]:
    """Run some samples on a Dask worker (with the worker's threads); returns rows and raw traces."""
    spec = _Spec.from_dict(json.loads(spec_json))
    threads = 0
    try:
        from distributed import get_worker

        threads = int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        pass
    rows, raw, _ = _rows(spec, indices, threads, traces, None)
    return [rows[i] for i in sorted(rows)], raw


def _run_dask(spec: _Spec, client: Any, traces: bool, chunk_size: int | None,
              on_progress: Callable[[int], None] | None) -> tuple[dict[int, dict[str, Any]], dict[int, Any], bool]:
    from distributed import as_completed

    n = spec.samples
    n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
    size = chunk_size or max(1, math.ceil(n / (4 * n_workers)))
    chunks = [list(range(a, min(a + size, n))) for a in range(0, n, size)]
    spec_json = json.dumps(spec.to_dict())
    futures = [client.submit(_dask_chunk, spec_json, c, traces, pure=False) for c in chunks]
    rows: dict[int, dict[str, Any]] = {}
    raw: dict[int, Any] = {}
    interrupted = False
    try:
        for fut in as_completed(futures):
            got, tr = fut.result()
            rows.update({r["index"]: r for r in got})
            raw.update(tr)
            if on_progress is not None:
                on_progress(len(rows))
    except KeyboardInterrupt:
        client.cancel(futures)
        interrupted = True
    return rows, raw, interrupted


def _table(rows: Mapping[int, Mapping[str, Any]], spec: _Spec) -> Any:
    import pandas as pd

    front = ["index", "seed"] + [f.column for f in spec.fields] + ["status", "reason", "stopped_at"]
    if not rows:
        return pd.DataFrame(columns=front)
    df = pd.DataFrame.from_records([rows[i] for i in sorted(rows)])
    metric_cols: list[str] = []
    for r in (rows[i] for i in sorted(rows)):
        for k in r:
            if k not in front and k not in metric_cols:
                metric_cols.append(k)
    df = df.reindex(columns=front + metric_cols)
    df["index"] = df["index"].astype("int64")
    df["seed"] = df["seed"].astype("uint64")
    df["stopped_at"] = df["stopped_at"].astype("float64")
    df["reason"] = df["reason"].astype("object").where(df["reason"].notna(), None)
    return df.reset_index(drop=True)


# --------------------------------------------------------------------------- study


class Study:
    """A finished (or interrupted) Monte-Carlo study.

    Attributes
    ----------
    table:
        pandas DataFrame, one row per finished sample (see the module docstring for the columns).
    traces:
        ``{index: SimResult}`` for the samples whose full trajectories were kept.
    scenario:
        The base (unvaried) :class:`~cohydra.Scenario`.
    seed, samples:
        The study seed and the number of samples asked for.
    interrupted:
        Whether Ctrl-C stopped it (the table then holds the samples that finished).
    """

    def __init__(self, spec: _Spec, table: Any, traces: Mapping[int, SimResult] | None = None,
                 interrupted: bool = False, wall_time: float | None = None, backend: str = "embedded") -> None:
        self._spec = spec
        self.table = table
        self.traces: dict[int, SimResult] = dict(traces or {})
        self.interrupted = bool(interrupted)
        self.wall_time = wall_time
        self.backend = backend

    @property
    def scenario(self) -> Scenario:
        """The base (unvaried) scenario."""
        return self._spec.scenario

    @property
    def seed(self) -> int:
        """The study seed."""
        return self._spec.seed

    @property
    def samples(self) -> int:
        """Number of samples asked for."""
        return self._spec.samples

    @property
    def vary(self) -> dict[str, str]:
        """The varied fields and their distributions (as strings; ``"cases"`` for table columns)."""
        return {f.name: (str(f.dist) if f.dist is not None else "cases") for f in self._spec.fields}

    @property
    def parameters(self) -> list[str]:
        """The table's parameter columns."""
        return [f.column for f in self._spec.fields]

    def scenario_for(self, index: int) -> Scenario:
        """The scenario of sample ``index`` (varied fields applied, the controller's model nominal)."""
        self._check_index(index)
        return self._spec.scenario_for(index)

    def replay(self, index: int, progress: bool = False) -> SimResult:
        """Re-run sample ``index`` with every channel (see :func:`replay`)."""
        from .scenario import run

        return run(self.scenario_for(index), progress=progress)

    def _check_index(self, index: int) -> None:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < self.samples:
            raise ConfigError(f"must be a sample index in [0, {self.samples})", field="index")

    def worst(self, k: int = 5, by: str = "error.max_position_error_mm") -> Any:
        """The ``k`` rows with the largest ``by`` (NaN last)."""
        if by not in self.table.columns:
            raise ConfigError(f"no column {by!r} in the table", field="by")
        return self.table.sort_values(by, ascending=False, na_position="last").head(k)

    def ok(self) -> Any:
        """The rows whose run completed."""
        return self.table[self.table["status"] == "ok"]

    def summary(self, metrics: Sequence[str] = KEY_METRICS) -> dict[str, Any]:
        """JSON-safe summary: counts per status, and quantiles of ``metrics`` over the completed runs."""
        t = self.table
        ok = self.ok()
        out: dict[str, Any] = {
            "scenario": self.scenario.id, "samples": self.samples, "finished": int(len(t)),
            "interrupted": self.interrupted, "seed": self.seed, "vary": self.vary, "backend": self.backend,
            "status": {str(k): int(v) for k, v in t["status"].value_counts().items()} if len(t) else {},
            "wall_time": self.wall_time,
            "runs_per_second": (len(t) / self.wall_time) if self.wall_time else None,
            "metrics": {},
        }
        reasons = t.loc[t["status"] != "ok", "reason"].dropna()
        out["reasons"] = {str(k): int(v) for k, v in reasons.value_counts().head(10).items()}
        for m in metrics:
            if m not in t.columns:
                continue
            v = ok[m].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if v.size == 0:
                continue
            q = np.quantile(v, [0.0, 0.05, 0.5, 0.95, 1.0])
            out["metrics"][m] = {"mean": float(np.mean(v)), "std": float(np.std(v)), "min": float(q[0]),
                                 "p05": float(q[1]), "median": float(q[2]), "p95": float(q[3]), "max": float(q[4])}
        return _json_safe(out)

    def plot(self, metrics: Sequence[str] = KEY_METRICS, scatter: Sequence[str] | None = None) -> Any:
        """Summary figure: histograms of ``metrics``, and ``scatter`` metrics against each varied parameter."""
        import matplotlib.pyplot as plt

        t = self.table
        ok = self.ok()
        metrics = [m for m in metrics if m in t.columns]
        scatter = list(scatter) if scatter is not None else metrics[:3]
        params = [p for p in self.parameters if p in t.columns and _is_numeric_col(t[p])]
        ncols = max(len(metrics), len(params), 1)
        nrows = 1 + (len(scatter) if params else 0)
        fig, axes = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 2.7 * nrows), squeeze=False)
        for ax in axes.ravel():
            ax.set_visible(False)
        for j, m in enumerate(metrics):
            ax = axes[0, j]
            ax.set_visible(True)
            v = ok[m].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                ax.hist(v, bins=min(40, max(5, int(np.sqrt(v.size)) + 1)), color="tab:blue", alpha=0.8)
            ax.set_xlabel(m, fontsize=8)
            ax.set_ylabel("runs", fontsize=8)
            ax.tick_params(labelsize=7)
        bad = t[t["status"] != "ok"]
        for i, m in enumerate(scatter if params else []):
            for j, p in enumerate(params):
                ax = axes[1 + i, j]
                ax.set_visible(True)
                ax.scatter(ok[p], ok[m], s=6, alpha=0.6, color="tab:blue", label="ok")
                if len(bad) and m in bad:
                    ymax = np.nanmax(ok[m].to_numpy(dtype=float)) if len(ok) else 1.0
                    ax.scatter(bad[p], np.full(len(bad), ymax), s=12, marker="x", color="tab:red",
                               label="not ok (at top)")
                ax.set_xlabel(p, fontsize=8)
                ax.set_ylabel(m, fontsize=8)
                ax.tick_params(labelsize=7)
        counts = ", ".join(f"{k} {v}" for k, v in (t["status"].value_counts().items() if len(t) else []))
        fig.suptitle(f"Monte-Carlo study of {self.scenario.id}: {len(t)} samples ({counts})", fontsize=10)
        fig.tight_layout()
        return fig

    def save(self, directory: str | os.PathLike[str], figure: bool = True) -> Path:
        """Write ``table.parquet``, ``study.json`` (what :meth:`load` and replays need), ``summary.json``,
        the figure ``summary.png`` and the traces kept (``traces/<index>/``); return the directory."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        self.table.to_parquet(out / "table.parquet", index=False)
        meta = {"spec": self._spec.to_dict(), "interrupted": self.interrupted, "wall_time": self.wall_time,
                "backend": self.backend, "traces": sorted(int(i) for i in self.traces)}
        (out / "study.json").write_text(json.dumps(_json_safe(meta), indent=1), encoding="utf-8")
        (out / "summary.json").write_text(json.dumps(self.summary(), indent=1), encoding="utf-8")
        if figure and len(self.table):
            import matplotlib.pyplot as plt

            fig = self.plot()
            fig.savefig(out / "summary.png", dpi=110)
            plt.close(fig)
        for i, res in self.traces.items():
            res.save(out / "traces" / str(i), figures=False)
        return out

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> Study:
        """Read a study written by :meth:`save` (table and spec; traces are not reloaded)."""
        import pandas as pd

        d = Path(directory)
        meta = json.loads((d / "study.json").read_text(encoding="utf-8"))
        spec = _Spec.from_dict(meta["spec"])
        return cls(spec, pd.read_parquet(d / "table.parquet"), interrupted=meta.get("interrupted", False),
                   wall_time=meta.get("wall_time"), backend=meta.get("backend", "embedded"))

    def __repr__(self) -> str:
        return (f"Study(scenario={self.scenario.id!r}, samples={self.samples}, finished={len(self.table)}, "
                f"seed={self.seed}, vary={self.vary})")


def _is_numeric_col(col: Any) -> bool:
    import pandas as pd

    return bool(pd.api.types.is_numeric_dtype(col)) and not pd.api.types.is_bool_dtype(col)


# --------------------------------------------------------------------------- entry points


def montecarlo(scenario: ScenarioSource, samples: int | None = None, vary: Mapping[str, Any] | None = None, *,
               cases: Any = None, seed: int | None = None, workers: int = 0, backend: str = "embedded",
               client: Any = None, chunk_size: int | None = None, traces: bool = False,
               keep_worst: int = 0, worst_by: str = "error.max_position_error_mm",
               max_position_error: float | None = None, progress: bool = True, **overrides: Any) -> Study:
    """Run a Monte-Carlo study of a scenario.

    Parameters
    ----------
    scenario:
        A shipped id (``"R5"``), a scenario TOML path, a mapping or a :class:`~cohydra.Scenario`.
    samples:
        Number of samples (default: the number of ``cases``).
    vary:
        ``{field: distribution}`` (module docstring): e.g. ``{"plant.object.mass": "uniform(40, 120)",
        "plant.robots[*].actuators[*].bulk_modulus": "±30%", "controller.k_d": normal(700, 50)}``.
    cases:
        Explicit values per sample (DataFrame, list of dicts or dict of lists; columns = fields).
    seed:
        Study seed (default: fresh entropy, recorded in :attr:`Study.seed`).
    workers:
        Threads of the embedded backend (0: one per core).
    backend, client:
        ``"embedded"`` (the in-process Rust thread pool) or ``"dask"``; passing a
        ``distributed.Client`` selects Dask. ``backend="dask"`` without a client uses
        ``distributed.get_client()`` (an existing client).
    chunk_size:
        Samples per Dask task (default: about four tasks per worker).
    traces:
        Keep every sample's full trajectory (:attr:`Study.traces`); memory grows with run length.
    keep_worst, worst_by:
        After the study, re-run the ``keep_worst`` samples with the largest ``worst_by`` with traces.
    max_position_error:
        Stop a run as ``diverged`` once its position error exceeds this (m).
    progress:
        Show a tqdm progress bar with an ETA.
    **overrides:
        Scenario overrides applied before the study, as for :func:`cohydra.run`
        (``duration=2.0``, ``mode="sampled"``, ``k_d=800``, ``plant__changes__object__mass=90``).

    Returns
    -------
    Study
        With :attr:`Study.table` (pandas DataFrame); ``Study.save(dir)`` writes Parquet, JSON and the figure.

    Raises
    ------
    ConfigError
        For an invalid scenario, an unknown field, a bad distribution or a value that is invalid
        at a distribution's bounds, naming the field. A sample that fails at run time never raises:
        it is a row with its status and reason.
    """
    from tqdm import tqdm

    from .scenario import run as _run_sc

    sc = _apply_overrides(Scenario.load(scenario), overrides)
    rig = getattr(sc, "plant_kind", "planar") == "rig"
    if seed is None:
        seed = int(np.random.SeedSequence().entropy) % (2**63)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"must be a non-negative integer, got {seed!r}", field="seed")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 0:
        raise ConfigError(f"must be a non-negative integer (0: one per core), got {workers!r}", field="workers")
    if isinstance(keep_worst, bool) or not isinstance(keep_worst, (int, np.integer)) or keep_worst < 0:
        raise ConfigError(f"must be a non-negative integer, got {keep_worst!r}", field="keep_worst")
    if client is not None:
        backend = "dask"
    if backend not in ("embedded", "dask"):
        raise ConfigError(f"unknown backend {backend!r} (embedded, dask)", field="backend")
    spec = _build_spec(sc, vary or {}, cases, int(seed), samples, max_position_error)
    bar = tqdm(total=spec.samples, disable=not progress, unit="run", desc=f"montecarlo {sc.id}", smoothing=0.1)

    def on_progress(done: int) -> None:
        bar.update(max(0, min(done, bar.total) - bar.n))

    start = time.perf_counter()
    try:
        if backend == "dask":
            if client is None:
                from distributed import get_client

                client = get_client()
            rows, raw, interrupted = _run_dask(spec, client, traces and not rig, chunk_size, on_progress)
        else:
            rows, raw, interrupted = _rows(spec, range(spec.samples), int(workers), traces and not rig, on_progress)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    table = _table(rows, spec)
    kept = {i: _result_from(r, spec.scenario_for(i)) for i, r in raw.items()}
    if rig and traces:  # rig traces: the samples re-run with every channel (the batch keeps metrics only)
        kept = {int(i): _run_sc(spec.scenario_for(int(i)), progress=False) for i in table["index"]}
    study = Study(spec, table, kept, interrupted, wall, backend)
    if keep_worst and not interrupted and len(table):
        worst = [int(i) for i in study.worst(keep_worst, worst_by)["index"] if int(i) not in kept]
        if worst and rig:
            study.traces.update({i: _run_sc(spec.scenario_for(i), progress=False) for i in worst})
        elif worst:
            _, raw_w, _ = _rows(spec, worst, int(workers), True, None)
            study.traces.update({i: _result_from(r, spec.scenario_for(i)) for i, r in raw_w.items()})
    if interrupted:
        import warnings

        warnings.warn(f"montecarlo interrupted: {len(table)} of {spec.samples} samples finished", stacklevel=2)
    return study


def _apply_overrides(sc: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    if not overrides:
        return sc
    from .scenario import _override_path

    changes = {}
    for k, v in overrides.items():
        changes[f"simulation.{k}" if k in ("mode", "period", "duration") else _override_path(k, sc)] = v
    return sc.with_changes(changes)


def replay(study: Study, index: int, progress: bool = False) -> SimResult:
    """Re-run sample ``index`` of ``study`` and return its full :class:`~cohydra.SimResult`.

    The sample's scenario is rebuilt from the study seed and the index, so the run is the one
    whose metrics are in ``study.table`` (the controller's model is the nominal configuration).
    Raises :class:`~cohydra.SimulationError` if that run cannot start, like :func:`cohydra.run`.
    """
    if not isinstance(study, Study):
        raise ConfigError(f"replay needs a Study, got {type(study).__name__}", field="study")
    return study.replay(index, progress=progress)

