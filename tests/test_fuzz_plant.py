"""Fuzzing of `Plant.derivative` and `Plant.outputs`: any state and input gives either a `StateError`
naming the offending entry (a state entry by name and index, `u[k]`, or the robot whose pose is
unreachable) or finite results — never a NaN, a panic or another exception.

Plants: the benchmark (viscous friction), its three-robot variant, and the benchmark with LuGre
friction and spool dynamics (so that bristle and spool states are fuzzed too). Deterministic part:
every state entry and every input entry set to NaN, ±inf, ±1e300, ±1e30, 1e10 and 0. Hypothesis adds
random states near the initial state (each group perturbed within a physically wide band) and random
floats (NaN, ±inf, huge) in random entries (derandomized in CI by tests/conftest.py).

`tests/test_state_errors.py` checks the exact wording for non-finite entries; here the contract is
the either–or above, over many more values.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cohydra import ConfigError, Plant, StateError, load_config

PLANTS = {
    "magnum": Plant(load_config("magnum")),
    "magnum3": Plant(load_config("magnum3")),
    "lugre_spool": Plant(load_config("magnum").with_changes({"friction.model": "lugre", "hydraulics.valve_tau": 1e-3})),
}
VALUES = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e30, -1e30, 1e10, 0.0]
#: Half-widths of the random perturbations around the initial state, per state group (SI units):
#: 5 cm / 0.1 rad of pose, 2 m/s or rad/s of rate, 5 MPa of pressure, 1 mm of bristle deflection,
#: 10 V of spool position (beyond the saturation).
SPREAD = {"x_o": 0.05, "y_o": 0.05, "psi_o": 0.1, "xdot_o": 2.0, "ydot_o": 2.0, "psidot_o": 2.0,
          "p_in": 5e6, "p_out": 5e6, "z": 1e-3, "x_sp": 10.0}


def _labels(plant: Plant) -> list[str]:
    return list(plant.state_names) + [f"u[{k}]" for k in range(plant.n_cylinders)]


def _finite(value: Any) -> bool:
    """Whether every number in `value` (a dict of arrays and floats, or an array) is finite."""
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    arr = np.asarray(value)
    return arr.dtype.kind not in "fc" or bool(np.all(np.isfinite(arr)))


def _check(plant: Plant, s: np.ndarray, u: np.ndarray, what: str) -> str:
    """Call both methods at (s, u); each gives a StateError naming an entry, or finite results."""
    kinds = []
    for method in (plant.derivative, plant.outputs):
        try:
            out = method(s, u)
        except StateError as err:
            text = str(err)
            assert isinstance(err, ValueError) and len(text) < 300, f"{what}: {text!r}"
            names_entry = any(label in text for label in _labels(plant)) and re.search(r"\b\d+\b", text)
            names_robot = re.search(r"robot \d+", text) is not None
            assert names_entry or names_robot, f"{what}: {method.__name__} raised without naming the entry: {text!r}"
            kinds.append("refused")
            continue
        except ConfigError as err:  # pragma: no cover - no configuration is built here
            raise AssertionError(f"{what}: {method.__name__} raised a ConfigError: {err}") from None
        assert _finite(out), f"{what}: {method.__name__} gave a non-finite result"
        kinds.append("finite")
    return "/".join(kinds)


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_every_state_entry_and_every_value(name: str) -> None:
    plant = PLANTS[name]
    s0, u0 = plant.initial_state(), np.zeros(plant.n_cylinders)
    outcomes: dict[str, int] = {}
    for k, label in enumerate(plant.state_names):
        for v in VALUES:
            s = s0.copy()
            s[k] = v
            kind = _check(plant, s, u0, f"{name}: {label} = {v}")
            outcomes[kind] = outcomes.get(kind, 0) + 1
    # the non-finite values are always refused; 0 and the finite huge values only where they break the model
    assert outcomes.get("refused/refused", 0) >= 3 * plant.n_states, outcomes
    assert outcomes.get("finite/finite", 0) > 0, outcomes


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_every_input_entry_and_every_value(name: str) -> None:
    plant = PLANTS[name]
    s0 = plant.initial_state()
    for k in range(plant.n_cylinders):
        for v in VALUES:
            u = np.zeros(plant.n_cylinders)
            u[k] = v
            kind = _check(plant, s0, u, f"{name}: u[{k}] = {v}")
            # a finite input, however large, is saturated: finite results
            assert kind == ("refused/refused" if not math.isfinite(v) else "finite/finite"), (k, v, kind)


def _near(plant: Plant, draw: Any) -> np.ndarray:
    """A random state near the initial one: each entry moved within its group's `SPREAD`."""
    s = plant.initial_state()
    for k, label in enumerate(plant.state_names):
        width = SPREAD[label.split("[")[0]]
        s[k] += draw(st.floats(-width, width, allow_nan=False))
    return s


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_random_states_near_the_initial_state(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(sorted(PLANTS)))
    plant = PLANTS[name]
    s = _near(plant, data.draw)
    u = np.array([data.draw(st.floats(-20.0, 20.0)) for _ in range(plant.n_cylinders)])
    _check(plant, s, u, f"{name}: near the initial state")


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_random_floats_in_random_entries(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(sorted(PLANTS)))
    plant = PLANTS[name]
    s, u = plant.initial_state(), np.zeros(plant.n_cylinders)
    n = plant.n_states + plant.n_cylinders
    for k in data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=4, unique=True)):
        v = data.draw(st.floats(allow_nan=True, allow_infinity=True))
        if k < plant.n_states:
            s[k] = v
        else:
            u[k - plant.n_states] = v
    _check(plant, s, u, f"{name}: random entries")
