"""The plan of a Monte-Carlo study (:class:`Spec`): base scenario, varied fields, cases, seed and limits;
each sample's parameters, scenario and batch job, and the (de)serialization a Dask worker, a replay or
``Study.load`` needs (:func:`build_spec` validates a study's arguments into one)."""

from __future__ import annotations

import copy
import functools
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .. import _scenario_schema as _schema
from ..errors import ConfigError
from ..scenario import Scenario
from .distributions import as_number, fmt_value, parse_dist, plain
from .fields import Field, field_tokens, resolve_field
from .template import Job, JobTemplate

__all__ = ["Spec", "build_spec", "sample_seed"]


_BASE = object()


def _leaf(docs: list[Any], leaf: tuple[int, tuple[Any, ...]]) -> Any:
    """The value at ``leaf`` of parsed job documents (None where the path does not exist)."""
    node: Any = docs[leaf[0]]
    for key in leaf[1]:
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def sample_seed(seed: int, index: int) -> int:
    """The seed of sample ``index`` of a study seeded with ``seed`` (NumPy SeedSequence)."""
    return _sample_seed(int(seed), int(index))


@functools.lru_cache(maxsize=4096)
def _sample_seed(seed: int, index: int) -> int:
    # a sample's seed is asked for twice, when its parameters are drawn and when its row is written
    # (the samples in flight in between are far fewer than the cache holds); 12 µs each without it
    return int(np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(1, np.uint64)[0])


class Spec:
    """Everything that fixes a study's samples: base scenario, fields, cases, seed, limits."""

    def __init__(self, scenario: Scenario, fields: list[Field], cases: list[dict[str, Any]] | None,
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
        self._template: JobTemplate | None | Literal[False] = False  # False: not built yet

    # -- samples

    def params(self, index: int) -> dict[str, Any]:
        """Column values of sample ``index`` (cases first, then draws in the order of ``vary``)."""
        out: dict[str, Any] = {}
        rng = np.random.default_rng(sample_seed(self.seed, index))
        for f in self.fields:
            if f.dist is None:
                out[f.column] = plain(self.cases[index][f.name])  # type: ignore[index]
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

    def sample_job(self, index: int, params: Mapping[str, Any]) -> Job:
        """The batch job of sample ``index`` with column values ``params``: from the study's
        :class:`~.template.JobTemplate` where it applies, else through :meth:`scenario_for` (raises
        ConfigError for an invalid draw; with the template the core finds it and the sample fails there)."""
        template = self.job_template()
        if template is not None:
            values: list[Any] = []
            for f in self.fields:
                changes = f.changes(params[f.column])
                values += [changes[path] for path, _ in f.targets]
            job = template.job(values)
            if job is not None:
                return job
        return self.job(self.scenario_for(index, params))

    def job_template(self) -> JobTemplate | None:
        """The template of this study's jobs (built on first use), or None where it does not apply: a
        rig scenario, a field outside the plant configuration, or probes that change more than the
        fields' own leaves."""
        if self._template is False:
            self._template = self._build_template()
        return self._template

    def _build_template(self) -> JobTemplate | None:
        prefix = "plant.changes."
        paths = [path for f in self.fields for path, _ in f.targets]
        if getattr(self.base, "plant_kind", "planar") == "rig" or not all(p.startswith(prefix) for p in paths):
            return None
        leaves = [(0, tuple(field_tokens(p[len(prefix):]))) for p in paths]
        probes: list[tuple[dict[str, Any], list[Any]]] = []
        for f in self.fields:
            values = f.dist.support() if f.dist is not None else [c[f.name] for c in (self.cases or [])[:4]]
            for v in values:
                # one field at a time, the others at their base values
                changes = f.changes(v)
                probes.append((changes, [changes.get(p, _BASE) for p in paths]))

        base_docs = [json.loads(d) for d in self.job(self.base)]
        flat_base = {leaf: _leaf(base_docs, leaf) for leaf in leaves}
        full = [(ch, [flat_base[leaf] if v is _BASE else v for v, leaf in zip(vals, leaves)]) for ch, vals in probes]

        def job_of(changes: dict[str, Any]) -> list[Any] | None:
            try:
                return [json.loads(d) for d in self.job(self.base.with_changes(changes))]
            except ConfigError:
                return None

        return JobTemplate.build(base_docs, leaves, full, job_of)

    def job(self, sc: Scenario) -> tuple[str, str, str, str]:
        """The four JSON documents of a sample for ``_core.BatchRun``."""
        # the core takes the reporting segments from the reference (none for the P baseline's target step)
        reference = sc.reference if sc.controller["type"] != "proportional" else None
        # as Scenario.initial_state: tracking-type controllers start at rest at the reference start
        tracking = getattr(_schema, "TRACKING_TYPES", ("tracking",))
        x0: Any = {"static": sc.reference_start(), "on_ground": False} \
            if sc.controller["type"] in tracking else "initial"
        extra = {"x0": x0, "reference": reference, "max_position_error": self.max_position_error}
        if getattr(sc, "plant_kind", "planar") == "rig":
            # the two-workstation loop with the sample's sensors and network, from the rig's rest state
            extra.update({"x0": "initial", "rig": sc.rig})
        return (sc.plant_config.to_json(), json.dumps(sc.controller_spec()), json.dumps(sc.options()),
                json.dumps(extra))

    # -- (de)serialization: what a Dask worker, a replay or Study.load needs

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: what a Dask worker, a replay or ``Study.load`` needs."""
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
    def from_dict(cls, d: Mapping[str, Any]) -> Spec:
        """The spec of :meth:`to_dict`'s output."""
        base_dir = None if d.get("base_dir") is None else Path(d["base_dir"])
        sc = Scenario(d["scenario"], source=d.get("source"), base_dir=base_dir)
        return build_spec(sc, d.get("vary") or {}, d.get("cases"), int(d["seed"]), int(d["samples"]),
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
    rows = [{str(k): plain(v) for k, v in r.items()} for r in cases]
    if not rows:
        raise ConfigError("`cases` is empty", field="cases")
    keys = set(rows[0])
    for i, r in enumerate(rows):
        if set(r) != keys:
            raise ConfigError(f"case {i} has fields {sorted(r)}, case 0 has {sorted(keys)}", field="cases")
    return rows


def build_spec(sc: Scenario, vary: Mapping[str, Any], cases: Any, seed: int, samples: int | None,
                max_position_error: float | None) -> Spec:
    """Validate a study's arguments into its :class:`Spec` (errors name the field)."""
    if not isinstance(vary, Mapping):
        raise ConfigError("`vary` must map field names to distributions", field="vary")
    fields: list[Field] = []
    case_rows = None
    if cases is not None:
        case_rows = _normalize_cases(cases)
        for name in case_rows[0]:
            fields.append(resolve_field(name, sc, None))
        if samples is None:
            samples = len(case_rows)
        elif samples != len(case_rows):
            raise ConfigError(f"samples ({samples}) differs from the number of cases ({len(case_rows)})",
                              field="samples")
    for name, spec in vary.items():
        if case_rows is not None and name in case_rows[0]:
            raise ConfigError("is both in `cases` and in `vary`", field=str(name))
        fields.append(resolve_field(str(name), sc, parse_dist(spec, str(name))))
    if samples is None:
        raise ConfigError("give the number of samples (or a table of cases)", field="samples")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ConfigError(f"must be a positive integer, got {samples!r}", field="samples")
    if max_position_error is not None and not (as_number(max_position_error, "max_position_error",
                                                       "max_position_error") > 0):
        raise ConfigError("must be positive (m)", field="max_position_error")
    spec = Spec(sc, fields, case_rows, seed, int(samples), max_position_error)
    _check_support(spec)
    return spec


def _check_support(spec: Spec) -> None:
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
                raise ConfigError(f"{what} {fmt_value(v)} is invalid: {err}", field=f.name) from None


# --------------------------------------------------------------------------- execution
