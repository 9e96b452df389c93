"""Fuzzing of the plant configurations and of the `[simulation]` tables at the boundary.

Every numeric leaf of each shipped configuration (`cohydra/data/*.toml`, walked through its nested
tables and lists) is set, one at a time, to NaN, ±inf, 0, a negative value, 1e300, a huge integer, a
string, a boolean and a list; every list of numbers also gets a wrong length. The configuration is then
validated (`cohydra.load_config`). Each case must end in a `ConfigError` (also a `ValueError`) whose
field is the mutated path — or its list, or a documented dependent field (`DEPENDENT`) — with a short
readable message; an accepted case runs R1 for 0.02 s of simulated time on the mutated plant, and every
recorded channel must be finite (a run stopped early with its reason counts: what it recorded is
finite).

The same holds for every leaf of the `[simulation]` table of each shipped scenario (with the step limits
and the largest step of the adaptive integrators added), each run shortened to 0.05 s unless the
mutated leaf is the duration itself, which must then be refused or short. Hypothesis adds random floats
in two or three leaves at once (derandomized in CI by tests/conftest.py).
"""

from __future__ import annotations

import copy
import math
import re
import sys
from collections import Counter
from collections.abc import Callable, Iterator
from importlib import resources
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cohydra
from cohydra import ConfigError, SimulationError, available_configs, load_config
from cohydra.config import format_path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

HUGE_INT = 10**400
#: Fields an error may name instead of the mutated one, by design (regex of the mutated path →
#: prefixes of the named field): the load shares and internal-force coefficients are checked by their
#: sums; a joint range is checked as a pair and sets the mount angle's range; the rod-side volume must
#: stay positive over the stroke; the chamber pressures are ordered p_cav < P_e < P_s < p_relief; the
#: geometry and the initial pose decide whether the initial pose is reachable (`initial.pose`).
DEPENDENT: list[tuple[str, tuple[str, ...]]] = [
    (r"robots\[\d+\]\.alpha$", ("robots[*].alpha",)),
    (r"robots\[\d+\]\.b$", ("robots[*].b",)),
    (r"robots\[(\d+)\]\.joint_range_deg\[(\d+)\]", ("robots[{0}].joint_range_deg[{1}]", "robots[{0}].actuators[{1}].gamma_lo_deg")),
    (r"robots\[(\d+)\]\.actuators\[(\d+)\]\.(stroke|area_out)$", ("robots[{0}].actuators[{1}].dead_volume_out",)),
    (r"hydraulics\.(supply|return)_pressure$", ("hydraulics.return_pressure", "hydraulics.p_cav", "hydraulics.p_relief")),
    # the static initial load (the chamber pressures that hold the object at the initial pose) depends
    # on the geometry, the masses, gravity, the load shares and the window [P_e, P_s]: a load outside
    # the window is refused at `initial`, naming the cylinder, the pressure it needs and the window
    (r"(robots\[\d+\]\.(base|link_|joint_range|grasp|actuators|elbow|alpha|b$)|object\.|gravity|hydraulics\.(supply|return)_pressure$)",
     ("initial",)),
    (r"(robots\[\d+\]\.(base|link_|joint_range|grasp|actuators|elbow)|initial\.pose|ground\.)", ("initial.pose",)),
    # the rig (a rig scenario's [plant]): ripple + droop below 0.9; x0 inside the stroke; the start
    # preload below A (P_s − 2 P_e); the reference must keep each piston inside its stroke
    (r"plant\.hydraulics\.supply_(ripple|droop)$", ("plant.hydraulics.supply_droop",)),
    (r"plant\.actuators\[(\d+)\]\.stroke$", ("plant.actuators[{0}].x0",)),
    (r"plant\.(hydraulics\.(supply|return)_pressure|actuators\[\d+\]\.area)$", ("plant.object.f_int0", "plant.hydraulics.return_pressure")),
    (r"plant\.actuators\[\d+\]\.(stroke|x0|direction)$", ("reference",)),
    # the DSC of a rig scenario bounds its friction estimates by scales of the nominal values: a zero
    # σ1 (a valid plant) leaves no room between the bounds, which the controller refuses
    (r"plant\.friction\.sigma1$", ("controller.sigma1_",)),
]
CONFIG_RUN_S = 0.02
SIM_RUN_S = 0.05


def _raw(name: str) -> dict[str, Any]:
    """The shipped configuration `name` as parsed from its TOML file (before any default is filled)."""
    text = resources.files("cohydra").joinpath("data", f"{name}.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def _numeric_leaves(node: Any, path: tuple = ()) -> Iterator[tuple[tuple, Any]]:
    """(path, value) of every number and every list of numbers below `node`, depth first."""
    if isinstance(node, dict):
        for key, child in node.items():
            yield from _numeric_leaves(child, (*path, key))
        return
    if isinstance(node, list):
        if node and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in node):
            yield path, node
        for k, child in enumerate(node):
            yield from _numeric_leaves(child, (*path, k))
        return
    if isinstance(node, (int, float)) and not isinstance(node, bool):
        yield path, node


def _bad(value: Any) -> list[Any]:
    """The deterministic bad values of a leaf."""
    if isinstance(value, list):
        return [value[:-1], value + value[-1:], "fast", 1.0]
    negative = -abs(float(value)) if value else -1.0
    return [math.nan, math.inf, -math.inf, 0.0, negative, 1e300, HUGE_INT, "fast", True, [value, value]]


def _with(doc: Any, path: tuple, value: Any) -> Any:
    """A deep copy of `doc` with the leaf at `path` replaced."""
    out = copy.deepcopy(doc)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def _apply(doc: Any, changes: dict[tuple, Any]) -> tuple[Any, list[str]]:
    """`doc` with `changes` (path → value) applied, and the dotted names of the changed paths."""
    for path, value in changes.items():
        doc = _with(doc, path, value)
    return doc, [format_path(list(p)) for p in changes]


def _named(field: str | None, mutated: list[str]) -> bool:
    """Whether `field` names one of the `mutated` paths, its list, an entry of it, or a dependent field."""
    if not field:
        return False
    for m in mutated:
        if field == m or m.startswith(field + "[") or field.startswith(m + "["):
            return True
        for pattern, fields in DEPENDENT:
            hit = re.match(pattern, m)
            if hit and any(field.startswith(f.format(*hit.groups())) for f in fields):
                return True
    return False


def _check_refusal(err: ConfigError, mutated: list[str], prefix: str = "") -> None:
    """A refusal names the mutated field (without `prefix`) and says what is wrong in a short message."""
    assert isinstance(err, ValueError)
    field = (err.field or "")[len(prefix):] if (err.field or "").startswith(prefix) else err.field
    assert _named(field, mutated), f"{mutated}: the error names {err.field!r}: {err}"
    text = str(err)
    assert len(text) < 300 and not re.search(r"\d{25}", text), f"{mutated}: unreadable message {text!r}"
    assert text.count("invalid configuration field") <= 1, f"{mutated}: {text!r}"


def _check_run(scenario: cohydra.Scenario, mutated: list[str], t_max: float) -> str:
    """Run `scenario`: every recorded channel finite and no more than `t_max` simulated; a failure of the
    run itself (SimulationError) must not be at t = 0 (what the validation should have caught)."""
    try:
        res = cohydra.run(scenario, progress=False)
    except SimulationError as err:
        assert not re.search(r"\bt = 0(\.0*)? s", str(err)), f"{mutated}: fails at t = 0: {err}"
        return "failed"
    assert float(res.t[-1]) <= t_max + 1e-9, f"{mutated}: ran to {res.t[-1]} s"
    for name in res.channels:
        values = np.asarray(res[name])
        if values.dtype.kind == "f":
            assert np.all(np.isfinite(values)), f"{mutated}: channel {name} is not finite"
    return "run"


def _tally(cases: list[tuple[str, tuple, Any]], key: str, outcome: Callable[[str, dict[tuple, Any]], str]) -> Counter[str]:
    """How the single-leaf cases of `key` (a configuration or a scenario) end: refused, run, failed."""
    return Counter(outcome(key, {path: bad}) for k, path, bad in cases if k == key)


# --------------------------------------------------------------------------- plant configurations

RAW = {name: _raw(name) for name in available_configs()}
CONFIG_CASES = [(name, path, bad) for name, raw in RAW.items() for path, value in _numeric_leaves(raw) for bad in _bad(value)]
R1 = cohydra.load_scenario("R1").with_changes({"simulation.duration": CONFIG_RUN_S, "simulation.record_every": 1})


def _config_outcome(name: str, changes: dict[tuple, Any]) -> str:
    """Validate `name` with `changes` (path → value) applied; if accepted, run R1 on it (0.02 s)."""
    doc, mutated = _apply(RAW[name], changes)
    try:
        load_config(doc)
    except ConfigError as err:
        _check_refusal(err, mutated)
        return "refused"
    plant_changes = {f"plant.changes.{m}": copy.deepcopy(v) for m, v in zip(mutated, changes.values())}
    try:
        scenario = R1.with_changes({"plant.config": name, **plant_changes})
    except ConfigError as err:  # e.g. R1's own friction/ground changes make the mutated plant invalid
        _check_refusal(err, mutated, prefix="plant.changes.")
        return "refused"
    return _check_run(scenario, mutated, CONFIG_RUN_S)


def test_every_leaf_of_every_shipped_configuration_is_enumerated() -> None:
    paths = {format_path(list(p)) for _, p, _ in CONFIG_CASES}
    for leaf in ("gravity", "hydraulics.supply_pressure", "friction.sigma0", "object.inertia", "ground.k_g",
                 "initial.pose", "initial.pose[2]", "robots[1].link_masses[2]", "robots[2].actuators[2].bulk_modulus",
                 "robots[0].joint_range_deg[1][0]", "robots[1].grasp_point"):
        assert leaf in paths, leaf
    assert len(CONFIG_CASES) > 3000


@pytest.mark.parametrize("name", sorted(RAW))
def test_every_bad_leaf_of_a_configuration_is_refused_or_runs_finite(name: str) -> None:
    outcomes = _tally(CONFIG_CASES, name, _config_outcome)
    # almost every bad value is refused before a run starts (the accepted ones: a zero where zero is
    # meaningful, e.g. a width, a base coordinate, a damping, an angle)
    assert outcomes["refused"] > 10 * (outcomes["run"] + outcomes["failed"]), outcomes


def test_messages_state_the_range_and_the_unit() -> None:
    with pytest.raises(ConfigError) as info:
        load_config(_with(RAW["magnum"], ("robots", 1, "link_masses", 2), 1e300))
    assert info.value.field == "robots[1].link_masses[2]"
    assert "at most 1e6 kg, got 1e300" in str(info.value)
    with pytest.raises(ConfigError) as info:
        load_config(_with(RAW["magnum"], ("object", "mass"), HUGE_INT))
    assert info.value.field == "object.mass" and "401 digits" in str(info.value)
    with pytest.raises(ConfigError) as info:
        R1.with_changes({"plant.changes.robots[0].actuators[1].bulk_modulus": "stiff"})
    assert info.value.field == "plant.changes.robots[0].actuators[1].bulk_modulus"
    assert str(info.value).count("invalid configuration field") == 1 and "got the string \"stiff\"" in str(info.value)


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_random_values_in_random_leaves(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(sorted(RAW)))
    scalars = [p for p, v in _numeric_leaves(RAW[name]) if not isinstance(v, list)]
    chosen = data.draw(st.lists(st.sampled_from(scalars), min_size=2, max_size=3, unique=True))
    values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e3, 1e3))
    _config_outcome(name, {p: data.draw(values) for p in chosen})


# --------------------------------------------------------------------------- [simulation] tables

ADAPTIVE_EXTRA = {"h_max": 1e-3, "h_min": 1e-10, "max_steps": 0, "max_steps_per_period": 1000}


def _simulation_doc(sid: str) -> dict[str, Any]:
    """The scenario's document with its run shortened to 0.05 s; an adaptive one gets its step limits and
    largest step written out (their defaults), so that they are mutated too."""
    doc = cohydra.load_scenario(sid).to_dict()
    sim = {**doc["simulation"], "duration": SIM_RUN_S}
    if sim["integrator"] != "rk4":
        sim = {**ADAPTIVE_EXTRA, **sim}
    doc["simulation"] = sim
    return doc


SIM_DOCS = {sid: _simulation_doc(sid) for sid in cohydra.list_scenarios()}
SIM_CASES = [(sid, path, bad) for sid, doc in SIM_DOCS.items()
             for path, value in _numeric_leaves(doc["simulation"], ("simulation",)) for bad in _bad(value)]


def _scenario_outcome(sid: str, changes: dict[tuple, Any]) -> str:
    """Validate the shortened scenario `sid` with `changes` (paths from its top); if accepted and short,
    run it."""
    doc, mutated = _apply(SIM_DOCS[sid], changes)
    try:
        scenario = cohydra.Scenario(doc)
    except ConfigError as err:
        _check_refusal(err, mutated)
        return "refused"
    # an accepted duration must be short: the validation refuses every run longer than its limits
    t_max = scenario.simulation["duration"]
    assert t_max <= 1e7, f"{mutated}: a run of {t_max} s was accepted"
    if t_max > 1.0:
        return "long"  # a valid long run (e.g. duration = 1e4 s is legal); not run here
    return _check_run(scenario, mutated, t_max)


def test_every_simulation_leaf_of_every_scenario_is_enumerated() -> None:
    paths = {(sid, format_path(list(p))) for sid, p, _ in SIM_CASES}
    assert ("R1", "simulation.record_every") in paths and ("R16", "simulation.dt") in paths
    assert ("R13", "simulation.h_min") in paths and ("R5", "simulation.max_steps_per_period") in paths
    assert len({sid for sid, _ in paths}) == len(cohydra.list_scenarios())


@pytest.mark.parametrize("sid", sorted(SIM_DOCS))
def test_every_bad_simulation_leaf_is_refused_or_runs_finite(sid: str) -> None:
    outcomes = _tally(SIM_CASES, sid, _scenario_outcome)
    assert outcomes["refused"] > 5 * (outcomes["run"] + outcomes["failed"]), outcomes


RIG_CASES = [("R16", path, bad) for path, value in _numeric_leaves(SIM_DOCS["R16"]["plant"], ("plant",)) for bad in _bad(value)]


def test_every_bad_leaf_of_the_rig_plant_is_refused_or_runs_finite() -> None:
    paths = {format_path(list(p)) for _, p, _ in RIG_CASES}
    assert {"plant.hydraulics.supply_ripple_hz", "plant.actuators[1].x0", "plant.object.stiffness", "plant.friction.v_s"} <= paths
    outcomes = _tally(RIG_CASES, "R16", _scenario_outcome)
    assert outcomes["refused"] > 10 * (outcomes["run"] + outcomes["failed"]), outcomes


@pytest.mark.parametrize(("sid", "long_s"), [("R5", 1e6), ("R13", 1e6), ("R16", 8e3)])
def test_an_overlong_run_is_refused_naming_the_limit(sid: str, long_s: float) -> None:
    scenario = cohydra.load_scenario(sid)
    with pytest.raises(ConfigError) as info:
        scenario.with_changes({"simulation.duration": 1e300})
    assert info.value.field == "simulation.duration" and "at most 1e7 s, got 1e300" in str(info.value)
    # a long run recording every sample would need more than 4 GiB (the planar ones: 0.75 TB): refused
    # before it starts
    with pytest.raises(ConfigError) as info:
        cohydra.run(scenario.with_changes({"simulation.duration": long_s, "simulation.record_every": 1}), progress=False)
    # checked where the trajectory is allocated, from the options document of the run (bare field names)
    assert info.value.field in ("record_every", "simulation.record_every")
    assert "GiB" in str(info.value) and "limit of 4 GiB" in str(info.value) and "raise record_every" in str(info.value)


@pytest.mark.parametrize("bad", [math.inf, 2.5, "3", True, -1, HUGE_INT])
def test_record_every_of_a_bad_type_is_a_readable_config_error(bad: Any) -> None:
    with pytest.raises(ConfigError) as info:
        cohydra.load_scenario("R1").with_changes({"simulation.record_every": bad})
    assert info.value.field == "simulation.record_every"
    assert "must be a non-negative integer, got" in str(info.value), str(info.value)


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_random_values_in_random_simulation_leaves(data: st.DataObject) -> None:
    sid = data.draw(st.sampled_from(sorted(SIM_DOCS)))
    leaves = [p for p, v in _numeric_leaves(SIM_DOCS[sid]["simulation"], ("simulation",)) if p[-1] != "duration"]
    chosen = data.draw(st.lists(st.sampled_from(leaves), min_size=1, max_size=3, unique=True))
    values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10**6), st.floats(1e-9, 1.0))
    _scenario_outcome(sid, {p: data.draw(values) for p in chosen})
