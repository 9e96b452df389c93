"""The Ch. 6–7 friction-compensating controllers from Python: configuration
errors name the field, every controller runs in both loop modes, the options
reach the core, and the documented choices (projection bounds, |ẋ_r| form,
Coriolis form) change what they should.
"""

from __future__ import annotations

import cohydra
import numpy as np
import pytest
from cohydra.errors import ConfigError

SHORT = {"duration": 0.3}


def _run(sid: str, **kw):
    return cohydra.run(sid, progress=False, **{**SHORT, **kw})


@pytest.mark.parametrize("sid", ["R10", "R13"])
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_runs_in_both_modes(sid: str, mode: str) -> None:
    res = _run(sid, mode=mode)
    assert res.metrics.get("stopped") in (None, False, "")
    assert np.all(np.isfinite(res["e"]))
    assert res["u"].shape[1] == 6


def test_accel_feedback_runs() -> None:
    data = cohydra.load_scenario("R10").to_dict()
    data["controller"] = {"type": "accel_feedback", "k_int": 0.0, "friction_hat0_scale": 1.5}
    res = cohydra.run(cohydra.Scenario(data), progress=False, duration=0.3)
    assert np.max(np.abs(res["e"][:, 1])) < 5e-3


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"controller.w_sigma0": [-1.0]}, "controller.w_sigma0"),
        ({"controller.tau0": [0.0]}, "controller.tau0"),
        ({"controller.bogus": 1.0}, "controller.bogus"),
        ({"controller.w_theta_robot": [1.0, 2.0]}, "controller.w_theta_robot"),
        ({"controller.bound_lower_scale": 2.0}, "controller.theta_lower[0]"),
    ],
)
def test_dsc_errors_name_the_field(changes: dict, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        sc = cohydra.load_scenario("R13").with_changes(changes)
        cohydra.run(sc, progress=False, duration=0.05)
    assert field in str(err.value)
    assert isinstance(err.value, ValueError)


def test_nominal_without_lugre_is_refused() -> None:
    with pytest.raises(ConfigError, match="friction.model"):  # when the scenario is validated
        cohydra.load_scenario("R13").with_changes({"plant.changes.friction.model": "viscous"})


def test_abs_form_is_validated_and_used() -> None:
    with pytest.raises(ConfigError, match="controller.abs_form.eps"):
        cohydra.run(cohydra.load_scenario("R10").with_changes({"controller.abs_form": {"type": "tanh"}}),
                    progress=False, duration=0.05)
    thesis = _run("R10")
    tanh = cohydra.run(cohydra.load_scenario("R10").with_changes(
        {"controller.abs_form": {"type": "tanh", "eps": 1e-3, "k_ds": 100.0}}), progress=False, **SHORT)
    # K_ds adds damping: the runs differ, and both track within a few mm
    assert not np.allclose(thesis["e"], tanh["e"])
    assert np.max(np.abs(tanh["e"])) < 5e-3


def test_xc_method_reaches_the_core() -> None:
    euler = _run("R13", mode="sampled")
    rk4 = cohydra.run(cohydra.load_scenario("R13").with_changes({"simulation.xc_method": "rk4"}),
                      progress=False, mode="sampled", **SHORT)
    assert not np.allclose(euler["e"], rk4["e"])
    # RK4 of the controller states and forward Euler agree to first order in the period
    assert np.max(np.abs(euler["e"] - rk4["e"])) < 1e-3
    with pytest.raises(ConfigError, match="simulation.xc_method"):
        cohydra.load_scenario("R13").with_changes({"simulation.xc_method": "rk45"})
