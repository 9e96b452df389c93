"""Fuzzing of the scenario tables at the boundary: every numeric leaf of the `[controller]`,
`[reference]` and `[rig]` tables of a representative set of shipped scenarios is set, one at a time,
to NaN, ±inf, 0, a negative value, 1e300, a string and a list (a list leaf also gets a wrong
length). Each case must end in a `ConfigError` naming the mutated field (or a documented dependent
field, `DEPENDENT`), or in a run whose recorded channels are all finite — never a
`SimulationError` at t = 0, a panic or another exception (a `SimulationError` later in the run, an
admissible but unstable tuning, is allowed; none occurs in the enumeration). A hypothesis test mutates random
combinations of two or three leaves with random floats.

Runs are 0.05 s of simulated time with at most 300 integrator steps per controller period.
The scenarios (`SCENARIOS`) cover every controller type (with the variants of `regulating`) and
every reference type: R1 (regulating payload, step), R3 (payload with a late K_I, steps), R4
(regulating general), R6 (tracking, sine), R9b (tracking with force feedback, ptp), R12 (friction
tracking, sine), R13 (DSC, ptp), R16 (rig DSC, travel), R17 (rig P), demo (planar P, sampled), and
two variants (`VARIANTS`): R10 with controller 6.1 (no shipped scenario has one) and R12 with the
tanh form of |ẋ_r|."""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cohydra
from cohydra import ConfigError, SimulationError

TABLES = ("controller", "reference", "rig")
SHORT = {"duration": 0.05, "max_steps_per_period": 300}
# variants of shipped scenarios for what none of them has: controller 6.1 (with its z_hat0) and
# the tanh form of |ẋ_r| (its eps and k_ds)
VARIANTS: dict[str, dict[str, Any]] = {
    "R10:accel_feedback": {"type": "accel_feedback", "k_int": 0.0, "friction_hat0_scale": 1.5, "lambda": [50.0],
                           "k_d": [700.0], "z_hat0": [0.0]},
    "R12:tanh": {"abs_form": {"type": "tanh", "eps": 1e-3, "k_ds": 100.0}},
}
SCENARIOS = ["R1", "R3", "R4", "R6", "R9b", "R12", "R13", "R16", "R17", "demo", *VARIANTS]

# A mutated field whose error names another one by design: the bound lists a scale makes
# (`theta_hat0_scale_*` put θ̂(0) outside the default bounds, named at `controller.theta_lower[k]`),
# the lists that must match in length, the target poses a regulating controller takes from its
# reference (`controller.targets[k]`), and the reference's start, which sets the initial state.
DEPENDENT: list[tuple[str, tuple[str, ...]]] = [
    (r"controller\.(theta_hat0_scale_\w+|friction_hat0_scale|phi_hat0_scale|bound_\w+_scale)",
     ("controller.theta_", "controller.phi_", "controller.sigma0_", "controller.sigma1_")),
    (r"controller\.k_i_late|controller\.k_i_switch_time", ("controller.k_i_late", "controller.k_i_switch_time")),
    (r"reference\.(amplitudes|frequencies|periods)", ("reference.amplitudes", "reference.frequencies", "reference.periods")),
    (r"reference\.(times|poses)", ("reference.times", "reference.poses", "controller.targets")),
    (r"reference\.(pose|start|center|delta|axis)", ("controller.targets", "controller.target", "reference.", "initial")),
]


def _scenario(sid: str) -> dict[str, Any]:
    """The scenario's document, shortened; a variant's controller changes applied (a new type replaces the table)."""
    data = cohydra.load_scenario(sid.partition(":")[0]).to_dict()
    change = VARIANTS.get(sid, {})
    data["controller"] = dict(change) if "type" in change else {**data["controller"], **change}
    data["simulation"] = {**data["simulation"], **SHORT}
    return data


def _leaves(value: Any, path: tuple) -> Iterator[tuple[tuple, Any]]:
    """(path, value) of every numeric leaf and every list of `value`, depth first."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(value, list):
        yield path, value
        for i, v in enumerate(value):
            yield from _leaves(v, (*path, i))
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield path, value


def _name(path: tuple) -> str:
    """`("controller", "k_f", 1)` as `controller.k_f[1]`."""
    out = str(path[0])
    for p in path[1:]:
        out += f"[{p}]" if isinstance(p, int) else f".{p}"
    return out


def _bad_values(value: Any) -> list[Any]:
    """The bad values for a leaf: non-finite, zero, negative, huge, wrong types, a wrong length."""
    if isinstance(value, list):
        return [value + value[-1:] if value else [1.0], "fast", 1.0]
    neg = -abs(float(value)) if value else -1.0
    return [math.nan, math.inf, -math.inf, 0.0, neg, 1e300, "fast", [value, value]]


def _set(data: dict[str, Any], path: tuple, value: Any) -> None:
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _allowed(field: str, mutated: list[str]) -> bool:
    """Whether an error at `field` names one of the `mutated` paths (or a dependent field)."""
    for m in mutated:
        if field.startswith(m) or m.startswith(field + "[") or m.startswith(field + "."):
            return True
        for pattern, fields in DEPENDENT:
            if re.match(pattern, m) and any(field.startswith(f) for f in fields):
                return True
    return False


def _outcome(data: dict[str, Any], mutated: list[str]) -> str:
    """Run `data`; an assertion error unless it ends as the module docstring says. Returns the kind."""
    try:
        res = cohydra.run(cohydra.Scenario(data), progress=False)
    except ConfigError as e:
        assert isinstance(e, ValueError)
        assert _allowed(e.field, mutated), f"{mutated}: the error names {e.field}: {e}"
        assert len(str(e)) < 400, f"{mutated}: {str(e)[:400]}…"
        return "config"
    except SimulationError as e:
        assert not re.search(r"at t = 0(\.0*)? s", str(e)), f"{mutated}: fails at t = 0: {e}"
        return "simulation"
    for ch in res.channels:
        v = np.asarray(res[ch])
        if v.dtype.kind == "f":
            assert np.all(np.isfinite(v)), f"{mutated}: channel {ch} is not finite"
    return "run"


def _cases() -> list[tuple[str, tuple, Any]]:
    out = []
    for sid in SCENARIOS:
        data = _scenario(sid)
        for table in TABLES:
            if table in data:
                out += [(sid, path, bad) for path, value in _leaves(data[table], (table,)) for bad in _bad_values(value)]
    return out


CASES = _cases()
DOCS = {sid: _scenario(sid) for sid in SCENARIOS}


def test_the_cases_cover_every_controller_and_reference_type() -> None:
    kinds = {(d["controller"]["type"], d["reference"]["type"]) for d in DOCS.values()}
    assert {c for c, _ in kinds} == {"proportional", "regulating", "tracking", "accel_feedback", "friction_tracking", "dsc"}
    assert {r for _, r in kinds} == {"step", "steps", "ptp", "sine", "travel"}
    assert {d["controller"].get("variant") for d in DOCS.values()} >= {"payload", "general"}
    assert len(CASES) > 1000


@pytest.mark.parametrize("sid", SCENARIOS)
def test_every_leaf_and_every_bad_value(sid: str) -> None:
    kinds: dict[str, int] = {}
    for _, path, bad in (c for c in CASES if c[0] == sid):
        data = copy.deepcopy(DOCS[sid])
        _set(data, path, bad)
        kind = _outcome(data, [_name(path)])
        kinds[kind] = kinds.get(kind, 0) + 1
    # most bad values are refused before the run
    assert kinds.get("config", 0) > 2 * (kinds.get("run", 0) + kinds.get("simulation", 0)), kinds


def _numeric_paths(sid: str) -> list[tuple]:
    data = DOCS[sid]
    return [p for t in TABLES if t in data for p, v in _leaves(data[t], (t,)) if not isinstance(v, list)]


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_random_combinations_of_leaves(data: st.DataObject) -> None:
    sid = data.draw(st.sampled_from(SCENARIOS))
    paths = _numeric_paths(sid)
    chosen = data.draw(st.lists(st.sampled_from(paths), min_size=2, max_size=3, unique=True))
    doc = copy.deepcopy(DOCS[sid])
    for path in chosen:
        _set(doc, path, data.draw(st.floats(allow_nan=True, allow_infinity=True)))
    _outcome(doc, [_name(p) for p in chosen])
