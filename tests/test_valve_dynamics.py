"""Servovalve spool dynamics (``hydraulics.valve_tau``, SPEC §5) through the Python layer.

τ > 0 appends one spool state ``x_sp[k]`` per cylinder (3 per robot) after the
bristle states; τ = 0 (the default) leaves the state as it is; a negative or
non-finite τ is a :class:`cohydra.ConfigError` naming ``hydraulics.valve_tau``.
"""

from __future__ import annotations

import math

import cohydra
import numpy as np
import pytest
from cohydra import ConfigError, Plant, load_config


@pytest.fixture(scope="module")
def magnum() -> cohydra.Config:
    return load_config("magnum")


@pytest.mark.parametrize("config", ["magnum", "magnum3"])
def test_valve_tau_adds_one_spool_state_per_cylinder(config: str) -> None:
    base = load_config(config)
    assert base["hydraulics.valve_tau"] == 0.0
    ideal = Plant(base)
    plant = Plant(base.with_changes({"hydraulics.valve_tau": 1e-3}))
    n_cyl = 3 * ideal.n_robots
    assert plant.n_states == ideal.n_states + n_cyl
    assert plant.state_names[: ideal.n_states] == ideal.state_names
    assert plant.state_names[ideal.n_states:] == [f"x_sp[{k}]" for k in range(n_cyl)]
    assert all(not n.startswith("x_sp") for n in ideal.state_names)
    # the static state holds the spools at 0 V and is otherwise the ideal valve's
    s0 = plant.initial_state()
    assert s0.shape == (plant.n_states,)
    np.testing.assert_array_equal(s0[: ideal.n_states], ideal.initial_state())
    np.testing.assert_array_equal(s0[ideal.n_states:], 0.0)
    # the spool lags the saturated input: ẋ_sp = (sat(u) − x_sp)/τ
    u = np.linspace(-12.0, 12.0, n_cyl)
    ds = plant.derivative(s0, u)
    np.testing.assert_allclose(ds[ideal.n_states:], np.clip(u, -10.0, 10.0) / 1e-3, rtol=1e-12)
    # a closed spool passes no flow whatever the input: the pressures stay put
    np.testing.assert_array_equal(ds[6: 6 + 2 * n_cyl], plant.derivative(s0, np.zeros(n_cyl))[6: 6 + 2 * n_cyl])
    assert np.abs(ideal.derivative(ideal.initial_state(), u)[6: 6 + 2 * n_cyl]).max() > 1e3


def test_zero_valve_tau_is_the_default(magnum: cohydra.Config) -> None:
    explicit = Plant(magnum.with_changes({"hydraulics.valve_tau": 0.0}))
    default = Plant(magnum)
    assert explicit.state_names == default.state_names
    assert default.n_states == 6 + 3 * default.n_cylinders
    s = default.initial_state()
    u = np.full(default.n_cylinders, 2.5)
    np.testing.assert_array_equal(explicit.derivative(s, u), default.derivative(s, u))


@pytest.mark.parametrize("bad", [-1e-3, -1, math.nan, math.inf, "fast"])
def test_bad_valve_tau_is_a_config_error(magnum: cohydra.Config, bad: object) -> None:
    with pytest.raises(ConfigError) as info:
        magnum.with_changes({"hydraulics.valve_tau": bad})
    assert info.value.field == "hydraulics.valve_tau"
    assert "hydraulics.valve_tau" in str(info.value)
